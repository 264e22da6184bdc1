//! The operator hub: the operator's entry point to the fleet.
//!
//! # Layout
//! - [`hub`]: [`hub::run`], the hub service: addressing, grounding requests, command delivery
//!   with retries under one command id, per-operator dialogue context, the roster from
//!   liveliness, relaying robots' mission events to the operator who asked.
//! - [`corrections`]: telling operators when a measurement contradicts what they declared.
//! - [`places`]: "your location is waypoint alpha": a waypoint where the robot is.
//! - [`console`]: the operator's side of one exchange (`say`), text or JSON lines.
//! - [`acl`]: the router configuration that admits only the fleet's identities
//!   (`router-config`).
//! - [`json`]: the JSON forms of replies, events, states and the roster, for `say --json`
//!   and the hub's text interface.
//! - [`demo`]: `operator-hub demo`, the fleet in one process playing a command script.
//! - [`player`]: a scenario's fleet in this process, and script lines played through it
//!   (`demo`, `experiments`); [`transcript`]: where their words go.
//! - [`experiments`]: `operator-hub experiments`, the paper's experiments in turn, and
//!   `docs/experiments.md` from them.
//! - [`embedded`]: running the world model, grounding, the simulator and agents in this
//!   process, each on its own Zenoh session joined to the hub's router session.
//! - [`roster`]: `operator-hub robots`.
//! - [`script`]: command scripts (`demo < SCRIPT`, the acceptance tests): lines, `&`, `!sleep`.
//! - [`load`]: `operator-hub bench-load`, the hub under many robots, measured.
//! - [`text_api`]: the hub's plain-text and JSON interface for any Zenoh client.
//! - [`world_cli`]: `operator-hub world`.
//! - [`web`]: the operator console in the browser, served by `serve` and `demo`.
//! - [`recording`]: `record`, `replay`, `inspect`: runs of the fleet in MCAP.
//!
//! The binary (`main.rs`) is only the CLI: `demo`, `serve`, `say`, `robots`, `world`,
//! `router-config`, `bench-load`.

pub mod acl;
pub mod console;
pub mod corrections;
pub mod demo;
pub mod embedded;
pub mod experiments;
pub mod hub;
pub mod json;
pub mod load;
pub mod places;
pub mod player;
pub mod recording;
pub mod roster;
pub mod script;
pub mod text_api;
pub mod transcript;
pub mod web;
pub mod world_cli;
