//! One robot's agent: mission execution, navigation and reports, over Zenoh.
//!
//! # Layout
//! - [`bt`]: a behavior-tree engine (sequence with memory, reactive fallback, halting).
//! - [`mission`]: action symbols → tree; the leaves `GoTo` and `Report`; capability checks.
//! - [`mirror`]: the agent's copy of the world model (snapshot + change feed, gap detection).
//! - [`grid`], [`planner`], [`control`]: occupancy grid from world-model obstacles, A* with
//!   shortcutting, pure-pursuit tracking.
//! - [`describe`]: scene description for `report`.
//! - [`agent`]: [`agent::run`], the agent over Zenoh.
//!
//! Agents never import the hub and never read the simulator's ground truth: they act on their
//! own odometry, their camera and the world model.

pub mod agent;
pub mod bt;
pub mod control;
pub mod describe;
pub mod grid;
pub mod mirror;
pub mod mission;
pub mod planner;

pub use agent::{AgentConfig, AgentError, run};
