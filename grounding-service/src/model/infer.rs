//! Inference: bottom-up over the parse tree, each phrase keeping a beam of its best
//! groundings given its children's (Equation 1 of the paper).

use std::collections::BTreeSet;

use super::features::{SIGNATURES, base_features, signature, specific_features};
use super::keys::{FastMap, SymbolKeys, WorldIndex, fingerprint};
use super::loglinear::preorder;
use super::loglinear::{Model, ModelKind};
use super::space;
use super::view::NodeView;
use crate::generation::proactive::{Deps, LookupTable, phrase_key};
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
    let index = WorldIndex::new(world);
    let prepared = match model.kind {
        ModelKind::Dcg => Some(Prepared::new(&index, space::complete(world))),
        ModelKind::Adcg => None,
    };
    let complete = prepared
        .as_ref()
        .map_or_else(|| space::complete_len(world), |p| p.symbols.len());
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
        prepared: prepared.as_ref(),
        searched: 0,
        phrases: 0,
        shared: Vec::new(),
        generation: 0,
        prints: Vec::new(),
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

/// The complete space, keyed once per utterance, with the slot each symbol's base score is
/// shared in: symbols of one kind and attribute share their base features.
struct Prepared {
    symbols: Vec<Symbol>,
    keys: Vec<SymbolKeys>,
    slots: Vec<usize>,
    slot_count: usize,
}

impl Prepared {
    fn new(index: &WorldIndex, symbols: Vec<Symbol>) -> Self {
        let mut keys: Vec<SymbolKeys> = Vec::with_capacity(symbols.len());
        for (i, s) in symbols.iter().enumerate() {
            // Actions come in runs that differ only by relation, which keys leave out.
            let same_as_previous = i > 0
                && matches!(
                    (&symbols[i - 1], s),
                    (
                        Symbol::Action { action: a, target: t, .. },
                        Symbol::Action { action: b, target: u, .. },
                    ) if a == b && t == u
                );
            let k = match keys.last() {
                Some(previous) if same_as_previous => previous.clone(),
                _ => SymbolKeys::new(index, s),
            };
            keys.push(k);
        }
        let mut slot_of: FastMap<(u64, u64, u64), usize> = FastMap::default();
        let slots = keys
            .iter()
            .map(|k| {
                let next = slot_of.len();
                *slot_of
                    .entry((k.kind, k.attr, k.attr_plain))
                    .or_insert(next)
            })
            .collect();
        Self {
            symbols,
            keys,
            slots,
            slot_count: slot_of.len(),
        }
    }
}

/// The table and, for every phrase in pre-order, its key and dependencies.
struct Lookup<'t> {
    table: &'t mut LookupTable,
    phrases: Vec<(u64, Deps)>,
}

/// One inference's state.
struct Run<'a> {
    lookup: Option<Lookup<'a>>,
    /// Pre-order position of the phrase being grounded.
    next: usize,
    model: &'a Model,
    index: &'a WorldIndex<'a>,
    prepared: Option<&'a Prepared>,
    searched: usize,
    phrases: usize,
    /// Logits of the current phrase by `(slot, in_union, signature)`, stamped with the
    /// generation (one per phrase) they were computed in.
    shared: Vec<(u32, f64)>,
    generation: u32,
    /// Fingerprints of the complete space's symbols, computed when first needed; 0 until then.
    prints: Vec<u64>,
    buffer: Vec<u32>,
}

/// A phrase's decisions over its candidate symbols.
struct Decision<'s> {
    grounding: BTreeSet<Symbol>,
    score: f64,
    /// The decision closest to a coin toss, for the runner-up hypothesis.
    doubt: Option<(f64, &'s Symbol, bool)>,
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
            let view = NodeView::new(self.index.world, node, &sets);
            let adaptive;
            let decision = match self.prepared {
                Some(prepared) => self.weigh_complete(&view, prepared),
                None => {
                    adaptive = space::adaptive(self.index.world, &view);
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
            if let Some((confidence, s, on)) = doubt {
                let mut alternative = grounding.clone();
                if on {
                    alternative.remove(s);
                } else {
                    alternative.insert(s.clone());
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

    /// The DCG: every symbol of the complete space. Symbols of one kind and attribute whose
    /// signatures agree share a logit, computed once per phrase.
    fn weigh_complete<'s>(&mut self, view: &NodeView, prepared: &'s Prepared) -> Decision<'s> {
        let size = prepared.slot_count * 2 * SIGNATURES;
        if self.shared.len() != size {
            self.shared = vec![(0, 0.0); size];
        }
        self.generation += 1;
        let generation = self.generation;
        if self.prints.len() != prepared.symbols.len() {
            self.prints = vec![0; prepared.symbols.len()];
        }
        let mut decision = Decision::new();
        for (i, ((s, k), &slot)) in prepared
            .symbols
            .iter()
            .zip(&prepared.keys)
            .zip(&prepared.slots)
            .enumerate()
        {
            let prints = &mut self.prints;
            let in_union = view.contains_with(k, s, || {
                if prints[i] == 0 {
                    prints[i] = fingerprint(s);
                }
                prints[i]
            });
            let logit = match signature(view, k, s) {
                Some(sig) => {
                    let at = (slot * 2 + usize::from(in_union)) * SIGNATURES + usize::from(sig);
                    let (stamp, logit) = self.shared[at];
                    if stamp == generation {
                        logit
                    } else {
                        let logit = self.logit(view, k, s, in_union);
                        self.shared[at] = (generation, logit);
                        logit
                    }
                }
                None => self.logit(view, k, s, in_union),
            };
            decision.add(s, logit);
        }
        self.searched += prepared.symbols.len();
        decision
    }

    fn logit(&mut self, view: &NodeView, k: &SymbolKeys, s: &Symbol, in_union: bool) -> f64 {
        self.buffer.clear();
        base_features(view, k, in_union, &mut self.buffer);
        specific_features(view, k, s, in_union, &mut self.buffer);
        self.model.logit(&self.buffer)
    }

    /// The ADCG: only the symbols built from what the phrase and its children expressed.
    fn weigh_adaptive<'s>(&mut self, view: &NodeView, symbols: &'s [Symbol]) -> Decision<'s> {
        let mut decision = Decision::new();
        for s in symbols {
            let k = SymbolKeys::new(self.index, s);
            let in_union = view.contains(&k, s);
            let logit = self.logit(view, &k, s, in_union);
            decision.add(s, logit);
        }
        self.searched += symbols.len();
        decision
    }
}

fn subtree_size(t: &ParseTree) -> usize {
    1 + t.children.iter().map(subtree_size).sum::<usize>()
}

impl<'s> Decision<'s> {
    fn new() -> Self {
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

    fn add(&mut self, s: &'s Symbol, logit: f64) {
        let (on, confidence, log_confidence) = self.confidence(logit);
        self.score += log_confidence;
        if on {
            self.grounding.insert(s.clone());
        }
        if self.doubt.is_none_or(|(c, _, _)| confidence < c) {
            self.doubt = Some((confidence, s, on));
        }
    }
}
