//! One robot's agent: mission planning and execution, navigation and reports, over Zenoh.
//!
//! # Layout
//! Each directory uses only those listed before it, and within `navigation/` and `planning/`
//! each module only those listed before it there.
//! - [`navigation`]: getting the base there, without I/O.
//!   - [`navigation::grid`]: occupancy grid from world-model obstacles, inflated by the
//!     robot's footprint; the robot's scanned cells and the zones it keeps away from added.
//!   - [`navigation::planner`], [`navigation::control`]: A* on the grid with shortcutting
//!     and pure-pursuit tracking, follow-me's short replans; [`navigation::planner::PlanError`]
//!     for both planners.
//!   - [`navigation::lattice`]: the state lattice (16 headings, curvature-limited primitives).
//!   - [`navigation::arastar`]: anytime ARA* over it from the goal back to the robot.
//!   - [`navigation::field`]: distance fields over a costmap.
//!   - [`navigation::mpc`]: model-predictive tracking of the lattice path.
//!   - [`navigation::covert`]: the learned covert planner's features, weights, IRL training
//!     and costmap.
//! - [`perception`]: the perception node: localisation from odometry and range scans against
//!   the world model and the robot's own occupancy grid, fused by their covariances
//!   ([`perception::localise`], on the scan matcher's [`perception::likelihood`] field);
//!   sensor data republished in the map frame.
//! - [`planning`]: missions as behavior trees, without I/O.
//!   - [`planning::bt`]: the behavior-tree engine (sequence with memory, reactive sequence
//!     and fallback, BehaviorTree.CPP halting) and the tree surgery the planner needs.
//!   - [`planning::pabt`]: the PA-BT planner (paper §3.3.1), generic over blackboard and
//!     domain.
//!   - [`planning::fact`]: facts (grounded conditions), their arguments and keys.
//!   - [`planning::tolerances`]: how near counts as there, for the conditions, the
//!     blackboard, the action leaf and navigation.
//!   - [`planning::conditions`]: conditions as Lua expressions over the robot and world
//!     primitives.
//!   - [`planning::board`]: the mission blackboard the tree reads and writes.
//!   - [`planning::dispatch`]: the action leaf, an actionlib-style client of a behavior
//!     server.
//!   - [`planning::domain`]: `data/domain.toml` (conditions and action templates per
//!     capability), the platform's planning domain.
//!   - [`planning::dropoff`]: where cleared debris goes.
//!   - [`planning::mission`]: action symbols → goal conditions, and the robot's sentences
//!     about them.
//!   - [`planning::executor`]: commands ("instead", "after that", "stop", "go covertly") and
//!     ticks.
//! - [`estimation`]: deliberate interactive estimation, HMMs over a push's force/torque
//!   ([`estimation::hmm`]).
//! - [`behaviors`]: the behavior servers over Zenoh: [`behaviors::server`] (the protocol),
//!   [`behaviors::navigation`] with [`behaviors::drive`] (planning and tracking per goal),
//!   [`behaviors::description`] with [`behaviors::describe`] (scene sentences for `report`),
//!   [`behaviors::manipulation`].
//! - `fleet_net::mirror`, `fleet_net::world_feed`: each behavior's copy of the world model.
//! - [`agent`]: [`agent::run`], the agent over Zenoh.
//!
//! Agents never import the hub and never read the simulator's ground truth: they act on their
//! own odometry, their camera and the world model.

pub mod agent;
pub mod behaviors;
pub mod estimation;
pub mod navigation;
pub mod perception;
pub mod planning;

pub use agent::{AgentConfig, AgentError, ConfigError, run};
