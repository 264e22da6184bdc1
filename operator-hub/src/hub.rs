//! The hub service: routes operators' utterances through grounding to robots, keeps each
//! operator's dialogue context, tracks the fleet, and relays robots' replies to operators,
//! with corrections of declared facts that robots measured otherwise.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::common::{HealthQuery, ServiceHealth};
use schemas::grounding::{
    DeclaredFact, DialogueContext, FactSubject, GroundReply, GroundRequest, Grounding,
    RobotContext, Sequencing,
};
use schemas::keys::Keys;
use schemas::mission::{
    AckOutcome, Action, CommandAck, CommandBody, Mission, MissionEvent, MissionStatus,
    RobotCommand, RobotState,
};
use schemas::operator::{OperatorEvent, Roster, RosterEntry, RosterQuery, SayReply, Utterance};
use schemas::world::{
    EditReply, Evidence, Inconsistency, Observation, Source, WorldEdit, WorldQuery, WorldSnapshot,
};
use uuid::Uuid;
use zenoh::Session;
use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig, RecoveryConfig};

use crate::corrections::{Contradiction, Corrections, Telling};
use crate::{json, text_api};
use zenoh::sample::SampleKind;

#[derive(Debug, Clone)]
pub struct HubConfig {
    pub keys: Keys,
    /// How long grounding may take.
    pub grounding_timeout: Duration,
    /// How long a robot may take to acknowledge one attempt of a command.
    pub command_timeout: Duration,
    /// Attempts per command (same command id, so the robot runs it once).
    pub command_attempts: u32,
}

impl HubConfig {
    pub fn new(keys: Keys) -> Self {
        Self {
            keys,
            grounding_timeout: Duration::from_secs(5),
            command_timeout: Duration::from_secs(2),
            command_attempts: 3,
        }
    }
}

/// What the hub knows of one robot.
#[derive(Debug, Clone, Default)]
struct RobotInfo {
    state: Option<RobotState>,
    heard_at: Option<Instant>,
}

#[derive(Default)]
struct HubState {
    /// Robots whose liveliness token is present.
    alive: BTreeMap<String, RobotInfo>,
    /// Dialogue context per operator.
    dialogues: HashMap<String, Dialogue>,
    /// Which operator a command belongs to, for relaying its events.
    commands: HashMap<Uuid, String>,
    /// The objects a command pushes, checked for corrections before its final event.
    pushes: HashMap<Uuid, Vec<Uuid>>,
    /// Which mission events were relayed, so a recovered one is not relayed twice.
    delivered: Delivered,
    /// Which robot runs each unfinished command.
    robot_of: HashMap<Uuid, String>,
    /// When each robot that left was last seen: on its return, its uptime tells a cut link
    /// (it kept its missions) from a restart (it lost them).
    left_at: HashMap<String, Instant>,
    /// The last state of each robot that left: an operator may still tell the hub about the
    /// world as that robot last saw it ("husky, the case is heavy"), though not command it.
    departed: BTreeMap<String, RobotState>,
    /// Utterances of each operator still being answered.
    in_flight: HashMap<String, usize>,
}

/// Utterances one operator may have waiting for an answer at once; more are refused at once
/// (a Stop never is: it waits on nothing), so no operator can queue work that holds up others.
pub const MAX_IN_FLIGHT_PER_OPERATOR: usize = 4;

/// What a console's Stop sends, and what an operator types to stop a robot at once. Said
/// alone (after the robot's name), it goes straight to the robot, without grounding.
const STOP_WORDS: &[&str] = &[
    "stop",
    "halt",
    "freeze",
    "abort",
    "stop now",
    "stop stop",
    "stop right now",
    "stop immediately",
    "e-stop",
    "estop",
    "emergency stop",
];

/// Whether `text` is only a word to stop ("Stop!", "halt", "STOP NOW").
pub fn is_plain_stop(text: &str) -> bool {
    let words: Vec<String> = text
        .split(|c: char| !(c.is_alphanumeric() || c == '-'))
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .filter(|w| w != "please")
        .collect();
    !words.is_empty() && STOP_WORDS.contains(&words.join(" ").as_str())
}

/// An operator's place among the utterances being answered; given back when dropped.
struct InFlight {
    state: Shared,
    operator: String,
}

impl InFlight {
    fn take(state: &Shared, operator: &str) -> Option<InFlight> {
        let mut s = lock(state);
        let n = s.in_flight.entry(operator.to_string()).or_default();
        if *n >= MAX_IN_FLIGHT_PER_OPERATOR {
            return None;
        }
        *n += 1;
        Some(InFlight {
            state: state.clone(),
            operator: operator.to_string(),
        })
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        let mut s = lock(&self.state);
        if let Some(n) = s.in_flight.get_mut(&self.operator) {
            *n = n.saturating_sub(1);
            if *n == 0 {
                s.in_flight.remove(&self.operator);
            }
        }
    }
}

impl HubState {
    /// Forgets a command that ended.
    fn finish(&mut self, command: Uuid) {
        self.commands.remove(&command);
        self.pushes.remove(&command);
        self.robot_of.remove(&command);
    }

    /// The unfinished commands of a robot that restarted, with their operators; they are
    /// forgotten.
    fn lost_missions(&mut self, restarted: &str) -> Vec<(Uuid, String)> {
        let lost: Vec<Uuid> = self
            .robot_of
            .iter()
            .filter(|(_, robot)| robot.as_str() == restarted)
            .map(|(id, _)| *id)
            .collect();
        lost.into_iter()
            .filter_map(|id| {
                let operator = self.commands.get(&id).cloned();
                self.finish(id);
                Some((id, operator?))
            })
            .collect()
    }
}

/// The mission events seen, by command: each command's events are numbered from 0.
#[derive(Default)]
struct Delivered {
    seen: HashMap<Uuid, std::collections::BTreeSet<u32>>,
}

/// Commands whose events are remembered; the oldest are forgotten beyond this.
const COMMANDS_REMEMBERED: usize = 4096;

impl Delivered {
    /// Whether `event` is new (and remembers it).
    fn first_time(&mut self, event: &MissionEvent) -> bool {
        if self.seen.len() >= COMMANDS_REMEMBERED && !self.seen.contains_key(&event.command_id) {
            // Rare: a long-running hub; forgetting all is safe, the robots' caches are bounded.
            self.seen.clear();
        }
        self.seen
            .entry(event.command_id)
            .or_default()
            .insert(event.seq)
    }
}

#[derive(Default, Clone)]
struct Dialogue {
    context: DialogueContext,
    /// Robot the pending question is about.
    robot: Option<String>,
}

type Shared = Arc<Mutex<HubState>>;

fn lock(state: &Shared) -> std::sync::MutexGuard<'_, HubState> {
    // The state holds plain maps; a panic elsewhere cannot leave them half-updated.
    state.lock().unwrap_or_else(|p| p.into_inner())
}

/// Runs the hub until `shutdown` fires.
pub async fn run(session: Session, config: HubConfig, shutdown: Shutdown) -> Result<(), WireError> {
    let keys = config.keys.clone();
    let state: Shared = Arc::default();
    let counters = Arc::new(Counters::default());

    let _presence =
        fleet_net::presence::declare(&session, &keys, "hub", "hub", counters.clone()).await?;
    let robots_key = keys.alive_robots();
    let liveliness = session
        .liveliness()
        .declare_subscriber(&robots_key)
        .history(true)
        .await
        .map_err(wire::zenoh_err(&robots_key))?;
    let state_key = keys.robot_state_all();
    let states = session
        .declare_subscriber(&state_key)
        .await
        .map_err(wire::zenoh_err(&state_key))?;
    // Robots cache their mission events; the hub recovers the ones a cut link or its own
    // restart made it miss (heartbeats show the gap), and drops the ones it already has.
    let mission_key = keys.robot_mission_all();
    let missions = session
        .declare_subscriber(&mission_key)
        .history(HistoryConfig::default().detect_late_publishers())
        .recovery(RecoveryConfig::default().heartbeat())
        .subscriber_detection()
        .await
        .map_err(wire::zenoh_err(&mission_key))?;
    let inconsistency_key = keys.world_inconsistencies();
    let inconsistencies = wire::subscribe(&session, &inconsistency_key).await?;
    let corrections = Arc::new(Corrections::default());
    let say_key = keys.hub_say_all();
    let says = session
        .declare_queryable(&say_key)
        .await
        .map_err(wire::zenoh_err(&say_key))?;
    let text_key = keys.operator_say_text_all();
    let text_says = session
        .declare_queryable(&text_key)
        .await
        .map_err(wire::zenoh_err(&text_key))?;
    let robots_json_key = keys.hub_robots_json();
    let robots_json = session
        .declare_queryable(&robots_json_key)
        .await
        .map_err(wire::zenoh_err(&robots_json_key))?;
    let roster_key = keys.hub_roster();
    let rosters = session
        .declare_queryable(&roster_key)
        .await
        .map_err(wire::zenoh_err(&roster_key))?;
    tracing::info!(fleet = %keys.fleet(), "hub serving");

    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            sample = liveliness.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(robot) = keys.robot_from_alive(sample.key_expr().as_str()).map(str::to_string) else { continue };
                let mut s = lock(&state);
                match sample.kind() {
                    SampleKind::Put => {
                        tracing::info!(%robot, "robot joined the fleet");
                        s.alive.entry(robot.clone()).or_default();
                        s.departed.remove(&robot);
                        if let Some(left) = s.left_at.remove(&robot) {
                            let (session, keys, state) = (session.clone(), keys.clone(), state.clone());
                            tokio::spawn(async move { check_restart(&session, &keys, &state, robot, left).await });
                        }
                    }
                    SampleKind::Delete => {
                        tracing::info!(%robot, "robot left the fleet");
                        if let Some(last) = s.alive.remove(&robot).and_then(|info| info.state) {
                            s.departed.insert(robot.clone(), last);
                        }
                        // Whoever waits on its missions hears of it now, not at their timeout.
                        let waiting: Vec<(Uuid, String)> = s
                            .robot_of
                            .iter()
                            .filter(|(_, r)| **r == robot)
                            .filter_map(|(id, _)| Some((*id, s.commands.get(id)?.clone())))
                            .collect();
                        s.left_at.insert(robot.clone(), Instant::now());
                        let (session, keys) = (session.clone(), keys.clone());
                        tokio::spawn(async move {
                            for (command_id, operator) in waiting {
                                let event = OperatorEvent {
                                    command_id,
                                    robot: robot.clone(),
                                    status: MissionStatus::Running,
                                    text: format!("{robot} is out of contact (it left the fleet); I will pass on what it reports if it comes back."),
                                };
                                relay(&session, &keys, &operator, &event).await;
                            }
                        });
                    }
                }
            }
            sample = states.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(robot_state) = wire::decode_sample::<RobotState>(&sample, &counters) {
                    // Who a state is of comes from the key it arrived on (which the router's
                    // ACL ties to the robot's login), never from the payload.
                    if keys.robot_from_key(sample.key_expr().as_str()) != Some(robot_state.robot.as_str()) {
                        counters.add("forged_states", 1);
                        tracing::warn!(key = %sample.key_expr(), "a robot state that names another robot is ignored");
                        continue;
                    }
                    text_api::publish(&session, &keys.robot_state_json(&robot_state.robot), &json::robot_state(&robot_state)).await;
                    let mut s = lock(&state);
                    // A state published just before a robot was declared lost must not revive it.
                    if let Some(info) = s.alive.get_mut(&robot_state.robot) {
                        info.state = Some(robot_state);
                        info.heard_at = Some(Instant::now());
                    }
                }
            }
            sample = missions.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(event) = wire::decode_sample::<MissionEvent>(&sample, &counters) else { continue };
                let from = keys.robot_from_key(sample.key_expr().as_str());
                let (operator, pushed, robot_context) = {
                    let mut s = lock(&state);
                    // Only the robot a command went to speaks for it, on its own key; a forged
                    // event neither reaches the operator nor takes the real one's number.
                    let sent_to = s.robot_of.get(&event.command_id);
                    if from != Some(event.robot.as_str()) || sent_to.is_some_and(|r| *r != event.robot) {
                        counters.add("forged_events", 1);
                        tracing::warn!(key = %sample.key_expr(), "a mission event not from the robot the command went to is ignored");
                        continue;
                    }
                    if !s.delivered.first_time(&event) {
                        counters.add("duplicate_events", 1);
                        continue;
                    }
                    let op = s.commands.get(&event.command_id).cloned();
                    let pushed = if event.status.is_final() {
                        let pushed = s.pushes.get(&event.command_id).cloned().unwrap_or_default();
                        s.finish(event.command_id);
                        pushed
                    } else {
                        Vec::new()
                    };
                    (op, pushed, robot_context(&s, &event.robot))
                };
                let Some(operator) = operator else { continue };
                let relayed = OperatorEvent { command_id: event.command_id, robot: event.robot, status: event.status, text: event.text };
                if pushed.is_empty() {
                    relay(&session, &keys, &operator, &relayed).await;
                } else {
                    // What the pushes measured is in the world model before the robot
                    // reports; any correction goes first.
                    let (session, keys, corrections, timeout) = (session.clone(), keys.clone(), corrections.clone(), config.grounding_timeout);
                    tokio::spawn(async move {
                        let mut found = Vec::new();
                        for object in pushed {
                            if let Ok(snapshot) = wire::get::<_, WorldSnapshot>(&session, &keys.world_query(), &WorldQuery::ById(object), timeout).await {
                                found.extend(snapshot.objects.iter().flat_map(Contradiction::in_object));
                            }
                        }
                        let how = Telling { session: &session, keys: &keys, timeout, robot: robot_context, also: Some(operator.clone()), command_id: relayed.command_id };
                        corrections.tell(&how, found).await;
                        relay(&session, &keys, &operator, &relayed).await;
                    });
                }
            }
            sample = inconsistencies.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(found) = wire::decode_sample::<Inconsistency>(&sample, &counters) else { continue };
                let found = Contradiction::from_inconsistency(&found);
                // A push command that measured it: its operator hears it in that exchange.
                let (robot_context, command) = {
                    let s = lock(&state);
                    let command = s.pushes.iter().find(|(_, objects)| objects.contains(&found.object)).and_then(|(id, _)| Some((*id, s.commands.get(id)?.clone())));
                    (found.robot.as_ref().and_then(|r| robot_context(&s, r)), command)
                };
                let (command_id, also) = command.map_or((Uuid::nil(), None), |(id, op)| (id, Some(op)));
                let (session, keys, corrections, timeout) = (session.clone(), keys.clone(), corrections.clone(), config.grounding_timeout);
                tokio::spawn(async move {
                    let how = Telling { session: &session, keys: &keys, timeout, robot: robot_context, also, command_id };
                    corrections.tell(&how, vec![found]).await;
                });
            }
            query = text_says.recv_async() => {
                let Ok(query) = query else { break };
                match text_api::utterance(&keys, &query) {
                    Ok(utterance) => {
                        let (session, config, state) = (session.clone(), config.clone(), state.clone());
                        tokio::spawn(async move {
                            let reply = answer(&session, &config, &state, utterance).await;
                            text_api::reply(&query, &json::say_reply(&reply)).await;
                        });
                    }
                    Err(e) => {
                        counters.add("malformed_text", 1);
                        tracing::warn!("text utterance refused: {e}");
                        text_api::reply_err(&query, &e).await;
                    }
                }
            }
            query = robots_json.recv_async() => {
                let Ok(query) = query else { break };
                let roster = roster(&lock(&state));
                text_api::reply(&query, &json::roster(&roster)).await;
            }
            query = rosters.recv_async() => {
                let Ok(query) = query else { break };
                if wire::decode_query::<RosterQuery>(&query, &counters).await.is_some() {
                    let roster = roster(&lock(&state));
                    if let Err(e) = wire::reply(&query, &roster).await {
                        tracing::warn!("roster reply: {e}");
                    }
                }
            }
            query = says.recv_async() => {
                let Ok(query) = query else { break };
                let Some(utterance) = wire::decode_query::<Utterance>(&query, &counters).await else { continue };
                let refusal = match utterance.check() {
                    Err(e) => Some(("refused_utterances", e.to_string())),
                    Ok(()) => speaks_for_its_key(&keys, query.key_expr().as_str(), &utterance)
                        .err()
                        .map(|e| ("forged_utterances", e.to_string())),
                };
                if let Some((counter, text)) = refusal {
                    counters.add(counter, 1);
                    tracing::warn!("utterance refused: {text}");
                    if let Err(e) = wire::reply(&query, &SayReply::Refused { text }).await {
                        tracing::warn!("say reply: {e}");
                    }
                    continue;
                }
                // Grounding and command delivery take round trips: answer each utterance in
                // its own task so one slow robot does not hold up other operators.
                let (session, config, state) = (session.clone(), config.clone(), state.clone());
                tokio::spawn(async move {
                    let reply = answer(&session, &config, &state, utterance).await;
                    if let Err(e) = wire::reply(&query, &reply).await {
                        tracing::warn!("say reply: {e}");
                    }
                });
            }
        }
    }
    Ok(())
}

/// Why a `hub/say` query is not taken as its payload's operator's.
#[derive(Debug, thiserror::Error)]
enum SpeakerError {
    #[error("the key {0:?} names no operator")]
    NoOperator(String),
    #[error(
        "this utterance says it is {claimed:?}'s but came on {key_operator:?}'s key; nothing was sent"
    )]
    NotTheKeys {
        claimed: String,
        key_operator: String,
    },
}

/// Who speaks is who the key says (the router's ACL ties `hub/say/<operator>` to that
/// operator's login), and the payload must agree; a wildcard names nobody.
fn speaks_for_its_key(keys: &Keys, key: &str, utterance: &Utterance) -> Result<(), SpeakerError> {
    let key_operator = keys
        .operator_from_say_key(key)
        .ok_or_else(|| SpeakerError::NoOperator(key.chars().take(120).collect()))?;
    if key_operator != utterance.operator {
        return Err(SpeakerError::NotTheKeys {
            claimed: utterance
                .operator
                .chars()
                .take(schemas::keys::MAX_NAME_BYTES)
                .collect(),
            key_operator: key_operator.to_string(),
        });
    }
    Ok(())
}

/// A robot that left and came back: if it has been up for less time than it was gone, it
/// restarted, and its unfinished missions are lost; their operators are told they failed.
async fn check_restart(
    session: &Session,
    keys: &Keys,
    state: &Shared,
    robot: String,
    left: Instant,
) {
    // A robot just back may take a moment to answer (its session is still joining).
    let mut health = None;
    for attempt in 1..=5 {
        match wire::get::<_, ServiceHealth>(
            session,
            &keys.health("robot", &robot),
            &HealthQuery,
            Duration::from_secs(2),
        )
        .await
        {
            Ok(h) => {
                // Up for less time than it has been gone: it started after it left.
                health = Some((h, left.elapsed()));
                break;
            }
            Err(e) => {
                tracing::debug!(%robot, attempt, "no health yet from a robot that came back: {e}")
            }
        }
    }
    let restarted = match &health {
        Some((h, gone)) => Duration::from_millis(h.uptime_ms) < *gone,
        None => {
            // No health in time (a loaded host): its first state tells instead. A robot
            // that kept its mission reports it; one that restarted reports none of them.
            tracing::warn!(%robot, "no health from a robot that came back; asking its state");
            first_state_lacks_its_mission(state, &robot, Instant::now()).await
        }
    };
    if !restarted {
        return;
    }
    tracing::info!(%robot, "the robot restarted while it was gone");
    let lost = lock(state).lost_missions(&robot);
    for (command_id, operator) in lost {
        tracing::warn!(%robot, %command_id, "a restarted robot lost its mission");
        let text = format!("{robot} restarted and lost this mission; it did not finish.");
        let event = OperatorEvent {
            command_id,
            robot: robot.clone(),
            status: MissionStatus::Failed,
            text,
        };
        relay(session, keys, &operator, &event).await;
    }
}

/// Whether the first state `robot` publishes after `since` names none of its unfinished
/// missions (false if it has none, or says nothing within 10 s).
async fn first_state_lacks_its_mission(state: &Shared, robot: &str, since: Instant) -> bool {
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        {
            let s = lock(state);
            let fresh = s
                .alive
                .get(robot)
                .filter(|i| i.heard_at.is_some_and(|t| t > since))
                .and_then(|i| i.state.as_ref());
            if let Some(st) = fresh {
                let running = st.mission.map(|(id, _)| id);
                let pending: Vec<Uuid> = s
                    .robot_of
                    .iter()
                    .filter(|(_, r)| r.as_str() == robot)
                    .map(|(id, _)| *id)
                    .collect();
                return !pending.is_empty() && pending.iter().all(|id| Some(*id) != running);
            }
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    false
}

/// Tells `operator` what a robot said, on the Rust and the JSON interface.
pub(crate) async fn relay(session: &Session, keys: &Keys, operator: &str, event: &OperatorEvent) {
    if let Err(e) = wire::put(session, &keys.operator_events(operator), event).await {
        tracing::error!("reply to {operator} lost: {e}");
    }
    text_api::publish(
        session,
        &keys.operator_replies(operator),
        &json::event(event),
    )
    .await;
}

/// A robot's viewpoint as its last state gave it.
fn robot_context(s: &HubState, robot: &str) -> Option<RobotContext> {
    let state = s.alive.get(robot)?.state.as_ref()?;
    Some(context_of(robot, state))
}

/// Where `robot` stands and what it can do, for grounding what is said to it.
fn context_of(robot: &str, state: &RobotState) -> RobotContext {
    RobotContext {
        name: robot.to_string(),
        pose: state.pose,
        capabilities: state.capabilities.clone(),
    }
}

fn roster(s: &HubState) -> Roster {
    Roster {
        robots: s
            .alive
            .iter()
            .map(|(name, info)| RosterEntry {
                robot: name.clone(),
                platform: info.state.as_ref().map(|st| st.platform),
                pose: info.state.as_ref().map(|st| st.pose),
                battery: info.state.as_ref().map(|st| st.battery),
                mission: info.state.as_ref().and_then(|st| st.mission),
                last_seen_ms: info.heard_at.map(|t| t.elapsed().as_millis() as u64),
                world_revision: info.state.as_ref().and_then(|st| st.world_revision),
            })
            .collect(),
    }
}

/// Splits a leading robot name off the text: "husky, go to the cone" → ("husky", "go to the cone").
pub fn split_addressee<'t>(text: &'t str, robots: &[String]) -> Option<(String, &'t str)> {
    let trimmed = text.trim_start();
    let end = trimmed
        .find(|c: char| c.is_whitespace() || c == ',' || c == ':')
        .unwrap_or(trimmed.len());
    let first = &trimmed[..end];
    let robot = robots.iter().find(|r| r.eq_ignore_ascii_case(first))?;
    let rest = trimmed[end..].trim_start_matches([',', ':']).trim_start();
    Some((robot.clone(), rest))
}

/// Answers an utterance, and tells everyone watching the fleet what was said and answered
/// (`operator/<id>/said`), so operators see each other's commands.
async fn answer(session: &Session, config: &HubConfig, state: &Shared, u: Utterance) -> SayReply {
    let (operator, robot, text) = (u.operator.clone(), u.robot.clone(), u.text.clone());
    let stop = is_plain_stop(&text)
        || split_addressee(
            &text,
            &lock(state).alive.keys().cloned().collect::<Vec<_>>(),
        )
        .is_some_and(|(_, rest)| is_plain_stop(rest));
    let place = if stop {
        None
    } else {
        match InFlight::take(state, &operator) {
            Some(place) => Some(place),
            None => {
                return SayReply::Refused {
                    text: format!(
                        "You have {MAX_IN_FLIGHT_PER_OPERATOR} commands still being answered; wait for an answer before sending more."
                    ),
                };
            }
        }
    };
    let reply = handle_utterance(session, config, state, u).await;
    drop(place);
    text_api::publish(
        session,
        &config.keys.operator_said(&operator),
        &json::said(&operator, robot.as_deref(), &text, &reply),
    )
    .await;
    reply
}

async fn handle_utterance(
    session: &Session,
    config: &HubConfig,
    state: &Shared,
    u: Utterance,
) -> SayReply {
    let (robots, known, dialogue) = {
        let s = lock(state);
        (
            s.alive.keys().cloned().collect::<Vec<_>>(),
            s.alive
                .keys()
                .chain(s.departed.keys())
                .cloned()
                .collect::<Vec<_>>(),
            s.dialogues.get(&u.operator).cloned().unwrap_or_default(),
        )
    };
    // Who is addressed: the explicit robot, a name said first (also of a robot out of
    // contact), the robot a pending question is about, or the only robot there is.
    let (robot, text) = match (&u.robot, split_addressee(&u.text, &known)) {
        // Named twice ("husky, report" with husky chosen in a console): said once.
        (Some(r), _) => match split_addressee(&u.text, std::slice::from_ref(r)) {
            Some((_, rest)) if !rest.is_empty() => (r.clone(), rest.to_string()),
            _ => (r.clone(), u.text.trim().to_string()),
        },
        (None, Some((r, rest))) => (r, rest.to_string()),
        (None, None) => match (&dialogue.robot, robots.as_slice()) {
            (Some(r), _) if dialogue.context.pending.is_some() => {
                (r.clone(), u.text.trim().to_string())
            }
            (_, [only]) => (only.clone(), u.text.trim().to_string()),
            (_, []) => {
                return SayReply::Refused {
                    text: "No robot is connected to the fleet.".into(),
                };
            }
            (_, many) => {
                return SayReply::Refused {
                    text: format!(
                        "Which robot? Address one by name, e.g. \"{}, {}\" (robots: {}).",
                        many[0],
                        u.text.trim(),
                        many.join(", ")
                    ),
                };
            }
        },
    };
    let (robot_context, out_of_contact) = {
        let s = lock(state);
        let departed = s.departed.get(&robot).map(|st| {
            let heard = s.left_at.get(&robot).map_or(0, |t| t.elapsed().as_secs());
            (context_of(&robot, st), heard)
        });
        match (s.alive.get(&robot), departed) {
            (None, Some((context, heard))) => (Some(context), Some(heard)),
            (None, None) => {
                return SayReply::Refused {
                    text: format!(
                        "I don't know a robot named {robot:?} (robots: {}).",
                        if robots.is_empty() {
                            "none".into()
                        } else {
                            robots.join(", ")
                        }
                    ),
                };
            }
            (Some(info), _) => (info.state.as_ref().map(|st| context_of(&robot, st)), None),
        }
    };
    if is_plain_stop(&text) && out_of_contact.is_none() {
        return stop_now(session, config, state, &u.operator, &robot, &text).await;
    }
    let mut context = dialogue.context.clone();
    if dialogue.robot.as_deref() != Some(robot.as_str()) {
        context.pending = None;
    }
    let request = GroundRequest {
        speaker: u.operator.clone(),
        utterance: text.clone(),
        robot: robot_context,
        context,
    };
    let reply = match wire::get::<GroundRequest, GroundReply>(
        session,
        &config.keys.grounding(),
        &request,
        config.grounding_timeout,
    )
    .await
    {
        Ok(r) => r,
        Err(e) => {
            return SayReply::Refused {
                text: format!("Grounding is unavailable: {e}"),
            };
        }
    };
    let robot_at = request.robot.as_ref().map(|r| r.pose.position());
    let next = grounding_service::dialogue::advance(&request.context, &text, &reply, robot_at);
    let remember = |state: &Shared, next: DialogueContext| {
        let mut s = lock(state);
        let d = s.dialogues.entry(u.operator.clone()).or_default();
        d.context = next;
        d.robot = Some(robot.clone());
    };
    match reply.grounding {
        Grounding::Actions { .. } if out_of_contact.is_some() => SayReply::Refused {
            text: format!(
                "{robot} is out of contact (it left the fleet {} s ago); nothing was sent. Try again when it is back.",
                out_of_contact.unwrap_or_default()
            ),
        },
        Grounding::Actions {
            actions,
            sequencing,
            summary,
        } => {
            let mission = Mission {
                actions: actions.clone(),
            };
            let body = match (actions.as_slice(), sequencing) {
                ([Action::Stop], _) => CommandBody::Stop,
                (_, Sequencing::Append) => CommandBody::Append(mission),
                (_, Sequencing::New | Sequencing::Replace) => CommandBody::Execute(mission),
            };
            let command = RobotCommand {
                command_id: Uuid::new_v4(),
                operator: u.operator.clone(),
                utterance: text.clone(),
                body,
            };
            let pushed: Vec<Uuid> = actions
                .iter()
                .filter_map(|a| match a {
                    Action::Push { goal } => Some(goal.object),
                    _ => None,
                })
                .collect();
            {
                let mut s = lock(state);
                s.commands.insert(command.command_id, u.operator.clone());
                s.robot_of.insert(command.command_id, robot.clone());
                if !pushed.is_empty() {
                    s.pushes.insert(command.command_id, pushed);
                }
            }
            let replaced = if matches!(command.body, CommandBody::Append(_)) {
                Vec::new()
            } else {
                others_on(state, &robot, &u.operator, command.command_id)
            };
            match deliver(session, config, &robot, &command).await {
                Ok(()) => {
                    remember(state, next);
                    let said = format!(
                        "{} gave {robot} a new command (\"{text}\"); yours ends here.",
                        u.operator
                    );
                    tell_replaced(session, &config.keys, &robot, replaced, &said).await;
                    SayReply::Dispatched {
                        command_id: command.command_id,
                        robot,
                        actions,
                        summary,
                    }
                }
                Err(text) => {
                    lock(state).finish(command.command_id);
                    SayReply::Refused { text }
                }
            }
        }
        Grounding::Ambiguous {
            question,
            candidates,
        } => {
            remember(state, next);
            SayReply::Question {
                robot,
                text: question,
                candidates,
            }
        }
        Grounding::Confirm { question, .. } => {
            remember(state, next);
            SayReply::Question {
                robot,
                text: question,
                candidates: vec![],
            }
        }
        Grounding::Negated { text, .. } | Grounding::Dismissed { text } => {
            remember(state, next);
            SayReply::Acknowledged { text }
        }
        Grounding::Answer { text } => {
            remember(state, next);
            SayReply::Answered { text }
        }
        Grounding::NoReferent { text } => {
            remember(state, next);
            SayReply::Refused { text }
        }
        Grounding::Facts { facts, summary } => {
            let mut said = vec![format!("Noted: {summary}.")];
            for fact in &facts {
                let recorded = match (&fact.subject, fact.property.as_str()) {
                    (FactSubject::Robot, "location") => {
                        let Some(at) = request.robot.as_ref().map(|r| r.pose) else {
                            return SayReply::Refused {
                                text: format!("I don't know where {robot} is yet."),
                            };
                        };
                        crate::places::name_place(
                            session,
                            &config.keys,
                            config.grounding_timeout,
                            &u.operator,
                            &robot,
                            at,
                            &fact.value,
                        )
                        .await
                        .map(|words| said.push(words))
                    }
                    _ => record_fact(session, config, &u.operator, fact).await,
                };
                if let Err(e) = recorded {
                    return SayReply::Refused {
                        text: format!("I could not record that: {e}"),
                    };
                }
            }
            SayReply::Noted {
                text: said.join(" "),
            }
        }
        Grounding::NotUnderstood {
            unknown_words,
            text,
        } => {
            remember(state, next);
            SayReply::NotUnderstood {
                unknown_words,
                text,
            }
        }
    }
}

/// "stop", straight to the robot: no grounding, no queue, nothing to wait on but the robot's
/// acknowledgement. A question the operator was asked is dropped with it.
async fn stop_now(
    session: &Session,
    config: &HubConfig,
    state: &Shared,
    operator: &str,
    robot: &str,
    text: &str,
) -> SayReply {
    let command = RobotCommand {
        command_id: Uuid::new_v4(),
        operator: operator.to_string(),
        utterance: text.to_string(),
        body: CommandBody::Stop,
    };
    {
        let mut s = lock(state);
        s.commands.insert(command.command_id, operator.to_string());
        s.robot_of.insert(command.command_id, robot.to_string());
        if let Some(d) = s.dialogues.get_mut(operator) {
            d.context.pending = None;
        }
    }
    let replaced = others_on(state, robot, operator, command.command_id);
    match deliver(session, config, robot, &command).await {
        Ok(()) => {
            let said = format!("{operator} stopped {robot}; your command ends here.");
            tell_replaced(session, &config.keys, robot, replaced, &said).await;
            SayReply::Dispatched {
                command_id: command.command_id,
                robot: robot.to_string(),
                actions: vec![Action::Stop],
                summary: "stop".into(),
            }
        }
        Err(text) => {
            lock(state).finish(command.command_id);
            SayReply::Refused { text }
        }
    }
}

/// The unfinished commands on `robot` of operators other than `operator` (a new command of
/// `operator`'s, `except`, is about to replace them), with their operators.
fn others_on(state: &Shared, robot: &str, operator: &str, except: Uuid) -> Vec<(Uuid, String)> {
    let s = lock(state);
    s.robot_of
        .iter()
        .filter(|(id, r)| r.as_str() == robot && **id != except)
        .filter_map(|(id, _)| Some((*id, s.commands.get(id)?.clone())))
        .filter(|(_, op)| op != operator)
        .collect()
}

/// Tells each operator whose command another operator's replaced who did it, at once (the
/// robot's own final word on their command follows).
async fn tell_replaced(
    session: &Session,
    keys: &Keys,
    robot: &str,
    replaced: Vec<(Uuid, String)>,
    said: &str,
) {
    for (command_id, operator) in replaced {
        let event = OperatorEvent {
            command_id,
            robot: robot.to_string(),
            status: MissionStatus::Running,
            text: said.to_string(),
        };
        relay(session, keys, &operator, &event).await;
    }
}

/// Takes a declared fact into the world model: a boolean property of an object is evidence
/// for its belief (the world model weighs it by its trust in operators); other facts about
/// the robot or the speaker are logged for the planners that use them.
async fn record_fact(
    session: &Session,
    config: &HubConfig,
    operator: &str,
    fact: &DeclaredFact,
) -> Result<(), WireError> {
    let FactSubject::Object(id) = fact.subject else {
        tracing::info!(%operator, ?fact, "declared");
        return Ok(());
    };
    let value = match fact.value.as_str() {
        "true" => true,
        "false" => false,
        // A named value ("your location is alpha") is not a boolean property.
        _ => {
            tracing::info!(%operator, ?fact, "declared");
            return Ok(());
        }
    };
    let _: EditReply = wire::get(
        session,
        &config.keys.world_edit(),
        &WorldEdit::Evidence(Evidence {
            object: id,
            property: fact.property.clone(),
            source: Source::Operator(operator.to_string()),
            observation: Observation::Declared(value),
            unix_ms: fleet_net::unix_ms(),
        }),
        config.grounding_timeout,
    )
    .await?;
    Ok(())
}

/// Sends a command, retrying with the same id until the robot acknowledges it.
async fn deliver(
    session: &Session,
    config: &HubConfig,
    robot: &str,
    command: &RobotCommand,
) -> Result<(), String> {
    let key = config.keys.robot_cmd(robot);
    let mut last_error = String::new();
    for attempt in 1..=config.command_attempts.max(1) {
        // Each attempt waits twice as long as the last, up to four times the first: a slow,
        // lossy field link gets time, a dead one is given up in seconds.
        let wait = config.command_timeout * (1u32 << (attempt - 1).min(2));
        match wire::get::<RobotCommand, CommandAck>(session, &key, command, wait).await {
            Ok(ack) => {
                return match ack.outcome {
                    AckOutcome::Accepted | AckOutcome::Duplicate => Ok(()),
                    AckOutcome::Rejected { reason } => Err(format!("{robot}: {reason}.")),
                };
            }
            Err(e) => {
                tracing::warn!(%robot, attempt, "command not acknowledged: {e}");
                last_error = e.to_string();
            }
        }
    }
    Err(format!(
        "{robot} did not acknowledge the command: {last_error}"
    ))
}

#[cfg(test)]
mod tests {
    use super::{is_plain_stop, split_addressee};

    #[test]
    fn only_a_word_to_stop_said_alone_skips_grounding() {
        for said in [
            "stop",
            "Stop!",
            "STOP NOW",
            "halt.",
            "please stop",
            "e-stop",
            "stop, stop",
        ] {
            assert!(is_plain_stop(said), "{said:?}");
        }
        // Anything more is a sentence, and grounding reads it ("don't stop" is no stop).
        for said in [
            "don't stop",
            "stop at the cone",
            "stop following me",
            "",
            "please",
        ] {
            assert!(!is_plain_stop(said), "{said:?}");
        }
    }

    #[test]
    fn a_leading_robot_name_addresses_the_robot() {
        let robots = vec!["husky".to_string(), "roman".to_string()];
        assert_eq!(
            split_addressee("husky, drive to the cone", &robots),
            Some(("husky".into(), "drive to the cone"))
        );
        assert_eq!(
            split_addressee("Roman: report", &robots),
            Some(("roman".into(), "report"))
        );
        assert_eq!(split_addressee("drive to the cone", &robots), None);
        assert_eq!(split_addressee("huskyx go", &robots), None);
    }
}
