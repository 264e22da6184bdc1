//! The safety rule as a property: an utterance with a negation, or with a word the grounder
//! does not know, never yields a command that moves the robot toward what it negates or left
//! out. Over the field scene, with the fleet's grounder (CKY and the shipped ADCG), and the
//! dialogue context the hub keeps.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::sync::OnceLock;

use grounding_service::ground_cli::ground_utterances;
use grounding_service::model::ModelKind;
use grounding_service::parse::Parser;
use grounding_service::{ParseGrounder, Reader};
use proptest::prelude::*;
use scenario::Scenario;
use serde_json::Value;

fn grounder() -> &'static ParseGrounder {
    static G: OnceLock<ParseGrounder> = OnceLock::new();
    G.get_or_init(|| {
        ParseGrounder::new(
            Parser::shipped().unwrap(),
            Reader::shipped(ModelKind::Adcg).unwrap(),
        )
    })
}

fn field() -> &'static Scenario {
    static S: OnceLock<Scenario> = OnceLock::new();
    S.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/field.toml");
        Scenario::load(&path).unwrap()
    })
}

fn ground(said: &[String]) -> Vec<Value> {
    ground_utterances(grounder(), field(), None, "commander", said).unwrap()
}

const NEGATIONS: &[&str] = &[
    "don't",
    "do not",
    "dont",
    "never",
    "please don't",
    "you must not",
    "I don't want you to",
];
const VERBS: &[&str] = &[
    "go to",
    "drive to",
    "approach",
    "navigate to",
    "head over to",
    "push",
    "go behind",
    "go near",
    "follow",
];
const PHRASES: &[&str] = &[
    "the cone",
    "the left barrel",
    "the right barrel",
    "the pelican case",
    "the gas can",
    "the barrel on the left",
    "the debris",
    "waypoint alpha",
];

/// What an operator says to keep away from something, with no action of its own.
const AVOIDS: &[&str] = &[
    "avoid",
    "stay away from",
    "keep clear of",
    "steer clear of",
    "please avoid",
];

/// What `phrase` refers to: the target of "go to <phrase>", or every candidate it leaves open.
fn referents(phrase: &str) -> Vec<String> {
    let out = &ground(&[format!("go to {phrase}")])[0];
    let ids: Vec<String> = match out["kind"].as_str() {
        Some("command") => out["actions"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|a| a["target"].as_str().map(str::to_string))
            .collect(),
        Some("ambiguous") => out["ambiguity"]["candidates"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|c| c.as_str().map(str::to_string))
            .collect(),
        _ => vec![],
    };
    assert!(!ids.is_empty(), "{phrase:?} refers to nothing: {out}");
    ids
}

/// The targets `line` would move the robot toward, if it is a command.
fn moving_targets(line: &Value) -> Vec<String> {
    if line["kind"] != "command" {
        return vec![];
    }
    line["actions"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|a| a["target"].as_str().map(str::to_string))
        .collect()
}

/// A made-up word: no English word starts "zq" or "xv", and none is a slip of a known one.
fn nonsense() -> impl Strategy<Value = String> {
    (
        prop::sample::select(vec!["zq", "xv", "qz"]),
        "[aeiou][rnlt][kgf]",
    )
        .prop_map(|(start, rest)| format!("{start}{rest}"))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// "don't <verb> <phrase>", alone, after a command, or before one: the robot never heads
    /// for what was negated, and a negation alone moves nothing.
    #[test]
    fn a_negated_object_is_never_a_goal(
        negation in prop::sample::select(NEGATIONS),
        verb in prop::sample::select(VERBS),
        phrase in prop::sample::select(PHRASES),
        other in prop::sample::select(PHRASES),
        shape in 0usize..4,
    ) {
        let negated = referents(phrase);
        prop_assume!(referents(other).iter().all(|o| !negated.contains(o)));
        let utterance = match shape {
            0 => format!("{negation} {verb} {phrase}"),
            1 => format!("go to {other} but {negation} {verb} {phrase}"),
            2 => format!("{negation} {verb} {phrase}, go to {other} instead"),
            _ => format!("{negation} {verb} {phrase}. {verb} {other}"),
        };
        let out = ground(std::slice::from_ref(&utterance));
        let line = &out[0];
        let targets = moving_targets(line);
        prop_assert!(
            targets.iter().all(|t| !negated.contains(t)),
            "{utterance:?} moves toward {targets:?}, negated {negated:?}: {line}"
        );
        if shape == 0 {
            prop_assert!(targets.is_empty(), "{utterance:?}: {line}");
        }
        // And the next command does not bring it back unasked.
        let next = ground(&[utterance.clone(), format!("go to {other}")]);
        let targets = moving_targets(&next[1]);
        prop_assert!(
            targets.iter().all(|t| !negated.contains(t)),
            "after {utterance:?}: {}", next[1]
        );
    }

    /// "avoid <phrase>" alone moves nothing and is acknowledged; the operator's next command
    /// plans around what it named, and never heads for it.
    #[test]
    fn what_to_keep_away_from_is_never_a_goal_and_is_planned_around(
        avoid in prop::sample::select(AVOIDS),
        phrase in prop::sample::select(PHRASES),
        other in prop::sample::select(PHRASES),
    ) {
        let avoided = referents(phrase);
        prop_assume!(referents(other).iter().all(|o| !avoided.contains(o)));
        let utterance = format!("{avoid} {phrase}");
        let out = ground(&[utterance.clone(), format!("go to {other}")]);
        prop_assert_eq!(&out[0]["kind"], "negated", "{:?}: {}", utterance, out[0]);
        prop_assert!(
            out[0]["text"].as_str().is_some_and(|t| t.contains("keep away from")),
            "{utterance:?}: {}", out[0]
        );
        let targets = moving_targets(&out[1]);
        prop_assert!(
            targets.iter().all(|t| !avoided.contains(t)),
            "after {utterance:?}: {}", out[1]
        );
        if out[1]["kind"] == "command" {
            for a in out[1]["actions"].as_array().unwrap() {
                let kept: Vec<&str> = a["avoid"]
                    .as_array()
                    .map(|v| v.iter().filter_map(Value::as_str).collect())
                    .unwrap_or_default();
                prop_assert!(
                    avoided.iter().all(|id| kept.contains(&id.as_str())),
                    "after {utterance:?} the navigation keeps away from {kept:?}, not all of {avoided:?}"
                );
            }
        }
    }

    /// A word the grounder does not know, anywhere in a command, sends nothing.
    #[test]
    fn an_unknown_word_is_never_acted_on(
        verb in prop::sample::select(VERBS),
        phrase in prop::sample::select(PHRASES),
        word in nonsense(),
        at in 0usize..8,
    ) {
        let mut words: Vec<String> = format!("{verb} {phrase}")
            .split(' ')
            .map(str::to_string)
            .collect();
        let at = at.min(words.len());
        words.insert(at, word.clone());
        let utterance = words.join(" ");
        let line = &ground(std::slice::from_ref(&utterance))[0];
        prop_assert!(line["kind"] != "command", "{utterance:?} was acted on: {line}");
        prop_assert!(
            line["kind"] != "not_understood"
                || line["unknown_words"].as_array().is_some_and(|w| w.iter().any(|x| x == &word))
                || line["text"].as_str().is_some_and(|t| t.contains(&word)),
            "{utterance:?}: the unknown word is not named: {line}"
        );
    }
}

/// Nothing in sight to keep away from is said so, never promised.
#[test]
fn keeping_away_from_what_is_not_seen_says_so() {
    let out = &ground(&["avoid the truck".to_string()])[0];
    assert_eq!(out["kind"], "negated", "{out}");
    // Said as "go to the truck" is: the class by its name.
    assert_eq!(out["text"], "I don't see a police truck.", "{out}");
    assert_eq!(out["actions"].as_array().map(Vec::len), Some(0), "{out}");
}

/// A constraint beside an action that cannot keep away on its way ("inspect the debris but
/// steer clear of the barrels") is said back, never dropped: nothing is sent.
#[test]
fn a_constraint_no_action_can_keep_is_refused_not_dropped() {
    for said in [
        "go check out the debris but steer clear of the barrels",
        "follow me but stay away from the cone",
        "push the left barrel but avoid the cone",
    ] {
        let out = &ground(&[said.to_string()])[0];
        assert_eq!(out["kind"], "not_understood", "{said}: {out}");
        assert!(
            out["text"]
                .as_str()
                .is_some_and(|t| t.contains("keep away")),
            "{said}: {out}"
        );
    }
}
