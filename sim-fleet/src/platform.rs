//! The simulated platforms' physical limits.

use schemas::common::Platform;

/// Kinematic limits and footprint of a differential-drive platform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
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

impl Limits {
    /// Figures from the vendors' data sheets, rounded: Husky A200 tops out at 1.0 m/s and is
    /// 0.99 × 0.67 m; RoMan is larger and slower.
    pub fn of(platform: Platform) -> Limits {
        match platform {
            Platform::Husky => Limits {
                max_speed: 1.0,
                max_turn_rate: 1.5,
                max_accel: 1.0,
                max_turn_accel: 3.0,
                radius: 0.45,
            },
            Platform::HuskyUr5 => Limits {
                max_speed: 0.8,
                max_turn_rate: 1.2,
                max_accel: 0.8,
                max_turn_accel: 2.5,
                radius: 0.5,
            },
            Platform::Roman => Limits {
                max_speed: 0.7,
                max_turn_rate: 1.0,
                max_accel: 0.6,
                max_turn_accel: 2.0,
                radius: 0.6,
            },
        }
    }
}
