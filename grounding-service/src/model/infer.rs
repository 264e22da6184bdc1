//! Inference: bottom-up over the parse tree, each phrase keeping a beam of its best
//! groundings given its children's (Equation 1 of the paper).

use std::collections::BTreeSet;

use super::complete::CompleteSpace;
use super::features::{base_features, specific_features};
use super::keys::{SymbolKeys, WorldIndex};
use super::loglinear::preorder;
use super::loglinear::{Model, ModelKind};
use super::proactive::{Deps, LookupTable, phrase_key};
use super::space;
use super::view::NodeView;
use crate::parse::ParseTree;
use crate::semantics::symbols::Symbol;
use crate::semantics::world::GroundingWorld;

/// Groundings kept per phrase.
pub const BEAM: usize = 2;

#[derive(Debug, Clone, PartialEq)]
pub struct Inference {
    /// The grounding of every phrase, in pre-order.
    pub phrases: Vec<BTreeSet<Symbol>>,
    /// Log-probability of the whole assignment.
    pub score: f64,
    /// Factors evaluated (symbols searched, summed over phrases and beam combinations).
    pub searched: usize,
    /// Size of the complete space times the number of phrases (what a DCG searches).
    pub complete: usize,
}

#[derive(Clone)]
struct Hyp {
    score: f64,
    grounding: BTreeSet<Symbol>,
    /// Which hypothesis of each child this one builds on.
    children: Vec<usize>,
}

/// A phrase's best groundings and, for each, those of its children: what the lookup table
/// stores of a phrase.
#[derive(Clone)]
pub struct Beam {
    hyps: Vec<Hyp>,
    children: Vec<Beam>,
}

impl Beam {
    /// The best grounding of the phrase itself and its log-probability.
    pub(crate) fn root(&self) -> Option<(&BTreeSet<Symbol>, f64)> {
        self.hyps.first().map(|h| (&h.grounding, h.score))
    }
}

pub fn infer(model: &Model, world: &GroundingWorld, tree: &ParseTree) -> Inference {
    infer_with(model, world, tree, None)
}

/// [`infer`], taking the groundings of phrases found in `table` instead of searching them,
/// and storing those it searched. The table must have observed `world`.
pub fn infer_with(
    model: &Model,
    world: &GroundingWorld,
    tree: &ParseTree,
    table: Option<&mut LookupTable>,
) -> Inference {
    run(model, world, tree, table, false)
}

/// `listed`: the DCG weighs every symbol on its own (to test the products' weighing).
fn run(
    model: &Model,
    world: &GroundingWorld,
    tree: &ParseTree,
    table: Option<&mut LookupTable>,
    listed: bool,
) -> Inference {
    let index = WorldIndex::new(world);
    let mut complete_space = match model.kind {
        ModelKind::Dcg if listed => Some(CompleteSpace::listed(&index)),
        ModelKind::Dcg => Some(CompleteSpace::new(&index)),
        ModelKind::Adcg => None,
    };
    let complete = complete_space
        .as_ref()
        .map_or_else(|| space::complete_len(world), |p| p.len);
    let lookup = table.map(|table| {
        let mut nodes = Vec::new();
        preorder(tree, &mut nodes);
        let phrases = nodes
            .iter()
            .map(|n| (phrase_key(n), Deps::of(model.kind, n)))
            .collect();
        Lookup { table, phrases }
    });
    let mut run = Run {
        lookup,
        next: 0,
        model,
        index: &index,
        complete: complete_space.as_mut(),
        searched: 0,
        phrases: 0,
        shared: Vec::new(),
        generation: 0,
        buffer: Vec::with_capacity(32),
    };
    let beam = run.ground(tree);
    let mut phrases = Vec::new();
    let score = beam.hyps.first().map_or(f64::NEG_INFINITY, |h| h.score);
    collect(&beam, 0, &mut phrases);
    Inference {
        phrases,
        score,
        searched: run.searched,
        complete: complete * run.phrases,
    }
}

fn collect(beam: &Beam, k: usize, out: &mut Vec<BTreeSet<Symbol>>) {
    let Some(h) = beam.hyps.get(k) else { return };
    out.push(h.grounding.clone());
    for (child, &choice) in beam.children.iter().zip(&h.children) {
        collect(child, choice, out);
    }
}

/// The table and, for every phrase in pre-order, its key and dependencies.
struct Lookup<'t> {
    table: &'t mut LookupTable,
    phrases: Vec<(u64, Deps)>,
}

/// One inference's state.
pub(super) struct Run<'a> {
    lookup: Option<Lookup<'a>>,
    /// Pre-order position of the phrase being grounded.
    next: usize,
    model: &'a Model,
    pub(super) index: &'a WorldIndex<'a>,
    /// The DCG's complete space; `None` for the ADCG.
    complete: Option<&'a mut CompleteSpace>,
    pub(super) searched: usize,
    phrases: usize,
    /// Logits of the current phrase by `(slot, in_union, signature)`, stamped with the
    /// generation (one per phrase) they were computed in.
    pub(super) shared: Vec<(u32, f64)>,
    pub(super) generation: u32,
    buffer: Vec<u32>,
}

/// A phrase's decisions over its candidate symbols.
pub(super) struct Decision {
    pub(super) grounding: BTreeSet<Symbol>,
    score: f64,
    /// The decision closest to a coin toss, for the runner-up hypothesis: the first such in
    /// the space's order, as `(confidence, position, symbol, expressed)`.
    doubt: Option<(f64, usize, Symbol, bool)>,
    /// `(logit, p, confidence, ln confidence)`, direct-mapped by the logit's bits.
    memo: [(f64, f64, f64, f64); MEMO],
}

const MEMO: usize = 256;

impl Run<'_> {
    fn ground(&mut self, node: &ParseTree) -> Beam {
        let position = self.next;
        let size = subtree_size(node);
        if let Some(lookup) = &mut self.lookup
            && let Some((key, deps)) = lookup.phrases.get(position)
            && let Some(beam) = lookup.table.get(*key, deps)
        {
            self.next += size;
            self.phrases += size;
            return beam;
        }
        self.next += 1;
        let beam = self.search(node);
        if let Some(lookup) = &mut self.lookup
            && let Some((key, deps)) = lookup.phrases.get(position)
        {
            lookup.table.put(*key, deps, beam.clone());
        }
        beam
    }

    fn search(&mut self, node: &ParseTree) -> Beam {
        self.phrases += 1;
        let children: Vec<Beam> = node.children.iter().map(|c| self.ground(c)).collect();
        // Combinations of the children's hypotheses, best first, at most BEAM.
        let mut combos: Vec<(f64, Vec<usize>)> = vec![(0.0, Vec::new())];
        for child in &children {
            let mut next = Vec::new();
            for (score, choice) in &combos {
                for (k, h) in child.hyps.iter().enumerate() {
                    let mut c = choice.clone();
                    c.push(k);
                    next.push((score + h.score, c));
                }
            }
            next.sort_by(|a, b| b.0.total_cmp(&a.0));
            next.truncate(BEAM);
            combos = next;
        }
        let mut hyps = Vec::new();
        for (child_score, choice) in combos {
            let sets: Vec<&BTreeSet<Symbol>> = children
                .iter()
                .zip(&choice)
                .map(|(b, &k)| &b.hyps[k].grounding)
                .collect();
            let mut view = NodeView::new(self.index.world, node, &sets);
            view.swap_words(&self.model.swapped_words);
            let decision = match self.complete.take() {
                Some(complete) => {
                    let decision = self.weigh_complete(&view, complete);
                    self.complete = Some(complete);
                    decision
                }
                None => {
                    let adaptive = space::adaptive(self.index.world, &view);
                    self.weigh_adaptive(&view, &adaptive)
                }
            };
            let Decision {
                grounding,
                score,
                doubt,
                ..
            } = decision;
            let score = score + child_score;
            if let Some((confidence, _, s, on)) = doubt {
                let mut alternative = grounding.clone();
                if on {
                    alternative.remove(&s);
                } else {
                    alternative.insert(s);
                }
                let alt_score =
                    score - confidence.max(1e-12).ln() + (1.0 - confidence).max(1e-12).ln();
                hyps.push(Hyp {
                    score: alt_score,
                    grounding: alternative,
                    children: choice.clone(),
                });
            }
            hyps.push(Hyp {
                score,
                grounding,
                children: choice,
            });
        }
        hyps.sort_by(|a, b| b.score.total_cmp(&a.score));
        hyps.truncate(BEAM);
        Beam { hyps, children }
    }

    pub(super) fn logit(
        &mut self,
        view: &NodeView,
        k: &SymbolKeys,
        s: &Symbol,
        in_union: bool,
    ) -> f64 {
        self.buffer.clear();
        base_features(view, k, in_union, &mut self.buffer);
        specific_features(view, k, s, in_union, &mut self.buffer);
        self.model.logit(&self.buffer)
    }

    /// The ADCG: only the symbols built from what the phrase and its children expressed.
    fn weigh_adaptive(&mut self, view: &NodeView, symbols: &[Symbol]) -> Decision {
        let mut decision = Decision::new();
        for (position, s) in symbols.iter().enumerate() {
            let k = SymbolKeys::new(self.index, s);
            let in_union = view.contains(&k, s);
            let logit = self.logit(view, &k, s, in_union);
            decision.add(position, s, logit);
        }
        self.searched += symbols.len();
        decision
    }
}

fn subtree_size(t: &ParseTree) -> usize {
    1 + t.children.iter().map(subtree_size).sum::<usize>()
}

impl Decision {
    pub(super) fn new() -> Self {
        Self {
            grounding: BTreeSet::new(),
            score: 0.0,
            doubt: None,
            memo: [(f64::NAN, 0.0, 0.0, 0.0); MEMO],
        }
    }

    /// The probability of the decision a logit makes, and its log. Symbols sharing their
    /// features share their logit, so a small memo saves most of the `exp` and `ln`.
    fn confidence(&mut self, logit: f64) -> (bool, f64, f64) {
        let bits = logit.to_bits();
        let slot = &mut self.memo[((bits ^ (bits >> 29)) as usize) % MEMO];
        if slot.0.to_bits() == bits {
            return (slot.1 > 0.5, slot.2, slot.3);
        }
        let p = 1.0 / (1.0 + (-logit).exp());
        let confidence = if p > 0.5 { p } else { 1.0 - p };
        let log = confidence.max(1e-12).ln();
        *slot = (logit, p, confidence, log);
        (p > 0.5, confidence, log)
    }

    /// Decides one symbol at `position` in the space's order.
    pub(super) fn add(&mut self, position: usize, s: &Symbol, logit: f64) {
        let (on, _, log) = self.confidence(logit);
        self.score += log;
        if on {
            self.grounding.insert(s.clone());
        }
        self.consider(position, logit, || s.clone());
    }

    /// Decides `count` symbols sharing `logit` (the caller lists them if expressed);
    /// returns whether they are.
    pub(super) fn add_many(&mut self, count: usize, logit: f64) -> bool {
        let (on, _, log) = self.confidence(logit);
        self.score += log * count as f64;
        on
    }

    /// Keeps the symbol at `position` as the runner-up's flip if its decision is the least
    /// sure so far, the earliest among equals.
    pub(super) fn consider(
        &mut self,
        position: usize,
        logit: f64,
        symbol: impl FnOnce() -> Symbol,
    ) {
        let (on, confidence, _) = self.confidence(logit);
        let better = self
            .doubt
            .as_ref()
            .is_none_or(|(c, p, _, _)| confidence < *c || (confidence == *c && position < *p));
        if better {
            self.doubt = Some((confidence, position, symbol(), on));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corpus::format::{read_dir, shipped_dir};
    use crate::model::SHIPPED_DCG;
    use crate::parse::Parser;

    #[test]
    fn weighing_the_products_by_combination_decides_as_one_by_one() {
        let (worlds, examples) = read_dir(&shipped_dir()).unwrap();
        let parser = Parser::shipped().unwrap();
        let model = Model::from_bytes(SHIPPED_DCG).unwrap();
        let mut declaratives = 0;
        for ex in examples.iter().step_by(9) {
            let world = worlds[ex.world].grounding_world();
            let Some(tree) = parser.best(&ex.text, &world.names()) else {
                continue;
            };
            declaratives += usize::from(tree.label == "DECL");
            let fast = run(&model, &world, &tree, None, false);
            let slow = run(&model, &world, &tree, None, true);
            assert_eq!(fast.phrases, slow.phrases, "{}", ex.text);
            let tolerance = 1e-9 * slow.score.abs().max(1.0);
            assert!((fast.score - slow.score).abs() <= tolerance, "{}", ex.text);
            assert_eq!(fast.searched, slow.searched);
        }
        assert!(declaratives > 3, "facts in the union are exercised");
    }

    #[test]
    fn the_complete_space_lists_what_space_complete_lists() {
        let (worlds, _) = read_dir(&shipped_dir()).unwrap();
        for cw in worlds.iter().step_by(40) {
            let world = cw.grounding_world();
            let index = WorldIndex::new(&world);
            let expected = space::complete(&world);
            assert_eq!(CompleteSpace::new(&index).symbols(), expected);
            assert_eq!(CompleteSpace::new(&index).len, expected.len());
            assert_eq!(CompleteSpace::listed(&index).symbols(), expected);
        }
    }
}
