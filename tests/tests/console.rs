//! The operator console in a real browser (issue 10): headless Debian Chromium driven by
//! Playwright (`tests/browser/console_e2e.py`) against `operator-hub serve --web`, with the
//! simulator and one `robot-agent` process per robot, all over Zenoh on loopback.
//!
//! Screenshots go to `$CONSOLE_SCREENSHOTS` if set (`scripts/console-screenshots` points it
//! at `docs/` for the README), else to a temporary directory.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use anyhow::Context;
use fleet_tests::*;

const CHROMIUM: &str = "/usr/bin/chromium";

/// The hub with its console on a free port, the simulator, and an agent per robot.
struct Fleet {
    _procs: Vec<Proc>,
    url: String,
    users: Option<PathBuf>,
}

impl Drop for Fleet {
    fn drop(&mut self) {
        if let Some(users) = &self.users {
            let _ = std::fs::remove_file(users);
        }
    }
}

fn start(
    tag: &str,
    scenario_file: &str,
    robots: &[(&str, &str)],
    users: &[&str],
) -> anyhow::Result<Fleet> {
    let fleet = unique_fleet(tag);
    let map = scenario(scenario_file);
    let map = map.to_str().context("scenario path")?.to_string();
    let users_file =
        (!users.is_empty()).then(|| std::env::temp_dir().join(format!("{fleet}.users")));
    let users_arg = users_file.as_ref().map(|p| p.display().to_string());
    let mut serve_args = vec!["--map", &map, "--web", "127.0.0.1:0"];
    if let (Some(path), Some(arg)) = (&users_file, &users_arg) {
        std::fs::write(path, users.join("\n") + "\n")?;
        serve_args.extend(["--users", arg.as_str()]);
    }
    let (mut hub, endpoint) = start_hub_serving(&fleet, &serve_args)?;
    let line = hub.wait_for_line("web console on", Duration::from_secs(5))?;
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .context("no address in the console's banner")?
        .to_string();
    let mut procs = vec![hub];
    procs.extend(start_robots(&fleet, &endpoint, &map, robots)?);
    Ok(Fleet {
        _procs: procs,
        url,
        users: users_file,
    })
}

fn screenshot_dir() -> PathBuf {
    std::env::var_os("CONSOLE_SCREENSHOTS")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir)
}

/// Runs the browser script; its JSON result.
fn browser(url: &str, args: &[&str]) -> anyhow::Result<serde_json::Value> {
    anyhow::ensure!(
        std::path::Path::new(CHROMIUM).exists(),
        "no {CHROMIUM} (run scripts/install-test-deps)"
    );
    let mut cmd = Command::new(python_with("playwright")?);
    cmd.arg(workspace().join("tests/browser/console_e2e.py"))
        .args(["--url", url])
        .args(args);
    let out = run_bounded(cmd, Duration::from_secs(180))?;
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    anyhow::ensure!(
        out.status.success(),
        "the browser check failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let last = stdout
        .lines()
        .last()
        .context("no result from the browser")?;
    Ok(serde_json::from_str(last)?)
}

#[test]
fn the_console_shows_three_robots_and_the_objects_they_see() -> anyhow::Result<()> {
    let fleet = start(
        "web-fleet",
        "field.toml",
        &[("husky", "husky"), ("ur5", "husky-ur5"), ("roman", "roman")],
        &["alice:alice-secret"],
    )?;
    let shot = screenshot_dir().join("console-field.png");
    let result = browser(
        &fleet.url,
        &[
            "--check",
            "fleet",
            "--robots",
            "husky,ur5,roman",
            "--password",
            "alice-secret",
            "--refuse-wrong-password",
            "--screenshot",
            shot.to_str().context("path")?,
        ],
    )?;
    let robots = result["state"]["robots"].as_array().context("robots")?;
    assert_eq!(robots.len(), 3, "{result}");
    let objects: Vec<&str> = result["state"]["objects"]
        .as_array()
        .context("objects")?
        .iter()
        .filter_map(|o| o.as_str())
        .collect();
    assert!(
        objects.contains(&"barrel") && objects.contains(&"cone"),
        "objects on the map: {objects:?}"
    );
    Ok(())
}

#[test]
fn a_question_is_answered_by_clicking_a_candidate_and_the_robot_arrives() -> anyhow::Result<()> {
    let fleet = start("web-ask", "two-cones.toml", &[("husky", "husky")], &[])?;
    let dir = screenshot_dir();
    let (asked, arrived) = (
        dir.join("console-question.png"),
        dir.join("console-arrived.png"),
    );
    let result = browser(
        &fleet.url,
        &[
            "--check",
            "question",
            "--robots",
            "husky",
            "--observer",
            "bob",
            "--question-screenshot",
            asked.to_str().context("path")?,
            "--screenshot",
            arrived.to_str().context("path")?,
        ],
    )?;
    let choices: Vec<&str> = result["choices"]
        .as_array()
        .context("choices")?
        .iter()
        .filter_map(|c| c.as_str())
        .collect();
    assert_eq!(
        choices,
        ["1. the left cone", "2. the right cone"],
        "{result}"
    );
    let log: Vec<&str> = result["state"]["log"]
        .as_array()
        .context("log")?
        .iter()
        .filter_map(|l| l.as_str())
        .collect();
    let position = |needle: &str| log.iter().position(|l| l.contains(needle));
    let (question, answer, arrival) = (
        position("Did you mean the left cone or the right cone?"),
        position("alice → husky: the left cone"),
        position("I reached the left cone."),
    );
    assert!(
        question < answer && answer < arrival && question.is_some(),
        "the conversation: {log:#?}"
    );
    // The console shows the robot at the left cone (8.5, 2.0), not the right one (7.0, -1.2).
    let husky = &result["state"]["robots"][0]["pose"];
    let (x, y) = (
        husky["x"].as_f64().unwrap_or_default(),
        husky["y"].as_f64().unwrap_or_default(),
    );
    assert!((x - 8.5).hypot(y - 2.0) < 2.0, "husky at ({x:.1}, {y:.1})");
    Ok(())
}
