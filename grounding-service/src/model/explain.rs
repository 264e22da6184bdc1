//! What a trained model learned a word means: the weights of the word crossed with each
//! observation of a referent (`geometry::catalogue`), strongest first. The model was never
//! told that "leftmost" asks for the first from the left; if the table says so, it learned it.

use super::Model;
use super::features::word_observation_index;
use super::geometry::{Observation, catalogue};

/// The label of the phrases that pick out things, whose features the table reads.
pub const OBJECT_PHRASE: &str = "NP";

/// Features are hashed, so a word never trained on reads whatever weights its features
/// collide with (about a third of the slots are set, so a few of its observations, and now
/// and then a strong one). A word the model learned to pick things out with weighs many:
/// at least this many observations at [`NOTABLE`] or more (tested both ways).
pub const OBSERVATIONS_WEIGHED: usize = 10;
/// A weight worth counting towards [`OBSERVATIONS_WEIGHED`].
pub const NOTABLE: f32 = 0.1;

/// One observation and the weight the model gives it with a word.
#[derive(Debug, Clone, PartialEq)]
pub struct Learned {
    pub observation: Observation,
    pub weight: f32,
}

/// Every observation's weight with word `sense` in object phrases, strongest first; those of
/// a landmark (the word of a prepositional phrase: "behind", "between") and those among the
/// compared things ("leftmost") together, each marked.
pub fn learned(model: &Model, sense: &str) -> Vec<Learned> {
    let mut out: Vec<Learned> = catalogue()
        .into_iter()
        .map(|observation| {
            let index = word_observation_index(OBJECT_PHRASE, sense, &observation) as usize;
            Learned {
                weight: model.weights.get(index).copied().unwrap_or(0.0),
                observation,
            }
        })
        .collect();
    out.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    out
}

/// Whether a word's weights (from [`learned`]) say it picks things out, rather than being
/// the collision noise of a word never trained on.
pub fn weighs_observations(learned: &[Learned]) -> bool {
    learned.iter().filter(|l| l.weight.abs() >= NOTABLE).count() >= OBSERVATIONS_WEIGHED
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelKind;

    fn shipped(kind: ModelKind) -> Model {
        let bytes = match kind {
            ModelKind::Adcg => crate::model::SHIPPED_ADCG,
            ModelKind::Dcg => crate::model::SHIPPED_DCG,
        };
        Model::from_bytes(bytes).expect("the shipped model loads")
    }

    /// The shipped models learned the side and distance words from the annotations alone: the
    /// strongest observation for each is the one the word means.
    #[test]
    fn the_shipped_models_learned_what_side_and_distance_words_mean() {
        for kind in [ModelKind::Adcg, ModelKind::Dcg] {
            let model = shipped(kind);
            for (sense, meaning) in [
                ("leftmost", "1st from the left"),
                ("rightmost", "1st from the right"),
                ("nearest", "1st nearest"),
                ("farthest", "1st farthest"),
            ] {
                let top = &learned(&model, sense)[0];
                assert_eq!(
                    top.observation.name,
                    meaning,
                    "{}: {sense} weighs {:?} most",
                    kind.name(),
                    top
                );
                assert!(top.weight > 0.0);
            }
        }
    }

    /// A word never trained on reads only collision noise; the side, distance and landmark
    /// words weigh many observations.
    #[test]
    fn a_word_never_trained_on_has_only_collision_noise() {
        for kind in [ModelKind::Adcg, ModelKind::Dcg] {
            let model = shipped(kind);
            for trained in ["leftmost", "behind", "near", "middle", "between"] {
                assert!(
                    weighs_observations(&learned(&model, trained)),
                    "{}: {trained}",
                    kind.name()
                );
            }
            for never in ["xyzzy", "plugh", "quux", "wibble", "frob"] {
                assert!(
                    !weighs_observations(&learned(&model, never)),
                    "{}: {never}",
                    kind.name()
                );
            }
        }
    }
}
