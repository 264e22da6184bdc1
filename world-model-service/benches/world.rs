//! World-model speed on this machine:
//!
//! - `ingest/frame`: one camera frame of 50 detections into a world of 500 tracked objects
//!   (the fleet's load is 10 robots × 10 Hz = 100 such frames a second); `ingest/
//!   frame_durable`: the same with the store on disk, one durable commit per frame;
//! - `query/region`, `query/nearest`: a 10 m square region and the 5 nearest, among 10,000
//!   objects, in process;
//! - then the region query's round trip over Zenoh on loopback, p50 and p99.
//!
//! `cargo bench -p world-model-service --bench world`

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group};
use schemas::common::{Pose2, Vec2};
use schemas::keys::Keys;
use schemas::sim::{Detection, Detections};
use schemas::world::{Category, Source, WorldObject, WorldQuery, WorldSnapshot};
use uuid::Uuid;
use world_model_service::ingest::{Gates, ingest};
use world_model_service::store::Store;
use world_model_service::track::Tracks;

/// A reproducible spread of points over a square of side `size` metres.
fn points(n: usize, size: f64) -> Vec<Vec2> {
    let mut seed: u64 = 11;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| Vec2::new(next() * size, next() * size))
        .collect()
}

fn objects(n: usize, size: f64) -> Vec<WorldObject> {
    points(n, size)
        .into_iter()
        .map(|p| {
            WorldObject::new(
                Uuid::new_v4(),
                Category::Object,
                "barrel",
                Pose2::new(p.x, p.y, 0.0),
                Source::Map,
            )
        })
        .collect()
}

fn region() -> WorldQuery {
    WorldQuery::InPolygon(vec![
        Vec2::new(100.0, 100.0),
        Vec2::new(110.0, 100.0),
        Vec2::new(110.0, 110.0),
        Vec2::new(100.0, 110.0),
    ])
}

/// Times frames into `store` after ten to settle its tracks, committing each (a no-op for a
/// store in memory); returns the store.
fn steady_ingest(
    c: &mut Criterion,
    name: &str,
    mut store: Store,
    frame_of: &dyn Fn(usize) -> Detections,
) -> Store {
    let mut tracks = Tracks::default();
    let mut frame = |store: &mut Store, k: usize| {
        let changes = ingest(
            store,
            &mut tracks,
            &frame_of(k),
            Gates::default(),
            k as u64 * 10,
        );
        store.commit().unwrap();
        changes
    };
    for k in 0..10 {
        frame(&mut store, k);
    }
    let mut k = 10;
    c.bench_function(name, |b| {
        b.iter(|| {
            k += 1;
            frame(&mut store, k)
        })
    });
    store
}

fn bench(c: &mut Criterion) {
    // Ingest: 500 objects of 5 classes; each frame sees 50 of them again, with noise.
    let classes = ["barrel", "cone", "crate", "box", "gas-can"];
    let spots = points(500, 60.0);
    let frame_of = |k: usize| Detections {
        robot: format!("robot-{}", k % 10),
        sim_time_ms: k as u64 * 10,
        robot_pose: Pose2::default(),
        detections: (0..50)
            .map(|j| {
                let i = (k * 50 + j) % spots.len();
                Detection {
                    object_type: classes[i % classes.len()].into(),
                    subtype: None,
                    color: None,
                    position: Vec2::new(spots[i].x + 0.05 * ((j % 3) as f64 - 1.0), spots[i].y),
                    size: None,
                    confidence: 0.9,
                    is_person: false,
                }
            })
            .collect(),
    };
    let store = steady_ingest(c, "ingest/frame", Store::new(), &frame_of);
    eprintln!("ingest: {} tracked objects after the run", store.len());
    // The same, kept on disk: each frame's changes are one durable commit.
    let path = std::env::temp_dir().join(format!("bench-world-{}.redb", std::process::id()));
    let durable = Store::open(&path).unwrap();
    drop(steady_ingest(c, "ingest/frame_durable", durable, &frame_of));
    let _ = std::fs::remove_file(&path);

    let mut store = Store::new();
    for o in objects(10_000, 200.0) {
        store.insert(o).unwrap();
    }
    let nearest = WorldQuery::Nearest {
        point: Vec2::new(105.0, 105.0),
        k: 5,
    };
    c.bench_function("query/region", |b| {
        b.iter(|| store.query(&region()).unwrap())
    });
    c.bench_function("query/nearest", |b| {
        b.iter(|| store.query(&nearest).unwrap())
    });
}

criterion_group!(benches, bench);

/// The region query over Zenoh on loopback: the world model in this process behind a router
/// session, asked by a client session.
fn zenoh_round_trip() {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let fleet = format!("bench-{}", std::process::id());
        let args = fleet_net::NetArgs {
            fleet: fleet.clone(),
            mode: Some(fleet_net::Mode::Router),
            listen: vec!["tcp/127.0.0.1:0".into()],
            no_multicast_scouting: true,
            ..fleet_net::NetArgs::default()
        };
        let router = fleet_net::open(args.to_config(fleet_net::Mode::Router).unwrap())
            .await
            .unwrap();
        let endpoint = fleet_net::listening_endpoints(&router).await.remove(0);
        let keys = Keys::new(fleet);
        let mut config = world_model_service::WorldModelConfig::new(keys.clone());
        config.initial = objects(10_000, 200.0);
        let shutdown = fleet_net::Shutdown::new();
        let service = tokio::spawn(world_model_service::run(
            router.clone(),
            config,
            shutdown.clone(),
        ));
        let client = fleet_net::open(fleet_net::local_client_config(&[endpoint]).unwrap())
            .await
            .unwrap();
        let ask = || async {
            let _: WorldSnapshot = fleet_net::wire::get(
                &client,
                &keys.world_query(),
                &region(),
                Duration::from_secs(5),
            )
            .await
            .unwrap();
        };
        // Until the service answers, then a warm-up.
        for _ in 0..50 {
            let probe: Result<WorldSnapshot, _> = fleet_net::wire::get(
                &client,
                &keys.world_query(),
                &region(),
                Duration::from_millis(500),
            )
            .await;
            if probe.is_ok() {
                break;
            }
        }
        for _ in 0..200 {
            ask().await;
        }
        let mut times: Vec<Duration> = Vec::with_capacity(2000);
        for _ in 0..2000 {
            let started = Instant::now();
            ask().await;
            times.push(started.elapsed());
        }
        times.sort();
        let at = |q: f64| times[((times.len() - 1) as f64 * q) as usize];
        println!(
            "zenoh/region round trip (loopback, 10,000 objects, {} queries): p50 {:?}, p99 {:?}",
            times.len(),
            at(0.5),
            at(0.99)
        );
        shutdown.trigger();
        let _ = service.await;
    });
}

fn main() {
    benches();
    zenoh_round_trip();
    Criterion::default().configure_from_args().final_summary();
}
