//! Keeping a [`WorldMirror`] in step with the world model: the snapshot query, and the
//! change feed with resynchronisation on a gap.

use std::time::Duration;

use fleet_net::wire;
use schemas::keys::Keys;
use schemas::world::{WorldChange, WorldQuery, WorldSnapshot};
use zenoh::Session;

use crate::mirror::{Applied, WorldMirror};

/// Replaces the mirror's contents with a fresh snapshot; on failure the mirror is kept.
pub async fn fetch(session: &Session, keys: &Keys, mirror: &mut WorldMirror) {
    match wire::get::<WorldQuery, WorldSnapshot>(
        session,
        &keys.world_query(),
        &WorldQuery::All,
        Duration::from_secs(1),
    )
    .await
    {
        Ok(snapshot) => mirror.apply_snapshot(snapshot),
        Err(e) => tracing::debug!("world snapshot: {e}"),
    }
}

/// Applies one change; a gap in revisions fetches a new snapshot.
pub async fn apply(session: &Session, keys: &Keys, mirror: &mut WorldMirror, change: WorldChange) {
    if let Applied::Gap { have, got } = mirror.apply(change) {
        tracing::debug!("world feed gap ({have} → {got}); resynchronising");
        fetch(session, keys, mirror).await;
    }
}
