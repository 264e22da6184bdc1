//! Bad input never panics the parser or the grounder: empty text, noise, long input, any
//! Unicode, and words the lexicon has never seen all get a clear result.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use grounding_service::parse::Parser;
use std::sync::OnceLock;

use grounding_service::model::ModelKind;
use grounding_service::{Grounder, ParseGrounder, Reader};

/// The fleet's grounder: the parser and the shipped ADCG.
fn grounder() -> &'static ParseGrounder {
    static GROUNDER: OnceLock<ParseGrounder> = OnceLock::new();
    GROUNDER.get_or_init(|| {
        ParseGrounder::new(
            Parser::shipped().unwrap(),
            Reader::shipped(ModelKind::Adcg).unwrap(),
        )
    })
}
use proptest::prelude::*;
use schemas::common::Pose2;
use schemas::grounding::{DialogueContext, GroundRequest, Grounding, RobotContext};
use schemas::world::{Category, Source, WorldObject, WorldSnapshot};
use uuid::Uuid;

fn world() -> WorldSnapshot {
    let obj = |t: &str, x: f64, y: f64| {
        WorldObject::new(
            Uuid::new_v4(),
            Category::Object,
            t,
            Pose2::new(x, y, 0.0),
            Source::Map,
        )
    };
    WorldSnapshot {
        revision: 1,
        objects: vec![
            obj("cone", 5.0, 1.0),
            obj("cone", 5.0, -1.0),
            obj("barrel", 3.0, 0.0),
        ],
    }
}

fn request(text: String) -> GroundRequest {
    GroundRequest {
        utterance: text,
        robot: Some(RobotContext {
            name: "husky".into(),
            pose: Pose2::default(),
            capabilities: vec![],
        }),
        context: DialogueContext::default(),
        speaker: "operator".into(),
    }
}

/// Lexicon words, so generated text is often close to real utterances.
const WORDS: &[&str] = &[
    "drive",
    "go",
    "to",
    "the",
    "cone",
    "barrel",
    "left",
    "right",
    "leftmost",
    "of",
    "behind",
    "and",
    "then",
    "report",
    "is",
    "empty",
    "not",
    "two",
    "second",
    "from",
    "waypoint",
    "alpha",
    "follow",
    "me",
    "instead",
    "after",
    "that",
    "but",
    "first",
    "in",
    "front",
    "on",
    "near",
    "quickly",
    "a",
    "I",
    "am",
    "your",
    "commander",
    "one",
    "far",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn any_text_gets_an_answer(text in ".{0,200}") {
        let g = grounder();
        let _ = g.ground(&request(text), &world());
    }

    #[test]
    fn sequences_of_known_words_get_an_answer(words in proptest::collection::vec(proptest::sample::select(WORDS), 0..14)) {
        // On a thread with the stack the service's workers have.
        let reply = std::thread::Builder::new()
            .stack_size(grounding_service::GROUNDING_STACK_BYTES)
            .spawn(move || grounder().ground(&request(words.join(" ")), &world()))
            .unwrap()
            .join()
            .unwrap();
        if let Grounding::NotUnderstood { text, .. } = &reply.grounding {
            prop_assert!(!text.is_empty());
        }
    }
}

#[test]
fn empty_noise_and_huge_inputs_are_answered_clearly() {
    let g = grounder();
    for text in ["", "   ", "?!.,", "\u{0}\u{7f}\u{fffd}"] {
        assert!(
            matches!(
                g.ground(&request(text.into()), &world()).grounding,
                Grounding::NotUnderstood { .. }
            ),
            "{text:?}"
        );
    }
    // One long word of noise is named back; past the length bound, the text is too long.
    let noise = |n: usize| -> String {
        (0..n)
            .map(|i| char::from(b'a' + (i * 7 % 26) as u8))
            .collect()
    };
    match g.ground(&request(noise(300)), &world()).grounding {
        Grounding::NotUnderstood { unknown_words, .. } => assert!(!unknown_words.is_empty()),
        other => panic!("{other:?}"),
    }
    match g.ground(&request(noise(10_000)), &world()).grounding {
        Grounding::NotUnderstood { text, .. } => assert!(text.contains("too long"), "{text}"),
        other => panic!("{other:?}"),
    }
    let long = "go to the cone and then ".repeat(500);
    match g.ground(&request(long), &world()).grounding {
        Grounding::NotUnderstood { text, .. } => assert!(text.contains("too long"), "{text}"),
        other => panic!("{other:?}"),
    }
    let reply = g.ground(&request("zorp blick".into()), &world()).grounding;
    match reply {
        Grounding::NotUnderstood {
            unknown_words,
            text,
        } => {
            assert_eq!(unknown_words, ["zorp", "blick"]);
            assert!(text.contains("\"zorp\""));
        }
        other => panic!("{other:?}"),
    }
}
