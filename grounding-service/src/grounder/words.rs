//! From meanings to the wire and to words: goals, relations and manners as the protocol has
//! them, phrases for candidates by position, and the sentences of the replies.

use schemas::grounding::{Candidate, Grounding};
use schemas::mission::{Action, Goal, Modifier as WireModifier, Relation as WireRelation};
use uuid::Uuid;

use crate::semantics::symbols::{ActionKind, Modifier, Relation};
use crate::semantics::world::{GroundingWorld, Thing};

/// Names each goal as the question did: the operator chose "the left cone".
pub(super) fn name_as_asked(grounding: &mut Grounding, candidates: &[Candidate]) {
    let Grounding::Actions {
        actions, summary, ..
    } = grounding
    else {
        return;
    };
    for a in actions.iter_mut() {
        if let Action::Navigate { goal, .. }
        | Action::Follow { goal }
        | Action::Push { goal }
        | Action::Clear { goal }
        | Action::PickUp { goal }
        | Action::Place { goal }
        | Action::Inspect { goal } = a
            && let Some(c) = candidates.iter().find(|c| c.object == goal.object)
        {
            goal.phrase = c.phrase.clone();
        }
    }
    *summary = actions
        .iter()
        .map(Action::summary)
        .collect::<Vec<_>>()
        .join(", then ");
}

pub(super) fn uuid_of(world: &GroundingWorld, i: usize) -> Uuid {
    uuid_of_thing(&world.things[i])
}

pub(super) fn uuid_of_thing(t: &Thing) -> Uuid {
    // Ids come from the snapshot's uuids; a world built otherwise gets a stable derived id.
    Uuid::parse_str(&t.id).unwrap_or_else(|_| Uuid::new_v5(&Uuid::NAMESPACE_OID, t.id.as_bytes()))
}

pub(super) fn goal_of(world: &GroundingWorld, i: usize, phrase: Option<&str>) -> Goal {
    let t = &world.things[i];
    let phrase = match (&t.label, phrase) {
        (Some(l), _) if t.class == "waypoint" => format!("waypoint {l}"),
        (_, Some(p)) if !p.is_empty() => p.to_string(),
        _ => format!("the {}", t.class.replace('-', " ")),
    };
    Goal {
        object: uuid_of(world, i),
        phrase,
        object_type: t.class.clone(),
        position: t.position,
    }
}

pub(super) fn wire_relation(r: Option<Relation>) -> WireRelation {
    match r {
        Some(Relation::Behind) => WireRelation::Behind,
        Some(Relation::InFrontOf) => WireRelation::InFrontOf,
        Some(Relation::LeftOf) => WireRelation::LeftOf,
        Some(Relation::RightOf) => WireRelation::RightOf,
        Some(Relation::Near | Relation::NextTo) => WireRelation::Near,
        _ => WireRelation::At,
    }
}

pub(super) fn wire_modifier(m: Modifier) -> WireModifier {
    match m {
        Modifier::Quickly => WireModifier::Quickly,
        Modifier::Slowly => WireModifier::Slowly,
        Modifier::Covertly => WireModifier::Covertly,
        Modifier::Carefully => WireModifier::Carefully,
    }
}

pub(super) fn verb_word(kind: ActionKind) -> &'static str {
    match kind {
        ActionKind::Navigate => "go to",
        ActionKind::Follow => "follow",
        ActionKind::Push => "push",
        ActionKind::Clear => "clear",
        ActionKind::PickUp => "pick up",
        ActionKind::Place => "place",
        ActionKind::Inspect => "inspect",
        _ => "do",
    }
}

pub(super) fn not_understood(utterance: &str, unknown: Vec<String>) -> Grounding {
    let text = if unknown.is_empty() {
        if utterance.trim().is_empty() {
            "I did not understand that: try \"drive to the cone\" or \"report\".".to_string()
        } else {
            format!(
                "I did not understand \"{}\": try \"drive to the cone\" or \"report\".",
                utterance.trim()
            )
        }
    } else {
        format!(
            "I don't know the word{} {}.",
            if unknown.len() > 1 { "s" } else { "" },
            quoted(&unknown)
        )
    };
    Grounding::NotUnderstood {
        unknown_words: unknown,
        text,
    }
}

pub(super) fn quoted(words: &[String]) -> String {
    let q: Vec<String> = words.iter().map(|w| format!("\"{w}\"")).collect();
    q.join(", ")
}

/// A phrase for each candidate (ordered left to right) that tells it from the others.
pub(super) fn describe(world: &GroundingWorld, ordered: &[usize], word: &str) -> Vec<Candidate> {
    let n = ordered.len();
    let uuid = |i: usize| uuid_of(world, i);
    ordered
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let phrase = match (n, k) {
                (2, 0) => format!("the left {word}"),
                (2, _) => format!("the right {word}"),
                (3, 1) => format!("the middle {word}"),
                (_, 0) => format!("the leftmost {word}"),
                (_, k) if k == n - 1 => format!("the rightmost {word}"),
                (_, k) => format!("the {} {word} from the left", ordinal_word(k + 1)),
            };
            Candidate {
                object: uuid(i),
                phrase,
            }
        })
        .collect()
}

pub(super) fn ordinal_word(n: usize) -> String {
    match n {
        1 => "first".into(),
        2 => "second".into(),
        3 => "third".into(),
        4 => "fourth".into(),
        5 => "fifth".into(),
        n if (11..=13).contains(&(n % 100)) => format!("{n}th"),
        n => match n % 10 {
            1 => format!("{n}st"),
            2 => format!("{n}nd"),
            3 => format!("{n}rd"),
            _ => format!("{n}th"),
        },
    }
}

/// The most candidates a question names one by one. Beyond it a list helps nobody (and
/// finding a phrase for each of hundreds of look-alikes would blow grounding's budget), so
/// the question asks for more detail instead and the candidates keep positional names.
pub(super) const MAX_NAMED_CANDIDATES: usize = 6;

/// "Did you mean the left cone or the right cone?", or with many look-alikes "I see 200
/// cones. Which one do you mean? …".
pub(super) fn which_one(phrases: &[&str], plural: &str) -> String {
    if phrases.len() <= MAX_NAMED_CANDIDATES {
        return format!("Did you mean {}?", or_list(phrases));
    }
    format!(
        "I see {} {plural}. Which one do you mean? Tell me more: where it is, or what it is next to.",
        phrases.len()
    )
}

pub(super) fn or_list(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [one] => (*one).to_string(),
        [a, b] => format!("{a} or {b}"),
        [rest @ .., last] => format!("{}, or {last}", rest.join(", ")),
    }
}

pub(super) fn and_list(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [one] => (*one).to_string(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

pub(super) fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}
