//! Generation and the proactive table on the paper's §5.2 scene (three cones, boxes, crates,
//! barrels, lamp posts, buildings), with the fleet's grounder (CKY + shipped ADCG):
//!
//! - `question/cold`: "drive to the cone" with an empty table: grounding, then an
//!   identifying phrase for each cone by inverse semantics;
//! - `question/warm`: the same with the table filled by earlier requests;
//! - `understand/warm`: "drive to the leftmost cone" with a warm table;
//! - `understand/cold`: the same from scratch.
//!
//! `cargo bench -p grounding-service --bench generation`

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use grounding_service::generation::book::PhraseBook;
use grounding_service::generation::describe::Describer;
use grounding_service::model::{Model, ModelKind, SHIPPED_ADCG};
use grounding_service::parse::Parser;
use grounding_service::scenario_world::ScenarioWorld;
use grounding_service::semantics::world::GroundingWorld;
use grounding_service::{Grounder, ParseGrounder, Reader};
use schemas::grounding::{DialogueContext, GroundRequest, Grounding, RobotContext};

fn request(text: &str, robot: &RobotContext) -> GroundRequest {
    GroundRequest {
        utterance: text.into(),
        robot: Some(robot.clone()),
        context: DialogueContext::default(),
        speaker: "operator".into(),
    }
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/three-cones.toml");
    let scenario = scenario::Scenario::load(&path).unwrap();
    let world = ScenarioWorld::new(&scenario);
    let (name, pose, capabilities) = world.robots[0].clone();
    let robot = RobotContext {
        name: name.clone(),
        pose,
        capabilities,
    };
    let parser = Parser::shipped().unwrap();
    let grounder = ParseGrounder::new(parser.clone(), Reader::shipped(ModelKind::Adcg).unwrap());
    let ask = request("drive to the cone", &robot);
    let Grounding::Ambiguous { question, .. } = grounder.ground(&ask, &world.snapshot).grounding
    else {
        panic!("three cones should ask");
    };

    // How much inverse semantics searched, beside the paper's 551 phrases in 205 s.
    let book = PhraseBook::shipped(&parser);
    let model = Model::from_bytes(SHIPPED_ADCG).unwrap();
    let gw = GroundingWorld::from_snapshot(&world.snapshot, pose, &name, "operator");
    let cones = gw.left_to_right(&gw.of_class("cone"));
    let describer = Describer {
        parser: &parser,
        book: &book,
        model: &model,
    };
    let identified = describer.identify(&gw, None, &cones);
    eprintln!(
        "three-cones: {question:?}; {} phrases in the book, {} searched for this question",
        book.skeletons.len(),
        identified.searched
    );

    let mut group = c.benchmark_group("question");
    group.bench_function("cold", |b| {
        b.iter(|| {
            grounder.clear_tables();
            grounder.ground(&ask, &world.snapshot)
        })
    });
    grounder.ground(&ask, &world.snapshot);
    group.bench_function("warm", |b| {
        b.iter(|| grounder.ground(&ask, &world.snapshot))
    });
    group.finish();

    let understand = request("drive to the leftmost cone", &robot);
    let mut group = c.benchmark_group("understand");
    grounder.ground(&understand, &world.snapshot);
    group.bench_function("warm", |b| {
        b.iter(|| grounder.ground(&understand, &world.snapshot))
    });
    group.bench_function("cold", |b| {
        b.iter(|| {
            grounder.clear_tables();
            grounder.ground(&understand, &world.snapshot)
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
