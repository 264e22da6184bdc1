//! The operator hub: the operator's entry point to the fleet.
//!
//! # Layout
//! - [`hub`]: [`hub::run`], the hub service: addressing, grounding requests, command delivery
//!   with retries under one command id, per-operator dialogue context, the roster from
//!   liveliness, relaying robots' mission events to the operator who asked.
//! - [`corrections`]: telling operators when a measurement contradicts what they declared.
//! - [`console`]: the operator's side of one exchange (`say`), text or JSON lines.
//! - [`embedded`]: running the world model, grounding, the simulator and agents in this
//!   process, each on its own Zenoh session joined to the hub's router session.
//! - [`roster`]: `operator-hub robots`.
//!
//! The binary (`main.rs`) is only the CLI: `demo`, `serve`, `say`, `robots`.

pub mod console;
pub mod corrections;
pub mod embedded;
pub mod hub;
pub mod roster;
