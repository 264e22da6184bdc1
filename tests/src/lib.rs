//! Helpers for the multi-process integration tests: find the workspace's binaries, start each
//! fleet service as its own OS process on loopback, and talk to them over Zenoh.
//!
//! Every process gets a fleet name of its own and multicast scouting off, so tests running in
//! parallel never see each other; every wait has a deadline.

pub mod in_process;
pub mod netns;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};

/// The workspace root (where `scenarios/` lives).
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// A scenario file shipped in `scenarios/`.
pub fn scenario(name: &str) -> PathBuf {
    workspace().join("scenarios").join(name)
}

/// Path of a workspace binary, next to this test's executable (`target/<profile>/`).
pub fn bin(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .context("test executable has no target dir")?;
    let path = dir.join(name);
    if !path.exists() {
        bail!(
            "{} is not built; run `cargo build --workspace` (the README's test command does)",
            path.display()
        );
    }
    Ok(path)
}

/// A fleet name unique to this test.
pub fn unique_fleet(tag: &str) -> String {
    format!(
        "t-{tag}-{}-{}",
        std::process::id(),
        Instant::now().elapsed().as_nanos() % 1_000_000
    )
}

/// A child process killed when dropped, with its stderr collected line by line.
pub struct Proc {
    pub name: String,
    child: Child,
    stderr: mpsc::Receiver<String>,
    seen: Vec<String>,
}

fn forward(from: impl std::io::Read + Send + 'static, to: mpsc::Sender<String>) {
    std::thread::spawn(move || {
        for line in BufReader::new(from).lines().map_while(Result::ok) {
            if to.send(line).is_err() {
                break;
            }
        }
    });
}

impl Proc {
    /// Starts `command`, collecting its stderr (where our services log).
    pub fn spawn(name: &str, command: Command) -> anyhow::Result<Proc> {
        Self::start(name, command, false)
    }

    /// Starts `command`, collecting stdout and stderr together (`zenohd` logs to stdout).
    pub fn spawn_all_output(name: &str, command: Command) -> anyhow::Result<Proc> {
        Self::start(name, command, true)
    }

    fn start(name: &str, mut command: Command, with_stdout: bool) -> anyhow::Result<Proc> {
        command
            .stdin(Stdio::null())
            .stdout(if with_stdout {
                Stdio::piped()
            } else {
                Stdio::null()
            })
            .stderr(Stdio::piped());
        command.current_dir(workspace());
        let mut child = command
            .spawn()
            .with_context(|| format!("starting {name}"))?;
        let (tx, rx) = mpsc::channel();
        if let Some(stdout) = child.stdout.take() {
            forward(stdout, tx.clone());
        }
        if let Some(stderr) = child.stderr.take() {
            forward(stderr, tx);
        }
        Ok(Proc {
            name: name.to_string(),
            child,
            stderr: rx,
            seen: Vec::new(),
        })
    }

    /// Waits for a stderr line containing `needle`; returns it.
    pub fn wait_for_line(&mut self, needle: &str, within: Duration) -> anyhow::Result<String> {
        let deadline = Instant::now() + within;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.stderr.recv_timeout(left) {
                Ok(line) => {
                    let hit = line.contains(needle);
                    self.seen.push(line.clone());
                    if hit {
                        return Ok(line);
                    }
                }
                Err(_) => {
                    let log = self.log();
                    bail!(
                        "{} did not print {needle:?} within {within:?}; it printed:\n{log}",
                        self.name
                    )
                }
            }
        }
    }

    /// What the process printed on stderr so far.
    pub fn log(&mut self) -> String {
        while let Ok(line) = self.stderr.try_recv() {
            self.seen.push(line);
        }
        self.seen.join("\n")
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGKILL, as a crash or a pulled power cable would end it.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// SIGTERM, as an operator stopping it would; SIGKILL if it has not ended `within`.
    pub fn terminate(&mut self, within: Duration) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let deadline = Instant::now() + within;
        while Instant::now() < deadline {
            if !self.is_running() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        self.kill();
    }

    pub fn is_running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Network flags every test process gets.
pub fn net_flags(fleet: &str, connect: Option<&str>) -> Vec<String> {
    let mut flags = vec![
        "--fleet".into(),
        fleet.into(),
        "--no-multicast-scouting".into(),
    ];
    if let Some(ep) = connect {
        flags.push("--connect".into());
        flags.push(ep.into());
    }
    flags
}

/// Starts `operator-hub serve` on a free loopback port, without its web console; returns it
/// and its endpoint.
pub fn start_hub(fleet: &str) -> anyhow::Result<(Proc, String)> {
    start_hub_serving(fleet, &["--no-web"])
}

/// Starts `operator-hub serve SERVE_ARGS` on a free loopback port; returns it and its
/// endpoint.
pub fn start_hub_serving(fleet: &str, serve_args: &[&str]) -> anyhow::Result<(Proc, String)> {
    let mut cmd = Command::new(bin("operator-hub")?);
    cmd.args(net_flags(fleet, None))
        .args(["--listen", "tcp/127.0.0.1:0", "serve"])
        .args(serve_args);
    let mut hub = Proc::spawn("operator-hub serve", cmd)?;
    let line = hub.wait_for_line("listening on", Duration::from_secs(20))?;
    let endpoint = line
        .split_whitespace()
        .find(|w| w.starts_with("tcp/"))
        .map(|w| w.trim_end_matches(',').to_string())
        .context("no endpoint in the hub's banner")?;
    Ok((hub, endpoint))
}

/// Starts a service process (`sim-fleet`, `robot-agent`, …) as a client of the hub, as it
/// runs by default.
pub fn start_service(binary: &str, fleet: &str, hub: &str, args: &[&str]) -> anyhow::Result<Proc> {
    let mut cmd = Command::new(bin(binary)?);
    cmd.args(net_flags(fleet, Some(hub))).args(args);
    Proc::spawn(binary, cmd)
}

/// The simulator of `scenario` (at twice real time) and one agent per `(name, platform)`,
/// each its own process, clients of the hub at `hub`.
pub fn start_robots(
    fleet: &str,
    hub: &str,
    scenario: &str,
    robots: &[(&str, &str)],
) -> anyhow::Result<Vec<Proc>> {
    let mut procs = vec![start_service(
        "sim-fleet",
        fleet,
        hub,
        &["--scenario", scenario, "--speed", "2"],
    )?];
    for (name, platform) in robots {
        procs.push(start_service(
            "robot-agent",
            fleet,
            hub,
            &["--name", name, "--platform", platform],
        )?);
    }
    Ok(procs)
}

/// Waits until the world model holds at least `count` objects of `object_type`: what the
/// robots' cameras must have shown it before a command can refer to them.
pub async fn wait_for_objects(
    session: &zenoh::Session,
    keys: &schemas::keys::Keys,
    object_type: &str,
    count: usize,
    within: Duration,
) -> anyhow::Result<()> {
    let deadline = tokio::time::Instant::now() + within;
    loop {
        let seen: Result<schemas::world::WorldSnapshot, _> = fleet_net::wire::get(
            session,
            &keys.world_query(),
            &schemas::world::WorldQuery::ByType {
                object_type: Some(object_type.into()),
                subtype: None,
            },
            Duration::from_secs(2),
        )
        .await;
        if seen.is_ok_and(|w| w.objects.len() >= count) {
            return Ok(());
        }
        anyhow::ensure!(
            tokio::time::Instant::now() < deadline,
            "the world model never held {count} {object_type} within {within:?}"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// The distance from `p` to the nearest edge of any of `roads` (polygons).
pub fn road_edge_distance(roads: &[Vec<schemas::common::Vec2>], p: schemas::common::Vec2) -> f64 {
    roads
        .iter()
        .flat_map(|poly| {
            (0..poly.len()).map(move |i| {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                p.distance(robot_agent::navigation::grid::closest_on_segment(p, a, b))
            })
        })
        .fold(f64::INFINITY, f64::min)
}

/// Runs `operator-hub` with `args` against the fleet, bounded by `within`.
pub fn hub_cli(fleet: &str, hub: &str, args: &[&str], within: Duration) -> anyhow::Result<Output> {
    let mut cmd = Command::new(bin("operator-hub")?);
    cmd.args(net_flags(fleet, Some(hub)))
        .args(args)
        .current_dir(workspace());
    run_bounded(cmd, within)
}

/// Runs a command to completion, killing it if it outlives `within`.
pub fn run_bounded(mut cmd: Command, within: Duration) -> anyhow::Result<Output> {
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    let child = cmd.spawn()?;
    let pid = child.id();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(within) {
        Ok(out) => Ok(out?),
        Err(_) => {
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
            bail!("{cmd:?} did not finish within {within:?}")
        }
    }
}

/// Polls `check` until it returns `Some`, or fails after `within`.
pub fn eventually<T>(
    within: Duration,
    what: &str,
    mut check: impl FnMut() -> Option<T>,
) -> anyhow::Result<T> {
    let deadline = Instant::now() + within;
    loop {
        if let Some(v) = check() {
            return Ok(v);
        }
        if Instant::now() > deadline {
            bail!("timed out after {within:?} waiting for {what}");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// A Zenoh client session to the hub, for reading ground truth and the world model.
pub async fn client(hub: &str) -> anyhow::Result<zenoh::Session> {
    let config = fleet_net::local_client_config(&[hub.to_string()])?;
    Ok(fleet_net::open(config).await?)
}

/// A Python interpreter with the `eclipse-zenoh` package: `$FLEET_PYTHON`, or the virtual
/// environment `scripts/install-test-deps` makes, or `python3` if it has the package.
pub fn python_with_zenoh() -> anyhow::Result<PathBuf> {
    python_with("zenoh")
}

/// A Python interpreter that can import `module` (`zenoh`, `playwright`), found as
/// [`python_with_zenoh`] finds one.
pub fn python_with(module: &str) -> anyhow::Result<PathBuf> {
    let cache = cache_dir();
    let candidates: Vec<PathBuf> = std::env::var_os("FLEET_PYTHON")
        .map(PathBuf::from)
        .into_iter()
        .chain(cache.map(|c| c.join("venv/bin/python")))
        .chain(std::iter::once(PathBuf::from("python3")))
        .collect();
    for python in &candidates {
        let ok = Command::new(python)
            .args(["-c", &format!("import {module}")])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if ok {
            return Ok(python.clone());
        }
    }
    anyhow::bail!(
        "no Python with the {module} package (tried {candidates:?}); run scripts/install-test-deps"
    )
}

fn cache_dir() -> Option<PathBuf> {
    std::env::var_os("FLEET_CACHE")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/fleet-robots")))
}

/// The `zenohd` 1.10 router: `$FLEET_ZENOHD`, or the one `scripts/install-test-deps` built.
pub fn zenohd() -> anyhow::Result<PathBuf> {
    let path = std::env::var_os("FLEET_ZENOHD")
        .map(PathBuf::from)
        .or_else(|| cache_dir().map(|c| c.join("zenohd/bin/zenohd")))
        .context("no HOME to find zenohd under")?;
    anyhow::ensure!(
        path.is_file(),
        "no zenohd at {} (run scripts/install-test-deps, or set FLEET_ZENOHD)",
        path.display()
    );
    Ok(path)
}
