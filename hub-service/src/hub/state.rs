//! What the hub remembers, behind one lock: the robots alive and departed, each operator's
//! dialogue, which command belongs to whom and runs where, and which mission events were
//! relayed. Every lock is held for map updates only, never across an await.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use schemas::grounding::{DialogueContext, RobotContext};
use schemas::mission::{MissionEvent, RobotState};
use schemas::operator::{Roster, RosterEntry};
use uuid::Uuid;

/// Utterances one operator may have waiting for an answer at once; more are refused at once
/// (a Stop never is: it waits on nothing), so no operator can queue work that holds up others.
pub const MAX_IN_FLIGHT_PER_OPERATOR: usize = 4;

/// Commands whose events are remembered; the oldest are forgotten beyond this.
const COMMANDS_REMEMBERED: usize = 4096;

/// What the hub knows of one robot.
#[derive(Debug, Clone, Default)]
pub(super) struct RobotInfo {
    pub state: Option<RobotState>,
    pub heard_at: Option<Instant>,
}

#[derive(Default)]
pub(super) struct HubState {
    /// Robots whose liveliness token is present.
    pub alive: BTreeMap<String, RobotInfo>,
    /// Dialogue context per operator.
    pub dialogues: HashMap<String, Dialogue>,
    /// Which operator a command belongs to, for relaying its events.
    pub commands: HashMap<Uuid, String>,
    /// The objects a command pushes, checked for corrections before its final event.
    pub pushes: HashMap<Uuid, Vec<Uuid>>,
    /// Which mission events were relayed, so a recovered one is not relayed twice.
    pub delivered: Delivered,
    /// Which robot runs each unfinished command.
    pub robot_of: HashMap<Uuid, String>,
    /// When each robot that left was last seen: on its return, its uptime tells a cut link
    /// (it kept its missions) from a restart (it lost them).
    pub left_at: HashMap<String, Instant>,
    /// The last state of each robot that left: an operator may still tell the hub about the
    /// world as that robot last saw it ("husky, the case is heavy"), though not command it.
    pub departed: BTreeMap<String, RobotState>,
    /// Utterances of each operator still being answered.
    in_flight: HashMap<String, usize>,
}

/// One operator's side of the conversation.
#[derive(Default, Clone)]
pub(super) struct Dialogue {
    pub context: DialogueContext,
    /// Robot the pending question is about.
    pub robot: Option<String>,
}

pub(super) type Shared = Arc<Mutex<HubState>>;

pub(super) fn lock(state: &Shared) -> MutexGuard<'_, HubState> {
    // The state holds plain maps; a panic elsewhere cannot leave them half-updated.
    state.lock().unwrap_or_else(|p| p.into_inner())
}

impl HubState {
    /// Remembers a command sent to `robot` for `operator`, and the objects it pushes.
    pub fn start(&mut self, command: Uuid, operator: &str, robot: &str, pushed: Vec<Uuid>) {
        self.commands.insert(command, operator.to_string());
        self.robot_of.insert(command, robot.to_string());
        if !pushed.is_empty() {
            self.pushes.insert(command, pushed);
        }
    }

    /// Forgets a command that ended.
    pub fn finish(&mut self, command: Uuid) {
        self.commands.remove(&command);
        self.pushes.remove(&command);
        self.robot_of.remove(&command);
    }

    /// The unfinished commands on `robot`, with their operators.
    pub fn unfinished_on(&self, robot: &str) -> Vec<(Uuid, String)> {
        self.robot_of
            .iter()
            .filter(|(_, r)| r.as_str() == robot)
            .filter_map(|(id, _)| Some((*id, self.commands.get(id)?.clone())))
            .collect()
    }

    /// The unfinished commands on `robot` of operators other than `operator` (a new command
    /// of `operator`'s, `except`, is about to replace them), with their operators.
    pub fn others_on(&self, robot: &str, operator: &str, except: Uuid) -> Vec<(Uuid, String)> {
        self.unfinished_on(robot)
            .into_iter()
            .filter(|(id, op)| *id != except && op != operator)
            .collect()
    }

    /// The unfinished commands of a robot that restarted, with their operators; they are
    /// forgotten.
    pub fn lost_missions(&mut self, restarted: &str) -> Vec<(Uuid, String)> {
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

    /// A robot's viewpoint as its last state gave it.
    pub fn robot_context(&self, robot: &str) -> Option<RobotContext> {
        let state = self.alive.get(robot)?.state.as_ref()?;
        Some(context_of(robot, state))
    }

    pub fn roster(&self) -> Roster {
        Roster {
            robots: self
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
}

/// Where `robot` stands and what it can do, for grounding what is said to it.
pub(super) fn context_of(robot: &str, state: &RobotState) -> RobotContext {
    RobotContext {
        name: robot.to_string(),
        pose: state.pose,
        capabilities: state.capabilities.clone(),
    }
}

/// The mission events seen, by command: each command's events are numbered from 0.
#[derive(Default)]
pub(super) struct Delivered {
    seen: HashMap<Uuid, BTreeSet<u32>>,
}

impl Delivered {
    /// Whether `event` is new (and remembers it).
    pub fn first_time(&mut self, event: &MissionEvent) -> bool {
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

/// An operator's place among the utterances being answered; given back when dropped.
pub(super) struct InFlight {
    state: Shared,
    operator: String,
}

impl InFlight {
    /// A place for one more of `operator`'s utterances, or `None` at the limit.
    pub fn take(state: &Shared, operator: &str) -> Option<InFlight> {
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
