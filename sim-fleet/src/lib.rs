//! The fleet simulator: a deterministic planar world with the paper's three platforms.
//!
//! # Layout
//! - The scenario format (and its obstacles' collision shapes) is the `scenario` crate's.
//! - [`world`]: [`world::SimWorld`], the true state, stepped by differential-drive kinematics
//!   with acceleration limits, a command watchdog and collisions (parry2d).
//! - [`sensors`]: drifting wheel odometry, a 60°, 10 m camera with noise and misses, a 360°
//!   range scanner and the lidar's people clusters, each from its own seeded stream, reported
//!   in the robot's odometry frame (the robot's agent localises them).
//! - [`arm`]: the arm driver (`robot/<r>/sim/arm`): pushes, grasps, lifts and places in the
//!   robot's frame, within reach; a lifted object rides with the robot until set down.
//! - [`forcetorque`]: the wrist force/torque sensor during a push, from the hidden truth.
//! - [`demonstrator`]: scripted covert-driving demonstrations for the covert planner.
//! - [`service`]: [`service::run`], the world on a clock over Zenoh.
//!
//! The simulator is the only holder of ground truth. It shares it only through the
//! `sim/truth` queryable, which tests and evaluations read and the fleet never does.

pub mod arm;
pub mod demonstrator;
pub mod forcetorque;
pub mod sensors;
pub mod service;
pub mod world;

pub use service::{SimConfig, SimError, run};
