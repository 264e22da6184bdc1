//! `sim-fleet`: the simulator as its own process.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use fleet_net::{Mode, NetArgs, Shutdown};
use sim_fleet::{Scenario, SimConfig};

/// Simulates a fleet's platforms, sensors and world from a scenario file.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    /// Scenario file (TOML, see docs/scenario.md).
    #[arg(long, default_value = "scenarios/field.toml")]
    scenario: PathBuf,
    /// Random seed for sensor noise [default: the scenario's `seed`].
    #[arg(long)]
    seed: Option<u64>,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    #[command(flatten)]
    net: NetArgs,
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    fleet_net::logging::init();
    let cli = Cli::parse();
    let scenario = Scenario::load(&cli.scenario)?;
    let mut config = SimConfig::new(scenario, cli.net.keys());
    config.speed = cli.speed;
    if let Some(seed) = cli.seed {
        config.seed = seed;
    }
    tracing::info!(connect = ?cli.net.connect, "joining the fleet");
    let session = fleet_net::open(cli.net.to_service_config(Mode::Client)?).await?;
    sim_fleet::run(session, config, Shutdown::on_signals())
        .await
        .context("simulator stopped")
}
