//! Hub ↔ grounding service: an utterance, the addressed robot and the dialogue context go in;
//! the grounded meaning comes out. The grounding service reads the world itself.

use serde::{Deserialize, Serialize};
use uuid::Uuid;

use crate::common::{Capability, Pose2, Vec2};
use crate::mission::Action;

/// The robot whose perspective grounds spatial words ("left", "nearest").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotContext {
    pub name: String,
    pub pose: Pose2,
    pub capabilities: Vec<Capability>,
}

/// A question put to the operator and not yet answered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PendingQuestion {
    /// The utterance that was ambiguous.
    pub utterance: String,
    /// The question that was asked.
    pub question: String,
    pub candidates: Vec<Candidate>,
    /// For a question whether a mistyped word was meant as another: the utterance with the
    /// words corrected, grounded if the operator says yes.
    pub corrected: Option<String>,
}

/// What the dialogue so far contributes to grounding the next utterance.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DialogueContext {
    pub pending: Option<PendingQuestion>,
    /// Actions of the last dispatched command, for "instead", "after that", "then".
    pub previous_actions: Vec<Action>,
    /// What the operator's last exchange referred to, for "it", "that one", "the other one".
    pub referents: Vec<Candidate>,
    /// What the operator said to stay away from ("don't go near the cone"), kept for their
    /// following commands until they send the robot there themselves.
    pub avoid: Vec<Candidate>,
    /// Where the robot was when its last mission began, for "go back".
    pub mission_start: Option<Vec2>,
}

/// One object a reference could mean, with the phrase that singles it out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    pub object: Uuid,
    pub phrase: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundRequest {
    pub utterance: String,
    pub robot: Option<RobotContext>,
    pub context: DialogueContext,
    /// Who is speaking: "me" is the person with this label, if the world has one.
    pub speaker: String,
}

/// How a command relates to the mission before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sequencing {
    /// A new mission.
    New,
    /// After the current mission ("after that …").
    Append,
    /// Instead of the current or pending mission ("instead …").
    Replace,
}

/// What a declared fact is about.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum FactSubject {
    Object(Uuid),
    /// The addressed robot ("your location is …").
    Robot,
    /// The speaker ("I am your commander").
    Speaker,
}

/// A fact an operator declared.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeclaredFact {
    pub subject: FactSubject,
    /// "full", "dangerous", "location", "role", …
    pub property: String,
    /// "true", "false", or a name ("alpha", "commander").
    pub value: String,
}

/// The grounded meaning of an utterance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Grounding {
    /// Unambiguous actions, ready for the mission planner.
    Actions {
        actions: Vec<Action>,
        sequencing: Sequencing,
        /// How the utterance was understood, in words ("navigate to the cone").
        summary: String,
    },
    /// A reference fits several objects; ask the operator.
    Ambiguous {
        question: String,
        candidates: Vec<Candidate>,
    },
    /// The utterance is understood but refers to nothing the world model holds.
    NoReferent { text: String },
    /// The utterance could not be parsed; `unknown_words` names what was not known.
    NotUnderstood {
        unknown_words: Vec<String>,
        text: String,
    },
    /// Declarative knowledge.
    Facts {
        facts: Vec<DeclaredFact>,
        summary: String,
    },
    /// A command the operator negated ("don't go to the cone"): acknowledged, and nothing
    /// moves. `actions` are what must not be done; their targets become constraints.
    Negated { actions: Vec<Action>, text: String },
    /// A question about the world ("where is the cone?"), answered in words; nothing moves.
    Answer { text: String },
    /// Words that look mistyped for known ones ("drom"): asked about, not acted on.
    /// `corrected` is the utterance as it would be read, grounded if the operator says yes.
    Confirm {
        question: String,
        corrected: String,
        corrections: Vec<Correction>,
    },
    /// The operator said no to a question that was pending; nothing happens.
    Dismissed { text: String },
}

/// A word read as another, close one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Correction {
    pub typed: String,
    pub read: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundReply {
    pub grounding: Grounding,
    /// World-model revision the grounding was computed against.
    pub world_revision: u64,
    /// Ids of candidate objects considered, for explanations and highlighting.
    pub considered: Vec<Uuid>,
}

/// Hub → grounding service: a sentence telling `speaker` that a property they declared of
/// `object` was measured otherwise ("The leftmost barrel is empty, not full."), naming the
/// object as `robot`'s viewpoint would.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectionRequest {
    pub robot: Option<RobotContext>,
    pub speaker: String,
    pub object: Uuid,
    pub property: String,
    /// What the measurement found: `true` when the property holds.
    pub measured: bool,
}

/// The correction sentence; `None` when no phrase singles the object out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectionReply {
    pub text: Option<String>,
}
