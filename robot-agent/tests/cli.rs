//! `robot-agent` refuses bad flags clearly.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

#[test]
fn an_unknown_platform_or_bad_name_is_refused() {
    let agent = env!("CARGO_BIN_EXE_robot-agent");
    let out = Command::new(agent)
        .args(["--name", "h", "--platform", "tank"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("husky-ur5"));
    let out = Command::new(agent)
        .args([
            "--name",
            "a/b",
            "--platform",
            "husky",
            "--no-multicast-scouting",
            "--connect",
            "tcp/127.0.0.1:9",
        ])
        .output()
        .expect("runs");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("a/b"));
}
