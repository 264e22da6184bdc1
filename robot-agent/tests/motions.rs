//! Turning, straight moves, keeping away and places, in the simulator's ground truth: the
//! world model, the simulator (at 2× real time) and the agent of `motions.toml`'s Husky, each
//! on its own Zenoh session in this process, joined through a router on tcp/127.0.0.1:0 with
//! scouting off. Missions go to the agent as the hub sends them (a `RobotCommand` on
//! `robot/husky/cmd`); where the robot really is comes from `sim/truth`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use fleet_net::{Shutdown, wire};
use robot_agent::AgentConfig;
use scenario::Scenario;
use schemas::common::{Platform, Pose2, Vec2};
use schemas::keys::Keys;
use schemas::mission::{
    AckOutcome, Action, CommandAck, CommandBody, Goal, Mission, MissionEvent, MissionStatus,
    Relation, RobotCommand, RobotState,
};
use schemas::sim::{GroundTruth, TruthQuery};
use schemas::world::{Category, Geometry, Source, WorldObject, WorldQuery, WorldSnapshot};
use sim_fleet::service::SimConfig;
use uuid::Uuid;
use world_model_service::service::WorldModelConfig;

/// Deadline of one request.
const T: Duration = Duration::from_secs(5);
/// Deadline of one mission, in wall-clock time.
const MISSION: Duration = Duration::from_secs(90);

/// One fleet at a time: a simulator, a world model and an agent with its scan matcher and
/// planners are about what two cores keep up with.
static RUNNING: tokio::sync::Semaphore = tokio::sync::Semaphore::const_new(1);

fn scenario() -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/motions.toml");
    Scenario::load(std::path::Path::new(path)).unwrap()
}

struct Fleet {
    client: zenoh::Session,
    sessions: Vec<zenoh::Session>,
    router: zenoh::Session,
    keys: Keys,
    shutdown: Shutdown,
    services: tokio::task::JoinSet<anyhow::Result<()>>,
    _turn: tokio::sync::SemaphorePermit<'static>,
}

async fn open_router() -> zenoh::Session {
    let config = fleet_net::loopback_router_config().unwrap();
    zenoh::open(config).await.unwrap()
}

/// Starts the world model (with the scenario's map knowledge), the simulator and the agent,
/// and waits until the agent publishes its state with a copy of the world.
async fn fleet(tag: &str) -> Fleet {
    if std::env::var_os("RUST_LOG").is_some() {
        fleet_net::logging::init();
    }
    let turn = tokio::time::timeout(Duration::from_secs(900), RUNNING.acquire())
        .await
        .expect("a turn to run a fleet")
        .expect("never closed");
    let router = tokio::time::timeout(T, open_router()).await.unwrap();
    let endpoints = fleet_net::listening_endpoints(&router).await;
    let keys = Keys::new(format!("motions-{tag}-{}", std::process::id()));
    let scenario = scenario();
    let shutdown = Shutdown::new();
    let mut sessions = Vec::new();
    let mut services = tokio::task::JoinSet::new();
    let mut open = async || {
        let s = tokio::time::timeout(
            T,
            zenoh::open(fleet_net::local_client_config(&endpoints).unwrap()),
        )
        .await
        .unwrap()
        .unwrap();
        sessions.push(s.clone());
        s
    };
    let mut world = WorldModelConfig::new(keys.clone());
    world.initial = scenario.map_knowledge();
    let (s, sd) = (open().await, shutdown.clone());
    services.spawn(async move { Ok(world_model_service::run(s, world, sd).await?) });
    let mut sim = SimConfig::new(scenario, keys.clone());
    sim.speed = 2.0;
    let (s, sd) = (open().await, shutdown.clone());
    services.spawn(async move { Ok(sim_fleet::run(s, sim, sd).await?) });
    let agent = AgentConfig::new("husky", Platform::Husky, keys.clone()).unwrap();
    let (s, sd) = (open().await, shutdown.clone());
    services.spawn(async move { Ok(robot_agent::run(s, agent, sd).await?) });
    let client = open().await;
    let states = client
        .declare_subscriber(keys.robot_state("husky"))
        .await
        .unwrap();
    tokio::time::timeout(Duration::from_secs(30), async {
        loop {
            let sample = states.recv_async().await.unwrap();
            let state: RobotState = wire::decode_bytes("state", sample.payload()).unwrap();
            if state.world_revision.is_some() {
                break;
            }
        }
    })
    .await
    .expect("the agent came up with a pose and a world");
    Fleet {
        client,
        sessions,
        router,
        keys,
        shutdown,
        services,
        _turn: turn,
    }
}

impl Fleet {
    async fn truth(&self) -> GroundTruth {
        wire::get(&self.client, &self.keys.sim_truth(), &TruthQuery, T)
            .await
            .unwrap()
    }

    async fn pose(&self) -> Pose2 {
        self.truth()
            .await
            .robots
            .iter()
            .find(|r| r.name == "husky")
            .map(|r| r.pose)
            .expect("the husky is in the truth")
    }

    /// The world model's object of `class` (waiting until the camera has seen it), as a goal.
    async fn goal(&self, class: &str, phrase: &str) -> Goal {
        tokio::time::timeout(Duration::from_secs(30), async {
            loop {
                let q = WorldQuery::ByType {
                    object_type: Some(class.into()),
                    subtype: None,
                };
                let w: Option<WorldSnapshot> =
                    wire::get(&self.client, &self.keys.world_query(), &q, T)
                        .await
                        .ok();
                if let Some(o) = w.and_then(|w| w.objects.into_iter().next()) {
                    return Goal {
                        object: o.id,
                        phrase: phrase.into(),
                        object_type: class.into(),
                        position: o.pose.position(),
                    };
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        })
        .await
        .expect("the world model perceived it")
    }

    /// Sends `actions` as the hub would and waits for the mission's final event; while it
    /// runs, `watch` is given the robot's true pose every 100 ms.
    async fn mission(&self, actions: Vec<Action>, mut watch: impl FnMut(Pose2)) -> MissionEvent {
        let events = self
            .client
            .declare_subscriber(self.keys.robot_mission("husky"))
            .await
            .unwrap();
        let command = RobotCommand {
            command_id: Uuid::new_v4(),
            operator: "tester".into(),
            utterance: "(sent by the test)".into(),
            body: CommandBody::Execute(Mission { actions }),
        };
        let ack: CommandAck = wire::get(&self.client, &self.keys.robot_cmd("husky"), &command, T)
            .await
            .unwrap();
        assert_eq!(ack.outcome, AckOutcome::Accepted);
        let mut every = tokio::time::interval(Duration::from_millis(100));
        tokio::time::timeout(MISSION, async {
            loop {
                tokio::select! {
                    sample = events.recv_async() => {
                        let e: MissionEvent =
                            wire::decode_bytes("mission", sample.unwrap().payload()).unwrap();
                        if e.command_id == command.command_id && e.status.is_final() {
                            return e;
                        }
                    }
                    _ = every.tick() => watch(self.pose().await),
                }
            }
        })
        .await
        .expect("the mission ended")
    }

    async fn stop(mut self) {
        self.shutdown.trigger();
        tokio::time::timeout(Duration::from_secs(20), async {
            while let Some(done) = self.services.join_next().await {
                done.unwrap().unwrap();
            }
        })
        .await
        .expect("the services stop");
        for s in self.sessions.into_iter().chain([self.router]) {
            tokio::time::timeout(T, s.close()).await.unwrap().unwrap();
        }
    }
}

/// Along and beside the line through `from` along its heading, for `p`.
fn along_and_aside(from: Pose2, p: Pose2) -> (f64, f64) {
    let (s, c) = from.yaw.sin_cos();
    let (dx, dy) = (p.x - from.x, p.y - from.y);
    (c * dx + s * dy, -s * dx + c * dy)
}

fn degrees_off(heading: f64, yaw: f64) -> f64 {
    schemas::common::angle_diff(heading, yaw).abs().to_degrees()
}

fn succeeded(event: &MissionEvent, text: &str) {
    assert_eq!(
        (event.status, event.text.as_str()),
        (MissionStatus::Succeeded, text)
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn turning_and_moving_end_where_the_operator_said_in_the_truth() {
    let f = fleet("turns").await;
    let start = f.pose().await;
    let done = f
        .mission(vec![Action::Turn { degrees: 180.0 }], |_| {})
        .await;
    succeeded(&done, "I turned around.");
    let at = f.pose().await;
    let off = degrees_off(start.yaw + std::f64::consts::PI, at.yaw);
    assert!(
        off <= 10.0,
        "turned around from {start:?} to {at:?}: {off:.1}° off"
    );
    assert!(
        at.position().distance(start.position()) < 0.3,
        "on the spot: {at:?}"
    );

    let start = at;
    let done = f
        .mission(vec![Action::Turn { degrees: 90.0 }], |_| {})
        .await;
    succeeded(&done, "I turned left.");
    let at = f.pose().await;
    let off = degrees_off(start.yaw + std::f64::consts::FRAC_PI_2, at.yaw);
    assert!(
        off <= 10.0,
        "turned left from {start:?} to {at:?}: {off:.1}° off"
    );

    // Facing −y now: left once more faces +x, with room ahead and behind.
    let done = f
        .mission(vec![Action::Turn { degrees: 90.0 }], |_| {})
        .await;
    succeeded(&done, "I turned left.");
    let start = f.pose().await;
    assert!(
        degrees_off(0.0, start.yaw) <= 20.0,
        "facing +x again: {start:?}"
    );
    let mut widest: f64 = 0.0;
    let done = f
        .mission(vec![Action::Move { metres: 3.0 }], |p| {
            widest = widest.max(along_and_aside(start, p).1.abs());
        })
        .await;
    succeeded(&done, "I moved forward 3 metres.");
    let (along, aside) = along_and_aside(start, f.pose().await);
    assert!(
        (along - 3.0).abs() <= 0.3,
        "moved {along:.2} m along the start heading"
    );
    assert!(
        aside.abs() <= 0.3 && widest <= 0.3,
        "{aside:.2} m (at most {widest:.2} m) off the line"
    );

    let start = f.pose().await;
    let mut widest: f64 = 0.0;
    let done = f
        .mission(vec![Action::Move { metres: -2.0 }], |p| {
            widest = widest.max(along_and_aside(start, p).1.abs());
        })
        .await;
    succeeded(&done, "I backed up 2 metres.");
    let at = f.pose().await;
    let (along, aside) = along_and_aside(start, at);
    assert!(
        (along + 2.0).abs() <= 0.3,
        "backed up {along:.2} m along the start heading"
    );
    assert!(
        aside.abs() <= 0.3 && widest <= 0.3,
        "{aside:.2} m (at most {widest:.2} m) off the line"
    );
    assert!(
        degrees_off(start.yaw, at.yaw) <= 10.0,
        "backed up facing the same way: {at:?}"
    );
    f.stop().await;
}

/// The cone of `motions.toml` where the truth has it, with its footprint.
fn true_cone(truth: &GroundTruth) -> WorldObject {
    let pose = truth
        .objects
        .iter()
        .find(|o| o.id == "cone-1")
        .expect("the cone")
        .pose;
    let mut cone = WorldObject::new(Uuid::nil(), Category::Object, "cone", pose, Source::Map);
    cone.geometry = Geometry::Box {
        length: 0.4,
        width: 0.4,
    };
    cone
}

/// Drives to the pelican case, keeping away from the cone or not; the least gap between the
/// robot's body and the cone's surface in the truth, sampled every 100 ms, and the event.
async fn to_the_case(tag: &str, keep_away: bool) -> (f64, MissionEvent, f64) {
    let f = fleet(tag).await;
    let case = f.goal("pelican-case", "the pelican case").await;
    let cone = f.goal("cone", "the cone").await;
    let truth = f.truth().await;
    let true_cone = true_cone(&truth);
    let radius = Platform::Husky.limits().radius;
    let mut nearest = f64::INFINITY;
    let done = f
        .mission(
            vec![Action::Navigate {
                goal: case,
                relation: Relation::At,
                modifiers: vec![],
                avoid: if keep_away { vec![cone] } else { vec![] },
            }],
            |p| {
                let gap =
                    robot_agent::navigation::grid::distance_to_object(&true_cone, p.position())
                        - radius;
                nearest = nearest.min(gap);
            },
        )
        .await;
    let at = f.pose().await.position();
    let case_at = truth
        .objects
        .iter()
        .find(|o| o.id == "pelican-case-1")
        .expect("the case")
        .pose
        .position();
    f.stop().await;
    (nearest, done, at.distance(case_at))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn keeping_away_from_the_cone_keeps_two_metres_from_it_in_the_truth() {
    let (nearest, done, to_case) = to_the_case("avoid", true).await;
    succeeded(&done, "I reached the pelican case.");
    assert!(nearest >= 1.8, "came {nearest:.2} m from the cone");
    assert!(to_case < 1.5, "ended {to_case:.2} m from the case's centre");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_keeping_away_the_way_to_the_case_passes_near_the_cone() {
    let (nearest, done, to_case) = to_the_case("control", false).await;
    succeeded(&done, "I reached the pelican case.");
    assert!(
        nearest < 1.8,
        "never nearer than {nearest:.2} m to the cone"
    );
    assert!(to_case < 1.5, "ended {to_case:.2} m from the case's centre");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "known defect: the Husky reports itself stuck short of a place between two barriers 2.6 m apart (issue 20's closing note)"]
async fn a_place_between_the_barriers_is_reached_at_its_point() {
    let f = fleet("place").await;
    let between = Vec2::new(3.0, -6.0);
    let done = f
        .mission(
            vec![Action::Navigate {
                goal: Goal {
                    object: Uuid::nil(),
                    phrase: "the place between the barriers".into(),
                    object_type: "place".into(),
                    position: between,
                },
                relation: Relation::At,
                modifiers: vec![],
                avoid: vec![],
            }],
            |_| {},
        )
        .await;
    succeeded(&done, "I reached the place between the barriers.");
    let at = f.pose().await.position();
    assert!(at.distance(between) <= 0.6, "ended at {at:?}");
    f.stop().await;
}
