//! `operator-hub record`: subscribes to the whole fleet's key space and writes every message
//! with its receive time, and the viewer channels derived from them.

use std::path::Path;
use std::time::Duration;

use fleet_net::Shutdown;
use fleet_net::wire;
use schemas::codec::{Message, decode};
use schemas::keys::Keys;
use schemas::mission::RobotState;
use schemas::world::{WorldChange, WorldQuery, WorldSnapshot};
use serde_json::Value;
use zenoh::Session;

use super::foxglove::{self, Schema};
use super::writer::{Encoding, RecordError, RecordingWriter, classify};

/// How often the current chunk is closed, so a killed recorder loses at most this much.
const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// What a recording holds when it ends.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordStats {
    /// Messages of the fleet, as they travelled.
    pub fleet_messages: u64,
    /// All messages written, viewer channels included.
    pub messages: u64,
    pub bytes: u64,
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Records the fleet of `keys` into `path` until `shutdown`.
pub async fn record(
    session: Session,
    keys: Keys,
    path: &Path,
    shutdown: Shutdown,
) -> Result<RecordStats, RecordError> {
    let mut out = RecordingWriter::create(path)?;
    let everything = keys.all();
    let samples = session
        .declare_subscriber(&everything)
        .await
        .map_err(wire::zenoh_err(&everything))?;
    // The world as it is when the recording starts, so viewers and replays begin with it.
    let start = now_ns();
    let snapshot = wire::get::<WorldQuery, WorldSnapshot>(
        &session,
        &keys.world_query(),
        &WorldQuery::All,
        Duration::from_secs(2),
    )
    .await;
    match snapshot {
        Ok(snapshot) => {
            // The encoding is canonical: these are the bytes that travelled.
            out.fleet_reply(&keys.world_query(), start, &schemas::encode(&snapshot)?)?;
            let scene = foxglove::world_snapshot(&snapshot.objects, start);
            out.viewer_message(foxglove::TOPIC_WORLD, Schema::SceneUpdate, start, &scene)?;
        }
        Err(e) => tracing::warn!("no world snapshot to start the recording with: {e}"),
    }
    let mut fleet_messages = 0;
    let mut flush = tokio::time::interval(FLUSH_EVERY);
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            _ = flush.tick() => out.flush()?,
            sample = samples.recv_async() => {
                let Ok(sample) = sample else { break };
                let key = sample.key_expr().as_str().to_string();
                let bytes = sample.payload().to_bytes();
                let t = now_ns();
                out.fleet_message(&key, t, &bytes)?;
                fleet_messages += 1;
                for (topic, schema, message) in viewer_messages(&keys, &key, &bytes, t) {
                    out.viewer_message(&topic, schema, t, &message)?;
                }
            }
        }
    }
    let stats = RecordStats {
        fleet_messages,
        messages: out.messages,
        bytes: out.bytes,
    };
    out.finish()?;
    Ok(stats)
}

/// The viewer messages one fleet message gives.
fn viewer_messages(keys: &Keys, key: &str, bytes: &[u8], t: u64) -> Vec<(String, Schema, Value)> {
    let mut out = Vec::new();
    match classify(bytes) {
        Encoding::Postcard { kind } if kind == WorldChange::KIND => {
            if let Ok(change) = decode::<WorldChange>(bytes) {
                out.push((
                    foxglove::TOPIC_WORLD.to_string(),
                    Schema::SceneUpdate,
                    foxglove::world_change(&change.change, t),
                ));
            }
        }
        Encoding::Postcard { kind } if kind == RobotState::KIND => {
            if let Ok(state) = decode::<RobotState>(bytes) {
                out.push((
                    foxglove::TOPIC_TF.to_string(),
                    Schema::FrameTransform,
                    foxglove::robot_transform(&state, t),
                ));
                out.push((
                    foxglove::TOPIC_ROBOTS.to_string(),
                    Schema::SceneUpdate,
                    foxglove::robot_scene(&state, t),
                ));
                out.push((
                    foxglove::path_topic(&state.robot),
                    Schema::PosesInFrame,
                    foxglove::robot_path(&state, t),
                ));
            }
        }
        Encoding::Json => {
            let Some(operator) = keys.operator_from_key(key) else {
                return out;
            };
            let Ok(v) = serde_json::from_slice::<Value>(bytes) else {
                return out;
            };
            if key == keys.operator_said(operator) {
                out.push((
                    foxglove::TOPIC_LOG.to_string(),
                    Schema::Log,
                    foxglove::exchange_log(&v, t),
                ));
            } else if key == keys.operator_replies(operator) && v["type"] == "event" {
                out.push((
                    foxglove::TOPIC_LOG.to_string(),
                    Schema::Log,
                    foxglove::event_log(&v, t),
                ));
            }
        }
        _ => {}
    }
    out
}
