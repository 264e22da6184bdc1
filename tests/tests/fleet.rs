//! The fleet as separate OS processes over Zenoh on loopback: `sim-fleet`, one `robot-agent`
//! per robot, `operator-hub serve`, and `operator-hub say` / `robots` as an operator would run
//! them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use anyhow::Context;

use fleet_tests::*;
use schemas::keys::Keys;
use schemas::sim::{GroundTruth, TruthQuery};
use schemas::world::{WorldQuery, WorldSnapshot};

fn stdout(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn robots_alive(fleet: &str, hub: &str) -> Option<String> {
    let out = hub_cli(fleet, hub, &["robots", "--json"], Duration::from_secs(10)).ok()?;
    Some(stdout(&out))
}

#[tokio::test(flavor = "multi_thread")]
async fn drive_to_the_cone_across_processes() -> anyhow::Result<()> {
    let fleet = unique_fleet("cone");
    let one_cone = scenario("one-cone.toml");
    let (_hub, ep) = start_hub(&fleet)?;
    let _sim = start_service(
        "sim-fleet",
        &fleet,
        &ep,
        &[
            "--scenario",
            one_cone.to_str().unwrap_or_default(),
            "--speed",
            "2",
        ],
    )?;
    let _agent = start_service(
        "robot-agent",
        &fleet,
        &ep,
        &["--name", "husky", "--platform", "husky"],
    )?;

    eventually(Duration::from_secs(20), "husky in the roster", || {
        robots_alive(&fleet, &ep)
            .filter(|s| s.contains("\"robot\":\"husky\"") && s.contains("\"platform\":\"husky\""))
    })?;
    let keys = Keys::new(fleet.clone());
    let session = client(&ep).await?;
    // The cone enters the world model only through the robot's camera.
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    loop {
        let query = WorldQuery::ByType {
            object_type: Some("cone".into()),
            subtype: None,
        };
        let world: Result<WorldSnapshot, _> = fleet_net::wire::get(
            &session,
            &keys.world_query(),
            &query,
            Duration::from_secs(2),
        )
        .await;
        if world.is_ok_and(|w| !w.objects.is_empty()) {
            break;
        }
        anyhow::ensure!(
            tokio::time::Instant::now() < deadline,
            "the world model never saw the cone"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }

    let out = hub_cli(
        &fleet,
        &ep,
        &["say", "drive to the cone"],
        Duration::from_secs(120),
    )?;
    let text = stdout(&out);
    assert_eq!(
        out.status.code(),
        Some(0),
        "say failed:\n{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("husky (understood): navigate to the cone"),
        "{text}"
    );
    assert!(text.contains("I reached the cone. [succeeded]"), "{text}");

    let truth: GroundTruth = fleet_net::wire::get(
        &session,
        &keys.sim_truth(),
        &TruthQuery,
        Duration::from_secs(5),
    )
    .await?;
    let robot = truth
        .robots
        .iter()
        .find(|r| r.name == "husky")
        .expect("husky in the truth");
    let cone = truth
        .objects
        .iter()
        .find(|o| o.id == "cone-1")
        .expect("cone in the truth");
    // Arrival is judged on the robot's own estimate and the world model's estimate of the
    // cone: within 0.75 m of its surface (0.95 m of its centre), plus what localisation and
    // the camera get wrong.
    let distance = robot.pose.position().distance(cone.pose.position());
    assert!(distance <= 1.3, "husky ended {distance:.2} m from the cone");
    Ok(())
}

#[tokio::test(flavor = "multi_thread")]
async fn a_killed_robot_is_reported_gone_within_five_seconds() -> anyhow::Result<()> {
    let fleet = unique_fleet("kill");
    let (_hub, ep) = start_hub(&fleet)?;
    let mut agent = start_service(
        "robot-agent",
        &fleet,
        &ep,
        &["--name", "husky", "--platform", "husky"],
    )?;
    eventually(Duration::from_secs(20), "husky alive", || {
        robots_alive(&fleet, &ep).filter(|s| s.contains("\"robot\":\"husky\""))
    })?;

    agent.kill();
    let killed = std::time::Instant::now();
    eventually(Duration::from_secs(5), "husky reported gone", || {
        robots_alive(&fleet, &ep).filter(|s| !s.contains("\"robot\":\"husky\""))
    })?;
    assert!(killed.elapsed() <= Duration::from_secs(5));
    Ok(())
}

/// A robot lost in the middle of a mission (its agent killed): the operator waiting on the
/// mission hears at once that it is out of contact, not only when their wait times out.
#[tokio::test(flavor = "multi_thread")]
async fn the_operator_hears_when_a_robot_is_lost_mid_mission() -> anyhow::Result<()> {
    let fleet = unique_fleet("lost");
    let map = scenario("field.toml");
    let map = map.to_str().context("scenario path")?;
    let (_hub, ep) = start_hub_serving(&fleet, &["--map", map, "--no-web"])?;
    let mut procs = start_robots(&fleet, &ep, map, &[("husky", "husky")])?;
    eventually(Duration::from_secs(30), "husky on the roster", || {
        robots_alive(&fleet, &ep).filter(|s| s.contains("\"platform\":\"husky\""))
    })?;
    let (f, e) = (fleet.clone(), ep.clone());
    let say = std::thread::spawn(move || {
        hub_cli(
            &f,
            &e,
            &["say", "--timeout", "12", "husky, drive to waypoint bravo"],
            Duration::from_secs(60),
        )
    });
    std::thread::sleep(Duration::from_secs(3));
    let sent_kill = std::time::Instant::now();
    procs[1].kill();
    let out = say.join().map_err(|_| anyhow::anyhow!("say thread"))??;
    let text = stdout(&out);
    assert!(
        text.contains("husky: husky is out of contact (it left the fleet)"),
        "{text}"
    );
    assert!(
        sent_kill.elapsed() > Duration::from_secs(6),
        "it waits for the robot"
    );
    Ok(())
}

/// Paper §5.2 through the embedded demo with piped input, as a user runs it: three cones, a
/// question naming each, an answer, and the robot drives to the one chosen.
#[test]
fn the_demo_asks_which_cone_and_drives_to_the_answer() -> anyhow::Result<()> {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let fleet = unique_fleet("demo");
    let mut child = Command::new(bin("operator-hub")?)
        .args(net_flags(&fleet, None))
        .args([
            "--listen",
            "tcp/127.0.0.1:0",
            "demo",
            "--speed",
            "3",
            "--scenario",
        ])
        .arg(scenario("three-cones.toml"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    child
        .stdin
        .take()
        .context("demo stdin")?
        .write_all(b"drive to the cone\nthe middle cone\n")?;
    let deadline = std::time::Instant::now() + Duration::from_secs(150);
    while child.try_wait()?.is_none() {
        if std::time::Instant::now() > deadline {
            child.kill()?;
            anyhow::bail!("the demo did not finish");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let out = child.wait_with_output()?;
    let text = stdout(&out);
    assert!(
        text.contains("Did you mean the left cone, the middle cone, or the right cone?"),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("I reached the middle cone. [succeeded]"),
        "{text}"
    );
    assert_eq!(out.status.code(), Some(0), "{text}");
    Ok(())
}

/// `kill -9` of a durable world model in the middle of a burst of edits: after a restart on
/// the same database, every acknowledged edit is there and the revision goes on from it.
#[tokio::test(flavor = "multi_thread")]
async fn a_world_model_killed_mid_burst_keeps_every_acknowledged_edit() -> anyhow::Result<()> {
    use schemas::common::Pose2;
    use schemas::world::{Category, EditReply, Source, WorldEdit, WorldObject};

    let fleet = unique_fleet("durable");
    let keys = Keys::new(fleet.clone());
    // This test's own session is the router the world model joins.
    let router = fleet_net::NetArgs {
        fleet: fleet.clone(),
        mode: Some(fleet_net::Mode::Router),
        listen: vec!["tcp/127.0.0.1:0".into()],
        no_multicast_scouting: true,
        ..fleet_net::NetArgs::default()
    };
    let session = fleet_net::open(router.to_config(fleet_net::Mode::Router)?).await?;
    let ep = fleet_net::listening_endpoints(&session)
        .await
        .into_iter()
        .next()
        .context("the router's endpoint")?;
    let db = std::env::temp_dir().join(format!("{fleet}.redb"));
    let db_arg = db.to_str().unwrap_or_default().to_string();
    let start = || start_service("world-model-service", &fleet, &ep, &["--db", &db_arg]);
    let ready = |session: zenoh::Session, keys: Keys| async move {
        let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
        loop {
            let snapshot: Result<WorldSnapshot, _> = fleet_net::wire::get(
                &session,
                &keys.world_query(),
                &WorldQuery::All,
                Duration::from_secs(1),
            )
            .await;
            if let Ok(s) = snapshot {
                return Ok::<WorldSnapshot, anyhow::Error>(s);
            }
            anyhow::ensure!(tokio::time::Instant::now() < deadline, "no world model");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    };
    let mut world = start()?;
    ready(session.clone(), keys.clone()).await?;

    // Eight writers at once; the model is killed once 120 edits are acknowledged.
    let (acked_tx, mut acked_rx) = tokio::sync::mpsc::unbounded_channel::<(uuid::Uuid, u64)>();
    let mut writers = tokio::task::JoinSet::new();
    for w in 0..8 {
        let (session, keys, acked) = (session.clone(), keys.clone(), acked_tx.clone());
        writers.spawn(async move {
            for i in 0..200 {
                let object = WorldObject::new(
                    uuid::Uuid::new_v4(),
                    Category::Object,
                    "barrel",
                    Pose2::new(f64::from(w), f64::from(i), 0.0),
                    Source::Map,
                );
                let id = object.id;
                let reply: Result<EditReply, _> = fleet_net::wire::get(
                    &session,
                    &keys.world_edit(),
                    &WorldEdit::Insert(object),
                    Duration::from_millis(500),
                )
                .await;
                match reply {
                    Ok(r) => {
                        let _ = acked.send((id, r.revision));
                    }
                    Err(_) => return,
                }
            }
        });
    }
    drop(acked_tx);
    let mut acked = Vec::new();
    while let Ok(Some(a)) = tokio::time::timeout(Duration::from_secs(10), acked_rx.recv()).await {
        acked.push(a);
        if acked.len() == 120 {
            world.kill();
        }
    }
    while writers.join_next().await.is_some() {}
    anyhow::ensure!(
        acked.len() >= 120,
        "only {} edits acknowledged",
        acked.len()
    );

    let _restarted = start()?;
    let snapshot = ready(session.clone(), keys.clone()).await?;
    let present: std::collections::HashSet<uuid::Uuid> =
        snapshot.objects.iter().map(|o| o.id).collect();
    let lost: Vec<_> = acked
        .iter()
        .filter(|(id, _)| !present.contains(id))
        .collect();
    assert!(
        lost.is_empty(),
        "{} acknowledged edits lost: {lost:?}",
        lost.len()
    );
    let last = acked.iter().map(|(_, r)| *r).max().unwrap_or(0);
    assert!(
        snapshot.revision >= last,
        "revision {} < {last}",
        snapshot.revision
    );
    let next: EditReply = fleet_net::wire::get(
        &session,
        &keys.world_edit(),
        &WorldEdit::Delete(acked[0].0),
        Duration::from_secs(2),
    )
    .await?;
    assert!(next.revision > snapshot.revision);
    let _ = std::fs::remove_file(&db);
    Ok(())
}
