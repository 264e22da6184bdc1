//! CKY chart parsing with a beam: every span of the utterance gets, for each symbol, the best
//! few derivations; lexicon phrases may span several words; unary rules are closed per cell.

use std::collections::HashSet;

use super::grammar::{Grammar, Sym};
use super::tree::ParseTree;
use super::words::is_number;
use crate::lexicon::{Lexicon, Origin};

/// Log-weight of every lexical item: reading "light pole" as one noun beats reading it as an
/// adjective and a noun.
const LEAF_COST: f64 = -0.1;
/// What a word generated from WordNet costs more than a hand-written one, so that where both
/// read a span the fleet's own reading wins.
const GENERATED_COST: f64 = -0.05;

/// How an item was derived. Children are items of the chart's arena, whose ids never change,
/// so pruning a cell later cannot make a parent point at another derivation than the one it
/// was scored with.
#[derive(Debug, Clone, Copy)]
enum Back {
    /// A lexicon reading: index into the chart's `lexical` list.
    Lex(usize),
    Unary(usize),
    Binary {
        split: usize,
        left: usize,
        right: usize,
    },
}

#[derive(Debug, Clone, Copy)]
struct Item {
    sym: Sym,
    score: f64,
    back: Back,
}

/// The words a lexical item covers and what they mean.
#[derive(Debug, Clone)]
struct Lexical {
    words: String,
    sense: String,
}

struct Chart {
    n: usize,
    symbols: usize,
    /// `cells[(i * (n + 1) + j) * symbols + sym]`: the kept derivations of `sym` over words
    /// `i..j`, best first, as ids into `items`.
    cells: Vec<Vec<usize>>,
    /// Every kept derivation; an id stays valid for the whole parse.
    items: Vec<Item>,
    lexical: Vec<Lexical>,
}

impl Chart {
    fn at(&self, i: usize, j: usize, sym: Sym) -> &[usize] {
        &self.cells[(i * (self.n + 1) + j) * self.symbols + sym]
    }

    fn score(&self, id: usize) -> f64 {
        self.items[id].score
    }

    /// Keeps the best `beam` of `candidates` for `sym` over `i..j`, with what the cell holds.
    fn keep(
        &mut self,
        i: usize,
        j: usize,
        sym: Sym,
        mut candidates: Vec<(f64, Back)>,
        beam: usize,
    ) {
        if candidates.is_empty() {
            return;
        }
        candidates.sort_by(|a, b| b.0.total_cmp(&a.0));
        candidates.truncate(beam);
        for (score, back) in candidates {
            self.items.push(Item { sym, score, back });
            let id = self.items.len() - 1;
            let at = (i * (self.n + 1) + j) * self.symbols + sym;
            self.cells[at].push(id);
        }
        let at = (i * (self.n + 1) + j) * self.symbols + sym;
        let mut cell = std::mem::take(&mut self.cells[at]);
        cell.sort_by(|&a, &b| self.items[b].score.total_cmp(&self.items[a].score));
        cell.truncate(beam);
        self.cells[at] = cell;
    }

    fn lexical(&mut self, words: String, sense: String) -> Back {
        self.lexical.push(Lexical { words, sense });
        Back::Lex(self.lexical.len() - 1)
    }
}

/// Parses `words` and returns up to `n_best` trees of the whole utterance, best first.
pub fn parse(
    grammar: &Grammar,
    lexicon: &Lexicon,
    names: &[Vec<String>],
    words: &[String],
    beam: usize,
    n_best: usize,
) -> Vec<ParseTree> {
    let n = words.len();
    if n == 0 {
        return Vec::new();
    }
    let symbols = grammar.len();
    let mut chart = Chart {
        n,
        symbols,
        cells: vec![Vec::new(); (n + 1) * (n + 1) * symbols],
        items: Vec::new(),
        lexical: Vec::new(),
    };
    let longest = lexicon
        .longest_phrase()
        .max(names.iter().map(Vec::len).max().unwrap_or(1));
    let nnp = grammar.symbol("NNP");
    for len in 1..=n {
        for i in 0..=n - len {
            let j = i + len;
            let mut candidates: Vec<Vec<(f64, Back)>> = vec![Vec::new(); symbols];
            if len <= longest {
                let span = &words[i..j];
                for entry in lexicon.lookup(span) {
                    if let Some(tag) = grammar.symbol(&entry.tag) {
                        let back = chart.lexical(span.join(" "), entry.sense.clone());
                        let generated = if entry.origin == Origin::WordNet {
                            GENERATED_COST
                        } else {
                            0.0
                        };
                        candidates[tag].push((LEAF_COST + generated, back));
                    }
                }
                // A number is a cardinal whose sense is its value: "move 2.5 meters".
                if let (1, Some(cd)) = (len, grammar.symbol("CD"))
                    && is_number(&span[0])
                {
                    let back = chart.lexical(span[0].clone(), span[0].clone());
                    candidates[cd].push((LEAF_COST, back));
                }
                if let Some(nnp) = nnp
                    && names.iter().any(|name| name.as_slice() == span)
                {
                    let back = chart.lexical(span.join(" "), span.join(" "));
                    candidates[nnp].push((0.0, back));
                }
            }
            for split in i + 1..j {
                for &(lhs, left, right, weight) in &grammar.binary {
                    let (ls, rs) = (chart.at(i, split, left), chart.at(split, j, right));
                    for &l in ls {
                        for &r in rs {
                            candidates[lhs].push((
                                weight + chart.score(l) + chart.score(r),
                                Back::Binary {
                                    split,
                                    left: l,
                                    right: r,
                                },
                            ));
                        }
                    }
                }
            }
            for (sym, c) in candidates.into_iter().enumerate() {
                chart.keep(i, j, sym, c, beam);
            }
            close_unary(grammar, &mut chart, i, j, beam);
        }
    }
    chart
        .at(0, n, grammar.root)
        .iter()
        .take(n_best)
        .map(|&id| build(grammar, &chart, 0, n, id))
        .collect()
}

/// Applies unary rules within one cell until nothing changes (bounded, for cycles).
fn close_unary(grammar: &Grammar, chart: &mut Chart, i: usize, j: usize, beam: usize) {
    let mut done: HashSet<(Sym, usize)> = HashSet::new();
    for _ in 0..8 {
        let mut changed = false;
        for &(lhs, child, weight) in &grammar.unary {
            let fresh: Vec<(f64, Back)> = chart
                .at(i, j, child)
                .iter()
                .filter(|&&id| done.insert((lhs, id)))
                .map(|&id| (weight + chart.score(id), Back::Unary(id)))
                .collect();
            if fresh.is_empty() {
                continue;
            }
            let before: Vec<usize> = chart.at(i, j, lhs).to_vec();
            chart.keep(i, j, lhs, fresh, beam);
            changed |= chart.at(i, j, lhs) != before.as_slice();
        }
        if !changed {
            break;
        }
    }
}

fn build(grammar: &Grammar, chart: &Chart, i: usize, j: usize, id: usize) -> ParseTree {
    let item = chart.items[id];
    let label = grammar.name(item.sym).to_string();
    match item.back {
        Back::Lex(x) => {
            let lex = &chart.lexical[x];
            ParseTree::leaf(
                label,
                lex.words.clone(),
                lex.sense.clone(),
                (i, j),
                item.score,
            )
        }
        Back::Unary(child) => ParseTree::node(
            label,
            vec![build(grammar, chart, i, j, child)],
            (i, j),
            item.score,
        ),
        Back::Binary { split, left, right } => ParseTree::node(
            label,
            vec![
                build(grammar, chart, i, split, left),
                build(grammar, chart, split, j, right),
            ],
            (i, j),
            item.score,
        ),
    }
}
