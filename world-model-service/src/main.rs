//! `world-model-service`: the world model as its own process.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use fleet_net::{Mode, NetArgs, Shutdown};
use world_model_service::WorldModelConfig;

/// Serves the fleet's world model over Zenoh.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    /// Scenario file whose map knowledge (regions, waypoints, objects marked `known`)
    /// the model starts with.
    #[arg(long)]
    map: Option<PathBuf>,
    /// Database file that keeps the model across restarts (created if missing); without
    /// one the model lives in memory.
    #[arg(long)]
    db: Option<PathBuf>,
    #[command(flatten)]
    net: NetArgs,
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    fleet_net::logging::init();
    let cli = Cli::parse();
    let mut config = WorldModelConfig::new(cli.net.keys());
    if let Some(db) = &cli.db {
        // Refuse a bad database now, before waiting for the network.
        world_model_service::store::Store::open(db)
            .with_context(|| format!("opening {}", db.display()))?;
    }
    config.db = cli.db.clone();
    if let Some(path) = &cli.map {
        config.initial = scenario::Scenario::load(path)?.map_knowledge();
    }
    tracing::info!(connect = ?cli.net.connect, "joining the fleet");
    let session = fleet_net::open(cli.net.to_service_config(Mode::Client)?).await?;
    world_model_service::run(session, config, Shutdown::on_signals()).await?;
    Ok(())
}
