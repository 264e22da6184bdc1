//! The console's live picture of the fleet, kept from Zenoh: the world model (a mirror kept by
//! revision), every robot's state, link and mission tree, what each robot's camera sees, and
//! the conversation of every operator. Each change goes to every browser as one JSON message
//! over a broadcast channel; a browser that joins late (or falls behind) gets
//! [`FleetView::snapshot`] first.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use fleet_net::mirror::WorldMirror;
use fleet_net::wire::{self, Counters};
use fleet_net::world_feed::SharedWorld;
use fleet_net::{Shutdown, WireError};
use schemas::keys::Keys;
use schemas::mission::RobotState;
use schemas::sim::Detections;
use schemas::world::{Geometry, Source, WorldObject};
use serde_json::{Value, json};
use tokio::sync::broadcast;
use uuid::Uuid;
use zenoh::Session;
use zenoh::sample::SampleKind;

use hub_service::json::robot_state;

/// How often changed world objects are sent: people move at every camera frame.
const WORLD_EVERY: Duration = Duration::from_millis(250);
/// At most this often a robot's camera view is sent.
const CAMERA_EVERY: Duration = Duration::from_millis(250);
/// The period at which robot agents publish their state (`robot-agent`'s default).
const STATE_PERIOD: Duration = Duration::from_millis(200);
/// The window over which a link's quality is the share of states that arrived.
const LINK_WINDOW: Duration = Duration::from_secs(3);
/// Conversation lines kept for browsers that join later.
const LOG_LINES: usize = 300;
/// A conversation line longer than this (as JSON) is neither kept nor shown: the hub's own
/// are far shorter (utterances are capped at 600 bytes), so only a forged one gets here.
pub const MAX_LINE_BYTES: usize = 64 * 1024;
/// What the kept lines may add up to, so every new console's snapshot stays small.
pub const MAX_LOG_BYTES: usize = 1024 * 1024;

/// What is known of one robot.
struct RobotView {
    state: Option<RobotState>,
    heard: VecDeque<Instant>,
    alive: bool,
    tree: Option<Value>,
    camera: Option<Value>,
    camera_sent: Option<Instant>,
}

impl RobotView {
    fn new() -> Self {
        Self {
            state: None,
            heard: VecDeque::new(),
            alive: true,
            tree: None,
            camera: None,
            camera_sent: None,
        }
    }

    /// Share of the states expected over the last [`LINK_WINDOW`] that arrived.
    fn link(&mut self, now: Instant) -> f64 {
        while self
            .heard
            .front()
            .is_some_and(|t| now.duration_since(*t) > LINK_WINDOW)
        {
            self.heard.pop_front();
        }
        let expected = LINK_WINDOW.as_secs_f64() / STATE_PERIOD.as_secs_f64();
        (self.heard.len() as f64 / expected).min(1.0)
    }

    fn json(&mut self, name: &str, now: Instant) -> Value {
        let link = self.link(now);
        let last_seen_ms = self
            .heard
            .back()
            .map(|t| now.duration_since(*t).as_millis() as u64);
        let mut v = match &self.state {
            Some(s) => {
                let mut v = robot_state(s);
                v["path"] = s.path.iter().map(|p| json!([p.x, p.y])).collect();
                v["capabilities"] = s
                    .capabilities
                    .iter()
                    .map(|c| format!("{c:?}").to_lowercase())
                    .collect();
                v["speed"] = s.twist.v.into();
                v
            }
            None => json!({ "robot": name }),
        };
        v["type"] = "robot".into();
        v["alive"] = self.alive.into();
        v["link"] = link.into();
        v["last_seen_ms"] = last_seen_ms.into();
        v
    }
}

#[derive(Default)]
struct Inner {
    objects: BTreeMap<Uuid, Value>,
    robots: BTreeMap<String, RobotView>,
    /// Lines with their size as JSON.
    log: VecDeque<(Value, usize)>,
    log_bytes: usize,
}

/// The live picture, shared by the feeder task and every browser connection.
#[derive(Clone)]
pub struct FleetView {
    inner: Arc<Mutex<Inner>>,
    tx: broadcast::Sender<Arc<str>>,
    fleet: String,
}

impl FleetView {
    pub fn new(fleet: &str) -> Self {
        let (tx, _) = broadcast::channel(4096);
        Self {
            inner: Arc::default(),
            tx,
            fleet: fleet.to_string(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        // Plain data: a panic elsewhere while it was held leaves it usable.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn subscribe(&self) -> broadcast::Receiver<Arc<str>> {
        self.tx.subscribe()
    }

    fn send(&self, message: &Value) {
        // No browser listening is fine.
        let _ = self.tx.send(message.to_string().into());
    }

    /// Everything a browser needs to draw the fleet at once.
    pub fn snapshot(&self) -> Value {
        let now = Instant::now();
        let mut inner = self.lock();
        let objects: Vec<Value> = inner.objects.values().cloned().collect();
        let log: Vec<Value> = inner.log.iter().map(|(line, _)| line.clone()).collect();
        let mut robots = Vec::new();
        let mut trees = Vec::new();
        let mut cameras = Vec::new();
        for (name, r) in inner.robots.iter_mut() {
            robots.push(r.json(name, now));
            trees.extend(r.tree.clone());
            cameras.extend(r.camera.clone());
        }
        json!({
            "type": "snapshot",
            "fleet": self.fleet,
            "objects": objects,
            "robots": robots,
            "trees": trees,
            "cameras": cameras,
            "log": log,
        })
    }

    /// The robots in contact now.
    pub fn alive_robots(&self) -> Vec<String> {
        self.lock()
            .robots
            .iter()
            .filter(|(_, r)| r.alive)
            .map(|(name, _)| name.clone())
            .collect()
    }

    /// A line of the conversation (an exchange, a robot's word), kept and sent.
    fn say(&self, line: Value) {
        let text: Arc<str> = line.to_string().into();
        if text.len() > MAX_LINE_BYTES {
            tracing::warn!(
                bytes = text.len(),
                "a conversation line too long to keep or show is dropped"
            );
            return;
        }
        {
            let mut inner = self.lock();
            inner.log_bytes += text.len();
            inner.log.push_back((line, text.len()));
            while inner.log.len() > LOG_LINES || inner.log_bytes > MAX_LOG_BYTES {
                let Some((_, bytes)) = inner.log.pop_front() else {
                    break;
                };
                inner.log_bytes -= bytes;
            }
        }
        // No browser listening is fine.
        let _ = self.tx.send(text);
    }

    fn robot_state(&self, state: RobotState) {
        let now = Instant::now();
        let message = {
            let mut inner = self.lock();
            let name = state.robot.clone();
            let r = inner
                .robots
                .entry(name.clone())
                .or_insert_with(RobotView::new);
            r.heard.push_back(now);
            r.alive = true;
            r.state = Some(state);
            r.json(&name, now)
        };
        self.send(&message);
    }

    fn robot_presence(&self, robot: &str, alive: bool) {
        let now = Instant::now();
        let message = {
            let mut inner = self.lock();
            let r = inner
                .robots
                .entry(robot.to_string())
                .or_insert_with(RobotView::new);
            r.alive = alive;
            r.json(robot, now)
        };
        self.send(&message);
    }

    fn tree(&self, robot: &str, tree: Value) {
        let message = json!({ "type": "tree", "robot": robot, "tree": tree });
        self.lock()
            .robots
            .entry(robot.to_string())
            .or_insert_with(RobotView::new)
            .tree = Some(message.clone());
        self.send(&message);
    }

    fn camera(&self, frame: &Detections) {
        let now = Instant::now();
        let message = {
            let mut inner = self.lock();
            let r = inner
                .robots
                .entry(frame.robot.clone())
                .or_insert_with(RobotView::new);
            if r.camera_sent
                .is_some_and(|t| now.duration_since(t) < CAMERA_EVERY)
            {
                return;
            }
            r.camera_sent = Some(now);
            let p = frame.robot_pose;
            let message = json!({
                "type": "camera",
                "robot": frame.robot,
                "pose": {"x": p.x, "y": p.y, "yaw": p.yaw},
                "detections": frame.detections.iter().map(|d| json!({
                    "type": d.object_type,
                    "subtype": d.subtype,
                    "color": d.color,
                    "x": d.position.x,
                    "y": d.position.y,
                    "size": d.size.map(|s| [s.x, s.y]),
                    "person": d.is_person,
                })).collect::<Vec<_>>(),
            });
            r.camera = Some(message.clone());
            message
        };
        self.send(&message);
    }

    /// Sends the objects changed since `since` (by revision) and those gone; returns the
    /// newest revision sent.
    fn world(&self, mirror: &WorldMirror, since: u64) -> u64 {
        let objects = mirror.objects();
        let newest = objects.iter().map(|o| o.revision).max().unwrap_or(since);
        let changed: Vec<Value> = objects
            .iter()
            .filter(|o| o.revision > since)
            .map(object_json)
            .collect();
        let removed: Vec<Uuid> = {
            let mut inner = self.lock();
            let present: std::collections::HashSet<Uuid> = objects.iter().map(|o| o.id).collect();
            let removed: Vec<Uuid> = inner
                .objects
                .keys()
                .filter(|id| !present.contains(id))
                .copied()
                .collect();
            for id in &removed {
                inner.objects.remove(id);
            }
            for o in &changed {
                if let Some(id) = o["id"].as_str().and_then(|s| s.parse().ok()) {
                    inner.objects.insert(id, o.clone());
                }
            }
            removed
        };
        if !changed.is_empty() || !removed.is_empty() {
            self.send(&json!({
                "type": "objects",
                "objects": changed,
                "removed": removed.iter().map(Uuid::to_string).collect::<Vec<_>>(),
            }));
        }
        newest.max(since)
    }
}

/// A world-model object as the console draws it.
pub fn object_json(o: &WorldObject) -> Value {
    let geometry = match &o.geometry {
        Geometry::Point => Value::Null,
        Geometry::Box { length, width } => json!({"box": [length, width]}),
        Geometry::Polygon(points) => {
            json!({"polygon": points.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()})
        }
    };
    let source = match &o.source {
        Source::Map => "map".to_string(),
        Source::Robot(r) => format!("robot {r}"),
        Source::Operator(op) => format!("operator {op}"),
    };
    json!({
        "id": o.id.to_string(),
        "category": format!("{:?}", o.category).to_lowercase(),
        "object_type": o.object_type,
        "subtype": o.subtype,
        "label": o.label,
        "x": o.pose.x,
        "y": o.pose.y,
        "yaw": o.pose.yaw,
        "geometry": geometry,
        "color": o.color,
        "properties": o.properties.iter().map(|(k, b)| (k.clone(), json!(b.p_true()))).collect::<serde_json::Map<_, _>>(),
        "source": source,
        "updated_unix_ms": o.updated_unix_ms,
    })
}

/// How long a robot's word waits for the exchange that started its command.
const HOLD_FOR: Duration = Duration::from_secs(3);

/// Puts robots' words in conversation order: a robot often starts a command ("On it") before
/// the hub has published the exchange that sent it, so a word for a command not yet seen
/// waits (up to [`HOLD_FOR`]) to follow its exchange. A word sent to both the commanding and
/// a declaring operator (a correction) is shown once, under the commanding one.
#[derive(Default)]
struct Words {
    /// Command → the operator who gave it, from the exchanges.
    owners: HashMap<String, String>,
    held: Vec<(Instant, String, Value)>,
}

impl Words {
    /// An exchange: its command's held words, in order, to follow it.
    fn exchange(&mut self, line: &Value) -> Vec<Value> {
        let (Some(op), Some(id)) = (
            line["operator"].as_str(),
            line["reply"]["command_id"].as_str(),
        ) else {
            return Vec::new();
        };
        self.owners.insert(id.to_string(), op.to_string());
        let (mine, rest): (Vec<_>, Vec<_>) = std::mem::take(&mut self.held)
            .into_iter()
            .partition(|(_, command, _)| command == id);
        self.held = rest;
        mine.into_iter()
            .filter_map(|(_, _, line)| self.owned(line))
            .collect()
    }

    /// A robot's word to `operator`: the line to show now, if any.
    fn word(&mut self, mut line: Value, operator: String) -> Option<Value> {
        let command = line["command_id"].as_str().unwrap_or_default().to_string();
        line["operator"] = operator.into();
        let unknown = !self.owners.contains_key(&command) && command != Uuid::nil().to_string();
        if unknown {
            self.held.push((Instant::now(), command, line));
            return None;
        }
        self.owned(line)
    }

    /// Words held too long: their exchange is not coming (or came before the console did).
    fn overdue(&mut self) -> Vec<Value> {
        let now = Instant::now();
        let (old, young): (Vec<_>, Vec<_>) = std::mem::take(&mut self.held)
            .into_iter()
            .partition(|(t, _, _)| now.duration_since(*t) >= HOLD_FOR);
        self.held = young;
        old.into_iter().map(|(_, _, line)| line).collect()
    }

    fn owned(&mut self, line: Value) -> Option<Value> {
        let command = line["command_id"].as_str().unwrap_or_default().to_string();
        let operator = line["operator"].as_str().unwrap_or_default();
        if self
            .owners
            .get(&command)
            .is_some_and(|owner| owner != operator)
        {
            return None;
        }
        if line["final"].as_bool() == Some(true) {
            self.owners.remove(&command);
        }
        Some(line)
    }
}

/// Keeps `view` up to date from `session` until `shutdown`.
pub async fn feed(
    session: Session,
    keys: Keys,
    view: FleetView,
    shutdown: Shutdown,
) -> Result<(), WireError> {
    let counters = Arc::new(Counters::default());
    // The world's copy is kept by a task of its own, so a slow snapshot never holds up the
    // robots' states and the conversation.
    let keeper_stop = shutdown.child();
    let (world, keeper) =
        SharedWorld::declare(&session, &keys, counters.clone(), keeper_stop.clone()).await?;
    let keeper = tokio::spawn(keeper.run());
    let states = wire::subscribe(&session, &keys.robot_state_all()).await?;
    let trees = wire::subscribe(&session, &keys.robot_tree_all()).await?;
    let cameras = wire::subscribe(&session, &keys.detections_all()).await?;
    let said = wire::subscribe(&session, &keys.operator_said_all()).await?;
    let replies = wire::subscribe(&session, &keys.operator_replies_all()).await?;
    let alive_key = keys.alive_robots();
    let alive = session
        .liveliness()
        .declare_subscriber(&alive_key)
        .history(true)
        .await
        .map_err(wire::zenoh_err(&alive_key))?;
    let mut sent_revision = 0;
    let mut mirror_revision = None;
    let mut world_tick = tokio::time::interval(WORLD_EVERY);
    let mut words = Words::default();
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            _ = world_tick.tick() => {
                let mirror = world.current();
                // A new snapshot may have replaced the mirror with older revisions: resend all.
                if mirror.revision() < mirror_revision {
                    sent_revision = 0;
                }
                mirror_revision = mirror.revision();
                sent_revision = view.world(&mirror, sent_revision);
                for line in words.overdue() {
                    view.say(line);
                }
            }
            sample = states.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(state) = wire::decode_sample::<RobotState>(&sample, &counters) {
                    view.robot_state(state);
                }
            }
            sample = alive.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(robot) = keys.robot_from_alive(sample.key_expr().as_str()) {
                    view.robot_presence(robot, sample.kind() == SampleKind::Put);
                }
            }
            sample = trees.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(robot) = keys.robot_from_key(sample.key_expr().as_str()).map(str::to_string) else { continue };
                match serde_json::from_slice::<Value>(&sample.payload().to_bytes()) {
                    Ok(tree) => view.tree(&robot, tree),
                    Err(e) => tracing::debug!(%robot, "mission tree: {e}"),
                }
            }
            sample = cameras.recv_async() => {
                let Ok(sample) = sample else { break };
                if let Some(frame) = wire::decode_sample::<Detections>(&sample, &counters) {
                    view.camera(&frame);
                }
            }
            sample = said.recv_async() => {
                let Ok(sample) = sample else { break };
                // Whose exchange it is comes from the key, never from the payload.
                let Some(operator) = keys.operator_from_key(sample.key_expr().as_str()) else { continue };
                if let Ok(mut line) = serde_json::from_slice::<Value>(&sample.payload().to_bytes()) {
                    line["operator"] = operator.into();
                    let held = words.exchange(&line);
                    view.say(line);
                    for line in held {
                        view.say(line);
                    }
                }
            }
            sample = replies.recv_async() => {
                let Ok(sample) = sample else { break };
                let Some(operator) = keys.operator_from_key(sample.key_expr().as_str()).map(str::to_string) else { continue };
                if let Ok(line) = serde_json::from_slice::<Value>(&sample.payload().to_bytes())
                    && let Some(line) = words.word(line, operator)
                {
                    view.say(line);
                }
            }
        }
    }
    keeper_stop.trigger();
    if keeper.await.is_err() {
        tracing::error!("the console's world copy stopped abnormally");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kept_conversation_is_bounded_in_lines_and_bytes() {
        let view = FleetView::new("f");
        let mut browser = view.subscribe();
        // A line far longer than any the hub writes is neither kept nor shown.
        view.say(json!({"type": "said", "text": "x".repeat(MAX_LINE_BYTES)}));
        assert!(view.snapshot()["log"].as_array().is_some_and(Vec::is_empty));
        assert!(browser.try_recv().is_err());
        // Many ordinary lines: the newest LOG_LINES are kept.
        for i in 0..LOG_LINES + 50 {
            view.say(json!({"type": "said", "text": format!("line {i}")}));
        }
        let log = view.snapshot()["log"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        assert_eq!(log.len(), LOG_LINES);
        assert_eq!(log[0]["text"], "line 50");
        // Long ones: no more than MAX_LOG_BYTES in all.
        for _ in 0..40 {
            view.say(json!({"type": "said", "text": "y".repeat(MAX_LINE_BYTES - 100)}));
        }
        let snapshot = view.snapshot().to_string();
        assert!(
            snapshot.len() < MAX_LOG_BYTES + 4096,
            "{} bytes",
            snapshot.len()
        );
    }

    fn exchange(op: &str, id: &str) -> Value {
        json!({"type": "said", "operator": op, "reply": {"type": "dispatched", "command_id": id}})
    }

    fn word(id: &str, text: &str, last: bool) -> Value {
        json!({"type": "event", "command_id": id, "text": text, "final": last})
    }

    #[test]
    fn a_word_before_its_exchange_follows_it() {
        let mut words = Words::default();
        assert_eq!(words.word(word("c1", "On it", false), "ana".into()), None);
        let held = words.exchange(&exchange("ana", "c1"));
        assert_eq!(held.len(), 1);
        assert_eq!(held[0]["text"], "On it");
        assert_eq!(held[0]["operator"], "ana");
        let done = words.word(word("c1", "Done", true), "ana".into());
        assert_eq!(done.map(|d| d["text"].clone()), Some(json!("Done")));
    }

    #[test]
    fn a_word_to_two_operators_is_shown_once_under_the_commanding_one() {
        let mut words = Words::default();
        words.exchange(&exchange("ana", "c1"));
        assert!(
            words
                .word(word("c1", "Not full", false), "bo".into())
                .is_none()
        );
        assert!(
            words
                .word(word("c1", "Not full", false), "ana".into())
                .is_some()
        );
    }

    #[test]
    fn a_word_without_a_command_or_whose_exchange_never_comes_is_still_shown() {
        let mut words = Words::default();
        let nil = Uuid::nil().to_string();
        assert!(
            words
                .word(word(&nil, "Correction", false), "bo".into())
                .is_some()
        );
        assert!(words.word(word("c9", "Lost", true), "bo".into()).is_none());
        assert!(words.overdue().is_empty(), "held for a while first");
        words.held[0].0 -= HOLD_FOR;
        assert_eq!(words.overdue().len(), 1);
    }
}
