//! `sim-fleet` refuses bad input with a clear message and a non-zero exit.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

fn sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sim-fleet"))
}

#[test]
fn a_bad_scenario_names_the_line_and_field() {
    let dir = std::env::temp_dir().join(format!("sim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("bad.toml");
    std::fs::write(&file, "name = \"bad\"\n[[robot]]\nname = \"h\"\nplatform = \"tank\"\npose = { x = 0.0, y = 0.0 }\n").expect("write");
    let out = sim()
        .arg("--scenario")
        .arg(&file)
        .arg("--no-multicast-scouting")
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:4: robot[0].platform"), "{err}");
    assert!(
        err.contains("husky-ur5"),
        "the message lists the valid platforms: {err}"
    );
}

#[test]
fn a_missing_scenario_and_a_bad_flag_fail_clearly() {
    let out = sim()
        .args(["--scenario", "/nonexistent/x.toml"])
        .output()
        .expect("runs");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/x.toml"));
    let out = sim().arg("--sped").arg("2").output().expect("runs");
    assert_eq!(out.status.code(), Some(2), "clap usage error");
}

#[test]
fn every_shipped_scenario_loads() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).expect("scenarios/") {
        let path = entry.expect("entry").path();
        // experiments.toml lists the experiments (scene and script each); it is no scene.
        if path.extension().is_some_and(|e| e == "toml") && !path.ends_with("experiments.toml") {
            scenario::Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            count += 1;
        }
    }
    assert!(
        count >= 4,
        "one-cone, two-cones, three-cones and field at least"
    );
}

#[test]
fn truth_prints_where_everything_really_is() {
    // A free loopback port for the simulator to route on.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let fleet = format!("truth-{}", std::process::id());
    let scenario =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/one-cone.toml");
    let mut simulator = sim()
        .args(["--fleet", &fleet, "--mode", "router", "--listen", &endpoint])
        .arg("--no-multicast-scouting")
        .arg("--scenario")
        .arg(&scenario)
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("starts");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    let truth = loop {
        let out = sim()
            .args(["truth", "--fleet", &fleet, "--connect", &endpoint])
            .arg("--no-multicast-scouting")
            .output()
            .expect("runs");
        if out.status.success() {
            break serde_json::from_slice::<serde_json::Value>(&out.stdout).expect("JSON");
        }
        assert!(
            std::time::Instant::now() < deadline,
            "no truth: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::thread::sleep(std::time::Duration::from_millis(200));
    };
    let _ = simulator.kill();
    let _ = simulator.wait();
    let robots = truth["robots"].as_array().expect("robots");
    assert_eq!(robots[0]["name"], "husky", "{truth}");
    assert!(robots[0]["pose"]["x"].is_number(), "{truth}");
    assert!(
        truth["objects"].as_array().is_some_and(|o| !o.is_empty()),
        "{truth}"
    );
}

#[test]
fn truth_without_a_simulator_fails_clearly() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port();
    let out = sim()
        .args(["truth", "--connect", &format!("tcp/127.0.0.1:{port}")])
        .arg("--no-multicast-scouting")
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is the hub or router running"), "{err}");
}
