//! The operator hub service: the operators' way into the fleet. It routes each utterance
//! through grounding to the robot it addresses, keeps each operator's dialogue, tracks the
//! fleet by liveliness, and relays robots' replies to the operator who asked, correcting
//! declared facts that a robot measured otherwise.
//!
//! It links no simulator, launcher or console: `operator-hub serve` runs it beside the world
//! model and grounding, and a deployment may run it alone.
//!
//! # Layout
//! - [`hub`]: [`run`] and [`HubConfig`]; the service is a `Hub` with one method per event
//!   (`hub/fleet.rs`: liveliness, states, restarts, the roster; `hub/missions.rs`: mission
//!   events and inconsistencies; `hub/say.rs`: utterances, one method per grounding outcome,
//!   Stop, delivery), its memory in `hub/state.rs`.
//! - [`addressing`]: which robot an utterance is for, and whether it is a plain Stop: pure
//!   functions of the words and the fleet, unit-tested.
//! - [`corrections`]: telling operators when a measurement contradicts what they declared.
//! - [`places`]: "your location is waypoint alpha": a waypoint where the robot is.
//! - [`relay`]: a robot's words to an operator, on the postcard and the JSON key.
//! - [`text_api`]: the plain-text and JSON interface for any Zenoh client; [`json`]: the JSON
//!   forms of replies, events, states and the roster.
//! - [`acl`]: the `zenohd` configuration that admits only the fleet's identities, each to
//!   its own keys (`operator-hub router-config`).

pub mod acl;
pub mod addressing;
pub mod corrections;
pub mod hub;
pub mod json;
pub mod places;
pub mod relay;
pub mod text_api;

pub use hub::MAX_IN_FLIGHT_PER_OPERATOR;
pub use hub::{HubConfig, run};
