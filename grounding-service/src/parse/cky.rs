//! CKY chart parsing with a beam: every span of the utterance gets, for each symbol, the best
//! few derivations; lexicon phrases may span several words; unary rules are closed per cell.

use std::collections::HashSet;

use super::grammar::{Grammar, Sym};
use super::tree::ParseTree;
use crate::lexicon::Lexicon;

/// Log-weight of every lexical item: reading "light pole" as one noun beats reading it as an
/// adjective and a noun.
const LEAF_COST: f64 = -0.1;

#[derive(Debug, Clone, Copy)]
enum Back {
    /// A lexicon reading: index into the chart's `lexical` list.
    Lex(usize),
    Unary {
        child: Sym,
        index: usize,
    },
    Binary {
        split: usize,
        left: Sym,
        li: usize,
        right: Sym,
        ri: usize,
    },
}

#[derive(Debug, Clone, Copy)]
struct Item {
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
    /// `cells[(i * (n + 1) + j) * symbols + sym]`: derivations of `sym` over words `i..j`.
    cells: Vec<Vec<Item>>,
    lexical: Vec<Lexical>,
}

impl Chart {
    fn at(&self, i: usize, j: usize, sym: Sym) -> &[Item] {
        &self.cells[(i * (self.n + 1) + j) * self.symbols + sym]
    }

    fn at_mut(&mut self, i: usize, j: usize, sym: Sym) -> &mut Vec<Item> {
        &mut self.cells[(i * (self.n + 1) + j) * self.symbols + sym]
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
        lexical: Vec::new(),
    };
    let longest = lexicon
        .longest_phrase()
        .max(names.iter().map(Vec::len).max().unwrap_or(1));
    let nnp = grammar.symbol("NNP");
    for len in 1..=n {
        for i in 0..=n - len {
            let j = i + len;
            if len <= longest {
                let span = &words[i..j];
                for entry in lexicon.lookup(span) {
                    if let Some(tag) = grammar.symbol(&entry.tag) {
                        chart.lexical.push(Lexical {
                            words: span.join(" "),
                            sense: entry.sense.clone(),
                        });
                        let back = Back::Lex(chart.lexical.len() - 1);
                        chart.at_mut(i, j, tag).push(Item {
                            score: LEAF_COST,
                            back,
                        });
                    }
                }
                if let Some(nnp) = nnp
                    && names.iter().any(|name| name.as_slice() == span)
                {
                    chart.lexical.push(Lexical {
                        words: span.join(" "),
                        sense: span.join(" "),
                    });
                    let back = Back::Lex(chart.lexical.len() - 1);
                    chart.at_mut(i, j, nnp).push(Item { score: 0.0, back });
                }
            }
            for split in i + 1..j {
                for &(lhs, left, right, weight) in &grammar.binary {
                    let (ls, rs) = (chart.at(i, split, left), chart.at(split, j, right));
                    if ls.is_empty() || rs.is_empty() {
                        continue;
                    }
                    let mut new = Vec::new();
                    for (li, l) in ls.iter().enumerate() {
                        for (ri, r) in rs.iter().enumerate() {
                            new.push(Item {
                                score: weight + l.score + r.score,
                                back: Back::Binary {
                                    split,
                                    left,
                                    li,
                                    right,
                                    ri,
                                },
                            });
                        }
                    }
                    chart.at_mut(i, j, lhs).extend(new);
                }
            }
            for sym in 0..symbols {
                prune(chart.at_mut(i, j, sym), beam);
            }
            close_unary(grammar, &mut chart, i, j, beam);
        }
    }
    let roots = chart.at(0, n, grammar.root);
    roots
        .iter()
        .take(n_best)
        .enumerate()
        .map(|(k, _)| build(grammar, &chart, 0, n, grammar.root, k))
        .collect()
}

fn prune(items: &mut Vec<Item>, beam: usize) {
    items.sort_by(|a, b| b.score.total_cmp(&a.score));
    items.truncate(beam);
}

/// Applies unary rules within one cell until nothing changes (bounded, for cycles).
fn close_unary(grammar: &Grammar, chart: &mut Chart, i: usize, j: usize, beam: usize) {
    let mut done: HashSet<(Sym, Sym, usize)> = HashSet::new();
    for _ in 0..8 {
        let mut changed = false;
        for &(lhs, child, weight) in &grammar.unary {
            let children: Vec<(usize, f64)> = chart
                .at(i, j, child)
                .iter()
                .enumerate()
                .map(|(k, it)| (k, it.score))
                .collect();
            for (index, score) in children {
                if !done.insert((lhs, child, index)) {
                    continue;
                }
                let items = chart.at_mut(i, j, lhs);
                let candidate = Item {
                    score: weight + score,
                    back: Back::Unary { child, index },
                };
                if items.len() < beam || items.last().is_some_and(|w| w.score < candidate.score) {
                    items.push(candidate);
                    prune(items, beam);
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
}

fn build(grammar: &Grammar, chart: &Chart, i: usize, j: usize, sym: Sym, k: usize) -> ParseTree {
    let item = chart.at(i, j, sym)[k];
    let label = grammar.name(sym).to_string();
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
        Back::Unary { child, index } => ParseTree::node(
            label,
            vec![build(grammar, chart, i, j, child, index)],
            (i, j),
            item.score,
        ),
        Back::Binary {
            split,
            left,
            li,
            right,
            ri,
        } => ParseTree::node(
            label,
            vec![
                build(grammar, chart, i, split, left, li),
                build(grammar, chart, split, j, right, ri),
            ],
            (i, j),
            item.score,
        ),
    }
}
