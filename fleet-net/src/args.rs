//! The network flags of every binary, modelled on zenoh's own examples.

use clap::{Args, ValueEnum};

use crate::WireError;

/// Endpoint used when a non-router process is given nowhere to connect: the default
/// listening endpoint of `operator-hub serve` and `operator-hub demo`.
pub const DEFAULT_HUB_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// How long a client waits for its router before giving up, ms.
pub const CLIENT_CONNECT_TIMEOUT_MS: u64 = 5000;

/// Fleet used when none is named.
pub const DEFAULT_FLEET: &str = "default";

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Mode {
    /// Joins the mesh directly; connects to and accepts other peers.
    Peer,
    /// Talks only through the router it connects to.
    Client,
    /// Routes for clients and peers (what `zenohd` is).
    Router,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Client => "client",
            Mode::Router => "router",
        }
    }
}

/// Zenoh network flags, flattened into each binary's CLI.
#[derive(Debug, Clone, Args)]
pub struct NetArgs {
    /// Fleet name: the first chunk of every key, so several fleets can share routers.
    #[arg(long, env = "FLEET", default_value = DEFAULT_FLEET, global = true)]
    pub fleet: String,
    /// Zenoh mode of this process [default: depends on the command].
    #[arg(long, value_enum, global = true)]
    pub mode: Option<Mode>,
    /// Endpoint to connect to, e.g. tcp/10.0.0.2:7447 (repeatable). Without one, a peer or
    /// client connects to tcp/127.0.0.1:7447, where `operator-hub serve` listens by default.
    #[arg(short = 'e', long, global = true)]
    pub connect: Vec<String>,
    /// Endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).
    #[arg(short = 'l', long, global = true)]
    pub listen: Vec<String>,
    /// Disable multicast scouting (discovery of peers and routers on the LAN).
    #[arg(long, global = true)]
    pub no_multicast_scouting: bool,
    /// A zenoh JSON5 configuration file; flags given here override it.
    #[arg(long, value_name = "FILE", global = true)]
    pub config: Option<std::path::PathBuf>,
    /// Extra zenoh configuration as KEY:VALUE, VALUE in JSON5 (repeatable), e.g.
    /// --cfg 'transport/link/tx/lease:2000'.
    #[arg(long = "cfg", value_name = "KEY:VALUE", global = true)]
    pub cfg: Vec<String>,
    /// Listen beyond loopback with no logins or access control: anyone who reaches this
    /// process may command the robots. Without it such a configuration is refused.
    #[arg(long, global = true)]
    pub insecure: bool,
}

impl Default for NetArgs {
    fn default() -> Self {
        Self {
            fleet: DEFAULT_FLEET.to_string(),
            mode: None,
            connect: Vec::new(),
            listen: Vec::new(),
            no_multicast_scouting: false,
            config: None,
            cfg: Vec::new(),
            insecure: false,
        }
    }
}

impl NetArgs {
    /// Checks the fleet name can be a key chunk.
    pub fn validate(&self) -> Result<(), WireError> {
        schemas::keys::check_name(&self.fleet).map_err(|e| {
            let shown: String = self
                .fleet
                .chars()
                .take(schemas::keys::MAX_NAME_BYTES)
                .collect();
            WireError::Config(format!("fleet name {shown:?}: {e}"))
        })
    }

    pub fn keys(&self) -> schemas::keys::Keys {
        schemas::keys::Keys::new(self.fleet.clone())
    }

    /// Builds the zenoh configuration for a tool (`say`, `robots`), with `default_mode` when
    /// `--mode` is not given: a client gives up within seconds if its router is not there.
    pub fn to_config(&self, default_mode: Mode) -> Result<zenoh::Config, WireError> {
        self.build(default_mode, false)
    }

    /// Builds the zenoh configuration for a long-running service: whatever the mode, it waits
    /// for its router or peers and reconnects after an outage, so a fleet's processes can
    /// start in any order.
    pub fn to_service_config(&self, default_mode: Mode) -> Result<zenoh::Config, WireError> {
        self.build(default_mode, true)
    }

    fn build(&self, default_mode: Mode, patient: bool) -> Result<zenoh::Config, WireError> {
        self.validate()?;
        let mut config = match &self.config {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| WireError::Config(format!("zenoh config {}: {e}", path.display())))?,
            None => zenoh::Config::default(),
        };
        let mode = self.mode.unwrap_or(default_mode);
        insert(&mut config, "mode", &json_str(mode.as_str()))?;
        let mut connect = self.connect.clone();
        if connect.is_empty() && mode != Mode::Router && self.config.is_none() {
            connect.push(DEFAULT_HUB_ENDPOINT.to_string());
        }
        if !connect.is_empty() {
            insert(&mut config, "connect/endpoints", &json_list(&connect))?;
            if mode == Mode::Client && !patient {
                // A client (the operator's `say`, `robots`) is useless without its router:
                // fail within seconds with a clear error rather than wait forever.
                insert(
                    &mut config,
                    "connect/timeout_ms",
                    &CLIENT_CONNECT_TIMEOUT_MS.to_string(),
                )?;
                insert(&mut config, "connect/exit_on_failure", "true")?;
            } else {
                // Services keep retrying instead of failing at start-up: a fleet's processes
                // start in any order and links come back.
                insert(&mut config, "connect/timeout_ms", "-1")?;
                insert(&mut config, "connect/exit_on_failure", "false")?;
            }
        }
        if !self.listen.is_empty() {
            insert(&mut config, "listen/endpoints", &json_list(&self.listen))?;
        }
        if self.no_multicast_scouting {
            insert(&mut config, "scouting/multicast/enabled", "false")?;
        }
        for pair in &self.cfg {
            let (key, value) = pair
                .split_once(':')
                .ok_or_else(|| WireError::Config(format!("--cfg {pair:?}: expected KEY:VALUE")))?;
            insert(&mut config, key, value)?;
        }
        crate::exposure::Exposure::of(&config).check(self.insecure)?;
        Ok(config)
    }
}

fn insert(config: &mut zenoh::Config, key: &str, json5: &str) -> Result<(), WireError> {
    config
        .insert_json5(key, json5)
        .map_err(|e| WireError::Config(format!("zenoh config {key} = {json5}: {e}")))
}

fn json_str(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| json_str(s)).collect();
    format!("[{}]", quoted.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_become_zenoh_config() {
        let args = NetArgs {
            fleet: "f".into(),
            connect: vec!["tcp/127.0.0.1:9000".into()],
            listen: vec!["tcp/127.0.0.1:0".into()],
            no_multicast_scouting: true,
            cfg: vec!["transport/link/tx/lease:2000".into()],
            ..NetArgs::default()
        };
        let config = args.to_config(Mode::Peer).expect("valid");
        let json = format!("{config}");
        assert!(json.contains("tcp/127.0.0.1:9000"), "{json}");
        assert!(json.contains("2000"), "{json}");
    }

    #[test]
    fn bad_cfg_pairs_and_fleet_names_are_refused() {
        let args = NetArgs {
            fleet: "f".into(),
            cfg: vec!["nocolon".into()],
            ..NetArgs::default()
        };
        assert!(args.to_config(Mode::Peer).is_err());
        let args = NetArgs {
            fleet: "a/b".into(),
            ..NetArgs::default()
        };
        assert!(args.to_config(Mode::Peer).is_err());
    }
}
