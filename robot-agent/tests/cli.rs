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

#[test]
fn a_bad_domain_file_is_refused_naming_the_action_and_field() {
    let agent = env!("CARGO_BIN_EXE_robot-agent");
    let dir = std::env::temp_dir().join(format!("domain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let shipped = include_str!("../data/domain.toml");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        shipped.replace(
            "achieves = [\"pushed(object)\"]",
            "achieves = [\"pushed(thing)\"]",
        ),
    )
    .expect("written");
    let out = Command::new(agent)
        .args(["--name", "h", "--platform", "husky", "--domain"])
        .arg(&bad)
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("action \"push\", field achieves") && err.contains("thing"),
        "{err}"
    );
    // A TOML mistake names the line.
    std::fs::write(
        &bad,
        shipped.replace(
            "[[actions]]\nname = \"hold\"",
            "[[actions]\nname = \"hold\"",
        ),
    )
    .expect("written");
    let out = Command::new(agent)
        .args(["--name", "h", "--platform", "husky", "--domain"])
        .arg(&bad)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("line"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
