//! Mission planning and execution in the simulator (issue 6): the running plan changes with
//! "instead" and "after that", "stop" halts at once, and a platform without the capability
//! says it cannot. Every robot runs its agent, the hub grounds, the simulator holds the truth.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use fleet_net::wire;
use fleet_tests::in_process::{Fleet, T, fleet, say};
use operator_hub::console::Outcome;
use schemas::behavior::{MissionTree, TreeNode};
use schemas::common::{Pose2, Vec2};
use schemas::sim::{DriveCommand, GroundTruth, TruthQuery};

async fn pose(f: &Fleet, robot: &str) -> Pose2 {
    let truth: GroundTruth = wire::get(&f.session, &f.keys.sim_truth(), &TruthQuery, T)
        .await
        .unwrap();
    truth
        .robots
        .iter()
        .find(|r| r.name == robot)
        .map(|r| r.pose)
        .expect("the robot is in the truth")
}

/// Waits until the robot has driven `metres` from where it was.
async fn wait_until_moved(f: &Fleet, robot: &str, metres: f64) {
    let start = pose(f, robot).await.position();
    tokio::time::timeout(Duration::from_secs(30), async {
        while pose(f, robot).await.position().distance(start) < metres {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await
    .expect("the robot started driving");
}

fn names(node: &TreeNode, out: &mut Vec<String>) {
    out.push(node.name.clone());
    for c in &node.children {
        names(c, out);
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn instead_replaces_the_running_plan() {
    let f = fleet("instead", "field.toml").await;
    let trees = f
        .session
        .declare_subscriber(f.keys.robot_tree("husky"))
        .await
        .unwrap();
    let (first, second) = tokio::join!(
        say(&f.session, &f.keys, "husky, drive to waypoint bravo", false),
        async {
            wait_until_moved(&f, "husky", 1.0).await;
            f.say("husky, instead navigate to waypoint alpha", false)
                .await
        }
    );
    let (outcome, text) = second;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    assert!(
        text.contains("I reached waypoint alpha. [succeeded]"),
        "{text}"
    );
    let (outcome, text) = first;
    assert_eq!(outcome, Outcome::Canceled, "{text}");
    assert!(text.contains("[canceled]"), "{text}");

    // The truth: at alpha (10, -3), nowhere near bravo (25, 0).
    let at = pose(&f, "husky").await.position();
    assert!(at.distance(Vec2::new(10.0, -3.0)) < 0.8, "husky at {at:?}");

    // The published trees: bravo's mission canceled, alpha's planned by expansion.
    let mut seen = Vec::new();
    while let Ok(Some(sample)) = trees.try_recv() {
        seen.push(
            schemas::codec::decode_json::<MissionTree>(&sample.payload().to_bytes()).unwrap(),
        );
    }
    let mut all = Vec::new();
    for t in &seen {
        names(&t.tree, &mut all);
    }
    assert!(all.iter().any(|n| n == "near(waypoint bravo)?"), "{all:?}");
    assert!(
        all.iter().any(|n| n == "approach(waypoint alpha)"),
        "{all:?}"
    );
    assert!(
        seen.iter()
            .any(|t| t.status == schemas::mission::MissionStatus::Canceled),
        "the replaced mission's tree was published as canceled"
    );
    assert!(seen.iter().any(|t| {
        t.expansions
            .iter()
            .any(|e| e == "near(waypoint alpha) failed: expanded with approach")
    }));
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn after_that_appends_to_the_running_plan() {
    let f = fleet("after", "field.toml").await;
    f.wait_for("cone", 1).await;
    let trees = f
        .session
        .declare_subscriber(f.keys.robot_tree("husky"))
        .await
        .unwrap();
    let (first, second) = tokio::join!(
        say(&f.session, &f.keys, "husky, drive to the cone", false),
        async {
            wait_until_moved(&f, "husky", 0.5).await;
            f.say("husky, after that navigate to waypoint alpha", false)
                .await
        }
    );
    let (outcome, text) = second;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    assert!(
        text.contains("I reached waypoint alpha. [succeeded]"),
        "{text}"
    );
    let (outcome, text) = first;
    assert_eq!(
        outcome,
        Outcome::Succeeded,
        "the first mission ran to its end: {text}"
    );
    assert!(text.contains("I reached the cone."), "{text}");
    let at = pose(&f, "husky").await.position();
    assert!(at.distance(Vec2::new(10.0, -3.0)) < 0.8, "husky at {at:?}");

    // One tree served both commands, the appended goal after the first.
    let mut both = None;
    while let Ok(Some(sample)) = trees.try_recv() {
        let t: MissionTree = schemas::codec::decode_json(&sample.payload().to_bytes()).unwrap();
        if t.commands.len() == 2 {
            both = Some(t);
        }
    }
    let tree = both.expect("a tree with both commands was published");
    assert_eq!(tree.tree.children.len(), 2, "{tree:?}");
    let mut second = Vec::new();
    names(&tree.tree.children[1], &mut second);
    assert!(
        second.iter().any(|n| n == "near(waypoint alpha)?"),
        "{second:?}"
    );
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn stop_halts_within_one_tick() {
    let f = fleet("stop", "field.toml").await;
    let drives = f
        .session
        .declare_subscriber(f.keys.sim_cmd_vel("husky"))
        .await
        .unwrap();
    let (first, (second, stopped_at)) = tokio::join!(
        say(&f.session, &f.keys, "husky, drive to waypoint bravo", false),
        async {
            wait_until_moved(&f, "husky", 1.5).await;
            let reply = f.say("husky, stop", false).await;
            let stopped = Instant::now();
            // From the stop's confirmation on, note when each velocity command arrives.
            while drives.try_recv().ok().flatten().is_some() {}
            let mut after = Vec::new();
            while stopped.elapsed() < Duration::from_millis(800) {
                while let Ok(Some(sample)) = drives.try_recv() {
                    let cmd =
                        wire::decode_bytes::<DriveCommand>("cmd_vel", sample.payload()).unwrap();
                    after.push((stopped.elapsed(), cmd.twist));
                }
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
            (reply, after)
        }
    );
    let (outcome, text) = second;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    let (outcome, text) = first;
    assert_eq!(outcome, Outcome::Canceled, "{text}");
    assert!(text.contains("Stopped. [canceled]"), "{text}");

    // Within one tick (100 ms) of the stop, nothing drives the base any more: a command
    // already in flight may land, none is sent later.
    let late: Vec<_> = stopped_at
        .iter()
        .filter(|(at, t)| *at > Duration::from_millis(150) && (t.v != 0.0 || t.w != 0.0))
        .collect();
    assert!(
        late.is_empty(),
        "the base was driven after the stop: {stopped_at:?}"
    );
    // In the truth the base has braked and stays put.
    let a = pose(&f, "husky").await.position();
    tokio::time::sleep(Duration::from_millis(700)).await;
    let b = pose(&f, "husky").await.position();
    assert!(a.distance(b) < 0.05, "still moving: {a:?} → {b:?}");
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_platform_without_the_capability_says_it_cannot() {
    let f = fleet("cannot", "field.toml").await;
    f.wait_for("debris", 1).await;
    let (outcome, text) = f.say("husky, clear the debris", false).await;
    assert_eq!(outcome, Outcome::Failed, "{text}");
    assert!(
        text.contains("I can't clear the debris: that needs an arm that can pick things up and set them down, and a husky has none"),
        "{text}"
    );
    f.stop().await;
}

/// "two" for 2, as the description says it.
fn number_word(n: usize) -> &'static str {
    ["no", "a", "two", "three", "four", "five", "six"]
        .get(n)
        .copied()
        .unwrap_or("many")
}

#[tokio::test(flavor = "multi_thread")]
async fn a_report_names_exactly_the_objects_in_view_with_counts() {
    let f = fleet("report", "field.toml").await;
    f.wait_for("barrel", 2).await;
    let (outcome, text) = f.say("husky, report", false).await;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    let report = text
        .lines()
        .find(|l| l.starts_with("husky: I see") || l.starts_with("husky: I don't see"))
        .expect("a description")
        .to_string();
    eprintln!("{report}");
    let truth: GroundTruth = wire::get(&f.session, &f.keys.sim_truth(), &TruthQuery, T)
        .await
        .unwrap();
    let robot = truth
        .robots
        .iter()
        .find(|r| r.name == "husky")
        .unwrap()
        .pose;
    // Per class: objects well inside the camera's view (9.5 m, ±28°), and any near its edge.
    let mut inside: std::collections::BTreeMap<String, (usize, bool)> = Default::default();
    for o in truth.objects.iter().chain(truth.people.iter()) {
        let local = robot.to_local(o.pose.position());
        let (range, bearing) = (
            local.x.hypot(local.y),
            local.y.atan2(local.x).abs().to_degrees(),
        );
        let word = o.object_type.replace('-', " ");
        let entry = inside.entry(word).or_default();
        if range <= 9.5 && bearing <= 28.0 {
            entry.0 += 1;
        } else if range <= 10.5 && bearing <= 32.0 {
            entry.1 = true;
        }
    }
    for (word, (n, edge)) in &inside {
        let named = report.contains(word.as_str());
        if *edge {
            continue;
        }
        if *n == 0 {
            assert!(!named, "{word:?} is out of view but named: {report}");
            continue;
        }
        assert!(named, "{word:?} ({n} in view) is not named: {report}");
        // The count comes within the three words before the noun.
        let at = report.find(word.as_str()).unwrap();
        let before: Vec<&str> = report[..at].split_whitespace().rev().take(3).collect();
        let count = number_word(*n);
        assert!(
            before.contains(&count) || (*n == 1 && before.contains(&"an")),
            "{word:?}: {n} in view, counted as {before:?}: {report}"
        );
    }
    f.stop().await;
}

/// The barrel of a snapshot nearest to (x, y).
fn nearest(
    snapshot: &schemas::world::WorldSnapshot,
    x: f64,
    y: f64,
) -> &schemas::world::WorldObject {
    snapshot
        .objects
        .iter()
        .min_by(|a, b| {
            let p = Vec2::new(x, y);
            a.pose
                .position()
                .distance(p)
                .total_cmp(&b.pose.position().distance(p))
        })
        .expect("an object")
}

/// The pushes recorded in an object's provenance: what each measured of "full".
fn pushes(o: &schemas::world::WorldObject) -> Vec<f64> {
    o.provenance
        .iter()
        .filter_map(|p| match &p.act {
            schemas::world::Act::Measured { property, p_true } if property == "full" => {
                Some(*p_true)
            }
            _ => None,
        })
        .collect()
}

/// Paper §5.4: both barrels declared full; pushing the leftmost finds it empty and the
/// operator is told so before the push is reported; "the full barrel" is then the other
/// one, and pushing it agrees with what was said, so nothing is corrected.
#[tokio::test(flavor = "multi_thread")]
async fn interactive_estimation_corrects_a_wrong_declaration_and_not_a_right_one() {
    use schemas::world::{WorldQuery, WorldSnapshot};
    let f = fleet("estimation", "estimation.toml").await;
    f.wait_for("barrel", 2).await;
    for declared in [
        "the leftmost barrel is full",
        "the rightmost barrel is full",
    ] {
        let (outcome, text) = f.say(declared, false).await;
        assert_eq!(outcome, Outcome::Succeeded, "{text}");
        assert!(text.contains("Noted"), "{text}");
    }
    let (outcome, text) = f.say("push the leftmost barrel", false).await;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    let corrected = text
        .find("barrel is empty, not full.")
        .unwrap_or_else(|| panic!("no correction: {text}"));
    let pushed = text
        .find("I pushed the leftmost barrel. [succeeded]")
        .unwrap_or_else(|| panic!("no report of the push: {text}"));
    assert!(corrected < pushed, "the correction comes first: {text}");

    let (outcome, text) = f.say("push the full barrel", false).await;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    assert!(
        text.contains("I pushed the full barrel. [succeeded]"),
        "{text}"
    );
    assert!(
        !text.contains("not full") && !text.contains("empty"),
        "{text}"
    );

    // The truth of what was pushed, in the world model: the left barrel once (found
    // empty), the right barrel once (found full).
    let barrels: WorldSnapshot = wire::get(
        &f.session,
        &f.keys.world_query(),
        &WorldQuery::ByType {
            object_type: Some("barrel".into()),
            subtype: None,
        },
        T,
    )
    .await
    .unwrap();
    let (left, right) = (nearest(&barrels, 4.0, 1.2), nearest(&barrels, 4.0, -1.2));
    assert_eq!(pushes(left).len(), 1, "{:?}", left.provenance);
    assert!(pushes(left)[0] < 0.5);
    assert_eq!(pushes(right).len(), 1, "{:?}", right.provenance);
    assert!(pushes(right)[0] > 0.5);
    let p = |o: &schemas::world::WorldObject| o.properties["full"].p_true();
    assert!(
        p(left) < 0.5 && p(right) > 0.9,
        "beliefs {} and {}",
        p(left),
        p(right)
    );
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_husky_asked_to_push_says_it_cannot() {
    let f = fleet("husky-push", "field.toml").await;
    f.wait_for("barrel", 2).await;
    let (outcome, text) = f.say("husky, push the left barrel", false).await;
    assert_eq!(outcome, Outcome::Failed, "{text}");
    assert!(
        text.contains("I can't push the left barrel: that needs"),
        "{text}"
    );
    assert!(text.contains("and a husky has none"), "{text}");
    f.stop().await;
}

/// Paper §5.5: "clear the debris" is one planned mission (approach, grasp, lift, carry,
/// place), and in the simulator's truth the debris ends outside the passage, set down.
#[tokio::test(flavor = "multi_thread")]
async fn clearing_the_debris_moves_it_out_of_the_passage() {
    let f = fleet("passage", "passage.toml").await;
    f.wait_for("barrier", 2).await;
    f.wait_for("debris", 1).await;
    let trees = f
        .session
        .declare_subscriber(f.keys.robot_tree("roman"))
        .with(zenoh::handlers::RingChannel::new(16))
        .await
        .unwrap();
    let (outcome, text) = f.say("clear the debris", false).await;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    assert!(text.contains("I cleared the debris. [succeeded]"), "{text}");

    let truth: GroundTruth = wire::get(&f.session, &f.keys.sim_truth(), &TruthQuery, T)
        .await
        .unwrap();
    let debris = truth
        .objects
        .iter()
        .find(|o| o.id == "debris-1")
        .expect("the debris is in the truth")
        .pose
        .position();
    let in_passage = (4.9..=7.1).contains(&debris.x) && (6.2..=9.8).contains(&debris.y);
    assert!(
        !in_passage,
        "the debris is still in the passage at {debris:?}"
    );
    let roman = pose(&f, "roman").await.position();
    assert!(
        debris.distance(roman) > 0.6,
        "the debris was set down, not carried: {debris:?}, roman at {roman:?}"
    );
    // The world model knows where it now is.
    f.wait_for("debris", 1).await;
    let seen: schemas::world::WorldSnapshot = wire::get(
        &f.session,
        &f.keys.world_query(),
        &schemas::world::WorldQuery::ByType {
            object_type: Some("debris".into()),
            subtype: None,
        },
        T,
    )
    .await
    .unwrap();
    assert!(
        seen.objects
            .iter()
            .any(|o| o.pose.position().distance(debris) < 0.5),
        "world model: {:?}, truth {debris:?}",
        seen.objects.iter().map(|o| o.pose).collect::<Vec<_>>()
    );
    // One plan of the whole job, found by expansion: reach, grasp, lift, be at the
    // drop-off (carrying there if the robot is not already), place.
    let mut all = Vec::new();
    while let Ok(Some(sample)) = trees.try_recv() {
        let tree =
            schemas::codec::decode_json::<MissionTree>(&sample.payload().to_bytes()).unwrap();
        names(&tree.tree, &mut all);
    }
    for step in [
        "prep_to_grasp(",
        "grasp(",
        "lift(",
        "at_point(",
        "place_clear",
    ] {
        assert!(
            all.iter().any(|n| n.starts_with(step)),
            "{step} not in {all:?}"
        );
    }
    f.stop().await;
}
