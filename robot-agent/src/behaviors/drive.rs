//! What the navigation behavior does for one goal, tick by tick, without I/O: plan on the
//! grid built from the world mirror, track the path, replan when stuck, follow a person,
//! hold. The server in [`super::navigation`] feeds it odometry and the world, and carries out
//! its twist.

use std::time::{Duration, Instant};

use schemas::behavior::{BehaviorGoal, NavMode};
use schemas::common::{PlatformLimits, Pose2, Twist2, Vec2};
use schemas::mission::Goal;
use schemas::world::Geometry;

use std::sync::Arc;

use crate::arastar::{AraStar, Costmap};
use crate::control::Tracker;
use crate::covert::{CovertWeights, covert_costmap};
use crate::field::DistanceField;
use crate::grid::{Grid, approach_point, distance_to_object};
use crate::lattice::Lattice;
use crate::mission::{ARRIVE_AT_POINT, PLANNING_MARGIN};
use crate::mpc::{Mpc, MpcConfig};
use crate::planner::plan;
use fleet_net::mirror::WorldMirror;

/// What the behavior knows this tick.
pub struct NavInput<'a> {
    pub now: Instant,
    pub pose: Option<Pose2>,
    /// The base's measured velocity.
    pub twist: Twist2,
    pub world: &'a WorldMirror,
    pub limits: PlatformLimits,
    pub lattice: &'a Arc<Lattice>,
    /// Obstacles the robot's own scans found near it (centres of occupied cells).
    pub occupied: &'a [Vec2],
    /// The learned covert planner's weights, for `NavMode::Covert`.
    pub covert: &'a CovertWeights,
    /// The object in the gripper, carried with the robot: not an obstacle.
    pub held: Option<uuid::Uuid>,
}

impl NavInput<'_> {
    fn speed(&self) -> f64 {
        self.twist.v.abs()
    }

    fn radius(&self) -> f64 {
        self.limits.radius
    }

    /// The world model's objects, without the one the robot carries.
    fn objects(&self) -> Vec<schemas::world::WorldObject> {
        let mut objects = self.world.objects();
        objects.retain(|o| Some(o.id) != self.held);
        objects
    }

    fn tracker(&self) -> Tracker {
        Tracker {
            lookahead: 0.8,
            max_speed: self.limits.max_speed,
            max_turn_rate: self.limits.max_turn_rate,
        }
    }
}

/// Time the lattice search may take to improve its first solution, per plan.
const SEARCH_BUDGET: Duration = Duration::from_millis(40);
/// Off the path by more than this, the robot takes a new path from where it is.
const OFF_PATH: f64 = 1.0;
/// How often a changed world is checked against the path.
const CHECK_EVERY: Duration = Duration::from_millis(500);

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

/// Which path a progress measure was taken along: a new path starts a new measure.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PathKey {
    len: usize,
    first: Vec2,
    last: Vec2,
}

impl PathKey {
    fn of(path: &[Vec2]) -> PathKey {
        PathKey {
            len: path.len(),
            first: path.first().copied().unwrap_or_default(),
            last: path.last().copied().unwrap_or_default(),
        }
    }
}

/// How far is left along `path` from the point of it nearest to `p`.
fn remaining_along(path: &[Vec2], p: Vec2) -> f64 {
    let Some(last) = path.last() else { return 0.0 };
    if path.len() < 2 {
        return p.distance(*last);
    }
    let (mut best, mut at) = (f64::INFINITY, 0.0);
    let mut from_start = 0.0;
    for w in path.windows(2) {
        let q = crate::grid::closest_on_segment(p, w[0], w[1]);
        let d = q.distance(p);
        if d < best {
            best = d;
            at = from_start + w[0].distance(q);
        }
        from_start += w[0].distance(w[1]);
    }
    from_start - at
}

/// One navigation goal in progress.
pub struct Drive {
    target: Target,
    mode: NavMode,
    path: Option<Vec<Vec2>>,
    started: Option<Instant>,
    /// The least distance still to go so far, when it was reached, and along which path:
    /// progress is measured along the path being followed, so a path that must first swing
    /// away from the goal (a turn wider than the robot can make on the spot) is progress.
    progress: Option<(f64, Instant, Option<PathKey>)>,
    replans: u32,
    /// For following: where the person was and since when they have been there.
    still: Option<(Vec2, Instant)>,
    last_seen: Option<Instant>,
    /// The lattice search of the current plan, kept for reuse, with what it was planned for.
    search: Option<(AraStar, PlanSpec)>,
    field: Option<DistanceField>,
    mpc: Option<Mpc>,
    /// The world revision the path was last checked against, and when.
    checked: Option<(Option<u64>, Instant)>,
}

/// What a plan was made for: rebuilding the grid the same way shows whether it changed.
#[derive(Debug, Clone)]
struct PlanSpec {
    goal: Vec2,
    ignore: Option<uuid::Uuid>,
    /// How far short of the goal point the path ends, about: the space kept clear of scans.
    stop_short: f64,
    /// Driving up to an object: the path ends at the first point this close to its surface.
    reach: Option<f64>,
    /// The goal point's cell was blocked: the search goes to the nearest free cell instead,
    /// as near to the goal as the robot can get.
    snapped: bool,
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
            search: None,
            field: None,
            mpc: None,
            checked: None,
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
            return if input.speed() <= 0.05 {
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
            // At an object, face it: the camera and the arm look ahead.
            if let Some(turn) = self.facing_turn(input, pose) {
                return Step::Drive {
                    twist: Twist2 { v: 0.0, w: turn },
                    remaining: Some(0.0),
                };
            }
            return Step::Succeeded(String::new());
        }
        let key = self.path.as_deref().map(PathKey::of);
        let to_go = match &self.path {
            Some(path) => remaining_along(path, pose.position()),
            None => distance,
        };
        if self.progress.is_none_or(|(_, _, k)| k != key) {
            self.progress = Some((to_go, input.now, key));
        }
        let (best, since, _) = self.progress.unwrap_or((to_go, input.now, key));
        if to_go < best - 0.3 {
            self.progress = Some((to_go, input.now, key));
        } else if input.now.duration_since(since) > STUCK_AFTER {
            self.replans += 1;
            tracing::debug!(goal = %self.phrase(), ?pose, distance, "no progress; replanning");
            if self.replans > MAX_REPLANS {
                return self.abort("I am stuck");
            }
            self.path = None;
            self.progress = None;
        }
        self.check_path(input, pose);
        if self.path.is_none()
            && let Err(why) = self.plan(input, pose)
        {
            return self.abort(&why);
        }
        self.track(input, pose, Some(distance))
    }

    /// Drops the path when the robot left it (taking a new one from the search if it already
    /// reached where the robot is) or when a new obstacle in the world model blocks it.
    fn check_path(&mut self, input: &NavInput<'_>, pose: Pose2) {
        let Some(path) = &self.path else { return };
        let off = match path.as_slice() {
            [only] => only.distance(pose.position()),
            _ => path
                .windows(2)
                .map(|w| {
                    crate::grid::closest_on_segment(pose.position(), w[0], w[1])
                        .distance(pose.position())
                })
                .fold(f64::INFINITY, f64::min),
        };
        if off > OFF_PATH {
            let reused = self.search.as_ref().and_then(|(search, spec)| {
                search.path_from(pose).map(|p| {
                    let mut path: Vec<Vec2> = p.iter().map(|q| q.position()).collect();
                    end_path(&mut path, spec, input);
                    path
                })
            });
            // A path of one point leads nowhere: plan afresh from here.
            let reused = reused.filter(|p| p.len() >= 2);
            tracing::debug!(goal = %self.phrase(), off, reused = reused.is_some(), "off the path");
            self.path = reused;
            return;
        }
        let revision = input.world.revision();
        let due = self
            .checked
            .is_none_or(|(rev, at)| rev != revision && input.now.duration_since(at) >= CHECK_EVERY);
        if !due {
            return;
        }
        self.checked = Some((revision, input.now));
        let Some((_, spec)) = &self.search else {
            return;
        };
        let grid = planning_grid(
            input,
            &input.objects(),
            spec.ignore,
            pose.position(),
            spec.goal,
            spec.stop_short,
        );
        let blocked = path
            .iter()
            .any(|p| !grid.is_free(grid.cell(*p)) && p.distance(pose.position()) > input.radius());
        if blocked {
            tracing::info!(goal = %self.phrase(), "a new obstacle blocks my path; replanning");
            self.path = None;
        }
    }

    fn track(&mut self, input: &NavInput<'_>, pose: Pose2, remaining: Option<f64>) -> Step {
        let speed = input.limits.max_speed * speed_factor(self.mode);
        let twist = match (&mut self.mpc, &self.field, &self.path) {
            (Some(mpc), Some(field), Some(path)) => {
                mpc.solve(pose, input.twist, path, field, speed).twist
            }
            _ => {
                let mut tracker = input.tracker();
                tracker.max_speed = speed;
                tracker.command(pose, self.path())
            }
        };
        Step::Drive { twist, remaining }
    }

    /// The turn rate that brings an object goal in front of the robot, while it is more than
    /// 20° off to one side; `None` when it is ahead (or the goal has no body to face).
    fn facing_turn(&self, input: &NavInput<'_>, pose: Pose2) -> Option<f64> {
        let Target::Object { goal, .. } = &self.target else {
            return None;
        };
        let object = input.world.get(goal.object);
        if !matches!(object.map(|o| &o.geometry), Some(Geometry::Box { .. })) {
            return None;
        }
        let centre = object.map_or(goal.position, |o| o.pose.position());
        let local = pose.to_local(centre);
        let bearing = local.y.atan2(local.x);
        (bearing.abs() > 0.35).then(|| (0.6 * input.limits.max_turn_rate).copysign(bearing))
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
                // A goal inside something else (a doorway in a building's wall) is reached
                // as near as the robot can get: at the free cell the search went to instead.
                let as_near_as_can_be = self.search.as_ref().is_some_and(|(search, spec)| {
                    spec.snapped && search.goal().distance(pose.position()) <= ARRIVE_AT_POINT
                });
                (
                    d,
                    d <= arrival_threshold(input, object, *clearance) || as_near_as_can_be,
                )
            }
            _ => (0.0, true),
        }
    }

    fn plan(&mut self, input: &NavInput<'_>, pose: Pose2) -> Result<(), String> {
        fleet_net::timing::timed(fleet_net::timing::Stage::Planning, "path", || {
            self.plan_path(input, pose)
        })
    }

    fn plan_path(&mut self, input: &NavInput<'_>, pose: Pose2) -> Result<(), String> {
        let objects = input.objects();
        let (goal_point, ignore, stop_short, reach) = match &self.target {
            Target::Point { point, .. } => (*point, None, 0.0, None),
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
                let reach = (arrival_threshold(input, object, *clearance) - REACH_MARGIN).max(0.0);
                if is_region {
                    (point, None, 0.0, None)
                } else {
                    (point, Some(goal.object), extent + reach, Some(reach))
                }
            }
            Target::Follow { .. } | Target::Hold => return Ok(()),
        };
        let grid = planning_grid(
            input,
            &objects,
            ignore,
            pose.position(),
            goal_point,
            stop_short,
        );
        let mut costmap = Costmap::from_grid(&grid);
        if self.mode == NavMode::Covert {
            // Covertly: the same goal, through the terrain the learned cost prefers.
            costmap = covert_costmap(&costmap, &objects, input.covert);
        }
        let mut search = AraStar::new(Arc::clone(input.lattice), costmap, goal_point)
            .map_err(|e| e.to_string())?;
        let solutions = search
            .search(pose, SEARCH_BUDGET)
            .map_err(|e| e.to_string())?;
        let best = solutions.last().ok_or("the search found no path")?;
        let spec = PlanSpec {
            goal: goal_point,
            ignore,
            stop_short,
            reach,
            snapped: search.map().cell(goal_point) != search.map().cell(search.goal()),
        };
        let mut path: Vec<Vec2> = best.path.iter().map(|p| p.position()).collect();
        end_path(&mut path, &spec, input);
        tracing::debug!(goal = %self.phrase(), ?pose, epsilon = best.epsilon, cost = best.cost, expansions = best.expansions, "planned");
        self.field = Some(DistanceField::new(search.map()));
        self.mpc
            .get_or_insert_with(|| Mpc::new(MpcConfig::new(input.limits)))
            .reset();
        self.search = Some((search, spec));
        self.checked = Some((input.world.revision(), input.now));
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
            &input.objects(),
            Some(goal.object),
            input.radius() + PLANNING_MARGIN,
            &[p, target],
        );
        match plan(&grid, p, target) {
            Ok(path) => self.path = Some(path),
            Err(e) => return Step::Aborted(format!("I could not follow {}: {e}.", goal.phrase)),
        }
        self.track(input, pose, Some(gap - distance))
    }
}

/// The occupancy grid a plan is made on: the world model's obstacles and the robot's own
/// scans, inflated by the robot's radius and margin. The goal's body is no obstacle when
/// driving up to it, in the world model (`ignore`) nor in the scans (cells around the goal).
fn planning_grid(
    input: &NavInput<'_>,
    objects: &[schemas::world::WorldObject],
    ignore: Option<uuid::Uuid>,
    from: Vec2,
    goal: Vec2,
    stop_short: f64,
) -> Grid {
    let inflation = input.radius() + PLANNING_MARGIN;
    let mut grid = Grid::build(objects, ignore, inflation, &[from, goal]);
    let keep_clear = ignore.map(|_| (goal, stop_short + 0.3));
    // Scanned cells near a tracked person are the person, who moves on; scanned cells
    // under the robot itself are noise of its own footprint. Neither is a wall.
    let people: Vec<Vec2> = objects
        .iter()
        .filter(|o| o.category == schemas::world::Category::Person)
        .map(|o| o.pose.position())
        .collect();
    let scanned: Vec<Vec2> = input
        .occupied
        .iter()
        .copied()
        .filter(|p| {
            p.distance(from) > input.radius() && people.iter().all(|q| q.distance(*p) > 1.0)
        })
        .collect();
    grid.block_points(&scanned, inflation, keep_clear);
    grid
}

/// How much nearer than the arrival test the path goes, so that tracking it arrives.
const REACH_MARGIN: f64 = 0.15;

/// How near an object's surface (a point goal's centre) the robot must come to have arrived.
fn arrival_threshold(
    input: &NavInput<'_>,
    object: Option<&schemas::world::WorldObject>,
    clearance: f64,
) -> f64 {
    match object.map(|o| &o.geometry) {
        Some(Geometry::Box { .. }) | Some(Geometry::Polygon(_)) => input.radius() + clearance,
        _ => ARRIVE_AT_POINT,
    }
}

/// Ends a planned path where following it arrives. Driving up to an object, that is the first
/// point within `reach` of the object as the world model holds it now, with a straight run
/// towards the object when the path ends farther off (the object's estimate moved since the
/// search, or the search's path starts from the robot's cell, not its pose); measuring
/// the same way as the arrival test is what keeps the two from disagreeing. Otherwise the
/// path is shortened by `stop_short`.
fn end_path(path: &mut Vec<Vec2>, spec: &PlanSpec, input: &NavInput<'_>) {
    if spec.snapped {
        // The path already ends as near as the robot can get.
        return;
    }
    let object = spec.ignore.and_then(|id| input.world.get(id));
    let (Some(reach), Some(object)) = (spec.reach, object) else {
        trim_end(path, spec.stop_short);
        return;
    };
    if let Some(i) = path
        .iter()
        .position(|p| distance_to_object(object, *p) <= reach)
    {
        path.truncate(i + 1);
        return;
    }
    let Some(&last) = path.last() else { return };
    let centre = object.pose.position();
    let to_centre = last.distance(centre);
    if to_centre < 1e-6 {
        return;
    }
    let step = (distance_to_object(object, last) - reach).clamp(0.0, to_centre);
    let f = step / to_centre;
    path.push(Vec2::new(
        last.x + f * (centre.x - last.x),
        last.y + f * (centre.y - last.y),
    ));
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
    #[test]
    fn what_is_left_is_measured_along_the_path() {
        // A path that swings away first: the robot at its start has 4 m to go along it,
        // though the goal is 2 m away as the crow flies.
        let path = [
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(2.0, 1.0),
            Vec2::new(2.0, 0.0),
        ];
        assert!((super::remaining_along(&path, Vec2::new(0.0, 0.0)) - 4.0).abs() < 1e-9);
        assert!((super::remaining_along(&path, Vec2::new(1.0, 1.1)) - 2.0).abs() < 1e-9);
        assert!(super::remaining_along(&path, Vec2::new(2.0, 0.0)).abs() < 1e-9);
    }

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

    fn input<'a>(
        world: &'a WorldMirror,
        lattice: &'a Arc<Lattice>,
        pose: Option<Pose2>,
        now: Instant,
    ) -> NavInput<'a> {
        let covert: &'static CovertWeights = &COVERT;
        NavInput {
            now,
            pose,
            twist: Twist2::default(),
            world,
            limits: schemas::common::Platform::Husky.limits(),
            lattice,
            occupied: &[],
            covert,
            held: None,
        }
    }

    static COVERT: std::sync::LazyLock<CovertWeights> =
        std::sync::LazyLock::new(|| CovertWeights::shipped().expect("shipped weights"));

    fn lattice() -> Arc<Lattice> {
        Arc::new(Lattice::new(0.2, 0.4))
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
        let l = lattice();
        let mut drive = Drive::new(&BehaviorGoal::Approach {
            goal: goal(5.0, 0.0),
            clearance: 0.3,
            mode: NavMode::Normal,
        })
        .expect("navigation goal");
        let now = Instant::now();
        let Step::Drive { twist, .. } = drive.step(&input(&w, &l, Some(Pose2::default()), now))
        else {
            panic!("drives")
        };
        assert!(twist.v > 0.0);
        assert!(!drive.path().is_empty());
        let at = drive.step(&input(&w, &l, Some(Pose2::new(4.8, 0.0, 0.0)), now));
        assert_eq!(at, Step::Succeeded(String::new()));
    }

    /// Drives an ideal base (it does what it is told) with `drive` from `pose` for up to a
    /// minute of 10 Hz ticks; what the drive ended with.
    fn drive_ideally(drive: &mut Drive, world: &WorldMirror, mut pose: Pose2) -> (Step, Pose2) {
        let l = lattice();
        let start = Instant::now();
        let mut twist = Twist2::default();
        for tick in 0..600 {
            let now = start + Duration::from_millis(100 * tick);
            let mut i = input(world, &l, Some(pose), now);
            i.twist = twist;
            match drive.step(&i) {
                Step::Drive { twist: t, .. } => twist = t,
                done => return (done, pose),
            }
            let yaw = pose.yaw + 0.05 * twist.w;
            pose = Pose2::new(
                pose.x + 0.1 * twist.v * yaw.cos(),
                pose.y + 0.1 * twist.v * yaw.sin(),
                pose.yaw + 0.1 * twist.w,
            );
        }
        (Step::Aborted("a minute went by".into()), pose)
    }

    #[test]
    fn a_drive_to_a_barrel_arrives_from_any_side_and_heading() {
        // §3.2.2's last leg: the barrel beside the robot, the robot facing away from it, and
        // the camera's estimate of the barrel longer than it is wide (seen from one side), so
        // that its nearest face is not its half-length from its centre.
        let mut barrel = crate::grid::tests::barrel(8.0, 2.8);
        barrel.geometry = Geometry::Box {
            length: 1.2,
            width: 0.6,
        };
        let mut w = WorldMirror::default();
        w.apply_snapshot(schemas::world::WorldSnapshot {
            revision: 0,
            objects: vec![barrel.clone()],
        });
        let goal = Goal {
            object: barrel.id,
            phrase: "the barrel".into(),
            object_type: "barrel".into(),
            position: Vec2::new(8.0, 2.8),
        };
        let starts = [
            Pose2::new(6.72, 2.79, -2.33),
            Pose2::new(6.5, -2.6, 0.3),
            Pose2::new(9.4, 2.8, 0.0),
            Pose2::new(8.0, 4.3, 1.5),
            Pose2::new(8.1, 1.3, -1.5),
            Pose2::new(8.9, 1.9, 3.0),
        ];
        for start in starts {
            let mut drive = Drive::new(&BehaviorGoal::Approach {
                goal: goal.clone(),
                clearance: 0.3,
                mode: NavMode::Normal,
            })
            .expect("navigation goal");
            let (end, pose) = drive_ideally(&mut drive, &w, start);
            assert_eq!(
                end,
                Step::Succeeded(String::new()),
                "from {start:?}: {pose:?}"
            );
            let d = distance_to_object(&barrel, pose.position());
            assert!(d <= 0.45 + 0.3, "from {start:?}: {d} m off at {pose:?}");
        }
    }

    #[test]
    fn a_doorway_in_a_wall_is_reached_as_near_as_the_robot_can_get() {
        use schemas::world::{Category, Source, WorldObject};
        let mut building = WorldObject::new(
            uuid::Uuid::new_v4(),
            Category::Region,
            "building",
            Pose2::new(21.0, 8.0, 0.0),
            Source::Map,
        );
        building.geometry = Geometry::Polygon(vec![
            Vec2::new(16.0, 4.0),
            Vec2::new(26.0, 4.0),
            Vec2::new(26.0, 12.0),
            Vec2::new(16.0, 12.0),
        ]);
        let doorway = WorldObject::new(
            uuid::Uuid::new_v4(),
            Category::Object,
            "doorway",
            Pose2::new(20.0, 4.0, -1.57),
            Source::Map,
        );
        let mut w = WorldMirror::default();
        w.apply_snapshot(schemas::world::WorldSnapshot {
            revision: 0,
            objects: vec![building, doorway.clone()],
        });
        let mut drive = Drive::new(&BehaviorGoal::Approach {
            goal: Goal {
                object: doorway.id,
                phrase: "the nearest doorway".into(),
                object_type: "doorway".into(),
                position: Vec2::new(20.0, 4.0),
            },
            clearance: 0.3,
            mode: NavMode::Normal,
        })
        .expect("navigation goal");
        let (end, pose) = drive_ideally(&mut drive, &w, Pose2::new(12.0, 1.0, 0.0));
        assert_eq!(end, Step::Succeeded(String::new()), "at {pose:?}");
        assert!(
            pose.position().distance(Vec2::new(20.0, 4.0)) < 1.2,
            "at {pose:?}"
        );
    }

    #[test]
    fn covert_mode_drives_slower() {
        let w = world();
        let l = lattice();
        let now = Instant::now();
        let speed = |mode| {
            let mut d = Drive::new(&BehaviorGoal::Approach {
                goal: goal(20.0, 0.0),
                clearance: 0.3,
                mode,
            })
            .expect("navigation goal");
            // Two seconds of driving from rest, accelerating as the base allows.
            let mut twist = Twist2::default();
            for _ in 0..20 {
                let mut i = input(&w, &l, Some(Pose2::default()), now);
                i.twist = twist;
                match d.step(&i) {
                    Step::Drive { twist: t, .. } => twist = t,
                    other => panic!("{other:?}"),
                }
            }
            twist.v
        };
        assert!(speed(NavMode::Covert) < speed(NavMode::Normal));
    }

    #[test]
    fn without_odometry_the_drive_aborts_in_words() {
        let w = world();
        let l = lattice();
        let mut drive = Drive::new(&BehaviorGoal::Approach {
            goal: goal(5.0, 0.0),
            clearance: 0.3,
            mode: NavMode::Normal,
        })
        .expect("navigation goal");
        let now = Instant::now();
        assert!(matches!(
            drive.step(&input(&w, &l, None, now)),
            Step::Drive { .. }
        ));
        let Step::Aborted(why) = drive.step(&input(&w, &l, None, now + Duration::from_secs(6)))
        else {
            panic!("aborts")
        };
        assert!(why.contains("no odometry"), "{why}");
    }
}
