//! `grounding-service`: language grounding as its own process.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use fleet_net::{Mode, NetArgs, Shutdown};
use grounding_service::lexicon::Lexicon;
use grounding_service::{GroundingConfig, MinimalGrounder};

/// Grounds operators' utterances against the fleet's world model.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    /// Lexicon file [default: the shipped data/lexicon.toml].
    #[arg(long)]
    lexicon: Option<PathBuf>,
    #[command(flatten)]
    net: NetArgs,
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    fleet_net::logging::init();
    let cli = Cli::parse();
    let lexicon = match &cli.lexicon {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            Lexicon::parse(&path.display().to_string(), &text)?
        }
        None => Lexicon::shipped(),
    };
    let config = GroundingConfig {
        keys: cli.net.keys(),
        grounder: Arc::new(MinimalGrounder::new(lexicon)),
        world_timeout: Duration::from_secs(2),
    };
    let session = fleet_net::open(cli.net.to_config(Mode::Peer)?).await?;
    grounding_service::run(session, config, Shutdown::on_signals()).await?;
    Ok(())
}
