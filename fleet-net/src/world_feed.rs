//! Keeping a [`WorldMirror`] in step with the world model: the snapshot query, the change
//! feed applied in revision order, and resynchronisation whenever changes may have been
//! missed: a gap in revisions, or the world model coming back into view (a cut link
//! restored, a restarted hub), when anything may have changed meanwhile.
//!
//! [`SharedWorld`] is the form a service uses: a task of its own ([`WorldKeeper`]) does all of
//! that, and readers take the newest copy without waiting. A snapshot can take seconds over a
//! slow radio link; nothing that drives the robot may wait on it.

use std::sync::Arc;
use std::time::Duration;

use crate::wire::{self, Counters};
use crate::{Shutdown, WireError};
use schemas::keys::Keys;
use schemas::world::{WorldChange, WorldQuery, WorldSnapshot};
use tokio::sync::watch;
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use crate::mirror::{Applied, WorldMirror};

/// How often a mirror without a snapshot asks for one.
const RETRY_EVERY: Duration = Duration::from_secs(2);

/// How long a snapshot may take to come. Over a lossy radio link with a few hundred ms of
/// delay a snapshot of the field takes seconds; a shorter wait would never see one.
pub const SNAPSHOT_TIMEOUT: Duration = Duration::from_secs(6);

/// A fresh snapshot of the world model, or `None` (logged) if none came in time.
async fn fetch(session: &Session, keys: &Keys) -> Option<WorldSnapshot> {
    match wire::get::<WorldQuery, WorldSnapshot>(
        session,
        &keys.world_query(),
        &WorldQuery::All,
        SNAPSHOT_TIMEOUT,
    )
    .await
    {
        Ok(snapshot) => Some(snapshot),
        Err(e) => {
            tracing::debug!("world snapshot: {e}");
            None
        }
    }
}

/// What the feed has for its mirror.
#[derive(Debug)]
enum FeedEvent {
    Change(Box<WorldChange>),
    /// The world model came into view: whatever changed while it was out of view is only in
    /// a new snapshot.
    Rejoined,
    /// Time to ask again, if there is no snapshot yet.
    Retry,
}

/// The change feed and the world model's liveliness, for one mirror. Its `next` is safe to
/// use in `tokio::select!` (every branch it waits on is cancel-safe).
struct WorldFeed {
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

    /// A change already waiting, if any (so that a burst is applied at once).
    fn waiting_change(&self) -> Option<WorldChange> {
        loop {
            let sample = self.changes.try_recv().ok()??;
            if let Some(change) = wire::decode_sample::<WorldChange>(&sample, &self.counters) {
                return Some(change);
            }
        }
    }

    /// Brings the world in `world` up to date with `event`, and with every change already
    /// waiting behind it. Readers see the result in one step; a snapshot is fetched with
    /// nothing locked, so readers keep the copy they have meanwhile.
    async fn update(&mut self, event: FeedEvent, world: &watch::Sender<Arc<WorldMirror>>) {
        let resync = match event {
            FeedEvent::Change(change) => {
                let mut gap = false;
                world.send_if_modified(|mirror| {
                    let mirror = Arc::make_mut(mirror);
                    let mut changed = false;
                    let mut next = Some(*change);
                    while let Some(change) = next.take() {
                        match mirror.apply(change) {
                            Applied::Applied => changed = true,
                            Applied::Gap { have, got } => {
                                tracing::debug!("world feed gap ({have} → {got}); resynchronising");
                                gap = true;
                                break;
                            }
                            Applied::Stale | Applied::Buffered => {}
                        }
                        next = self.waiting_change();
                    }
                    changed
                });
                gap
            }
            FeedEvent::Rejoined => {
                tracing::debug!("the world model is in view again; resynchronising");
                true
            }
            FeedEvent::Retry => self.stale || !world.borrow().is_ready(),
        };
        if resync {
            let snapshot = fetch(&self.session, &self.keys).await;
            self.stale = snapshot.is_none();
            if let Some(snapshot) = snapshot {
                world.send_modify(|mirror| Arc::make_mut(mirror).apply_snapshot(snapshot));
            }
        }
    }
}

/// The newest copy of the world model a [`WorldKeeper`] holds. Cloning is cheap; every clone
/// sees the same copy.
#[derive(Debug, Clone)]
pub struct SharedWorld {
    world: watch::Receiver<Arc<WorldMirror>>,
}

impl SharedWorld {
    /// Declares the change feed on `session` and returns the copy with the keeper that keeps
    /// it: run [`WorldKeeper::run`] (on a tracked task); it stops with `shutdown`.
    pub async fn declare(
        session: &Session,
        keys: &Keys,
        counters: Arc<Counters>,
        shutdown: Shutdown,
    ) -> Result<(SharedWorld, WorldKeeper), WireError> {
        let feed = WorldFeed::declare(session, keys, counters).await?;
        let (tx, rx) = watch::channel(Arc::new(WorldMirror::default()));
        Ok((
            SharedWorld { world: rx },
            WorldKeeper {
                feed,
                world: tx,
                shutdown,
            },
        ))
    }

    /// A copy that never changes, for tests and offline tools.
    pub fn fixed(mirror: WorldMirror) -> SharedWorld {
        let (_, rx) = watch::channel(Arc::new(mirror));
        SharedWorld { world: rx }
    }

    /// The newest copy, at once: it never waits on the network.
    pub fn current(&self) -> Arc<WorldMirror> {
        self.world.borrow().clone()
    }

    /// Waits until the copy has changed since this reader last looked; `false` once nobody
    /// keeps it any more.
    pub async fn changed(&mut self) -> bool {
        self.world.changed().await.is_ok()
    }
}

/// The task keeping a [`SharedWorld`]: the only one that waits for the world model.
pub struct WorldKeeper {
    feed: WorldFeed,
    world: watch::Sender<Arc<WorldMirror>>,
    shutdown: Shutdown,
}

impl WorldKeeper {
    /// Keeps the copy until `shutdown` fires or the session closes.
    pub async fn run(mut self) {
        loop {
            let event = tokio::select! {
                _ = self.shutdown.wait() => break,
                event = self.feed.next() => event,
            };
            let Some(event) = event else { break };
            tokio::select! {
                _ = self.shutdown.wait() => break,
                () = self.feed.update(event, &self.world) => {}
            }
        }
    }
}
