//! Grounding as a Zenoh service: answers `grounding/ground` requests, and `grounding/correct`
//! requests for correction sentences, against the latest world-model snapshot.

use std::sync::Arc;
use std::time::{Duration, Instant};

use fleet_net::timing::{self, Stage};
use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::grounding::{CorrectionReply, CorrectionRequest, GroundRequest};
use schemas::keys::Keys;
use schemas::world::{WorldQuery, WorldSnapshot};
use zenoh::Session;

use crate::grounder::Grounder;

/// How often the service looks for idle time to ground ahead.
const IDLE_TICK: Duration = Duration::from_secs(1);
/// Quiet this long counts as idle.
const IDLE_AFTER: Duration = Duration::from_millis(500);
/// Work per idle tick, so a request arriving meanwhile waits little.
const IDLE_BUDGET: Duration = Duration::from_millis(20);

pub struct GroundingConfig {
    pub keys: Keys,
    pub grounder: Arc<dyn Grounder>,
    /// How long to wait for the world model's snapshot.
    pub world_timeout: Duration,
}

/// Puts the lookup table's counters into the service's health.
fn report(grounder: &dyn Grounder, counters: &Counters) {
    let Some(stats) = grounder.table_stats() else {
        return;
    };
    tracing::debug!(?stats, "lookup table");
    for (name, value) in [
        ("table_hits", stats.hits),
        ("table_misses", stats.misses),
        ("table_invalidations", stats.invalidations),
        ("table_evictions", stats.evictions),
        ("table_size", stats.size as u64),
        ("table_capacity", stats.capacity as u64),
        ("table_idle_us", stats.idle_us),
    ] {
        counters.set(name, value);
    }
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
    let correct_key = keys.grounding_correct();
    let corrections = session
        .declare_queryable(&correct_key)
        .await
        .map_err(wire::zenoh_err(&correct_key))?;
    tracing::info!("grounding serving");
    // The last request: whose viewpoint and words to ground ahead for when idle.
    let mut last: Option<GroundRequest> = None;
    let mut last_request_at = Instant::now();
    // The world revision idle work last grounded ahead in, and whether a request came since.
    let mut grounded_ahead: Option<u64> = None;
    let mut asked_since_idle = false;
    let mut idle_tick = tokio::time::interval(IDLE_TICK);
    idle_tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            query = queries.recv_async() => {
                let Ok(query) = query else { break };
                let Some(request) = wire::decode_query::<GroundRequest>(&query, &counters).await else { continue };
                last_request_at = Instant::now();
                let world = wire::get::<WorldQuery, WorldSnapshot>(&session, &keys.world_query(), &WorldQuery::All, config.world_timeout).await;
                match world {
                    Ok(world) => {
                        let reply = timing::timed(Stage::Grounding, &request.utterance, || config.grounder.ground(&request, &world));
                        report(config.grounder.as_ref(), &counters);
                        tracing::debug!(utterance = %request.utterance, ?reply.grounding, "grounded");
                        if let Err(e) = wire::reply(&query, &reply).await {
                            tracing::warn!("grounding reply: {e}");
                        }
                    }
                    Err(e) => wire::reply_err(&query, format!("the world model is unavailable: {e}")).await,
                }
                last = Some(request);
                asked_since_idle = true;
            }
            query = corrections.recv_async() => {
                let Ok(query) = query else { break };
                let Some(request) = wire::decode_query::<CorrectionRequest>(&query, &counters).await else { continue };
                match wire::get::<WorldQuery, WorldSnapshot>(&session, &keys.world_query(), &WorldQuery::All, config.world_timeout).await {
                    Ok(world) => {
                        let text = timing::timed(Stage::Generation, "correction", || config.grounder.correct(&request, &world));
                        if let Err(e) = wire::reply(&query, &CorrectionReply { text }).await {
                            tracing::warn!("correction reply: {e}");
                        }
                    }
                    Err(e) => wire::reply_err(&query, format!("the world model is unavailable: {e}")).await,
                }
            }
            _ = idle_tick.tick() => {
                let Some(request) = &last else { continue };
                if last_request_at.elapsed() < IDLE_AFTER {
                    continue;
                }
                // Ground ahead in the world as it is now; the whole world is fetched only when
                // its revision moved or a new request came since the last time.
                let seen = grounded_ahead.filter(|_| !asked_since_idle);
                if let Some(revision) = seen {
                    let Ok(probe) = wire::get::<WorldQuery, WorldSnapshot>(&session, &keys.world_query(), &WorldQuery::ChangedSince(revision), config.world_timeout).await else { continue };
                    if probe.revision == revision {
                        continue;
                    }
                }
                let Ok(world) = wire::get::<WorldQuery, WorldSnapshot>(&session, &keys.world_query(), &WorldQuery::All, config.world_timeout).await else { continue };
                grounded_ahead = Some(world.revision);
                asked_since_idle = false;
                if config.grounder.idle(request, &world, IDLE_BUDGET) {
                    report(config.grounder.as_ref(), &counters);
                }
            }
        }
    }
    Ok(())
}
