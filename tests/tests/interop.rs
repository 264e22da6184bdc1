//! The hub's text interface for clients that do not link this project (issue 9): a Python
//! `eclipse-zenoh` client commands a robot with plain text and reads the JSON replies; bad
//! text gets a JSON error and a counter.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;
use std::time::Duration;

use fleet_tests::in_process::{T, fleet};
use serde_json::Value;
use zenoh::bytes::ZBytes;

/// The JSON objects of the first reply to a text query.
async fn ask(
    session: &zenoh::Session,
    selector: &str,
    payload: impl Into<ZBytes>,
) -> (bool, Value) {
    let replies = session
        .get(selector)
        .payload(payload)
        .timeout(T)
        .await
        .unwrap();
    let reply = tokio::time::timeout(T, replies.recv_async())
        .await
        .expect("an answer in time")
        .expect("an answer");
    let (ok, bytes) = match reply.result() {
        Ok(sample) => (true, sample.payload().to_bytes().to_vec()),
        Err(err) => (false, err.payload().to_bytes().to_vec()),
    };
    (ok, serde_json::from_slice(&bytes).expect("JSON"))
}

#[tokio::test(flavor = "multi_thread")]
async fn a_python_client_commands_a_robot_with_plain_text() {
    let python = fleet_tests::python_with_zenoh().unwrap();
    let f = fleet("python", "one-cone.toml").await;
    f.wait_for("cone", 1).await;
    let script = fleet_tests::workspace().join("tests/python/command_robot.py");
    let mut cmd = Command::new(python);
    cmd.arg(script)
        .args(["--connect", &f.endpoint(), "--fleet", f.keys.fleet()])
        .args(["--operator", "py", "--timeout", "60", "drive to the cone"]);
    let out =
        tokio::task::spawn_blocking(move || fleet_tests::run_bounded(cmd, Duration::from_secs(90)))
            .await
            .unwrap()
            .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines[0]["type"], "dispatched", "{stdout}");
    assert_eq!(lines[0]["robot"], "husky");
    let last = lines.last().unwrap();
    assert_eq!(
        (last["final"].as_bool(), last["status"].as_str()),
        (Some(true), Some("succeeded")),
        "{stdout}"
    );
    assert_eq!(last["text"], "I reached the cone.");
    f.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn bad_text_gets_a_json_error_and_is_counted() {
    let f = fleet("text-errors", "one-cone.toml").await;
    let say = f.keys.operator_say_text("ana");
    let (ok, v) = ask(&f.session, &say, vec![0xff_u8, 0xfe, 0x00]).await;
    assert!(!ok);
    assert_eq!(v["type"], "error");
    assert!(v["text"].as_str().unwrap().contains("not UTF-8"), "{v}");
    let (ok, v) = ask(&f.session, &say, "   ").await;
    assert!(!ok && v["text"] == "the utterance is empty", "{v}");
    // A robot named in the selector that is not in the fleet: refused in words.
    let (ok, v) = ask(&f.session, &format!("{say}?robot=nobody"), "report").await;
    assert!(ok);
    assert_eq!(v["type"], "refused");
    assert!(v["text"].as_str().unwrap().contains("nobody"), "{v}");
    // Unknown words are named.
    let (_, v) = ask(&f.session, &say, "frobnicate the cone").await;
    assert_eq!(v["type"], "not_understood", "{v}");
    assert!(v["unknown_words"].to_string().contains("frobnicate"), "{v}");
    // The roster, as JSON.
    let (ok, v) = ask(&f.session, &f.keys.hub_robots_json(), "").await;
    assert!(ok && v["robots"][0]["robot"] == "husky", "{v}");
    let health = f.health("hub", "hub").await;
    let counted = health
        .counters
        .iter()
        .find(|c| c.name == "malformed_text")
        .map(|c| c.value);
    assert_eq!(counted, Some(2), "{health:?}");
    f.stop().await;
}
