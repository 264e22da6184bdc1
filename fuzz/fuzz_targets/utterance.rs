//! What an operator may type, as the hub handles it: addressing, then grounding against a
//! small world. Any text gets an answer (actions, a question, a note, words not understood),
//! never a panic.
#![no_main]

use std::sync::LazyLock;

use grounding_service::grounder::Grounder;
use grounding_service::model::ModelKind;
use grounding_service::{ParseGrounder, Reader};
use libfuzzer_sys::fuzz_target;
use schemas::common::Pose2;
use schemas::grounding::{DialogueContext, GroundRequest};
use schemas::world::{Category, Geometry, Source, WorldObject, WorldSnapshot};

static GROUNDER: LazyLock<ParseGrounder> = LazyLock::new(|| {
    ParseGrounder::new(
        grounding_service::parse::Parser::shipped().expect("shipped grammar"),
        Reader::shipped(ModelKind::Adcg).expect("shipped model"),
    )
});

static WORLD: LazyLock<WorldSnapshot> = LazyLock::new(|| {
    let thing = |n: u128, class: &str, x: f64, y: f64| {
        let mut o = WorldObject::new(
            uuid::Uuid::from_u128(n),
            Category::Object,
            class,
            Pose2::new(x, y, 0.0),
            Source::Map,
        );
        o.geometry = Geometry::Box {
            length: 0.5,
            width: 0.5,
        };
        o
    };
    WorldSnapshot {
        revision: 1,
        objects: vec![
            thing(1, "cone", 6.0, 2.0),
            thing(2, "cone", 6.0, -2.0),
            thing(3, "barrel", 4.0, 0.0),
        ],
    }
});

fuzz_target!(|bytes: &[u8]| {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let robots = ["husky".to_string(), "ur5".to_string()];
    let text = match hub_service::addressing::split_addressee(text, &robots) {
        Some((_, rest)) => rest,
        None => text,
    };
    let request = GroundRequest {
        utterance: text.to_string(),
        robot: None,
        context: DialogueContext::default(),
        speaker: "fuzz".into(),
    };
    let _ = GROUNDER.ground(&request, &WORLD);
});
