//! 64-bit keys of the strings features are made of, computed once per symbol and once per
//! phrase, so that scoring a factor compares and mixes integers instead of hashing text. The
//! DCG weighs thousands of symbols at every phrase; this is what keeps that affordable.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hash, Hasher};

use crate::semantics::symbols::{ActionKind, Modifier, Relation, Sequencing, Symbol};
use crate::semantics::world::GroundingWorld;

/// FNV-1a of a string.
pub const fn key(s: &str) -> u64 {
    let bytes = s.as_bytes();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
        i += 1;
    }
    h
}

/// The key of a sense with its underscores dropped, so that "pick_up" meets `PickUp`.
pub fn plain_key(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in s.bytes().filter(|&b| b != b'_') {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

pub fn relation_name(r: Relation) -> &'static str {
    match r {
        Relation::Left => "left",
        Relation::Right => "right",
        Relation::Middle => "middle",
        Relation::Leftmost => "leftmost",
        Relation::Rightmost => "rightmost",
        Relation::Nearest => "nearest",
        Relation::Farthest => "farthest",
        Relation::Near => "near",
        Relation::Far => "far",
        Relation::Behind => "behind",
        Relation::InFrontOf => "in_front_of",
        Relation::LeftOf => "left_of",
        Relation::RightOf => "right_of",
        Relation::NextTo => "next_to",
    }
}

pub fn action_name(a: ActionKind) -> &'static str {
    match a {
        ActionKind::Navigate => "navigate",
        ActionKind::Follow => "follow",
        ActionKind::Report => "report",
        ActionKind::Push => "push",
        ActionKind::Clear => "clear",
        ActionKind::PickUp => "pick_up",
        ActionKind::Place => "place",
        ActionKind::Inspect => "inspect",
        ActionKind::Stop => "stop",
        ActionKind::Wait => "wait",
        ActionKind::Modify => "modify",
        ActionKind::Turn => "turn",
        ActionKind::Move => "move",
        ActionKind::Return => "return",
        ActionKind::Avoid => "avoid",
    }
}

fn modifier_name(m: Modifier) -> &'static str {
    match m {
        Modifier::Quickly => "quickly",
        Modifier::Slowly => "slowly",
        Modifier::Covertly => "covertly",
        Modifier::Carefully => "carefully",
    }
}

fn sequencing_name(s: Sequencing) -> &'static str {
    match s {
        Sequencing::Then => "then",
        Sequencing::First => "first",
        Sequencing::Instead => "instead",
    }
}

/// One bit per symbol variant, to rule out membership in a phrase's union without a search.
pub fn variant_bit(s: &Symbol) -> u16 {
    1 << match s {
        Symbol::Object { .. } => 0,
        Symbol::ObjectType { .. } => 1,
        Symbol::Relation { .. } => 2,
        Symbol::Property { .. } => 3,
        Symbol::Ordinal { .. } => 4,
        Symbol::Count { .. } => 5,
        Symbol::ActionType { .. } => 6,
        Symbol::Modifier { .. } => 7,
        Symbol::Sequence { .. } => 8,
        Symbol::Speaker => 9,
        Symbol::Addressee => 10,
        Symbol::Action { .. } => 11,
        Symbol::Ambiguous { .. } => 12,
        Symbol::Fact { .. } => 13,
    }
}

/// A 64-bit fingerprint of a symbol, to look it up among a phrase's children's symbols by
/// integer comparison (a match is confirmed on the symbol itself).
pub fn fingerprint(s: &Symbol) -> u64 {
    let mut h = Mixer::default();
    s.hash(&mut h);
    h.finish()
}

/// A small, fast, non-cryptographic hasher: eight bytes a step. Keys here are our own
/// strings, not an attacker's, so flooding resistance buys nothing.
pub struct Mixer(u64);

impl Default for Mixer {
    fn default() -> Self {
        Mixer(0x9e37_79b9_7f4a_7c15)
    }
}

/// Hash maps keyed with [`Mixer`].
pub type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<Mixer>>;

impl Mixer {
    fn step(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

impl Hasher for Mixer {
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut word = [0u8; 8];
            word.copy_from_slice(c);
            self.step(u64::from_le_bytes(word));
        }
        let mut tail = [0u8; 8];
        let rest = chunks.remainder();
        tail[..rest.len()].copy_from_slice(rest);
        self.step(u64::from_le_bytes(tail) ^ ((rest.len() as u64) << 56));
    }

    fn write_u8(&mut self, i: u8) {
        self.step(u64::from(i));
    }

    fn write_usize(&mut self, i: usize) {
        self.step(i as u64);
    }

    fn write_u64(&mut self, i: u64) {
        self.step(i);
    }

    fn finish(&self) -> u64 {
        let h = self.0 ^ (self.0 >> 31);
        h.wrapping_mul(0xbf58_476d_1ce4_e5b9)
    }
}

/// The world's things by id.
pub struct WorldIndex<'w> {
    pub world: &'w GroundingWorld,
    ids: FastMap<&'w str, usize>,
}

impl<'w> WorldIndex<'w> {
    pub fn new(world: &'w GroundingWorld) -> Self {
        let ids = world
            .things
            .iter()
            .enumerate()
            .map(|(i, t)| (t.id.as_str(), i))
            .collect();
        Self { world, ids }
    }

    pub fn index(&self, id: &str) -> Option<usize> {
        self.ids.get(id).copied()
    }
}

/// Who a symbol is about, resolved against the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Referent {
    None,
    Thing(usize),
    Speaker,
    Robot,
    /// An id the world does not have.
    Unknown,
}

/// What features need of one symbol.
#[derive(Debug, Clone)]
pub struct SymbolKeys {
    pub variant: u16,
    /// The symbol's kind ("object", "action", …).
    pub kind: u64,
    /// Its main attribute: an object's class, a relation's or an action's name, a property.
    pub attr: u64,
    /// `attr` without underscores, to compare with word senses.
    pub attr_plain: u64,
    /// The object an `Object` names, the target of an `Action`, the subject of a `Fact`.
    pub referent: Referent,
    /// Of an `Object`: its label's key. Of an `Ambiguous`: its class's key. Of a `Fact`: its
    /// value's key.
    pub extra: u64,
    /// Of a `Fact`: what its property and value are, read once.
    pub fact: FactShape,
}

/// A fact's property and value, as far as features tell them apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FactShape {
    pub location: bool,
    pub role: bool,
    /// `Some(true)` for "true", `Some(false)` for "false", `None` for a name.
    pub truth: Option<bool>,
}

impl SymbolKeys {
    pub fn new(index: &WorldIndex, s: &Symbol) -> Self {
        let world = index.world;
        let thing = |id: &str| match index.index(id) {
            Some(i) => Referent::Thing(i),
            None => Referent::Unknown,
        };
        let (kind, attr, referent, extra): (&str, &str, Referent, u64) = match s {
            Symbol::Object { id } => match index.index(id) {
                Some(i) => {
                    let t = &world.things[i];
                    (
                        "object",
                        t.class.as_str(),
                        Referent::Thing(i),
                        t.label.as_deref().map_or(0, key),
                    )
                }
                None => ("object", "", Referent::Unknown, 0),
            },
            Symbol::ObjectType { class } => ("type", class, Referent::None, 0),
            Symbol::Relation { relation } => {
                ("relation", relation_name(*relation), Referent::None, 0)
            }
            Symbol::Property { name } => ("property", name, Referent::None, 0),
            Symbol::Ordinal { n } => ("ordinal", number(*n), Referent::None, 0),
            Symbol::Count { n } => ("count", number(*n), Referent::None, 0),
            Symbol::ActionType { action } => {
                ("action_type", action_name(*action), Referent::None, 0)
            }
            Symbol::Modifier { modifier } => {
                ("modifier", modifier_name(*modifier), Referent::None, 0)
            }
            Symbol::Sequence { sequencing } => {
                ("sequence", sequencing_name(*sequencing), Referent::None, 0)
            }
            Symbol::Speaker => ("speaker", "", Referent::None, 0),
            Symbol::Addressee => ("addressee", "", Referent::None, 0),
            Symbol::Action { action, target, .. } => {
                let referent = match target {
                    None => Referent::None,
                    Some(t) if *t == world.speaker => Referent::Speaker,
                    Some(t) => thing(t),
                };
                ("action", action_name(*action), referent, 0)
            }
            Symbol::Ambiguous { action, class } => (
                "ambiguous",
                action_name(*action),
                Referent::None,
                key(class),
            ),
            Symbol::Fact {
                object,
                property,
                value,
            } => {
                let referent = match index.index(object) {
                    Some(i) => Referent::Thing(i),
                    None if *object == world.robot => Referent::Robot,
                    None if *object == world.speaker => Referent::Speaker,
                    None => Referent::Unknown,
                };
                ("fact", property, referent, key(value))
            }
        };
        let fact = match s {
            Symbol::Fact {
                property, value, ..
            } => FactShape {
                location: property == "location",
                role: property == "role",
                truth: match value.as_str() {
                    "true" => Some(true),
                    "false" => Some(false),
                    _ => None,
                },
            },
            _ => FactShape::default(),
        };
        Self {
            fact,
            variant: variant_bit(s),
            kind: kind_key(kind),
            attr: key(attr),
            attr_plain: plain_key(attr),
            referent,
            extra,
        }
    }
}

/// The keys of the kind names, computed at compile time.
fn kind_key(kind: &str) -> u64 {
    const KINDS: [(&str, u64); 14] = [
        ("object", key("object")),
        ("type", key("type")),
        ("relation", key("relation")),
        ("property", key("property")),
        ("ordinal", key("ordinal")),
        ("count", key("count")),
        ("action_type", key("action_type")),
        ("modifier", key("modifier")),
        ("sequence", key("sequence")),
        ("speaker", key("speaker")),
        ("addressee", key("addressee")),
        ("action", key("action")),
        ("ambiguous", key("ambiguous")),
        ("fact", key("fact")),
    ];
    KINDS
        .iter()
        .find(|(k, _)| *k == kind)
        .map_or_else(|| key(kind), |(_, h)| *h)
}

/// Ordinals and counts are small; their digits name them as words do.
fn number(n: u8) -> &'static str {
    const DIGITS: [&str; 10] = ["0", "1", "2", "3", "4", "5", "6", "7", "8", "9"];
    DIGITS.get(usize::from(n)).copied().unwrap_or("many")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_keys_meet_across_underscores() {
        assert_eq!(plain_key("pick_up"), plain_key("pickup"));
        assert_eq!(plain_key("in_front_of"), key("infrontof"));
        assert_ne!(key("pick_up"), key("pickup"));
        assert_eq!(key(""), 0xcbf2_9ce4_8422_2325);
    }
}
