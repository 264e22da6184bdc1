//! The hub service's event loop. [`run`] declares the hub's keys and hands each arrival to
//! one method of `Hub`; the methods live by subject in `fleet.rs` (liveliness, states,
//! restarts, the roster), `missions.rs` (mission events, inconsistencies) and `say.rs`
//! (utterances), and what they remember in `state.rs`.
//!
//! Work that takes round trips (grounding, delivery, corrections) runs in tasks of the hub's
//! own, tracked: at shutdown the hub stops taking new work (its queryables and subscribers
//! go first), then gives the tasks under way up to [`HubConfig::shutdown_grace`] to answer
//! before [`run`] returns. Every subscriber and queryable uses Zenoh's default FIFO handler,
//! which is bounded (256 samples): when the loop falls behind, the session waits rather
//! than the hub's memory growing.

mod fleet;
mod missions;
mod say;
mod state;

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::keys::Keys;
use tokio_util::task::TaskTracker;
use zenoh::Session;
use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig, RecoveryConfig};

use crate::corrections::Corrections;
pub use state::MAX_IN_FLIGHT_PER_OPERATOR;
use state::Shared;

#[derive(Debug, Clone)]
pub struct HubConfig {
    pub keys: Keys,
    /// How long grounding may take.
    pub grounding_timeout: Duration,
    /// How long a robot may take to acknowledge one attempt of a command.
    pub command_timeout: Duration,
    /// Attempts per command (same command id, so the robot runs it once).
    pub command_attempts: u32,
    /// How long, at shutdown, the answers and relays under way may take to finish.
    pub shutdown_grace: Duration,
}

impl HubConfig {
    pub fn new(keys: Keys) -> Self {
        Self {
            keys,
            grounding_timeout: Duration::from_secs(5),
            command_timeout: Duration::from_secs(2),
            command_attempts: 3,
            shutdown_grace: Duration::from_secs(5),
        }
    }
}

/// The hub: its session, configuration and memory, cheap to clone into the tasks it spawns.
#[derive(Clone)]
struct Hub {
    session: Session,
    config: Arc<HubConfig>,
    state: Shared,
    counters: Arc<Counters>,
    corrections: Arc<Corrections>,
    tasks: TaskTracker,
}

impl Hub {
    fn keys(&self) -> &Keys {
        &self.config.keys
    }

    /// Runs `work` in a task the hub waits for at shutdown.
    fn spawn(&self, work: impl Future<Output = ()> + Send + 'static) {
        self.tasks.spawn(work);
    }
}

/// Runs the hub until `shutdown` fires, then lets the work under way finish (within
/// [`HubConfig::shutdown_grace`]).
pub async fn run(session: Session, config: HubConfig, shutdown: Shutdown) -> Result<(), WireError> {
    let hub = Hub {
        session,
        config: Arc::new(config),
        state: Arc::default(),
        counters: Arc::new(Counters::default()),
        corrections: Arc::new(Corrections::default()),
        tasks: TaskTracker::new(),
    };
    hub.serve(&shutdown).await?;
    hub.tasks.close();
    if tokio::time::timeout(hub.config.shutdown_grace, hub.tasks.wait())
        .await
        .is_err()
    {
        tracing::warn!(
            unfinished = hub.tasks.len(),
            "hub stopped with work still under way"
        );
    }
    Ok(())
}

impl Hub {
    /// Declares the hub's keys and hands each arrival to its method until `shutdown`; the
    /// declarations are dropped on return, so nothing new arrives while work drains.
    async fn serve(&self, shutdown: &Shutdown) -> Result<(), WireError> {
        let (session, keys) = (&self.session, self.keys());
        let _presence =
            fleet_net::presence::declare(session, keys, "hub", "hub", self.counters.clone())
                .await?;
        let robots_key = keys.alive_robots();
        let liveliness = session
            .liveliness()
            .declare_subscriber(&robots_key)
            .history(true)
            .await
            .map_err(wire::zenoh_err(&robots_key))?;
        let states = wire::subscribe(session, &keys.robot_state_all()).await?;
        // Robots cache their mission events; the hub recovers the ones a cut link or its own
        // restart made it miss (heartbeats show the gap), and drops the ones it already has.
        let mission_key = keys.robot_mission_all();
        let missions = session
            .declare_subscriber(&mission_key)
            .history(HistoryConfig::default().detect_late_publishers())
            .recovery(RecoveryConfig::default().heartbeat())
            .subscriber_detection()
            .await
            .map_err(wire::zenoh_err(&mission_key))?;
        let inconsistencies = wire::subscribe(session, &keys.world_inconsistencies()).await?;
        let says = queryable(session, &keys.hub_say_all()).await?;
        let text_says = queryable(session, &keys.operator_say_text_all()).await?;
        let robots_json = queryable(session, &keys.hub_robots_json()).await?;
        let rosters = queryable(session, &keys.hub_roster()).await?;
        tracing::info!(fleet = %keys.fleet(), "hub serving");
        // Each arm takes one arrival and hands it on; a closed channel (the session closed)
        // ends the loop.
        loop {
            tokio::select! {
                _ = shutdown.wait() => return Ok(()),
                got = liveliness.recv_async() => {
                    let Ok(sample) = got else { return Ok(()) };
                    self.on_liveliness(sample);
                }
                got = states.recv_async() => {
                    let Ok(sample) = got else { return Ok(()) };
                    self.on_state(sample).await;
                }
                got = missions.recv_async() => {
                    let Ok(sample) = got else { return Ok(()) };
                    self.on_mission_event(sample).await;
                }
                got = inconsistencies.recv_async() => {
                    let Ok(sample) = got else { return Ok(()) };
                    self.on_inconsistency(sample);
                }
                got = says.recv_async() => {
                    let Ok(query) = got else { return Ok(()) };
                    self.on_say(query).await;
                }
                got = text_says.recv_async() => {
                    let Ok(query) = got else { return Ok(()) };
                    self.on_text_say(query).await;
                }
                got = robots_json.recv_async() => {
                    let Ok(query) = got else { return Ok(()) };
                    self.on_robots_json(query).await;
                }
                got = rosters.recv_async() => {
                    let Ok(query) = got else { return Ok(()) };
                    self.on_roster(query).await;
                }
            }
        }
    }
}

type Queryable = zenoh::query::Queryable<zenoh::handlers::FifoChannelHandler<zenoh::query::Query>>;

async fn queryable(session: &Session, key: &str) -> Result<Queryable, WireError> {
    session
        .declare_queryable(key)
        .await
        .map_err(wire::zenoh_err(key))
}
