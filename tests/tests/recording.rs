//! Recording a run in MCAP and playing it back (issue 11): `operator-hub record` beside a
//! fleet of processes, the file read back with the official Python `mcap` package
//! (`tests/python/check_mcap.py`: channels, schemas, counts, every JSON message against its
//! schema), `operator-hub replay` reproducing the recorded sequence on Zenoh, and a recorder
//! killed mid-run leaving a file readable up to its last chunk.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use anyhow::Context;
use fleet_tests::*;
use zenoh::handlers::RingChannel;

fn check_mcap(file: &Path, truncated: bool) -> anyhow::Result<serde_json::Value> {
    let mut cmd = Command::new(python_with("mcap")?);
    cmd.arg(workspace().join("tests/python/check_mcap.py"))
        .arg(file);
    if truncated {
        cmd.arg("--truncated");
    }
    let out = run_bounded(cmd, Duration::from_secs(60))?;
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let result: serde_json::Value = serde_json::from_str(stdout.trim()).with_context(|| {
        format!(
            "check_mcap printed {stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })?;
    anyhow::ensure!(out.status.success(), "check_mcap: {}", result["problems"]);
    Ok(result)
}

fn recorder(fleet: &str, hub: &str, file: &Path) -> anyhow::Result<Proc> {
    let mut cmd = Command::new(bin("operator-hub")?);
    cmd.args(net_flags(fleet, Some(hub)))
        .args(["record", "--output"])
        .arg(file);
    let mut p = Proc::spawn("operator-hub record", cmd)?;
    p.wait_for_line("recording fleet", Duration::from_secs(10))?;
    Ok(p)
}

#[tokio::test(flavor = "multi_thread")]
async fn a_recorded_mission_reads_back_validates_and_replays_in_order() -> anyhow::Result<()> {
    let fleet = unique_fleet("rec");
    let one_cone = scenario("one-cone.toml");
    let (_hub, ep) = start_hub(&fleet)?;
    let _robots = start_robots(
        &fleet,
        &ep,
        one_cone.to_str().unwrap_or_default(),
        &[("husky", "husky")],
    )?;
    eventually(Duration::from_secs(20), "husky in the roster", || {
        let out = hub_cli(&fleet, &ep, &["robots", "--json"], Duration::from_secs(10)).ok()?;
        String::from_utf8_lossy(&out.stdout)
            .contains("\"robot\":\"husky\"")
            .then_some(())
    })?;
    // The cone enters the world model only through the robot's camera.
    let session = client(&ep).await?;
    let keys = schemas::keys::Keys::new(fleet.clone());
    wait_for_objects(&session, &keys, "cone", 1, Duration::from_secs(20)).await?;
    let dir = std::env::temp_dir().join(&fleet);
    std::fs::create_dir_all(&dir)?;
    let file = dir.join("run.mcap");
    let mut rec = recorder(&fleet, &ep, &file)?;

    let out = hub_cli(
        &fleet,
        &ep,
        &["say", "drive to the cone"],
        Duration::from_secs(90),
    )?;
    let said = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(0), "{said}");
    // Ctrl-C: the recorder writes its summary and indexes.
    Command::new("kill")
        .args(["-INT", &rec.pid().to_string()])
        .status()?;
    rec.wait_for_line("recorded", Duration::from_secs(10))?;

    let checked = check_mcap(&file, false)?;
    let channels = &checked["channels"];
    let channel = |topic: &str| &channels[topic];
    let state = channel(&format!("fleet/{fleet}/robot/husky/state"));
    assert_eq!(state["schema"], "fleet.RobotState", "{channels}");
    assert_eq!(state["encoding"], "fleet-postcard");
    assert!(state["messages"].as_u64() > Some(10), "{state}");
    assert_eq!(
        channel(&format!("fleet/{fleet}/world/changes"))["schema"],
        "fleet.WorldChange"
    );
    assert_eq!(
        channel(&format!("fleet/{fleet}/operator/operator/said"))["encoding"],
        "json"
    );
    for (topic, schema) in [
        ("/tf", "foxglove.FrameTransform"),
        ("/foxglove/world", "foxglove.SceneUpdate"),
        ("/foxglove/robots", "foxglove.SceneUpdate"),
        ("/foxglove/path/husky", "foxglove.PosesInFrame"),
        ("/foxglove/log", "foxglove.Log"),
    ] {
        assert_eq!(channel(topic)["schema"], schema, "{topic}: {channels}");
        assert_eq!(channel(topic)["schema_encoding"], "jsonschema");
    }
    // One transform per state: the viewer channels follow the fleet's.
    assert_eq!(channel("/tf")["messages"], state["messages"]);
    // The conversation: the exchange and the robot's words.
    assert!(channel("/foxglove/log")["messages"].as_u64() >= Some(3));

    let summary = Command::new(bin("operator-hub")?)
        .args(["inspect", "--json"])
        .arg(&file)
        .output()?;
    let summary: serde_json::Value = serde_json::from_slice(&summary.stdout)?;
    assert_eq!(summary["robots"], serde_json::json!(["husky"]), "{summary}");
    assert_eq!(summary["utterances"][0]["text"], "drive to the cone");
    assert_eq!(
        summary["utterances"][0]["grounding"],
        "navigate to the cone"
    );

    // Replay onto a fleet of its own: the same messages, in the same order, on its keys.
    let replayed_fleet = unique_fleet("replayed");
    let sub = session
        .declare_subscriber(format!("fleet/{replayed_fleet}/**"))
        .with(RingChannel::new(100_000))
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut cmd = Command::new(bin("operator-hub")?);
    cmd.args(net_flags(&replayed_fleet, Some(&ep)))
        .args(["replay", "--speed", "8"])
        .arg(&file);
    let out = run_bounded(cmd, Duration::from_secs(120))?;
    assert!(
        out.status.success(),
        "replay: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    tokio::time::sleep(Duration::from_millis(500)).await;
    let mut got = Vec::new();
    while let Ok(Some(sample)) = sub.try_recv() {
        let key = sample
            .key_expr()
            .as_str()
            .replacen(&replayed_fleet, &fleet, 1);
        got.push(serde_json::json!([key, hex(&sample.payload().to_bytes())]));
    }
    let recorded = checked["fleet"].as_array().context("fleet messages")?;
    assert_eq!(
        got.len(),
        recorded.len(),
        "replayed {} of {} messages",
        got.len(),
        recorded.len()
    );
    assert!(
        got == *recorded,
        "the replay's order or bytes differ from the recording's"
    );

    // A recorder killed mid-run: its file reads up to the last chunk it closed.
    let killed = dir.join("killed.mcap");
    let mut rec = recorder(&fleet, &ep, &killed)?;
    tokio::time::sleep(Duration::from_secs(3)).await;
    rec.kill();
    let partial = check_mcap(&killed, true)?;
    let states = partial["channels"][format!("fleet/{fleet}/robot/husky/state")]["messages"]
        .as_u64()
        .unwrap_or_default();
    assert!(
        states >= 5,
        "a killed recording kept {states} states: {partial}"
    );
    // The project's own reader takes what is there too, and says the file was cut.
    let summary = Command::new(bin("operator-hub")?)
        .args(["inspect", "--json"])
        .arg(&killed)
        .output()?;
    assert!(
        summary.status.success(),
        "inspect refused the killed recording: {}",
        String::from_utf8_lossy(&summary.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&summary.stdout)?;
    let ours = summary["channels"]
        .as_array()
        .into_iter()
        .flatten()
        .find(|c| c["topic"] == format!("fleet/{fleet}/robot/husky/state"))
        .and_then(|c| c["messages"].as_u64())
        .unwrap_or_default();
    assert_eq!(
        ours, states,
        "inspect and the streaming reader differ: {summary}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
