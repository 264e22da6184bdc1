//! The world model as a Zenoh service.
//!
//! One task owns the store and handles queries, edits and detections in arrival order, so
//! the change feed is published in revision order with no gaps.

use std::path::PathBuf;
use std::sync::Arc;

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::keys::Keys;
use schemas::sim::{Detections, LidarFrame};
use schemas::world::{EditReply, WorldChange, WorldEdit, WorldObject, WorldQuery, WorldSnapshot};
use zenoh::Session;

use crate::ingest::{self, Gates};
use crate::robot_edits;
use crate::store::{Store, StoreError, Trust};
use crate::track::Tracks;

#[derive(Debug, Clone)]
pub struct WorldModelConfig {
    pub keys: Keys,
    /// The database file that keeps the model across restarts; `None`: memory only.
    pub db: Option<PathBuf>,
    /// Map knowledge present from the start (regions, waypoints, known objects).
    pub initial: Vec<WorldObject>,
    pub gates: Gates,
    /// How much evidence from operators, robots and the map counts.
    pub trust: Trust,
}

impl WorldModelConfig {
    pub fn new(keys: Keys) -> Self {
        Self {
            keys,
            db: None,
            initial: Vec::new(),
            gates: Gates::default(),
            trust: Trust::default(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum WorldModelError {
    #[error(transparent)]
    Wire(#[from] WireError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// Serves the world model until `shutdown` fires.
pub async fn run(
    session: Session,
    config: WorldModelConfig,
    shutdown: Shutdown,
) -> Result<(), WorldModelError> {
    let keys = config.keys;
    let counters = Arc::new(Counters::default());
    let mut store = match &config.db {
        Some(path) => Store::open(path)?,
        None => Store::new(),
    };
    store.set_trust(config.trust);
    let mut tracks = Tracks::default();
    // Map knowledge a durable store already holds (from an earlier run) stays as it is.
    for object in config.initial {
        if store.get(object.id).is_none()
            && let Err(e) = store.insert(object)
        {
            tracing::warn!("map knowledge: {e}");
        }
    }
    store.commit()?;

    let _presence =
        fleet_net::presence::declare(&session, &keys, "world", "world-model", counters.clone())
            .await?;
    let query_key = keys.world_query();
    let queries = session
        .declare_queryable(&query_key)
        .await
        .map_err(wire::zenoh_err(&query_key))?;
    let edit_key = keys.world_edit();
    let edits = session
        .declare_queryable(&edit_key)
        .await
        .map_err(wire::zenoh_err(&edit_key))?;
    let robot_edit_key = keys.world_edit_by_all();
    let robot_edits = session
        .declare_queryable(&robot_edit_key)
        .await
        .map_err(wire::zenoh_err(&robot_edit_key))?;
    let det_key = keys.detections_all();
    let detections = session
        .declare_subscriber(&det_key)
        .await
        .map_err(wire::zenoh_err(&det_key))?;
    let lidar_key = keys.lidar_all();
    let sweeps = session
        .declare_subscriber(&lidar_key)
        .await
        .map_err(wire::zenoh_err(&lidar_key))?;
    let changes_key = keys.world_changes();
    let publisher = session
        .declare_publisher(changes_key.clone())
        .await
        .map_err(wire::zenoh_err(&changes_key))?;
    let inconsistencies_key = keys.world_inconsistencies();
    let inconsistencies = session
        .declare_publisher(inconsistencies_key.clone())
        .await
        .map_err(wire::zenoh_err(&inconsistencies_key))?;
    tracing::info!(objects = store.len(), "world model serving");

    let out = Outputs {
        changes: publisher,
        inconsistencies,
    };

    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            query = queries.recv_async() => {
                let Ok(query) = query else { break };
                let Some(request) = wire::decode_query::<WorldQuery>(&query, &counters).await else { continue };
                match store.query(&request) {
                    Ok(objects) => {
                        let snapshot = WorldSnapshot { revision: store.revision(), objects };
                        if let Err(e) = wire::reply(&query, &snapshot).await {
                            tracing::warn!("query reply: {e}");
                        }
                    }
                    Err(e) => {
                        counters.add("refused_queries", 1);
                        wire::reply_err(&query, e.to_string()).await
                    }
                }
            }
            query = edits.recv_async() => {
                let Ok(query) = query else { break };
                let Some(edit) = wire::decode_query::<WorldEdit>(&query, &counters).await else { continue };
                commit_edit(&mut store, &mut tracks, &out, &counters, &query, edit).await;
            }
            query = robot_edits.recv_async() => {
                let Ok(query) = query else { break };
                let Some(edit) = wire::decode_query::<WorldEdit>(&query, &counters).await else { continue };
                // The robot is the key's (a wildcard names none), never the payload's.
                let Some(robot) = keys.robot_from_world_edit(query.key_expr().as_str()) else {
                    counters.add("refused_edits", 1);
                    wire::reply_err(&query, "the key names no robot".to_string()).await;
                    continue;
                };
                match robot_edits::as_robot(&store, robot, edit) {
                    Ok(edit) => commit_edit(&mut store, &mut tracks, &out, &counters, &query, edit).await,
                    Err(e) => {
                        counters.add("refused_edits", 1);
                        tracing::warn!(%robot, "robot edit refused: {e}");
                        wire::reply_err(&query, e.to_string()).await;
                    }
                }
            }
            sample = sweeps.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(sweep) = wire::decode_sample::<LidarFrame>(&sample, &counters) else { continue };
                if !on_own_key(&keys, &sample, &sweep.robot, &counters) { continue }
                let changes = ingest::ingest_lidar(&mut store, &mut tracks, &sweep, config.gates, fleet_net::unix_ms());
                match store.commit() {
                    Ok(()) => out.publish(changes).await,
                    Err(e) => tracing::error!("lidar sweep of {} not kept: {e}", sweep.robot),
                }
            }
            sample = detections.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(frame) = wire::decode_sample::<Detections>(&sample, &counters) else { continue };
                if !on_own_key(&keys, &sample, &frame.robot, &counters) { continue }
                let refused = ingest::refused(&frame);
                if refused > 0 {
                    counters.add("refused_detections", refused as u64);
                }
                let changes = ingest::ingest(&mut store, &mut tracks, &frame, config.gates, fleet_net::unix_ms());
                match store.commit() {
                    Ok(()) => out.publish(changes).await,
                    Err(e) => tracing::error!("detections of {} not kept: {e}", frame.robot),
                }
            }
        }
    }
    Ok(())
}

/// Whether a robot's frame came on that robot's own key (which the router's ACL ties to its
/// login): what it saw is believed as its, never what a payload claims; others are counted.
fn on_own_key(
    keys: &Keys,
    sample: &zenoh::sample::Sample,
    robot: &str,
    counters: &Counters,
) -> bool {
    if keys.robot_from_key(sample.key_expr().as_str()) == Some(robot) {
        return true;
    }
    counters.add("forged_frames", 1);
    tracing::warn!(key = %sample.key_expr(), "a frame that names another robot is ignored");
    false
}

/// Where the world model's news goes: the change feed and the inconsistencies it notices.
struct Outputs<'a> {
    changes: zenoh::pubsub::Publisher<'a>,
    inconsistencies: zenoh::pubsub::Publisher<'a>,
}

impl Outputs<'_> {
    async fn publish(&self, changes: Vec<WorldChange>) {
        for change in changes {
            match schemas::encode(&change) {
                Ok(bytes) => {
                    if let Err(e) = self.changes.put(bytes).await {
                        tracing::warn!("change feed: {e}");
                    }
                }
                Err(e) => tracing::error!("change {} not published: {e}", change.revision),
            }
        }
    }

    async fn tell_inconsistencies(&self, store: &mut Store) {
        for found in store.take_inconsistencies() {
            tracing::info!(object = %found.object, property = %found.property, "a measurement contradicts a declared fact");
            match schemas::encode(&found) {
                Ok(bytes) => {
                    if let Err(e) = self.inconsistencies.put(bytes).await {
                        tracing::warn!("inconsistency: {e}");
                    }
                }
                Err(e) => tracing::error!("inconsistency not published: {e}"),
            }
        }
    }
}

/// Applies and commits `edit`, publishes the change, and answers `query` with its revision
/// (or the reason it was refused).
async fn commit_edit(
    store: &mut Store,
    tracks: &mut Tracks,
    out: &Outputs<'_>,
    counters: &Counters,
    query: &zenoh::query::Query,
    edit: WorldEdit,
) {
    // An object moved or replaced by an edit (a robot set it down elsewhere) is tracked
    // afresh from its new place, not predicted from the old one.
    let moved = match &edit {
        WorldEdit::Modify(o) => Some(o.id),
        WorldEdit::Delete(id) => Some(*id),
        WorldEdit::Insert(_) | WorldEdit::Evidence(_) => None,
    };
    if let Some(id) = moved {
        tracks.filters.remove(&id);
    }
    match store
        .apply(edit)
        .and_then(|change| store.commit().map(|()| change))
    {
        Ok(change) => {
            let revision = change.revision;
            out.publish(vec![change]).await;
            out.tell_inconsistencies(store).await;
            if let Err(e) = wire::reply(query, &EditReply { revision }).await {
                tracing::warn!("edit reply: {e}");
            }
        }
        Err(e) => {
            counters.add("refused_edits", 1);
            wire::reply_err(query, e.to_string()).await
        }
    }
}
