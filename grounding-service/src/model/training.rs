//! Training a model: maximum conditional log-likelihood with an L2 penalty, by L-BFGS, over
//! every phrase of the annotated instructions today's parser reads as the corpus does. Only
//! the offline tools train (`train`, `eval`), so this is behind the `tools` feature.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::features::{DIMENSION, features};
use super::keys::{SymbolKeys, WorldIndex};
use super::loglinear::{Model, ModelError, ModelKind, child_positions, preorder};
use super::space;
use super::view::NodeView;
use crate::corpus::align;
use crate::corpus::{CorpusWorld, Example};
use crate::parse::{ParseTree, Parser};
use crate::semantics::symbols::Symbol;

/// Training examples with identical features pooled: `(features, positives, negatives)`.
struct Pooled {
    rows: Vec<(Vec<u32>, f64, f64)>,
    l2: f64,
}

impl CostFunction for Pooled {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, w: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let mut loss = 0.5 * self.l2 * w.iter().map(|x| x * x).sum::<f64>();
        for (f, pos, neg) in &self.rows {
            let z: f64 = f.iter().map(|&i| w[i as usize]).sum();
            // log(1 + e^-z) and log(1 + e^z), computed stably.
            let softplus = |x: f64| if x > 30.0 { x } else { x.exp().ln_1p() };
            loss += pos * softplus(-z) + neg * softplus(z);
        }
        Ok(loss)
    }
}

impl Gradient for Pooled {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, w: &Vec<f64>) -> Result<Vec<f64>, argmin::core::Error> {
        let mut g: Vec<f64> = w.iter().map(|x| self.l2 * x).collect();
        for (f, pos, neg) in &self.rows {
            let z: f64 = f.iter().map(|&i| w[i as usize]).sum();
            let p = 1.0 / (1.0 + (-z).exp());
            let d = pos * (p - 1.0) + neg * p;
            for &i in f {
                g[i as usize] += d;
            }
        }
        Ok(g)
    }
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrainStats {
    pub instructions: usize,
    /// Instructions skipped because today's parser reads them so differently from the
    /// corpus that not even the whole sentence is one phrase of both.
    pub parse_mismatches: usize,
    /// Instructions today's parser reads differently, trained on the phrases both readings
    /// share (`corpus::align`).
    pub realigned: usize,
    pub factors: usize,
    pub pooled_rows: usize,
    /// Gold symbols outside the searched space (the model can never express them).
    pub unreachable: usize,
    pub iterations: u64,
}

/// The L2 penalty. Words are crossed with many observations, most of them noise for any one
/// word; a penalty this strong keeps the weights on the few a word's meaning rests on (on the
/// synthetic corpus at 80 %: ADCG 98.3 % root against 95.8 % at 0.1 and 96.2 % at 3).
const L2: f64 = 1.0;

/// Negative symbols sampled per phrase from the complete space when training the DCG.
const DCG_NEGATIVES: usize = 40;

/// Trains a model of `kind` on `examples`.
pub fn train(
    kind: ModelKind,
    parser: &Parser,
    worlds: &[CorpusWorld],
    examples: &[&Example],
    seed: u64,
) -> Result<(Model, TrainStats), ModelError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pooled: HashMap<Vec<u32>, (f64, f64)> = HashMap::new();
    let mut stats = TrainStats::default();
    for ex in examples {
        let Some(cw) = worlds.get(ex.world) else {
            continue;
        };
        let world = cw.grounding_world();
        let index = WorldIndex::new(&world);
        let parsed = parser.parse(&ex.text, &world.names());
        let Some(tree) = parsed.trees.first().map(ParseTree::simplified) else {
            stats.parse_mismatches += 1;
            continue;
        };
        // Annotations by today's parse: all of them when it is the stored one, else those
        // of the phrases both trees share.
        let stored: Vec<Option<&Vec<Symbol>>> = if tree.bracketed() == ex.parse {
            ex.phrases.iter().map(Some).collect()
        } else {
            match align::align(&tree, &ex.parse) {
                Ok(alignment) if alignment.first().is_some_and(Option::is_some) => {
                    stats.realigned += 1;
                    alignment
                        .iter()
                        .map(|a| a.and_then(|i| ex.phrases.get(i)))
                        .collect()
                }
                _ => {
                    stats.parse_mismatches += 1;
                    continue;
                }
            }
        };
        stats.instructions += 1;
        let complete = if kind == ModelKind::Dcg {
            space::complete(&world)
        } else {
            Vec::new()
        };
        let gold: Vec<Option<BTreeSet<Symbol>>> = stored
            .iter()
            .map(|p| p.map(|p| p.iter().cloned().collect()))
            .collect();
        let mut nodes = Vec::new();
        preorder(&tree, &mut nodes);
        let mut child_index = Vec::new();
        child_positions(&tree, &mut 0, &mut child_index);
        for (k, node) in nodes.iter().enumerate() {
            let Some(Some(truth)) = gold.get(k) else {
                continue;
            };
            // A phrase is weighed given its children's true groundings: all must be known.
            let Some(children) = child_index[k]
                .iter()
                .map(|&c| gold.get(c).and_then(Option::as_ref))
                .collect::<Option<Vec<&BTreeSet<Symbol>>>>()
            else {
                continue;
            };
            let view = NodeView::new(&world, node, &children);
            let mut candidates: BTreeSet<Symbol> =
                space::adaptive(&world, &view).into_iter().collect();
            if kind == ModelKind::Dcg && !complete.is_empty() {
                // Hard negatives: every word-level symbol, which the DCG weighs at every phrase.
                candidates.extend(
                    complete
                        .iter()
                        .filter(|s| {
                            !matches!(
                                s,
                                Symbol::Object { .. }
                                    | Symbol::Action { .. }
                                    | Symbol::Ambiguous { .. }
                                    | Symbol::Fact { .. }
                            )
                        })
                        .cloned(),
                );
                for _ in 0..DCG_NEGATIVES {
                    candidates.insert(complete[rng.random_range(0..complete.len())].clone());
                }
                candidates.extend(truth.iter().cloned());
            }
            stats.unreachable += truth.iter().filter(|s| !candidates.contains(s)).count();
            for s in &candidates {
                let mut f = features(&view, &SymbolKeys::new(&index, s), s);
                f.sort_unstable();
                let entry = pooled.entry(f).or_insert((0.0, 0.0));
                if truth.contains(s) {
                    entry.0 += 1.0;
                } else {
                    entry.1 += 1.0;
                }
                stats.factors += 1;
            }
        }
    }
    let mut rows: Vec<(Vec<u32>, f64, f64)> =
        pooled.into_iter().map(|(f, (p, n))| (f, p, n)).collect();
    // In a fixed order, so that the sums over rows, and so the trained weights, are the same
    // bit for bit from one run to the next (a HashMap's order is not).
    rows.sort_unstable_by(|a, b| a.0.cmp(&b.0));
    stats.pooled_rows = rows.len();
    let problem = Pooled { rows, l2: L2 };
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), 7);
    let result = Executor::new(problem, solver)
        .configure(|state| state.param(vec![0.0; DIMENSION]).max_iters(200))
        .run()
        .map_err(|e| ModelError::Training(e.to_string()))?;
    stats.iterations = result.state().get_iter();
    let weights = result
        .state()
        .get_best_param()
        .cloned()
        .ok_or_else(|| ModelError::Training("no parameters".into()))?;
    let weights = weights.into_iter().map(|w| w as f32).collect();
    let mut words = BTreeMap::new();
    for ex in examples {
        for w in crate::tokens::tokenize(&ex.text) {
            *words.entry(w).or_insert(0) += 1;
        }
    }
    Ok((
        Model {
            kind,
            weights,
            words,
            swapped_words: BTreeMap::new(),
        },
        stats,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corpus::format::read_dir;

    /// The shipped corpus's worlds and its first `n` instructions, and the shipped parser.
    fn shipped_examples(n: usize) -> (Vec<CorpusWorld>, Vec<Example>, Parser) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/corpus");
        let (worlds, mut examples) = read_dir(&dir).expect("the shipped corpus reads");
        examples.truncate(n);
        let parser = Parser::shipped().expect("the shipped grammar loads");
        (worlds, examples, parser)
    }

    /// An instruction whose stored parse differs from today's in a phrase is trained on the
    /// phrases both share; one whose whole sentence differs is skipped and counted.
    #[test]
    fn a_parse_that_differs_keeps_the_phrases_both_readings_share() {
        let (worlds, examples, parser) = shipped_examples(30);
        let all: Vec<&Example> = examples.iter().collect();
        let (_, intact) = train(ModelKind::Adcg, &parser, &worlds, &all, 1).expect("trains");
        assert_eq!(intact.instructions, 30);
        assert_eq!((intact.realigned, intact.parse_mismatches), (0, 0));
        // Relabel the first leaf of ten ("(VB go)" -> "(XX go)") and the root of five.
        let mut changed = examples.clone();
        for ex in &mut changed[..10] {
            let leaf = ex.parse[1..].find('(').map(|i| i + 1).expect("a child");
            let end = leaf + 1 + ex.parse[leaf + 1..].find(' ').expect("a label");
            ex.parse.replace_range(leaf + 1..end, "XX");
        }
        for ex in &mut changed[10..15] {
            let end = ex.parse.find(' ').expect("a label");
            ex.parse.replace_range(1..end, "XX");
        }
        let all: Vec<&Example> = changed.iter().collect();
        let (_, stats) = train(ModelKind::Adcg, &parser, &worlds, &all, 1).expect("trains");
        assert_eq!(stats.realigned, 10, "{stats:?}");
        assert_eq!(stats.parse_mismatches, 5, "{stats:?}");
        assert_eq!(stats.instructions, 25, "{stats:?}");
        // The relabelled phrase, and the one above it, go unsupervised; the rest train.
        let untouched: Vec<&Example> = changed[15..].iter().collect();
        let (_, alone) = train(ModelKind::Adcg, &parser, &worlds, &untouched, 1).expect("trains");
        assert!(
            stats.factors < intact.factors,
            "{stats:?} against {intact:?}"
        );
        assert!(stats.factors > alone.factors, "{stats:?} against {alone:?}");
    }

    /// Two trainings on the same examples give the same weights, bit for bit.
    #[test]
    fn training_is_reproducible_bit_for_bit() {
        let (worlds, examples, parser) = shipped_examples(40);
        let all: Vec<&Example> = examples.iter().collect();
        let (a, _) = train(ModelKind::Dcg, &parser, &worlds, &all, 1).expect("trains");
        let (b, _) = train(ModelKind::Dcg, &parser, &worlds, &all, 1).expect("trains");
        let bits = |m: &Model| m.weights.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
        assert!(a.weights.iter().any(|w| *w != 0.0), "trained to something");
        assert_eq!(bits(&a), bits(&b));
    }
}
