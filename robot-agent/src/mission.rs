//! From grounded action symbols to a behavior tree, and the leaves that run it.
//!
//! Each action becomes a goal condition guarding the action that achieves it,
//! `Fallback[ at(goal)?, GoTo(goal) ]`, and the actions form a sequence with memory, the
//! shape PA-BT expansion produces (paper §3.3.1, Figure 6). The mission-planning issue
//! replaces this fixed expansion with the planner.

use std::collections::{HashSet, VecDeque};
use std::time::{Duration, Instant};

use schemas::common::{Capability, Pose2, Twist2, Vec2};
use schemas::mission::{Action, Goal, Relation};
use schemas::sim::Detections;
use schemas::world::Geometry;

use crate::bt::{Behavior, Condition, Node, Status};
use crate::control::Tracker;
use crate::describe::describe;
use crate::grid::{Grid, approach_point, distance_to_object};
use crate::mirror::WorldMirror;
use crate::planner::plan;

/// Gap between the robot's body and an object's surface that counts as "at" the object, m.
pub const ARRIVE_CLEARANCE: f64 = 0.3;
/// Clearance kept from obstacles when planning, beyond the robot's radius, m. Perceived
/// footprints carry no heading, so a rotated box reaches a little beyond its grid cells.
pub const PLANNING_MARGIN: f64 = 0.2;
/// How close the robot's centre must come to a place without a body (a waypoint), m.
pub const ARRIVE_AT_POINT: f64 = 0.4;

/// What the robot knows and what the tree asks it to do, for one tick.
pub struct MissionCtx {
    pub now: Instant,
    pub pose: Option<Pose2>,
    pub blocked: bool,
    pub world: WorldMirror,
    /// Recent camera frames, newest last.
    pub frames: VecDeque<Detections>,
    pub radius: f64,
    pub tracker: Tracker,
    // Outputs of the tick.
    /// Velocity to command; `None` leaves the base alone (its watchdog stops it).
    pub drive: Option<Twist2>,
    /// Sentences for the operator.
    pub said: Vec<String>,
    pub path: Vec<Vec2>,
    pub reported: HashSet<usize>,
}

impl MissionCtx {
    pub fn new(radius: f64, tracker: Tracker) -> Self {
        Self {
            now: Instant::now(),
            pose: None,
            blocked: false,
            world: WorldMirror::default(),
            frames: VecDeque::new(),
            radius,
            tracker,
            drive: None,
            said: Vec::new(),
            path: Vec::new(),
            reported: HashSet::new(),
        }
    }

    /// Distance from the robot to the goal's surface, using the world model's latest
    /// estimate of the goal and falling back to where it was when grounded.
    fn distance_to(&self, goal: &Goal) -> Option<f64> {
        let pose = self.pose?;
        Some(match self.world.get(goal.object) {
            Some(o) => distance_to_object(o, pose.position()),
            None => goal.position.distance(pose.position()),
        })
    }

    /// Whether the robot is at the goal: close to its surface, or on a bodiless place.
    fn is_at(&self, goal: &Goal) -> bool {
        let Some(d) = self.distance_to(goal) else {
            return false;
        };
        d <= self.arrive_threshold(goal)
    }

    fn arrive_threshold(&self, goal: &Goal) -> f64 {
        match self.world.get(goal.object).map(|o| &o.geometry) {
            Some(Geometry::Box { .. }) | Some(Geometry::Polygon(_)) => {
                self.radius + ARRIVE_CLEARANCE
            }
            _ => ARRIVE_AT_POINT,
        }
    }

    /// How far from the goal's centre the path should end: inside the arrival zone, short of
    /// the goal's body.
    fn stop_short(&self, goal: &Goal) -> f64 {
        let extent = match self.world.get(goal.object).map(|o| &o.geometry) {
            Some(Geometry::Box { length, width }) => length.max(*width) / 2.0,
            // A region stays in the grid, so the path already ends outside it.
            Some(Geometry::Polygon(_)) => return 0.0,
            _ => 0.0,
        };
        (extent + self.arrive_threshold(goal) - 0.15).max(0.0)
    }

    /// Where to drive for `goal`, seen from `from`.
    fn goal_position(&self, goal: &Goal, from: Vec2) -> Vec2 {
        self.world
            .get(goal.object)
            .map_or(goal.position, |o| approach_point(o, from))
    }

    /// For a relation other than "at": the place on that side of the goal, as seen from the
    /// robot now ("behind" is the far side).
    pub fn approach_point(&self, goal: &Goal, relation: Relation) -> Option<Vec2> {
        let pose = self.pose?;
        let centre = self
            .world
            .get(goal.object)
            .map_or(goal.position, |o| o.pose.position());
        let extent = match self.world.get(goal.object).map(|o| &o.geometry) {
            Some(Geometry::Box { length, width }) => length.hypot(*width) / 2.0,
            _ => 0.0,
        };
        let (dx, dy) = (centre.x - pose.x, centre.y - pose.y);
        let len = dx.hypot(dy).max(1e-6);
        let (ux, uy) = (dx / len, dy / len);
        let d = extent + self.radius + 0.6;
        let (ox, oy) = match relation {
            Relation::At | Relation::Near => return None,
            Relation::Behind => (ux, uy),
            Relation::InFrontOf => (-ux, -uy),
            Relation::LeftOf => (-uy, ux),
            Relation::RightOf => (uy, -ux),
        };
        Some(Vec2::new(centre.x + ox * d, centre.y + oy * d))
    }

    /// Whether the goal is a region the robot must stay out of (a building), rather than an
    /// object it may plan right up to.
    fn goal_is_region(&self, goal: &Goal) -> bool {
        self.world
            .get(goal.object)
            .is_some_and(|o| matches!(o.geometry, Geometry::Polygon(_)))
    }
}

/// Why a mission cannot be accepted at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    #[error("I can't {what}: this platform has no {capability:?} capability")]
    Incapable {
        what: String,
        capability: Capability,
    },
    #[error("I can't {0} yet")]
    Unsupported(String),
    #[error("the mission has no actions")]
    Empty,
}

/// What the action is, in words, for replies.
pub fn action_words(a: &Action) -> String {
    a.summary()
}

/// What the robot says when step `action` of a mission is done, unless the step spoke itself.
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

/// Builds the tree for `actions`, refusing what the platform cannot do.
pub fn build(
    actions: &[Action],
    capabilities: &[Capability],
    ctx: &MissionCtx,
) -> Result<Node<MissionCtx>, MissionError> {
    if actions.is_empty() {
        return Err(MissionError::Empty);
    }
    let mut steps = Vec::new();
    for (i, action) in actions.iter().enumerate() {
        let needed = action.required_capability();
        if !capabilities.contains(&needed) {
            return Err(MissionError::Incapable {
                what: action_words(action),
                capability: needed,
            });
        }
        steps.push(match action {
            Action::Navigate { goal, relation, .. } => {
                go_to(goal, ctx.approach_point(goal, *relation))
            }
            Action::Report => report(i),
            // Inspecting is going up to the object and describing what is there.
            Action::Inspect { goal } => Node::sequence(vec![go_to(goal, None), report(i)]),
            Action::Wait | Action::Stop => Node::leaf(Hold),
            other => return Err(MissionError::Unsupported(action_words(other))),
        });
    }
    Ok(Node::sequence(steps))
}

fn go_to(goal: &Goal, point: Option<Vec2>) -> Node<MissionCtx> {
    let g = goal.clone();
    Node::fallback(vec![
        Node::leaf(Condition::new(
            format!("at({})", goal.phrase),
            move |c: &MissionCtx| match point {
                Some(p) => c
                    .pose
                    .is_some_and(|pose| pose.position().distance(p) <= ARRIVE_AT_POINT),
                None => c.is_at(&g),
            },
        )),
        Node::leaf(GoTo::new(goal.clone(), point)),
    ])
}

fn report(step: usize) -> Node<MissionCtx> {
    Node::fallback(vec![
        Node::leaf(Condition::new("reported", move |c: &MissionCtx| {
            c.reported.contains(&step)
        })),
        Node::leaf(Report { step }),
    ])
}

/// Stops the base and holds position ("wait", "stop").
pub struct Hold;

impl Behavior<MissionCtx> for Hold {
    fn tick(&mut self, ctx: &mut MissionCtx) -> Status {
        ctx.drive = Some(Twist2::default());
        Status::Success
    }

    fn name(&self) -> String {
        "hold".into()
    }
}

/// Drives to a goal object: plans on the grid from the world mirror, tracks the path,
/// replans when stuck, gives up after repeated failures.
pub struct GoTo {
    goal: Goal,
    /// A place relative to the goal ("behind it") to drive to instead of the goal itself.
    point: Option<Vec2>,
    path: Option<Vec<Vec2>>,
    started: Option<Instant>,
    /// Best distance so far and when it was reached, to notice being stuck.
    progress: Option<(f64, Instant)>,
    replans: u32,
}

const WAIT_FOR_ODOMETRY: Duration = Duration::from_secs(5);
const WAIT_FOR_WORLD: Duration = Duration::from_secs(3);
const STUCK_AFTER: Duration = Duration::from_secs(8);
const MAX_REPLANS: u32 = 3;

impl GoTo {
    pub fn new(goal: Goal, point: Option<Vec2>) -> Self {
        Self {
            goal,
            point,
            path: None,
            started: None,
            progress: None,
            replans: 0,
        }
    }

    fn fail(&mut self, ctx: &mut MissionCtx, why: String) -> Status {
        ctx.said
            .push(format!("I could not reach {}: {why}.", self.goal.phrase));
        self.halt(ctx);
        Status::Failure
    }
}

impl Behavior<MissionCtx> for GoTo {
    fn tick(&mut self, ctx: &mut MissionCtx) -> Status {
        let started = *self.started.get_or_insert(ctx.now);
        let Some(pose) = ctx.pose else {
            if ctx.now.duration_since(started) > WAIT_FOR_ODOMETRY {
                return self.fail(ctx, "I have no odometry".into());
            }
            return Status::Running;
        };
        if !ctx.world.is_ready() && ctx.now.duration_since(started) < WAIT_FOR_WORLD {
            return Status::Running;
        }
        let distance = match self.point {
            Some(p) => pose.position().distance(p),
            None => ctx.distance_to(&self.goal).unwrap_or(f64::INFINITY),
        };
        let arrived = match self.point {
            Some(p) => pose.position().distance(p) <= ARRIVE_AT_POINT,
            None => ctx.is_at(&self.goal),
        };
        if arrived {
            ctx.drive = Some(Twist2::default());
            ctx.path.clear();
            self.path = None;
            return Status::Success;
        }
        let (best, since) = *self.progress.get_or_insert((distance, ctx.now));
        if distance < best - 0.3 {
            self.progress = Some((distance, ctx.now));
        } else if ctx.now.duration_since(since) > STUCK_AFTER {
            self.replans += 1;
            tracing::debug!(goal = %self.goal.phrase, ?pose, distance, blocked = ctx.blocked, "no progress; replanning");
            if self.replans > MAX_REPLANS {
                return self.fail(ctx, "I am stuck".into());
            }
            self.path = None;
            self.progress = Some((distance, ctx.now));
        }
        if self.path.is_none() {
            let objects = ctx.world.objects();
            let goal = self
                .point
                .unwrap_or_else(|| ctx.goal_position(&self.goal, pose.position()));
            // Driving to the goal itself, its body is the destination; driving around it, an obstacle.
            let ignore = (self.point.is_none() && !ctx.goal_is_region(&self.goal))
                .then_some(self.goal.object);
            let grid = Grid::build(
                &objects,
                ignore,
                ctx.radius + PLANNING_MARGIN,
                &[pose.position(), goal],
            );
            match plan(&grid, pose.position(), goal) {
                Ok(mut path) => {
                    if self.point.is_none() {
                        trim_end(&mut path, ctx.stop_short(&self.goal));
                    }
                    tracing::debug!(goal = %self.goal.phrase, ?pose, ?path, "planned");
                    ctx.path = path.clone();
                    self.path = Some(path);
                }
                Err(e) => return self.fail(ctx, e.to_string()),
            }
        }
        if let Some(path) = &self.path {
            ctx.drive = Some(ctx.tracker.command(pose, path));
        }
        Status::Running
    }

    fn halt(&mut self, ctx: &mut MissionCtx) {
        ctx.drive = Some(Twist2::default());
        ctx.path.clear();
        self.path = None;
        self.started = None;
        self.progress = None;
    }

    fn name(&self) -> String {
        format!("goto({})", self.goal.phrase)
    }
}

/// Shortens `path` by `by` metres at its end, keeping at least its first point.
fn trim_end(path: &mut Vec<Vec2>, by: f64) {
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

/// Describes the scene and marks the report done.
pub struct Report {
    step: usize,
}

impl Behavior<MissionCtx> for Report {
    fn tick(&mut self, ctx: &mut MissionCtx) -> Status {
        let pose = ctx.pose.unwrap_or_default();
        let frames: Vec<Detections> = ctx.frames.iter().cloned().collect();
        ctx.said.push(describe(&frames, pose));
        ctx.reported.insert(self.step);
        Status::Success
    }

    fn name(&self) -> String {
        "report".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::mission::Relation;
    use uuid::Uuid;

    fn goal(x: f64, y: f64) -> Goal {
        Goal {
            object: Uuid::new_v4(),
            phrase: "the cone".into(),
            object_type: "cone".into(),
            position: Vec2::new(x, y),
        }
    }

    fn navigate(x: f64, y: f64) -> Action {
        Action::Navigate {
            goal: goal(x, y),
            relation: Relation::At,
            modifiers: vec![],
        }
    }

    fn ctx() -> MissionCtx {
        let mut c = MissionCtx::new(
            0.45,
            Tracker {
                lookahead: 0.8,
                max_speed: 1.0,
                max_turn_rate: 1.5,
            },
        );
        c.world.apply_snapshot(schemas::world::WorldSnapshot {
            revision: 0,
            objects: vec![],
        });
        c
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
    fn a_platform_without_the_capability_refuses() {
        let push = Action::Push {
            goal: goal(1.0, 0.0),
        };
        let err = build(&[push], &[Capability::Drive, Capability::Camera], &ctx())
            .err()
            .expect("refused");
        assert!(err.to_string().contains("push the cone"), "{err}");
    }

    #[test]
    fn navigation_drives_until_the_goal_condition_holds() {
        let mut tree = build(
            &[navigate(5.0, 0.0), Action::Report],
            &[Capability::Drive, Capability::Camera],
            &ctx(),
        )
        .expect("ok");
        let mut c = ctx();
        c.pose = Some(Pose2::default());
        assert_eq!(tree.tick(&mut c), Status::Running);
        let drive = c.drive.expect("drives");
        assert!(drive.v > 0.0);
        // Teleport next to the goal: the condition holds, the report runs, the mission ends.
        c.pose = Some(Pose2::new(4.8, 0.0, 0.0));
        c.said.clear();
        assert_eq!(tree.tick(&mut c), Status::Success);
        assert_eq!(c.said.len(), 1, "{:?}", c.said);
        assert!(
            c.said[0].starts_with("I don't see"),
            "the report: {:?}",
            c.said
        );
    }

    #[test]
    fn without_odometry_the_mission_fails_in_words() {
        let mut tree = build(&[navigate(5.0, 0.0)], &[Capability::Drive], &ctx()).expect("ok");
        let mut c = ctx();
        c.now = Instant::now();
        assert_eq!(tree.tick(&mut c), Status::Running);
        c.now += Duration::from_secs(6);
        assert_eq!(tree.tick(&mut c), Status::Failure);
        assert!(c.said.last().is_some_and(|s| s.contains("no odometry")));
    }
}
