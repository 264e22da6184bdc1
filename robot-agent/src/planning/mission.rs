//! From grounded action symbols to the goal conditions a mission starts with (paper
//! §3.3.1), and the sentences the robot says about them.
//!
//! navigate → `near(object)`, or `beside(object, relation, x, y)` for a place relative to it
//! (fixed from the robot's viewpoint when the command arrives: "behind" is the far side);
//! follow → `followed`; report → `reported(step)`; push → `pushed`; clear →
//! `cleared(object, drop-off, stand point)` with a drop-off clear of the passage;
//! pick up → `holding`; place → `placed_at`; inspect → `near` then `reported`; wait →
//! `stopped()`; turn → `turned(step, degrees)`; move → `moved(step, metres)` (both measured
//! from the pose the robot has when the action begins, [`Board::anchor`]). "go covertly" is
//! no goal: it changes the navigation mode.
//!
//! A goal may be a place with no world-model object (`object` nil, `object_type` "place":
//! "between the barriers", "back where I started"): navigating there is
//! `at_place(place, x, y)` at its position, whatever the relation ("behind a point" has no
//! far side, so every relation to a place is read as "at" it). Inspecting a place goes there
//! and reports; placing at a place goes there and sets down what is held. Nothing looks a
//! place up in the world model.
//!
//! What the operator said to keep away from travels with the navigation's goal condition
//! ([`MissionGoal::avoid`], kept on the blackboard by fact) into the navigation goal.

use schemas::behavior::NavMode;
use schemas::common::{Capability, Platform, Vec2};
use schemas::mission::{Action, Goal, Relation};
use schemas::world::Geometry;

use crate::planning::board::Board;
use crate::planning::domain::{AgentDomain, capability_words};
use crate::planning::fact::{Arg, Fact};

/// Whether the goal is a place with no world-model object behind it.
pub fn is_place(goal: &Goal) -> bool {
    goal.object.is_nil()
}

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
    #[error("I can't {what}: {} is a place, not a thing", phrase)]
    NotAThing { what: String, phrase: String },
    #[error("I can't {what}: that is not an amount I can go by")]
    BadAmount { what: String },
}

/// One goal of a mission, with what the robot says when it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionGoal {
    pub fact: Fact,
    pub done_words: Option<String>,
    /// What the navigation achieving it keeps away from ("but stay away from the cone").
    pub avoid: Vec<Goal>,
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
        let not_a_thing = |g: &Goal| MissionError::NotAThing {
            what: action.summary(),
            phrase: g.phrase.clone(),
        };
        let mut avoid = Vec::new();
        let facts: Vec<Fact> = match action {
            Action::Navigate {
                goal, avoid: away, ..
            } if is_place(goal) => {
                avoid.clone_from(away);
                vec![at_place(goal)]
            }
            Action::Navigate {
                goal,
                relation: Relation::At | Relation::Near,
                avoid: away,
                ..
            } => {
                avoid.clone_from(away);
                vec![Fact::new("near", vec![object(goal)])]
            }
            Action::Navigate {
                goal,
                relation,
                avoid: away,
                ..
            } => {
                avoid.clone_from(away);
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
            Action::Follow { goal }
            | Action::Push { goal }
            | Action::Clear { goal }
            | Action::PickUp { goal }
                if is_place(goal) =>
            {
                return Err(not_a_thing(goal));
            }
            Action::Inspect { goal } if is_place(goal) => {
                vec![at_place(goal), Fact::new("reported", vec![step()])]
            }
            // Set down what is held once there.
            Action::Place { goal } if is_place(goal) => {
                vec![at_place(goal), Fact::new("hand_empty", vec![])]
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
                    crate::planning::dropoff::choose(&board.world.objects(), o, from, board.radius)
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
            Action::Turn { degrees } | Action::Move { metres: degrees } if !degrees.is_finite() => {
                return Err(MissionError::BadAmount {
                    what: action.summary(),
                });
            }
            // Measured from where the action begins: the step names its anchor.
            Action::Turn { degrees } => {
                vec![Fact::new("turned", vec![step(), Arg::Number(*degrees)])]
            }
            Action::Move { metres } => {
                vec![Fact::new("moved", vec![step(), Arg::Number(*metres)])]
            }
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
                avoid: avoid.clone(),
            });
        }
    }
    if goals.is_empty() {
        return Err(MissionError::Empty);
    }
    Ok(goals)
}

/// `at_place(place, x, y)`: the robot's centre near the place's point (to the centimetre).
fn at_place(goal: &Goal) -> Fact {
    let round = |v: f64| Arg::Number((v * 100.0).round() / 100.0);
    Fact::new(
        "at_place",
        vec![
            Arg::Object(goal.clone()),
            round(goal.position.x),
            round(goal.position.y),
        ],
    )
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
        Action::Navigate { goal, .. } if is_place(goal) => {
            Some(format!("I reached {}.", goal.phrase))
        }
        Action::Navigate { goal, relation, .. } => Some(match relation {
            Relation::At | Relation::Near => format!("I reached {}.", goal.phrase),
            r => format!("I am {} {}.", r.preposition(), goal.phrase),
        }),
        // "turn around" → "I turned around."; "turn 45 degrees to the right" → "I turned 45
        // degrees to the right."
        Action::Turn { .. } => Some(format!(
            "I {}.",
            action.summary().replacen("turn", "turned", 1)
        )),
        // "move forward 5 metres" → "I moved forward 5 metres."; "back up 2 metres" → "I
        // backed up 2 metres."
        Action::Move { metres } => {
            let said = action.summary();
            Some(if *metres < 0.0 {
                format!("I {}.", said.replacen("back up", "backed up", 1))
            } else {
                format!("I {}.", said.replacen("move", "moved", 1))
            })
        }
        Action::Follow { goal } => Some(format!("I stopped following {}.", goal.phrase)),
        Action::Push { goal } => Some(format!("I pushed {}.", goal.phrase)),
        Action::Clear { goal } => Some(format!("I cleared {}.", goal.phrase)),
        Action::PickUp { goal } => Some(format!("I picked up {}.", goal.phrase)),
        Action::Place { goal } => Some(format!("I placed it at {}.", goal.phrase)),
        Action::Wait | Action::Stop => Some("I am holding here.".into()),
        Action::Report | Action::Inspect { .. } | Action::Modify { .. } => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::conditions::Conditions;
    use crate::planning::domain::Library;
    use schemas::common::Pose2;

    #[test]
    fn turns_and_moves_are_told_as_the_operator_said_them() {
        let said = |a: Action| completion_words(&a).expect("words");
        let turn = |degrees| said(Action::Turn { degrees });
        let go = |metres| said(Action::Move { metres });
        assert_eq!(turn(180.0), "I turned around.");
        assert_eq!(turn(-180.0), "I turned around.");
        assert_eq!(turn(90.0), "I turned left.");
        assert_eq!(turn(-90.0), "I turned right.");
        assert_eq!(turn(-45.0), "I turned 45 degrees to the right.");
        assert_eq!(go(5.0), "I moved forward 5 metres.");
        assert_eq!(go(1.0), "I moved forward 1 metre.");
        assert_eq!(go(2.5), "I moved forward 2.5 metres.");
        assert_eq!(go(-2.0), "I backed up 2 metres.");
    }

    #[test]
    fn turns_and_moves_are_goals_of_their_own_step() {
        let lib = Library::shipped().expect("loads");
        let domain = AgentDomain::new(lib.clone(), Platform::Husky);
        let mut board = Board::new(0.45, Conditions::new(&lib.conditions).expect("compiles"));
        board.pose = Some(Pose2::default());
        let mut step = 0;
        let goals = goals_for(
            &[
                Action::Turn { degrees: 180.0 },
                Action::Move { metres: -2.0 },
                Action::Turn { degrees: 180.0 },
            ],
            &domain,
            &board,
            &mut step,
        )
        .expect("a husky turns and moves");
        let facts: Vec<String> = goals.iter().map(|g| g.fact.key()).collect();
        assert_eq!(facts, ["turned(1,180)", "moved(2,-2)", "turned(3,180)"]);
        for bad in [
            Action::Turn { degrees: f64::NAN },
            Action::Move {
                metres: f64::INFINITY,
            },
        ] {
            let err = goals_for(&[bad], &domain, &board, &mut step).expect_err("refused");
            assert!(matches!(err, MissionError::BadAmount { .. }), "{err}");
        }
    }

    #[test]
    fn the_turned_and_moved_conditions_measure_from_the_anchor() {
        let lib = Library::shipped().expect("loads");
        let mut board = Board::new(0.45, Conditions::new(&lib.conditions).expect("compiles"));
        let turned = Fact::new("turned", vec![Arg::Number(7.0), Arg::Number(-90.0)]);
        let moved = Fact::new("moved", vec![Arg::Number(8.0), Arg::Number(3.0)]);
        let check = |board: &mut Board, fact: &Fact| {
            board.begin_tick(std::time::Instant::now());
            board.conditions().eval(fact)
        };
        // Nothing holds before the action begins, wherever the robot is.
        board.pose = Some(Pose2::new(0.0, 0.0, -std::f64::consts::FRAC_PI_2));
        assert_eq!(check(&mut board, &turned), Ok(false));
        board.pose = Some(Pose2::new(1.0, 1.0, 3.0));
        assert_eq!(board.anchor(7.0), board.pose);
        assert_eq!(check(&mut board, &turned), Ok(false));
        // 3.0 − 90° is about 1.43: 4° off holds, 6° off does not.
        let right = 3.0 - std::f64::consts::FRAC_PI_2;
        board.pose = Some(Pose2::new(1.0, 1.0, right + 4f64.to_radians()));
        assert_eq!(check(&mut board, &turned), Ok(true));
        board.pose = Some(Pose2::new(1.0, 1.0, right - 6f64.to_radians()));
        assert_eq!(check(&mut board, &turned), Ok(false));
        // The anchor stays where it was fixed.
        assert_eq!(board.anchor(7.0), Some(Pose2::new(1.0, 1.0, 3.0)));

        // Facing −x, 3 m ahead is at x = -2; a little aside still counts, 0.2 m short not.
        board.pose = Some(Pose2::new(1.0, 0.0, std::f64::consts::PI));
        board.anchor(8.0);
        board.pose = Some(Pose2::new(-1.9, 0.3, 3.0));
        assert_eq!(check(&mut board, &moved), Ok(true));
        board.pose = Some(Pose2::new(-1.8, 0.0, 3.0));
        assert_eq!(check(&mut board, &moved), Ok(false));
        board.pose = Some(Pose2::new(4.0, 0.0, 3.0));
        assert_eq!(
            check(&mut board, &moved),
            Ok(false),
            "3 m behind is not ahead"
        );
        board.reset_mission();
        assert_eq!(
            check(&mut board, &moved),
            Ok(false),
            "a new mission, no anchor"
        );
    }
}
