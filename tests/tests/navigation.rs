//! The navigation stack in the simulator (issue 7): goals around buildings, replanning when
//! an obstacle appears, "behind" relative to the robot, and localisation that keeps the pose
//! estimate near the truth where wheel odometry drifts.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use fleet_net::wire;
use fleet_tests::in_process::{Fleet, T, fleet};
use operator_hub::console::Outcome;
use schemas::common::{Pose2, Vec2};
use schemas::mission::RobotState;
use schemas::sim::{GroundTruth, Odometry, TruthQuery};
use schemas::world::{Category, EditReply, Geometry, Source, WorldEdit, WorldObject};
use uuid::Uuid;
use zenoh::handlers::RingChannel;

async fn truth(f: &Fleet) -> GroundTruth {
    wire::get(&f.session, &f.keys.sim_truth(), &TruthQuery, T)
        .await
        .unwrap()
}

async fn pose(f: &Fleet, robot: &str) -> Pose2 {
    truth(f)
        .await
        .robots
        .iter()
        .find(|r| r.name == robot)
        .map(|r| r.pose)
        .expect("the robot is in the truth")
}

async fn say_ok(f: &Fleet, text: &str) -> String {
    let (outcome, out) = f.say(text, false).await;
    assert_eq!(outcome, Outcome::Succeeded, "{text}: {out}");
    out
}

#[tokio::test(flavor = "multi_thread")]
async fn after_a_100_m_loop_the_estimate_is_within_half_a_metre() {
    let f = fleet("loop", "loop.toml").await;
    // Only the newest of each is kept: a full queue would hold up the session.
    let odometry = f
        .session
        .declare_subscriber(f.keys.sim_odom("husky"))
        .with(RingChannel::new(1))
        .await
        .unwrap();
    let states = f
        .session
        .declare_subscriber(f.keys.robot_state("husky"))
        .with(RingChannel::new(1))
        .await
        .unwrap();
    // Around the building: 25 m a side.
    for corner in ["east", "north", "west", "home"] {
        say_ok(&f, &format!("husky, drive to waypoint {corner}")).await;
    }
    tokio::time::sleep(Duration::from_millis(600)).await;
    let truth = pose(&f, "husky").await;
    let mut estimate = None;
    while let Ok(Some(s)) = states.try_recv() {
        estimate = Some(
            wire::decode_bytes::<RobotState>("state", s.payload())
                .unwrap()
                .pose,
        );
    }
    let mut odom = None;
    while let Ok(Some(s)) = odometry.try_recv() {
        odom = Some(
            wire::decode_bytes::<Odometry>("odom", s.payload())
                .unwrap()
                .pose,
        );
    }
    let (estimate, odom) = (estimate.expect("states"), odom.expect("odometry"));
    let error = estimate.position().distance(truth.position());
    let drift = odom.position().distance(truth.position());
    eprintln!("after the loop: estimate {error:.2} m from the truth, wheel odometry {drift:.2} m");
    assert!(
        error < 0.5,
        "estimate {estimate:?} is {error:.2} m from the truth {truth:?} (odometry drifted {drift:.2} m)"
    );
    assert!(
        drift > error,
        "the wheels alone drifted {drift:.2} m, the estimate {error:.2} m"
    );
    let health = f.health("robot", "husky").await;
    let matched = health.counters.iter().find(|c| c.name == "scans_matched");
    assert!(matched.is_some_and(|c| c.value > 100), "{health:?}");
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_goal_behind_a_building_is_reached_around_it() {
    let f = fleet("around", "loop.toml").await;
    // North is diagonally across the building from the start.
    say_ok(&f, "husky, drive to waypoint north").await;
    let at = pose(&f, "husky").await.position();
    assert!(at.distance(Vec2::new(25.0, 25.0)) < 0.8, "husky at {at:?}");
    f.stop().await;
}

fn crate_at(x: f64, y: f64) -> WorldObject {
    WorldObject {
        id: Uuid::new_v4(),
        category: Category::Object,
        object_type: "crate".into(),
        subtype: None,
        label: None,
        pose: Pose2::new(x, y, 0.0),
        velocity: Vec2::default(),
        geometry: Geometry::Box {
            length: 1.5,
            width: 3.0,
        },
        color: None,
        properties: Default::default(),
        source: Source::Operator("tester".into()),
        observations: 1,
        updated_unix_ms: 0,
        revision: 0,
        provenance: vec![],
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn an_obstacle_that_appears_mid_route_is_driven_around() {
    let f = fleet("replan", "loop.toml").await;
    let (drive, ()) = tokio::join!(f.say("husky, drive to waypoint east", false), async {
        // Once the robot is on its way, a crate is reported across its path.
        tokio::time::timeout(Duration::from_secs(30), async {
            while pose(&f, "husky").await.x < 3.0 {
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        })
        .await
        .expect("the robot set off");
        let _: EditReply = wire::get(
            &f.session,
            &f.keys.world_edit(),
            &WorldEdit::Insert(crate_at(14.0, 0.0)),
            T,
        )
        .await
        .unwrap();
        // Until the robot passes it, its truth never comes within its radius of the crate.
        let obstacle = crate_at(14.0, 0.0);
        tokio::time::timeout(Duration::from_secs(60), async {
            loop {
                let p = pose(&f, "husky").await.position();
                let gap = robot_agent::navigation::grid::distance_to_object(&obstacle, p);
                assert!(gap > 0.3, "husky drove into the crate at {p:?}");
                if p.x > 17.0 {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        })
        .await
        .expect("the robot passed the crate");
    });
    let (outcome, text) = drive;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    let at = pose(&f, "husky").await.position();
    assert!(at.distance(Vec2::new(25.0, 0.0)) < 0.8, "husky at {at:?}");
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn behind_the_barrel_is_its_far_side() {
    let f = fleet("behind", "field.toml").await;
    f.wait_for("barrel", 2).await;
    let start = pose(&f, "husky").await.position();
    say_ok(&f, "husky, go behind the barrel on the left").await;
    let at = pose(&f, "husky").await.position();
    let barrel = truth(&f)
        .await
        .objects
        .into_iter()
        .find(|o| o.id == "barrel-left")
        .expect("the barrel")
        .pose
        .position();
    // Past the barrel along the line from where the robot started.
    let (dx, dy) = (barrel.x - start.x, barrel.y - start.y);
    let beyond = (at.x - barrel.x) * dx + (at.y - barrel.y) * dy;
    assert!(beyond > 0.0, "husky at {at:?}, barrel at {barrel:?}");
    assert!(
        at.distance(barrel) < 2.5,
        "husky at {at:?} is not at the barrel"
    );
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn going_covertly_mid_mission_keeps_the_goal_and_the_road_edge() {
    let f = fleet("covert", "covert.toml").await;
    let scenario = scenario::Scenario::load(&fleet_tests::scenario("covert.toml")).unwrap();
    let roads: Vec<Vec<Vec2>> = scenario
        .map_knowledge()
        .into_iter()
        .filter(|o| o.object_type == "road")
        .filter_map(|o| match o.geometry {
            Geometry::Polygon(p) => Some(p),
            _ => None,
        })
        .collect();
    let charlie = Vec2::new(30.0, 25.0);
    let (drive, trail) = tokio::join!(f.say("husky, drive to waypoint charlie", false), async {
        tokio::time::timeout(Duration::from_secs(30), async {
            while pose(&f, "husky")
                .await
                .position()
                .distance(Vec2::new(0.0, 0.0))
                < 2.0
            {
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        })
        .await
        .expect("the robot set off");
        let (outcome, text) = f.say("husky, go covertly", false).await;
        assert_eq!(outcome, Outcome::Succeeded, "{text}");
        assert!(
            text.contains("I will carry on covertly, to the same goal."),
            "{text}"
        );
        // Give the new plan a moment to bring the robot back to the edge, then follow it.
        tokio::time::sleep(Duration::from_millis(1500)).await;
        let mut trail = Vec::new();
        tokio::time::timeout(Duration::from_secs(90), async {
            loop {
                let p = pose(&f, "husky").await.position();
                trail.push(p);
                if p.distance(charlie) < 1.5 {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        })
        .await
        .expect("the robot reached charlie");
        trail
    });
    let (outcome, text) = drive;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    assert!(
        text.contains("I reached waypoint charlie. [succeeded]"),
        "{text}"
    );
    let far: Vec<(Vec2, f64)> = trail
        .iter()
        .filter(|p| p.distance(charlie) > 3.0)
        .map(|p| (*p, fleet_tests::road_edge_distance(&roads, *p)))
        .filter(|(_, d)| *d > 2.0)
        .collect();
    assert!(
        far.is_empty(),
        "driving covertly, the robot left the road edge: {far:?}"
    );
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn follow_me_keeps_its_distance_and_stops_when_the_person_stops() {
    let f = fleet("follow", "follow.toml").await;
    f.wait_for("person", 1).await;
    let (follow, gaps) = tokio::join!(f.say("husky, follow me", false), async {
        // While following, sample the gap between the robot and the person in the truth.
        let mut gaps = Vec::new();
        tokio::time::timeout(Duration::from_secs(80), async {
            loop {
                let t = truth(&f).await;
                let robot = t.robots[0].pose.position();
                let person = t.people[0].pose.position();
                gaps.push((robot, person, robot.distance(person)));
                if person.x > 33.0 && gaps.len() > 10 {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        })
        .await
        .expect("the person reached the end of their walk");
        gaps
    });
    let (outcome, text) = follow;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    assert!(
        text.contains("I stopped following you. [succeeded]"),
        "{text}"
    );
    // Never closer than a safe distance; kept up while they walked.
    let closest = gaps.iter().map(|g| g.2).fold(f64::INFINITY, f64::min);
    assert!(
        closest > 1.0,
        "came within {closest:.2} m of the person: {gaps:?}"
    );
    let end = pose(&f, "husky").await.position();
    let person = truth(&f).await.people[0].pose.position();
    let gap = end.distance(person);
    assert!(
        (1.0..=3.5).contains(&gap),
        "stopped {gap:.2} m from the person"
    );
    assert!(end.x > 25.0, "the robot followed down the road: {end:?}");
    f.stop().await;
}
