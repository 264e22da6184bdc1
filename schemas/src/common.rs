//! Geometry and platform vocabulary shared by every message.
//!
//! Frame: metres, x forward, y left, yaw counter-clockwise in radians (ROS REP-103), in the
//! fleet's one global `map` frame.

use serde::{Deserialize, Serialize};

/// A point or a planar vector in the map frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vec2 {
    pub x: f64,
    pub y: f64,
}

impl Vec2 {
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    pub fn distance(self, other: Vec2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }
}

/// A planar pose: position and heading (yaw, radians, counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl Pose2 {
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    pub fn position(self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// `p` expressed in this pose's body frame (x forward, y left).
    pub fn to_local(self, p: Vec2) -> Vec2 {
        let (dx, dy) = (p.x - self.x, p.y - self.y);
        let (s, c) = self.yaw.sin_cos();
        Vec2::new(c * dx + s * dy, -s * dx + c * dy)
    }

    /// The body-frame point `local` in the frame this pose is expressed in.
    pub fn to_world(self, local: Vec2) -> Vec2 {
        let (s, c) = self.yaw.sin_cos();
        Vec2::new(
            self.x + c * local.x - s * local.y,
            self.y + s * local.x + c * local.y,
        )
    }

    /// The body-frame pose `local` in the frame this pose is expressed in (`self ⊕ local`).
    pub fn compose(self, local: Pose2) -> Pose2 {
        let p = self.to_world(local.position());
        Pose2::new(p.x, p.y, angle_diff(self.yaw + local.yaw, 0.0))
    }

    /// `other` expressed in this pose's body frame; `self.compose(self.relative(o)) == o`.
    pub fn relative(self, other: Pose2) -> Pose2 {
        let p = self.to_local(other.position());
        Pose2::new(p.x, p.y, angle_diff(other.yaw, self.yaw))
    }
}

/// `a - b` wrapped to (-π, π]; `angle_diff(a, 0.0)` wraps `a`. By remainder rather than
/// `atan2(sin, cos)`, so an angle already in range comes back unchanged, to the bit.
pub fn angle_diff(a: f64, b: f64) -> f64 {
    use std::f64::consts::PI;
    let mut d = (a - b) % (2.0 * PI);
    if d > PI {
        d -= 2.0 * PI;
    } else if d <= -PI {
        d += 2.0 * PI;
    }
    d
}

/// Signed distance from `p` to the box of half extents `half` centred on `pose` and turned
/// with it: outside, to its nearest point; inside, negative, minus the depth to the nearest
/// side. The footprint of an object (`Geometry::Box`) is such a box.
pub fn box_signed_distance(pose: Pose2, half: Vec2, p: Vec2) -> f64 {
    let l = pose.to_local(p);
    let (ex, ey) = (l.x.abs() - half.x, l.y.abs() - half.y);
    if ex <= 0.0 && ey <= 0.0 {
        // Inside: to the nearer side.
        ex.max(ey)
    } else {
        ex.max(0.0).hypot(ey.max(0.0))
    }
}

/// Distance from `p` to the box of [`box_signed_distance`], 0 inside it.
pub fn box_distance(pose: Pose2, half: Vec2, p: Vec2) -> f64 {
    box_signed_distance(pose, half, p).max(0.0)
}

/// Linear and angular velocity of a differential-drive base in its body frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist2 {
    /// Forward speed, m/s.
    pub v: f64,
    /// Turn rate, rad/s, counter-clockwise.
    pub w: f64,
}

/// The three platforms of the paper's experiments (§4, Figure 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Platform {
    /// Clearpath Husky A200: drive and camera.
    Husky,
    /// Husky with a UR5 arm and a Robotiq FT300 force/torque sensor: drive, camera, push.
    HuskyUr5,
    /// ARL RoMan mobile manipulator: drive, camera, grasp, lift, place.
    Roman,
}

/// What a platform can do; the robot agent builds its planning domain from these.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Capability {
    Drive,
    Camera,
    Push,
    ForceTorque,
    Grasp,
    Lift,
    Place,
}

impl Platform {
    pub const ALL: [Platform; 3] = [Platform::Husky, Platform::HuskyUr5, Platform::Roman];

    /// The name used in scenario files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Platform::Husky => "husky",
            Platform::HuskyUr5 => "husky-ur5",
            Platform::Roman => "roman",
        }
    }

    pub fn from_name(name: &str) -> Option<Platform> {
        Platform::ALL.into_iter().find(|p| p.name() == name)
    }

    pub fn capabilities(self) -> &'static [Capability] {
        use Capability::*;
        match self {
            Platform::Husky => &[Drive, Camera],
            // A UR5 with a two-finger gripper: it pushes, and grasps what fits its fingers
            // and its 5 kg payload.
            Platform::HuskyUr5 => &[Drive, Camera, Push, ForceTorque, Grasp, Lift, Place],
            Platform::Roman => &[Drive, Camera, Grasp, Lift, Place],
        }
    }
}

impl std::fmt::Display for Platform {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Kinematic limits and footprint of a differential-drive platform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformLimits {
    /// Top forward speed, m/s.
    pub max_speed: f64,
    /// Top turn rate, rad/s.
    pub max_turn_rate: f64,
    /// Linear acceleration limit, m/s².
    pub max_accel: f64,
    /// Angular acceleration limit, rad/s².
    pub max_turn_accel: f64,
    /// Radius of the circle that bounds the footprint, m.
    pub radius: f64,
}

impl PlatformLimits {
    /// Figures from the vendors' data sheets, rounded: Husky A200 tops out at 1.0 m/s and is
    /// 0.99 × 0.67 m; RoMan is larger and slower.
    pub fn of(platform: Platform) -> PlatformLimits {
        match platform {
            Platform::Husky => PlatformLimits {
                max_speed: 1.0,
                max_turn_rate: 1.5,
                max_accel: 1.0,
                max_turn_accel: 3.0,
                radius: 0.45,
            },
            Platform::HuskyUr5 => PlatformLimits {
                max_speed: 0.8,
                max_turn_rate: 1.2,
                max_accel: 0.8,
                max_turn_accel: 2.5,
                radius: 0.5,
            },
            Platform::Roman => PlatformLimits {
                max_speed: 0.7,
                max_turn_rate: 1.0,
                max_accel: 0.6,
                max_turn_accel: 2.0,
                radius: 0.6,
            },
        }
    }
}

impl Platform {
    pub fn limits(self) -> PlatformLimits {
        PlatformLimits::of(self)
    }
}

/// The error half of a query reply: a service answers a request it cannot serve with this.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServiceError {
    /// What went wrong, for people.
    pub message: String,
}

impl ServiceError {
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

impl std::fmt::Display for ServiceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// Request for a service's health counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthQuery;

/// A service's health: what it refused and how long it has run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServiceHealth {
    /// Role and name, e.g. `world/world-model`, `robot/husky`.
    pub service: String,
    /// Payloads that did not decode and were refused or dropped.
    pub malformed: u64,
    pub uptime_ms: u64,
    /// What else the service counts, by name (the grounding service: its lookup table's
    /// hits, misses, invalidations, size, idle time).
    pub counters: Vec<Count>,
}

/// One named counter of a service.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Count {
    pub name: String,
    pub value: u64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn angles_wrap_to_a_half_open_turn() {
        assert_eq!(angle_diff(0.3, 0.1), 0.3 - 0.1);
        assert_eq!(angle_diff(PI, 0.0), PI);
        assert_eq!(angle_diff(-PI, 0.0), PI, "-π is π: the range is (-π, π]");
        assert!((angle_diff(3.0 * PI / 2.0, 0.0) + FRAC_PI_2).abs() < 1e-12);
        assert!((angle_diff(-0.1, 2.0 * PI - 0.1)).abs() < 1e-12);
        for a in [-3.0, -1.0, 0.0, 0.5, 3.1] {
            assert_eq!(angle_diff(a, 0.0), a, "in range, unchanged");
        }
    }

    #[test]
    fn composing_with_the_relative_pose_gives_the_pose_back() {
        let a = Pose2::new(1.0, -2.0, 2.5);
        let o = Pose2::new(-3.0, 4.0, -2.9);
        let back = a.compose(a.relative(o));
        assert!((back.x - o.x).abs() < 1e-12 && (back.y - o.y).abs() < 1e-12);
        assert!(angle_diff(back.yaw, o.yaw).abs() < 1e-12);
        assert!(back.yaw > -PI && back.yaw <= PI);
    }

    #[test]
    fn a_box_is_as_far_as_its_nearest_point_and_negative_inside() {
        // 2 m × 1 m, turned a quarter: 1 m along y, 0.5 m along x from its centre at (1, 1).
        let pose = Pose2::new(1.0, 1.0, FRAC_PI_2);
        let half = Vec2::new(1.0, 0.5);
        let near = |p: Vec2, d: f64| {
            assert!(
                (box_signed_distance(pose, half, p) - d).abs() < 1e-12,
                "{p:?}"
            );
            assert!(
                (box_distance(pose, half, p) - d.max(0.0)).abs() < 1e-12,
                "{p:?}"
            );
        };
        near(Vec2::new(2.5, 1.0), 1.0);
        near(Vec2::new(1.0, 3.0), 1.0);
        // Off a corner (1.5, 2): diagonally.
        near(Vec2::new(2.5, 3.0), 2f64.sqrt());
        near(Vec2::new(1.0, 1.0), -0.5);
        near(Vec2::new(1.0, 1.8), -0.2);
        assert_eq!(box_distance(pose, half, Vec2::new(1.2, 1.1)), 0.0);
    }
}
