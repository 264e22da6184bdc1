//! The phrase book: every noun phrase the grammar derives within a depth limit, generated
//! bottom-up from the parser's own grammar and lexicon (paper §3.2.4), once per grammar.
//!
//! Object-class nouns are left as slots: the first is the phrase's head ("the leftmost
//! `$`"), a second a landmark ("… behind the `$`"), so one book serves every world; a world
//! fills the slots with the classes it has. Each word sense appears by its first word in the
//! lexicon. A phrase is kept only if the parser reads its words back as the same tree, so
//! whatever the robot asks, the operator can answer with those very words.

use std::collections::HashSet;

use crate::lexicon::is_class_noun;
use crate::parse::grammar::{Grammar, Sym};
use crate::parse::{ParseTree, Parser};
pub use crate::semantics::interpret::words_of;

/// How far generation goes.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Rules less likely than this (their log-weight) are left out: "leftmost cone" without
    /// its article reads, but no one needs to be asked it.
    pub min_rule_weight: f64,
    /// Height of the grammar derivation (preterminals are 1).
    pub height: usize,
    /// Words (lexicon phrases) in a phrase.
    pub words: usize,
    /// Class slots in a phrase.
    pub slots: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            min_rule_weight: -0.25,
            height: 5,
            words: 6,
            slots: 2,
        }
    }
}

/// The sense of a class slot in a skeleton's tree.
pub const SLOT: &str = "$";

/// One generated phrase, with its class nouns as slots.
#[derive(Debug, Clone)]
pub struct Skeleton {
    /// The simplified tree; slot leaves have the word and sense [`SLOT`].
    pub tree: ParseTree,
    pub slots: usize,
    /// Words (lexicon phrases): the book is sorted by them, shortest first.
    pub words: usize,
}

#[derive(Debug, Clone)]
pub struct PhraseBook {
    pub skeletons: Vec<Skeleton>,
    /// Derivations generated before de-duplication and the read-back check.
    pub derived: usize,
}

#[derive(Clone)]
struct Derivation {
    tree: ParseTree,
    words: usize,
    slots: usize,
    /// Rules used below and at this node: each rule at most once on any path, so that
    /// recursion ("the red leftmost …", "… behind the box behind the cone") stays bounded.
    rules: u128,
}

impl PhraseBook {
    /// Generates the noun phrases of `parser`'s grammar within `limits`: bottom-up by height,
    /// from the lexicon's words through the spoken rules, then kept if they read back.
    pub fn generate(parser: &Parser, limits: Limits) -> PhraseBook {
        let g = &parser.grammar;
        let Some(np) = g.symbol("NP") else {
            return PhraseBook {
                skeletons: vec![],
                derived: 0,
            };
        };
        // Only the rules phrases are said with (not those for reading only).
        let spoken = Spoken {
            grammar: g,
            unary: &g.unary[..g.spoken.0.min(g.unary.len())],
            binary: &g.binary[..g.spoken.1.min(g.binary.len())],
            limits,
        };
        let reachable = spoken.reachable(np);
        // by_height[h][symbol]: derivations of exactly height h + 1.
        let mut by_height: Vec<Vec<Vec<Derivation>>> = vec![leaves(parser, &reachable)];
        let mut derived = 0;
        for h in 1..limits.height {
            let level = spoken.level(&by_height, &reachable, h);
            derived += level[np].len();
            by_height.push(level);
        }
        let mut skeletons = kept(parser, &by_height, np);
        skeletons.sort_by_key(|s| s.words);
        PhraseBook { skeletons, derived }
    }

    /// The shipped grammar's book, with the default limits.
    pub fn shipped(parser: &Parser) -> PhraseBook {
        Self::generate(parser, Limits::default())
    }
}

/// The rules the robot's phrases are said with, and the limits generation keeps to.
struct Spoken<'g> {
    grammar: &'g Grammar,
    unary: &'g [(Sym, Sym, f64)],
    binary: &'g [(Sym, Sym, Sym, f64)],
    limits: Limits,
}

impl Spoken<'_> {
    fn usable(&self, w: f64) -> bool {
        w >= self.limits.min_rule_weight
    }

    /// Which symbols a noun phrase can be made of, through usable rules.
    fn reachable(&self, np: Sym) -> Vec<bool> {
        let mut reachable = vec![false; self.grammar.len()];
        reachable[np] = true;
        let mut grew = true;
        while grew {
            grew = false;
            for &(lhs, child, w) in self.unary {
                if reachable[lhs] && self.usable(w) && !reachable[child] {
                    reachable[child] = true;
                    grew = true;
                }
            }
            for &(lhs, left, right, w) in self.binary {
                if reachable[lhs] && self.usable(w) {
                    for c in [left, right] {
                        if !reachable[c] {
                            reachable[c] = true;
                            grew = true;
                        }
                    }
                }
            }
        }
        reachable
    }

    /// The derivations of exactly height `h + 1`, by symbol: each usable rule over those
    /// below, one child at height `h` at least, each rule at most once on any path, within
    /// the word and slot limits.
    fn level(
        &self,
        by_height: &[Vec<Vec<Derivation>>],
        reachable: &[bool],
        h: usize,
    ) -> Vec<Vec<Derivation>> {
        let g = self.grammar;
        let limits = self.limits;
        let unary_count = self.unary.len();
        // A grammar past 128 spoken rules loses the once-per-path bound on the rest, not the
        // height bound.
        let rule_bit = |r: usize| if r < 128 { 1u128 << r } else { 0 };
        let mut level: Vec<Vec<Derivation>> = vec![Vec::new(); g.len()];
        let fits = |words: usize, slots: usize| words <= limits.words && slots <= limits.slots;
        for (r, &(lhs, child, w)) in self.unary.iter().enumerate() {
            if !reachable[lhs] || !self.usable(w) {
                continue;
            }
            for d in &by_height[h - 1][child] {
                if d.rules & rule_bit(r) != 0 {
                    continue;
                }
                level[lhs].push(Derivation {
                    tree: ParseTree::node(
                        g.name(lhs).to_string(),
                        vec![d.tree.clone()],
                        (0, 1),
                        0.0,
                    ),
                    words: d.words,
                    slots: d.slots,
                    rules: d.rules | rule_bit(r),
                });
            }
        }
        for (b, &(lhs, left, right, w)) in self.binary.iter().enumerate() {
            if !reachable[lhs] || !self.usable(w) {
                continue;
            }
            let bit = rule_bit(unary_count + b);
            for hl in 0..h {
                for hr in 0..h {
                    if hl.max(hr) != h - 1 {
                        continue;
                    }
                    for l in &by_height[hl][left] {
                        for r in &by_height[hr][right] {
                            if (l.rules | r.rules) & bit != 0
                                || !fits(l.words + r.words, l.slots + r.slots)
                            {
                                continue;
                            }
                            level[lhs].push(Derivation {
                                tree: ParseTree::node(
                                    g.name(lhs).to_string(),
                                    vec![l.tree.clone(), r.tree.clone()],
                                    (0, 1),
                                    0.0,
                                ),
                                words: l.words + r.words,
                                slots: l.slots + r.slots,
                                rules: l.rules | r.rules | bit,
                            });
                        }
                    }
                }
            }
        }
        level
    }
}

/// Preterminal leaves, by symbol: the first word of each sense; class nouns become slots;
/// pronouns and names never tell one object from another.
fn leaves(parser: &Parser, reachable: &[bool]) -> Vec<Vec<Derivation>> {
    let g = &parser.grammar;
    let mut leaves: Vec<Vec<Derivation>> = vec![Vec::new(); g.len()];
    let mut seen = HashSet::new();
    for e in parser.lexicon.entries() {
        let Some(tag) = g.symbol(&e.tag) else {
            continue;
        };
        if !reachable[tag] || !refers(&e.tag, &e.sense) || !seen.insert((&e.tag, &e.sense)) {
            continue;
        }
        let class = matches!(e.tag.as_str(), "NN" | "NNS") && is_class_noun(&e.sense);
        if class && leaves[tag].iter().any(|d| d.slots == 1) {
            continue;
        }
        let (word, sense) = if class {
            (SLOT.to_string(), SLOT.to_string())
        } else {
            (e.words.join(" "), e.sense.clone())
        };
        leaves[tag].push(Derivation {
            tree: ParseTree::leaf(e.tag.clone(), word, sense, (0, 1), 0.0),
            words: 1,
            slots: usize::from(class),
            rules: 0,
        });
    }
    leaves
}

/// The noun phrases worth saying, once per text, lowest first: a class slot as their first
/// noun, an ordinal that names its side, and read back by the parser and the learned reader.
fn kept(parser: &Parser, by_height: &[Vec<Vec<Derivation>>], np: Sym) -> Vec<Skeleton> {
    let mut texts = HashSet::new();
    let mut skeletons = Vec::new();
    for level in by_height {
        for d in &level[np] {
            // A phrase about a thing names its class first: the head slot.
            let first_noun = d
                .tree
                .leaves()
                .into_iter()
                .find(|l| matches!(l.label.as_str(), "NN" | "NNS"))
                .and_then(|l| l.word.as_ref())
                .is_some_and(|(w, _)| w == SLOT);
            if !first_noun || !ordinal_names_its_side(&d.tree) {
                continue;
            }
            let tree = d.tree.simplified();
            let text = words_of(&tree);
            if !texts.insert(text) {
                continue;
            }
            let skeleton = Skeleton {
                tree,
                slots: d.slots,
                words: d.words,
            };
            if reads_back(parser, &skeleton) && learned_reads(parser, &skeleton) {
                skeletons.push(skeleton);
            }
        }
    }
    skeletons
}

/// An ordinal counts from a side the phrase names ("the second cone from the left"): a bare
/// "the second cone" or "the last cone" leaves the operator to guess where counting starts.
fn ordinal_names_its_side(tree: &ParseTree) -> bool {
    let leaves = tree.leaves();
    !leaves.iter().any(|l| l.label == "OD")
        || leaves
            .iter()
            .any(|l| l.label == "IN" && l.word.as_ref().is_some_and(|(_, sense)| sense == "from"))
}

/// Whether a word can help tell one thing from others. Pronouns, names, counts and plurals
/// refer to someone or to sets; "of", "in" and "to" carry no relation of their own; "one",
/// "location" and "commander" stand for something said before.
fn refers(tag: &str, sense: &str) -> bool {
    !matches!(tag, "PRP" | "PRPS" | "NNP" | "CD" | "TO" | "NNS")
        && !matches!(
            (tag, sense),
            ("IN", "of" | "in") | ("NN", "one" | "location" | "commander")
        )
}

/// A skeleton with its slots filled: the head with `head`, every other with `landmark`.
/// `None` when the lexicon has no word for a class with a slot's tag ("the two gravestones").
pub fn instantiate(
    parser: &Parser,
    skeleton: &Skeleton,
    head: &str,
    landmark: &str,
) -> Option<ParseTree> {
    let mut slot = 0;
    let tree = fill(parser, &skeleton.tree, head, landmark, &mut slot)?;
    // "the traffic cone" read back is one noun, not an adjective and a noun: two neighbours
    // that the lexicon knows as one phrase would not read back as this tree.
    let leaves = tree.leaves();
    let merges = leaves.windows(2).any(|pair| {
        let words: Vec<String> = pair
            .iter()
            .filter_map(|l| l.word.as_ref())
            .flat_map(|(w, _)| w.split(' ').map(str::to_string))
            .collect();
        parser.lexicon.lookup(&words).next().is_some()
    });
    (!merges).then_some(tree)
}

fn fill(
    parser: &Parser,
    t: &ParseTree,
    head: &str,
    landmark: &str,
    slot: &mut usize,
) -> Option<ParseTree> {
    let mut out = t.clone();
    if let Some((word, _)) = &t.word {
        if word == SLOT {
            let class = if *slot == 0 { head } else { landmark };
            *slot += 1;
            let word = parser.lexicon.word_for(class, &t.label)?;
            out.word = Some((word, class.to_string()));
        }
        return Some(out);
    }
    out.children = t
        .children
        .iter()
        .map(|c| fill(parser, c, head, landmark, slot))
        .collect::<Option<_>>()?;
    Some(out)
}

/// Whether the parser reads the skeleton's words, filled with two sample classes, as the
/// same tree.
fn reads_back(parser: &Parser, skeleton: &Skeleton) -> bool {
    let Some(tree) = instantiate(parser, skeleton, "barrel", "box") else {
        return false;
    };
    parser
        .parse(&words_of(&tree), &[])
        .trees
        .first()
        .is_some_and(|t| t.simplified().bracketed() == tree.bracketed())
}

/// Whether the learned reader reads the skeleton itself rather than handing it to the rules
/// (`model::reading::rule_reason`): a phrase the robot says is checked against the model's
/// grounding, so an operator who answers with it must be read by the same model ("the right
/// cone near the spot" was checked by the model and read back by the rules as another cone).
fn learned_reads(parser: &Parser, skeleton: &Skeleton) -> bool {
    instantiate(parser, skeleton, "barrel", "box")
        .is_some_and(|tree| crate::model::reading::corpus_phrase(&tree))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_book_holds_the_phrases_a_question_needs_and_they_read_back() {
        let parser = Parser::shipped().expect("grammar");
        let book = PhraseBook::shipped(&parser);
        let texts: HashSet<String> = book
            .skeletons
            .iter()
            .filter_map(|s| instantiate(&parser, s, "cone", "barrel"))
            .map(|t| words_of(&t))
            .collect();
        for want in [
            "the cone",
            "the leftmost cone",
            "the middle cone",
            "the left cone",
            "the nearest cone",
            "the red cone",
            "the cone behind the barrel",
            "the cone on the left",
            "the second cone from the left",
        ] {
            assert!(
                texts.contains(want),
                "{want:?} missing from {} phrases",
                texts.len()
            );
        }
        assert!(
            !texts.contains("the red leftmost cone"),
            "one modifier of each kind"
        );
        for bare in ["the second cone", "the last cone", "the first cone"] {
            assert!(!texts.contains(bare), "{bare:?}: an ordinal names its side");
        }
        eprintln!(
            "{} skeletons of {} derivations",
            book.skeletons.len(),
            book.derived
        );
        for s in book.skeletons.iter().step_by(book.skeletons.len() / 30 + 1) {
            eprintln!("  {}", words_of(&s.tree));
        }
        for s in &book.skeletons {
            let tree = instantiate(&parser, s, "cone", "barrel");
            if let Some(tree) = tree {
                let text = words_of(&tree);
                let parsed = parser.parse(&text, &[]);
                assert_eq!(
                    parsed.trees[0].simplified().bracketed(),
                    tree.bracketed(),
                    "{text}"
                );
            }
        }
    }
}
