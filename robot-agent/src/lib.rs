//! One robot's agent: mission planning and execution, navigation and reports, over Zenoh.
//!
//! # Layout
//! - [`bt`]: the behavior-tree engine (sequence with memory, reactive sequence and fallback,
//!   BehaviorTree.CPP halting) and the tree surgery the planner needs.
//! - [`pabt`]: the PA-BT planner (paper §3.3.1), generic over blackboard and domain.
//! - [`fact`]: facts (grounded conditions), their arguments and keys.
//! - [`tolerances`]: how near counts as there, for the conditions, the blackboard, the action
//!   leaf and navigation.
//! - [`domain`]: `data/domain.toml` (conditions and action templates per capability), the
//!   platform's planning domain.
//! - [`conditions`]: conditions as Lua expressions over the robot and world primitives.
//! - [`board`]: the mission blackboard the tree reads and writes.
//! - [`dispatch`]: the action leaf, an actionlib-style client of a behavior server.
//! - [`mission`]: action symbols → goal conditions, and the robot's sentences about them;
//!   [`dropoff`] chooses where cleared debris goes.
//! - [`executor`]: commands ("instead", "after that", "stop", "go covertly") and ticks.
//! - [`behaviors`]: the behavior servers (navigation, description, manipulation) over Zenoh.
//! - [`localise`], [`likelihood`], [`perception`]: localisation from odometry and range
//!   scans against the world model and the robot's own occupancy grid, fused by their
//!   covariances; sensor data republished in the map frame.
//! - [`lattice`], [`arastar`], [`mpc`], [`field`]: the state lattice, anytime ARA* from the
//!   goal back to the robot, model-predictive tracking, distance fields.
//! - [`estimation`]: deliberate interactive estimation, HMMs over a push's force/torque.
//! - [`covert`]: the learned covert planner's features, weights and IRL training.
//! - `fleet_net::mirror`, `fleet_net::world_feed`: each behavior's copy of the world model.
//! - [`grid`], [`planner`], [`control`]: occupancy grid from world-model obstacles, A* with
//!   shortcutting, pure-pursuit tracking.
//! - [`describe`]: scene description for `report`.
//! - [`agent`]: [`agent::run`], the agent over Zenoh.
//!
//! Agents never import the hub and never read the simulator's ground truth: they act on their
//! own odometry, their camera and the world model.

pub mod agent;
pub mod arastar;
pub mod behaviors;
pub mod board;
pub mod bt;
pub mod conditions;
pub mod control;
pub mod covert;
pub mod describe;
pub mod dispatch;
pub mod domain;
pub mod dropoff;
pub mod estimation;
pub mod executor;
pub mod fact;
pub mod field;
pub mod grid;
pub mod lattice;
pub mod likelihood;
pub mod localise;
pub mod mission;
pub mod mpc;
pub mod pabt;
pub mod perception;
pub mod planner;
pub mod tolerances;

pub use agent::{AgentConfig, AgentError, ConfigError, run};
