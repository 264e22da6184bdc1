//! From grounded action symbols to the goal conditions a mission starts with (paper
//! §3.3.1), and the sentences the robot says about them.
//!
//! navigate → `near(object)`, or `beside(object, relation, x, y)` for a place relative to it
//! (fixed from the robot's viewpoint when the command arrives: "behind" is the far side);
//! follow → `followed`; report → `reported(step)`; push → `pushed`; clear →
//! `cleared(object, drop-off, stand point)` with a drop-off clear of the passage;
//! pick up → `holding`; place → `placed_at`; inspect → `near` then `reported`; wait →
//! `stopped()`. "go covertly" is no goal: it changes the navigation mode.

use schemas::behavior::NavMode;
use schemas::common::{Capability, Platform, Vec2};
use schemas::mission::{Action, Goal, Relation};
use schemas::world::Geometry;

use crate::board::Board;
use crate::domain::{AgentDomain, Arg, Fact, capability_words};

/// Gap between the robot's body and an object's surface that counts as "at" the object, m.
pub const ARRIVE_CLEARANCE: f64 = 0.3;
/// Clearance kept from obstacles when planning, beyond the robot's radius, m. Perceived
/// footprints carry no heading, so a rotated box reaches a little beyond its grid cells.
pub const PLANNING_MARGIN: f64 = 0.2;
/// How close the robot's centre must come to a place without a body (a waypoint), m.
pub const ARRIVE_AT_POINT: f64 = 0.4;

/// Why a mission cannot be accepted at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    #[error("I can't {what}: that needs {}, and a {platform} has none", capability_words(*capability))]
    Incapable {
        what: String,
        capability: Capability,
        platform: Platform,
    },
    #[error("I can't {what}: I find no free place clear of the passage to set it down")]
    NoDropOff { what: String },
    #[error("the mission has no actions")]
    Empty,
}

/// One goal of a mission, with what the robot says when it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionGoal {
    pub fact: Fact,
    pub done_words: Option<String>,
}

/// The goal conditions for `actions`, refusing what the platform's domain cannot achieve.
/// `next_step` numbers the reports, so two reports in one mission are two goals.
pub fn goals_for(
    actions: &[Action],
    domain: &AgentDomain,
    board: &Board,
    next_step: &mut u32,
) -> Result<Vec<MissionGoal>, MissionError> {
    let mut goals = Vec::new();
    for action in actions {
        let mut step = || {
            *next_step += 1;
            Arg::Number(f64::from(*next_step))
        };
        let object = |g: &Goal| Arg::Object(g.clone());
        let words = completion_words(action);
        let facts: Vec<Fact> = match action {
            Action::Navigate {
                goal,
                relation: Relation::At | Relation::Near,
                ..
            } => vec![Fact::new("near", vec![object(goal)])],
            Action::Navigate { goal, relation, .. } => {
                let p = side_point(board, goal, *relation);
                vec![Fact::new(
                    "beside",
                    vec![
                        object(goal),
                        Arg::Word(relation.preposition().into()),
                        Arg::Number((p.x * 100.0).round() / 100.0),
                        Arg::Number((p.y * 100.0).round() / 100.0),
                    ],
                )]
            }
            Action::Follow { goal } => vec![Fact::new("followed", vec![object(goal)])],
            Action::Report => vec![Fact::new("reported", vec![step()])],
            Action::Push { goal } => vec![Fact::new("pushed", vec![object(goal)])],
            Action::Clear { goal } => {
                // Whether the platform can clear at all comes first; the drop-off after.
                let zero = Arg::Number(0.0);
                let probe = Fact::new(
                    "cleared",
                    vec![object(goal), zero.clone(), zero.clone(), zero.clone(), zero],
                );
                domain
                    .feasible(&probe)
                    .map_err(|missing| MissionError::Incapable {
                        what: action.summary(),
                        capability: missing.capability,
                        platform: domain.platform(),
                    })?;
                let drop = board.world.get(goal.object).and_then(|o| {
                    let from = board.pose.map_or(goal.position, |p| p.position());
                    crate::dropoff::choose(&board.world.objects(), o, from, board.radius)
                });
                let Some(drop) = drop else {
                    return Err(MissionError::NoDropOff {
                        what: action.summary(),
                    });
                };
                vec![Fact::new(
                    "cleared",
                    vec![
                        object(goal),
                        Arg::Number(drop.place.x),
                        Arg::Number(drop.place.y),
                        Arg::Number(drop.stand.x),
                        Arg::Number(drop.stand.y),
                    ],
                )]
            }
            Action::PickUp { goal } => vec![Fact::new("holding", vec![object(goal)])],
            Action::Place { goal } => vec![Fact::new("placed_at", vec![object(goal)])],
            Action::Inspect { goal } => vec![
                Fact::new("near", vec![object(goal)]),
                Fact::new("reported", vec![step()]),
            ],
            Action::Wait | Action::Stop => vec![Fact::new("stopped", vec![])],
            Action::Modify { .. } => vec![],
        };
        for fact in &facts {
            domain
                .feasible(fact)
                .map_err(|missing| MissionError::Incapable {
                    what: action.summary(),
                    capability: missing.capability,
                    platform: domain.platform(),
                })?;
        }
        let n = facts.len();
        for (i, fact) in facts.into_iter().enumerate() {
            goals.push(MissionGoal {
                fact,
                done_words: if i + 1 == n { words.clone() } else { None },
            });
        }
    }
    if goals.is_empty() {
        return Err(MissionError::Empty);
    }
    Ok(goals)
}

/// The navigation mode the actions ask for ("navigate covertly to …").
pub fn mode_of(actions: &[Action]) -> Option<NavMode> {
    actions.iter().find_map(|a| match a {
        Action::Navigate { modifiers, .. } | Action::Modify { modifiers } => {
            NavMode::from_modifiers(modifiers)
        }
        _ => None,
    })
}

/// The place on `relation`'s side of the goal, as seen from the robot now.
pub fn side_point(board: &Board, goal: &Goal, relation: Relation) -> Vec2 {
    let object = board.world.get(goal.object);
    let centre = object.map_or(goal.position, |o| o.pose.position());
    let from = board.pose.map_or(Vec2::default(), |p| p.position());
    let extent = match object.map(|o| &o.geometry) {
        Some(Geometry::Box { length, width }) => length.hypot(*width) / 2.0,
        _ => 0.0,
    };
    let (dx, dy) = (centre.x - from.x, centre.y - from.y);
    let len = dx.hypot(dy).max(1e-6);
    let (ux, uy) = (dx / len, dy / len);
    let d = extent + board.radius + 0.6;
    let (ox, oy) = match relation {
        Relation::At | Relation::Near => (0.0, 0.0),
        Relation::Behind => (ux, uy),
        Relation::InFrontOf => (-ux, -uy),
        Relation::LeftOf => (-uy, ux),
        Relation::RightOf => (uy, -ux),
    };
    Vec2::new(centre.x + ox * d, centre.y + oy * d)
}

/// What the action is, in words, for replies.
pub fn action_words(a: &Action) -> String {
    a.summary()
}

/// What the robot says when an action's goals hold, unless its behavior spoke itself.
pub fn completion_words(action: &Action) -> Option<String> {
    match action {
        Action::Navigate { goal, relation, .. } => Some(match relation {
            Relation::At | Relation::Near => format!("I reached {}.", goal.phrase),
            r => format!("I am {} {}.", r.preposition(), goal.phrase),
        }),
        Action::Follow { goal } => Some(format!("I stopped following {}.", goal.phrase)),
        Action::Push { goal } => Some(format!("I pushed {}.", goal.phrase)),
        Action::Clear { goal } => Some(format!("I cleared {}.", goal.phrase)),
        Action::PickUp { goal } => Some(format!("I picked up {}.", goal.phrase)),
        Action::Place { goal } => Some(format!("I placed it at {}.", goal.phrase)),
        Action::Wait | Action::Stop => Some("I am holding here.".into()),
        Action::Report | Action::Inspect { .. } | Action::Modify { .. } => None,
    }
}
