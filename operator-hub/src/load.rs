//! `operator-hub bench-load`: the hub under a fleet's load, measured (issue 9). Starts a
//! `zenohd` router and `operator-hub serve` as a client of it (its own process, so its CPU
//! time and memory are its own), then N stand-in robots, each its own Zenoh session through
//! the router: a liveliness token, health, `RobotState` at the given rate, and a command
//! queryable that accepts and reports at once. An operator session then sends commands
//! ("r7, report") one after another and times each: to the hub's "dispatched" answer
//! (grounding, delivery, the robot's acknowledgement) and to the robot's final word relayed
//! back. The report gives the percentiles and the hub's CPU and resident memory.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use fleet_net::wire::{self, Counters};
use fleet_net::{Mode, NetArgs};
use schemas::common::{Platform, Pose2, Twist2};
use schemas::keys::Keys;
use schemas::mission::{
    AckOutcome, CommandAck, MissionEvent, MissionStatus, RobotCommand, RobotState,
};
use schemas::operator::{OperatorEvent, SayReply, Utterance};
use tokio::task::JoinSet;
use uuid::Uuid;
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

/// What to load the hub with.
#[derive(Debug, Clone)]
pub struct LoadConfig {
    pub robots: usize,
    pub rate_hz: f64,
    /// How long the steady load is measured.
    pub seconds: f64,
    /// Commands per second during it, one after another.
    pub command_rate_hz: f64,
    pub zenohd: PathBuf,
    /// Record the fleet meanwhile with `operator-hub record` (its own process) into this file.
    pub record: Option<PathBuf>,
}

/// What recording the load cost.
#[derive(Debug, Clone)]
pub struct RecordingLoad {
    pub fleet_messages_per_second: f64,
    pub file_bytes: u64,
    pub bytes_per_robot_minute: f64,
    pub recorder_cpu_percent: f64,
    pub recorder_rss_mib: f64,
}

/// What was measured.
#[derive(Debug, Clone)]
pub struct LoadReport {
    pub robots: usize,
    pub rate_hz: f64,
    pub states_per_second: f64,
    pub commands: usize,
    pub dispatched_ms: (f64, f64),
    pub final_ms: (f64, f64),
    pub hub_cpu_percent: f64,
    pub hub_rss_mib: f64,
    pub seconds: f64,
    pub robots_on_roster: usize,
    pub recording: Option<RecordingLoad>,
}

impl LoadReport {
    pub fn markdown(&self) -> String {
        format!(
            "| robots | state rate | states/s through the router | commands | say → dispatched p50 / p99 | say → final word p50 / p99 | hub CPU (of one core) | hub resident memory | robots on the hub's roster |\n\
             |---|---|---|---|---|---|---|---|---|\n\
             | {} | {} Hz | {:.0} | {} | {:.1} / {:.1} ms | {:.1} / {:.1} ms | {:.1} % | {:.1} MiB | {} |\n",
            self.robots,
            self.rate_hz,
            self.states_per_second,
            self.commands,
            self.dispatched_ms.0,
            self.dispatched_ms.1,
            self.final_ms.0,
            self.final_ms.1,
            self.hub_cpu_percent,
            self.hub_rss_mib,
            self.robots_on_roster,
        ) + &self.recording.as_ref().map_or(String::new(), |r| {
            format!(
                "\n| recording | fleet messages/s written | file | per robot-minute | recorder CPU (of one core) | recorder resident memory |\n\
                 |---|---|---|---|---|---|\n\
                 | MCAP, LZ4 chunks, with the Foxglove channels | {:.0} | {:.1} MiB | {:.1} KiB | {:.1} % | {:.1} MiB |\n",
                r.fleet_messages_per_second,
                r.file_bytes as f64 / (1024.0 * 1024.0),
                r.bytes_per_robot_minute / 1024.0,
                r.recorder_cpu_percent,
                r.recorder_rss_mib,
            )
        })
    }
}

/// Kills the child when dropped.
struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// This binary as a client of the fleet's router at `router` (the hub, the recorder); the
/// subcommand and its flags follow.
fn client_of(router: &str, keys: &Keys) -> anyhow::Result<Command> {
    let mut command = Command::new(std::env::current_exe()?);
    command.args([
        "--fleet",
        keys.fleet(),
        "--mode",
        "client",
        "--connect",
        router,
        "--no-multicast-scouting",
    ]);
    Ok(command)
}

fn free_port() -> anyhow::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

/// The process's CPU time (user + system), from /proc.
fn cpu_seconds(pid: u32) -> anyhow::Result<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    // Fields after the command name, which is in parentheses and may hold spaces.
    let rest = stat
        .rsplit_once(')')
        .map(|(_, r)| r)
        .context("/proc stat")?;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| -> anyhow::Result<f64> {
        Ok(fields.get(i).context("/proc stat field")?.parse::<f64>()?)
    };
    // utime and stime are fields 14 and 15 of stat, 12 and 13 after the name.
    Ok((ticks(11)? + ticks(12)?) / 100.0)
}

fn rss_mib(pid: u32) -> anyhow::Result<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))?;
    let kib: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .context("VmRSS")?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()?;
    Ok(kib / 1024.0)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// One stand-in robot: token, health, state at `rate_hz`, commands answered at once.
async fn stand_in(
    session: zenoh::Session,
    keys: Keys,
    name: String,
    rate_hz: f64,
    stop: fleet_net::Shutdown,
    sent: Arc<std::sync::atomic::AtomicU64>,
) -> anyhow::Result<()> {
    let counters = Arc::new(Counters::default());
    let _presence =
        fleet_net::presence::declare(&session, &keys, "robot", &name, counters.clone()).await?;
    let cmd_key = keys.robot_cmd(&name);
    let commands = session
        .declare_queryable(&cmd_key)
        .await
        .map_err(wire::zenoh_err(&cmd_key))?;
    let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_hz));
    let mut mission = None;
    let i = name.trim_start_matches('r').parse::<f64>().unwrap_or(0.0);
    loop {
        tokio::select! {
            _ = stop.wait() => break,
            _ = tick.tick() => {
                let state = RobotState {
                    robot: name.clone(),
                    platform: Platform::Husky,
                    capabilities: Platform::Husky.capabilities().to_vec(),
                    pose: Pose2::new(i, 0.0, 0.0),
                    twist: Twist2::default(),
                    battery: 0.9,
                    mission,
                    path: Vec::new(),
                    unix_ms: fleet_net::unix_ms(),
                    world_revision: None,
                };
                if wire::put(&session, &keys.robot_state(&name), &state).await.is_ok() {
                    sent.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
            }
            query = commands.recv_async() => {
                let Ok(query) = query else { break };
                let Some(command) = wire::decode_query::<RobotCommand>(&query, &counters).await else { continue };
                let ack = CommandAck { command_id: command.command_id, outcome: AckOutcome::Accepted };
                let _ = wire::reply(&query, &ack).await;
                mission = Some((command.command_id, MissionStatus::Succeeded));
                for (seq, (status, text)) in [(MissionStatus::Running, "On it."), (MissionStatus::Succeeded, "I see nothing.")].into_iter().enumerate() {
                    let event = MissionEvent { command_id: command.command_id, robot: name.clone(), seq: seq as u32, status, text: text.into() };
                    let _ = wire::put(&session, &keys.robot_mission(&name), &event).await;
                }
            }
        }
    }
    Ok(())
}

/// Runs the load and measures it.
/// Waits (up to 60 s) until the hub's roster has every stand-in robot with its state.
async fn wait_for_fleet(operator: &Session, keys: &Keys, robots: usize) -> anyhow::Result<()> {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let roster: Option<schemas::operator::Roster> = wire::get(
            operator,
            &keys.hub_roster(),
            &schemas::operator::RosterQuery,
            Duration::from_secs(2),
        )
        .await
        .ok();
        if roster
            .is_some_and(|r| r.robots.iter().filter(|e| e.platform.is_some()).count() == robots)
        {
            return Ok(());
        }
        if Instant::now() > deadline {
            bail!("the hub did not see all {robots} robots within 60 s");
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// `operator-hub record` as its own process, recording the fleet into `path`.
fn start_recorder(router: &str, keys: &Keys, path: &Path) -> anyhow::Result<Reaped> {
    let child = client_of(router, keys)?
        .args(["record", "--output"])
        .arg(path)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .context("starting the recorder")?;
    Ok(Reaped(child))
}

/// One "report" said to `robot`: milliseconds until the hub dispatched it, and until the
/// robot's final word reached the operator.
async fn command_round_trip(
    operator: &Session,
    events: &Subscriber<FifoChannelHandler<Sample>>,
    keys: &Keys,
    robot: &str,
    counters: &Counters,
) -> anyhow::Result<(f64, f64)> {
    let start = Instant::now();
    let utterance = Utterance {
        utterance_id: Uuid::new_v4(),
        operator: "bench".into(),
        robot: Some(robot.to_string()),
        text: "report".into(),
    };
    let reply: SayReply = wire::get(
        operator,
        &keys.hub_say("bench"),
        &utterance,
        Duration::from_secs(10),
    )
    .await?;
    let SayReply::Dispatched { command_id, .. } = reply else {
        bail!("{robot} did not take the command: {reply:?}");
    };
    let dispatched = start.elapsed().as_secs_f64() * 1000.0;
    let until = Instant::now() + Duration::from_secs(10);
    loop {
        let left = until.saturating_duration_since(Instant::now());
        let sample = tokio::time::timeout(left, events.recv_async())
            .await
            .context("no final word in 10 s")?
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let Some(event) = wire::decode_sample::<OperatorEvent>(&sample, counters) else {
            continue;
        };
        if event.command_id == command_id && event.status.is_final() {
            return Ok((dispatched, start.elapsed().as_secs_f64() * 1000.0));
        }
    }
}

/// Stops the recorder (Ctrl-C: it closes the file with its summary) and measures what the
/// recording cost: messages a second, bytes per robot-minute, the recorder's CPU and memory.
fn recording_cost(
    mut recorder: Reaped,
    path: &Path,
    robots: usize,
    recorder_cpu_percent: f64,
    recorder_rss_mib: f64,
) -> anyhow::Result<RecordingLoad> {
    Command::new("kill")
        .args(["-INT", &recorder.0.id().to_string()])
        .status()?;
    let _ = recorder.0.wait();
    let summary = crate::recording::replay::inspect(path)?;
    let span = summary["span_s"].as_f64().unwrap_or_default().max(1e-9);
    let fleet_messages: u64 = summary["channels"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|c| c["topic"].as_str().is_some_and(|t| t.starts_with("fleet/")))
        .filter_map(|c| c["messages"].as_u64())
        .sum();
    let file_bytes = std::fs::metadata(path)?.len();
    Ok(RecordingLoad {
        fleet_messages_per_second: fleet_messages as f64 / span,
        file_bytes,
        bytes_per_robot_minute: file_bytes as f64 / (robots as f64 * span / 60.0),
        recorder_cpu_percent,
        recorder_rss_mib,
    })
}

pub async fn run(net: &NetArgs, config: &LoadConfig) -> anyhow::Result<LoadReport> {
    if config.robots == 0
        || config.rate_hz <= 0.0
        || config.seconds <= 0.0
        || config.command_rate_hz <= 0.0
    {
        bail!("robots, rates and seconds must be positive");
    }
    let port = free_port()?;
    let router = format!("tcp/127.0.0.1:{port}");
    let zenohd = Command::new(&config.zenohd)
        .args(["--listen", &router, "--no-multicast-scouting"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .with_context(|| format!("starting {}", config.zenohd.display()))?;
    let _zenohd = Reaped(zenohd);
    tokio::time::sleep(Duration::from_millis(500)).await;
    let keys = net.keys();
    let hub = client_of(&router, &keys)?
        .arg("serve")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .context("starting the hub")?;
    let hub_pid = hub.id();
    let _hub = Reaped(hub);

    let client = NetArgs {
        fleet: keys.fleet().to_string(),
        mode: Some(Mode::Client),
        connect: vec![router.clone()],
        no_multicast_scouting: true,
        ..NetArgs::default()
    };
    let stop = fleet_net::Shutdown::new();
    let sent = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let mut robots = JoinSet::new();
    for i in 0..config.robots {
        let session = fleet_net::open(client.to_config(Mode::Client)?).await?;
        robots.spawn(stand_in(
            session,
            keys.clone(),
            format!("r{i}"),
            config.rate_hz,
            stop.clone(),
            sent.clone(),
        ));
    }
    let operator = fleet_net::open(client.to_config(Mode::Client)?).await?;
    wait_for_fleet(&operator, &keys, config.robots).await?;
    let recorder = match &config.record {
        Some(path) => Some(start_recorder(&router, &keys, path)?),
        None => None,
    };
    let events = operator
        .declare_subscriber(keys.operator_events("bench"))
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let counters = Counters::default();
    // The steady state: a moment to settle, then the window.
    tokio::time::sleep(Duration::from_secs(2)).await;
    let (cpu0, t0) = (cpu_seconds(hub_pid)?, Instant::now());
    let recorder_cpu0 = match &recorder {
        Some(r) => cpu_seconds(r.0.id())?,
        None => 0.0,
    };
    let mut recorder_rss: f64 = 0.0;
    let sent0 = sent.load(std::sync::atomic::Ordering::Relaxed);
    let mut rss_max: f64 = rss_mib(hub_pid)?;
    let (mut dispatched, mut finals) = (Vec::new(), Vec::new());
    let every = Duration::from_secs_f64(1.0 / config.command_rate_hz);
    let mut i = 0usize;
    while t0.elapsed().as_secs_f64() < config.seconds {
        let robot = format!("r{}", i % config.robots);
        i += 1;
        let start = Instant::now();
        let (to_dispatch, to_final) =
            command_round_trip(&operator, &events, &keys, &robot, &counters).await?;
        dispatched.push(to_dispatch);
        finals.push(to_final);
        rss_max = rss_max.max(rss_mib(hub_pid)?);
        if let Some(r) = &recorder {
            recorder_rss = recorder_rss.max(rss_mib(r.0.id())?);
        }
        tokio::time::sleep(every.saturating_sub(start.elapsed())).await;
    }
    let seconds = t0.elapsed().as_secs_f64();
    let cpu = cpu_seconds(hub_pid)? - cpu0;
    let recording = match (recorder, &config.record) {
        (Some(r), Some(path)) => {
            let recorder_cpu = cpu_seconds(r.0.id())? - recorder_cpu0;
            let per_second = 100.0 * recorder_cpu / seconds.max(1e-9);
            Some(recording_cost(
                r,
                path,
                config.robots,
                per_second,
                recorder_rss,
            )?)
        }
        _ => None,
    };
    rss_max = rss_max.max(rss_mib(hub_pid)?);
    let roster: schemas::operator::Roster = wire::get(
        &operator,
        &keys.hub_roster(),
        &schemas::operator::RosterQuery,
        Duration::from_secs(2),
    )
    .await?;
    let fresh = roster
        .robots
        .iter()
        .filter(|e| e.last_seen_ms.is_some_and(|ms| ms < 1000))
        .count();
    let states = sent.load(std::sync::atomic::Ordering::Relaxed) - sent0;
    stop.trigger();
    while let Some(done) = robots.join_next().await {
        done??;
    }
    let _ = operator.close().await;
    dispatched.sort_by(f64::total_cmp);
    finals.sort_by(f64::total_cmp);
    Ok(LoadReport {
        robots: config.robots,
        rate_hz: config.rate_hz,
        states_per_second: states as f64 / seconds.max(1e-9),
        commands: dispatched.len(),
        dispatched_ms: (percentile(&dispatched, 0.5), percentile(&dispatched, 0.99)),
        final_ms: (percentile(&finals, 0.5), percentile(&finals, 0.99)),
        hub_cpu_percent: 100.0 * cpu / seconds.max(1e-9),
        hub_rss_mib: rss_max,
        seconds,
        robots_on_roster: fresh,
        recording,
    })
}
