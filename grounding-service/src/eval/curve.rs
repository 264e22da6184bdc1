//! The learning curve: accuracy on one fixed held-out set as the training set grows from a
//! handful of instructions to all of them, so the report shows whether more annotated language
//! keeps teaching the model something.

use super::{MAX_TEST, accuracy, split_corpus};
use crate::corpus::{CorpusWorld, Example};
use crate::model::loglinear::ModelError;
use crate::model::{ModelKind, train};
use crate::parse::Parser;

/// Training-set sizes the curve is drawn at (those beyond the training part are dropped, and
/// the whole training part is always the last point).
pub const COUNTS: &[usize] = &[6, 12, 24, 60, 120, 240, 480];

/// Accuracy of one model trained on the first `count` instructions.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvePoint {
    pub kind: ModelKind,
    pub count: usize,
    pub tested: usize,
    pub root: f64,
    pub complete: f64,
}

/// The learning curve of both models: the corpus shuffled by `seed`, the last 20 % (at most
/// [`MAX_TEST`]) held out, the models trained on growing prefixes of the rest.
pub fn learning_curve(
    parser: &Parser,
    worlds: &[CorpusWorld],
    examples: &[Example],
    seed: u64,
    mut progress: impl FnMut(&CurvePoint),
) -> Result<Vec<CurvePoint>, ModelError> {
    let (training, mut testing) = split_corpus(examples, 0.8, seed);
    testing.truncate(MAX_TEST);
    let mut counts: Vec<usize> = COUNTS
        .iter()
        .copied()
        .filter(|&c| c < training.len())
        .collect();
    counts.push(training.len());
    let mut out = Vec::new();
    for count in counts {
        for kind in [ModelKind::Adcg, ModelKind::Dcg] {
            let (model, _) = train(kind, parser, worlds, &training[..count], seed)?;
            let a = accuracy(&model, parser, worlds, &testing);
            let point = CurvePoint {
                kind,
                count,
                tested: a.tested,
                root: a.root,
                complete: a.complete,
            };
            progress(&point);
            out.push(point);
        }
    }
    Ok(out)
}
