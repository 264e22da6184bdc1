//! `world-model-service` refuses a bad database or flag with a clear message and a non-zero
//! exit, before it waits for the network. (Also makes `cargo test` build the binary the
//! fleet tests run.)

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

fn world_model() -> Command {
    Command::new(env!("CARGO_BIN_EXE_world-model-service"))
}

#[test]
fn a_file_that_is_not_a_world_model_is_refused_by_name() {
    let file = std::env::temp_dir().join(format!("not-a-world-{}.redb", std::process::id()));
    std::fs::write(&file, b"hello").expect("write");
    let out = world_model()
        .arg("--db")
        .arg(&file)
        .arg("--no-multicast-scouting")
        .output()
        .expect("runs");
    let _ = std::fs::remove_file(&file);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not-a-world-"), "{err}");
}

#[test]
fn a_bad_flag_is_refused() {
    let out = world_model().arg("--dbb").arg("x").output().expect("runs");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--dbb"));
}
