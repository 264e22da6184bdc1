//! `operator-hub` refuses bad input clearly, and the embedded demo runs a piped script.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Command, Stdio};
use std::time::Duration;

fn hub() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_operator-hub"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    c
}

#[test]
fn a_bad_scenario_is_refused_with_line_and_field() {
    let dir = std::env::temp_dir().join(format!("hub-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("bad.toml");
    std::fs::write(
        &file,
        "name = \"bad\"\n[[waypoint]]\nid = \"alpha\"\npose = { x = \"ten\", y = 0.0 }\n",
    )
    .expect("write");
    let out = hub()
        .args(["--listen", "tcp/127.0.0.1:0", "demo", "--scenario"])
        .arg(&file)
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:4: waypoint[0].pose"), "{err}");
}

#[test]
fn replay_goes_onto_a_fleet_of_its_own_unless_told_and_names_are_bounded() {
    let replay = |extra: &[&str]| {
        let out = hub()
            .env_remove("FLEET")
            .args(extra)
            .args([
                "--connect",
                "tcp/127.0.0.1:9",
                "replay",
                "/nonexistent.mcap",
            ])
            .output()
            .expect("runs");
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let err = replay(&[]);
    assert!(err.contains("onto fleet \"replay\""), "{err}");
    let err = replay(&["--fleet", "default"]);
    assert!(err.contains("onto fleet \"default\""), "{err}");
    // A 70 kB operator name is refused with a bounded message, not a crash.
    let out = hub()
        .args(["--connect", "tcp/127.0.0.1:9", "say", "--operator"])
        .arg("o".repeat(70_000))
        .arg("report")
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("at most 64 bytes") && err.len() < 400, "{err}");
}

/// `command`'s output if it exits within `limit` (it is killed otherwise).
fn output_within(mut command: Command, limit: Duration) -> Option<std::process::Output> {
    let child = command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(limit) {
        Ok(out) => Some(out.expect("waited")),
        Err(_) => {
            let _ = Command::new("kill").arg("-9").arg(pid.to_string()).status();
            None
        }
    }
}

#[test]
fn serving_beyond_loopback_needs_logins_and_access_control_or_insecure() {
    let mut refusing = hub();
    refusing.args(["--listen", "tcp/0.0.0.0:0", "serve", "--no-web"]);
    let refused = output_within(refusing, Duration::from_secs(30)).expect("refused at once");
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("tcp/0.0.0.0:0") && err.contains("no logins") && err.contains("--insecure"),
        "{err}"
    );
    // router-config's configuration (logins and access control) is accepted as it is, on
    // the addresses it names, and so is an explicit --insecure.
    let dir = std::env::temp_dir().join(format!("hub-cli-exposed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let users = dir.join("users");
    std::fs::write(&users, "hub:hub-secret\nalice:alice-secret\n").expect("write");
    let config = hub()
        .args([
            "router-config",
            "--endpoint",
            "tcp/0.0.0.0:0",
            "--dictionary",
        ])
        .arg(&users)
        .args(["--operator", "alice"])
        .output()
        .expect("runs");
    assert!(config.status.success());
    let file = dir.join("fleet.json5");
    std::fs::write(&file, &config.stdout).expect("write");
    let with_file = [
        "--config",
        file.to_str().expect("utf-8 path"),
        "--cfg",
        "transport/auth/usrpwd/user:\"hub\"",
        "--cfg",
        "transport/auth/usrpwd/password:\"hub-secret\"",
    ];
    for flags in [
        &with_file[..],
        &["--insecure", "--listen", "tcp/0.0.0.0:0"][..],
    ] {
        let mut child = hub()
            .args(flags)
            .args(["serve", "--no-web"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starts");
        let stderr = child.stderr.take().expect("stderr");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            use std::io::BufRead;
            for line in std::io::BufReader::new(stderr)
                .lines()
                .map_while(Result::ok)
            {
                if line.contains("listening on") {
                    let _ = tx.send(line);
                }
            }
        });
        let listening = rx.recv_timeout(Duration::from_secs(60));
        let _ = child.kill();
        let _ = child.wait();
        let line = listening.unwrap_or_else(|_| panic!("{flags:?}: serve did not start"));
        assert!(line.contains("listening on tcp/"), "{flags:?}: {line}");
        assert!(!line.contains("127.0.0.1"), "{flags:?}: {line}");
    }
}

#[test]
fn a_bad_users_file_is_refused_with_its_line() {
    let dir = std::env::temp_dir().join(format!("hub-cli-users-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("users");
    std::fs::write(&file, "alice:secret\nbob\n").expect("write");
    let out = hub()
        .args([
            "--listen",
            "tcp/127.0.0.1:0",
            "serve",
            "--web",
            "127.0.0.1:0",
            "--users",
        ])
        .arg(&file)
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("users line 2: expected user:password"),
        "{err}"
    );
}

#[test]
fn say_needs_text() {
    let out = hub().arg("say").output().expect("runs");
    assert_eq!(out.status.code(), Some(2));
}

/// The README's demo command, with piped input: each line runs after the last mission ended,
/// and the exit code says whether all succeeded.
#[test]
fn the_demo_runs_a_piped_script() {
    let mut child = hub()
        .args([
            "--listen",
            "tcp/127.0.0.1:0",
            "demo",
            "--scenario",
            "scenarios/one-cone.toml",
            "--speed",
            "3",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().expect("stdin");
        stdin
            .write_all(b"# a comment line is skipped\ndrive to the cone\nreport\n")
            .expect("write");
    }
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    let out = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("demo finished in time")
        .expect("output");
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The console comes with the demo, on 8080 or, if that is taken, a free port.
    assert!(
        text.contains("Operator console on http://127.0.0.1:"),
        "{text}"
    );
    assert!(text.contains("> drive to the cone"), "{text}");
    assert!(
        text.contains("husky: I reached the cone. [succeeded]"),
        "{text}"
    );
    assert!(
        text.contains("husky: I see") && text.contains("cone"),
        "{text}"
    );
    assert!(!text.contains("comment"), "{text}");
}

/// `experiments` runs the experiments it is given and writes the report: the transcript, a
/// timing per stage, the paper's number beside ours; an unknown id is refused by name.
#[test]
fn experiments_writes_a_report_of_the_runs() {
    let dir = std::env::temp_dir().join(format!("hub-cli-exp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let report = dir.join("experiments.md");
    let out = hub()
        .args(["experiments", "--only", "disambiguation-2", "--speed", "3"])
        .arg("--report")
        .arg(&report)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(&report).expect("report");
    for expected in [
        "husky asks: Did you mean the left cone or the right cone?",
        "husky: I reached the left cone. [succeeded]",
        "| grounding | 2 utterances: mean ",
        "| generation | 1 question: ",
        "0.16 s and 0.17 s (ADCG, two trials)",
        "| execution | navigate to the left cone: ",
    ] {
        assert!(md.contains(expected), "no {expected:?} in\n{md}");
    }
    let out = hub()
        .args(["experiments", "--only", "no-such"])
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no experiment [\"no-such\"]"), "{err}");
}
