//! What a factor sees of one phrase: its words, what its children expressed, and orderings of
//! the world's things that those words may refer to. Shared by training and inference.

use std::collections::BTreeSet;

use crate::lexicon::is_class_noun;
use crate::parse::ParseTree;
use crate::semantics::interpret::Interpreter;
use crate::semantics::symbols::{ActionKind, Relation, Symbol};
use crate::semantics::world::GroundingWorld;

use super::keys::{SymbolKeys, fingerprint, key, plain_key, variant_bit};

/// One phrase, with its children's groundings fixed.
pub struct NodeView<'a> {
    pub label: &'a str,
    /// The lexicon sense of a leaf.
    pub sense: Option<&'a str>,
    /// `(tag, sense)` of every word the phrase covers.
    pub words: Vec<(&'a str, &'a str)>,
    /// Union of what the children expressed.
    pub union: BTreeSet<Symbol>,
    /// Objects (world indices) the children expressed.
    pub child_objects: Vec<usize>,
    /// Objects the first child expressed (a declarative's subject).
    pub first_child_objects: Vec<usize>,
    /// Objects of the class the phrase's head noun names, filtered by its property words.
    pub named: Vec<usize>,
    /// `named` before the property filter.
    pub named_all: Vec<usize>,
    /// Ordering words of the phrase (its own and from "on the left"/"from the right").
    pub relations: Vec<Relation>,
    /// Objects picked out by each ordering word from `named`.
    pub selected: Vec<(Relation, Vec<usize>)>,
    pub ordinal_pick: Option<usize>,
    pub count_pick: Vec<usize>,
    /// A landmark relation from a PP child: the relation and the object it picks from `named`.
    pub landmark_pick: Option<(Relation, Option<usize>)>,
    pub properties: Vec<&'a str>,
    pub negated: bool,
    pub actions: Vec<ActionKind>,
    pub goal_relation: Option<Relation>,
    pub speaker_in_children: bool,
    /// Senses of the predicate of a declarative ("is empty" → "empty").
    pub predicate: Vec<&'a str>,
    /// Whether the phrase names a class of things with a noun.
    pub has_class: bool,
    /// The phrase's head word sense: its last noun, or its verb.
    pub head: &'a str,
    /// The same, as keys, and what features ask of the phrase as a whole.
    pub keys: ViewKeys,
}

/// A phrase's strings as keys, computed once per phrase for every factor to share.
pub struct ViewKeys {
    pub label: u64,
    pub head: u64,
    /// A leaf's sense: its key and its key without underscores.
    pub sense: Option<(u64, u64)>,
    /// Keys of the senses of every word.
    pub words: Vec<u64>,
    /// The same without underscores.
    pub word_plain: Vec<u64>,
    /// Keys of the ids of the objects the children expressed.
    pub union_objects: Vec<u64>,
    /// Keys of the predicate's senses.
    pub predicate: Vec<u64>,
    /// Which symbol variants the union holds (see [`variant_bit`]).
    pub union_variants: u16,
    /// Fingerprints of the union's symbols, sorted.
    pub union_prints: Vec<u64>,
    /// A navigation with a manner and nothing to go to: "go covertly".
    pub modifying: bool,
    pub addressee_in_union: bool,
    /// The class every child object shares, when the children expressed several objects.
    pub child_class: Option<u64>,
    pub says_location: bool,
    pub says_commander: bool,
}

impl<'a> NodeView<'a> {
    pub fn new(
        world: &GroundingWorld,
        node: &'a ParseTree,
        children: &[&BTreeSet<Symbol>],
    ) -> Self {
        let leaves = node.leaves();
        let words: Vec<(&str, &str)> = leaves
            .iter()
            .filter_map(|l| l.word.as_ref().map(|(_, s)| (l.label.as_str(), s.as_str())))
            .collect();
        let mut union = BTreeSet::new();
        for c in children {
            union.extend(c.iter().cloned());
        }
        let index = |id: &str| world.things.iter().position(|t| t.id == id);
        let objects_of = |g: &BTreeSet<Symbol>| {
            g.iter()
                .filter_map(|s| {
                    if let Symbol::Object { id } = s {
                        index(id)
                    } else {
                        None
                    }
                })
                .collect::<Vec<usize>>()
        };
        let child_objects: Vec<usize> = objects_of(&union);
        let first_child_objects = children.first().map(|g| objects_of(g)).unwrap_or_default();
        // The head noun: of the first NP child for "NP PP", else the phrase's first class noun.
        let head_words: Vec<(&str, &str)> = match node.children.as_slice() {
            [np, pp] if np.label == "NP" && pp.label == "PP" => np
                .leaves()
                .iter()
                .filter_map(|l| l.word.as_ref().map(|(_, s)| (l.label.as_str(), s.as_str())))
                .collect(),
            _ => words.clone(),
        };
        let class = head_words
            .iter()
            .find(|(t, s)| matches!(*t, "NN" | "NNS") && is_class_noun(s))
            .map(|(_, s)| *s);
        let names = head_words
            .iter()
            .filter(|(t, _)| *t == "NNP")
            .filter_map(|(_, s)| world.labelled(s))
            .collect::<Vec<_>>();
        let named_all: Vec<usize> = match class {
            Some(c) if c != "waypoint" => world.of_class(c),
            _ => names,
        };
        let properties: Vec<&str> = head_words
            .iter()
            .filter(|(t, s)| *t == "JJ" && Relation::from_sense(s).is_none())
            .map(|(_, s)| *s)
            .collect();
        let named: Vec<usize> = named_all
            .iter()
            .copied()
            .filter(|&i| {
                let t = &world.things[i];
                properties.iter().all(|p| {
                    t.color.as_deref() == Some(*p) || t.properties.get(*p).is_some_and(|v| *v > 0.5)
                })
            })
            .collect();
        let mut relations: Vec<Relation> = head_words
            .iter()
            .filter(|(t, _)| matches!(*t, "JJ" | "JJS" | "JJR") || (*t == "NN" && class.is_some()))
            .filter_map(|(_, s)| Relation::from_sense(s))
            .collect();
        let interp = Interpreter::new(world);
        let mut from_right = false;
        let mut landmark_pick = None;
        if let [_, pp] = node.children.as_slice()
            && pp.label == "PP"
            && node.label == "NP"
        {
            let prep = pp
                .children
                .iter()
                .find(|c| c.label == "IN")
                .and_then(|c| c.word.as_ref())
                .map(|(_, s)| s.as_str());
            let pp_words: Vec<&str> = pp
                .leaves()
                .iter()
                .filter_map(|l| l.word.as_ref().map(|(_, s)| s.as_str()))
                .collect();
            let side = pp_words.iter().find_map(|s| match *s {
                "left" => Some(Relation::Left),
                "right" => Some(Relation::Right),
                _ => None,
            });
            let pp_objects: Vec<usize> = children.get(1).map(|g| objects_of(g)).unwrap_or_default();
            match (prep, side, pp_objects.as_slice()) {
                (Some("from"), Some(Relation::Right), _) => from_right = true,
                (Some("from"), _, _) => {}
                (Some("on" | "in" | "at"), Some(side), _) => relations.push(side),
                (Some(rel), _, [landmark]) => {
                    let relation = Relation::from_sense(rel).unwrap_or(Relation::Near);
                    let picked = relative_pick(world, &named, relation, *landmark);
                    landmark_pick = Some((relation, picked));
                }
                _ => {}
            }
        }
        let selected = relations
            .iter()
            .map(|&r| (r, interp.select(named.clone(), r)))
            .collect();
        let ordinal_pick = head_words
            .iter()
            .find(|(t, _)| *t == "OD")
            .and_then(|(_, s)| {
                let mut ordered = world.left_to_right(&named);
                if from_right {
                    ordered.reverse();
                }
                match *s {
                    "last" => ordered.last().copied(),
                    n => n
                        .parse::<usize>()
                        .ok()
                        .and_then(|n| ordered.get(n.saturating_sub(1)).copied()),
                }
            });
        let count_pick = head_words
            .iter()
            .find(|(t, _)| *t == "CD")
            .and_then(|(_, s)| s.parse::<usize>().ok())
            .map(|n| world.near_to_far(&named).into_iter().take(n).collect())
            .unwrap_or_default();
        // The verb's action, or that of a verb phrase nested inside ("go carefully" + "to the
        // cone"); a nested "go carefully" alone reads as a change of manner, still a navigation.
        let mut actions: Vec<ActionKind> = union
            .iter()
            .filter_map(|s| match s {
                Symbol::ActionType { action } => Some(*action),
                Symbol::Action {
                    action: ActionKind::Modify,
                    ..
                } => Some(ActionKind::Navigate),
                Symbol::Action { action, .. } => Some(*action),
                _ => None,
            })
            .collect();
        actions.sort();
        actions.dedup();
        let goal_relation = union.iter().find_map(|s| match s {
            Symbol::Relation { relation } if relation.goal_name().is_some() => Some(*relation),
            _ => None,
        });
        let predicate: Vec<&str> = node
            .children
            .iter()
            .filter(|c| c.label == "VPZ")
            .flat_map(|c| c.leaves())
            .filter(|l| l.label == "JJ")
            .filter_map(|l| l.word.as_ref().map(|(_, s)| s.as_str()))
            .collect();
        let head = words
            .iter()
            .rev()
            .find(|(t, _)| matches!(*t, "NN" | "NNS" | "NNP"))
            .or_else(|| words.iter().find(|(t, _)| *t == "VB"))
            .map_or("-", |(_, s)| *s);
        let keys = ViewKeys {
            label: key(&node.label),
            head: key(head),
            sense: node.word.as_ref().map(|(_, s)| (key(s), plain_key(s))),
            words: words.iter().map(|(_, w)| key(w)).collect(),
            word_plain: words.iter().map(|(_, w)| plain_key(w)).collect(),
            union_objects: child_objects
                .iter()
                .map(|&i| key(&world.things[i].id))
                .collect(),
            predicate: predicate.iter().map(|p| key(p)).collect(),
            union_variants: union.iter().fold(0, |m, s| m | variant_bit(s)),
            union_prints: {
                let mut prints: Vec<u64> = union.iter().map(fingerprint).collect();
                prints.sort_unstable();
                prints
            },
            modifying: actions.contains(&ActionKind::Navigate)
                && union.iter().any(|s| matches!(s, Symbol::Modifier { .. })),
            addressee_in_union: union.contains(&Symbol::Addressee),
            child_class: match child_objects.as_slice() {
                [first, _, ..] => {
                    let class = &world.things[*first].class;
                    child_objects
                        .iter()
                        .all(|&i| world.things[i].class == *class)
                        .then(|| key(class))
                }
                _ => None,
            },
            says_location: words.iter().any(|(_, w)| *w == "location"),
            says_commander: words.iter().any(|(_, w)| *w == "commander"),
        };
        NodeView {
            keys,
            predicate,
            has_class: class.is_some(),
            head,
            label: node.label.as_str(),
            sense: node.word.as_ref().map(|(_, s)| s.as_str()),
            negated: words.iter().any(|(t, _)| *t == "NEG"),
            speaker_in_children: union.contains(&Symbol::Speaker),
            words,
            union,
            child_objects,
            first_child_objects,
            named,
            named_all,
            relations,
            selected,
            ordinal_pick,
            count_pick,
            landmark_pick,
            properties,
            actions,
            goal_relation,
        }
    }
}

impl NodeView<'_> {
    /// Whether a child expressed `s`.
    pub fn contains(&self, k: &SymbolKeys, s: &Symbol) -> bool {
        self.contains_with(k, s, || fingerprint(s))
    }

    /// The same, with the symbol's fingerprint from the caller (who may have it cached).
    pub fn contains_with(&self, k: &SymbolKeys, s: &Symbol, print: impl FnOnce() -> u64) -> bool {
        self.keys.union_variants & k.variant != 0
            && self.keys.union_prints.binary_search(&print()).is_ok()
            && self.union.contains(s)
    }
}

fn relative_pick(
    world: &GroundingWorld,
    ids: &[usize],
    rel: Relation,
    landmark: usize,
) -> Option<usize> {
    let lm = world.local(landmark);
    let lm_pos = world.things[landmark].position;
    ids.iter()
        .copied()
        .filter(|&i| i != landmark)
        .filter(|&i| {
            let p = world.local(i);
            match rel {
                Relation::Behind => p.x > lm.x,
                Relation::InFrontOf => p.x < lm.x,
                Relation::LeftOf => p.y > lm.y,
                Relation::RightOf => p.y < lm.y,
                _ => true,
            }
        })
        .min_by(|&a, &b| {
            world.things[a]
                .position
                .distance(lm_pos)
                .total_cmp(&world.things[b].position.distance(lm_pos))
        })
}
