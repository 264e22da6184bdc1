//! `robot-agent`: one robot's agent as its own process.

use clap::Parser;
use fleet_net::{Mode, NetArgs, Shutdown};
use robot_agent::AgentConfig;
use schemas::common::Platform;

/// Runs one robot: takes grounded commands, plans and executes missions, reports back.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    /// The robot's name, as operators address it (and as the scenario names it).
    #[arg(long)]
    name: String,
    /// Platform: husky, husky-ur5 or roman.
    #[arg(long, value_parser = parse_platform)]
    platform: Platform,
    /// Planning domain file (conditions and action templates); the shipped one by default.
    #[arg(long)]
    domain: Option<std::path::PathBuf>,
    #[command(flatten)]
    net: NetArgs,
}

fn parse_platform(s: &str) -> Result<Platform, String> {
    Platform::from_name(s)
        .ok_or_else(|| format!("unknown platform {s:?}: expected husky, husky-ur5 or roman"))
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    fleet_net::logging::init();
    let cli = Cli::parse();
    if !schemas::keys::valid_name(&cli.name) {
        anyhow::bail!(
            "robot name {:?} cannot be part of a key expression (no spaces, '/', '*', '$', '?', '#', '@')",
            cli.name
        );
    }
    let mut config = AgentConfig::new(cli.name, cli.platform, cli.net.keys())?;
    if let Some(path) = &cli.domain {
        config.domain = robot_agent::domain::Library::load(path)?;
    }
    tracing::info!(connect = ?cli.net.connect, "joining the fleet");
    let session = fleet_net::open(cli.net.to_service_config(Mode::Client)?).await?;
    robot_agent::run(session, config, Shutdown::on_signals()).await?;
    Ok(())
}
