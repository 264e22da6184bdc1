//! The robot agent as a Zenoh service: takes commands, runs missions, drives the base,
//! publishes state and mission events.

use std::collections::{HashSet, VecDeque};
use std::sync::Arc;
use std::time::{Duration, Instant};

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::common::{Platform, Twist2};
use schemas::keys::Keys;
use schemas::mission::{
    AckOutcome, CommandAck, CommandBody, Mission, MissionEvent, MissionStatus, RobotCommand,
    RobotState,
};
use schemas::sim::{Detections, DriveCommand, Odometry};
use schemas::world::{WorldChange, WorldQuery, WorldSnapshot};
use uuid::Uuid;
use zenoh::Session;

use crate::bt::{Node, Status};
use crate::control::Tracker;
use crate::mirror::Applied;
use crate::mission::{self, MissionCtx, action_words};

#[derive(Debug, Clone)]
pub struct AgentConfig {
    pub name: String,
    pub platform: Platform,
    pub keys: Keys,
    /// Mission tick period (10 Hz, as the paper's executor).
    pub tick: Duration,
    /// State publication period.
    pub state_every: Duration,
}

impl AgentConfig {
    pub fn new(name: impl Into<String>, platform: Platform, keys: Keys) -> Self {
        Self {
            name: name.into(),
            platform,
            keys,
            tick: Duration::from_millis(100),
            state_every: Duration::from_millis(200),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    #[error(transparent)]
    Wire(#[from] WireError),
    #[error("robot name {0:?} cannot be part of a key expression")]
    BadName(String),
}

/// The mission being executed.
struct Running {
    command_id: Uuid,
    actions: Vec<schemas::mission::Action>,
    tree: Node<MissionCtx>,
    /// Steps of the root sequence finished so far.
    finished: usize,
    seq: u32,
}

/// Remembers executed command ids so a retried command runs once.
struct SeenCommands {
    order: VecDeque<Uuid>,
    set: HashSet<Uuid>,
}

impl SeenCommands {
    const CAPACITY: usize = 4096;

    fn new() -> Self {
        Self {
            order: VecDeque::new(),
            set: HashSet::new(),
        }
    }

    /// Records `id`; false if it was already there.
    fn insert(&mut self, id: Uuid) -> bool {
        if !self.set.insert(id) {
            return false;
        }
        self.order.push_back(id);
        if self.order.len() > Self::CAPACITY
            && let Some(old) = self.order.pop_front()
        {
            self.set.remove(&old);
        }
        true
    }
}

/// Runs the agent of robot `config.name` until `shutdown` fires.
pub async fn run(
    session: Session,
    config: AgentConfig,
    shutdown: Shutdown,
) -> Result<(), AgentError> {
    if !schemas::keys::valid_name(&config.name) {
        return Err(AgentError::BadName(config.name));
    }
    let keys = config.keys.clone();
    let name = config.name.clone();
    let capabilities = config.platform.capabilities().to_vec();
    let limits = config.platform.limits();
    let counters = Arc::new(Counters::default());

    let _presence =
        fleet_net::presence::declare(&session, &keys, "robot", &name, counters.clone()).await?;
    let cmd_key = keys.robot_cmd(&name);
    let commands = session
        .declare_queryable(&cmd_key)
        .await
        .map_err(wire::zenoh_err(&cmd_key))?;
    let odom_key = keys.sim_odom(&name);
    let odometry = session
        .declare_subscriber(&odom_key)
        .await
        .map_err(wire::zenoh_err(&odom_key))?;
    let det_key = keys.detections(&name);
    let detections = session
        .declare_subscriber(&det_key)
        .await
        .map_err(wire::zenoh_err(&det_key))?;
    let changes_key = keys.world_changes();
    let changes = session
        .declare_subscriber(&changes_key)
        .await
        .map_err(wire::zenoh_err(&changes_key))?;

    let mut ctx = MissionCtx::new(
        limits.radius,
        Tracker {
            lookahead: 0.8,
            max_speed: limits.max_speed,
            max_turn_rate: limits.max_turn_rate,
        },
    );
    let mut twist = Twist2::default();
    let mut battery = 1.0f32;
    let mut running: Option<Running> = None;
    // Missions to run after the current one ("after that …"), with their next event number.
    let mut queued: VecDeque<(Uuid, Mission, u32)> = VecDeque::new();
    let mut last: Option<(Uuid, MissionStatus)> = None;
    let mut seen = SeenCommands::new();
    let mut tick = tokio::time::interval(config.tick);
    let mut state_tick = tokio::time::interval(config.state_every);
    let mut resync = tokio::time::interval(Duration::from_secs(2));
    tracing::info!(robot = %name, platform = %config.platform, "agent running");

    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            query = commands.recv_async() => {
                let Ok(query) = query else { break };
                let Some(cmd) = wire::decode_query::<RobotCommand>(&query, &counters).await else { continue };
                let outcome = if !seen.insert(cmd.command_id) {
                    AckOutcome::Duplicate
                } else {
                    match cmd.body {
                        CommandBody::Stop => {
                            queued.clear();
                            if let Some(mut r) = running.take() {
                                r.tree.halt(&mut ctx);
                                emit(&session, &keys, &name, r.command_id, &mut r.seq, MissionStatus::Canceled, "Stopped.".into()).await;
                                last = Some((r.command_id, MissionStatus::Canceled));
                            }
                            send_drive(&session, &keys, &name, Twist2::default()).await;
                            AckOutcome::Accepted
                        }
                        CommandBody::Execute(m) => match mission::build(&m.actions, &capabilities, &ctx) {
                            Ok(_) => {
                                queued.clear();
                                if let Some(mut r) = running.take() {
                                    r.tree.halt(&mut ctx);
                                    emit(&session, &keys, &name, r.command_id, &mut r.seq, MissionStatus::Canceled, "Dropping my previous mission for a new one.".into()).await;
                                }
                                running = begin(&session, &keys, &name, &capabilities, &mut ctx, cmd.command_id, m).await;
                                last = running.as_ref().map(|r| (r.command_id, MissionStatus::Running));
                                tracing::info!(robot = %name, command = %cmd.command_id, utterance = %cmd.utterance, "mission accepted");
                                AckOutcome::Accepted
                            }
                            Err(e) => AckOutcome::Rejected { reason: e.to_string() },
                        },
                        CommandBody::Append(m) => match mission::build(&m.actions, &capabilities, &ctx) {
                            Ok(_) if running.is_some() => {
                                let words: Vec<String> = m.actions.iter().map(action_words).collect();
                                let mut seq = 0;
                                emit(&session, &keys, &name, cmd.command_id, &mut seq, MissionStatus::Running, format!("Queued: after my current mission I will {}.", words.join(", then "))).await;
                                queued.push_back((cmd.command_id, m, seq));
                                AckOutcome::Accepted
                            }
                            Ok(_) => {
                                running = begin(&session, &keys, &name, &capabilities, &mut ctx, cmd.command_id, m).await;
                                last = running.as_ref().map(|r| (r.command_id, MissionStatus::Running));
                                AckOutcome::Accepted
                            }
                            Err(e) => AckOutcome::Rejected { reason: e.to_string() },
                        },
                    }
                };
                if let Err(e) = wire::reply(&query, &CommandAck { command_id: cmd.command_id, outcome }).await {
                    tracing::warn!("command ack: {e}");
                }
            }
            sample = odometry.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(odom) = wire::decode_sample::<Odometry>(&sample, &counters) {
                    ctx.pose = Some(odom.pose);
                    ctx.blocked = odom.blocked;
                    twist = odom.twist;
                    battery = odom.battery;
                }
            }
            sample = detections.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(frame) = wire::decode_sample::<Detections>(&sample, &counters) {
                    ctx.frames.push_back(frame);
                    while ctx.frames.len() > 3 {
                        ctx.frames.pop_front();
                    }
                }
            }
            sample = changes.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(change) = wire::decode_sample::<WorldChange>(&sample, &counters)
                    && let Applied::Gap { have, got } = ctx.world.apply(change) {
                        tracing::debug!("world feed gap ({have} → {got}); resynchronising");
                        fetch_world(&session, &keys, &mut ctx).await;
                    }
            }
            _ = resync.tick() => {
                if !ctx.world.is_ready() {
                    fetch_world(&session, &keys, &mut ctx).await;
                }
            }
            _ = tick.tick() => {
                let Some(r) = running.as_mut() else { continue };
                ctx.now = Instant::now();
                ctx.drive = None;
                let status = r.tree.tick(&mut ctx);
                if let Some(drive) = ctx.drive {
                    send_drive(&session, &keys, &name, drive).await;
                }
                // Steps that finished this tick speak first: anything said this tick came from
                // a later step.
                let finished = if status == Status::Success { r.actions.len() } else { r.tree.finished_children().unwrap_or(0) };
                let mut said: Vec<String> = r.actions.iter().take(finished).skip(r.finished).filter_map(mission::completion_words).collect();
                said.append(&mut ctx.said);
                r.finished = r.finished.max(finished);
                let final_status = match status {
                    Status::Running => None,
                    Status::Success => Some(MissionStatus::Succeeded),
                    Status::Failure => Some(MissionStatus::Failed),
                };
                let final_text = final_status.map(|_| said.pop().unwrap_or_else(|| "Done.".into()));
                for text in said {
                    emit(&session, &keys, &name, r.command_id, &mut r.seq, MissionStatus::Running, text).await;
                }
                if let (Some(status), Some(text)) = (final_status, final_text) {
                    emit(&session, &keys, &name, r.command_id, &mut r.seq, status, text).await;
                    send_drive(&session, &keys, &name, Twist2::default()).await;
                    last = Some((r.command_id, status));
                    tracing::info!(robot = %name, command = %r.command_id, ?status, "mission ended");
                    running = None;
                    ctx.path.clear();
                    if let Some((id, m, seq)) = queued.pop_front() {
                        running = begin(&session, &keys, &name, &capabilities, &mut ctx, id, m).await;
                        if let Some(r) = running.as_mut() {
                            r.seq = r.seq.max(seq + 1);
                        }
                        last = running.as_ref().map(|r| (r.command_id, MissionStatus::Running)).or(last);
                    }
                }
            }
            _ = state_tick.tick() => {
                let state = RobotState {
                    robot: name.clone(),
                    platform: config.platform,
                    capabilities: capabilities.clone(),
                    pose: ctx.pose.unwrap_or_default(),
                    twist,
                    battery,
                    mission: last,
                    path: ctx.path.clone(),
                    unix_ms: fleet_net::unix_ms(),
                };
                if let Err(e) = wire::put(&session, &keys.robot_state(&name), &state).await {
                    tracing::debug!("state: {e}");
                }
            }
        }
    }
    send_drive(&session, &keys, &name, Twist2::default()).await;
    Ok(())
}

/// Builds and starts a mission, announcing it; a mission that cannot be built is reported
/// failed.
async fn begin(
    session: &Session,
    keys: &Keys,
    robot: &str,
    capabilities: &[schemas::common::Capability],
    ctx: &mut MissionCtx,
    command_id: Uuid,
    mission: Mission,
) -> Option<Running> {
    ctx.reported.clear();
    ctx.said.clear();
    let mut seq = 0;
    match mission::build(&mission.actions, capabilities, ctx) {
        Ok(tree) => {
            let words: Vec<String> = mission.actions.iter().map(action_words).collect();
            emit(
                session,
                keys,
                robot,
                command_id,
                &mut seq,
                MissionStatus::Running,
                format!("On it: I will {}.", words.join(", then ")),
            )
            .await;
            Some(Running {
                command_id,
                actions: mission.actions,
                tree,
                finished: 0,
                seq,
            })
        }
        Err(e) => {
            emit(
                session,
                keys,
                robot,
                command_id,
                &mut seq,
                MissionStatus::Failed,
                format!("{e}."),
            )
            .await;
            None
        }
    }
}

async fn fetch_world(session: &Session, keys: &Keys, ctx: &mut MissionCtx) {
    match wire::get::<WorldQuery, WorldSnapshot>(
        session,
        &keys.world_query(),
        &WorldQuery::All,
        Duration::from_secs(1),
    )
    .await
    {
        Ok(snapshot) => ctx.world.apply_snapshot(snapshot),
        Err(e) => tracing::debug!("world snapshot: {e}"),
    }
}

async fn send_drive(session: &Session, keys: &Keys, robot: &str, twist: Twist2) {
    if let Err(e) = wire::put(session, &keys.sim_cmd_vel(robot), &DriveCommand { twist }).await {
        tracing::warn!("drive command: {e}");
    }
}

async fn emit(
    session: &Session,
    keys: &Keys,
    robot: &str,
    command_id: Uuid,
    seq: &mut u32,
    status: MissionStatus,
    text: String,
) {
    let event = MissionEvent {
        command_id,
        robot: robot.to_string(),
        seq: *seq,
        status,
        text,
    };
    *seq += 1;
    if let Err(e) = wire::put(session, &keys.robot_mission(robot), &event).await {
        tracing::error!("mission event lost: {e}");
    }
}
