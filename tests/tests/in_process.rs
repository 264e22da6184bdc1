//! Several services in one process, each on its own Zenoh session: the shape services take
//! (a session and a shutdown signal) lets one test drive the whole fleet directly.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use fleet_net::wire;
use fleet_tests::in_process::{T, fleet};
use operator_hub::console::{self, Outcome, SayOptions};
use schemas::common::ServiceHealth;
use schemas::mission::{AckOutcome, Action, CommandAck, CommandBody, Mission, RobotCommand};
use schemas::world::{WorldQuery, WorldSnapshot};
use uuid::Uuid;

#[tokio::test(flavor = "multi_thread")]
async fn two_cones_ask_a_question_and_the_answer_drives() {
    let f = fleet("ask", "two-cones.toml").await;
    f.wait_for("cone", 2).await;

    let (outcome, text) = f.say("drive to the cone", true).await;
    assert_eq!(outcome, Outcome::Asked, "{text}");
    let reply: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(reply["type"], "question");
    assert_eq!(
        reply["text"],
        "Did you mean the left cone or the right cone?"
    );
    assert_eq!(reply["candidates"].as_array().map(Vec::len), Some(2));

    let (outcome, text) = f.say("the left one", false).await;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    assert!(
        text.contains("I reached the left cone. [succeeded]"),
        "{text}"
    );
    // The question's phrases went into the grounding service's lookup table.
    let health = f.health("grounding", "grounding").await;
    let count = |name: &str| {
        health
            .counters
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.value)
    };
    assert!(count("table_size").is_some_and(|n| n > 0), "{health:?}");
    assert!(count("table_misses").is_some_and(|n| n > 0), "{health:?}");
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn unknown_words_and_unknown_robots_get_clear_answers() {
    let f = fleet("words", "one-cone.toml").await;
    let (outcome, text) = f.say("flarb to the zorp", true).await;
    assert_eq!(outcome, Outcome::NotUnderstood);
    let reply: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(reply["type"], "not_understood");
    assert_eq!(reply["unknown_words"], serde_json::json!(["flarb", "zorp"]));

    let mut options = SayOptions {
        operator: "tester".into(),
        robot: Some("optimus".into()),
        json: false,
        answer_timeout: T,
        mission_timeout: T,
        hub_grace: operator_hub::console::HUB_GRACE,
    };
    let mut out = Vec::new();
    let outcome = console::say(&f.session, &f.keys, &options, "report", &mut out)
        .await
        .unwrap();
    assert_eq!(outcome, Outcome::Failed);
    assert!(String::from_utf8_lossy(&out).contains("I don't know a robot named \"optimus\""));
    options.robot = Some("husky".into());
    let (outcome, _) = (
        console::say(&f.session, &f.keys, &options, "report", &mut Vec::new())
            .await
            .unwrap(),
        (),
    );
    assert_eq!(outcome, Outcome::Succeeded);
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn malformed_payloads_get_an_error_reply_and_are_counted() {
    let f = fleet("garbage", "one-cone.toml").await;
    for (key, role, name) in [
        (f.keys.hub_say("op"), "hub", "hub"),
        (f.keys.world_query(), "world", "world-model"),
        (f.keys.robot_cmd("husky"), "robot", "husky"),
    ] {
        let before = f.health(role, name).await.malformed;
        let replies = f
            .session
            .get(&key)
            .payload(vec![9u8, 9, 9, 9, 9])
            .timeout(T)
            .await
            .unwrap();
        let reply = tokio::time::timeout(T, replies.recv_async())
            .await
            .expect("an answer")
            .expect("a reply");
        let err = reply.result().expect_err("an error reply");
        let err: schemas::common::ServiceError =
            schemas::decode(&err.payload().to_bytes()).unwrap();
        assert!(
            err.message.contains("protocol version"),
            "{key}: {}",
            err.message
        );
        assert_eq!(f.health(role, name).await.malformed, before + 1, "{key}");
    }
    // A malformed publication cannot be answered, but it is counted.
    let before = f.health("world", "world-model").await.malformed;
    f.session
        .put(f.keys.detections("husky"), vec![1u8, 0, 99, 0])
        .await
        .unwrap();
    tokio::time::timeout(T, async {
        while f.health("world", "world-model").await.malformed == before {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await
    .expect("the bad detection frame was counted");

    // A well-formed edit with a position that is not a number: an error reply, a count,
    // and the model as it was.
    let before = f.health("world", "world-model").await;
    let revision = |s: &WorldSnapshot| s.revision;
    let all: WorldSnapshot = wire::get(&f.session, &f.keys.world_query(), &WorldQuery::All, T)
        .await
        .unwrap();
    let mut bad = schemas::world::WorldObject::new(
        Uuid::new_v4(),
        schemas::world::Category::Object,
        "cone",
        schemas::common::Pose2::new(f64::NAN, 0.0, 0.0),
        schemas::world::Source::Operator("tester".into()),
    );
    bad.label = Some("nan".into());
    let refused: Result<schemas::world::EditReply, _> = wire::get(
        &f.session,
        &f.keys.world_edit(),
        &schemas::world::WorldEdit::Insert(bad),
        T,
    )
    .await;
    let message = refused.expect_err("refused").to_string();
    assert!(message.contains("not a finite number"), "{message}");
    let after = f.health("world", "world-model").await;
    let refused_edits = |h: &ServiceHealth| {
        h.counters
            .iter()
            .find(|c| c.name == "refused_edits")
            .map_or(0, |c| c.value)
    };
    assert_eq!(refused_edits(&after), refused_edits(&before) + 1);
    let now: WorldSnapshot = wire::get(&f.session, &f.keys.world_query(), &WorldQuery::All, T)
        .await
        .unwrap();
    assert!(revision(&now) >= revision(&all));
    assert!(
        now.objects
            .iter()
            .all(|o| o.label.as_deref() != Some("nan"))
    );
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_retried_command_runs_once() {
    let f = fleet("retry", "one-cone.toml").await;
    let command = RobotCommand {
        command_id: Uuid::new_v4(),
        operator: "tester".into(),
        utterance: "report".into(),
        body: CommandBody::Execute(Mission {
            actions: vec![Action::Report],
        }),
    };
    let key = f.keys.robot_cmd("husky");
    let first: CommandAck = wire::get(&f.session, &key, &command, T).await.unwrap();
    let second: CommandAck = wire::get(&f.session, &key, &command, T).await.unwrap();
    assert_eq!(first.outcome, AckOutcome::Accepted);
    assert_eq!(second.outcome, AckOutcome::Duplicate);

    // A husky has no arm: pushing is refused in words, not attempted.
    let push = RobotCommand {
        command_id: Uuid::new_v4(),
        body: CommandBody::Execute(Mission {
            actions: vec![Action::Push {
                goal: schemas::mission::Goal {
                    object: Uuid::new_v4(),
                    phrase: "the barrel".into(),
                    object_type: "barrel".into(),
                    position: schemas::common::Vec2::new(1.0, 0.0),
                },
            }],
        }),
        ..command
    };
    let ack: CommandAck = wire::get(&f.session, &key, &push, T).await.unwrap();
    match ack.outcome {
        AckOutcome::Rejected { reason } => assert!(reason.contains("push the barrel"), "{reason}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn edits_by_id_feed_the_change_stream_in_revision_order() {
    use schemas::world::{ChangeKind, EditReply, WorldChange, WorldEdit};

    let f = fleet("edit", "one-cone.toml").await;
    let changes = f
        .session
        .declare_subscriber(f.keys.world_changes())
        .await
        .unwrap();
    let waypoints: WorldSnapshot = wire::get(
        &f.session,
        &f.keys.world_query(),
        &WorldQuery::ByLabel("road-1".into()),
        T,
    )
    .await
    .unwrap();
    assert_eq!(
        waypoints.objects.len(),
        1,
        "map knowledge is in the model from the start"
    );

    let mut marker = waypoints.objects[0].clone();
    marker.id = Uuid::new_v4();
    marker.label = Some("charlie".into());
    marker.category = schemas::world::Category::Waypoint;
    marker.object_type = "waypoint".into();
    marker.geometry = schemas::world::Geometry::Point;
    let inserted: EditReply = wire::get(
        &f.session,
        &f.keys.world_edit(),
        &WorldEdit::Insert(marker.clone()),
        T,
    )
    .await
    .unwrap();
    let again = wire::get::<_, EditReply>(
        &f.session,
        &f.keys.world_edit(),
        &WorldEdit::Insert(marker.clone()),
        T,
    )
    .await;
    assert!(again.unwrap_err().to_string().contains("already exists"));
    marker.pose.x += 1.0;
    let modified: EditReply = wire::get(
        &f.session,
        &f.keys.world_edit(),
        &WorldEdit::Modify(marker.clone()),
        T,
    )
    .await
    .unwrap();
    let deleted: EditReply = wire::get(
        &f.session,
        &f.keys.world_edit(),
        &WorldEdit::Delete(marker.id),
        T,
    )
    .await
    .unwrap();
    assert!(inserted.revision < modified.revision && modified.revision < deleted.revision);

    // The feed carries every change (perception's too) with revisions that only grow.
    let mut last = 0;
    let mut seen = Vec::new();
    tokio::time::timeout(T, async {
        while seen.len() < 3 {
            let sample = changes.recv_async().await.unwrap();
            let change: WorldChange = schemas::decode(&sample.payload().to_bytes()).unwrap();
            assert!(
                change.revision > last,
                "revision {} after {last}",
                change.revision
            );
            last = change.revision;
            match change.change {
                ChangeKind::Inserted(o) | ChangeKind::Modified(o) if o.id == marker.id => {
                    seen.push(change.revision)
                }
                ChangeKind::Deleted(id) if id == marker.id => seen.push(change.revision),
                _ => {}
            }
        }
    })
    .await
    .expect("all three edits on the feed");
    assert_eq!(
        seen,
        [inserted.revision, modified.revision, deleted.revision]
    );
    let gone: WorldSnapshot = wire::get(
        &f.session,
        &f.keys.world_query(),
        &WorldQuery::ById(marker.id),
        T,
    )
    .await
    .unwrap();
    assert!(gone.objects.is_empty());
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_measurement_contradicting_a_declared_fact_is_published() {
    use schemas::world::{EditReply, Evidence, Inconsistency, Observation, Source, WorldEdit};
    let f = fleet("beliefs", "one-cone.toml").await;
    f.wait_for("cone", 1).await;
    let (_, text) = f.say("the cone is dangerous", false).await;
    assert!(text.contains("Noted"), "{text}");
    let cones: WorldSnapshot = wire::get(
        &f.session,
        &f.keys.world_query(),
        &WorldQuery::ByType {
            object_type: Some("cone".into()),
            subtype: None,
        },
        T,
    )
    .await
    .unwrap();
    let cone = &cones.objects[0];
    let belief = &cone.properties["dangerous"];
    assert!(belief.p_true() > 0.8, "{belief:?}");
    let declared = belief.declared.clone().expect("who said it");
    assert!(declared.value && matches!(declared.by, Source::Operator(_)));

    let heard = f
        .session
        .declare_subscriber(f.keys.world_inconsistencies())
        .await
        .unwrap();
    let measure = |p_true| Evidence {
        object: cone.id,
        property: "dangerous".into(),
        source: Source::Robot("husky".into()),
        observation: Observation::Measured { p_true },
        unix_ms: 1,
    };
    let _: EditReply = wire::get(
        &f.session,
        &f.keys.world_edit(),
        &WorldEdit::Evidence(measure(0.05)),
        T,
    )
    .await
    .unwrap();
    let sample = tokio::time::timeout(T, heard.recv_async())
        .await
        .expect("an inconsistency")
        .unwrap();
    let found: Inconsistency = schemas::decode(&sample.payload().to_bytes()).unwrap();
    assert_eq!(found.object, cone.id);
    assert_eq!(found.property, "dangerous");
    assert!(found.declared.value);
    assert_eq!(found.p_true, 0.05);
    f.stop().await;
}

/// A late joiner's view: a snapshot at revision R, then the feed's changes after R, in order
/// and with no gap, gives the model as it is.
#[tokio::test(flavor = "multi_thread")]
async fn a_snapshot_and_the_change_feed_give_the_model_with_no_gap_and_no_duplicate() {
    use schemas::world::{
        Category, ChangeKind, EditReply, Source, WorldChange, WorldEdit, WorldObject,
    };
    let f = fleet("feed", "one-cone.toml").await;
    let feed = f
        .session
        .declare_subscriber(f.keys.world_changes())
        .await
        .unwrap();
    let edit = |e: WorldEdit| {
        let (session, keys) = (&f.session, &f.keys);
        async move {
            let _: EditReply = wire::get(session, &keys.world_edit(), &e, T).await.unwrap();
        }
    };
    let object = |x: f64| {
        WorldObject::new(
            Uuid::new_v4(),
            Category::Object,
            "crate",
            schemas::common::Pose2::new(x, 1.0, 0.0),
            Source::Operator("tester".into()),
        )
    };
    let first = object(1.0);
    edit(WorldEdit::Insert(first.clone())).await;
    let snapshot: WorldSnapshot = wire::get(&f.session, &f.keys.world_query(), &WorldQuery::All, T)
        .await
        .unwrap();
    let mut view: std::collections::BTreeMap<Uuid, WorldObject> =
        snapshot.objects.into_iter().map(|o| (o.id, o)).collect();
    let mut made = vec![first.clone()];
    for k in 0..20 {
        let o = object(f64::from(k));
        edit(WorldEdit::Insert(o.clone())).await;
        made.push(o);
        if k % 3 == 0 {
            let mut moved = made[k as usize / 2].clone();
            moved.pose.y = -3.0;
            edit(WorldEdit::Modify(moved)).await;
        }
        if k % 5 == 4 {
            edit(WorldEdit::Delete(made.remove(0).id)).await;
        }
    }
    let now: WorldSnapshot = wire::get(&f.session, &f.keys.world_query(), &WorldQuery::All, T)
        .await
        .unwrap();
    let mut revision = snapshot.revision;
    while revision < now.revision {
        let sample = tokio::time::timeout(T, feed.recv_async())
            .await
            .expect("the feed goes on")
            .unwrap();
        let change: WorldChange = schemas::decode(&sample.payload().to_bytes()).unwrap();
        if change.revision <= snapshot.revision {
            continue; // already in the snapshot
        }
        assert_eq!(change.revision, revision + 1, "no gap, no duplicate");
        revision = change.revision;
        match change.change {
            ChangeKind::Inserted(o) | ChangeKind::Modified(o) => {
                view.insert(o.id, o);
            }
            ChangeKind::Deleted(id) => {
                view.remove(&id);
            }
        }
    }
    let expected: std::collections::BTreeMap<Uuid, WorldObject> =
        now.objects.into_iter().map(|o| (o.id, o)).collect();
    // The cone the robot keeps seeing changes too; compare the edited ones exactly.
    let crates = |m: &std::collections::BTreeMap<Uuid, WorldObject>| {
        m.values()
            .filter(|o| o.object_type == "crate")
            .cloned()
            .collect::<Vec<_>>()
    };
    assert_eq!(crates(&view), crates(&expected));
    assert_eq!(
        view.keys().collect::<Vec<_>>(),
        expected.keys().collect::<Vec<_>>()
    );
    f.stop().await;
}

/// A flood of malformed messages on every key the hub listens to leaves it answering: after
/// thousands of garbage queries and publications, an operator's command still goes through
/// in good time, and the garbage is counted, not acted on.
#[tokio::test(flavor = "multi_thread")]
async fn a_flood_of_malformed_messages_leaves_the_hub_responsive() {
    let f = fleet("flood", "one-cone.toml").await;
    f.wait_for("cone", 1).await;
    let before = f.health("hub", "hub").await.malformed;
    let garbage: Vec<Vec<u8>> = (0..64u8)
        .map(|i| {
            // Short, long, wrong version, right version and wrong kind, random tails.
            let mut g = vec![3, 0, i, 0];
            g.extend((0..(i as usize * 7) % 300).map(|j| (j as u8).wrapping_mul(31) ^ i));
            if i % 3 == 0 {
                g.truncate(i as usize % 4);
            }
            g
        })
        .collect();
    let publications = [
        f.keys.robot_state("husky"),
        f.keys.robot_mission("husky"),
        f.keys.world_inconsistencies(),
    ];
    let queries = [
        f.keys.hub_say("flood"),
        f.keys.hub_roster(),
        f.keys.operator_say_text("flood"),
    ];
    let sent = std::time::Instant::now();
    let mut pending = Vec::new();
    for round in 0..40 {
        for (k, g) in garbage.iter().enumerate() {
            let key = &publications[(round + k) % publications.len()];
            f.session.put(key, g.clone()).await.unwrap();
            if k % 8 == 0 {
                let q = &queries[(round + k) % queries.len()];
                pending.push(
                    f.session
                        .get(q)
                        .payload(g.clone())
                        .timeout(T)
                        .await
                        .unwrap(),
                );
            }
        }
    }
    let flood = sent.elapsed();
    // Every query is answered (an error reply for garbage), none left hanging.
    for replies in pending {
        let reply = tokio::time::timeout(T, replies.recv_async()).await;
        assert!(
            reply.is_ok_and(|r| r.is_ok()),
            "a garbage query got no answer"
        );
    }
    // And the hub still serves an operator, promptly.
    let start = std::time::Instant::now();
    let (outcome, text) = f.say("drive to the cone", false).await;
    assert_eq!(outcome, Outcome::Succeeded, "{text}");
    let took = start.elapsed();
    let after = f.health("hub", "hub").await;
    eprintln!(
        "flood of {} messages in {flood:?}; hub malformed {} -> {}; a mission then took {took:?}",
        40 * garbage.len(),
        before,
        after.malformed
    );
    assert!(after.malformed > before + 1000, "{after:?}");
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_robot_edits_the_world_only_as_itself_and_its_frames_only_on_its_key() {
    use schemas::world::{ChangeKind, EditReply, Source, WorldChange, WorldEdit};
    let f = fleet("robot-edits", "one-cone.toml").await;
    f.wait_for("cone", 1).await;
    let changes = f
        .session
        .declare_subscriber(f.keys.world_changes())
        .await
        .unwrap();
    let cones: WorldSnapshot = wire::get(
        &f.session,
        &f.keys.world_query(),
        &WorldQuery::ByType {
            object_type: Some("cone".into()),
            subtype: None,
        },
        T,
    )
    .await
    .unwrap();
    let cone = cones.objects[0].clone();
    // On roman's key, a move that also claims to be ur5's and makes the cone a barrel.
    let mut moved = cone.clone();
    moved.pose.x += 2.0;
    moved.object_type = "barrel".into();
    moved.source = Source::Robot("ur5".into());
    let reply: EditReply = wire::get(
        &f.session,
        &f.keys.world_edit_by("roman"),
        &WorldEdit::Modify(moved),
        T,
    )
    .await
    .unwrap();
    let change = tokio::time::timeout(T, async {
        loop {
            let sample = changes.recv_async().await.unwrap();
            let change: WorldChange = schemas::decode(&sample.payload().to_bytes()).unwrap();
            if change.revision == reply.revision {
                return change;
            }
        }
    })
    .await
    .expect("the edit's change on the feed");
    let ChangeKind::Modified(after) = change.change else {
        panic!("a move is a modification: {change:?}")
    };
    assert_eq!(after.object_type, "cone", "a robot cannot reclassify");
    assert!((after.pose.x - (cone.pose.x + 2.0)).abs() < 1e-9);
    assert_eq!(after.source, Source::Robot("roman".into()));
    // A robot neither deletes nor inserts, and a wildcard key edits for nobody.
    for (key, edit, why) in [
        (
            f.keys.world_edit_by("roman"),
            WorldEdit::Delete(cone.id),
            "not delete objects",
        ),
        (
            f.keys.world_edit_by_all(),
            WorldEdit::Delete(cone.id),
            "names no robot",
        ),
    ] {
        let refused = wire::get::<_, EditReply>(&f.session, &key, &edit, T)
            .await
            .unwrap_err()
            .to_string();
        assert!(refused.contains(why), "{refused}");
    }
    // A camera frame naming husky, published on another robot's key, is not believed.
    let forged = schemas::sim::Detections {
        robot: "husky".into(),
        sim_time_ms: 0,
        robot_pose: schemas::common::Pose2::new(0.0, 0.0, 0.0),
        detections: vec![schemas::sim::Detection {
            object_type: "tank".into(),
            subtype: None,
            color: None,
            position: schemas::common::Vec2::new(3.0, 3.0),
            size: None,
            confidence: 0.99,
            is_person: false,
        }],
    };
    let forged_frames = || async {
        let health = f.health("world", "world-model").await;
        health
            .counters
            .iter()
            .find(|c| c.name == "forged_frames")
            .map_or(0, |c| c.value)
    };
    tokio::time::timeout(T, async {
        loop {
            wire::put(&f.session, &f.keys.detections("ur5"), &forged)
                .await
                .unwrap();
            if forged_frames().await > 0 {
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await
    .expect("the forged frame is counted");
    let tanks: WorldSnapshot = wire::get(
        &f.session,
        &f.keys.world_query(),
        &WorldQuery::ByType {
            object_type: Some("tank".into()),
            subtype: None,
        },
        T,
    )
    .await
    .unwrap();
    assert!(tanks.objects.is_empty(), "a forged frame made {tanks:?}");
    f.stop().await;
}
