//! A service's presence on the network: a liveliness token, so others see it join and leave,
//! and a health queryable answering with its counters.

use std::sync::Arc;
use std::time::Instant;

use schemas::common::{HealthQuery, ServiceHealth};
use schemas::keys::Keys;
use zenoh::Session;
use zenoh::liveliness::LivelinessToken;

use crate::wire::{self, Counters, WireError};

/// Keeps the token alive and the health queryable answering while held.
pub struct Presence {
    _token: LivelinessToken,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Presence {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// Declares `alive/<role>/<name>` and serves `health/<role>/<name>` from `counters`.
pub async fn declare(
    session: &Session,
    keys: &Keys,
    role: &str,
    name: &str,
    counters: Arc<Counters>,
) -> Result<Presence, WireError> {
    // Health first: whoever sees the token appear may ask at once.
    let health_key = keys.health(role, name);
    let queryable = session
        .declare_queryable(&health_key)
        .await
        .map_err(|e| WireError::Zenoh {
            key: health_key.clone(),
            message: e.to_string(),
        })?;
    let alive = keys.alive(role, name);
    let token = session
        .liveliness()
        .declare_token(&alive)
        .await
        .map_err(|e| WireError::Zenoh {
            key: alive.clone(),
            message: e.to_string(),
        })?;
    let service = format!("{role}/{name}");
    let started = Instant::now();
    let task = tokio::spawn(async move {
        while let Ok(query) = queryable.recv_async().await {
            if wire::decode_query::<HealthQuery>(&query, &counters)
                .await
                .is_none()
            {
                continue;
            }
            let health = ServiceHealth {
                service: service.clone(),
                malformed: counters.malformed(),
                uptime_ms: started.elapsed().as_millis() as u64,
                counters: counters.named(),
            };
            if let Err(e) = wire::reply(&query, &health).await {
                tracing::debug!("health reply: {e}");
            }
        }
    });
    Ok(Presence {
        _token: token,
        task,
    })
}
