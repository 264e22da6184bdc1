//! The permutation test: the learned models with the words that pick things out swapped in
//! their features ("leftmost" read, wherever a word is crossed with an observation, as the
//! word it is swapped with). If the models learned what each word means, accuracy falls; a
//! model that leaned on anything else (a rule's pick, the phrase's shape) would not notice.
//! The swap is of the features' inputs, not of the weights, so hashed features that share a
//! slot are not disturbed. The rule reader reads no features, so nothing here can change it.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::{MAX_TEST, accuracy, split_corpus};
use crate::corpus::{CorpusWorld, Example};
use crate::lexicon::Lexicon;
use crate::model::explain::{learned, weighs_observations};
use crate::model::keys::key;
use crate::model::loglinear::ModelError;
use crate::model::{Model, ModelKind, train};
use crate::parse::Parser;

/// One model's accuracy on the same held-out instructions with its words intact and swapped.
#[derive(Debug, Clone, PartialEq)]
pub struct PermutationRow {
    pub kind: ModelKind,
    /// Words whose meanings were swapped.
    pub words: usize,
    pub tested: usize,
    pub intact_root: f64,
    pub permuted_root: f64,
    pub intact_complete: f64,
    pub permuted_complete: f64,
}

/// The senses of `lexicon` whose words the training instructions used and that `model`
/// learned to cross with observations of a referent: the words that pick things out
/// ("leftmost", "behind", "red", and the landmark phrase's own words), sorted.
pub fn picking_senses(model: &Model, lexicon: &Lexicon) -> Vec<String> {
    let mut senses: Vec<String> = lexicon
        .entries()
        .iter()
        .filter(|e| e.words.iter().all(|w| model.words.contains_key(w)))
        .map(|e| e.sense.clone())
        .collect();
    senses.sort_unstable();
    senses.dedup();
    senses.retain(|s| weighs_observations(&learned(model, s)));
    senses
}

/// `model` reading each of `senses` as the next in a cycle drawn by `seed` (no word keeps
/// its own).
pub fn permuted(model: &Model, senses: &[String], seed: u64) -> Model {
    let mut order: Vec<&str> = senses.iter().map(String::as_str).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let image = order.iter().cycle().skip(1);
    Model {
        swapped_words: order
            .iter()
            .zip(image)
            .map(|(a, b)| (key(a), key(b)))
            .collect(),
        ..model.clone()
    }
}

/// `model` tested on `testing` intact and with its words permuted by `seed`.
pub fn compare(
    model: &Model,
    parser: &Parser,
    worlds: &[CorpusWorld],
    testing: &[&Example],
    seed: u64,
) -> PermutationRow {
    let senses = picking_senses(model, &parser.lexicon);
    let swapped = permuted(model, &senses, seed);
    let intact = accuracy(model, parser, worlds, testing);
    let permuted = accuracy(&swapped, parser, worlds, testing);
    PermutationRow {
        kind: model.kind,
        words: senses.len(),
        tested: intact.tested,
        intact_root: intact.root,
        permuted_root: permuted.root,
        intact_complete: intact.complete,
        permuted_complete: permuted.complete,
    }
}

/// Both models trained on 80 % of the corpus (shuffled by `seed`) and tested on the rest (at
/// most [`MAX_TEST`]), intact and permuted.
pub fn permutation_test(
    parser: &Parser,
    worlds: &[CorpusWorld],
    examples: &[Example],
    seed: u64,
) -> Result<Vec<PermutationRow>, ModelError> {
    let (training, mut testing) = split_corpus(examples, 0.8, seed);
    testing.truncate(MAX_TEST);
    [ModelKind::Adcg, ModelKind::Dcg]
        .into_iter()
        .map(|kind| {
            let (model, _) = train(kind, parser, worlds, &training, seed)?;
            Ok(compare(&model, parser, worlds, &testing, seed))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corpus::format::read_dir;

    /// The shipped models, on instructions that pick things out by side, distance or
    /// landmark, fall apart when their words' meanings are swapped: what they know is in the
    /// word-observation weights. (The instructions are from the training corpus; the point is
    /// the drop, not the level.)
    #[test]
    fn swapping_the_words_meanings_breaks_the_learned_models() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/corpus");
        let (worlds, examples) = read_dir(&dir).expect("the shipped corpus reads");
        let picking = [
            "left", "right", "near", "far", "behind", "between", "middle",
        ];
        let chosen: Vec<&Example> = examples
            .iter()
            .filter(|ex| picking.iter().any(|w| ex.text.contains(w)))
            .take(120)
            .collect();
        assert!(chosen.len() >= 100);
        let parser = Parser::shipped().expect("the shipped grammar loads");
        for kind in [ModelKind::Adcg, ModelKind::Dcg] {
            let bytes = match kind {
                ModelKind::Adcg => crate::model::SHIPPED_ADCG,
                ModelKind::Dcg => crate::model::SHIPPED_DCG,
            };
            let model = Model::from_bytes(bytes).expect("the shipped model loads");
            let row = compare(&model, &parser, &worlds, &chosen, 7);
            assert!(row.words >= 10, "{row:?}");
            assert!(row.tested >= 100, "{row:?}");
            assert!(row.intact_root >= 0.9, "{row:?}");
            assert!(
                row.permuted_root <= row.intact_root - 0.3,
                "{}: permuting the words barely mattered: {row:?}",
                kind.name()
            );
        }
    }

    /// Swapping no words changes nothing; swapping two makes each read as the other.
    #[test]
    fn a_permutation_swaps_the_words_it_names_and_no_others() {
        let model = Model::from_bytes(crate::model::SHIPPED_ADCG).expect("the shipped model loads");
        assert!(permuted(&model, &[], 1).swapped_words.is_empty());
        let swapped = permuted(&model, &["leftmost".into(), "nearest".into()], 1);
        assert_eq!(
            swapped.swapped_words,
            [
                (key("leftmost"), key("nearest")),
                (key("nearest"), key("leftmost"))
            ]
            .into_iter()
            .collect()
        );
        let three = permuted(&model, &["a".into(), "b".into(), "c".into()], 3);
        assert!(three.swapped_words.iter().all(|(from, to)| from != to));
        assert_eq!(three.swapped_words.len(), 3);
        assert_eq!(swapped.weights, model.weights);
    }
}
