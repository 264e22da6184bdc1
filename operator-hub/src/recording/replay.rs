//! Reading recordings back: `operator-hub replay` republishes the fleet's messages on Zenoh
//! with their recorded timing, and `operator-hub inspect` summarises a file.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use fleet_net::mirror::WorldMirror;
use fleet_net::wire::{self, Counters};
use fleet_net::{Shutdown, WireError};
use schemas::codec::decode;
use schemas::keys::Keys;
use schemas::world::{WorldChange, WorldQuery, WorldSnapshot};
use serde_json::Value;
use zenoh::Session;

use super::writer::{POSTCARD, RecordError, ZENOH_KIND};

fn read(path: &Path) -> Result<Vec<u8>, RecordError> {
    std::fs::read(path).map_err(|source| RecordError::File {
        path: path.display().to_string(),
        source,
    })
}

/// The messages of an MCAP file as far as it goes. A recorder killed mid-run leaves no
/// summary or end magic and may stop inside a record: every message before the cut is read,
/// and the cut is returned to be reported. A file that is no MCAP at all is refused.
fn messages(bytes: &[u8]) -> Result<(Vec<mcap::Message<'_>>, Option<String>), RecordError> {
    let stream =
        mcap::MessageStream::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())?;
    let mut out = Vec::new();
    for message in stream {
        match message {
            Ok(m) => out.push(m),
            Err(e) if !out.is_empty() || matches!(e, mcap::McapError::UnexpectedEof) => {
                return Ok((out, Some(e.to_string())));
            }
            Err(e) => return Err(e.into()),
        }
    }
    Ok((out, None))
}

/// What a cut file loses, in words for the operator.
pub fn cut_note(read: usize, cut: &str) -> String {
    format!(
        "the file ends mid-record ({cut}) after {read} whole messages, as a recorder killed \
         mid-run leaves it; reading what is there"
    )
}

/// One recorded message of the fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// The key it travelled on, with the recorded fleet's name.
    pub key: String,
    pub log_time: u64,
    pub encoding: String,
    /// A query's reply rather than a publication.
    pub reply: bool,
    pub data: Vec<u8>,
}

/// Every message of the fleet in `path`, in log-time order (viewer channels left out).
pub fn read_fleet_messages(path: &Path) -> Result<Vec<Recorded>, RecordError> {
    let bytes = read(path)?;
    let (messages, cut) = messages(&bytes)?;
    if let Some(cut) = cut {
        tracing::warn!("{}: {}", path.display(), cut_note(messages.len(), &cut));
    }
    let mut out = Vec::new();
    for message in messages {
        let channel = &message.channel;
        if !channel.topic.starts_with("fleet/") {
            continue;
        }
        out.push(Recorded {
            key: channel.topic.clone(),
            log_time: message.log_time,
            encoding: channel.message_encoding.clone(),
            reply: channel
                .metadata
                .get(ZENOH_KIND)
                .is_some_and(|k| k == "reply"),
            data: message.data.into_owned(),
        });
    }
    out.sort_by_key(|m| m.log_time);
    Ok(out)
}

/// `fleet/<recorded>/rest` as a key of `keys`' fleet.
fn retarget(key: &str, keys: &Keys) -> Option<String> {
    let rest = key.strip_prefix("fleet/")?.split_once('/')?.1;
    Some(format!("fleet/{}/{rest}", keys.fleet()))
}

/// What a replay sent.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplayStats {
    pub published: u64,
    pub span: Duration,
}

/// Republishes every recorded publication of the fleet onto `keys`' fleet, `speed` times as
/// fast as recorded, and meanwhile answers `world/query` with the world as recorded so far
/// (the start's snapshot and the changes replayed), so the console and other tools see the
/// run as it was. With `serve_world` off, a live world model answers instead.
pub async fn replay(
    session: &Session,
    keys: &Keys,
    path: &Path,
    speed: f64,
    serve_world: bool,
    shutdown: Shutdown,
) -> Result<ReplayStats, RecordError> {
    if speed.is_nan() || speed <= 0.0 {
        return Err(RecordError::Speed(speed));
    }
    let messages = read_fleet_messages(path)?;
    let Some(first) = messages.first().map(|m| m.log_time) else {
        return Ok(ReplayStats::default());
    };
    let world = Arc::new(std::sync::Mutex::new(WorldMirror::default()));
    let server = if serve_world {
        Some(tokio::spawn(serve_recorded_world(
            session.clone(),
            keys.clone(),
            world.clone(),
            shutdown.clone(),
        )))
    } else {
        None
    };
    let started = tokio::time::Instant::now();
    let mut stats = ReplayStats::default();
    for m in &messages {
        let Some(key) = retarget(&m.key, keys) else {
            continue;
        };
        let due = started + Duration::from_secs_f64((m.log_time - first) as f64 / 1e9 / speed);
        tokio::select! {
            _ = shutdown.wait() => break,
            _ = tokio::time::sleep_until(due) => {}
        }
        if m.encoding == POSTCARD {
            let mut mirror = world.lock().unwrap_or_else(|e| e.into_inner());
            if m.reply {
                if let Ok(snapshot) = decode::<WorldSnapshot>(&m.data) {
                    mirror.apply_snapshot(snapshot);
                }
            } else if let Ok(change) = decode::<WorldChange>(&m.data) {
                let _ = mirror.apply(change);
            }
        }
        if m.reply {
            continue;
        }
        session
            .put(&key, m.data.clone())
            .await
            .map_err(wire::zenoh_err(&key))?;
        stats.published += 1;
        stats.span = Duration::from_nanos(m.log_time - first);
    }
    if let Some(server) = server {
        server.abort();
    }
    Ok(stats)
}

async fn serve_recorded_world(
    session: Session,
    keys: Keys,
    world: Arc<std::sync::Mutex<WorldMirror>>,
    shutdown: Shutdown,
) -> Result<(), WireError> {
    let key = keys.world_query();
    let queries = session
        .declare_queryable(&key)
        .await
        .map_err(wire::zenoh_err(&key))?;
    let counters = Counters::default();
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            query = queries.recv_async() => {
                let Ok(query) = query else { break };
                match wire::decode_query::<WorldQuery>(&query, &counters).await {
                    Some(WorldQuery::All) => {
                        let snapshot = {
                            let w = world.lock().unwrap_or_else(|e| e.into_inner());
                            w.revision().map(|revision| WorldSnapshot { revision, objects: w.objects() })
                        };
                        match snapshot {
                            Some(s) => { let _ = wire::reply(&query, &s).await; }
                            None => wire::reply_err(&query, "the replay has not reached the recorded world yet").await,
                        }
                    }
                    Some(_) => wire::reply_err(&query, "a replay answers only for the whole world").await,
                    None => {}
                }
            }
        }
    }
    Ok(())
}

/// A recording's summary, as `operator-hub inspect` prints it.
pub fn inspect(path: &Path) -> Result<Value, RecordError> {
    let bytes = read(path)?;
    let mut channels: BTreeMap<String, (String, String, u64)> = BTreeMap::new();
    let (mut first, mut last) = (u64::MAX, 0u64);
    let mut robots = std::collections::BTreeSet::new();
    let mut utterances = Vec::new();
    let (messages, cut) = messages(&bytes)?;
    let whole = messages.len();
    for message in messages {
        let c = &message.channel;
        let entry = channels.entry(c.topic.clone()).or_insert_with(|| {
            (
                c.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
                c.message_encoding.clone(),
                0,
            )
        });
        entry.2 += 1;
        first = first.min(message.log_time);
        last = last.max(message.log_time);
        let mut chunks = c.topic.split('/');
        if let (Some("fleet"), Some(_), Some("robot"), Some(robot)) =
            (chunks.next(), chunks.next(), chunks.next(), chunks.next())
        {
            robots.insert(robot.to_string());
        }
        if c.topic.ends_with("/said")
            && let Ok(v) = serde_json::from_slice::<Value>(&message.data)
        {
            let reply = &v["reply"];
            utterances.push(serde_json::json!({
                "operator": v["operator"],
                "text": v["text"],
                "answer": reply["type"],
                "robot": reply["robot"],
                "grounding": reply.get("summary").or_else(|| reply.get("text")).cloned().unwrap_or(Value::Null),
                "actions": reply.get("actions").cloned().unwrap_or(Value::Null),
            }));
        }
    }
    let span_s = if last >= first {
        (last - first) as f64 / 1e9
    } else {
        0.0
    };
    Ok(serde_json::json!({
        "file": path.display().to_string(),
        "messages": channels.values().map(|c| c.2).sum::<u64>(),
        "span_s": span_s,
        "robots": robots,
        "channels": channels.iter().map(|(topic, (schema, encoding, count))| serde_json::json!({
            "topic": topic, "schema": schema, "encoding": encoding, "messages": count,
        })).collect::<Vec<_>>(),
        "utterances": utterances,
        "truncated": cut.map(|cut| cut_note(whole, &cut)),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_cut_anywhere_reads_every_whole_message_before_the_cut() {
        let dir = std::env::temp_dir().join(format!("replay-cut-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("whole.mcap");
        let mut writer = super::super::writer::RecordingWriter::create(&path).expect("create");
        // Two chunks closed (as the recorder flushes each second), a third left open.
        for i in 0..30u64 {
            writer
                .fleet_message(
                    "fleet/f/robot/husky/state",
                    i,
                    format!("state {i}").as_bytes(),
                )
                .expect("write");
            if i % 10 == 9 {
                writer.flush().expect("flush");
            }
        }
        writer.finish().expect("finish");
        let whole = std::fs::read(&path).expect("read");
        let (all, cut) = messages(&whole).expect("a whole file");
        assert_eq!((all.len(), cut), (30, None));
        // Cut as kill -9 would: no summary, and anywhere inside a record.
        let mut seen = Vec::new();
        for len in (16..whole.len()).step_by(37) {
            let (read, _) = messages(&whole[..len]).expect("a cut file is read, not refused");
            assert!(
                read.iter()
                    .enumerate()
                    .all(|(i, m)| m.data.as_ref() == format!("state {i}").as_bytes()),
                "the first messages, in order"
            );
            seen.push(read.len());
        }
        assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
        assert!(seen.contains(&10) && seen.contains(&20), "{seen:?}");
        // What is not MCAP at all is still refused.
        assert!(messages(b"not an mcap file at all").is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_recorded_key_is_replayed_on_the_target_fleet() {
        let keys = Keys::new("replayed");
        assert_eq!(
            retarget("fleet/site1/robot/husky/state", &keys).as_deref(),
            Some("fleet/replayed/robot/husky/state")
        );
        assert_eq!(retarget("/tf", &keys), None);
    }
}
