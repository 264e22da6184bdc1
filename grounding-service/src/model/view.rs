//! What a factor sees of one phrase: its words, what its children expressed, and raw
//! observations of the things its words may refer to (`geometry`). Nothing here decides what
//! a word means: no ordering word picks a thing; features cross words with observations and
//! the weights decide. Shared by training and inference.

use std::collections::BTreeSet;

use crate::lexicon::is_class_noun;
use crate::parse::ParseTree;
use crate::semantics::symbols::{ActionKind, Relation, Symbol};
use crate::semantics::world::GroundingWorld;

use super::geometry::{Placement, placements};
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
    /// Objects of the class the phrase's head noun names (or the things its names label).
    pub named_all: Vec<usize>,
    /// The things observed for this phrase (sorted world indices): those its head noun
    /// names, or else those its children expressed; with what is observed of each.
    pub candidates: Vec<Candidate>,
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

/// One thing a phrase may refer to, as observed.
pub struct Candidate {
    pub index: usize,
    pub placement: Placement,
    /// Per adjective of the phrase: whether the thing's colour or belief matches it (for that
    /// word, and for any word), the word with the thing's colour, and with its belief.
    pub attributes: Vec<u64>,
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
    /// The children's labels, in order.
    pub children: u64,
    /// Words crossed with what is observed of a candidate from the robot: the senses of the
    /// head noun phrase and of a prepositional phrase that names no landmark ("on the left",
    /// "from the right"), but for determiners, possessives, names and class nouns, which
    /// order nothing (a name or class picks its things by matching them); a key of its own
    /// when no word is left ("the barrel", "waypoint alpha").
    pub modifiers: Vec<u64>,
    /// Pairs of the modifiers ("second" with "right"), and all of them together when there
    /// are more than two ("second", "from", "right"), crossed with the same.
    pub pairs: Vec<u64>,
    /// Words crossed with where a candidate lies from the landmark: the senses of the
    /// prepositional phrase that names it, its preposition first.
    pub landmark_words: Vec<u64>,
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

/// The most landmarks a phrase's candidates are placed from.
const MAX_LANDMARKS: usize = 32;

/// The key of a modifier list that is empty: "the barrel".
const BARE: u64 = key("bare");

/// Every pair of `content`'s words in their order, and all of them together when there are
/// more than two.
fn pairs_of(content: &[u64]) -> Vec<u64> {
    content
        .iter()
        .enumerate()
        .flat_map(|(i, &a)| content[i + 1..].iter().map(move |&b| pair_key(a, b)))
        .chain((content.len() > 2).then(|| content.iter().fold(BARE, |h, &w| pair_key(h, w))))
        .collect()
}

/// The key of two modifiers together, in their order.
fn pair_key(a: u64, b: u64) -> u64 {
    (a.rotate_left(23) ^ b).wrapping_mul(0x2545_f491_4f6c_dd1d)
}

impl<'a> NodeView<'a> {
    /// The permutation test's swap (`eval::permute`): each word key of `swap` read as its
    /// image wherever a word is crossed with an observation. Empty for every trained model.
    pub fn swap_words(&mut self, swap: &std::collections::BTreeMap<u64, u64>) {
        if swap.is_empty() {
            return;
        }
        let image = |k: &u64| swap.get(k).copied().unwrap_or(*k);
        if self.keys.modifiers != [BARE] {
            self.keys.modifiers = self.keys.modifiers.iter().map(image).collect();
            self.keys.pairs = pairs_of(&self.keys.modifiers);
        }
        self.keys.landmark_words = self.keys.landmark_words.iter().map(image).collect();
    }

    pub fn new(
        world: &GroundingWorld,
        node: &'a ParseTree,
        children: &[&BTreeSet<Symbol>],
    ) -> Self {
        let words = senses(node);
        let mut union = BTreeSet::new();
        for c in children {
            union.extend(c.iter().cloned());
        }
        let child_objects: Vec<usize> = objects_of(world, &union);
        let first_child_objects = children
            .first()
            .map(|g| objects_of(world, g))
            .unwrap_or_default();
        // The head noun phrase: the first NP child of "NP PP", else the whole phrase.
        let pp = match node.children.as_slice() {
            [np, pp] if np.label == "NP" && pp.label == "PP" => Some((np, pp)),
            _ => None,
        };
        let head_words: Vec<(&str, &str)> = pp.map_or_else(|| words.clone(), |(np, _)| senses(np));
        let (class, named_all) = named_by(world, &head_words);
        let (pp_words, landmarks) = match pp {
            Some((_, pp)) => landmarks_of(world, pp, children),
            None => (Vec::new(), Vec::new()),
        };
        let compared = if named_all.is_empty() {
            child_objects.clone()
        } else {
            named_all.clone()
        };
        let candidates = observe(world, &compared, &head_words, &landmarks);
        let actions = actions_of(&union);
        let goal_relation = union.iter().find_map(|s| match s {
            Symbol::Relation { relation } if relation.goal_name().is_some() => Some(*relation),
            _ => None,
        });
        let predicate = predicate_of(node);
        let head = head_of(&words);
        let content = modifier_keys(&head_words, &pp_words, &landmarks);
        let keys = ViewKeys {
            label: key(&node.label),
            head: key(head),
            sense: node.word.as_ref().map(|(_, s)| (key(s), plain_key(s))),
            words: words.iter().map(|(_, w)| key(w)).collect(),
            word_plain: words.iter().map(|(_, w)| plain_key(w)).collect(),
            children: node
                .children
                .iter()
                .fold(key("children"), |h, c| pair_key(h, key(&c.label))),
            modifiers: if content.is_empty() {
                vec![BARE]
            } else {
                content.clone()
            },
            pairs: pairs_of(&content),
            landmark_words: if landmarks.is_empty() {
                Vec::new()
            } else {
                pp_words.iter().map(|(_, s)| key(s)).collect()
            },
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
            child_class: shared_class(world, &child_objects),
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
            named_all,
            candidates,
            actions,
            goal_relation,
        }
    }

    /// What is observed of thing `i`, if it is among the phrase's candidates.
    pub fn candidate(&self, i: usize) -> Option<&Candidate> {
        self.candidates
            .binary_search_by_key(&i, |c| c.index)
            .ok()
            .map(|k| &self.candidates[k])
    }
}

/// The class of things the head noun names, if it names one, and the things the head
/// names: those of that class, or else those its names label.
fn named_by<'w>(
    world: &GroundingWorld,
    head_words: &[(&str, &'w str)],
) -> (Option<&'w str>, Vec<usize>) {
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
    (class, named_all)
}

/// The words of the prepositional phrase of "NP PP", and the landmarks it names, which its
/// grounding (the second child's) expressed.
fn landmarks_of<'t>(
    world: &GroundingWorld,
    pp: &'t ParseTree,
    children: &[&BTreeSet<Symbol>],
) -> (Vec<(&'t str, &'t str)>, Vec<usize>) {
    // A prepositional phrase either names a landmark ("near the cone") or, naming none,
    // modifies the head as its adjectives do ("on the left", "from the right").
    let landmarks = children
        .get(1)
        .map(|g| objects_of(world, g))
        .unwrap_or_default();
    // Placing each candidate from each landmark costs their product: beyond a few
    // dozen landmarks ("near the cones" in a field of cones), none is observed.
    let landmarks = if landmarks.len() <= MAX_LANDMARKS {
        landmarks
    } else {
        Vec::new()
    };
    (senses(pp), landmarks)
}

/// Senses of the predicate of a declarative: the adjectives of its VPZ ("is empty").
fn predicate_of(node: &ParseTree) -> Vec<&str> {
    node.children
        .iter()
        .filter(|c| c.label == "VPZ")
        .flat_map(|c| c.leaves())
        .filter(|l| l.label == "JJ")
        .filter_map(|l| l.word.as_ref().map(|(_, s)| s.as_str()))
        .collect()
}

/// The phrase's head word sense: its last noun, or its verb.
fn head_of<'w>(words: &[(&str, &'w str)]) -> &'w str {
    words
        .iter()
        .rev()
        .find(|(t, _)| matches!(*t, "NN" | "NNS" | "NNP"))
        .or_else(|| words.iter().find(|(t, _)| *t == "VB"))
        .map_or("-", |(_, s)| *s)
}

/// Keys of the words crossed with what is observed of a candidate from the robot (see
/// [`ViewKeys::modifiers`]): the head's, and the prepositional phrase's when it names no
/// landmark.
fn modifier_keys(
    head_words: &[(&str, &str)],
    pp_words: &[(&str, &str)],
    landmarks: &[usize],
) -> Vec<u64> {
    head_words
        .iter()
        .chain(if landmarks.is_empty() { pp_words } else { &[] })
        .filter(|(t, s)| {
            // Determiners, possessives, names and class nouns say nothing about
            // which of a class is meant.
            let says_nothing = matches!(*t, "DT" | "PRPS" | "NNP")
                || (matches!(*t, "NN" | "NNS") && is_class_noun(s));
            !says_nothing
        })
        .map(|(_, s)| key(s))
        .collect()
}

/// The key of the class every one of `objects` shares, when they are several.
fn shared_class(world: &GroundingWorld, objects: &[usize]) -> Option<u64> {
    match objects {
        [first, _, ..] => {
            let class = &world.things[*first].class;
            objects
                .iter()
                .all(|&i| world.things[i].class == *class)
                .then(|| key(class))
        }
        _ => None,
    }
}

/// `(tag, sense)` of every word under `node`.
fn senses(node: &ParseTree) -> Vec<(&str, &str)> {
    node.leaves()
        .iter()
        .filter_map(|l| l.word.as_ref().map(|(_, s)| (l.label.as_str(), s.as_str())))
        .collect()
}

fn objects_of(world: &GroundingWorld, g: &BTreeSet<Symbol>) -> Vec<usize> {
    g.iter()
        .filter_map(|s| match s {
            Symbol::Object { id } => world.things.iter().position(|t| t.id == *id),
            _ => None,
        })
        .collect()
}

/// The verb's action, or that of a verb phrase nested inside ("go carefully" + "to the
/// cone"); a nested "go carefully" alone reads as a change of manner, still a navigation.
fn actions_of(union: &BTreeSet<Symbol>) -> Vec<ActionKind> {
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
    actions
}

/// Observations of the things in `compared`. A descriptive word is an adjective some of them
/// carry as a colour or a property belief; things are compared with those of their class that
/// agree with them on every such word.
fn observe(
    world: &GroundingWorld,
    compared: &[usize],
    head_words: &[(&str, &str)],
    landmarks: &[usize],
) -> Vec<Candidate> {
    let mut compared = compared.to_vec();
    compared.sort_unstable();
    compared.dedup();
    let carries = |i: usize, word: &str| {
        let t = &world.things[i];
        t.color.as_deref() == Some(word) || t.properties.contains_key(word)
    };
    let describing: Vec<&str> = head_words
        .iter()
        .filter(|(t, _)| *t == "JJ")
        .map(|(_, s)| *s)
        .filter(|w| compared.iter().any(|&i| carries(i, w)))
        .collect();
    let matches = |i: usize, word: &str| {
        let t = &world.things[i];
        t.color.as_deref() == Some(word) || t.properties.get(word).is_some_and(|p| *p > 0.5)
    };
    let group: Vec<u64> = compared
        .iter()
        .map(|&i| {
            describing
                .iter()
                .enumerate()
                .fold(key(&world.things[i].class), |h, (bit, w)| {
                    h ^ (u64::from(matches(i, w)) << bit)
                })
        })
        .collect();
    let adjectives: Vec<&str> = head_words
        .iter()
        .filter(|(t, _)| *t == "JJ")
        .map(|(_, s)| *s)
        .collect();
    placements(world, &compared, &group, landmarks)
        .into_iter()
        .zip(&compared)
        .map(|(placement, &index)| {
            let t = &world.things[index];
            let colour = key(t.color.as_deref().unwrap_or("-"));
            let attributes = adjectives
                .iter()
                .flat_map(|w| {
                    let belief = t.properties.get(*w).copied();
                    [
                        pair_key(key(w), u64::from(matches(index, w))),
                        // The same for any word: that a thing is what an adjective says is
                        // learned from every adjective, what each says from its own cases.
                        pair_key(key("any adjective"), u64::from(matches(index, w))),
                        pair_key(pair_key(key(w), key("colour")), colour),
                        pair_key(
                            pair_key(key(w), key("belief")),
                            belief.map_or(9, |p| (p * 4.0).round() as u64),
                        ),
                    ]
                })
                .collect();
            Candidate {
                index,
                placement,
                attributes,
            }
        })
        .collect()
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
