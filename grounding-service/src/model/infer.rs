//! Inference: bottom-up over the parse tree, each phrase keeping a beam of its best
//! groundings given its children's (Equation 1 of the paper).

use std::collections::BTreeSet;

use super::features::features;
use super::loglinear::{Model, ModelKind};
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

struct Beam {
    hyps: Vec<Hyp>,
    children: Vec<Beam>,
}

pub fn infer(model: &Model, world: &GroundingWorld, tree: &ParseTree) -> Inference {
    let complete = space::complete(world);
    let mut searched = 0;
    let mut phrases_count = 0;
    let beam = ground(
        model,
        world,
        tree,
        &complete,
        &mut searched,
        &mut phrases_count,
    );
    let mut phrases = Vec::new();
    let score = beam.hyps.first().map_or(f64::NEG_INFINITY, |h| h.score);
    collect(&beam, 0, &mut phrases);
    Inference {
        phrases,
        score,
        searched,
        complete: complete.len() * phrases_count,
    }
}

fn collect(beam: &Beam, k: usize, out: &mut Vec<BTreeSet<Symbol>>) {
    let Some(h) = beam.hyps.get(k) else { return };
    out.push(h.grounding.clone());
    for (child, &choice) in beam.children.iter().zip(&h.children) {
        collect(child, choice, out);
    }
}

fn ground(
    model: &Model,
    world: &GroundingWorld,
    node: &ParseTree,
    complete: &[Symbol],
    searched: &mut usize,
    phrases: &mut usize,
) -> Beam {
    *phrases += 1;
    let children: Vec<Beam> = node
        .children
        .iter()
        .map(|c| ground(model, world, c, complete, searched, phrases))
        .collect();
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
        let view = NodeView::new(world, node, &sets);
        let adaptive;
        let candidates: &[Symbol] = match model.kind {
            ModelKind::Dcg => complete,
            ModelKind::Adcg => {
                adaptive = space::adaptive(world, &view);
                &adaptive
            }
        };
        *searched += candidates.len();
        let mut grounding = BTreeSet::new();
        let mut score = child_score;
        // The decision closest to a coin toss, for the runner-up hypothesis.
        let mut doubt: Option<(f64, &Symbol, bool)> = None;
        for s in candidates {
            let p = model.probability(&features(world, &view, s));
            let on = p > 0.5;
            let confidence = if on { p } else { 1.0 - p };
            score += confidence.max(1e-12).ln();
            if on {
                grounding.insert(s.clone());
            }
            if doubt.is_none_or(|(c, _, _)| confidence < c) {
                doubt = Some((confidence, s, on));
            }
        }
        if let Some((confidence, s, on)) = doubt {
            let mut alternative = grounding.clone();
            if on {
                alternative.remove(s);
            } else {
                alternative.insert(s.clone());
            }
            let alt_score = score - confidence.max(1e-12).ln() + (1.0 - confidence).max(1e-12).ln();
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
