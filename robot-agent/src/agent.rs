//! The robot agent as a Zenoh service: takes commands, plans and executes missions through
//! its behavior servers, publishes state, mission events and the mission's tree.

use std::collections::{HashSet, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::behavior::{
    ActionFeedback, ActionResult, CancelGoal, GoalAck, MissionTree, Server, TreeNode,
};
use schemas::common::{Capability, Platform, Twist2};
use schemas::keys::Keys;
use schemas::mission::{
    AckOutcome, CommandAck, CommandBody, MissionEvent, RobotCommand, RobotState,
};
use schemas::sim::Odometry;
use tokio::sync::mpsc;
use uuid::Uuid;
use zenoh::Session;
use zenoh_ext::{AdvancedPublisher, AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};

use crate::behaviors::description;
use crate::behaviors::manipulation::{self, ManipConfig, SharedPayload};
use crate::behaviors::navigation::{self, NavConfig, NavShared, SharedPath, send_drive};
use crate::board::{Board, GoalState, Request};
use crate::conditions::{ConditionError, Conditions};
use crate::covert::{CovertError, CovertWeights};
use crate::domain::{AgentDomain, DomainError, Library};
use crate::estimation::{EstimationError, PushEstimator};
use crate::executor::Executor;
use crate::localise::Localiser;
use crate::perception::{self, SharedLocaliser};
use fleet_net::world_feed::SharedWorld;

#[derive(Debug, Clone)]
pub struct AgentConfig {
    pub name: String,
    pub platform: Platform,
    pub keys: Keys,
    /// Mission tick period (10 Hz, as the paper's executor).
    pub tick: Duration,
    /// State publication period.
    pub state_every: Duration,
    /// The planning domain: conditions and action templates.
    pub domain: Library,
    /// The covert planner's learned weights.
    pub covert: CovertWeights,
    /// The push estimator's models.
    pub estimator: PushEstimator,
}

impl AgentConfig {
    /// A configuration with the shipped planning domain.
    pub fn new(
        name: impl Into<String>,
        platform: Platform,
        keys: Keys,
    ) -> Result<Self, ConfigError> {
        Ok(Self {
            name: name.into(),
            platform,
            keys,
            tick: Duration::from_millis(100),
            state_every: Duration::from_millis(200),
            domain: Library::shipped()?,
            covert: CovertWeights::shipped()?,
            estimator: PushEstimator::shipped()?,
        })
    }
}

/// A shipped data file of the agent that does not load.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error(transparent)]
    Domain(#[from] DomainError),
    #[error(transparent)]
    Covert(#[from] CovertError),
    #[error(transparent)]
    Estimator(#[from] EstimationError),
}

#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    #[error(transparent)]
    Wire(#[from] WireError),
    #[error("robot name {0:?}: 1 to 64 bytes of ASCII letters, digits, '-' and '_'")]
    BadName(String),
    #[error(transparent)]
    Conditions(#[from] ConditionError),
    #[error(
        "a robot named {0:?} is already on this fleet: two agents with one name would both run its commands; give this one another --name, or stop the other"
    )]
    Duplicate(String),
}

/// How long a starting agent waits for a robot of its name to leave the fleet (a predecessor
/// killed a moment ago whose token the router is still undeclaring) before refusing.
const DUPLICATE_WAIT: Duration = Duration::from_secs(5);

/// Whether a robot named `name` is alive on the fleet now, and stays so for
/// [`DUPLICATE_WAIT`].
async fn name_taken(session: &Session, keys: &Keys, name: &str) -> Result<bool, WireError> {
    let key = keys.alive("robot", name);
    let deadline = tokio::time::Instant::now() + DUPLICATE_WAIT;
    loop {
        let replies = session
            .liveliness()
            .get(&key)
            .timeout(Duration::from_secs(2))
            .await
            .map_err(wire::zenoh_err(&key))?;
        let mut alive = false;
        while let Ok(reply) = replies.recv_async().await {
            alive |= reply.result().is_ok();
        }
        if !alive {
            return Ok(false);
        }
        if tokio::time::Instant::now() >= deadline {
            return Ok(true);
        }
        tokio::time::sleep(Duration::from_millis(250)).await;
    }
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

/// How long a behavior server may take to acknowledge a request.
const SERVER_TIMEOUT: Duration = Duration::from_secs(1);

/// Why a behavior server did not acknowledge a goal; the text is the goal's rejection, which
/// the operator hears when the mission fails.
#[derive(Debug, thiserror::Error)]
enum GoalCallError {
    #[error("my {} behavior is not running on this robot", server.name())]
    NotRunning { server: Server },
    #[error(transparent)]
    Wire(WireError),
}

/// Sends the blackboard's requests to the behavior servers in order (a cancel never
/// overtakes its goal), reporting each goal's acknowledgement.
async fn send_requests(
    session: Session,
    keys: Keys,
    robot: String,
    mut requests: mpsc::UnboundedReceiver<Request>,
    acks: mpsc::UnboundedSender<(Uuid, Result<GoalAck, GoalCallError>)>,
) {
    while let Some(request) = requests.recv().await {
        match request {
            Request::Send(goal) => {
                let server = goal.goal.server();
                let key = keys.behavior_goal(&robot, server);
                let answer = wire::get_local::<_, GoalAck>(&session, &key, &goal, SERVER_TIMEOUT)
                    .await
                    .map_err(|e| {
                        // The operator hears the mission fail in words; the log keeps the call.
                        tracing::warn!(goal = %goal.goal_id, server = server.name(), "behavior call failed: {e}");
                        match e {
                            WireError::NoReply { .. } => GoalCallError::NotRunning { server },
                            other => GoalCallError::Wire(other),
                        }
                    });
                if acks.send((goal.goal_id, answer)).is_err() {
                    return;
                }
            }
            Request::Cancel { server, goal_id } => {
                let key = keys.behavior_cancel(&robot, server);
                if let Err(e) = wire::get_local::<_, GoalAck>(
                    &session,
                    &key,
                    &CancelGoal { goal_id },
                    SERVER_TIMEOUT,
                )
                .await
                {
                    tracing::warn!(%goal_id, server = server.name(), "behavior call failed (cancel): {e}");
                }
            }
        }
    }
}

/// Runs the agent of robot `config.name`, with its behavior servers, until `shutdown` fires.
pub async fn run(
    session: Session,
    config: AgentConfig,
    shutdown: Shutdown,
) -> Result<(), AgentError> {
    if !schemas::keys::valid_name(&config.name) {
        return Err(AgentError::BadName(
            config
                .name
                .chars()
                .take(schemas::keys::MAX_NAME_BYTES)
                .collect(),
        ));
    }
    let keys = config.keys.clone();
    let name = config.name.clone();
    if name_taken(&session, &keys, &name).await? {
        tracing::error!(robot = %name, "another agent has this robot's name; not starting");
        return Err(AgentError::Duplicate(name));
    }
    let capabilities = config.platform.capabilities().to_vec();
    let limits = config.platform.limits();
    let counters = Arc::new(Counters::default());
    let domain = AgentDomain::new(config.domain.clone(), config.platform);
    let mut board = Board::new(limits.radius, Conditions::new(&config.domain.conditions)?);
    let mut executor = Executor::new(name.clone());

    // The behavior servers run beside the executor and stop after it, once the cancels of
    // its halted mission have reached them (a child of `shutdown` would stop with it, and
    // the cancels would find nobody).
    let servers = Shutdown::new();
    let path: SharedPath = Arc::new(Mutex::new(Vec::new()));
    let localiser: SharedLocaliser = Arc::new(Mutex::new(Localiser::new()));
    let payload: SharedPayload = Arc::default();
    let mut behaviors = tokio::task::JoinSet::new();
    // One copy of the world model for the whole robot, kept by a task of its own: nothing
    // that drives the robot waits for a snapshot over the uplink.
    let (world, keeper) =
        SharedWorld::declare(&session, &keys, counters.clone(), servers.clone()).await?;
    behaviors.spawn(async move {
        keeper.run().await;
        Ok(())
    });
    behaviors.spawn(perception::run(
        session.clone(),
        keys.clone(),
        name.clone(),
        localiser.clone(),
        world.clone(),
        counters.clone(),
        servers.clone(),
    ));
    behaviors.spawn(navigation::run(
        session.clone(),
        NavConfig {
            robot: name.clone(),
            keys: keys.clone(),
            limits,
            tick: config.tick,
            covert: config.covert.clone(),
        },
        NavShared {
            path: path.clone(),
            localiser: localiser.clone(),
            payload: payload.clone(),
            world: world.clone(),
        },
        counters.clone(),
        servers.clone(),
    ));
    let has_arm = [Capability::Push, Capability::Grasp]
        .iter()
        .any(|c| capabilities.contains(c));
    if has_arm {
        behaviors.spawn(manipulation::run(
            session.clone(),
            ManipConfig {
                keys: keys.clone(),
                robot: name.clone(),
                radius: limits.radius,
                estimator: config.estimator.clone(),
            },
            payload.clone(),
            world.clone(),
            counters.clone(),
            servers.clone(),
        ));
    }
    behaviors.spawn(description::run(
        session.clone(),
        keys.clone(),
        name.clone(),
        counters.clone(),
        servers.clone(),
    ));
    let (request_tx, request_rx) = mpsc::unbounded_channel();
    let (ack_tx, mut ack_rx) = mpsc::unbounded_channel();
    let requests = tokio::spawn(send_requests(
        session.clone(),
        keys.clone(),
        name.clone(),
        request_rx,
        ack_tx,
    ));

    let _presence =
        fleet_net::presence::declare(&session, &keys, "robot", &name, counters.clone()).await?;
    let missions = declare_mission_publisher(&session, &keys, &name).await?;
    let cmd_key = keys.robot_cmd(&name);
    let commands = session
        .declare_queryable(&cmd_key)
        .await
        .map_err(wire::zenoh_err(&cmd_key))?;
    let odom_key = keys.robot_pose(&name);
    let odometry = wire::subscribe(&session, &odom_key).await?;
    let result_key = keys.behavior_result_all(&name);
    let results = wire::subscribe_local(&session, &result_key).await?;
    let feedback_key = keys.behavior_feedback_all(&name);
    let feedback = wire::subscribe_local(&session, &feedback_key).await?;

    let mut twist = Twist2::default();
    let mut seen = SeenCommands::new();
    let mut published_tree: Option<TreeNode> = None;
    let mut tick = tokio::time::interval(config.tick);
    let mut state_tick = tokio::time::interval(config.state_every);
    let flush = |board: &mut Board| {
        for r in board.outbox.drain(..) {
            if request_tx.send(r).is_err() {
                tracing::error!("the request sender stopped");
            }
        }
    };
    tracing::info!(robot = %name, platform = %config.platform, "agent running");

    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            query = commands.recv_async() => {
                let Ok(query) = query else { break };
                let Some(cmd) = wire::decode_query::<RobotCommand>(&query, &counters).await else { continue };
                let (outcome, events) = if !seen.insert(cmd.command_id) {
                    (AckOutcome::Duplicate, vec![])
                } else {
                    board.now = Instant::now();
                    board.world = world.current();
                    let stop = matches!(cmd.body, CommandBody::Stop);
                    let result = executor.command(&mut board, &domain, cmd.command_id, cmd.body);
                    flush(&mut board);
                    if stop {
                        // Halted now, not at the next tick: the base stops even if the
                        // navigation server is slow to take the cancel.
                        send_drive(&session, &keys, &name, Twist2::default()).await;
                    }
                    tracing::info!(robot = %name, command = %cmd.command_id, utterance = %cmd.utterance, outcome = ?result.0, "command");
                    result
                };
                if let Err(e) = wire::reply(&query, &CommandAck { command_id: cmd.command_id, outcome }).await {
                    tracing::warn!("command ack: {e}");
                }
                emit(&missions, events).await;
                publish_tree(&session, &keys, &name, &mut executor, &board, &mut published_tree).await;
            }
            sample = odometry.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(odom) = wire::decode_sample::<Odometry>(&sample, &counters) {
                    board.pose = Some(odom.pose);
                    board.speed = odom.twist.v.abs();
                    board.battery = odom.battery;
                    twist = odom.twist;
                }
            }
            sample = results.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(r) = wire::decode_sample::<ActionResult>(&sample, &counters)
                    && let Some(state) = board.goals.get_mut(&r.goal_id) {
                        *state = GoalState::Done { outcome: r.outcome, text: r.text };
                    }
            }
            sample = feedback.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(f) = wire::decode_sample::<ActionFeedback>(&sample, &counters)
                    && let Some(state) = board.goals.get_mut(&f.goal_id)
                    && matches!(state, GoalState::Sent { .. } | GoalState::Accepted) {
                        *state = GoalState::Accepted;
                    }
            }
            ack = ack_rx.recv() => {
                let Some((id, answer)) = ack else { break };
                if let Some(state) = board.goals.get_mut(&id)
                    && matches!(state, GoalState::Sent { .. }) {
                        *state = match answer {
                            Ok(GoalAck { rejected: None, .. }) => GoalState::Accepted,
                            Ok(GoalAck { rejected: Some(why), .. }) => GoalState::Rejected(why),
                            Err(e) => GoalState::Rejected(e.to_string()),
                        };
                    }
            }
            _ = tick.tick() => {
                if !executor.is_running() { continue }
                board.world = world.current();
                board.begin_tick(Instant::now());
                let events = executor.tick(&mut board, &domain);
                flush(&mut board);
                emit(&missions, events).await;
                publish_tree(&session, &keys, &name, &mut executor, &board, &mut published_tree).await;
            }
            _ = state_tick.tick() => {
                let state = RobotState {
                    robot: name.clone(),
                    platform: config.platform,
                    capabilities: capabilities.clone(),
                    pose: board.pose.unwrap_or_default(),
                    twist,
                    battery: board.battery,
                    mission: executor.last,
                    path: path.lock().map(|p| p.clone()).unwrap_or_default(),
                    unix_ms: fleet_net::unix_ms(),
                    world_revision: world.current().revision(),
                };
                if let Err(e) = wire::put(&session, &keys.robot_state(&name), &state).await {
                    tracing::debug!("state: {e}");
                }
            }
        }
    }
    let events = executor.halt(&mut board, "The robot agent is shutting down.");
    flush(&mut board);
    emit(&missions, events).await;
    drop(request_tx);
    // Let queued cancels reach the servers before they stop.
    let _ = tokio::time::timeout(Duration::from_secs(1), requests).await;
    servers.trigger();
    while let Some(done) = behaviors.join_next().await {
        if let Ok(Err(e)) = done {
            tracing::warn!("a behavior server stopped with an error: {e}");
        }
    }
    send_drive(&session, &keys, &name, Twist2::default()).await;
    Ok(())
}

/// Publishes mission events. The publisher caches them, so a hub that was cut off or
/// restarted recovers what it missed, in order (see [`declare_mission_publisher`]).
async fn emit(missions: &AdvancedPublisher<'_>, events: Vec<MissionEvent>) {
    for event in events {
        let bytes = match schemas::encode(&event) {
            Ok(bytes) => bytes,
            Err(e) => {
                tracing::error!("mission event lost: {e}");
                continue;
            }
        };
        if let Err(e) = missions.put(bytes).await {
            tracing::error!("mission event lost: {e}");
        }
    }
}

/// Mission events a hub can recover after a cut link: this many per robot.
const MISSION_EVENTS_KEPT: usize = 512;
/// How often the publisher says how far its events have got, so a subscriber that missed
/// some notices and asks for them.
const MISSION_HEARTBEAT: Duration = Duration::from_millis(500);

async fn declare_mission_publisher(
    session: &Session,
    keys: &Keys,
    robot: &str,
) -> Result<AdvancedPublisher<'static>, WireError> {
    let key = keys.robot_mission(robot);
    session
        .declare_publisher(key.clone())
        .cache(CacheConfig::default().max_samples(MISSION_EVENTS_KEPT))
        .sample_miss_detection(MissDetectionConfig::default().heartbeat(MISSION_HEARTBEAT))
        .publisher_detection()
        .await
        .map_err(wire::zenoh_err(&key))
}

/// Publishes the mission's tree when a node's status changed, and once more when it ends.
async fn publish_tree(
    session: &Session,
    keys: &Keys,
    robot: &str,
    executor: &mut Executor,
    board: &Board,
    published: &mut Option<TreeNode>,
) {
    let mut views: Vec<MissionTree> = executor.take_ended().into_iter().collect();
    if let Some(view) = executor.view(board)
        && published.as_ref() != Some(&view.tree)
    {
        views.push(view);
    }
    for mut view in views {
        view.unix_ms = fleet_net::unix_ms();
        *published = Some(view.tree.clone());
        match schemas::codec::encode_json(&view) {
            Ok(bytes) => {
                let key = keys.robot_tree(robot);
                if let Err(e) = session
                    .put(&key, bytes)
                    .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
                    .await
                {
                    tracing::debug!("tree: {e}");
                }
            }
            Err(e) => tracing::error!("cannot encode the mission tree: {e}"),
        }
    }
}
