//! Features of one factor: language (the phrase's label and words) × grounding (the symbol's
//! kind and attribute) × world (orderings, memberships, child matches), hashed into a fixed
//! weight vector.

use super::view::NodeView;
use crate::semantics::symbols::Symbol;
use crate::semantics::world::GroundingWorld;

/// Size of the hashed feature space (2^18 weights).
pub const DIMENSION: usize = 1 << 18;

/// FNV-1a over the parts of a feature.
fn hash(parts: &[&str]) -> u32 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for b in p.bytes().chain(std::iter::once(0x1f)) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    (h % DIMENSION as u64) as u32
}

fn b(v: bool) -> &'static str {
    if v { "1" } else { "0" }
}

/// The symbol's kind and main attribute, as strings.
fn describe(world: &GroundingWorld, s: &Symbol) -> (&'static str, String) {
    match s {
        Symbol::Object { id } => (
            "object",
            world
                .things
                .iter()
                .find(|t| &t.id == id)
                .map_or_else(String::new, |t| t.class.clone()),
        ),
        Symbol::ObjectType { class } => ("type", class.clone()),
        Symbol::Relation { relation } => ("relation", format!("{relation:?}").to_lowercase()),
        Symbol::Property { name } => ("property", name.clone()),
        Symbol::Ordinal { n } => ("ordinal", n.to_string()),
        Symbol::Count { n } => ("count", n.to_string()),
        Symbol::ActionType { action } => ("action_type", format!("{action:?}").to_lowercase()),
        Symbol::Modifier { modifier } => ("modifier", format!("{modifier:?}").to_lowercase()),
        Symbol::Sequence { sequencing } => ("sequence", format!("{sequencing:?}").to_lowercase()),
        Symbol::Speaker => ("speaker", String::new()),
        Symbol::Addressee => ("addressee", String::new()),
        Symbol::Action { action, .. } => ("action", format!("{action:?}").to_lowercase()),
        Symbol::Ambiguous { action, .. } => ("ambiguous", format!("{action:?}").to_lowercase()),
        Symbol::Fact { property, .. } => ("fact", property.clone()),
    }
}

/// The sense a word would have for this attribute ("pick_up" ↔ "pickup", relations by name).
fn normalise(s: &str) -> String {
    s.replace('_', "")
}

/// Hashed feature indices of one (phrase, symbol) factor.
pub fn features(world: &GroundingWorld, v: &NodeView, s: &Symbol) -> Vec<u32> {
    let (kind, attr) = describe(world, s);
    let label = v.label;
    let in_union = v.union.contains(s);
    let sense_match = v
        .words
        .iter()
        .any(|(_, w)| normalise(w) == normalise(&attr));
    let mut f = vec![
        hash(&["bias", label, kind]),
        hash(&["union+class", label, kind, b(in_union), b(v.has_class)]),
        hash(&["head", label, kind, &attr, v.head]),
        hash(&["union", label, kind, b(in_union)]),
        hash(&["match", label, kind, b(sense_match)]),
        hash(&["match+union", label, kind, b(sense_match), b(in_union)]),
    ];
    if let Some(sense) = v.sense {
        f.push(hash(&["lex", label, sense, kind, &attr]));
        f.push(hash(&[
            "leafmatch",
            label,
            kind,
            b(normalise(sense) == normalise(&attr)),
        ]));
    }
    let index = |id: &str| world.things.iter().position(|t| t.id == id);
    match s {
        Symbol::Object { id } => {
            let Some(o) = index(id) else { return f };
            let named = v.named.contains(&o);
            let unique = named && v.named.len() == 1;
            f.push(hash(&["obj", label, b(in_union), b(named), b(unique)]));
            f.push(hash(&[
                "obj-all",
                label,
                b(v.named_all.contains(&o)),
                b(!v.properties.is_empty()),
            ]));
            let mut any_selector = false;
            for (r, picked) in &v.selected {
                any_selector = true;
                let rel = format!("{r:?}");
                f.push(hash(&["sel", label, &rel, b(picked.contains(&o))]));
            }
            if let Some(p) = v.ordinal_pick {
                any_selector = true;
                f.push(hash(&["ord", label, b(p == o)]));
            }
            if !v.count_pick.is_empty() {
                any_selector = true;
                f.push(hash(&["cnt", label, b(v.count_pick.contains(&o))]));
            }
            if let Some((r, picked)) = v.landmark_pick {
                any_selector = true;
                f.push(hash(&[
                    "lm",
                    label,
                    &format!("{r:?}"),
                    b(picked == Some(o)),
                ]));
            }
            f.push(hash(&[
                "nosel",
                label,
                b(any_selector),
                b(named),
                b(in_union),
            ]));
            if let Some(sense) = v.sense {
                f.push(hash(&[
                    "leafcls",
                    label,
                    b(world.things[o].class == sense),
                    b(world.things[o].label.as_deref() == Some(sense)),
                ]));
            }
        }
        Symbol::Action {
            action,
            target,
            relation,
        } => {
            let target_ok = match target {
                Some(t) if *t == world.speaker => v.speaker_in_children,
                Some(t) => {
                    index(t).is_some_and(|i| v.child_objects.contains(&i))
                        && v.child_objects.len() == 1
                }
                None => v.child_objects.is_empty() && !v.speaker_in_children,
            };
            let relation_ok = *relation == v.goal_relation;
            let modifying = v
                .actions
                .contains(&crate::semantics::symbols::ActionKind::Navigate)
                && v.union.iter().any(|s| matches!(s, Symbol::Modifier { .. }));
            let action_ok = match action {
                crate::semantics::symbols::ActionKind::Modify => {
                    modifying && v.child_objects.is_empty()
                }
                a => v.actions.contains(a),
            };
            f.push(hash(&[
                "act",
                label,
                b(action_ok),
                b(target_ok),
                b(relation_ok),
            ]));
            f.push(hash(&["act-kind", label, &attr, b(target.is_some())]));
        }
        Symbol::Ambiguous { action, class } => {
            let several = v.child_objects.len() > 1
                && v.child_objects
                    .iter()
                    .all(|&i| world.things[i].class == *class);
            f.push(hash(&[
                "amb",
                label,
                b(v.actions.contains(action)),
                b(several),
            ]));
        }
        Symbol::Fact {
            object,
            property,
            value,
        } => {
            let subject = index(object).is_some_and(|i| v.first_child_objects == [i])
                || (object == &world.robot && v.union.contains(&Symbol::Addressee))
                || (object == &world.speaker && v.union.contains(&Symbol::Speaker));
            let stated = v.predicate.iter().any(|w| w == property)
                || (property == "location" && v.words.iter().any(|(_, w)| *w == "location"))
                || (property == "role" && v.words.iter().any(|(_, w)| *w == "commander"));
            let value_ok = match value.as_str() {
                "true" => !v.negated,
                "false" => v.negated,
                name => {
                    v.union
                        .iter()
                        .any(|s| matches!(s, Symbol::Object { id } if id == name))
                        || v.words.iter().any(|(_, w)| *w == name)
                }
            };
            f.push(hash(&["fact", label, b(subject), b(stated), b(value_ok)]));
        }
        _ => {}
    }
    f
}
