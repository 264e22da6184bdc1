//! What the navigation behavior does for one goal, tick by tick, without I/O: plan on the
//! grid built from the world mirror, track the path, replan when stuck, follow a person,
//! hold, turn on the spot, drive straight ahead or back. The server in [`super::navigation`]
//! feeds it odometry and the world, and carries out its twist.
//!
//! A goal may keep away from objects ([`BehaviorGoal::Avoiding`]): each is found in the world
//! copy by id (else taken at the position it was grounded at) and blocked on the planning
//! grid out to the clearance asked for plus the robot's radius and a margin, so the path and
//! the MPC tracking it (on the same grid's distance field) keep the robot's body that far
//! from its surface. A goal that lies that near one is refused in words.

use std::time::{Duration, Instant};

use schemas::behavior::{BehaviorGoal, NavMode};
use schemas::common::{PlatformLimits, Pose2, Twist2, Vec2, angle_diff};
use schemas::mission::{Action, Goal};
use schemas::world::{Geometry, WorldObject};

use std::sync::Arc;

use crate::navigation::arastar::{AraStar, Costmap, Solution};
use crate::navigation::control::Tracker;
use crate::navigation::covert::{CovertWeights, covert_costmap};
use crate::navigation::field::DistanceField;
use crate::navigation::grid::{Grid, PLANNING_MARGIN, approach_point, distance_to_object};
use crate::navigation::lattice::Lattice;
use crate::navigation::mpc::{Mpc, MpcConfig};
use crate::navigation::planner::{PlanError, plan};
use crate::planning::tolerances::{ARRIVE_AT_POINT, MOVE_TOLERANCE, TURN_TOLERANCE_DEG};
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

/// Why no path to the goal was planned.
#[derive(Debug, thiserror::Error)]
enum PathError {
    /// Every way there passes nearer than asked to what the operator said to keep away from.
    #[error("I can't reach {goal} without going near {zones}.")]
    NearZones { goal: String, zones: String },
    #[error(transparent)]
    Search(#[from] PlanError),
    #[error("the search found no path")]
    NoSolution,
}

impl PathError {
    /// Whether the text is a sentence of its own ("I am boxed in: …"), told as it is rather
    /// than after "I could not reach …".
    fn is_sentence(&self) -> bool {
        matches!(
            self,
            PathError::NearZones { .. } | PathError::Search(PlanError::StartBlocked)
        )
    }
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
/// The slowest turn on the spot, rad/s: slower, friction would stop the base short.
const MIN_TURN_RATE: f64 = 0.2;
/// The slowest straight drive, m/s.
const MIN_SPEED: f64 = 0.1;
/// Backing up, the base goes at this fraction of its speed: it sees less behind it.
const BACKWARD_SPEED: f64 = 0.5;
/// Beyond the robot's radius, what lies this near the path swept by a straight move is in
/// the way, m.
const SWEEP_MARGIN: f64 = 0.1;
/// Beyond the clearance asked for, the planning grid keeps this much more from an avoided
/// object, for the grid's cells and tracking, m.
const AVOID_MARGIN: f64 = 0.25;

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
    /// On the spot to a heading (map frame).
    Turn {
        heading: f64,
    },
    /// Straight along `from`'s heading to `metres` from it.
    Move {
        from: Pose2,
        metres: f64,
    },
}

/// An object the robot keeps away from, as the world copy holds it now.
struct Zone<'a> {
    phrase: &'a str,
    object: Option<WorldObject>,
    position: Vec2,
}

impl Zone<'_> {
    /// From `p` to the object's surface (to its point, without a body).
    fn gap(&self, p: Vec2) -> f64 {
        self.object
            .as_ref()
            .map_or_else(|| self.position.distance(p), |o| distance_to_object(o, p))
    }
}

/// "the cone", "the cone and the barrel".
fn phrases(zones: &[&Zone<'_>]) -> String {
    let names: Vec<&str> = zones.iter().map(|z| z.phrase).collect();
    names.join(" and ")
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
        let q = crate::navigation::grid::closest_on_segment(p, w[0], w[1]);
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
    /// What to keep away from, and the gap to keep from its surface (robot's body), m.
    avoid: Vec<Goal>,
    avoid_clearance: f64,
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
            BehaviorGoal::Turn { heading } if heading.is_finite() => {
                (Target::Turn { heading: *heading }, NavMode::Normal)
            }
            BehaviorGoal::Move { from, metres, mode }
                if metres.is_finite() && from.x.is_finite() && from.y.is_finite() =>
            {
                (
                    Target::Move {
                        from: *from,
                        metres: *metres,
                    },
                    *mode,
                )
            }
            BehaviorGoal::Avoiding {
                goal,
                avoid,
                clearance,
            } if clearance.is_finite() && *clearance >= 0.0 => {
                // Only driving to a goal keeps away from things.
                if !matches!(
                    goal.as_ref(),
                    BehaviorGoal::Approach { .. } | BehaviorGoal::DriveTo { .. }
                ) {
                    return None;
                }
                let mut drive = Self::new(goal)?;
                drive.avoid.clone_from(avoid);
                drive.avoid_clearance = *clearance;
                return Some(drive);
            }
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
            avoid: Vec::new(),
            avoid_clearance: 0.0,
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
            Target::Hold | Target::Turn { .. } | Target::Move { .. } => None,
        }
    }

    fn phrase(&self) -> String {
        self.goal()
            .map_or_else(|| "here".into(), |g| g.phrase.clone())
    }

    /// What the goal is, in words: "reach the cone", "turn", "back up 2 metres".
    fn what(&self) -> String {
        match &self.target {
            Target::Turn { .. } => "turn".into(),
            Target::Move { metres, .. } => Action::Move { metres: *metres }.summary(),
            _ => format!("reach {}", self.phrase()),
        }
    }

    fn abort(&mut self, why: &str) -> Step {
        self.path = None;
        Step::Aborted(format!("I could not {}: {why}.", self.what()))
    }

    /// The objects to keep away from, as the world copy holds them now. The goal itself is
    /// never one of them.
    fn zones<'a>(&'a self, input: &NavInput<'_>) -> Vec<Zone<'a>> {
        let own = self.goal().map(|g| g.object).filter(|id| !id.is_nil());
        self.avoid
            .iter()
            .filter(|g| g.object.is_nil() || Some(g.object) != own)
            .map(|g| {
                let object = (!g.object.is_nil())
                    .then(|| input.world.get(g.object).cloned())
                    .flatten();
                Zone {
                    phrase: &g.phrase,
                    position: object.as_ref().map_or(g.position, |o| o.pose.position()),
                    object,
                }
            })
            .collect()
    }

    /// The least gap from the robot's centre to a zone's surface that a plan keeps.
    fn zone_reach(&self, input: &NavInput<'_>) -> f64 {
        input.radius() + self.avoid_clearance + AVOID_MARGIN
    }

    /// Whether the robot's progress on `to_go` stalled for [`STUCK_AFTER`]: it has not come
    /// `by` nearer in that time.
    fn stalled(&mut self, now: Instant, to_go: f64, by: f64) -> bool {
        let (best, since, _) = *self.progress.get_or_insert((to_go, now, None));
        if to_go < best - by {
            self.progress = Some((to_go, now, None));
            false
        } else {
            now.duration_since(since) > STUCK_AFTER
        }
    }

    /// Turns on the spot towards `heading`, as fast as the base turns and slowing so that it
    /// stops there.
    fn turn(&mut self, input: &NavInput<'_>, pose: Pose2, heading: f64) -> Step {
        let off = angle_diff(heading, pose.yaw);
        if off.abs() <= TURN_TOLERANCE_DEG.to_radians() {
            return Step::Succeeded(String::new());
        }
        if self.stalled(input.now, off.abs(), 0.05) {
            return self.abort("I am stuck");
        }
        // Stopping at half the base's angular deceleration covers the remaining angle.
        let limits = input.limits;
        let rate = (limits.max_turn_accel * off.abs())
            .sqrt()
            .min(limits.max_turn_rate)
            .max(MIN_TURN_RATE);
        Step::Drive {
            twist: Twist2 {
                v: 0.0,
                w: rate.copysign(off),
            },
            remaining: None,
        }
    }

    /// Drives straight along `from`'s heading until `metres` from it along that line,
    /// steering back onto the line, slowing so that it stops there; aborts when anything the
    /// scans or the world model hold lies in the path still to sweep.
    fn straight(&mut self, input: &NavInput<'_>, pose: Pose2, from: Pose2, metres: f64) -> Step {
        let (s, c) = from.yaw.sin_cos();
        let (dx, dy) = (pose.x - from.x, pose.y - from.y);
        let along = c * dx + s * dy;
        let aside = -s * dx + c * dy;
        let left = metres - along;
        if left.abs() <= MOVE_TOLERANCE {
            self.path = None;
            return Step::Succeeded(String::new());
        }
        let end = Vec2::new(from.x + metres * c, from.y + metres * s);
        self.path = Some(vec![pose.position(), end]);
        if self.in_the_way(input, pose.position(), end) {
            tracing::info!(?pose, ?end, "something is in the way of a straight move");
            return self.abort("something is in my way");
        }
        if self.stalled(input.now, left.abs(), 0.1) {
            return self.abort("I am stuck");
        }
        // Backwards when the end lies behind (or the robot overshot it).
        let dir = left.signum();
        let top = input.limits.max_speed
            * speed_factor(self.mode)
            * if dir < 0.0 { BACKWARD_SPEED } else { 1.0 };
        // Braking at half the base's deceleration stops it at the end.
        let speed = (input.limits.max_accel * (left.abs() - 0.05).max(0.0))
            .sqrt()
            .min(top)
            .max(MIN_SPEED.min(top));
        // Heading back towards the line, by at most about 20°.
        let off = angle_diff(pose.yaw, from.yaw);
        let want = -dir * (1.5 * aside).atan().clamp(-0.35, 0.35);
        let limits = input.limits;
        let w = (2.0 * angle_diff(want, off)).clamp(-limits.max_turn_rate, limits.max_turn_rate);
        // Far off the heading (pushed round), face along the line before driving on.
        let v = if off.abs() > 0.6 { 0.0 } else { dir * speed };
        Step::Drive {
            twist: Twist2 { v, w },
            remaining: Some(left.abs()),
        }
    }

    /// Whether the robot's body, driving straight from `at` to `end`, would touch anything
    /// the scans found or the world model holds (beyond a small margin).
    fn in_the_way(&self, input: &NavInput<'_>, at: Vec2, end: Vec2) -> bool {
        let length = at.distance(end);
        if length < 1e-6 {
            return false;
        }
        let (ux, uy) = ((end.x - at.x) / length, (end.y - at.y) / length);
        let r = input.radius();
        let half = r + SWEEP_MARGIN;
        // Cells under the robot itself are its own footprint's noise, not an obstacle.
        let scanned = input.occupied.iter().any(|q| {
            let (qx, qy) = (q.x - at.x, q.y - at.y);
            let ahead = qx * ux + qy * uy;
            let aside = (qy * ux - qx * uy).abs();
            q.distance(at) > r && ahead > 0.0 && ahead <= length + r && aside <= half
        });
        if scanned {
            return true;
        }
        let steps = (length / 0.1).ceil() as usize;
        input.objects().iter().filter(|o| o.is_obstacle()).any(|o| {
            let here = distance_to_object(o, at);
            (1..=steps).any(|i| {
                let f = (i as f64 * 0.1).min(length);
                let gap = distance_to_object(o, Vec2::new(at.x + f * ux, at.y + f * uy));
                gap <= half && gap < here
            })
        })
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
        match self.target {
            Target::Follow { .. } => return self.follow(input, pose),
            Target::Turn { heading } => return self.turn(input, pose, heading),
            Target::Move { from, metres } => return self.straight(input, pose, from, metres),
            _ => {}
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
            if why.is_sentence() {
                // Said in full already ("I can't reach … without going near …").
                self.path = None;
                return Step::Aborted(why.to_string());
            }
            return self.abort(&why.to_string());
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
                    crate::navigation::grid::closest_on_segment(pose.position(), w[0], w[1])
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
        let zones = self.zones(input);
        let grid = planning_grid(
            input,
            &input.objects(),
            spec.ignore,
            pose.position(),
            spec.goal,
            spec.stop_short,
            &zones,
            self.zone_reach(input),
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

    fn plan(&mut self, input: &NavInput<'_>, pose: Pose2) -> Result<(), PathError> {
        fleet_net::timing::timed(fleet_net::timing::Stage::Planning, "path", || {
            self.plan_path(input, pose)
        })
    }

    fn plan_path(&mut self, input: &NavInput<'_>, pose: Pose2) -> Result<(), PathError> {
        let objects = input.objects();
        let zones = self.zones(input);
        let zone_reach = self.zone_reach(input);
        // Where the robot may not stand: as near a zone as the grid blocks, and a cell more.
        let near_zone = |p: Vec2| -> Vec<&Zone<'_>> {
            zones
                .iter()
                .filter(|z| z.gap(p) < zone_reach + crate::navigation::grid::RESOLUTION)
                .collect()
        };
        let cannot = |near: &[&Zone<'_>]| PathError::NearZones {
            goal: self.phrase(),
            zones: phrases(near),
        };
        let (goal_point, ignore, mut stop_short, reach) = match &self.target {
            Target::Point { point, .. } => {
                let near = near_zone(*point);
                if !near.is_empty() {
                    return Err(cannot(&near));
                }
                (*point, None, 0.0, None)
            }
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
            Target::Follow { .. } | Target::Hold | Target::Turn { .. } | Target::Move { .. } => {
                return Ok(());
            }
        };
        // The search's goal: the goal point, or where the robot can stand at the object
        // clear of every zone when the object's centre lies in one.
        let mut search_goal = goal_point;
        if let (Some(reach), Target::Object { goal, .. }) = (reach, &self.target) {
            let near = near_zone(goal_point);
            if !near.is_empty() {
                let object = input.world.get(goal.object);
                let stand = stand_points(object, goal_point, reach)
                    .into_iter()
                    .filter(|p| near_zone(*p).is_empty())
                    .min_by(|a, b| {
                        a.distance(pose.position())
                            .total_cmp(&b.distance(pose.position()))
                    });
                let Some(stand) = stand else {
                    return Err(cannot(&near));
                };
                search_goal = stand;
                if object.is_none() {
                    stop_short = 0.0;
                }
            }
        }
        let build = |zones: &[Zone<'_>]| {
            planning_grid(
                input,
                &objects,
                ignore,
                pose.position(),
                goal_point,
                stop_short,
                zones,
                zone_reach,
            )
        };
        let search_on = |grid: &Grid| -> Result<(AraStar, Vec<Solution>), PlanError> {
            let mut costmap = Costmap::from_grid(grid);
            if self.mode == NavMode::Covert {
                // Covertly: the same goal, through the terrain the learned cost prefers.
                costmap = covert_costmap(&costmap, &objects, input.covert);
            }
            let mut search = AraStar::new(Arc::clone(input.lattice), costmap, search_goal)?;
            let solutions = search.search(pose, SEARCH_BUDGET)?;
            Ok((search, solutions))
        };
        let grid = build(&zones);
        let (search, solutions) = match search_on(&grid) {
            Ok(found) => found,
            // Is it the zones that leave no way? Then say so.
            Err(why) if !zones.is_empty() && search_on(&build(&[])).is_ok() => {
                tracing::debug!(goal = %self.phrase(), %why, "no path clear of the zones");
                let all: Vec<&Zone<'_>> = zones.iter().collect();
                return Err(cannot(&all));
            }
            Err(why) => return Err(why.into()),
        };
        let best = solutions.last().ok_or(PathError::NoSolution)?;
        let spec = PlanSpec {
            goal: goal_point,
            ignore,
            stop_short,
            reach,
            snapped: search.map().cell(search_goal) != search.map().cell(search.goal()),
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
/// Each zone to keep away from is blocked out to `zone_reach` from its surface; a robot that
/// is nearer already may drive away but not come nearer.
#[allow(clippy::too_many_arguments)]
fn planning_grid(
    input: &NavInput<'_>,
    objects: &[schemas::world::WorldObject],
    ignore: Option<uuid::Uuid>,
    from: Vec2,
    goal: Vec2,
    stop_short: f64,
    zones: &[Zone<'_>],
    zone_reach: f64,
) -> Grid {
    let inflation = input.radius() + PLANNING_MARGIN;
    let mut grid = Grid::build(objects, ignore, inflation, &[from, goal]);
    for z in zones {
        let within = zone_reach.min(z.gap(from) - 2.0 * crate::navigation::grid::RESOLUTION);
        if within > 0.0 {
            grid.block_around(z.object.as_ref(), z.position, within);
        }
    }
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

/// Where the robot's centre may stand to have reached an object: `reach` from its surface
/// (from `centre` without a body), in 32 directions around it.
fn stand_points(object: Option<&WorldObject>, centre: Vec2, reach: f64) -> Vec<Vec2> {
    let far = object.map_or(0.0, |o| match &o.geometry {
        Geometry::Box { length, width } => length.hypot(*width) / 2.0,
        _ => 0.0,
    }) + reach
        + 0.1;
    (0..32)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::TAU / 32.0;
            let at = |t: f64| Vec2::new(centre.x + t * a.cos(), centre.y + t * a.sin());
            let Some(o) = object else {
                return at(reach);
            };
            // The gap grows along the ray from the centre: halve the interval to `reach`.
            let (mut lo, mut hi) = (0.0, far);
            for _ in 0..24 {
                let mid = 0.5 * (lo + hi);
                if distance_to_object(o, at(mid)) < reach {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            at(lo)
        })
        .collect()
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
    fn drive_ideally(drive: &mut Drive, world: &WorldMirror, pose: Pose2) -> (Step, Pose2) {
        let (end, poses) = drive_ideally_traced(drive, world, pose, &[]);
        (end, poses.last().copied().unwrap_or(pose))
    }

    /// [`drive_ideally`] with `occupied` as the scans' obstacles, keeping every pose driven
    /// through (the last is where it ended).
    fn drive_ideally_traced(
        drive: &mut Drive,
        world: &WorldMirror,
        mut pose: Pose2,
        occupied: &[Vec2],
    ) -> (Step, Vec<Pose2>) {
        let l = lattice();
        let start = Instant::now();
        let mut twist = Twist2::default();
        let mut poses = vec![pose];
        for tick in 0..600 {
            let now = start + Duration::from_millis(100 * tick);
            let mut i = input(world, &l, Some(pose), now);
            i.twist = twist;
            i.occupied = occupied;
            match drive.step(&i) {
                Step::Drive { twist: t, .. } => twist = t,
                done => return (done, poses),
            }
            let yaw = pose.yaw + 0.05 * twist.w;
            pose = Pose2::new(
                pose.x + 0.1 * twist.v * yaw.cos(),
                pose.y + 0.1 * twist.v * yaw.sin(),
                pose.yaw + 0.1 * twist.w,
            );
            poses.push(pose);
        }
        (Step::Aborted("a minute went by".into()), poses)
    }

    #[test]
    fn a_drive_to_a_barrel_arrives_from_any_side_and_heading() {
        // §3.2.2's last leg: the barrel beside the robot, the robot facing away from it, and
        // the camera's estimate of the barrel longer than it is wide (seen from one side), so
        // that its nearest face is not its half-length from its centre.
        let mut barrel = crate::navigation::grid::tests::barrel(8.0, 2.8);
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

    fn world_of(objects: Vec<WorldObject>) -> WorldMirror {
        let mut w = WorldMirror::default();
        w.apply_snapshot(schemas::world::WorldSnapshot {
            revision: 0,
            objects,
        });
        w
    }

    /// A 0.4 m traffic cone as the world model holds it.
    fn cone_at(x: f64, y: f64) -> WorldObject {
        let mut o = crate::navigation::grid::tests::barrel(x, y);
        o.object_type = "cone".into();
        o.geometry = Geometry::Box {
            length: 0.4,
            width: 0.4,
        };
        o
    }

    fn goal_of(o: &WorldObject, phrase: &str) -> Goal {
        Goal {
            object: o.id,
            phrase: phrase.into(),
            object_type: o.object_type.clone(),
            position: o.pose.position(),
        }
    }

    fn place(x: f64, y: f64) -> Goal {
        Goal {
            object: Uuid::nil(),
            phrase: "the place between the barriers".into(),
            object_type: "place".into(),
            position: Vec2::new(x, y),
        }
    }

    /// Along and beside the line through `from` along its heading, for `p`.
    fn along_and_aside(from: Pose2, p: Pose2) -> (f64, f64) {
        let (s, c) = from.yaw.sin_cos();
        let (dx, dy) = (p.x - from.x, p.y - from.y);
        (c * dx + s * dy, -s * dx + c * dy)
    }

    #[test]
    fn a_turn_on_the_spot_ends_within_5_degrees_of_its_heading() {
        let w = world();
        for (start, heading) in [
            (Pose2::new(1.0, 2.0, 0.0), std::f64::consts::PI),
            (Pose2::new(0.0, 0.0, 0.3), 0.3 + std::f64::consts::FRAC_PI_2),
            // Right, across the ±π seam.
            (
                Pose2::new(0.0, 0.0, -3.0),
                -3.0 - std::f64::consts::FRAC_PI_2 + std::f64::consts::TAU,
            ),
        ] {
            let mut drive = Drive::new(&BehaviorGoal::Turn { heading }).expect("navigation goal");
            let (end, poses) = drive_ideally_traced(&mut drive, &w, start, &[]);
            assert_eq!(end, Step::Succeeded(String::new()), "from {start:?}");
            let at = *poses.last().expect("a pose");
            let off = angle_diff(heading, at.yaw).abs().to_degrees();
            assert!(off <= TURN_TOLERANCE_DEG, "{off:.1}° off at {at:?}");
            assert!(
                at.position().distance(start.position()) < 1e-9,
                "on the spot"
            );
            // The short way round: never more than the angle asked for.
            let turned: f64 = poses
                .windows(2)
                .map(|p| angle_diff(p[1].yaw, p[0].yaw).abs())
                .sum();
            let asked = angle_diff(heading, start.yaw).abs();
            assert!(turned <= asked + 0.05, "turned {turned} for {asked}");
        }
    }

    #[test]
    fn a_straight_move_ends_on_its_line_forward_and_back() {
        let w = world();
        let from = Pose2::new(1.0, 2.0, 0.5);
        for (start, metres) in [
            (from, 3.0),
            (from, -2.0),
            // Started a little off the line and its heading: it steers back onto it.
            (Pose2::new(0.9, 2.2, 0.6), 5.0),
        ] {
            let mut drive = Drive::new(&BehaviorGoal::Move {
                from,
                metres,
                mode: NavMode::Normal,
            })
            .expect("navigation goal");
            let (end, poses) = drive_ideally_traced(&mut drive, &w, start, &[]);
            assert_eq!(end, Step::Succeeded(String::new()), "{metres} m");
            let at = *poses.last().expect("a pose");
            let (along, aside) = along_and_aside(from, at);
            assert!(
                (along - metres).abs() <= MOVE_TOLERANCE,
                "{metres} m: ended {along:.2} m along"
            );
            assert!(
                aside.abs() < 0.1,
                "{metres} m: ended {aside:.2} m off the line"
            );
            // Never swung round: backwards is driven backwards.
            for p in &poses {
                assert!(
                    angle_diff(p.yaw, from.yaw).abs() < 0.5,
                    "{metres} m: at {p:?}"
                );
            }
        }
    }

    #[test]
    fn a_straight_move_stops_for_what_is_in_its_way_and_only_for_that() {
        let l = lattice();
        let now = Instant::now();
        let forward = |metres| {
            Drive::new(&BehaviorGoal::Move {
                from: Pose2::default(),
                metres,
                mode: NavMode::Normal,
            })
            .expect("navigation goal")
        };
        // A barrel in the world model 2 m ahead, and a scanned obstacle 1.5 m behind.
        let w = world_of(vec![crate::navigation::grid::tests::barrel(2.5, 0.3)]);
        let Step::Aborted(why) = forward(3.0).step(&input(&w, &l, Some(Pose2::default()), now))
        else {
            panic!("drove into the barrel")
        };
        assert_eq!(
            why,
            "I could not move forward 3 metres: something is in my way."
        );
        let mut i = input(&w, &l, Some(Pose2::default()), now);
        let behind = [Vec2::new(-1.5, 0.1)];
        i.occupied = &behind;
        let Step::Aborted(why) = forward(-2.0).step(&i) else {
            panic!("backed into it")
        };
        assert_eq!(why, "I could not back up 2 metres: something is in my way.");
        // What is short of the barrel, behind the robot or beside its path is not in the way.
        assert!(matches!(forward(1.0).step(&i), Step::Drive { .. }));
        let beside = [
            Vec2::new(1.0, 0.8),
            Vec2::new(-0.5, 0.0),
            Vec2::new(2.0, -0.7),
        ];
        let clear = world();
        let mut i = input(&clear, &l, Some(Pose2::default()), now);
        i.occupied = &beside;
        assert!(matches!(forward(3.0).step(&i), Step::Drive { twist, .. } if twist.v > 0.0));
        // Seen where the body would end up: it never sets off.
        let mut drive = forward(3.0);
        let (end, poses) =
            drive_ideally_traced(&mut drive, &clear, Pose2::default(), &[Vec2::new(3.2, 0.0)]);
        assert_eq!(
            end,
            Step::Aborted("I could not move forward 3 metres: something is in my way.".into())
        );
        assert_eq!(poses.len(), 1, "it never set off");
    }

    /// The least gap between the robot's body and `o`'s surface along `poses`.
    fn closest(poses: &[Pose2], o: &WorldObject, radius: f64) -> f64 {
        poses
            .iter()
            .map(|p| distance_to_object(o, p.position()) - radius)
            .fold(f64::INFINITY, f64::min)
    }

    fn avoiding(goal: BehaviorGoal, avoid: Vec<Goal>) -> BehaviorGoal {
        BehaviorGoal::Avoiding {
            goal: Box::new(goal),
            avoid,
            clearance: crate::planning::tolerances::AVOID_CLEARANCE,
        }
    }

    /// Approach `case` (the pelican case) while keeping away from `cone`.
    fn approach_avoiding(case: &WorldObject, cone: &WorldObject) -> Drive {
        Drive::new(&avoiding(
            BehaviorGoal::Approach {
                goal: goal_of(case, "the pelican case"),
                clearance: 0.3,
                mode: NavMode::Normal,
            },
            vec![goal_of(cone, "the cone")],
        ))
        .expect("navigation goal")
    }

    #[test]
    fn an_avoided_cone_is_kept_two_metres_away_and_the_goal_still_reached() {
        let radius = schemas::common::Platform::Husky.limits().radius;
        // The straight way to the case passes 0.3 m from the cone.
        let cone = cone_at(5.0, 0.8);
        let case = cone_at(9.0, 1.0);
        let w = world_of(vec![cone.clone(), case.clone()]);
        let approach = BehaviorGoal::Approach {
            goal: goal_of(&case, "the pelican case"),
            clearance: 0.3,
            mode: NavMode::Normal,
        };
        let mut plain = Drive::new(&approach).expect("navigation goal");
        let (end, poses) = drive_ideally_traced(&mut plain, &w, Pose2::default(), &[]);
        assert_eq!(end, Step::Succeeded(String::new()));
        let near = closest(&poses, &cone, radius);
        assert!(
            near < 1.0,
            "without avoiding it, it passes {near:.2} m from the cone"
        );

        let mut away = Drive::new(&avoiding(approach, vec![goal_of(&cone, "the cone")]))
            .expect("navigation goal");
        let (end, poses) = drive_ideally_traced(&mut away, &w, Pose2::default(), &[]);
        assert_eq!(end, Step::Succeeded(String::new()));
        let near = closest(&poses, &cone, radius);
        assert!(
            near >= 2.0,
            "avoiding it, it came {near:.2} m from the cone"
        );
        let at = *poses.last().expect("a pose");
        assert!(
            distance_to_object(&case, at.position()) <= radius + 0.3,
            "at {at:?}"
        );

        // An avoided object the world copy does not hold is kept away from where it was
        // grounded, and a place is driven to at its point.
        let mut unknown = goal_of(&cone, "the cone");
        unknown.object = Uuid::new_v4();
        let target = place(9.0, 1.0);
        let drive_to = BehaviorGoal::DriveTo {
            goal: target.clone(),
            point: target.position,
            mode: NavMode::Normal,
        };
        let mut away = Drive::new(&avoiding(drive_to, vec![unknown])).expect("navigation goal");
        let (end, poses) = drive_ideally_traced(&mut away, &world(), Pose2::default(), &[]);
        assert_eq!(end, Step::Succeeded(String::new()));
        let near = closest(&poses, &cone, radius);
        assert!(
            near >= 2.0,
            "came {near:.2} m from where the cone was said to be"
        );
        let at = poses.last().expect("a pose").position();
        assert!(at.distance(target.position) <= ARRIVE_AT_POINT, "at {at:?}");
    }

    #[test]
    fn an_object_whose_near_side_is_too_near_what_to_avoid_is_reached_from_its_far_side() {
        let radius = schemas::common::Platform::Husky.limits().radius;
        let cone = cone_at(5.0, 0.0);
        // 2.4 m beyond the cone's surface: its near side is in the zone, its far side not.
        let case = cone_at(7.8, 0.0);
        let w = world_of(vec![cone.clone(), case.clone()]);
        let mut drive = approach_avoiding(&case, &cone);
        let (end, poses) = drive_ideally_traced(&mut drive, &w, Pose2::default(), &[]);
        assert_eq!(end, Step::Succeeded(String::new()));
        let near = closest(&poses, &cone, radius);
        assert!(near >= 2.0, "came {near:.2} m from the cone");
        let at = poses.last().expect("a pose").position();
        assert!(at.x > 7.8, "reached from its far side: at {at:?}");
    }

    #[test]
    fn a_goal_that_lies_near_what_to_avoid_is_refused_in_words() {
        let cone = cone_at(6.8, 0.0);
        let case = cone_at(6.0, 0.0);
        let w = world_of(vec![cone.clone(), case.clone()]);
        let l = lattice();
        let now = Instant::now();
        let mut drive = approach_avoiding(&case, &cone);
        assert_eq!(
            drive.step(&input(&w, &l, Some(Pose2::default()), now)),
            Step::Aborted("I can't reach the pelican case without going near the cone.".into())
        );
        let mut drive = Drive::new(&avoiding(
            BehaviorGoal::DriveTo {
                goal: place(8.0, 1.0),
                point: Vec2::new(8.0, 1.0),
                mode: NavMode::Normal,
            },
            vec![
                goal_of(&cone, "the cone"),
                goal_of(&case, "the pelican case"),
            ],
        ))
        .expect("navigation goal");
        assert_eq!(
            drive.step(&input(&w, &l, Some(Pose2::default()), now)),
            Step::Aborted(
                "I can't reach the place between the barriers without going near the cone and the pelican case."
                    .into()
            )
        );
        // Only driving to a goal keeps away from things.
        assert!(Drive::new(&avoiding(BehaviorGoal::Hold, vec![])).is_none());
        assert!(Drive::new(&avoiding(BehaviorGoal::Describe, vec![])).is_none());
    }

    #[test]
    fn a_place_goal_is_reached_at_its_point_without_an_object() {
        let target = place(4.0, 3.0);
        for goal in [
            BehaviorGoal::Approach {
                goal: target.clone(),
                clearance: 0.3,
                mode: NavMode::Normal,
            },
            BehaviorGoal::DriveTo {
                goal: target.clone(),
                point: target.position,
                mode: NavMode::Normal,
            },
        ] {
            let mut drive = Drive::new(&goal).expect("navigation goal");
            let (end, pose) = drive_ideally(&mut drive, &world(), Pose2::default());
            assert_eq!(end, Step::Succeeded(String::new()), "{goal:?}");
            assert!(
                pose.position().distance(target.position)
                    <= crate::planning::tolerances::ARRIVE_AT_PLACE
            );
        }
    }
}
