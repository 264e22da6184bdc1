//! The local planner (paper §3.3.3): receding-horizon model-predictive control over a small
//! control parameterisation, solved at every 10 Hz tick.
//!
//! The controls over the 3 s horizon are the speed and turn rate at four knots (0, 1, 2 and
//! 3 s), linearly interpolated: eight parameters. A rollout integrates the unicycle model
//! under the platform's acceleration limits; its cost weighs the distance to the global path
//! at the arc length the robot should have reached, the heading along it, closeness to
//! obstacles (a distance field over the inflated costmap), speed above the limit and jerky
//! controls. The solver is projected gradient descent with central differences and a
//! backtracking line search, started from the last solution shifted by one tick and from a
//! turn-in-place seed; the first control is applied.

use schemas::common::{Pose2, Twist2, Vec2, angle_diff};

use crate::navigation::field::DistanceField;
use crate::navigation::grid::closest_on_segment;

/// Knots of the control parameterisation.
pub const KNOTS: usize = 4;
/// Parameters: speed and turn rate per knot.
pub const PARAMS: usize = 2 * KNOTS;

#[derive(Debug, Clone, Copy)]
pub struct MpcConfig {
    pub horizon: f64,
    pub dt: f64,
    pub max_speed: f64,
    pub max_turn_rate: f64,
    pub max_accel: f64,
    pub max_turn_accel: f64,
    /// Distance from obstacles (beyond the inflation already in the costmap) below which
    /// closeness is penalised, m.
    pub clearance: f64,
    pub iterations: usize,
}

impl MpcConfig {
    pub fn new(limits: schemas::common::PlatformLimits) -> Self {
        Self {
            horizon: 3.0,
            dt: 0.1,
            max_speed: limits.max_speed,
            max_turn_rate: limits.max_turn_rate,
            max_accel: limits.max_accel,
            max_turn_accel: limits.max_turn_accel,
            clearance: 0.4,
            iterations: 12,
        }
    }
}

/// A path with its cumulative arc length, for the reference.
struct Reference<'a> {
    path: &'a [Vec2],
    cumulative: Vec<f64>,
}

impl<'a> Reference<'a> {
    fn new(path: &'a [Vec2]) -> Self {
        let mut cumulative = Vec::with_capacity(path.len());
        let mut total = 0.0;
        for (i, p) in path.iter().enumerate() {
            if i > 0 {
                total += path[i - 1].distance(*p);
            }
            cumulative.push(total);
        }
        Self { path, cumulative }
    }

    fn length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// Arc length of the point of the path nearest to `p`.
    fn project(&self, p: Vec2) -> f64 {
        let mut best = (f64::INFINITY, 0.0);
        for i in 1..self.path.len() {
            let (a, b) = (self.path[i - 1], self.path[i]);
            let q = closest_on_segment(p, a, b);
            let d = q.distance(p);
            if d < best.0 {
                best = (d, self.cumulative[i - 1] + a.distance(q));
            }
        }
        best.1
    }

    /// The point and direction at arc length `s`.
    fn at(&self, s: f64) -> (Vec2, f64) {
        let s = s.clamp(0.0, self.length());
        let i = self
            .cumulative
            .partition_point(|&c| c < s)
            .clamp(1, self.path.len() - 1);
        let (a, b) = (self.path[i - 1], self.path[i]);
        let seg = (self.cumulative[i] - self.cumulative[i - 1]).max(1e-9);
        let f = ((s - self.cumulative[i - 1]) / seg).clamp(0.0, 1.0);
        (
            Vec2::new(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y)),
            (b.y - a.y).atan2(b.x - a.x),
        )
    }
}

/// What the controller decided this tick.
#[derive(Debug, Clone)]
pub struct MpcOutput {
    pub twist: Twist2,
    pub cost: f64,
    /// The predicted poses over the horizon, for the operator's map.
    pub predicted: Vec<Pose2>,
}

/// The controller, keeping its last solution for a warm start.
#[derive(Debug, Clone)]
pub struct Mpc {
    pub config: MpcConfig,
    last: Option<[f64; PARAMS]>,
}

impl Mpc {
    pub fn new(config: MpcConfig) -> Self {
        Self { config, last: None }
    }

    /// Forgets the warm start (a new goal).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Solves for the controls that follow `path` from `pose`, moving at `twist` now, with
    /// speeds up to `speed_limit`.
    pub fn solve(
        &mut self,
        pose: Pose2,
        twist: Twist2,
        path: &[Vec2],
        field: &DistanceField,
        speed_limit: f64,
    ) -> MpcOutput {
        if path.len() < 2 {
            return MpcOutput {
                twist: Twist2::default(),
                cost: 0.0,
                predicted: vec![pose],
            };
        }
        let window = local_window(
            path,
            pose.position(),
            self.config.horizon * self.config.max_speed + 2.0,
        );
        let reference = Reference::new(&window);
        let problem = Problem {
            config: &self.config,
            pose,
            twist,
            reference: &reference,
            field,
            speed_limit: speed_limit.min(self.config.max_speed),
            start_s: reference.project(pose.position()),
        };
        let mut seeds: Vec<[f64; PARAMS]> = Vec::with_capacity(3);
        if let Some(last) = self.last {
            // Shift by one tick: the knots are 1 s apart, the tick is `dt`.
            let mut shifted = last;
            let f = self.config.dt / (self.config.horizon / (KNOTS - 1) as f64);
            for k in 0..KNOTS - 1 {
                for c in 0..2 {
                    shifted[2 * k + c] += f * (last[2 * (k + 1) + c] - last[2 * k + c]);
                }
            }
            seeds.push(shifted);
        }
        let mut cruise = [0.0; PARAMS];
        for k in 0..KNOTS {
            cruise[2 * k] = problem.speed_limit * 0.8;
        }
        seeds.push(cruise);
        let (target, _) = reference.at(problem.start_s + 1.0);
        let local = pose.to_local(target);
        let turn = self.config.max_turn_rate.copysign(local.y.atan2(local.x)) * 0.8;
        let mut spin = [0.0; PARAMS];
        for k in 0..KNOTS {
            spin[2 * k + 1] = if k < 2 { turn } else { 0.0 };
            spin[2 * k] = if k < 2 {
                0.0
            } else {
                problem.speed_limit * 0.5
            };
        }
        seeds.push(spin);
        let mut best: Option<([f64; PARAMS], f64)> = None;
        for seed in seeds {
            let (x, cost) = problem.descend(problem.project(seed));
            if best.is_none_or(|(_, c)| cost < c) {
                best = Some((x, cost));
            }
        }
        let (x, cost) = best.unwrap_or(([0.0; PARAMS], f64::INFINITY));
        self.last = Some(x);
        let predicted = problem.rollout(&x).0;
        // The first control of the rollout, after the acceleration limits.
        let (v, w) = problem.first_control(&x);
        MpcOutput {
            twist: Twist2 { v, w },
            cost,
            predicted,
        }
    }
}

struct Problem<'a> {
    config: &'a MpcConfig,
    pose: Pose2,
    twist: Twist2,
    reference: &'a Reference<'a>,
    field: &'a DistanceField,
    speed_limit: f64,
    start_s: f64,
}

impl Problem<'_> {
    fn project(&self, mut x: [f64; PARAMS]) -> [f64; PARAMS] {
        for k in 0..KNOTS {
            x[2 * k] = x[2 * k].clamp(0.0, self.speed_limit);
            x[2 * k + 1] =
                x[2 * k + 1].clamp(-self.config.max_turn_rate, self.config.max_turn_rate);
        }
        x
    }

    /// The commanded controls at time `t`.
    fn command(&self, x: &[f64; PARAMS], t: f64) -> (f64, f64) {
        let span = self.config.horizon / (KNOTS - 1) as f64;
        let k = ((t / span).floor() as usize).min(KNOTS - 2);
        let f = ((t - k as f64 * span) / span).clamp(0.0, 1.0);
        (
            x[2 * k] + f * (x[2 * k + 2] - x[2 * k]),
            x[2 * k + 1] + f * (x[2 * k + 3] - x[2 * k + 1]),
        )
    }

    fn first_control(&self, x: &[f64; PARAMS]) -> (f64, f64) {
        let (v, w) = self.command(x, 0.0);
        let dt = self.config.dt;
        (
            limit(self.twist.v, v, self.config.max_accel * dt),
            limit(self.twist.w, w, self.config.max_turn_accel * dt),
        )
    }

    /// Predicted poses and the cost of the controls `x`.
    fn rollout(&self, x: &[f64; PARAMS]) -> (Vec<Pose2>, f64) {
        let c = self.config;
        let steps = (c.horizon / c.dt).round() as usize;
        let mut pose = self.pose;
        let (mut v, mut w) = (self.twist.v, self.twist.w);
        let mut poses = Vec::with_capacity(steps + 1);
        poses.push(pose);
        let mut cost = 0.0;
        let end = self.reference.length();
        for i in 0..steps {
            let t = i as f64 * c.dt;
            let (vc, wc) = self.command(x, t);
            v = limit(v, vc, c.max_accel * c.dt);
            w = limit(w, wc, c.max_turn_accel * c.dt);
            pose = Pose2::new(
                pose.x + v * pose.yaw.cos() * c.dt,
                pose.y + v * pose.yaw.sin() * c.dt,
                pose.yaw + w * c.dt,
            );
            poses.push(pose);
            // Where the robot should be by now, slowing for the end of the path.
            let s_ref = (self.start_s + self.speed_limit * (t + c.dt)).min(end);
            let (r, heading) = self.reference.at(s_ref);
            let e = pose.position().distance(r);
            let yaw_err = angle_diff(pose.yaw, heading);
            let near_end = end - s_ref < 0.5;
            cost += e * e
                + if near_end {
                    0.0
                } else {
                    0.3 * yaw_err * yaw_err
                };
            let d = self.field.at(pose.position());
            if d <= 0.0 {
                cost += 50.0;
            } else if d < c.clearance {
                let gap = c.clearance - d;
                cost += 20.0 * gap * gap;
            }
        }
        // Smooth controls.
        for k in 1..KNOTS {
            let dv = x[2 * k] - x[2 * k - 2];
            let dw = x[2 * k + 1] - x[2 * k - 1];
            cost += 0.1 * dv * dv + 0.05 * dw * dw;
        }
        (poses, cost * c.dt)
    }

    fn cost(&self, x: &[f64; PARAMS]) -> f64 {
        self.rollout(x).1
    }

    fn descend(&self, mut x: [f64; PARAMS]) -> ([f64; PARAMS], f64) {
        let mut fx = self.cost(&x);
        let mut step = 0.5;
        for _ in 0..self.config.iterations {
            let mut grad = [0.0; PARAMS];
            for i in 0..PARAMS {
                let h = 1e-3;
                let (mut a, mut b) = (x, x);
                a[i] += h;
                b[i] -= h;
                grad[i] = (self.cost(&a) - self.cost(&b)) / (2.0 * h);
            }
            let norm: f64 = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
            if norm < 1e-6 {
                break;
            }
            let mut improved = false;
            for _ in 0..6 {
                let mut y = x;
                for i in 0..PARAMS {
                    y[i] -= step * grad[i] / norm;
                }
                let y = self.project(y);
                let fy = self.cost(&y);
                if fy < fx {
                    x = y;
                    fx = fy;
                    step *= 1.5;
                    improved = true;
                    break;
                }
                step *= 0.4;
            }
            if !improved {
                break;
            }
        }
        (x, fx)
    }
}

/// The part of `path` from the point nearest to `p` on, about `ahead` metres long, with
/// points every 0.2 m at most: the controller never needs more than its horizon.
fn local_window(path: &[Vec2], p: Vec2, ahead: f64) -> Vec<Vec2> {
    let nearest = (1..path.len())
        .map(|i| (i, closest_on_segment(p, path[i - 1], path[i])))
        .min_by(|a, b| a.1.distance(p).total_cmp(&b.1.distance(p)));
    let Some((i, from)) = nearest else {
        return path.to_vec();
    };
    let mut window = vec![from];
    let mut length = 0.0;
    for q in &path[i..] {
        let last = window[window.len() - 1];
        let d = last.distance(*q);
        if d < 0.2 && q != path.last().unwrap_or(q) {
            continue;
        }
        length += d;
        window.push(*q);
        if length > ahead {
            break;
        }
    }
    if window.len() < 2 {
        window.push(from);
    }
    window
}

fn limit(from: f64, to: f64, by: f64) -> f64 {
    from + (to - from).clamp(-by, by)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::arastar::Costmap;
    use schemas::common::Platform;

    fn open_field() -> (Costmap, DistanceField) {
        let map = Costmap {
            origin: Vec2::new(-10.0, -10.0),
            width: 150,
            height: 100,
            resolution: 0.2,
            cost: vec![1.0; 150 * 100],
        };
        let field = DistanceField::new(&map);
        (map, field)
    }

    fn drive(
        mpc: &mut Mpc,
        mut pose: Pose2,
        path: &[Vec2],
        field: &DistanceField,
        secs: f64,
    ) -> Pose2 {
        let mut twist = Twist2::default();
        let dt = mpc.config.dt;
        for _ in 0..(secs / dt) as usize {
            let out = mpc.solve(pose, twist, path, field, 1.0);
            twist = out.twist;
            pose = Pose2::new(
                pose.x + twist.v * pose.yaw.cos() * dt,
                pose.y + twist.v * pose.yaw.sin() * dt,
                pose.yaw + twist.w * dt,
            );
        }
        pose
    }

    #[test]
    fn it_tracks_a_path_to_its_end() {
        let (_, field) = open_field();
        let mut mpc = Mpc::new(MpcConfig::new(Platform::Husky.limits()));
        let path = [
            Vec2::new(0.0, 0.0),
            Vec2::new(5.0, 0.0),
            Vec2::new(8.0, 3.0),
        ];
        let end = drive(&mut mpc, Pose2::new(0.0, 0.5, 0.0), &path, &field, 15.0);
        assert!(
            end.position().distance(Vec2::new(8.0, 3.0)) < 0.5,
            "{end:?}"
        );
    }

    #[test]
    fn a_path_behind_is_reached_by_turning_first() {
        let (_, field) = open_field();
        let mut mpc = Mpc::new(MpcConfig::new(Platform::Husky.limits()));
        let path = [Vec2::new(0.0, 0.0), Vec2::new(-4.0, 0.0)];
        let end = drive(&mut mpc, Pose2::new(0.0, 0.0, 0.0), &path, &field, 15.0);
        assert!(
            end.position().distance(Vec2::new(-4.0, 0.0)) < 0.5,
            "{end:?}"
        );
    }

    #[test]
    fn the_distance_field_measures_to_the_nearest_obstacle() {
        let (mut map, _) = open_field();
        map.cost[50 * 150 + 75] = f32::INFINITY;
        let field = DistanceField::new(&map);
        let obstacle = map.centre((75, 50));
        assert_eq!(field.at(obstacle), 0.0);
        let d = field.at(Vec2::new(obstacle.x + 1.0, obstacle.y));
        assert!((d - 1.0).abs() < 0.05, "{d}");
    }
}
