//! Executor ↔ behaviors: goals, feedback, results and cancellation, in the manner of ROS
//! actionlib. A behavior server (navigation, description, manipulation, estimation) accepts
//! one goal at a time; a new goal preempts the running one, which ends `Canceled`.
//!
//! Also the JSON view of a running mission's behavior tree, for operators.

use serde::{Deserialize, Serialize};
use uuid::Uuid;

use crate::common::{Pose2, Vec2};
use crate::mission::{Goal, MissionStatus, Modifier};

/// The behavior servers a robot may host; each is a key chunk under `robot/<r>/behavior/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Server {
    Navigation,
    Description,
    Manipulation,
    Estimation,
}

impl Server {
    pub const ALL: [Server; 4] = [
        Server::Navigation,
        Server::Description,
        Server::Manipulation,
        Server::Estimation,
    ];

    /// The key chunk and the name used in the planning domain file.
    pub fn name(self) -> &'static str {
        match self {
            Server::Navigation => "navigation",
            Server::Description => "description",
            Server::Manipulation => "manipulation",
            Server::Estimation => "estimation",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// How the base moves while navigating (paper §5.6: "go covertly").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum NavMode {
    #[default]
    Normal,
    Covert,
    Slow,
    Fast,
}

impl NavMode {
    /// The mode the modifiers of an utterance ask for, if any.
    pub fn from_modifiers(modifiers: &[Modifier]) -> Option<Self> {
        modifiers.last().map(|m| match m {
            Modifier::Covertly => NavMode::Covert,
            Modifier::Slowly | Modifier::Carefully => NavMode::Slow,
            Modifier::Quickly => NavMode::Fast,
        })
    }

    pub fn word(self) -> &'static str {
        match self {
            NavMode::Normal => "normally",
            NavMode::Covert => "covertly",
            NavMode::Slow => "slowly",
            NavMode::Fast => "quickly",
        }
    }
}

/// What a behavior is asked to do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum BehaviorGoal {
    /// Drive until the robot's body is within `clearance` of the object's surface (or, for a
    /// bodiless place, its centre within `clearance`).
    Approach {
        goal: Goal,
        clearance: f64,
        mode: NavMode,
    },
    /// Drive to `point` (a place beside the goal, fixed when the mission began).
    DriveTo {
        goal: Goal,
        point: Vec2,
        mode: NavMode,
    },
    /// Keep a safe distance behind a moving target until it stops.
    Follow { goal: Goal, distance: f64 },
    /// Stop the base and stay.
    Hold,
    /// Describe what the camera sees now.
    Describe,
    /// Act with the arm on an object: `push` it, `grasp` it, `lift` what is grasped.
    Manipulate { verb: String, goal: Option<Goal> },
    /// Set the held object `goal` down with its centre at `at` (map frame).
    Place { goal: Goal, at: Vec2 },
    /// Turn on the spot until facing `heading` (map frame, radians, counter-clockwise from
    /// the x axis), within about 5°. The heading is fixed when the action begins (the
    /// heading then plus the angle asked for), so a goal sent again does not turn twice.
    Turn { heading: f64 },
    /// Drive straight along the heading of `from` (the pose when the action began) until
    /// the robot is `metres` along it from `from`, backwards when negative; stops and aborts
    /// if anything is in the way.
    Move {
        from: Pose2,
        metres: f64,
        mode: NavMode,
    },
    /// A navigation goal (`Approach` or `DriveTo`) that keeps at least `clearance` between
    /// the robot's body and the surface of each of `avoid` (found in the world model by id,
    /// else at its position); refused in words when the goal itself lies that near one.
    Avoiding {
        goal: Box<BehaviorGoal>,
        avoid: Vec<Goal>,
        clearance: f64,
    },
}

impl BehaviorGoal {
    pub fn server(&self) -> Server {
        match self {
            BehaviorGoal::Approach { .. }
            | BehaviorGoal::DriveTo { .. }
            | BehaviorGoal::Follow { .. }
            | BehaviorGoal::Hold
            | BehaviorGoal::Turn { .. }
            | BehaviorGoal::Move { .. } => Server::Navigation,
            BehaviorGoal::Describe => Server::Description,
            BehaviorGoal::Manipulate { .. } | BehaviorGoal::Place { .. } => Server::Manipulation,
            BehaviorGoal::Avoiding { goal, .. } => goal.server(),
        }
    }
}

/// A goal sent to a behavior server's `goal` queryable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionGoal {
    pub goal_id: Uuid,
    pub goal: BehaviorGoal,
}

/// The server's answer to an [`ActionGoal`]: accepted (it now runs, preempting any other
/// goal), or rejected with a reason in words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalAck {
    pub goal_id: Uuid,
    pub rejected: Option<String>,
}

/// Asks a server to stop a goal; answered with a [`GoalAck`] for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CancelGoal {
    pub goal_id: Uuid,
}

/// Progress of a running goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionFeedback {
    pub goal_id: Uuid,
    /// Remaining distance, fraction done, … as the server measures it.
    pub remaining: Option<f64>,
    pub text: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ActionOutcome {
    Succeeded,
    /// The server gave up; the text says why.
    Aborted,
    Canceled,
}

/// How a goal ended. The text is a sentence for the operator ("I could not reach the cone: I
/// am stuck.", or a scene description).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionResult {
    pub goal_id: Uuid,
    pub outcome: ActionOutcome,
    pub text: String,
}

/// A node of a running behavior tree, as the operator sees it (published as JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreeNode {
    /// `sequence`, `sequence*` (with memory), `fallback`, `condition` or `action`.
    pub kind: String,
    pub name: String,
    /// `idle`, `running`, `success` or `failure`, from the node's last tick.
    pub status: String,
    /// Why a condition could not be evaluated, or why an action failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub children: Vec<TreeNode>,
}

/// A robot's current mission with its tree, published on `robot/<r>/tree` as JSON on every
/// change of a node's status.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionTree {
    pub robot: String,
    /// The commands the mission serves, oldest first ("after that" appends one).
    pub commands: Vec<Uuid>,
    pub status: MissionStatus,
    pub mode: NavMode,
    pub tree: TreeNode,
    /// Every expansion of the planner, with its reason, in order.
    pub expansions: Vec<String>,
    pub ticks: u64,
    pub unix_ms: u64,
}
