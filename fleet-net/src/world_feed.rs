//! Keeping a [`WorldMirror`] in step with the world model: the snapshot query, the change
//! feed applied in revision order, and resynchronisation whenever changes may have been
//! missed: a gap in revisions, or the world model coming back into view (a cut link
//! restored, a restarted hub), when anything may have changed meanwhile.

use std::sync::Arc;
use std::time::Duration;

use crate::WireError;
use crate::wire::{self, Counters};
use schemas::keys::Keys;
use schemas::world::{WorldChange, WorldQuery, WorldSnapshot};
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use crate::mirror::{Applied, WorldMirror};

/// How often a mirror without a snapshot asks for one.
const RETRY_EVERY: Duration = Duration::from_secs(2);

/// Replaces the mirror's contents with a fresh snapshot; on failure the mirror is kept and
/// `false` returned.
pub async fn fetch(session: &Session, keys: &Keys, mirror: &mut WorldMirror) -> bool {
    match wire::get::<WorldQuery, WorldSnapshot>(
        session,
        &keys.world_query(),
        &WorldQuery::All,
        Duration::from_secs(1),
    )
    .await
    {
        Ok(snapshot) => {
            mirror.apply_snapshot(snapshot);
            true
        }
        Err(e) => {
            tracing::debug!("world snapshot: {e}");
            false
        }
    }
}

/// Applies one change; a gap in revisions fetches a new snapshot (`false` if that failed).
async fn apply(
    session: &Session,
    keys: &Keys,
    mirror: &mut WorldMirror,
    change: WorldChange,
) -> bool {
    match mirror.apply(change) {
        Applied::Gap { have, got } => {
            tracing::debug!("world feed gap ({have} → {got}); resynchronising");
            fetch(session, keys, mirror).await
        }
        Applied::Applied | Applied::Stale | Applied::Buffered => true,
    }
}

/// What the feed has for its mirror.
#[derive(Debug)]
pub enum FeedEvent {
    Change(Box<WorldChange>),
    /// The world model came into view: whatever changed while it was out of view is only in
    /// a new snapshot.
    Rejoined,
    /// Time to ask again, if there is no snapshot yet.
    Retry,
}

/// The change feed and the world model's liveliness, for one mirror. Its `next` is safe to
/// use in `tokio::select!` (every branch it waits on is cancel-safe).
pub struct WorldFeed {
    session: Session,
    keys: Keys,
    counters: Arc<Counters>,
    changes: Subscriber<FifoChannelHandler<Sample>>,
    world_alive: Subscriber<FifoChannelHandler<Sample>>,
    retry: tokio::time::Interval,
    /// A resynchronisation failed: the mirror may miss changes until the next one succeeds.
    stale: bool,
}

impl WorldFeed {
    pub async fn declare(
        session: &Session,
        keys: &Keys,
        counters: Arc<Counters>,
    ) -> Result<WorldFeed, WireError> {
        let changes = wire::subscribe(session, &keys.world_changes()).await?;
        let alive_key = keys.alive("world", "*");
        let world_alive = session
            .liveliness()
            .declare_subscriber(&alive_key)
            .history(true)
            .await
            .map_err(wire::zenoh_err(&alive_key))?;
        Ok(WorldFeed {
            session: session.clone(),
            keys: keys.clone(),
            counters,
            changes,
            world_alive,
            retry: tokio::time::interval(RETRY_EVERY),
            stale: false,
        })
    }

    /// The next event; `None` once the session is closed.
    pub async fn next(&mut self) -> Option<FeedEvent> {
        loop {
            tokio::select! {
                sample = self.changes.recv_async() => {
                    let sample = sample.ok()?;
                    if let Some(change) = wire::decode_sample::<WorldChange>(&sample, &self.counters) {
                        return Some(FeedEvent::Change(Box::new(change)));
                    }
                }
                token = self.world_alive.recv_async() => {
                    if token.ok()?.kind() == SampleKind::Put {
                        return Some(FeedEvent::Rejoined);
                    }
                }
                _ = self.retry.tick() => return Some(FeedEvent::Retry),
            }
        }
    }

    /// Brings `mirror` up to date with `event`.
    pub async fn handle(&mut self, event: FeedEvent, mirror: &mut WorldMirror) {
        let ok = match event {
            FeedEvent::Change(change) => apply(&self.session, &self.keys, mirror, *change).await,
            FeedEvent::Rejoined => {
                tracing::debug!("the world model is in view again; resynchronising");
                fetch(&self.session, &self.keys, mirror).await
            }
            FeedEvent::Retry if self.stale || !mirror.is_ready() => {
                fetch(&self.session, &self.keys, mirror).await
            }
            FeedEvent::Retry => true,
        };
        self.stale = !ok;
    }
}
