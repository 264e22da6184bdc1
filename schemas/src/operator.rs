//! Operator ↔ hub: what an operator says, the hub's immediate answer, and the stream of
//! replies that follows until the mission ends.

use serde::{Deserialize, Serialize};
use uuid::Uuid;

use crate::common::{Platform, Pose2};
use crate::grounding::Candidate;
use crate::mission::{Action, MissionStatus};

/// The longest utterance the fleet takes, in bytes (about 100 words of English; grounding
/// parses at most 40): a command is a sentence or two. Longer ones are refused before any
/// work is done on them.
pub const MAX_UTTERANCE_BYTES: usize = 600;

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

/// Why an [`Utterance`] is refused before any work is done on it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UtteranceError {
    #[error("operator name {name:?}: {why}")]
    Operator {
        name: String,
        why: crate::keys::NameError,
    },
    #[error("robot name {name:?}: {why}")]
    Robot {
        name: String,
        why: crate::keys::NameError,
    },
    #[error(
        "that is {0} bytes; a command is at most {MAX_UTTERANCE_BYTES} bytes (a sentence or two)"
    )]
    TooLong(usize),
}

impl Utterance {
    /// Checks what came from the wire or the command line: names that can be key chunks, a
    /// text of at most [`MAX_UTTERANCE_BYTES`]. A name too long to print is cut in the error.
    pub fn check(&self) -> Result<(), UtteranceError> {
        let shown = |name: &str| name.chars().take(crate::keys::MAX_NAME_BYTES).collect();
        crate::keys::check_name(&self.operator).map_err(|why| UtteranceError::Operator {
            name: shown(&self.operator),
            why,
        })?;
        if let Some(robot) = &self.robot {
            crate::keys::check_name(robot).map_err(|why| UtteranceError::Robot {
                name: shown(robot),
                why,
            })?;
        }
        if self.text.len() > MAX_UTTERANCE_BYTES {
            return Err(UtteranceError::TooLong(self.text.len()));
        }
        Ok(())
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::keys::{MAX_NAME_BYTES, NameError};

    fn said(operator: &str, robot: Option<&str>, text: &str) -> Utterance {
        Utterance {
            utterance_id: Uuid::nil(),
            operator: operator.into(),
            robot: robot.map(str::to_string),
            text: text.into(),
        }
    }

    #[test]
    fn names_and_sizes_from_the_wire_are_bounded() {
        assert_eq!(said("alice", Some("husky"), "report").check(), Ok(()));
        let long = "o".repeat(70_000);
        match said(&long, None, "report").check() {
            Err(UtteranceError::Operator { name, why }) => {
                assert_eq!(
                    name.len(),
                    MAX_NAME_BYTES,
                    "the error carries a bounded name"
                );
                assert_eq!(why, NameError::TooLong(70_000));
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            said("alice", Some("hus*ky"), "report").check(),
            Err(UtteranceError::Robot { .. })
        ));
        let text = "a".repeat(MAX_UTTERANCE_BYTES);
        assert_eq!(said("alice", None, &text).check(), Ok(()));
        let text = "a".repeat(MAX_UTTERANCE_BYTES + 1);
        assert_eq!(
            said("alice", None, &text).check(),
            Err(UtteranceError::TooLong(MAX_UTTERANCE_BYTES + 1))
        );
    }
}
