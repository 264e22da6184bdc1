//! Grounding as a Zenoh service: answers `grounding/ground` requests against the latest
//! world-model snapshot.

use std::sync::Arc;
use std::time::Duration;

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::grounding::GroundRequest;
use schemas::keys::Keys;
use schemas::world::{WorldQuery, WorldSnapshot};
use zenoh::Session;

use crate::grounder::Grounder;

pub struct GroundingConfig {
    pub keys: Keys,
    pub grounder: Arc<dyn Grounder>,
    /// How long to wait for the world model's snapshot.
    pub world_timeout: Duration,
}

/// Serves grounding requests until `shutdown` fires.
pub async fn run(
    session: Session,
    config: GroundingConfig,
    shutdown: Shutdown,
) -> Result<(), WireError> {
    let keys = config.keys;
    let counters = Arc::new(Counters::default());
    let _presence =
        fleet_net::presence::declare(&session, &keys, "grounding", "grounding", counters.clone())
            .await?;
    let key = keys.grounding();
    let queries = session
        .declare_queryable(&key)
        .await
        .map_err(wire::zenoh_err(&key))?;
    tracing::info!("grounding serving");
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            query = queries.recv_async() => {
                let Ok(query) = query else { break };
                let Some(request) = wire::decode_query::<GroundRequest>(&query, &counters).await else { continue };
                let world = wire::get::<WorldQuery, WorldSnapshot>(&session, &keys.world_query(), &WorldQuery::All, config.world_timeout).await;
                match world {
                    Ok(world) => {
                        let reply = config.grounder.ground(&request, &world);
                        tracing::debug!(utterance = %request.utterance, ?reply.grounding, "grounded");
                        if let Err(e) = wire::reply(&query, &reply).await {
                            tracing::warn!("grounding reply: {e}");
                        }
                    }
                    Err(e) => wire::reply_err(&query, format!("the world model is unavailable: {e}")).await,
                }
            }
        }
    }
    Ok(())
}
