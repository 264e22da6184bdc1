//! The operator's tools and the fleet's launcher: the `operator-hub` binary's commands.
//! The hub service itself is the `hub-service` crate; this crate runs it (`serve`), runs
//! the whole fleet in one process around it (`demo`, `experiments`, `bench-load`), talks to
//! it as an operator (`say`, `robots`, `world`, the browser console) and records runs.
//!
//! # Layout
//! - [`console`]: the operator's side of one exchange (`say`), text or JSON lines.
//! - [`demo`]: `operator-hub demo`, the fleet in one process playing a command script.
//! - [`player`]: a scenario's fleet in this process, and script lines played through it
//!   (`demo`, `experiments`); [`transcript`]: where their words go.
//! - [`experiments`]: `operator-hub experiments`, the paper's experiments in turn, and
//!   `docs/reports/experiments.md` from them.
//! - [`embedded`]: running the world model, grounding, the simulator and agents in this
//!   process, each on its own Zenoh session joined to the hub's router session.
//! - [`roster`]: `operator-hub robots`.
//! - [`script`]: command scripts (`demo < SCRIPT`, the acceptance tests): lines, `&`, `!sleep`.
//! - [`load`]: `operator-hub bench-load`, the hub under many robots, measured.
//! - [`world_cli`]: `operator-hub world`.
//! - [`web`]: the operator console in the browser, served by `serve` and `demo`.
//! - [`recording`]: `record`, `replay`, `inspect`: runs of the fleet in MCAP.
//!
//! The binary (`main.rs`) is only the CLI: `demo`, `serve`, `say`, `robots`, `world`,
//! `router-config`, `bench-load`.

pub mod console;
pub mod demo;
pub mod embedded;
pub mod experiments;
pub mod load;
pub mod player;
pub mod recording;
pub mod roster;
pub mod script;
pub mod transcript;
pub mod web;
pub mod world_cli;
