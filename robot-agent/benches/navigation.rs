//! The navigation planners' cost (issue 7): lattice ARA* on a 100 m × 100 m map, its first
//! solution and the optimal one, and one MPC solve.
//!
//! `cargo bench -p robot-agent --bench navigation`

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use robot_agent::navigation::arastar::{AraStar, Costmap};
use robot_agent::navigation::field::DistanceField;
use robot_agent::navigation::lattice::Lattice;
use robot_agent::navigation::mpc::{Mpc, MpcConfig};
use schemas::common::{Platform, Pose2, Twist2, Vec2};

/// 100 m × 100 m at 0.2 m: two long walls with gaps and 300 scattered 1 m boxes, inflated by
/// 0.65 m (a Husky's radius and margin). Deterministic.
fn field() -> Costmap {
    let (w, h) = (500, 500);
    let mut cost = vec![1.0f32; w * h];
    let mut block = |x0: f64, y0: f64, x1: f64, y1: f64| {
        let inflate = 0.65;
        let cx = |x: f64| ((x / 0.2).floor() as i64).clamp(0, w as i64 - 1) as usize;
        for y in cx(y0 - inflate)..=cx(y1 + inflate) {
            for x in cx(x0 - inflate)..=cx(x1 + inflate) {
                cost[y * w + x] = f32::INFINITY;
            }
        }
    };
    block(30.0, 0.0, 31.0, 80.0);
    block(65.0, 20.0, 66.0, 100.0);
    let mut seed: u64 = 7;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 33) as f64 / (1u64 << 31) as f64
    };
    for _ in 0..300 {
        let (x, y) = (next() * 100.0, next() * 100.0);
        if x.hypot(y) < 8.0 || (100.0 - x).hypot(100.0 - y) < 8.0 {
            continue;
        }
        block(x, y, x + 1.0, y + 1.0);
    }
    Costmap {
        origin: Vec2::new(0.0, 0.0),
        width: w as i32,
        height: h as i32,
        resolution: 0.2,
        cost,
    }
}

fn benches(c: &mut Criterion) {
    let lattice = Arc::new(Lattice::new(0.2, 0.4));
    let map = field();
    let (start, goal) = (Pose2::new(3.0, 3.0, 0.0), Vec2::new(97.0, 97.0));

    let mut probe = AraStar::new(lattice.clone(), map.clone(), goal).expect("goal free");
    let solutions = probe
        .search(start, Duration::from_secs(60))
        .expect("a path");
    for s in &solutions {
        eprintln!(
            "ε = {:.1}: cost {:.1} m after {:.1} ms, {} expansions",
            s.epsilon,
            s.cost,
            s.elapsed.as_secs_f64() * 1e3,
            s.expansions
        );
    }

    let mut group = c.benchmark_group("lattice_arastar_100m");
    group.sample_size(10);
    group.bench_function("first_solution", |b| {
        b.iter(|| {
            let mut search = AraStar::new(lattice.clone(), map.clone(), goal).expect("goal free");
            black_box(search.search(start, Duration::ZERO).expect("a path").len())
        })
    });
    group.bench_function("optimal_solution", |b| {
        b.iter(|| {
            let mut search = AraStar::new(lattice.clone(), map.clone(), goal).expect("goal free");
            black_box(
                search
                    .search(start, Duration::from_secs(60))
                    .expect("a path")
                    .len(),
            )
        })
    });
    group.finish();

    let path: Vec<Vec2> = solutions
        .last()
        .expect("a solution")
        .path
        .iter()
        .map(|p| p.position())
        .collect();
    let field = DistanceField::new(&map);
    let mut mpc = Mpc::new(MpcConfig::new(Platform::Husky.limits()));
    let pose = Pose2::new(3.2, 3.3, 0.3);
    c.bench_function("mpc_solve", |b| {
        b.iter(|| {
            black_box(
                mpc.solve(pose, Twist2 { v: 0.5, w: 0.0 }, &path, &field, 1.0)
                    .twist,
            )
        })
    });
}

/// Mapping and localisation of one scan in the field scenario: match against the world
/// model's map and the robot's own grid, then add the scan to the grid.
fn localisation(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/field.toml");
    let scenario = scenario::Scenario::load(std::path::Path::new(path)).expect("shipped scenario");
    let world = sim_fleet::world::SimWorld::new(&scenario);
    let mut sensors = sim_fleet::sensors::Sensors::new(1, Default::default());
    let truth = world.robots[0].pose;
    let drifted = Pose2::new(truth.x + 0.3, truth.y - 0.2, truth.yaw + 0.04);
    let scan = sensors.laser_scan(&world, 0, drifted);
    // The map knowledge plus every object, as the world model holds them after a while.
    let known = scenario.map_knowledge();
    let mut localiser = robot_agent::perception::localise::Localiser::new();
    for _ in 0..20 {
        localiser.on_scan(&scan, &known);
    }
    c.bench_function("localise_and_map_one_scan", |b| {
        b.iter(|| black_box(localiser.clone().on_scan(&scan, &known).accepted))
    });
}

/// Maximum-entropy IRL of the covert planner on the shipped demonstrations.
fn covert_training(c: &mut Criterion) {
    #[derive(serde::Deserialize)]
    struct File {
        scenario: String,
        objects: Vec<schemas::world::WorldObject>,
        demos: Vec<Demo>,
    }
    #[derive(serde::Deserialize)]
    struct Demo {
        path: Vec<Vec2>,
    }
    let file: File =
        serde_json::from_str(include_str!("../data/covert-demos.json")).expect("demos");
    let paths: Vec<Vec<Vec2>> = file.demos.into_iter().map(|d| d.path).collect();
    let mut group = c.benchmark_group("covert_irl");
    group.sample_size(10);
    group.bench_function("train_8_demonstrations_150_iterations", |b| {
        b.iter(|| {
            black_box(
                robot_agent::navigation::covert::train(&file.objects, &paths, &file.scenario, 150)
                    .expect("trains")
                    .weights
                    .log_likelihood,
            )
        })
    });
    group.finish();
}

criterion_group!(navigation, benches, localisation, covert_training);
criterion_main!(navigation);
