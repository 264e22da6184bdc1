//! Inverse semantics (paper §3.2.4, Equation 3): for a thing among look-alikes, the phrase
//! of the book that the grounding model, in this world, most probably reads as exactly that
//! thing. Used for disambiguation questions and for corrections of declared facts.
//!
//! Phrases are tried shortest first; once every candidate has a phrase that names it alone,
//! longer phrases are not tried (each added word adds factors, so is less likely). Groundings
//! come from the lookup table when it has them (Equation 4) and go into it otherwise.

use std::collections::{BTreeMap, BTreeSet};

use super::book::{PhraseBook, instantiate, words_of};
use crate::model::proactive::{Deps, LookupTable, phrase_key};
use crate::model::{Model, infer_with};
use crate::parse::{ParseTree, Parser};
use crate::semantics::symbols::{Relation, Symbol};
use crate::semantics::world::GroundingWorld;

/// A phrase that names one thing, and how likely it is to be said of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Phrase {
    pub text: String,
    /// Log-probability of the phrase's grounding plus that of its words.
    pub score: f64,
}

/// Identifying phrases for candidates, in their order.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    pub phrases: Vec<Option<Phrase>>,
    /// Candidate phrases grounded (or found in the table).
    pub searched: usize,
}

/// A phrase of the book filled in for one world, with what the table needs of it.
struct Candidate {
    words: usize,
    tree: ParseTree,
    key: u64,
    deps: Deps,
}

/// The book's phrases about things of `head`, with landmarks from `landmarks`, that could
/// apply to one of `things`, shortest first (the book is in that order), filled in as they
/// are asked for.
fn phrases_for<'a>(
    parser: &'a Parser,
    book: &'a PhraseBook,
    model: &'a Model,
    world: &'a GroundingWorld,
    head: &'a str,
    landmarks: &'a [&'a str],
    things: &'a [usize],
) -> impl Iterator<Item = Candidate> + 'a {
    book.skeletons.iter().flat_map(move |skeleton| {
        let fills: Vec<&str> = if skeleton.slots < 2 {
            vec![head]
        } else {
            landmarks.to_vec()
        };
        fills.into_iter().filter_map(move |landmark| {
            let tree = instantiate(parser, skeleton, head, landmark)?;
            // A colour or property no candidate has cannot single one out.
            let possible = tree.leaves().iter().all(|l| match (&l.label[..], &l.word) {
                ("JJ", Some((_, sense))) if Relation::from_sense(sense).is_none() => {
                    things.iter().any(|&i| {
                        let t = &world.things[i];
                        t.color.as_deref() == Some(sense.as_str())
                            || t.properties.get(sense).is_some_and(|p| *p > 0.5)
                    })
                }
                _ => true,
            });
            possible.then(|| Candidate {
                words: skeleton.words,
                key: phrase_key(&tree),
                deps: Deps::of(model.kind, &tree),
                tree,
            })
        })
    })
}

/// Generation with one grammar, lexicon, phrase book and grounding model.
#[derive(Clone, Copy)]
pub struct Describer<'a> {
    pub parser: &'a Parser,
    pub book: &'a PhraseBook,
    pub model: &'a Model,
}

impl Describer<'_> {
    /// The most likely phrase naming each of `candidates` alone, as the model grounds
    /// phrases in `world`. `table`, if given, must have observed `world`.
    pub fn identify(
        &self,
        world: &GroundingWorld,
        table: Option<&mut LookupTable>,
        candidates: &[usize],
    ) -> Identified {
        identify(self.parser, self.book, self.model, world, table, candidates)
    }

    /// A sentence telling the operator a declared fact is not so: "The leftmost barrel is
    /// empty, not full." `measured` is what the robot found (`true`: `property` holds).
    /// `None` when no phrase names the thing alone.
    pub fn correction(
        &self,
        world: &GroundingWorld,
        table: Option<&mut LookupTable>,
        thing: usize,
        property: &str,
        measured: bool,
    ) -> Option<String> {
        let class = &world.things.get(thing)?.class;
        let alike = world.of_class(class);
        let subject = if alike.len() == 1 {
            format!("the {}", self.parser.lexicon.word_for(class, "NN")?)
        } else {
            let k = alike.iter().position(|&i| i == thing)?;
            self.identify(world, table, &alike)
                .phrases
                .into_iter()
                .nth(k)??
                .text
        };
        let predicate = match (measured, self.parser.lexicon.antonym(property)) {
            (true, Some(o)) => format!("{property}, not {o}"),
            (true, None) => property.to_string(),
            (false, Some(o)) => format!("{o}, not {property}"),
            (false, None) => format!("not {property}"),
        };
        let sentence = format!("{subject} is {predicate}.");
        let mut chars = sentence.chars();
        Some(match chars.next() {
            Some(first) => first.to_uppercase().chain(chars).collect(),
            None => sentence,
        })
    }
}

fn identify(
    parser: &Parser,
    book: &PhraseBook,
    model: &Model,
    world: &GroundingWorld,
    mut table: Option<&mut LookupTable>,
    candidates: &[usize],
) -> Identified {
    // Every identifying phrase found for each candidate, by the tags of its words.
    let mut found: Vec<BTreeMap<String, Phrase>> = vec![BTreeMap::new(); candidates.len()];
    let mut searched = 0;
    let classes: BTreeSet<&str> = candidates
        .iter()
        .filter_map(|&i| world.things.get(i).map(|t| t.class.as_str()))
        .collect();
    for head in classes {
        let mine: Vec<usize> = (0..candidates.len())
            .filter(|&k| world.things[candidates[k]].class == head)
            .collect();
        let things: Vec<usize> = mine.iter().map(|&k| candidates[k]).collect();
        let wanted: Vec<BTreeSet<Symbol>> = things
            .iter()
            .map(|&i| {
                BTreeSet::from([Symbol::Object {
                    id: world.things[i].id.clone(),
                }])
            })
            .collect();
        // Landmarks are things alone of their kind: "behind the barrel" picks one barrel.
        let landmarks: Vec<&str> = {
            let mut counts: std::collections::BTreeMap<&str, usize> = Default::default();
            for t in &world.things {
                *counts.entry(t.class.as_str()).or_default() += 1;
            }
            counts
                .into_iter()
                .filter(|(c, n)| *n == 1 && *c != head)
                .map(|(c, _)| c)
                .collect()
        };
        let mut tier = 0;
        for c in phrases_for(parser, book, model, world, head, &landmarks, &things) {
            if c.words > tier {
                if mine.iter().all(|&k| !found[k].is_empty()) {
                    break;
                }
                tier = c.words;
            }
            searched += 1;
            let (root, score) = match table.as_deref_mut().and_then(|t| t.root_of(c.key, &c.deps)) {
                Some(found) => found,
                None => {
                    let inference = infer_with(model, world, &c.tree, table.as_deref_mut());
                    (
                        inference.phrases.into_iter().next().unwrap_or_default(),
                        inference.score,
                    )
                }
            };
            if let Some(j) = wanted.iter().position(|w| *w == root) {
                let k = mine[j];
                let text = words_of(&c.tree);
                // p(phrase | thing) ∝ p(thing | phrase) p(phrase): the model's reading and
                // how people word things.
                let score = score + model.word_prior(&text);
                let shape = shape_of(&c.tree);
                if found[k].get(&shape).is_none_or(|p| score > p.score) {
                    found[k].insert(shape, Phrase { text, score });
                }
            }
        }
    }
    Identified {
        phrases: choose(found),
        searched,
    }
}

/// The tags of a phrase's words, with its slots' classes: "the left cone" and "the middle
/// cone" have one shape, "the second cone" another.
fn shape_of(tree: &ParseTree) -> String {
    let tags: Vec<String> = tree
        .leaves()
        .iter()
        .map(|l| match (&l.label[..], &l.word) {
            ("NN" | "NNS", Some((_, class))) => format!("{}:{class}", l.label),
            _ => l.label.clone(),
        })
        .collect();
    tags.join(" ")
}

/// One phrase per candidate. A question reads best when its options are alike ("the left
/// cone, the middle cone, or the right cone"), so the likeliest set of one shape wins when
/// every candidate has a phrase of that shape; otherwise each candidate's likeliest phrase.
fn choose(found: Vec<BTreeMap<String, Phrase>>) -> Vec<Option<Phrase>> {
    let shapes: BTreeSet<&String> = found.iter().flat_map(|f| f.keys()).collect();
    let best_shape = shapes
        .into_iter()
        .filter(|s| found.iter().all(|f| f.contains_key(*s)))
        .map(|s| (s, found.iter().map(|f| f[s].score).sum::<f64>()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(s, _)| s.clone());
    found
        .into_iter()
        .map(|mut f| match &best_shape {
            Some(shape) => f.remove(shape),
            None => f.into_values().max_by(|a, b| a.score.total_cmp(&b.score)),
        })
        .collect()
}
