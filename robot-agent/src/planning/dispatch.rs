//! The action leaf: sends its goal to a behavior server and follows it to a result, like an
//! actionlib client. The leaf does no I/O; it queues requests on the blackboard, and the
//! agent sends them and records acknowledgements and results there.

use std::time::Duration;

use schemas::behavior::{ActionGoal, ActionOutcome, BehaviorGoal, NavMode, Server};
use schemas::common::{Pose2, Vec2, angle_diff};
use schemas::mission::{Action, Goal};
use uuid::Uuid;

use crate::planning::board::{Board, GoalState, Request};
use crate::planning::bt::{Behavior, Status};
use crate::planning::fact::Fact;
use crate::planning::tolerances::AVOID_CLEARANCE;

/// How long a server may take to acknowledge a goal.
pub const ACK_TIMEOUT: Duration = Duration::from_secs(2);

/// The goal an action sends, with its arguments bound.
#[derive(Debug, Clone, PartialEq)]
pub enum GoalSpec {
    Approach {
        goal: Goal,
        clearance: f64,
    },
    DriveTo {
        goal: Goal,
        point: Vec2,
    },
    Follow {
        goal: Goal,
        distance: f64,
    },
    Hold,
    Describe,
    Manipulate {
        verb: String,
        goal: Option<Goal>,
    },
    Place {
        goal: Goal,
        at: Vec2,
    },
    /// Turn by `degrees` from the heading when the action of `step` began.
    Turn {
        step: f64,
        degrees: f64,
    },
    /// Drive `metres` straight on from the pose when the action of `step` began.
    Move {
        step: f64,
        metres: f64,
    },
    /// The domain file's arguments do not fit the behavior.
    Invalid(String),
}

/// How long an action that measures from the robot's pose waits for a first one.
const WAIT_FOR_POSE: Duration = Duration::from_secs(5);

impl GoalSpec {
    /// The step whose anchor (the pose when the action began) the goal measures from.
    fn anchored_step(&self) -> Option<f64> {
        match self {
            GoalSpec::Turn { step, .. } | GoalSpec::Move { step, .. } => Some(*step),
            _ => None,
        }
    }

    /// The goal to send: turns and moves from their anchor, navigation kept away from what
    /// the operator said to avoid.
    fn goal(&self, mode: NavMode, anchor: Option<Pose2>, avoid: Vec<Goal>) -> Option<BehaviorGoal> {
        let goal = match self {
            GoalSpec::Turn { degrees, .. } => BehaviorGoal::Turn {
                heading: angle_diff(anchor?.yaw + degrees.to_radians(), 0.0),
            },
            GoalSpec::Move { metres, .. } => BehaviorGoal::Move {
                from: anchor?,
                metres: *metres,
                mode,
            },
            _ => self.plain_goal(mode)?,
        };
        let navigates = matches!(self, GoalSpec::Approach { .. } | GoalSpec::DriveTo { .. });
        Some(if navigates && !avoid.is_empty() {
            BehaviorGoal::Avoiding {
                goal: Box::new(goal),
                avoid,
                clearance: AVOID_CLEARANCE,
            }
        } else {
            goal
        })
    }

    fn plain_goal(&self, mode: NavMode) -> Option<BehaviorGoal> {
        Some(match self {
            GoalSpec::Approach { goal, clearance } => BehaviorGoal::Approach {
                goal: goal.clone(),
                clearance: *clearance,
                mode,
            },
            GoalSpec::DriveTo { goal, point } => BehaviorGoal::DriveTo {
                goal: goal.clone(),
                point: *point,
                mode,
            },
            GoalSpec::Follow { goal, distance } => BehaviorGoal::Follow {
                goal: goal.clone(),
                distance: *distance,
            },
            GoalSpec::Hold => BehaviorGoal::Hold,
            GoalSpec::Describe => BehaviorGoal::Describe,
            GoalSpec::Manipulate { verb, goal } => BehaviorGoal::Manipulate {
                verb: verb.clone(),
                goal: goal.clone(),
            },
            GoalSpec::Place { goal, at } => BehaviorGoal::Place {
                goal: goal.clone(),
                at: *at,
            },
            GoalSpec::Turn { .. } | GoalSpec::Move { .. } | GoalSpec::Invalid(_) => return None,
        })
    }

    fn uses_mode(&self) -> bool {
        matches!(
            self,
            GoalSpec::Approach { .. } | GoalSpec::DriveTo { .. } | GoalSpec::Move { .. }
        )
    }

    /// What the action does, in words, for failures: "reach the cone".
    fn words(&self) -> String {
        match self {
            GoalSpec::Approach { goal, .. } | GoalSpec::DriveTo { goal, .. } => {
                format!("reach {}", goal.phrase)
            }
            GoalSpec::Follow { goal, .. } => format!("follow {}", goal.phrase),
            GoalSpec::Hold => "hold here".into(),
            GoalSpec::Describe => "describe what I see".into(),
            GoalSpec::Manipulate { verb, goal } => match goal {
                Some(g) => format!("{} {}", verb.replace('_', " "), g.phrase),
                None => verb.replace('_', " "),
            },
            GoalSpec::Place { goal, .. } => format!("set {} down", goal.phrase),
            GoalSpec::Turn { degrees, .. } => Action::Turn { degrees: *degrees }.summary(),
            GoalSpec::Move { metres, .. } => Action::Move { metres: *metres }.summary(),
            GoalSpec::Invalid(why) => why.clone(),
        }
    }
}

struct Active {
    id: Uuid,
    server: Server,
    mode: NavMode,
}

/// An action leaf of the mission tree.
pub struct Dispatch {
    name: String,
    spec: GoalSpec,
    adds: Vec<Fact>,
    dels: Vec<Fact>,
    speaks: bool,
    active: Option<Active>,
    failure: Option<String>,
    /// Since when the leaf has waited for a pose to measure from.
    waiting: Option<std::time::Instant>,
}

impl Dispatch {
    pub fn new(
        name: String,
        spec: GoalSpec,
        adds: Vec<Fact>,
        dels: Vec<Fact>,
        speaks: bool,
    ) -> Self {
        Self {
            name,
            spec,
            adds,
            dels,
            speaks,
            active: None,
            failure: None,
            waiting: None,
        }
    }

    fn send(&mut self, board: &mut Board) -> Status {
        let anchor = self.spec.anchored_step().map(|step| board.anchor(step));
        if let Some(None) = anchor {
            // Nothing to measure from until the first pose arrives.
            let since = *self.waiting.get_or_insert(board.now);
            if board.now.duration_since(since) > WAIT_FOR_POSE {
                return self.fail(board, "I do not know where I am".into());
            }
            return Status::Running;
        }
        self.waiting = None;
        let avoid = board.avoid_for(&self.adds);
        let Some(goal) = self.spec.goal(board.mode, anchor.flatten(), avoid) else {
            return self.fail(board, self.spec.words());
        };
        let id = Uuid::new_v4();
        let server = goal.server();
        board
            .outbox
            .push(Request::Send(ActionGoal { goal_id: id, goal }));
        board.goals.insert(id, GoalState::Sent { at: board.now });
        self.active = Some(Active {
            id,
            server,
            mode: board.mode,
        });
        self.failure = None;
        Status::Running
    }

    fn fail(&mut self, board: &mut Board, why: String) -> Status {
        let text = if why.starts_with("I ") {
            why
        } else {
            format!("I could not {}: {why}.", self.spec.words())
        };
        board.said.push(text.clone());
        self.failure = Some(text);
        if let Some(a) = self.active.take() {
            board.goals.remove(&a.id);
        }
        Status::Failure
    }
}

impl Behavior<Board> for Dispatch {
    fn tick(&mut self, board: &mut Board) -> Status {
        let Some(active) = &self.active else {
            return self.send(board);
        };
        let (id, server, mode) = (active.id, active.server, active.mode);
        match board.goals.get(&id).cloned() {
            None => self.fail(
                board,
                format!("my {} behavior lost the goal", server.name()),
            ),
            Some(GoalState::Sent { at }) if board.now.duration_since(at) > ACK_TIMEOUT => self
                .fail(
                    board,
                    format!("my {} behavior does not answer", server.name()),
                ),
            Some(GoalState::Rejected(why)) => self.fail(board, why),
            Some(GoalState::Done {
                outcome: ActionOutcome::Succeeded,
                text,
            }) => {
                board.goals.remove(&id);
                self.active = None;
                board.apply_effects(&self.adds, &self.dels);
                if self.speaks && !text.is_empty() {
                    board.said.push(text);
                }
                Status::Success
            }
            Some(GoalState::Done {
                outcome: ActionOutcome::Aborted,
                text,
            }) => self.fail(board, text),
            Some(GoalState::Done {
                outcome: ActionOutcome::Canceled,
                ..
            }) => self.fail(board, "it was canceled".into()),
            Some(GoalState::Sent { .. } | GoalState::Accepted) => {
                if self.spec.uses_mode() && mode != board.mode {
                    // "Go covertly": the same goal, driven in the new mode. The server
                    // preempts the old goal with the new one.
                    tracing::info!(action = %self.name, mode = ?board.mode, "navigation mode changed; resending the goal");
                    board.goals.remove(&id);
                    self.active = None;
                    return self.send(board);
                }
                Status::Running
            }
        }
    }

    fn halt(&mut self, board: &mut Board) {
        if let Some(a) = self.active.take() {
            board.outbox.push(Request::Cancel {
                server: a.server,
                goal_id: a.id,
            });
            board.goals.remove(&a.id);
        }
    }

    fn name(&self) -> String {
        match &self.spec {
            GoalSpec::Turn { degrees, .. } => format!("{}({degrees}°)", self.name),
            GoalSpec::Move { metres, .. } => format!("{}({metres} m)", self.name),
            GoalSpec::Approach { goal, .. }
            | GoalSpec::DriveTo { goal, .. }
            | GoalSpec::Follow { goal, .. } => format!("{}({})", self.name, goal.phrase),
            GoalSpec::Manipulate { goal: Some(g), .. } => format!("{}({})", self.name, g.phrase),
            _ => self.name.clone(),
        }
    }

    fn message(&self) -> Option<String> {
        self.failure.clone()
    }
}
