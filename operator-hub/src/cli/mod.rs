//! The `operator-hub` binary's subcommands, one file each (modules of `main.rs`, not of the
//! library): `main.rs` parses the command line and hands each subcommand here. `demo` and
//! `experiments` are the library's (`operator_hub::demo`, `operator_hub::experiments`).

pub mod bench;
pub mod operator;
pub mod recording;
pub mod router_config;
pub mod serve;
