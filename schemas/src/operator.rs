//! Operator ↔ hub: what an operator says, the hub's immediate answer, and the stream of
//! replies that follows until the mission ends.

use serde::{Deserialize, Serialize};
use uuid::Uuid;

use crate::common::{Platform, Pose2};
use crate::grounding::Candidate;
use crate::mission::{Action, MissionStatus};

/// Text from an operator, optionally addressed to a robot by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Utterance {
    pub utterance_id: Uuid,
    /// Who is speaking; the hub keeps one dialogue context per operator.
    pub operator: String,
    /// The addressed robot; `None` means "the only robot" or a name said first in `text`.
    pub robot: Option<String>,
    pub text: String,
}

/// The hub's immediate answer to an [`Utterance`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SayReply {
    /// Grounded and sent; mission events follow as [`OperatorEvent`]s with this `command_id`.
    Dispatched {
        command_id: Uuid,
        robot: String,
        actions: Vec<Action>,
        summary: String,
    },
    /// Ambiguous: the operator is asked to choose.
    Question {
        robot: String,
        text: String,
        candidates: Vec<Candidate>,
    },
    /// The words were not understood.
    NotUnderstood {
        unknown_words: Vec<String>,
        text: String,
    },
    /// Understood, but it cannot be carried out (no such robot, no such object, not capable).
    Refused { text: String },
    /// A declared fact, taken into the world model.
    Noted { text: String },
    /// An answer to the operator's question ("where is the cone?"); nothing was sent.
    Answered { text: String },
    /// Understood and deliberately not done: a negated command ("don't go to the cone"),
    /// kept as a constraint on the operator's next commands, or a question withdrawn.
    Acknowledged { text: String },
}

impl SayReply {
    pub fn text(&self) -> &str {
        match self {
            SayReply::Dispatched { summary, .. } => summary,
            SayReply::Question { text, .. }
            | SayReply::NotUnderstood { text, .. }
            | SayReply::Refused { text }
            | SayReply::Noted { text }
            | SayReply::Answered { text }
            | SayReply::Acknowledged { text } => text,
        }
    }
}

/// A reply for an operator: a robot's words about a mission it runs for them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatorEvent {
    pub command_id: Uuid,
    pub robot: String,
    pub status: MissionStatus,
    pub text: String,
}

/// Request for the hub's view of the fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RosterQuery;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RosterEntry {
    pub robot: String,
    pub platform: Option<Platform>,
    pub pose: Option<Pose2>,
    pub battery: Option<f32>,
    pub mission: Option<(Uuid, MissionStatus)>,
    /// Milliseconds since the hub last heard the robot's state.
    pub last_seen_ms: Option<u64>,
    /// The world-model revision the robot's copy holds, as its last state said.
    pub world_revision: Option<u64>,
}

/// The robots the hub sees alive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Roster {
    pub robots: Vec<RosterEntry>,
}
