//! The fleet across real network hosts (issue 9): the router, the hub and a robot each in
//! their own Linux network namespace, joined by a bridge, with a real `zenohd`. The robot is
//! deployed as a field robot is: its own `zenohd` router on its loopback, with the fleet's
//! router as its uplink; its agent and its simulated hardware (the simulator) are clients of
//! that router, as a robot carries its sensors. Its one cable to the fleet can be cut or run
//! through a lossy, slow link; what the robot's parts say to each other never crosses it.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Command, Output};
use std::time::{Duration, Instant};

use anyhow::Context;
use fleet_tests::netns::{Host, Lab};
use fleet_tests::*;
use schemas::keys::Keys;

/// The lease of every Zenoh link in these tests: a silent peer is dropped after it.
const LEASE_MS: u64 = 2000;

fn lease() -> [String; 2] {
    lease_of(LEASE_MS)
}

fn lease_of(ms: u64) -> [String; 2] {
    ["--cfg".into(), format!("transport/link/tx/lease:{ms}")]
}

/// The robot's cable to the bridge.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Cable {
    Plain,
    /// Through `impair`: this share of frames lost, the rest this late, each way.
    Impaired {
        loss: f64,
        delay_ms: u64,
    },
}

/// A fleet of three hosts: `core` (zenohd), `hub` (operator-hub serve), `robot` (sim-fleet
/// and robot-agent for `husky` of `scenario`).
struct Field {
    // Processes first: they stop before the lab's namespaces go.
    procs: Vec<Proc>,
    hub_host: Host,
    robot_host: Host,
    router: String,
    fleet: String,
    scenario: String,
    /// The hub's world-model database, kept across its restarts.
    db: std::path::PathBuf,
    /// Whether the router authenticates; operators' tools then log in as `alice`.
    auth: bool,
    /// With an impaired cable: the file whose number is the cable's loss from then on.
    loss_file: Option<std::path::PathBuf>,
    lab: Lab,
}

/// Where the hub's console listens on the hub's host, in an authenticated field.
const CONSOLE: &str = "127.0.0.1:8080";

/// The robot's own router, on the robot's loopback: its agent and its hardware are its
/// clients, and it is the robot's one link to the fleet.
const BUS: &str = "tcp/127.0.0.1:7500";

fn hub_command(
    host: &Host,
    fleet: &str,
    router: &str,
    scenario: &str,
    db: &std::path::Path,
) -> anyhow::Result<Command> {
    let mut cmd = Lab::command(&host.ns, &bin("operator-hub")?);
    cmd.args(net_flags(fleet, Some(router)))
        .args(["--mode", "client"])
        .args(lease())
        .args(["serve", "--map", scenario, "--db"])
        .arg(db);
    Ok(cmd)
}

/// The robot's agent, a client of the robot's own router.
fn agent_command(host: &Host, fleet: &str) -> anyhow::Result<Command> {
    let mut cmd = Lab::command(&host.ns, &bin("robot-agent")?);
    cmd.args(net_flags(fleet, Some(BUS)))
        .args(["--mode", "client"])
        .args(lease())
        .args(["--name", "husky", "--platform", "husky"]);
    Ok(cmd)
}

impl Drop for Field {
    fn drop(&mut self) {
        self.procs.clear();
        let _ = std::fs::remove_file(&self.db);
        if let Some(file) = &self.loss_file {
            let _ = std::fs::remove_file(file);
        }
        for suffix in ["users", "json5", "bus-users"] {
            let _ =
                std::fs::remove_file(std::env::temp_dir().join(format!("{}.{suffix}", self.fleet)));
        }
    }
}

/// The identities of an authenticated fleet, `user:password`.
const USERS: &[(&str, &str)] = &[
    ("hub", "hub-secret"),
    ("husky", "husky-secret"),
    ("sim", "sim-secret"),
    ("alice", "alice-secret"),
    ("mallory", "mallory-secret"),
];

/// The flags that log a process in as `user` (none without authentication).
fn login(auth: bool, user: &str) -> Vec<String> {
    if !auth {
        return Vec::new();
    }
    let password = USERS
        .iter()
        .find(|(u, _)| *u == user)
        .map_or("", |(_, p)| p);
    vec![
        "--cfg".into(),
        format!("transport/auth/usrpwd/user:\"{user}\""),
        "--cfg".into(),
        format!("transport/auth/usrpwd/password:\"{password}\""),
    ]
}

/// The robot's router checks the logins of the agent and the hardware on its bus: a
/// dictionary of the two.
fn bus_login(auth: bool, fleet: &str) -> anyhow::Result<Vec<String>> {
    if !auth {
        return Ok(Vec::new());
    }
    let path = std::env::temp_dir().join(format!("{fleet}.bus-users"));
    let lines: Vec<String> = USERS
        .iter()
        .filter(|(u, _)| matches!(*u, "husky" | "sim"))
        .map(|(u, p)| format!("{u}:{p}"))
        .collect();
    std::fs::write(&path, lines.join("\n") + "\n")?;
    Ok(vec![
        "--cfg".into(),
        format!(
            "transport/auth/usrpwd/dictionary_file:\"{}\"",
            path.display()
        ),
    ])
}

impl Field {
    fn start(tag: &str, scenario_file: &str) -> anyhow::Result<Field> {
        Self::start_with(tag, scenario_file, false)
    }

    /// With `auth`, the router admits only [`USERS`], each to its keys, by the access
    /// control `operator-hub router-config` writes.
    fn start_with(tag: &str, scenario_file: &str, auth: bool) -> anyhow::Result<Field> {
        Self::start_full(tag, scenario_file, auth, Cable::Plain)
    }

    fn start_full(
        tag: &str,
        scenario_file: &str,
        auth: bool,
        cable: Cable,
    ) -> anyhow::Result<Field> {
        let zenohd = zenohd()?;
        Lab::available()?;
        let mut lab = Lab::new(tag)?;
        let hub_host = lab.host("hub")?;
        let mut procs = Vec::new();
        let fleet = unique_fleet(tag);
        let mut loss_file = None;
        let (robot_host, cable_lease) = match cable {
            Cable::Plain => (lab.host("robot")?, lease()),
            Cable::Impaired { loss, delay_ms } => {
                let (host, link) = lab.host_behind_link("robot")?;
                let (a, b) = lab.link_ends(&host);
                let file = std::env::temp_dir().join(format!("{fleet}.loss"));
                let mut cmd = Lab::command(&link, &bin("impair")?);
                cmd.args(["--a", &a, "--b", &b, "--loss", &loss.to_string()])
                    .args(["--delay-ms", &delay_ms.to_string()])
                    .arg("--loss-file")
                    .arg(&file)
                    .args(["--watch", BEHAVIOR_KEYS, "--watch", HARDWARE_KEYS]);
                loss_file = Some(file);
                let mut link_proc = Proc::spawn("impair", cmd)?;
                link_proc.wait_for_line("impair:", Duration::from_secs(5))?;
                procs.push(link_proc);
                // Zenoh's own lease: a lossy link is slow, not gone.
                (host, lease_of(10_000))
            }
        };
        let router = format!("tcp/{}:7447", lab.core_addr());

        let mut cmd = Lab::command(&lab.core(), &zenohd);
        if auth {
            let dir = std::env::temp_dir();
            let dictionary = dir.join(format!("{fleet}.users"));
            let lines: Vec<String> = USERS.iter().map(|(u, p)| format!("{u}:{p}")).collect();
            std::fs::write(&dictionary, lines.join("\n") + "\n")?;
            let mut write_config = Command::new(bin("operator-hub")?);
            write_config
                .args(["--fleet", &fleet, "router-config", "--endpoint", &router])
                .args([
                    "--robot",
                    "husky",
                    "--sim-user",
                    "sim",
                    "--operator",
                    "alice",
                ])
                .arg("--dictionary")
                .arg(&dictionary);
            let out = run_bounded(write_config, Duration::from_secs(10))?;
            anyhow::ensure!(out.status.success(), "router-config failed");
            let config = dir.join(format!("{fleet}.json5"));
            std::fs::write(&config, &out.stdout)?;
            cmd.arg("--config").arg(&config);
        } else {
            cmd.args(["--listen", &router]);
        }
        cmd.arg("--no-multicast-scouting").args(cable_lease.clone());
        let mut router_proc = Proc::spawn_all_output("zenohd", cmd)?;
        router_proc.wait_for_line("Zenoh can be reached at", Duration::from_secs(10))?;
        procs.push(router_proc);

        let scenario = scenario(scenario_file);
        let scenario = scenario.to_str().context("scenario path")?.to_string();
        let db = std::env::temp_dir().join(format!("{fleet}.redb"));
        let mut hub = hub_command(&hub_host, &fleet, &router, &scenario, &db)?;
        hub.args(login(auth, "hub"));
        if auth {
            // Its console signs operators in against the routers' dictionary.
            let dictionary = std::env::temp_dir().join(format!("{fleet}.users"));
            hub.args(["--web", CONSOLE]).arg("--users").arg(dictionary);
        }
        procs.push(Proc::spawn("operator-hub serve", hub)?);

        // The robot's router: listens on the robot's loopback for its parts and connects to
        // the fleet as the robot (its login), over the robot's one cable.
        let mut cmd = Lab::command(&robot_host.ns, &zenohd);
        cmd.args([
            "--listen",
            BUS,
            "--connect",
            &router,
            "--no-multicast-scouting",
        ])
        .args(cable_lease)
        .args(login(auth, "husky"))
        .args(bus_login(auth, &fleet)?);
        let mut robot_router = Proc::spawn_all_output("robot zenohd", cmd)?;
        robot_router.wait_for_line("Zenoh can be reached at", Duration::from_secs(10))?;
        procs.push(robot_router);
        let mut cmd = Lab::command(&robot_host.ns, &bin("sim-fleet")?);
        cmd.args(net_flags(&fleet, Some(BUS)))
            .args(["--mode", "client"])
            .args(lease())
            .args(login(auth, "sim"))
            .args(["--scenario", &scenario, "--speed", "2"]);
        procs.push(Proc::spawn("sim-fleet", cmd)?);
        let mut agent = agent_command(&robot_host, &fleet)?;
        agent.args(login(auth, "husky"));
        procs.push(Proc::spawn("robot-agent", agent)?);
        let mut field = Field {
            procs,
            hub_host,
            robot_host,
            router,
            fleet,
            scenario,
            db,
            auth,
            loss_file,
            lab,
        };
        let up = eventually(Duration::from_secs(30), "husky on the hub's roster", || {
            field.robots().filter(|s| {
                s.contains("\"robot\":\"husky\"") && s.contains("\"platform\":\"husky\"")
            })
        });
        match up {
            Ok(_) => Ok(field),
            Err(e) => Err(e.context(field.logs())),
        }
    }

    /// `operator-hub ARGS` from the hub's host, as an operator there would run it.
    fn hub_cli(&self, args: &[&str], within: Duration) -> anyhow::Result<Output> {
        let mut cmd = Lab::command(&self.hub_host.ns, &bin("operator-hub")?);
        cmd.args(net_flags(&self.fleet, Some(&self.router)))
            .args(["--mode", "client"])
            .args(login(self.auth, "alice"))
            .args(args)
            .current_dir(workspace());
        run_bounded(cmd, within)
    }

    fn say(&self, text: &str) -> Command {
        let mut cmd = Lab::command(&self.hub_host.ns, &bin("operator-hub").unwrap());
        cmd.args(net_flags(&self.fleet, Some(&self.router)))
            .args(["--mode", "client"])
            .args(login(self.auth, "alice"))
            .args(["say", "--json", text])
            .current_dir(workspace());
        cmd
    }

    /// A browser on the hub's host signs in to the console as `operator`, says `text` and
    /// waits for a conversation line containing `expect`.
    fn console_say(&self, operator: &str, text: &str, expect: &str) -> anyhow::Result<Output> {
        let mut cmd = Lab::command(&self.hub_host.ns, &python_with("playwright")?);
        cmd.arg(workspace().join("tests/browser/console_e2e.py"))
            .args(["--url", &format!("http://{CONSOLE}"), "--check", "say"])
            .args(["--operator", operator, "--password", secret(operator)])
            .args(["--text", text, "--expect", expect]);
        run_bounded(cmd, Duration::from_secs(120))
    }

    fn robots(&self) -> Option<String> {
        let out = self
            .hub_cli(&["robots", "--json"], Duration::from_secs(10))
            .ok()?;
        Some(String::from_utf8_lossy(&out.stdout).into_owned())
    }

    fn world(&self) -> anyhow::Result<serde_json::Value> {
        let out = self.hub_cli(&["world", "--json"], Duration::from_secs(15))?;
        anyhow::ensure!(
            out.status.success(),
            "world: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Ok(serde_json::from_slice(&out.stdout)?)
    }

    /// The simulator's ground truth, asked on the robot's own bus (so it answers while the
    /// robot's cable is down).
    fn truth(&self) -> anyhow::Result<serde_json::Value> {
        let mut cmd = Lab::command(&self.robot_host.ns, &bin("sim-fleet")?);
        cmd.arg("truth")
            .args(net_flags(&self.fleet, Some(BUS)))
            .args(["--mode", "client"])
            .args(login(self.auth, "sim"));
        let out = run_bounded(cmd, Duration::from_secs(15))?;
        anyhow::ensure!(
            out.status.success(),
            "sim-fleet truth: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Ok(serde_json::from_slice(&out.stdout)?)
    }

    /// Sets the loss of the robot's impaired cable from now on (once `impair` says so).
    fn set_loss(&mut self, loss: f64) -> anyhow::Result<()> {
        let file = self
            .loss_file
            .clone()
            .context("the cable is not impaired")?;
        std::fs::write(file, format!("{loss}\n"))?;
        self.proc("impair")
            .wait_for_line(&format!("loss now {loss}"), Duration::from_secs(5))?;
        Ok(())
    }

    /// How many frames naming a behavior-server key and a hardware key the robot's cable has
    /// carried so far, both ways, once `impair` has printed its next totals each way (so the
    /// counts are at most 5 s old and every frame before this call is in them).
    fn settled_uplink_counts(&mut self) -> anyhow::Result<(u64, u64)> {
        let (a, b) = self.lab.link_ends(&self.robot_host);
        for direction in [format!("{a} -> {b}: "), format!("{b} -> {a}: ")] {
            let impair = self.proc("impair");
            let deadline = Instant::now() + Duration::from_secs(8);
            while !impair
                .wait_for_line(&direction, Duration::from_secs(8))?
                .contains(" lost")
            {
                anyhow::ensure!(Instant::now() < deadline, "impair printed no totals");
            }
        }
        let log = self.proc("impair").log();
        Ok((watched(&log, BEHAVIOR_KEYS), watched(&log, HARDWARE_KEYS)))
    }

    /// What the robot's parts say to each other never crossed its cable: no frame on it ever
    /// named a behavior-server key (that protocol never leaves the agent's process), and the
    /// frames naming a hardware key are only the robot router's declarations of the agent's
    /// hardware subscriptions (each key once; the hardware's data, were it to cross, would be
    /// hundreds of frames a second).
    fn assert_robot_kept_its_traffic(&mut self) -> anyhow::Result<()> {
        let (behavior, hardware) = self.settled_uplink_counts()?;
        eprintln!(
            "frames on the robot's cable naming behavior / hardware keys: {behavior} / {hardware}"
        );
        // With IMPAIR_DUMP=1 the cable's log shows what crossed.
        let log = self.proc("impair").log();
        let hits: Vec<&str> = log.lines().filter(|l| l.contains("hit")).collect();
        let hits = hits.join("\n");
        assert_eq!(
            behavior, 0,
            "behavior-server traffic crossed the robot's cable:\n{hits}"
        );
        assert!(
            hardware <= HARDWARE_DECLARATIONS,
            "hardware traffic crossed the robot's cable ({hardware} frames):\n{hits}"
        );
        Ok(())
    }

    /// The agent's calls to its own behavior servers all answered.
    fn assert_no_behavior_call_failed(&mut self) {
        let log = self.proc("robot-agent").log();
        let failed: Vec<&str> = log
            .lines()
            .filter(|l| l.contains("behavior call failed"))
            .collect();
        assert!(
            failed.is_empty(),
            "the agent's own calls failed:\n{}",
            failed.join("\n")
        );
    }

    fn proc(&mut self, name: &str) -> &mut Proc {
        self.procs
            .iter_mut()
            .find(|p| p.name == name)
            .expect("a started process")
    }

    /// The lab and the last lines each process printed, for a failure's message.
    fn logs(&mut self) -> String {
        let mut text = format!("lab {} (router {})", self.lab.core(), self.router);
        for p in &mut self.procs {
            let log = p.log();
            let tail: Vec<&str> = log.lines().rev().take(15).collect();
            text.push_str(&format!("\n--- {} ---\n", p.name));
            for line in tail.into_iter().rev() {
                text.push_str(line);
                text.push('\n');
            }
        }
        text
    }
}

/// What every key of a robot's behavior servers holds: they are the robot's own business.
const BEHAVIOR_KEYS: &str = "/behavior/";
/// What every key of a robot's hardware (the simulated base, sensors and arm) holds.
const HARDWARE_KEYS: &str = "/sim/";
/// The most frames naming a hardware key the robot's cable may carry in a run: the robot
/// router declares the agent's few hardware subscriptions upstream (odometry, scan, camera,
/// people, the simulator's velocity subscription), each once, a segment resent after a loss
/// counted once, with room for segments the kernel packed differently when resending.
const HARDWARE_DECLARATIONS: u64 = 12;

/// The frames holding `needle` that `impair` counted, both ways: the last count it printed
/// for each direction.
fn watched(log: &str, needle: &str) -> u64 {
    let prefix = format!("impair: watch {needle:?} ");
    let mut last = std::collections::BTreeMap::new();
    for line in log.lines() {
        let Some(rest) = line.split(&prefix).nth(1) else {
            continue;
        };
        let Some((direction, count)) = rest.split_once(": ") else {
            continue;
        };
        if let Some(n) = count.split(' ').next().and_then(|n| n.parse::<u64>().ok()) {
            last.insert(direction.to_string(), n);
        }
    }
    last.values().sum()
}

/// Husky's true position, from the simulator's ground truth.
fn true_position(truth: &serde_json::Value) -> Option<(f64, f64)> {
    let husky = truth["robots"]
        .as_array()?
        .iter()
        .find(|r| r["name"] == "husky")?;
    Some((husky["pose"]["x"].as_f64()?, husky["pose"]["y"].as_f64()?))
}

/// The world-model revision husky's copy holds, as the roster gives it.
fn world_revision_in(roster: &str) -> Option<u64> {
    let v: serde_json::Value = serde_json::from_str(roster.lines().next()?).ok()?;
    v["robots"]
        .as_array()?
        .iter()
        .find(|r| r["robot"] == "husky")?["world_revision"]
        .as_u64()
}

/// The robot's pose as the roster gives it.
fn pose_in(roster: &str) -> Option<(f64, f64)> {
    let v: serde_json::Value = serde_json::from_str(roster.lines().next()?).ok()?;
    let husky = v["robots"]
        .as_array()?
        .iter()
        .find(|r| r["robot"] == "husky")?;
    Some((husky["pose"]["x"].as_f64()?, husky["pose"]["y"].as_f64()?))
}

#[test]
fn a_cut_link_is_reported_lost_and_the_mission_completes_after_reconnect() -> anyhow::Result<()> {
    let mut field = Field::start("cut", "field.toml")?;
    // A 25 m drive, long enough to cut the cable on the way.
    let say = field.say("husky, drive to waypoint bravo");
    let operator = std::thread::spawn(move || run_bounded(say, Duration::from_secs(240)));
    let start = eventually(Duration::from_secs(30), "husky on its way", || {
        pose_in(&field.robots()?).filter(|(x, _)| *x > 2.0)
    })?;

    let cut_at = Instant::now();
    field.lab.cut(&field.robot_host)?;
    let hub = field.proc("operator-hub serve");
    hub.wait_for_line(
        "robot left the fleet",
        Duration::from_millis(LEASE_MS + 3000),
    )?;
    let noticed = cut_at.elapsed();
    eprintln!("the hub noticed the cut after {noticed:?}");
    assert!(
        noticed <= Duration::from_millis(LEASE_MS + 1000),
        "the hub noticed the lost robot after {noticed:?} (lease {LEASE_MS} ms)"
    );
    // Cut off, the robot drives on by itself and arrives (about 12 s at twice real time);
    // its reports wait in its publisher's cache.
    std::thread::sleep(Duration::from_secs(10));
    assert!(
        !field.robots().unwrap_or_default().contains("husky"),
        "husky is still on the roster while cut off"
    );
    // Meanwhile the world changes: an operator declares what husky saw on its way.
    let out = field.hub_cli(
        &["say", "--json", "husky, the pelican case is heavy"],
        Duration::from_secs(30),
    )?;
    let noted = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(noted.contains("Noted"), "the declaration: {noted}");
    let revision = field.world()?["revision"].as_u64().context("revision")?;
    // It cannot be commanded while out of contact: the operator is told at once.
    let out = field.hub_cli(
        &["say", "--json", "husky, drive to waypoint alpha"],
        Duration::from_secs(10),
    )?;
    let refused = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        refused.contains("refused") && refused.contains("husky is out of contact"),
        "a command while cut off: {refused}"
    );
    std::thread::sleep(Duration::from_secs(10));
    field.lab.restore(&field.robot_host)?;
    let restored_at = Instant::now();
    field
        .proc("operator-hub serve")
        .wait_for_line("robot joined the fleet", Duration::from_secs(20))?;

    // Already at bravo when it is heard from again: it arrived while cut off.
    let (x, _) = eventually(
        Duration::from_secs(10),
        "husky's pose after the cut",
        || pose_in(&field.robots()?),
    )?;
    assert!(x > 20.0, "husky at x = {x:.1} when heard from again");
    let out = operator
        .join()
        .expect("the operator's thread")
        .context("say")?;
    eprintln!(
        "the operator heard the end {:?} after the link came back",
        restored_at.elapsed()
    );
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    eprintln!("{text}");
    assert_eq!(out.status.code(), Some(0), "say:\n{text}");
    let events: Vec<serde_json::Value> = text
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .filter(|v: &serde_json::Value| v["type"] == "event")
        .collect();
    let last = events.last().expect("events");
    assert_eq!(last["text"], "I reached waypoint bravo.", "{text}");
    // Every report once: no event text repeated (the on-its-way and arrival words).
    let texts: Vec<&str> = events.iter().filter_map(|e| e["text"].as_str()).collect();
    let mut unique = texts.clone();
    unique.dedup();
    assert_eq!(texts, unique, "a report was relayed twice:\n{text}");
    // The robot's copy of the world catches up with what changed while it was away.
    let caught_up = eventually(
        Duration::from_secs(10),
        "husky's world at the declaration's revision",
        || world_revision_in(&field.robots()?).filter(|r| *r >= revision),
    );
    if let Err(e) = caught_up {
        let roster = field.robots().unwrap_or_default();
        return Err(e.context(format!(
            "revision {revision}, roster {roster}\n{}",
            field.logs()
        )));
    }
    // The hub's view converges: the robot is back, at bravo (25, 0), its mission succeeded.
    let (x, y) = eventually(Duration::from_secs(10), "husky's pose at bravo", || {
        pose_in(&field.robots()?).filter(|(x, _)| *x > 20.0)
    })?;
    assert!(
        (x - 25.0).hypot(y) < 1.5,
        "husky at ({x:.1}, {y:.1}), from ({:.1}, {:.1})",
        start.0,
        start.1
    );
    Ok(())
}

/// The final event a `say --json` printed.
fn final_event(out: &Output) -> serde_json::Value {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .rev()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .find(|v| v["type"] == "event" && v["final"] == true)
        .unwrap_or_default()
}

#[test]
fn a_killed_robot_re_registers_and_its_stale_mission_is_reported_failed() -> anyhow::Result<()> {
    let mut field = Field::start("rkill", "field.toml")?;
    let say = field.say("husky, drive to waypoint bravo");
    let operator = std::thread::spawn(move || run_bounded(say, Duration::from_secs(60)));
    eventually(Duration::from_secs(30), "husky on its way", || {
        pose_in(&field.robots()?).filter(|(x, _)| *x > 2.0)
    })?;
    field.proc("robot-agent").kill();
    field
        .proc("operator-hub serve")
        .wait_for_line("robot left the fleet", Duration::from_secs(5))?;
    let agent = agent_command(&field.robot_host, &field.fleet)?;
    field.procs.retain(|p| p.name != "robot-agent");
    field.procs.push(Proc::spawn("robot-agent", agent)?);
    field
        .proc("operator-hub serve")
        .wait_for_line("robot joined the fleet", Duration::from_secs(20))?;
    let out = match operator.join().expect("the operator's thread") {
        Ok(out) => out,
        Err(e) => return Err(e.context(field.logs())),
    };
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(1), "say:\n{text}");
    let last = final_event(&out);
    assert_eq!(last["status"], "failed", "{text}");
    assert_eq!(
        last["text"], "husky restarted and lost this mission; it did not finish.",
        "{text}"
    );
    // Back on the roster, able to take a new mission.
    eventually(
        Duration::from_secs(15),
        "husky back with its platform",
        || {
            field
                .robots()
                .filter(|s| s.contains("\"platform\":\"husky\""))
        },
    )?;
    let out = field.hub_cli(&["say", "husky, report"], Duration::from_secs(60))?;
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    Ok(())
}

#[test]
fn a_killed_hub_restarts_with_the_world_whole_and_the_robot_carries_on() -> anyhow::Result<()> {
    let mut field = Field::start("hkill", "field.toml")?;
    // Something seen and something said, before the crash.
    eventually(Duration::from_secs(30), "barrels seen", || {
        let w = field.world().ok()?;
        let barrels = w["objects"]
            .as_array()?
            .iter()
            .filter(|o| o["type"] == "barrel")
            .count();
        (barrels >= 2).then_some(())
    })?;
    let out = field.hub_cli(
        &["say", "husky, the barrel on the right is empty"],
        Duration::from_secs(30),
    )?;
    assert_eq!(out.status.code(), Some(0));
    let say = field.say("husky, drive to waypoint bravo");
    let operator = std::thread::spawn(move || run_bounded(say, Duration::from_secs(180)));
    eventually(Duration::from_secs(30), "husky on its way", || {
        pose_in(&field.robots()?).filter(|(x, _)| *x > 2.0)
    })?;
    let before = field.world()?;
    field.proc("operator-hub serve").kill();
    std::thread::sleep(Duration::from_secs(3));
    let hub = hub_command(
        &field.hub_host,
        &field.fleet,
        &field.router,
        &field.scenario,
        &field.db,
    )?;
    field.procs.retain(|p| p.name != "operator-hub serve");
    let restarted = Instant::now();
    field.procs.push(Proc::spawn("operator-hub serve", hub)?);
    // Operators see the fleet again within seconds.
    eventually(
        Duration::from_secs(15),
        "husky on the restarted hub's roster",
        || {
            field
                .robots()
                .filter(|s| s.contains("\"platform\":\"husky\""))
        },
    )?;
    let back = restarted.elapsed();
    eprintln!("the restarted hub had the fleet back after {back:?}");
    // The world model comes back whole: every object it had is there again. People are the
    // exception by design: a person unseen for `person_lost_ms` (10 s, about as long as the hub
    // is down here) has moved on, and the first frame after the restart lets them go.
    let after = field.world()?;
    let things = |w: &serde_json::Value| -> std::collections::BTreeSet<String> {
        w["objects"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter(|o| o["type"] != "person")
                    .filter_map(|o| o["id"].as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default()
    };
    let kept = things(&before);
    assert!(kept.len() >= 2, "the world before the crash: {before}");
    let missing: Vec<String> = kept.difference(&things(&after)).cloned().collect();
    assert!(
        missing.is_empty(),
        "lost with the hub: {missing:?} of {before}"
    );
    assert!(after["revision"].as_u64() >= before["revision"].as_u64());
    // The robot carried on and arrived; the operator's exchange ended with it.
    let out = operator.join().expect("the operator's thread")?;
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(out.status.code(), Some(0), "say:\n{text}");
    let (x, y) = eventually(Duration::from_secs(10), "husky at bravo", || {
        pose_in(&field.robots()?).filter(|(x, _)| *x > 20.0)
    })?;
    assert!((x - 25.0).hypot(y) < 1.5, "husky at ({x:.1}, {y:.1})");
    Ok(())
}

/// Runs `tests/python/probe.py ARGS` on the hub's host; its one JSON line.
fn probe(field: &Field, args: &[&str]) -> anyhow::Result<serde_json::Value> {
    let python = python_with_zenoh()?;
    let script = workspace().join("tests/python/probe.py");
    let mut cmd = Lab::command(&field.hub_host.ns, &python);
    cmd.arg(script)
        .args(["--connect", &field.router])
        .args(args);
    let out = run_bounded(cmd, Duration::from_secs(30))?;
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    serde_json::from_str(text.trim()).with_context(|| {
        format!(
            "probe printed {text:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

fn secret(user: &str) -> &'static str {
    USERS
        .iter()
        .find(|(u, _)| *u == user)
        .map_or("", |(_, p)| p)
}

#[test]
fn only_the_fleet_s_identities_get_in_each_to_its_own_keys() -> anyhow::Result<()> {
    let mut field = Field::start_with("acl", "field.toml", true)?;
    let cmd = Keys::new(field.fleet.clone()).robot_cmd("husky");
    let keys = Keys::new(field.fleet.clone());
    // The operator is served: a mission runs.
    let out = field.hub_cli(&["say", "husky, report"], Duration::from_secs(60))?;
    assert_eq!(
        out.status.code(),
        Some(0),
        "alice: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    // In the console too, each operator's rights are the router's: alice is served, mallory
    // (a login of the fleet, but no operator) signs in and is not.
    let said = field.console_say("alice", "husky, report", "husky: I see")?;
    assert!(
        said.status.success(),
        "alice in the console: {}\n{}",
        String::from_utf8_lossy(&said.stdout),
        field.logs()
    );
    let said = field.console_say("mallory", "husky, report", "the hub did not answer")?;
    assert!(
        said.status.success(),
        "mallory in the console: {}",
        String::from_utf8_lossy(&said.stdout)
    );
    // Nobody without a login gets in.
    let v = probe(&field, &["query", &cmd])?;
    assert_eq!(v["connected"], false, "{v}");
    // A login that is not the fleet's: its command never reaches the robot (the robot
    // answers even garbage, with an error, whenever anything reaches it).
    let v = probe(
        &field,
        &[
            "--user",
            "mallory",
            "--password",
            secret("mallory"),
            "query",
            &cmd,
        ],
    )?;
    assert_eq!(v["replies"], 0, "mallory reached the robot: {v}");
    // Neither does an operator's, bypassing the hub.
    let v = probe(
        &field,
        &[
            "--user",
            "alice",
            "--password",
            secret("alice"),
            "query",
            &cmd,
        ],
    )?;
    assert_eq!(v["replies"], 0, "alice reached the robot directly: {v}");
    // The hub's does (the control: the probe sees a reply when there is a way through).
    let v = probe(
        &field,
        &["--user", "hub", "--password", secret("hub"), "query", &cmd],
    )?;
    assert_eq!(v["replies"], 1, "{v}");
    // A robot publishes under its own keys only.
    let watch = ["--watch-user", "hub", "--watch-password", secret("hub")];
    let own = keys.robot_state("husky").replace("/state", "/probe");
    let other = keys.robot_state("ur5");
    let mut args = vec![
        "--user",
        "husky",
        "--password",
        secret("husky"),
        "put",
        own.as_str(),
    ];
    args.extend(watch);
    let v = probe(&field, &args)?;
    assert!(v["received"].as_u64() > Some(0), "husky's own key: {v}");
    let mut args = vec![
        "--user",
        "husky",
        "--password",
        secret("husky"),
        "put",
        other.as_str(),
    ];
    args.extend(watch);
    let v = probe(&field, &args)?;
    assert_eq!(v["received"], 0, "husky spoke as ur5: {v}");
    let as_husky = ["--user", "husky", "--password", secret("husky")];
    // Nor for ur5's mission events.
    let events = keys.robot_mission("ur5");
    let mut args = as_husky.to_vec();
    args.extend(["put", events.as_str()]);
    args.extend(watch);
    let v = probe(&field, &args)?;
    assert_eq!(v["received"], 0, "husky reported ur5's mission: {v}");
    // It answers queries only on its own keys: a queryable posing as ur5's command key is
    // never asked, where one on its own keys is (the control).
    for (key, expected) in [
        (keys.robot_cmd("ur5"), 0),
        (keys.robot_scope("husky").replace("/**", "/probe"), 1),
    ] {
        let mut args = as_husky.to_vec();
        args.extend(["serve", key.as_str()]);
        args.extend(watch);
        let v = probe(&field, &args)?;
        assert_eq!(v["replies"], expected, "husky serving {key}: {v}");
    }
    // The map is the hub's to edit: an operator's edit never reaches the world model, and a
    // robot edits only as itself (the world model answers even garbage when reached).
    let as_alice = ["--user", "alice", "--password", secret("alice")];
    let as_hub = ["--user", "hub", "--password", secret("hub")];
    for (login, key, expected) in [
        (&as_alice, keys.world_edit(), 0),
        (&as_husky, keys.world_edit(), 0),
        (&as_husky, keys.world_edit_by("ur5"), 0),
        (&as_husky, keys.world_edit_by("husky"), 1),
        (&as_hub, keys.world_edit(), 1),
    ] {
        let mut args = login.to_vec();
        args.extend(["query", key.as_str()]);
        let v = probe(&field, &args)?;
        assert_eq!(v["replies"], expected, "{} editing on {key}: {v}", login[1]);
    }
    Ok(())
}

#[test]
fn missions_complete_over_a_lossy_slow_link() -> anyhow::Result<()> {
    // 20 % of frames lost and 200 ms added, each way, on the robot's cable.
    let cable = Cable::Impaired {
        loss: 0.2,
        delay_ms: 200,
    };
    let mut field = Field::start_full("lossy", "field.toml", false, cable)?;
    let started = Instant::now();
    let out = field.hub_cli(
        &["say", "--json", "husky, drive to waypoint alpha"],
        Duration::from_secs(240),
    )?;
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    eprintln!(
        "over the lossy link the mission took {:?}:\n{text}",
        started.elapsed()
    );
    assert_eq!(out.status.code(), Some(0), "say:\n{text}\n{}", field.logs());
    assert_eq!(
        final_event(&out)["text"],
        "I reached waypoint alpha.",
        "{text}"
    );
    let truth = true_position(&field.truth()?).context("husky in the truth")?;
    assert!(
        (truth.0 - 10.0).hypot(truth.1 + 3.0) < 1.5,
        "husky truly at {truth:?}"
    );
    // Over this link the roster's state can be a few seconds old: wait for it to catch up.
    let mut last = None;
    let at_alpha = eventually(Duration::from_secs(30), "husky at alpha", || {
        last = pose_in(&field.robots()?);
        last.filter(|(x, y)| (x - 10.0).hypot(y + 3.0) < 1.5)
    });
    assert!(at_alpha.is_ok(), "husky last seen at {last:?}");
    field.assert_robot_kept_its_traffic()?;
    field.assert_no_behavior_call_failed();
    Ok(())
}

#[test]
fn a_mission_on_the_robot_completes_when_its_cable_degrades_after_the_command() -> anyhow::Result<()>
{
    // A good cable while the command goes out, then half the frames lost each way.
    let cable = Cable::Impaired {
        loss: 0.0,
        delay_ms: 50,
    };
    let mut field = Field::start_full("degrade", "field.toml", false, cable)?;
    // 25 m down the road: long enough to drive most of it on the bad cable.
    let mut operator = Proc::spawn_all_output("say", field.say("husky, drive to waypoint bravo"))?;
    operator.wait_for_line("\"dispatched\"", Duration::from_secs(30))?;
    field.set_loss(0.5)?;
    let degraded = Instant::now();
    // The robot drives on by itself: it arrives, in the simulator's truth.
    let mut last = None;
    let arrived = eventually(Duration::from_secs(90), "husky truly at bravo", || {
        last = field.truth().ok().as_ref().and_then(true_position);
        last.filter(|(x, y)| (x - 25.0).hypot(*y) < 1.5)
    });
    if let Err(e) = arrived {
        return Err(e.context(format!("husky truly at {last:?}\n{}", field.logs())));
    }
    eprintln!(
        "husky arrived {:?} after the cable degraded",
        degraded.elapsed()
    );
    // None of its own calls waited on the cable.
    field.assert_no_behavior_call_failed();
    field.assert_robot_kept_its_traffic()?;
    // The cable mends; only the operator's view lagged: they hear the end.
    field.set_loss(0.0)?;
    let ended = operator.wait_for_line("\"final\":true", Duration::from_secs(60));
    let log = operator.log();
    ended.with_context(|| format!("the operator's say:\n{log}"))?;
    assert!(log.contains("I reached waypoint bravo."), "say:\n{log}");
    Ok(())
}

#[test]
fn a_python_client_commands_a_robot_through_zenohd() -> anyhow::Result<()> {
    let field = Field::start("py", "field.toml")?;
    let python = python_with_zenoh()?;
    let script = workspace().join("tests/python/command_robot.py");
    let mut cmd = Lab::command(&field.hub_host.ns, &python);
    cmd.arg(script)
        .args(["--connect", &field.router, "--fleet", &field.fleet])
        .args(["--operator", "py", "husky, report"]);
    let out = run_bounded(cmd, Duration::from_secs(90))?;
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = text
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    assert_eq!(
        lines.first().map(|l| l["type"].clone()),
        Some("dispatched".into()),
        "{text}"
    );
    let last = lines.last().expect("replies");
    assert_eq!(last["final"], true, "{text}");
    assert!(
        last["text"]
            .as_str()
            .is_some_and(|t| t.starts_with("I see")),
        "{text}"
    );
    Ok(())
}
