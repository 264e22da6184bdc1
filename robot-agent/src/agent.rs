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
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::query::{Query, Queryable};
use zenoh::sample::Sample;
use zenoh_ext::{AdvancedPublisher, AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};

use crate::behaviors::description;
use crate::behaviors::manipulation::{self, ManipConfig, SharedPayload};
use crate::behaviors::navigation::{self, NavConfig, NavShared, SharedPath, send_drive};
use crate::estimation::{EstimationError, PushEstimator};
use crate::navigation::covert::{CovertError, CovertWeights};
use crate::perception::localise::Localiser;
use crate::perception::{self, SharedLocaliser};
use crate::planning::board::{Board, GoalState, Request};
use crate::planning::conditions::{ConditionError, Conditions};
use crate::planning::domain::{AgentDomain, DomainError, Library};
use crate::planning::executor::Executor;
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
    check_name(&session, &config).await?;
    let (keys, name) = (&config.keys, &config.name);
    let counters = Arc::new(Counters::default());
    let domain = AgentDomain::new(config.domain.clone(), config.platform);
    let board = Board::new(
        config.platform.limits().radius,
        Conditions::new(&config.domain.conditions)?,
    );
    // The behavior servers run beside the executor and stop after it, once the cancels of
    // its halted mission have reached them (a child of `shutdown` would stop with it, and
    // the cancels would find nobody).
    let servers = Shutdown::new();
    let behaviors = start_behaviors(&session, &config, &counters, &servers).await?;
    // Unbounded on purpose, both ways: the tick must never wait on a full channel (a Stop
    // is sent from it) nor drop a request (a dropped cancel leaves a goal running). What
    // flows is bounded by the tree: a tick queues a goal only when a leaf starts one and a
    // cancel only when it halts one, and each goal gets one acknowledgement back.
    let (request_tx, request_rx) = mpsc::unbounded_channel();
    let (ack_tx, ack_rx) = mpsc::unbounded_channel();
    let requests = tokio::spawn(send_requests(
        session.clone(),
        keys.clone(),
        name.clone(),
        request_rx,
        ack_tx,
    ));
    let _presence =
        fleet_net::presence::declare(&session, keys, "robot", name, counters.clone()).await?;
    let io = Endpoints::declare(&session, keys, name).await?;

    let mut agent = Agent {
        session: session.clone(),
        keys: keys.clone(),
        name: name.clone(),
        platform: config.platform,
        tick: config.tick,
        state_every: config.state_every,
        counters,
        domain,
        board,
        executor: Executor::new(name.clone()),
        world: behaviors.world.clone(),
        path: behaviors.path.clone(),
        requests: request_tx,
        twist: Twist2::default(),
        seen: SeenCommands::new(),
        published_tree: None,
    };
    tracing::info!(robot = %name, platform = %config.platform, "agent running");
    agent.serve(&io, ack_rx, &shutdown).await;
    // The halt consumes the agent, closing the request channel: the sender stops once it
    // has sent the cancels the halt queued. Let those reach the servers before they stop.
    agent.halt(&io.missions).await;
    let _ = tokio::time::timeout(Duration::from_secs(1), requests).await;
    servers.trigger();
    behaviors.join().await;
    send_drive(&session, keys, name, Twist2::default()).await;
    Ok(())
}

/// Refuses a robot name that is not a valid key chunk, or that an agent on the fleet runs.
async fn check_name(session: &Session, config: &AgentConfig) -> Result<(), AgentError> {
    if !schemas::keys::valid_name(&config.name) {
        return Err(AgentError::BadName(
            config
                .name
                .chars()
                .take(schemas::keys::MAX_NAME_BYTES)
                .collect(),
        ));
    }
    if name_taken(session, &config.keys, &config.name).await? {
        tracing::error!(robot = %config.name, "another agent has this robot's name; not starting");
        return Err(AgentError::Duplicate(config.name.clone()));
    }
    Ok(())
}

/// The robot's world copy, perception and behavior servers, each on a task of its own, and
/// what of theirs the agent reads.
struct Behaviors {
    tasks: tokio::task::JoinSet<Result<(), WireError>>,
    /// The path navigation follows, for the robot's state.
    path: SharedPath,
    world: SharedWorld,
}

/// Starts the world copy, perception, navigation, manipulation (on a platform with an arm)
/// and description, each stopped by `servers`.
async fn start_behaviors(
    session: &Session,
    config: &AgentConfig,
    counters: &Arc<Counters>,
    servers: &Shutdown,
) -> Result<Behaviors, WireError> {
    let (keys, name) = (&config.keys, &config.name);
    let limits = config.platform.limits();
    let path: SharedPath = Arc::new(Mutex::new(Vec::new()));
    let localiser: SharedLocaliser = Arc::new(Mutex::new(Localiser::new()));
    let payload: SharedPayload = Arc::default();
    let mut tasks = tokio::task::JoinSet::new();
    // One copy of the world model for the whole robot, kept by a task of its own: nothing
    // that drives the robot waits for a snapshot over the uplink.
    let (world, keeper) =
        SharedWorld::declare(session, keys, counters.clone(), servers.clone()).await?;
    tasks.spawn(async move {
        keeper.run().await;
        Ok(())
    });
    tasks.spawn(perception::run(
        session.clone(),
        keys.clone(),
        name.clone(),
        localiser.clone(),
        world.clone(),
        counters.clone(),
        servers.clone(),
    ));
    tasks.spawn(navigation::run(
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
        .any(|c| config.platform.capabilities().contains(c));
    if has_arm {
        tasks.spawn(manipulation::run(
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
    tasks.spawn(description::run(
        session.clone(),
        keys.clone(),
        name.clone(),
        counters.clone(),
        servers.clone(),
    ));
    Ok(Behaviors { tasks, path, world })
}

impl Behaviors {
    /// Waits for every task to stop, logging those that stopped with an error.
    async fn join(mut self) {
        while let Some(done) = self.tasks.join_next().await {
            if let Ok(Err(e)) = done {
                tracing::warn!("a behavior server stopped with an error: {e}");
            }
        }
    }
}

/// What the agent hears and says on the fleet besides its requests to the behaviors.
struct Endpoints {
    /// Mission events out, cached for a hub that missed some.
    missions: AdvancedPublisher<'static>,
    commands: Queryable<FifoChannelHandler<Query>>,
    odometry: Subscriber<FifoChannelHandler<Sample>>,
    /// The behavior servers' results and feedback, from this process only.
    results: Subscriber<FifoChannelHandler<Sample>>,
    feedback: Subscriber<FifoChannelHandler<Sample>>,
}

impl Endpoints {
    async fn declare(session: &Session, keys: &Keys, name: &str) -> Result<Self, WireError> {
        let missions = declare_mission_publisher(session, keys, name).await?;
        let cmd_key = keys.robot_cmd(name);
        let commands = session
            .declare_queryable(&cmd_key)
            .await
            .map_err(wire::zenoh_err(&cmd_key))?;
        let odometry = wire::subscribe(session, &keys.robot_pose(name)).await?;
        let results = wire::subscribe_local(session, &keys.behavior_result_all(name)).await?;
        let feedback = wire::subscribe_local(session, &keys.behavior_feedback_all(name)).await?;
        Ok(Self {
            missions,
            commands,
            odometry,
            results,
            feedback,
        })
    }
}

/// The running agent: its blackboard and executor, and what its handlers share.
struct Agent {
    session: Session,
    keys: Keys,
    name: String,
    platform: Platform,
    tick: Duration,
    state_every: Duration,
    counters: Arc<Counters>,
    domain: AgentDomain,
    board: Board,
    executor: Executor,
    world: SharedWorld,
    path: SharedPath,
    /// To the request sender ([`send_requests`]).
    requests: mpsc::UnboundedSender<Request>,
    /// The base's measured velocity, for the robot's state.
    twist: Twist2,
    seen: SeenCommands,
    published_tree: Option<TreeNode>,
}

impl Agent {
    /// Handles commands, odometry, the behaviors' answers and the ticks until `shutdown`
    /// fires or an input closes.
    async fn serve(
        &mut self,
        io: &Endpoints,
        mut acks: mpsc::UnboundedReceiver<(Uuid, Result<GoalAck, GoalCallError>)>,
        shutdown: &Shutdown,
    ) {
        let mut tick = tokio::time::interval(self.tick);
        let mut state_tick = tokio::time::interval(self.state_every);
        loop {
            tokio::select! {
                _ = shutdown.wait() => break,
                query = io.commands.recv_async() => {
                    let Ok(query) = query else { break };
                    self.on_command(&query, &io.missions).await;
                }
                sample = io.odometry.recv_async() => {
                    let Ok(sample) = sample else { break };
                    self.on_odometry(&sample);
                }
                sample = io.results.recv_async() => {
                    let Ok(sample) = sample else { break };
                    self.on_result(&sample);
                }
                sample = io.feedback.recv_async() => {
                    let Ok(sample) = sample else { break };
                    self.on_feedback(&sample);
                }
                ack = acks.recv() => {
                    let Some((id, answer)) = ack else { break };
                    self.on_ack(id, answer);
                }
                _ = tick.tick() => self.on_tick(&io.missions).await,
                _ = state_tick.tick() => self.publish_state().await,
            }
        }
    }

    /// Runs a command (a retried one only once) and answers it.
    async fn on_command(&mut self, query: &Query, missions: &AdvancedPublisher<'_>) {
        let Some(cmd) = wire::decode_query::<RobotCommand>(query, &self.counters).await else {
            return;
        };
        let (outcome, events) = if !self.seen.insert(cmd.command_id) {
            (AckOutcome::Duplicate, vec![])
        } else {
            self.board.now = Instant::now();
            self.board.world = self.world.current();
            let stop = matches!(cmd.body, CommandBody::Stop);
            let result =
                self.executor
                    .command(&mut self.board, &self.domain, cmd.command_id, cmd.body);
            self.flush();
            if stop {
                // Halted now, not at the next tick: the base stops even if the
                // navigation server is slow to take the cancel.
                send_drive(&self.session, &self.keys, &self.name, Twist2::default()).await;
            }
            tracing::info!(robot = %self.name, command = %cmd.command_id, utterance = %cmd.utterance, outcome = ?result.0, "command");
            result
        };
        let ack = CommandAck {
            command_id: cmd.command_id,
            outcome,
        };
        if let Err(e) = wire::reply(query, &ack).await {
            tracing::warn!("command ack: {e}");
        }
        emit(missions, events).await;
        self.publish_tree().await;
    }

    fn on_odometry(&mut self, sample: &Sample) {
        if let Some(odom) = wire::decode_sample::<Odometry>(sample, &self.counters) {
            self.board.pose = Some(odom.pose);
            self.board.speed = odom.twist.v.abs();
            self.board.battery = odom.battery;
            self.twist = odom.twist;
        }
    }

    fn on_result(&mut self, sample: &Sample) {
        if let Some(r) = wire::decode_sample::<ActionResult>(sample, &self.counters)
            && let Some(state) = self.board.goals.get_mut(&r.goal_id)
        {
            *state = GoalState::Done {
                outcome: r.outcome,
                text: r.text,
            };
        }
    }

    /// Feedback implies the server took the goal, whether or not its ack came first.
    fn on_feedback(&mut self, sample: &Sample) {
        if let Some(f) = wire::decode_sample::<ActionFeedback>(sample, &self.counters)
            && let Some(state) = self.board.goals.get_mut(&f.goal_id)
            && matches!(state, GoalState::Sent { .. } | GoalState::Accepted)
        {
            *state = GoalState::Accepted;
        }
    }

    fn on_ack(&mut self, id: Uuid, answer: Result<GoalAck, GoalCallError>) {
        if let Some(state) = self.board.goals.get_mut(&id)
            && matches!(state, GoalState::Sent { .. })
        {
            *state = match answer {
                Ok(GoalAck { rejected: None, .. }) => GoalState::Accepted,
                Ok(GoalAck {
                    rejected: Some(why),
                    ..
                }) => GoalState::Rejected(why),
                Err(e) => GoalState::Rejected(e.to_string()),
            };
        }
    }

    /// Ticks the running mission against the newest world copy.
    async fn on_tick(&mut self, missions: &AdvancedPublisher<'_>) {
        if !self.executor.is_running() {
            return;
        }
        self.board.world = self.world.current();
        self.board.begin_tick(Instant::now());
        let events = self.executor.tick(&mut self.board, &self.domain);
        self.flush();
        emit(missions, events).await;
        self.publish_tree().await;
    }

    // `&mut`, not `&`: a shared borrow held across the put would need the agent to be
    // `Sync`, which its tree's boxed behaviors are not.
    async fn publish_state(&mut self) {
        let state = RobotState {
            robot: self.name.clone(),
            platform: self.platform,
            capabilities: self.platform.capabilities().to_vec(),
            pose: self.board.pose.unwrap_or_default(),
            twist: self.twist,
            battery: self.board.battery,
            mission: self.executor.last,
            path: self.path.lock().map(|p| p.clone()).unwrap_or_default(),
            unix_ms: fleet_net::unix_ms(),
            world_revision: self.world.current().revision(),
        };
        if let Err(e) = wire::put(&self.session, &self.keys.robot_state(&self.name), &state).await {
            tracing::debug!("state: {e}");
        }
    }

    /// Hands the blackboard's requests to the sender, in the order the tree made them.
    fn flush(&mut self) {
        for r in self.board.outbox.drain(..) {
            if self.requests.send(r).is_err() {
                tracing::error!("the request sender stopped");
            }
        }
    }

    /// Halts the mission and says so; the requests its halt made are the last the sender
    /// gets, as dropping the agent closes its channel.
    async fn halt(mut self, missions: &AdvancedPublisher<'_>) {
        let events = self
            .executor
            .halt(&mut self.board, "The robot agent is shutting down.");
        self.flush();
        emit(missions, events).await;
    }

    /// Publishes the mission's tree when a node's status changed, and once more when it ends.
    async fn publish_tree(&mut self) {
        let mut views: Vec<MissionTree> = self.executor.take_ended().into_iter().collect();
        if let Some(view) = self.executor.view(&self.board)
            && self.published_tree.as_ref() != Some(&view.tree)
        {
            views.push(view);
        }
        for mut view in views {
            view.unix_ms = fleet_net::unix_ms();
            self.published_tree = Some(view.tree.clone());
            match schemas::codec::encode_json(&view) {
                Ok(bytes) => {
                    let key = self.keys.robot_tree(&self.name);
                    if let Err(e) = self
                        .session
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
