//! Paper §5.2: one cone is a direct command; two and three cones, or a field of barrels, get
//! a question whose phrases each name their own candidate, and the answer drives there. With
//! the fleet's grounder: the CKY parser and the shipped ADCG.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::sync::OnceLock;

use grounding_service::ground_cli::ground_utterances;
use grounding_service::model::ModelKind;
use grounding_service::parse::Parser;
use grounding_service::{Grounder, ParseGrounder, Reader};
use proptest::prelude::*;
use scenario::Scenario;
use schemas::common::Pose2;
use schemas::grounding::{
    DialogueContext, GroundRequest, Grounding, PendingQuestion, RobotContext,
};
use schemas::mission::Action;
use schemas::world::{Category, Source, WorldObject, WorldSnapshot};
use serde_json::Value;
use uuid::Uuid;

fn grounder() -> &'static ParseGrounder {
    static G: OnceLock<ParseGrounder> = OnceLock::new();
    G.get_or_init(|| {
        ParseGrounder::new(
            Parser::shipped().unwrap(),
            Reader::shipped(ModelKind::Adcg).unwrap(),
        )
    })
}

fn ground(scenario: &str, said: &[&str]) -> Vec<Value> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(scenario);
    let scenario = Scenario::load(&path).unwrap();
    let said: Vec<String> = said.iter().map(|s| s.to_string()).collect();
    ground_utterances(grounder(), &scenario, None, "operator", &said).unwrap()
}

#[test]
fn one_cone_is_a_command() {
    let out = ground("one-cone.toml", &["drive to the cone"]);
    assert_eq!(out[0]["kind"], "command", "{}", out[0]);
    assert_eq!(out[0]["actions"][0]["target"], "cone-1");
}

#[test]
fn several_cones_or_barrels_get_a_question_whose_every_phrase_names_its_own() {
    for (scenario, said, class, expected) in [
        ("two-cones.toml", "drive to the cone", "cone", 2),
        ("three-cones.toml", "drive to the cone", "cone", 3),
        ("field.toml", "go to the barrel", "barrel", 4),
    ] {
        let asked = &ground(scenario, &[said])[0];
        assert_eq!(asked["kind"], "ambiguous", "{asked}");
        let ambiguity = &asked["ambiguity"];
        assert_eq!(ambiguity["type"], class);
        let candidates = ambiguity["candidates"].as_array().unwrap();
        let phrases = ambiguity["phrases"].as_array().unwrap();
        assert_eq!(candidates.len(), expected, "{asked}");
        let question = ambiguity["question"].as_str().unwrap();
        assert!(question.starts_with("Did you mean the "), "{question}");
        for (candidate, phrase) in candidates.iter().zip(phrases) {
            let phrase = phrase.as_str().unwrap();
            assert!(question.contains(phrase), "{question} / {phrase}");
            let answered = ground(scenario, &[said, phrase]);
            assert_eq!(answered[1]["kind"], "command", "{}", answered[1]);
            assert_eq!(
                answered[1]["actions"][0]["target"], *candidate,
                "{scenario}: {phrase:?}"
            );
        }
    }
    let three = &ground("three-cones.toml", &["drive to the cone"])[0];
    assert_eq!(
        three["ambiguity"]["question"],
        "Did you mean the left cone, the middle cone, or the right cone?"
    );
}

#[test]
fn short_answers_resolve_and_an_answer_that_fits_several_asks_again() {
    let out = ground(
        "three-cones.toml",
        &[
            "drive to the cone",
            "the second",
            "drive to the cone",
            "the left one",
        ],
    );
    assert_eq!(out[1]["actions"][0]["target"], "cone-2", "{}", out[1]);
    assert_eq!(out[3]["actions"][0]["target"], "cone-1", "{}", out[3]);
    // Four barrels; "the barrel" answers nothing new, and is asked again.
    let out = ground("field.toml", &["go to the barrel", "the barrel"]);
    assert_eq!(out[1]["kind"], "ambiguous", "{}", out[1]);
}

fn object(class: &str, x: f64, y: f64) -> WorldObject {
    WorldObject::new(
        Uuid::new_v4(),
        Category::Object,
        class,
        Pose2::new(x, y, 0.0),
        Source::Map,
    )
}

fn request(text: &str, pending: Option<PendingQuestion>) -> GroundRequest {
    GroundRequest {
        utterance: text.into(),
        robot: Some(RobotContext {
            name: "husky".into(),
            pose: Pose2::default(),
            capabilities: vec![],
        }),
        context: DialogueContext {
            pending,
            previous_actions: vec![],
            ..DialogueContext::default()
        },
        speaker: "operator".into(),
    }
}

/// Found by `question_phrases_round_trip` (its random worlds find it rarely): two cones level
/// from the robot's side (0.1 mm apart laterally) and a third. The question names them "the
/// leftmost cone, the middle cone, or the rightmost cone", but the answer "the leftmost cone"
/// is read as both level cones and asked about again. The model finds no phrase for the
/// nearer level cone, so the question falls back to `grounder/words.rs describe`, which
/// ranks candidates left to right whether or not they are level. Kept, ignored, until that
/// fallback is checked as generation's own phrases are; it fails today (checked on this
/// session's tree and before).
#[test]
#[ignore = "known defect: a question's phrase for one of two level things is read back as both"]
fn each_phrase_of_a_question_about_level_things_names_its_candidate() {
    let cones = [
        (8.171604708916488, 0.9697614266349965),
        (14.024120160201083, 0.9696651511229533),
        (2.0, -6.628128028076928),
    ];
    let objects: Vec<WorldObject> = cones.iter().map(|&(x, y)| object("cone", x, y)).collect();
    let world = WorldSnapshot {
        revision: 1,
        objects,
    };
    let g = grounder();
    let Grounding::Ambiguous {
        question,
        candidates,
    } = g.ground(&request("go to the cone", None), &world).grounding
    else {
        panic!("should ask");
    };
    for c in &candidates {
        let pending = PendingQuestion {
            utterance: "go to the cone".into(),
            question: question.clone(),
            candidates: candidates.clone(),
            corrected: None,
        };
        match g
            .ground(&request(&c.phrase, Some(pending)), &world)
            .grounding
        {
            Grounding::Actions { actions, .. } => match &actions[..] {
                [Action::Navigate { goal, .. }] => {
                    assert_eq!(goal.object, c.object, "{}", c.phrase)
                }
                other => panic!("{other:?}"),
            },
            other => panic!("{other:?} for {:?} in {question}", c.phrase),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// In random worlds, every phrase of a question grounds back to exactly its candidate.
    #[test]
    fn question_phrases_round_trip(
        cones in proptest::collection::vec((2.0f64..15.0, -8.0f64..8.0), 2..5),
        others in proptest::collection::vec((0usize..3, 1.0f64..15.0, -8.0f64..8.0), 0..4),
    ) {
        // Things too close to tell apart by position make no fair question.
        for (i, a) in cones.iter().enumerate() {
            for b in &cones[i + 1..] {
                prop_assume!((a.0 - b.0).abs() + (a.1 - b.1).abs() > 1.0);
            }
        }
        let mut objects: Vec<WorldObject> = cones.iter().map(|&(x, y)| object("cone", x, y)).collect();
        objects.extend(others.iter().map(|&(k, x, y)| object(["barrel", "box", "crate"][k], x, y)));
        let world = WorldSnapshot { revision: 1, objects };
        let g = grounder();
        let Grounding::Ambiguous { question, candidates } = g.ground(&request("go to the cone", None), &world).grounding else {
            panic!("should ask");
        };
        prop_assert_eq!(candidates.len(), cones.len());
        for c in &candidates {
            let pending = PendingQuestion {
                utterance: "go to the cone".into(),
                question: question.clone(),
                candidates: candidates.clone(),
                corrected: None,
            };
            match g.ground(&request(&c.phrase, Some(pending)), &world).grounding {
                Grounding::Actions { actions, .. } => match &actions[..] {
                    [Action::Navigate { goal, .. }] => prop_assert_eq!(goal.object, c.object, "{}", c.phrase),
                    other => prop_assert!(false, "{other:?}"),
                },
                other => prop_assert!(false, "{:?} for {:?} in {}", other, c.phrase, question),
            }
        }
    }
}

#[test]
fn a_contradicted_fact_is_corrected_in_a_sentence_naming_the_thing() {
    let barrels = [
        object("barrel", 6.0, 2.0),
        object("barrel", 6.5, 0.0),
        object("barrel", 6.0, -2.0),
    ];
    let mut objects = barrels.to_vec();
    objects.push(object("cone", 3.0, 0.0));
    let world = WorldSnapshot {
        revision: 3,
        objects,
    };
    let g = grounder();
    let said = |i: usize, property: &str, measured: bool| {
        g.correction(
            &request("", None),
            &world,
            barrels[i].id,
            property,
            measured,
        )
        .unwrap()
    };
    assert_eq!(
        said(0, "full", false),
        "The left barrel is empty, not full."
    );
    assert_eq!(
        said(2, "empty", false),
        "The right barrel is full, not empty."
    );
    // The middle one is also the farthest (6.5 m against 6.3 m): either phrase singles it out.
    let middle = said(1, "dangerous", true);
    assert!(
        [
            "The middle barrel is dangerous, not safe.",
            "The far barrel is dangerous, not safe."
        ]
        .contains(&middle.as_str()),
        "{middle}"
    );
    let cone = world.objects[3].id;
    assert_eq!(
        g.correction(&request("", None), &world, cone, "red", false)
            .unwrap(),
        "The cone is not red."
    );
}

#[test]
fn idle_time_grounds_questions_ahead() {
    let g = ParseGrounder::new(
        Parser::shipped().unwrap(),
        Reader::shipped(ModelKind::Adcg).unwrap(),
    );
    let objects = vec![
        object("cone", 6.0, 2.0),
        object("cone", 6.5, 0.0),
        object("cone", 6.0, -2.0),
        object("barrel", 9.0, 0.0),
    ];
    let world = WorldSnapshot {
        revision: 1,
        objects,
    };
    let ask = request("go to the cone", None);
    assert!(g.idle(&ask, &world, std::time::Duration::from_secs(1)));
    let ahead = g.table_stats().unwrap();
    assert!(ahead.size > 0 && ahead.idle_us > 0, "{ahead:?}");
    // Nothing changed: nothing more to do, and the question comes from the table.
    assert!(!g.idle(&ask, &world, std::time::Duration::from_secs(1)));
    assert!(matches!(
        g.ground(&ask, &world).grounding,
        Grounding::Ambiguous { .. }
    ));
    let after = g.table_stats().unwrap();
    assert!(after.hits > ahead.hits, "{after:?}");
}
