//! The quantitative evaluation of paper §5.1: accuracy of the DCG and ADCG at several training
//! fractions over random splits, runtime by object count (Table 4), and complete versus
//! instantiated search-space sizes (Figure 9b).
//!
//! - [`curve`]: the learning curve, from 6 instructions to all.
//! - [`phrasing`]: the phrasing-held-out split.
//! - [`permute`]: the permutation test (the words' meanings swapped).

pub mod curve;
pub mod permute;
pub mod phrasing;

use std::collections::BTreeSet;
use std::time::Instant;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::corpus::{CorpusWorld, Example};
use crate::model::loglinear::ModelError;
use crate::model::{Model, ModelKind, TrainStats, infer, train};
use crate::parse::{ParseTree, Parser};
use crate::semantics::symbols::Symbol;

/// Held-out instructions tested per split (the DCG takes tens of ms on each).
pub const MAX_TEST: usize = 200;

/// The outcome on one held-out instruction.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    pub objects: usize,
    pub world: usize,
    pub root_correct: bool,
    pub complete_correct: bool,
    pub seconds: f64,
    pub searched: usize,
    pub complete_space: usize,
}

#[derive(Debug, Clone)]
pub struct SplitResult {
    pub kind: ModelKind,
    pub fraction: f64,
    pub split: usize,
    pub train_seconds: f64,
    pub stats: TrainStats,
    pub trials: Vec<Trial>,
}

impl SplitResult {
    pub fn root_accuracy(&self) -> f64 {
        ratio(
            self.trials.iter().filter(|t| t.root_correct).count(),
            self.trials.len(),
        )
    }

    pub fn complete_accuracy(&self) -> f64 {
        ratio(
            self.trials.iter().filter(|t| t.complete_correct).count(),
            self.trials.len(),
        )
    }
}

pub(crate) fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// How many of some instructions today's parser reads as annotated, and the share of those
/// grounded right at the root and in every phrase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accuracy {
    pub tested: usize,
    pub root: f64,
    pub complete: f64,
}

/// `model`'s [`Accuracy`] on `examples`.
pub fn accuracy(
    model: &Model,
    parser: &Parser,
    worlds: &[CorpusWorld],
    examples: &[&Example],
) -> Accuracy {
    let trials: Vec<Trial> = examples
        .iter()
        .filter_map(|ex| test(model, parser, worlds, ex))
        .collect();
    let n = trials.len();
    Accuracy {
        tested: n,
        root: ratio(trials.iter().filter(|t| t.root_correct).count(), n),
        complete: ratio(trials.iter().filter(|t| t.complete_correct).count(), n),
    }
}

/// The corpus divided the way [`run_split`] divides it: `(training, testing)`.
pub fn split_corpus(
    examples: &[Example],
    fraction: f64,
    seed: u64,
) -> (Vec<&Example>, Vec<&Example>) {
    let mut order: Vec<&Example> = examples.iter().collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let cut = (((order.len() as f64) * fraction).round() as usize).min(order.len());
    let testing = order.split_off(cut);
    (order, testing)
}

/// Up to `show` held-out instructions the model gets wrong, with every wrong phrase.
pub fn failures(
    kind: ModelKind,
    parser: &Parser,
    worlds: &[CorpusWorld],
    examples: &[Example],
    fraction: f64,
    seed: u64,
    show: usize,
) -> Result<Vec<(String, Vec<Difference>)>, ModelError> {
    let (training, testing) = split_corpus(examples, fraction, seed);
    let (model, _) = train(kind, parser, worlds, &training, seed)?;
    Ok(testing
        .iter()
        .map(|ex| (ex.text.clone(), differences(&model, parser, worlds, ex)))
        .filter(|(_, d)| !d.is_empty())
        .take(show)
        .collect())
}

/// Trains on `fraction` of the corpus (shuffled by `seed`) and tests on the rest.
pub fn run_split(
    kind: ModelKind,
    parser: &Parser,
    worlds: &[CorpusWorld],
    examples: &[Example],
    fraction: f64,
    split: usize,
    seed: u64,
) -> Result<SplitResult, ModelError> {
    let (training, testing) = split_corpus(examples, fraction, seed);
    let started = Instant::now();
    let (model, stats) = train(kind, parser, worlds, &training, seed)?;
    let train_seconds = started.elapsed().as_secs_f64();
    let trials = testing
        .iter()
        .filter_map(|ex| test(&model, parser, worlds, ex))
        .collect();
    Ok(SplitResult {
        kind,
        fraction,
        split,
        train_seconds,
        stats,
        trials,
    })
}

/// A phrase whose grounding differs from its annotation: position in pre-order, label,
/// symbols missing, symbols extra.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    pub position: usize,
    pub label: String,
    pub missing: Vec<Symbol>,
    pub extra: Vec<Symbol>,
}

/// Every phrase of `ex` the model grounds differently from its annotation.
pub fn differences(
    model: &Model,
    parser: &Parser,
    worlds: &[CorpusWorld],
    ex: &Example,
) -> Vec<Difference> {
    let Some(world) = worlds.get(ex.world).map(CorpusWorld::grounding_world) else {
        return vec![];
    };
    let Some(tree) = parser.best(&ex.text, &world.names()) else {
        return vec![];
    };
    let inference = infer(model, &world, &tree);
    let mut nodes = Vec::new();
    crate::model::loglinear::preorder(&tree, &mut nodes);
    let mut out = Vec::new();
    for (k, (got, want)) in inference.phrases.iter().zip(&ex.phrases).enumerate() {
        let want: BTreeSet<Symbol> = want.iter().cloned().collect();
        if *got != want {
            out.push(Difference {
                position: k,
                label: nodes.get(k).map_or_else(String::new, |n| n.label.clone()),
                missing: want.difference(got).cloned().collect(),
                extra: got.difference(&want).cloned().collect(),
            });
        }
    }
    out
}

/// Grounds one instruction and compares every phrase with its annotation.
pub fn test(model: &Model, parser: &Parser, worlds: &[CorpusWorld], ex: &Example) -> Option<Trial> {
    let cw = worlds.get(ex.world)?;
    let world = cw.grounding_world();
    let parsed = parser.parse(&ex.text, &world.names());
    let tree = parsed.trees.first().map(ParseTree::simplified)?;
    if tree.bracketed() != ex.parse {
        return None;
    }
    let started = Instant::now();
    let inference = infer(model, &world, &tree);
    let seconds = started.elapsed().as_secs_f64();
    let gold: Vec<BTreeSet<Symbol>> = ex
        .phrases
        .iter()
        .map(|p| p.iter().cloned().collect())
        .collect();
    Some(Trial {
        objects: cw.object_count(),
        world: ex.world,
        root_correct: inference.phrases.first() == gold.first(),
        complete_correct: inference.phrases == gold,
        seconds,
        searched: inference.searched,
        complete_space: inference.complete,
    })
}

/// The full evaluation: every fraction, `splits` random splits each, both models.
pub fn run_all(
    parser: &Parser,
    worlds: &[CorpusWorld],
    examples: &[Example],
    fractions: &[f64],
    splits: usize,
    seed: u64,
    mut progress: impl FnMut(usize, usize, &SplitResult),
) -> Result<Vec<SplitResult>, ModelError> {
    let total = fractions.len() * splits * 2;
    let mut results = Vec::with_capacity(total);
    for &fraction in fractions {
        for split in 0..splits {
            for kind in [ModelKind::Adcg, ModelKind::Dcg] {
                let r = run_split(
                    kind,
                    parser,
                    worlds,
                    examples,
                    fraction,
                    split,
                    seed.wrapping_mul(1000).wrapping_add(split as u64),
                )?;
                progress(results.len() + 1, total, &r);
                results.push(r);
            }
        }
    }
    Ok(results)
}
