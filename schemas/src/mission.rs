//! Hub ↔ robot: grounded action symbols, the commands that carry them, mission events and
//! robot state.

use serde::{Deserialize, Serialize};
use uuid::Uuid;

use crate::common::{Capability, Platform, Pose2, Twist2, Vec2};

/// Where, relative to the goal object, the robot should end up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Relation {
    /// Within the configured radius of the object.
    At,
    Behind,
    InFrontOf,
    LeftOf,
    RightOf,
    /// Close to the object, on whichever side is nearest.
    Near,
}

/// How an action should be carried out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Modifier {
    Quickly,
    Slowly,
    Covertly,
    Carefully,
}

/// A grounded reference to one world-model object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    pub object: Uuid,
    /// How people would name it ("the cone", "waypoint alpha"); used in replies.
    pub phrase: String,
    pub object_type: String,
    /// Position when grounded; the agent follows later world-model updates of `object`.
    pub position: Vec2,
}

/// One action symbol of the grounded meaning (paper §3.3.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Action {
    Navigate {
        goal: Goal,
        relation: Relation,
        modifiers: Vec<Modifier>,
        /// Objects to keep well away from on the way ("but stay away from the cone").
        avoid: Vec<Goal>,
    },
    Follow {
        goal: Goal,
    },
    Report,
    Push {
        goal: Goal,
    },
    /// Move the object out of the way (grasp, lift, carry, place clear).
    Clear {
        goal: Goal,
    },
    PickUp {
        goal: Goal,
    },
    /// Set down what is held, at the goal.
    Place {
        goal: Goal,
    },
    /// Go and look at the object closely.
    Inspect {
        goal: Goal,
    },
    /// Hold position.
    Wait,
    /// Change how the current mission is carried out ("go covertly").
    Modify {
        modifiers: Vec<Modifier>,
    },
    /// Halt and stop the base.
    Stop,
    /// Turn on the spot by `degrees`, to the left when positive ("turn around": 180).
    Turn {
        degrees: f64,
    },
    /// Drive straight ahead by `metres`, backwards when negative ("back up 2 meters").
    Move {
        metres: f64,
    },
}

impl Relation {
    /// The preposition that says it ("to" for `At`).
    pub fn preposition(self) -> &'static str {
        match self {
            Relation::At => "to",
            Relation::Behind => "behind",
            Relation::InFrontOf => "in front of",
            Relation::LeftOf => "to the left of",
            Relation::RightOf => "to the right of",
            Relation::Near => "near",
        }
    }
}

impl Modifier {
    pub fn word(self) -> &'static str {
        match self {
            Modifier::Quickly => "quickly",
            Modifier::Slowly => "slowly",
            Modifier::Covertly => "covertly",
            Modifier::Carefully => "carefully",
        }
    }
}

/// "turn around", "turn left", "turn 45 degrees to the right".
fn turn_words(degrees: f64) -> String {
    let side = if degrees < 0.0 { "right" } else { "left" };
    let amount = degrees.abs();
    if (amount - 180.0).abs() < 1.0 {
        "turn around".into()
    } else if (amount - 90.0).abs() < 1.0 {
        format!("turn {side}")
    } else {
        format!("turn {amount:.0} degrees to the {side}")
    }
}

/// "2 metres", "1 metre", "2.5 metres".
fn metres_words(metres: f64) -> String {
    let number = if (metres - metres.round()).abs() < 0.05 {
        format!("{metres:.0}")
    } else {
        format!("{metres:.1}")
    };
    let unit = if number == "1" { "metre" } else { "metres" };
    format!("{number} {unit}")
}

fn modifier_words(modifiers: &[Modifier]) -> String {
    modifiers
        .iter()
        .map(|m| m.word())
        .collect::<Vec<_>>()
        .join(" and ")
}

impl Action {
    /// The action in words, as an instruction: "navigate quickly behind the barrel".
    pub fn summary(&self) -> String {
        match self {
            Action::Navigate {
                goal,
                relation,
                modifiers,
                avoid,
            } => {
                let how = modifier_words(modifiers);
                let how = if how.is_empty() {
                    how
                } else {
                    format!(" {how}")
                };
                let away = if avoid.is_empty() {
                    String::new()
                } else {
                    let phrases: Vec<&str> = avoid.iter().map(|g| g.phrase.as_str()).collect();
                    format!(", keeping away from {}", phrases.join(" and "))
                };
                format!(
                    "navigate{how} {} {}{away}",
                    relation.preposition(),
                    goal.phrase
                )
            }
            Action::Follow { goal } => format!("follow {}", goal.phrase),
            Action::Report => "report what I see".into(),
            Action::Push { goal } => format!("push {}", goal.phrase),
            Action::Clear { goal } => format!("clear {}", goal.phrase),
            Action::PickUp { goal } => format!("pick up {}", goal.phrase),
            Action::Place { goal } => format!("place what I hold at {}", goal.phrase),
            Action::Inspect { goal } => format!("inspect {}", goal.phrase),
            Action::Wait => "wait here".into(),
            Action::Modify { modifiers } => format!("carry on {}", modifier_words(modifiers)),
            Action::Stop => "stop".into(),
            Action::Turn { degrees } => turn_words(*degrees),
            Action::Move { metres } if *metres < 0.0 => {
                format!("back up {}", metres_words(-metres))
            }
            Action::Move { metres } => format!("move forward {}", metres_words(*metres)),
        }
    }

    /// The capability the action needs, for refusing what a platform cannot do.
    pub fn required_capability(&self) -> Capability {
        match self {
            Action::Navigate { .. }
            | Action::Follow { .. }
            | Action::Inspect { .. }
            | Action::Wait
            | Action::Modify { .. }
            | Action::Stop
            | Action::Turn { .. }
            | Action::Move { .. } => Capability::Drive,
            Action::Report => Capability::Camera,
            Action::Clear { .. } | Action::PickUp { .. } => Capability::Grasp,
            Action::Place { .. } => Capability::Place,
            Action::Push { .. } => Capability::Push,
        }
    }
}

/// Grounded actions in execution order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mission {
    pub actions: Vec<Action>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum CommandBody {
    /// Replace the current mission with this one.
    Execute(Mission),
    /// Halt the current mission and stop the base.
    Stop,
    /// Run this mission after the current one ("after that …").
    Append(Mission),
}

/// A command to one robot. `command_id` makes retries idempotent: a robot executes each id at
/// most once and answers a repeat with [`AckOutcome::Duplicate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotCommand {
    pub command_id: Uuid,
    pub operator: String,
    /// The utterance this command was grounded from, for logs and replies.
    pub utterance: String,
    pub body: CommandBody,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum AckOutcome {
    Accepted,
    Duplicate,
    Rejected { reason: String },
}

/// The robot's immediate answer to a [`RobotCommand`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandAck {
    pub command_id: Uuid,
    pub outcome: AckOutcome,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MissionStatus {
    Running,
    Succeeded,
    Failed,
    Canceled,
}

impl MissionStatus {
    pub fn is_final(self) -> bool {
        !matches!(self, MissionStatus::Running)
    }
}

/// Progress of a mission, with a sentence for the operator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionEvent {
    pub command_id: Uuid,
    pub robot: String,
    /// Counts events of one mission from 0, so a receiver can spot a gap or a repeat.
    pub seq: u32,
    pub status: MissionStatus,
    pub text: String,
}

/// A robot's published state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    pub robot: String,
    pub platform: Platform,
    pub capabilities: Vec<Capability>,
    /// The robot's own pose estimate.
    pub pose: Pose2,
    pub twist: Twist2,
    pub battery: f32,
    /// The mission being executed or last finished.
    pub mission: Option<(Uuid, MissionStatus)>,
    /// The path being followed, if any.
    pub path: Vec<Vec2>,
    pub unix_ms: u64,
    /// The world-model revision the robot's copy of the world holds (`None` before its
    /// first snapshot): behind the world model's own, the robot plans on an older world.
    pub world_revision: Option<u64>,
}
