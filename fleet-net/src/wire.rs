//! Typed messaging over Zenoh: every payload goes through the `schemas` codec here.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use schemas::common::ServiceError;
use schemas::{DecodeError, EncodeError, Message, decode, encode};
use zenoh::Session;
use zenoh::bytes::ZBytes;
use zenoh::query::Query;
use zenoh::sample::Locality;

#[derive(Debug, thiserror::Error)]
pub enum WireError {
    #[error("cannot open the zenoh session: {0}")]
    Open(String),
    #[error("{0}")]
    Config(String),
    #[error(transparent)]
    Encode(#[from] EncodeError),
    #[error("on {key}: {source}")]
    Decode {
        key: String,
        #[source]
        source: DecodeError,
    },
    #[error("on {key}: {message}")]
    Zenoh { key: String, message: String },
    #[error("no answer on {key} within {timeout:?}: is the service running and reachable?")]
    NoReply { key: String, timeout: Duration },
    #[error("{key} answered with an error: {message}")]
    Remote { key: String, message: String },
}

/// Maps a zenoh error on `key` into a [`WireError`].
pub fn zenoh_err(key: &str) -> impl Fn(zenoh::Error) -> WireError + '_ {
    move |e| WireError::Zenoh {
        key: key.to_string(),
        message: e.to_string(),
    }
}

/// Counts what a service refused, so operators can see bad traffic without reading logs.
#[derive(Debug, Default)]
pub struct Counters {
    /// Payloads that did not decode (bad version, truncated, wrong kind, …).
    pub malformed: AtomicU64,
    /// What else the service counts, by name, reported in its health.
    named: std::sync::Mutex<std::collections::BTreeMap<String, u64>>,
}

impl Counters {
    pub fn malformed(&self) -> u64 {
        self.malformed.load(Ordering::Relaxed)
    }

    /// Sets the named counter `name`.
    pub fn set(&self, name: &str, value: u64) {
        // A counter map poisoned by a panic elsewhere still holds numbers worth reporting.
        let mut named = self
            .named
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        named.insert(name.to_string(), value);
    }

    /// Adds `n` to the named counter `name`.
    pub fn add(&self, name: &str, n: u64) {
        let mut named = self
            .named
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        *named.entry(name.to_string()).or_insert(0) += n;
    }

    /// The named counters, by name.
    pub fn named(&self) -> Vec<schemas::common::Count> {
        let named = self
            .named
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        named
            .iter()
            .map(|(name, &value)| schemas::common::Count {
                name: name.clone(),
                value,
            })
            .collect()
    }

    fn count_malformed(&self) {
        self.malformed.fetch_add(1, Ordering::Relaxed);
    }
}

/// Subscribes to `key` with the default FIFO handler, naming the key in the error.
pub async fn subscribe(
    session: &Session,
    key: &str,
) -> Result<
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    WireError,
> {
    session
        .declare_subscriber(key)
        .await
        .map_err(zenoh_err(key))
}

/// Subscribes to `key` for publications of this session only: what a process says to
/// itself, which nothing outside it can see or forge (the subscription is never declared
/// on the network).
pub async fn subscribe_local(
    session: &Session,
    key: &str,
) -> Result<
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    WireError,
> {
    session
        .declare_subscriber(key)
        .allowed_origin(Locality::SessionLocal)
        .await
        .map_err(zenoh_err(key))
}

/// Publishes `msg` on `key`.
pub async fn put<M: Message>(session: &Session, key: &str, msg: &M) -> Result<(), WireError> {
    put_to(session, key, msg, Locality::Any).await
}

/// Publishes `msg` on `key` to this session's own subscribers only: it never leaves the
/// process.
pub async fn put_local<M: Message>(session: &Session, key: &str, msg: &M) -> Result<(), WireError> {
    put_to(session, key, msg, Locality::SessionLocal).await
}

async fn put_to<M: Message>(
    session: &Session,
    key: &str,
    msg: &M,
    destination: Locality,
) -> Result<(), WireError> {
    let bytes = encode(msg)?;
    session
        .put(key, bytes)
        .allowed_destination(destination)
        .await
        .map_err(|e| WireError::Zenoh {
            key: key.to_string(),
            message: e.to_string(),
        })
}

/// Decodes a received payload as `M`.
pub fn decode_bytes<M: Message>(key: &str, payload: &ZBytes) -> Result<M, WireError> {
    decode(&payload.to_bytes()).map_err(|source| WireError::Decode {
        key: key.to_string(),
        source,
    })
}

/// Decodes a sample's payload; on failure logs it, counts it and returns `None`.
pub fn decode_sample<M: Message>(sample: &zenoh::sample::Sample, counters: &Counters) -> Option<M> {
    let key = sample.key_expr().as_str();
    match decode_bytes(key, sample.payload()) {
        Ok(msg) => Some(msg),
        Err(e) => {
            counters.count_malformed();
            tracing::warn!("dropped a malformed message: {e}");
            None
        }
    }
}

/// Decodes a query's request; on failure answers the query with an error, counts it and
/// returns `None`.
pub async fn decode_query<Q: Message>(query: &Query, counters: &Counters) -> Option<Q> {
    let key = query.key_expr().as_str().to_string();
    let result = match query.payload() {
        Some(payload) => decode_bytes::<Q>(&key, payload),
        None => Err(WireError::Decode {
            key: key.clone(),
            source: DecodeError::Truncated {
                expected: Q::NAME,
                len: 0,
            },
        }),
    };
    match result {
        Ok(request) => Some(request),
        Err(e) => {
            counters.count_malformed();
            tracing::warn!("refused a malformed request: {e}");
            reply_err(query, e.to_string()).await;
            None
        }
    }
}

/// Answers `query` with `msg`.
pub async fn reply<M: Message>(query: &Query, msg: &M) -> Result<(), WireError> {
    let key = query.key_expr().clone();
    let bytes = encode(msg)?;
    query
        .reply(key.clone(), bytes)
        .await
        .map_err(|e| WireError::Zenoh {
            key: key.to_string(),
            message: e.to_string(),
        })
}

/// Answers `query` with a [`ServiceError`]; a failure to answer is only logged, since the
/// asker times out anyway.
pub async fn reply_err(query: &Query, message: impl Into<String>) {
    let err = ServiceError::new(message);
    match encode(&err) {
        Ok(bytes) => {
            if let Err(e) = query.reply_err(bytes).await {
                tracing::debug!("could not send an error reply on {}: {e}", query.key_expr());
            }
        }
        Err(e) => tracing::error!("cannot encode an error reply: {e}"),
    }
}

/// Sends `request` to the queryable on `key` and returns the first answer.
pub async fn get<Q: Message, R: Message>(
    session: &Session,
    key: &str,
    request: &Q,
    timeout: Duration,
) -> Result<R, WireError> {
    first(session, key, request, timeout, Locality::Any).await
}

/// Sends `request` to a queryable of this session only (a server in the same process) and
/// returns its answer: the request never leaves the process, so no link can delay it.
pub async fn get_local<Q: Message, R: Message>(
    session: &Session,
    key: &str,
    request: &Q,
    timeout: Duration,
) -> Result<R, WireError> {
    first(session, key, request, timeout, Locality::SessionLocal).await
}

async fn first<Q: Message, R: Message>(
    session: &Session,
    key: &str,
    request: &Q,
    timeout: Duration,
    destination: Locality,
) -> Result<R, WireError> {
    let mut all = ask::<Q, R>(session, key, request, timeout, true, destination).await?;
    match all.pop() {
        Some((_, reply)) => reply,
        None => Err(WireError::NoReply {
            key: key.to_string(),
            timeout,
        }),
    }
}

type Answer<R> = (String, Result<R, WireError>);

/// Sends `request` to every queryable matching `key` and collects their answers until the
/// timeout (or, with `first_only`, until one arrives).
pub async fn get_all<Q: Message, R: Message>(
    session: &Session,
    key: &str,
    request: &Q,
    timeout: Duration,
    first_only: bool,
) -> Result<Vec<Answer<R>>, WireError> {
    ask(session, key, request, timeout, first_only, Locality::Any).await
}

async fn ask<Q: Message, R: Message>(
    session: &Session,
    key: &str,
    request: &Q,
    timeout: Duration,
    first_only: bool,
    destination: Locality,
) -> Result<Vec<Answer<R>>, WireError> {
    let zenoh_err = |e: zenoh::Error| WireError::Zenoh {
        key: key.to_string(),
        message: e.to_string(),
    };
    // Replies as they come: with the default consolidation a reply is held until every
    // route has finished, so a local server's answer would wait on a slow remote link.
    let replies = session
        .get(key)
        .payload(encode(request)?)
        .consolidation(zenoh::query::ConsolidationMode::None)
        .allowed_destination(destination)
        .timeout(timeout)
        .await
        .map_err(zenoh_err)?;
    let mut answers = Vec::new();
    let deadline = tokio::time::Instant::now() + timeout + Duration::from_millis(200);
    loop {
        let next = tokio::time::timeout_at(deadline, replies.recv_async()).await;
        let Ok(Ok(reply)) = next else { break };
        let answer = match reply.result() {
            Ok(sample) => (
                sample.key_expr().to_string(),
                decode_bytes::<R>(key, sample.payload()),
            ),
            Err(err) => {
                let message = match decode::<ServiceError>(&err.payload().to_bytes()) {
                    Ok(e) => e.message,
                    Err(_) => String::from_utf8_lossy(&err.payload().to_bytes()).into_owned(),
                };
                (
                    key.to_string(),
                    Err(WireError::Remote {
                        key: key.to_string(),
                        message,
                    }),
                )
            }
        };
        answers.push(answer);
        if first_only {
            break;
        }
    }
    Ok(answers)
}
