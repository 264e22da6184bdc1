//! `serve` (the default): grounding requests over Zenoh, with the shipped or a site's model.

use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use fleet_net::{Mode, NetArgs, Shutdown};
use grounding_service::GroundingConfig;
use grounding_service::lexicon::Lexicon;

use super::{Model, grounder_at};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Grounding model.
    #[arg(long, value_enum, default_value = "adcg")]
    model: Model,
    /// Phrase groundings kept per robot and speaker in the proactive lookup table.
    #[arg(long, default_value_t = grounding_service::grounder::TABLE_CAPACITY)]
    table_capacity: usize,
    /// A site directory: record what operators' answers teach into DIR/dialogue.jsonl,
    /// and ground with DIR's retrained model when it has one (`train --with-dialogue`).
    #[arg(long, value_name = "DIR")]
    site: Option<PathBuf>,
}

/// What `grounding-service` with no subcommand serves with: every flag at its default.
impl Default for Args {
    fn default() -> Self {
        Args {
            model: Model::Adcg,
            table_capacity: grounding_service::grounder::TABLE_CAPACITY,
            site: None,
        }
    }
}

pub async fn run(args: Args, lexicon: Lexicon, net: &NetArgs) -> anyhow::Result<()> {
    let Args {
        model,
        table_capacity,
        site,
    } = args;
    let capacity =
        NonZeroUsize::new(table_capacity).context("--table-capacity must be at least 1")?;
    let grounder = grounder_at(lexicon, model, site.as_deref())?.with_table_capacity(capacity);
    let config = GroundingConfig {
        keys: net.keys(),
        grounder: Arc::new(grounder),
        world_timeout: Duration::from_secs(2),
    };
    tracing::info!(connect = ?net.connect, "joining the fleet");
    let session = fleet_net::open(net.to_service_config(Mode::Client)?).await?;
    grounding_service::run(session, config, Shutdown::on_signals()).await?;
    Ok(())
}
