//! What the navigation behavior does for one goal, tick by tick, without I/O: plan on the
//! grid built from the world mirror, track the path, replan when stuck, follow a person,
//! hold. The server in [`super::navigation`] feeds it odometry and the world, and carries out
//! its twist.

use std::time::{Duration, Instant};

use schemas::behavior::{BehaviorGoal, NavMode};
use schemas::common::{Pose2, Twist2, Vec2};
use schemas::mission::Goal;
use schemas::world::Geometry;

use crate::control::Tracker;
use crate::grid::{Grid, approach_point, distance_to_object};
use crate::mirror::WorldMirror;
use crate::mission::{ARRIVE_AT_POINT, PLANNING_MARGIN};
use crate::planner::plan;

/// What the behavior knows this tick.
pub struct NavInput<'a> {
    pub now: Instant,
    pub pose: Option<Pose2>,
    pub speed: f64,
    pub world: &'a WorldMirror,
    pub radius: f64,
    pub tracker: Tracker,
}

/// What one tick decided.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    Drive {
        twist: Twist2,
        remaining: Option<f64>,
    },
    Succeeded(String),
    Aborted(String),
}

const WAIT_FOR_ODOMETRY: Duration = Duration::from_secs(5);
const WAIT_FOR_WORLD: Duration = Duration::from_secs(3);
const STUCK_AFTER: Duration = Duration::from_secs(8);
const MAX_REPLANS: u32 = 3;
/// A followed person who has not moved this much for [`STILL_FOR`] has stopped.
const STILL_WITHIN: f64 = 0.3;
const STILL_FOR: Duration = Duration::from_secs(4);
const LOST_AFTER: Duration = Duration::from_secs(10);

/// Speed factor of a navigation mode. Covert driving is slower and quieter; the learned
/// covert planner of the navigation stack also changes the route.
fn speed_factor(mode: NavMode) -> f64 {
    match mode {
        NavMode::Normal | NavMode::Fast => 1.0,
        NavMode::Covert => 0.6,
        NavMode::Slow => 0.5,
    }
}

/// Where the drive is going.
#[derive(Debug, Clone)]
enum Target {
    /// Up to an object's surface.
    Object {
        goal: Goal,
        clearance: f64,
    },
    /// To a fixed point beside the goal.
    Point {
        goal: Goal,
        point: Vec2,
    },
    Follow {
        goal: Goal,
        distance: f64,
    },
    Hold,
}

/// One navigation goal in progress.
pub struct Drive {
    target: Target,
    mode: NavMode,
    path: Option<Vec<Vec2>>,
    started: Option<Instant>,
    progress: Option<(f64, Instant)>,
    replans: u32,
    /// For following: where the person was and since when they have been there.
    still: Option<(Vec2, Instant)>,
    last_seen: Option<Instant>,
}

impl Drive {
    /// A drive for a navigation goal; `None` for goals of other servers.
    pub fn new(goal: &BehaviorGoal) -> Option<Self> {
        let (target, mode) = match goal {
            BehaviorGoal::Approach {
                goal,
                clearance,
                mode,
            } => (
                Target::Object {
                    goal: goal.clone(),
                    clearance: *clearance,
                },
                *mode,
            ),
            BehaviorGoal::DriveTo { goal, point, mode } => (
                Target::Point {
                    goal: goal.clone(),
                    point: *point,
                },
                *mode,
            ),
            BehaviorGoal::Follow { goal, distance } => (
                Target::Follow {
                    goal: goal.clone(),
                    distance: *distance,
                },
                NavMode::Normal,
            ),
            BehaviorGoal::Hold => (Target::Hold, NavMode::Normal),
            _ => return None,
        };
        Some(Self {
            target,
            mode,
            path: None,
            started: None,
            progress: None,
            replans: 0,
            still: None,
            last_seen: None,
        })
    }

    /// The path being followed, for the robot's state and the operator's map.
    pub fn path(&self) -> &[Vec2] {
        self.path.as_deref().unwrap_or(&[])
    }

    fn goal(&self) -> Option<&Goal> {
        match &self.target {
            Target::Object { goal, .. }
            | Target::Point { goal, .. }
            | Target::Follow { goal, .. } => Some(goal),
            Target::Hold => None,
        }
    }

    fn phrase(&self) -> String {
        self.goal()
            .map_or_else(|| "here".into(), |g| g.phrase.clone())
    }

    fn abort(&mut self, why: &str) -> Step {
        self.path = None;
        Step::Aborted(format!("I could not reach {}: {why}.", self.phrase()))
    }

    pub fn step(&mut self, input: &NavInput<'_>) -> Step {
        let started = *self.started.get_or_insert(input.now);
        if let Target::Hold = self.target {
            return if input.speed <= 0.05 {
                Step::Succeeded("I am holding here.".into())
            } else {
                Step::Drive {
                    twist: Twist2::default(),
                    remaining: None,
                }
            };
        }
        let Some(pose) = input.pose else {
            if input.now.duration_since(started) > WAIT_FOR_ODOMETRY {
                return self.abort("I have no odometry");
            }
            return idle();
        };
        if !input.world.is_ready() && input.now.duration_since(started) < WAIT_FOR_WORLD {
            return idle();
        }
        if let Target::Follow { .. } = self.target {
            return self.follow(input, pose);
        }
        let (distance, arrived) = self.distance(input, pose);
        if arrived {
            self.path = None;
            return Step::Succeeded(String::new());
        }
        let (best, since) = *self.progress.get_or_insert((distance, input.now));
        if distance < best - 0.3 {
            self.progress = Some((distance, input.now));
        } else if input.now.duration_since(since) > STUCK_AFTER {
            self.replans += 1;
            tracing::debug!(goal = %self.phrase(), ?pose, distance, "no progress; replanning");
            if self.replans > MAX_REPLANS {
                return self.abort("I am stuck");
            }
            self.path = None;
            self.progress = Some((distance, input.now));
        }
        if self.path.is_none()
            && let Err(why) = self.plan(input, pose)
        {
            return self.abort(&why);
        }
        self.track(input, pose, Some(distance))
    }

    fn track(&self, input: &NavInput<'_>, pose: Pose2, remaining: Option<f64>) -> Step {
        let mut tracker = input.tracker;
        tracker.max_speed *= speed_factor(self.mode);
        Step::Drive {
            twist: tracker.command(pose, self.path()),
            remaining,
        }
    }

    /// Distance still to go, and whether the goal is reached.
    fn distance(&self, input: &NavInput<'_>, pose: Pose2) -> (f64, bool) {
        match &self.target {
            Target::Point { point, .. } => {
                let d = pose.position().distance(*point);
                (d, d <= ARRIVE_AT_POINT)
            }
            Target::Object { goal, clearance } => {
                let object = input.world.get(goal.object);
                let d = match object {
                    Some(o) => distance_to_object(o, pose.position()),
                    None => goal.position.distance(pose.position()),
                };
                let threshold = match object.map(|o| &o.geometry) {
                    Some(Geometry::Box { .. }) | Some(Geometry::Polygon(_)) => {
                        input.radius + clearance
                    }
                    _ => ARRIVE_AT_POINT,
                };
                (d, d <= threshold)
            }
            _ => (0.0, true),
        }
    }

    fn plan(&mut self, input: &NavInput<'_>, pose: Pose2) -> Result<(), String> {
        let objects = input.world.objects();
        let (goal_point, ignore, stop_short) = match &self.target {
            Target::Point { point, .. } => (*point, None, 0.0),
            Target::Object { goal, clearance } => {
                let object = input.world.get(goal.object);
                let point = object.map_or(goal.position, |o| approach_point(o, pose.position()));
                let is_region = object.is_some_and(|o| matches!(o.geometry, Geometry::Polygon(_)));
                // Driving to an object, its body is the destination; a region stays an
                // obstacle, so the path already ends outside it.
                let extent = match object.map(|o| &o.geometry) {
                    Some(Geometry::Box { length, width }) => length.max(*width) / 2.0,
                    _ => 0.0,
                };
                let threshold = match object.map(|o| &o.geometry) {
                    Some(Geometry::Box { .. }) => input.radius + clearance,
                    _ => ARRIVE_AT_POINT,
                };
                let short = if is_region {
                    0.0
                } else {
                    (extent + threshold - 0.15).max(0.0)
                };
                (point, (!is_region).then_some(goal.object), short)
            }
            Target::Follow { .. } | Target::Hold => return Ok(()),
        };
        let grid = Grid::build(
            &objects,
            ignore,
            input.radius + PLANNING_MARGIN,
            &[pose.position(), goal_point],
        );
        let mut path = plan(&grid, pose.position(), goal_point).map_err(|e| e.to_string())?;
        trim_end(&mut path, stop_short);
        tracing::debug!(goal = %self.phrase(), ?pose, ?path, "planned");
        self.path = Some(path);
        Ok(())
    }

    fn follow(&mut self, input: &NavInput<'_>, pose: Pose2) -> Step {
        let Target::Follow { goal, distance } = self.target.clone() else {
            return idle();
        };
        let Some(person) = input.world.get(goal.object).map(|o| o.pose.position()) else {
            let lost = *self.last_seen.get_or_insert(input.now);
            if input.now.duration_since(lost) > LOST_AFTER {
                return Step::Aborted(format!("I lost sight of {}.", goal.phrase));
            }
            return idle();
        };
        self.last_seen = Some(input.now);
        let gap = pose.position().distance(person);
        match self.still {
            Some((at, since)) if at.distance(person) <= STILL_WITHIN => {
                if input.now.duration_since(since) >= STILL_FOR && gap <= distance + 1.0 {
                    self.path = None;
                    return Step::Succeeded(format!(
                        "I followed {}; they have stopped.",
                        goal.phrase
                    ));
                }
            }
            _ => self.still = Some((person, input.now)),
        }
        if gap <= distance {
            self.path = None;
            return Step::Drive {
                twist: Twist2::default(),
                remaining: Some(0.0),
            };
        }
        // Aim at the point `distance` short of the person on the line from the robot.
        let f = (gap - distance) / gap.max(1e-6);
        let p = pose.position();
        let target = Vec2::new(p.x + f * (person.x - p.x), p.y + f * (person.y - p.y));
        let grid = Grid::build(
            &input.world.objects(),
            Some(goal.object),
            input.radius + PLANNING_MARGIN,
            &[p, target],
        );
        match plan(&grid, p, target) {
            Ok(path) => self.path = Some(path),
            Err(e) => return Step::Aborted(format!("I could not follow {}: {e}.", goal.phrase)),
        }
        self.track(input, pose, Some(gap - distance))
    }
}

fn idle() -> Step {
    Step::Drive {
        twist: Twist2::default(),
        remaining: None,
    }
}

/// Shortens `path` by `by` metres at its end, keeping at least its first point.
pub fn trim_end(path: &mut Vec<Vec2>, by: f64) {
    let mut left = by;
    while path.len() >= 2 && left > 0.0 {
        let n = path.len();
        let (a, b) = (path[n - 2], path[n - 1]);
        let seg = a.distance(b);
        if seg > left {
            let f = (seg - left) / seg;
            path[n - 1] = Vec2::new(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y));
            return;
        }
        left -= seg;
        path.pop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use uuid::Uuid;

    fn goal(x: f64, y: f64) -> Goal {
        Goal {
            object: Uuid::new_v4(),
            phrase: "the cone".into(),
            object_type: "cone".into(),
            position: Vec2::new(x, y),
        }
    }

    fn world() -> WorldMirror {
        let mut w = WorldMirror::default();
        w.apply_snapshot(schemas::world::WorldSnapshot {
            revision: 0,
            objects: vec![],
        });
        w
    }

    fn input<'a>(world: &'a WorldMirror, pose: Option<Pose2>, now: Instant) -> NavInput<'a> {
        NavInput {
            now,
            pose,
            speed: 0.0,
            world,
            radius: 0.45,
            tracker: Tracker {
                lookahead: 0.8,
                max_speed: 1.0,
                max_turn_rate: 1.5,
            },
        }
    }

    #[test]
    fn paths_are_trimmed_short_of_the_goal() {
        let mut path = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(4.0, 0.0),
            Vec2::new(4.0, 0.5),
        ];
        trim_end(&mut path, 1.0);
        assert_eq!(path, vec![Vec2::new(0.0, 0.0), Vec2::new(3.5, 0.0)]);
    }

    #[test]
    fn a_drive_moves_towards_the_goal_and_succeeds_there() {
        let w = world();
        let mut drive = Drive::new(&BehaviorGoal::Approach {
            goal: goal(5.0, 0.0),
            clearance: 0.3,
            mode: NavMode::Normal,
        })
        .expect("navigation goal");
        let now = Instant::now();
        let Step::Drive { twist, .. } = drive.step(&input(&w, Some(Pose2::default()), now)) else {
            panic!("drives")
        };
        assert!(twist.v > 0.0);
        assert!(!drive.path().is_empty());
        let at = drive.step(&input(&w, Some(Pose2::new(4.8, 0.0, 0.0)), now));
        assert_eq!(at, Step::Succeeded(String::new()));
    }

    #[test]
    fn covert_mode_drives_slower() {
        let w = world();
        let now = Instant::now();
        let speed = |mode| {
            let mut d = Drive::new(&BehaviorGoal::Approach {
                goal: goal(20.0, 0.0),
                clearance: 0.3,
                mode,
            })
            .expect("navigation goal");
            match d.step(&input(&w, Some(Pose2::default()), now)) {
                Step::Drive { twist, .. } => twist.v,
                other => panic!("{other:?}"),
            }
        };
        assert!(speed(NavMode::Covert) < speed(NavMode::Normal));
    }

    #[test]
    fn without_odometry_the_drive_aborts_in_words() {
        let w = world();
        let mut drive = Drive::new(&BehaviorGoal::Approach {
            goal: goal(5.0, 0.0),
            clearance: 0.3,
            mode: NavMode::Normal,
        })
        .expect("navigation goal");
        let now = Instant::now();
        assert!(matches!(
            drive.step(&input(&w, None, now)),
            Step::Drive { .. }
        ));
        let Step::Aborted(why) = drive.step(&input(&w, None, now + Duration::from_secs(6))) else {
            panic!("aborts")
        };
        assert!(why.contains("no odometry"), "{why}");
    }
}
