//! Pure-pursuit path tracking with a speed profile that slows for sharp turns and the goal:
//! follow-me's tracker, on the grid paths of [`crate::navigation::planner`] that it replans every tick.
//! Paths of the lattice planner are tracked by the receding-horizon [`crate::navigation::mpc`] instead,
//! on the distance field of the lattice search's costmap.

use schemas::common::{Pose2, Twist2, Vec2};

use crate::navigation::grid::closest_on_segment;

#[derive(Debug, Clone, Copy)]
pub struct Tracker {
    pub lookahead: f64,
    pub max_speed: f64,
    pub max_turn_rate: f64,
}

impl Tracker {
    /// The velocity that follows `path` from `pose`, ending at its last point.
    pub fn command(&self, pose: Pose2, path: &[Vec2]) -> Twist2 {
        let Some(&goal) = path.last() else {
            return Twist2::default();
        };
        let target = lookahead_point(pose.position(), path, self.lookahead);
        let local = pose.to_local(target);
        let heading_error = local.y.atan2(local.x);
        let to_goal = pose.position().distance(goal);
        if heading_error.abs() > 0.8 {
            // Turn in place first: a skid-steer base turns on the spot better than it arcs.
            return Twist2 {
                v: 0.0,
                w: self.max_turn_rate.copysign(heading_error) * 0.8,
            };
        }
        let v = (self.max_speed * (1.0 - heading_error.abs() / 1.2))
            .min(0.8 * to_goal + 0.05)
            .max(0.05);
        let curvature = 2.0 * local.y / (local.x * local.x + local.y * local.y).max(1e-6);
        let w = (v * curvature).clamp(-self.max_turn_rate, self.max_turn_rate);
        Twist2 { v, w }
    }
}

/// The point `distance` ahead along `path` from the path point nearest to `p`.
fn lookahead_point(p: Vec2, path: &[Vec2], distance: f64) -> Vec2 {
    let Some(&last) = path.last() else { return p };
    if path.len() < 2 {
        return last;
    }
    // The nearest point of the path, and the segment it is on.
    let (mut i, mut from) = path
        .windows(2)
        .enumerate()
        .map(|(i, w)| (i, closest_on_segment(p, w[0], w[1])))
        .min_by(|a, b| p.distance(a.1).total_cmp(&p.distance(b.1)))
        .unwrap_or((0, path[0]));
    let mut left = distance;
    while i + 1 < path.len() {
        let to = path[i + 1];
        let seg = from.distance(to);
        if seg >= left {
            let f = left / seg.max(1e-9);
            return Vec2::new(from.x + f * (to.x - from.x), from.y + f * (to.y - from.y));
        }
        left -= seg;
        from = to;
        i += 1;
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Tracker = Tracker {
        lookahead: 0.8,
        max_speed: 1.0,
        max_turn_rate: 1.5,
    };

    #[test]
    fn drives_straight_along_a_straight_path() {
        let c = T.command(
            Pose2::new(0.0, 0.0, 0.0),
            &[Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0)],
        );
        assert!(c.v > 0.9 && c.w.abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn turns_in_place_toward_a_goal_behind() {
        let c = T.command(
            Pose2::new(0.0, 0.0, 0.0),
            &[Vec2::new(0.0, 0.0), Vec2::new(-5.0, 0.1)],
        );
        assert_eq!(c.v, 0.0);
        assert!(c.w.abs() > 1.0);
    }

    #[test]
    fn steers_toward_the_side_of_the_path() {
        let c = T.command(
            Pose2::new(0.0, 0.0, 0.0),
            &[Vec2::new(0.0, 0.0), Vec2::new(3.0, 1.0)],
        );
        assert!(c.w > 0.0 && c.v > 0.0, "left turn: {c:?}");
    }
}
