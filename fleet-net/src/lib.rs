//! Zenoh plumbing shared by every fleet binary and service.
//!
//! # Layout
//! - [`args`]: [`NetArgs`], the one set of network flags every binary flattens into its CLI
//!   (`--fleet --mode --connect --listen --no-multicast-scouting --config --cfg`), and its
//!   conversion into a [`zenoh::Config`].
//! - [`exposure`]: whether a configuration listens beyond loopback and checks who connects;
//!   such a session is refused without logins and access control unless `--insecure`.
//! - [`wire`]: typed helpers over the `schemas` codec: publish a message, decode a sample,
//!   answer a query, send a query and wait for one typed reply, all with clear errors.
//! - [`shutdown`]: the shutdown signal services take as an argument, and Ctrl-C/SIGTERM wiring.
//! - [`timing`]: stage timings (grounding, generation, planning) as tracing events, and a
//!   layer that collects them.
//! - [`presence`]: what every service declares: its liveliness token and a health queryable
//!   reporting its counters.
//! - [`logging`]: tracing set-up from `RUST_LOG`.
//! - [`mirror`] and [`world_feed`]: a local copy of the world model (a snapshot, then the
//!   change feed in revision order), resynchronised after a gap or when the world model comes
//!   back into view; every agent's behaviors and the web console keep one.
//!
//! Services never build their own sessions: the binary (or a test) opens one with
//! [`open`] and hands it over, so several services can share a process or run apart.

pub mod args;
pub mod exposure;
pub mod logging;
pub mod mirror;
pub mod presence;
pub mod shutdown;
pub mod timing;
pub mod wire;
pub mod world_feed;

pub use args::{Mode, NetArgs};
pub use shutdown::Shutdown;
pub use wire::{Counters, WireError};

/// Opens a Zenoh session, naming the failure in terms a user can act on.
pub async fn open(config: zenoh::Config) -> Result<zenoh::Session, WireError> {
    let endpoints = config.get_json("connect/endpoints").unwrap_or_default();
    zenoh::open(config).await.map_err(|e| {
        WireError::Open(format!(
            "{e} (connect endpoints: {endpoints}; is the hub or router running and reachable?)"
        ))
    })
}

/// The TCP locators `session` listens on, as endpoints another session can connect to.
pub async fn listening_endpoints(session: &zenoh::Session) -> Vec<String> {
    session
        .info()
        .locators()
        .await
        .into_iter()
        .map(|l| l.to_string())
        .collect()
}

/// A config for a client session joining `endpoints` (tools and tests): no scouting, no
/// listener, giving up if the router does not answer within seconds.
pub fn local_client_config(endpoints: &[String]) -> Result<zenoh::Config, WireError> {
    client_config_like(&NetArgs::default(), endpoints)
}

/// A router for tests and tools on one machine: it listens on a free loopback port and scouts
/// nothing, so it can reach no other host.
pub fn loopback_router_config() -> Result<zenoh::Config, WireError> {
    NetArgs {
        mode: Some(Mode::Router),
        listen: vec!["tcp/127.0.0.1:0".into()],
        no_multicast_scouting: true,
        ..NetArgs::default()
    }
    .to_config(Mode::Router)
}

/// A client of `endpoints` with `like`'s configuration file and `--cfg` settings (a login,
/// a lease), for the services a process runs beside its own session. It listens nowhere.
pub fn client_config_like(
    like: &NetArgs,
    endpoints: &[String],
) -> Result<zenoh::Config, WireError> {
    let args = NetArgs {
        mode: Some(Mode::Client),
        connect: endpoints.to_vec(),
        listen: Vec::new(),
        no_multicast_scouting: true,
        config: like.config.clone(),
        cfg: like.cfg.clone(),
        // Whatever the file listens on is cleared below; the operator's choice carries over.
        insecure: like.insecure,
        ..NetArgs::default()
    };
    let mut config = args.to_config(Mode::Client)?;
    // A listener from the configuration file belongs to the process's own session.
    config
        .insert_json5("listen/endpoints", "[]")
        .map_err(|e| WireError::Config(format!("listen/endpoints: {e}")))?;
    Ok(config)
}

/// Wall-clock time, ms since the Unix epoch (0 if the clock is before it).
pub fn unix_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as u64)
        .unwrap_or(0)
}
