//! Features of one factor: language (the phrase's label, words and children's labels) ×
//! grounding (the symbol's kind and attribute) × world (raw observations of the referent from
//! the robot and from a landmark, memberships, child matches), hashed into a fixed weight
//! vector. No feature asks a rule which thing a word picks: that is in the weights.
//!
//! A factor's features come in two parts. The *base* features depend on the symbol only
//! through its kind, attribute and whether a child expressed it, so a phrase's score for them
//! is shared by many symbols (every action on every target); the DCG computes it once per
//! phrase and kind. The *specific* features read the symbol's referent against the phrase's
//! words and children.

use super::keys::{Referent, SymbolKeys, key};
use super::view::NodeView;
use crate::semantics::symbols::{ActionKind, Symbol};

/// Size of the hashed feature space (2^18 weights).
pub const DIMENSION: usize = 1 << 18;

/// A feature's index from its template's key and its parts.
fn hash(parts: &[u64]) -> u32 {
    let mut h: u64 = 0x243f_6a88_85a3_08d3;
    for &p in parts {
        h = (h.rotate_left(5) ^ p).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
    h ^= h >> 29;
    h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    ((h >> 32) % DIMENSION as u64) as u32
}

const fn b(v: bool) -> u64 {
    if v { 1 } else { 0 }
}

const BIAS: u64 = key("bias");
const UNION_CLASS: u64 = key("union+class");
const HEAD: u64 = key("head");
const UNION: u64 = key("union");
const MATCH: u64 = key("match");
const MATCH_UNION: u64 = key("match+union");
const LEX: u64 = key("lex");
const LEAF_MATCH: u64 = key("leafmatch");
const OBJ: u64 = key("obj");
const OBJ_CHILDREN: u64 = key("obj-children");
const WORD_PLACE: u64 = key("word×place");
const PAIR_PLACE: u64 = key("pair×place");
const WORD_LANDMARK: u64 = key("word×landmark");
const ATTRIBUTE: u64 = key("attribute");
const OUTSIDE: u64 = key("outside");
const LEAF_CLASS: u64 = key("leafcls");
const ACT: u64 = key("act");
const ACT_KIND: u64 = key("act-kind");
const AMBIGUOUS: u64 = key("amb");
const FACT: u64 = key("fact");

/// Features that depend on the symbol only through its kind, attribute and `in_union`.
pub fn base_features(v: &NodeView, k: &SymbolKeys, in_union: bool, out: &mut Vec<u32>) {
    let label = v.keys.label;
    let sense_match = v.keys.word_plain.contains(&k.attr_plain);
    out.extend([
        hash(&[BIAS, label, k.kind]),
        hash(&[UNION_CLASS, label, k.kind, b(in_union), b(v.has_class)]),
        hash(&[HEAD, label, k.kind, k.attr, v.keys.head]),
        hash(&[UNION, label, k.kind, b(in_union)]),
        hash(&[MATCH, label, k.kind, b(sense_match)]),
        hash(&[MATCH_UNION, label, k.kind, b(sense_match), b(in_union)]),
    ]);
    if let Some((sense, sense_plain)) = v.keys.sense {
        out.push(hash(&[LEX, label, sense, k.kind, k.attr]));
        out.push(hash(&[
            LEAF_MATCH,
            label,
            k.kind,
            b(sense_plain == k.attr_plain),
        ]));
    }
}

/// Features that read the symbol's referent against the phrase.
pub fn specific_features(
    v: &NodeView,
    k: &SymbolKeys,
    s: &Symbol,
    in_union: bool,
    out: &mut Vec<u32>,
) {
    let label = v.keys.label;
    match s {
        Symbol::Object { .. } => {
            let Referent::Thing(o) = k.referent else {
                return;
            };
            object_features(v, o, in_union, out);
            if let Some((sense, _)) = v.keys.sense {
                out.push(hash(&[
                    LEAF_CLASS,
                    label,
                    b(k.attr == sense),
                    b(k.extra == sense),
                ]));
            }
        }
        Symbol::Action { target, .. } => {
            let [action_ok, target_ok, relation_ok] = action_flags(v, k, s);
            out.push(hash(&[
                ACT,
                label,
                b(action_ok),
                b(target_ok),
                b(relation_ok),
                v.child_objects.len().min(3) as u64,
            ]));
            out.push(hash(&[ACT_KIND, label, k.attr, b(target.is_some())]));
        }
        Symbol::Ambiguous { .. } => {
            let [acts, several] = ambiguity_flags(v, k, s);
            out.push(hash(&[AMBIGUOUS, label, b(acts), b(several)]));
        }
        Symbol::Fact { .. } => {
            let [subject, stated, value_ok] = fact_flags(v, k);
            out.push(hash(&[
                FACT,
                label,
                b(subject),
                b(stated),
                b(value_ok),
                v.first_child_objects.len().min(3) as u64,
            ]));
        }
        _ => {}
    }
}

/// An object's features: whether a child expressed it and its class is the one named, and
/// each of the phrase's words crossed with each observation of it (see `geometry`).
fn object_features(v: &NodeView, o: usize, in_union: bool, out: &mut Vec<u32>) {
    let label = v.keys.label;
    let candidate = v.candidate(o);
    out.push(hash(&[
        OBJ,
        label,
        b(in_union),
        b(v.named_all.contains(&o)),
        b(candidate.is_some()),
    ]));
    out.push(hash(&[OBJ_CHILDREN, label, v.keys.children, b(in_union)]));
    let Some(c) = candidate else {
        for &w in &v.keys.modifiers {
            out.push(hash(&[OUTSIDE, label, w]));
        }
        return;
    };
    for &g in &c.placement.intrinsic {
        for &w in &v.keys.modifiers {
            out.push(hash(&[WORD_PLACE, label, w, g]));
        }
        for &p in &v.keys.pairs {
            out.push(hash(&[PAIR_PLACE, label, p, g]));
        }
    }
    for &g in &c.placement.landmark {
        for &w in &v.keys.landmark_words {
            out.push(hash(&[WORD_LANDMARK, label, w, g]));
        }
    }
    for &a in &c.attributes {
        out.push(hash(&[ATTRIBUTE, label, a]));
    }
}

/// The weight index of the feature crossing word `sense` with observation `o` of a referent,
/// in a phrase labelled `label`: what `model::explain` reads to show what a word means.
pub fn word_observation_index(label: &str, sense: &str, o: &super::geometry::Observation) -> u32 {
    let template = if o.of_landmark {
        WORD_LANDMARK
    } else {
        WORD_PLACE
    };
    hash(&[template, key(label), key(sense), o.key])
}

/// Whether an action fits the phrase's verbs, its target the children's one referent, and
/// its relation theirs.
pub(crate) fn action_flags(v: &NodeView, k: &SymbolKeys, s: &Symbol) -> [bool; 3] {
    let Symbol::Action {
        action, relation, ..
    } = s
    else {
        return [false; 3];
    };
    [
        action_fits(v, *action),
        target_fits(v, k.referent),
        relation_fits(v, *relation),
    ]
}

/// Whether the phrase's verbs ask for `action`.
pub(crate) fn action_fits(v: &NodeView, action: ActionKind) -> bool {
    match action {
        ActionKind::Modify => v.keys.modifying && v.child_objects.is_empty(),
        a => v.actions.contains(&a),
    }
}

/// Whether an action's target is among the things (or the person) the children expressed.
/// How many they expressed is a feature of its own (`ACT`): the weights learn that one
/// thing expressed is a target and several are a question.
pub(crate) fn target_fits(v: &NodeView, target: Referent) -> bool {
    match target {
        Referent::Speaker => v.speaker_in_children,
        Referent::Thing(i) => v.child_objects.contains(&i),
        Referent::None => v.child_objects.is_empty() && !v.speaker_in_children,
        Referent::Robot | Referent::Unknown => false,
    }
}

/// Whether an action's relation is the one the children expressed.
pub(crate) fn relation_fits(
    v: &NodeView,
    relation: Option<crate::semantics::symbols::Relation>,
) -> bool {
    relation == v.goal_relation
}

/// Whether an ambiguity's action is the phrase's and its class that of several children.
fn ambiguity_flags(v: &NodeView, k: &SymbolKeys, s: &Symbol) -> [bool; 2] {
    let Symbol::Ambiguous { action, .. } = s else {
        return [false; 2];
    };
    [
        v.actions.contains(action),
        v.keys.child_class == Some(k.extra),
    ]
}

/// Whether a fact's subject, property and value are what the phrase states.
fn fact_flags(v: &NodeView, k: &SymbolKeys) -> [bool; 3] {
    [subject_fits(v, k.referent), stated(v, k), value_fits(v, k)]
}

/// Whether a fact is about what the declarative's subject expressed.
pub(crate) fn subject_fits(v: &NodeView, subject: Referent) -> bool {
    match subject {
        Referent::Thing(i) => v.first_child_objects.contains(&i),
        Referent::Robot => v.keys.addressee_in_union,
        Referent::Speaker => v.speaker_in_children,
        Referent::None | Referent::Unknown => false,
    }
}

/// Whether the predicate states a fact's property.
pub(crate) fn stated(v: &NodeView, k: &SymbolKeys) -> bool {
    v.keys.predicate.contains(&k.attr)
        || (k.fact.location && v.keys.says_location)
        || (k.fact.role && v.keys.says_commander)
}

/// Whether a fact's value is what the phrase says (negated or not, or the place named).
pub(crate) fn value_fits(v: &NodeView, k: &SymbolKeys) -> bool {
    match k.fact.truth {
        Some(true) => !v.negated,
        Some(false) => v.negated,
        None => v.keys.union_objects.contains(&k.extra) || v.keys.words.contains(&k.extra),
    }
}

/// Bits that, with the symbol's kind, attribute and `in_union`, determine every feature of
/// its factor; `None` for objects, whose features read orderings of the world. Symbols with
/// equal signatures in one phrase have equal logits, which the DCG shares.
pub fn signature(v: &NodeView, k: &SymbolKeys, s: &Symbol) -> Option<u8> {
    let bits = |flags: &[bool]| {
        flags
            .iter()
            .enumerate()
            .fold(0u8, |m, (i, &f)| m | (u8::from(f) << i))
    };
    match s {
        Symbol::Object { .. } => None,
        Symbol::Action { target, .. } => {
            let flags = action_flags(v, k, s);
            Some(bits(&flags) | (u8::from(target.is_some()) << 3))
        }
        Symbol::Ambiguous { .. } => Some(bits(&ambiguity_flags(v, k, s))),
        Symbol::Fact { .. } => Some(bits(&fact_flags(v, k))),
        _ => Some(0),
    }
}

/// How many distinct values [`signature`] takes.
pub const SIGNATURES: usize = 16;

/// Every feature of one (phrase, symbol) factor.
pub fn features(v: &NodeView, k: &SymbolKeys, s: &Symbol) -> Vec<u32> {
    let in_union = v.contains(k, s);
    let mut out = Vec::with_capacity(16);
    base_features(v, k, in_union, &mut out);
    specific_features(v, k, s, in_union, &mut out);
    out
}
