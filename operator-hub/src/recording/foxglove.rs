//! The fleet's messages in Foxglove's well-known JSON schemas, for viewers: world-model
//! objects and robots as `foxglove.SceneUpdate`, robot poses as `foxglove.FrameTransform`,
//! planned paths as `foxglove.PosesInFrame`, the conversation as `foxglove.Log`. The schemas
//! (`operator-hub/data/foxglove/*.json`) go into the recording beside the messages.

use schemas::mission::RobotState;
use schemas::world::{ChangeKind, Geometry, WorldObject};
use serde_json::{Value, json};

/// The map frame every pose is in.
pub const MAP_FRAME: &str = "map";

/// Topics of the viewer channels.
pub const TOPIC_WORLD: &str = "/foxglove/world";
pub const TOPIC_ROBOTS: &str = "/foxglove/robots";
pub const TOPIC_TF: &str = "/tf";
pub const TOPIC_LOG: &str = "/foxglove/log";

pub fn path_topic(robot: &str) -> String {
    format!("/foxglove/path/{robot}")
}

/// A well-known schema: its name and its JSON Schema.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Schema {
    SceneUpdate,
    FrameTransform,
    PosesInFrame,
    Log,
}

impl Schema {
    pub fn name(self) -> &'static str {
        match self {
            Schema::SceneUpdate => "foxglove.SceneUpdate",
            Schema::FrameTransform => "foxglove.FrameTransform",
            Schema::PosesInFrame => "foxglove.PosesInFrame",
            Schema::Log => "foxglove.Log",
        }
    }

    pub fn json_schema(self) -> &'static str {
        match self {
            Schema::SceneUpdate => include_str!("../../data/foxglove/SceneUpdate.json"),
            Schema::FrameTransform => include_str!("../../data/foxglove/FrameTransform.json"),
            Schema::PosesInFrame => include_str!("../../data/foxglove/PosesInFrame.json"),
            Schema::Log => include_str!("../../data/foxglove/Log.json"),
        }
    }
}

/// Foxglove's `Log` levels.
#[derive(Debug, Clone, Copy)]
pub enum Level {
    Info = 2,
    Warning = 3,
    Error = 4,
}

fn time(unix_ns: u64) -> Value {
    json!({"sec": unix_ns / 1_000_000_000, "nsec": unix_ns % 1_000_000_000})
}

fn yaw_quaternion(yaw: f64) -> Value {
    json!({"x": 0.0, "y": 0.0, "z": (yaw / 2.0).sin(), "w": (yaw / 2.0).cos()})
}

fn pose(x: f64, y: f64, z: f64, yaw: f64) -> Value {
    json!({"position": {"x": x, "y": y, "z": z}, "orientation": yaw_quaternion(yaw)})
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

/// A colour name as the simulator's camera reports it.
fn colour(name: Option<&str>) -> Value {
    let (r, g, b) = match name {
        Some("orange") => (0.95, 0.55, 0.16),
        Some("blue") => (0.18, 0.44, 0.82),
        Some("red") => (0.84, 0.27, 0.27),
        Some("black") => (0.17, 0.17, 0.17),
        Some("gray" | "grey") => (0.54, 0.56, 0.59),
        Some("green") => (0.25, 0.61, 0.29),
        Some("yellow") => (0.91, 0.77, 0.28),
        Some("white") => (0.96, 0.96, 0.96),
        Some("brown") => (0.55, 0.35, 0.17),
        _ => (0.48, 0.53, 0.58),
    };
    rgba(r, g, b, 1.0)
}

fn entity(unix_ns: u64, id: &str, metadata: Vec<(String, String)>) -> Value {
    json!({
        "timestamp": time(unix_ns),
        "frame_id": MAP_FRAME,
        "id": id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": false,
        "metadata": metadata.into_iter().map(|(k, v)| json!({"key": k, "value": v})).collect::<Vec<_>>(),
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    })
}

fn label(x: f64, y: f64, z: f64, text: &str) -> Value {
    json!({
        "pose": pose(x, y, z, 0.0),
        "billboard": true,
        "font_size": 14.0,
        "scale_invariant": true,
        "color": rgba(0.1, 0.1, 0.12, 1.0),
        "text": text,
    })
}

/// One world-model object as a scene entity: a region's outline, a waypoint's marker, an
/// object's footprint as a box (a cylinder for round things) with its name.
pub fn object_entity(o: &WorldObject, unix_ns: u64) -> Value {
    let id = o.id.to_string();
    let name = o
        .label
        .clone()
        .unwrap_or_else(|| o.object_type.replace('-', " "));
    let mut metadata = vec![
        ("type".to_string(), o.object_type.clone()),
        (
            "category".to_string(),
            format!("{:?}", o.category).to_lowercase(),
        ),
    ];
    for (property, belief) in &o.properties {
        metadata.push((property.clone(), format!("{:.2}", belief.p_true())));
    }
    let mut e = entity(unix_ns, &id, metadata);
    let (x, y, yaw) = (o.pose.x, o.pose.y, o.pose.yaw);
    match &o.geometry {
        Geometry::Polygon(points) => {
            e["lines"] = json!([{
                "type": 1,
                "pose": pose(0.0, 0.0, 0.0, 0.0),
                "thickness": 0.1,
                "scale_invariant": false,
                "points": points.iter().map(|p| json!({"x": p.x, "y": p.y, "z": 0.0})).collect::<Vec<_>>(),
                "color": rgba(0.4, 0.4, 0.45, 1.0),
                "colors": [],
                "indices": [],
            }]);
            e["texts"] = json!([label(x, y, 0.2, &name)]);
        }
        geometry => {
            let (length, width) = match geometry {
                Geometry::Box { length, width } => (*length, *width),
                _ => (0.4, 0.4),
            };
            let height = match o.object_type.as_str() {
                "waypoint" => 0.05,
                "cone" => 0.7,
                "barrier" => 1.0,
                _ if o.category == schemas::world::Category::Person => 1.7,
                _ => 0.9,
            };
            let round = matches!(o.object_type.as_str(), "barrel" | "drum" | "cone")
                || o.category == schemas::world::Category::Person;
            let body = json!({
                "pose": pose(x, y, height / 2.0, yaw),
                "size": {"x": length, "y": width, "z": height},
                "color": colour(o.color.as_deref()),
            });
            if round {
                let mut c = body;
                c["bottom_scale"] = json!(1.0);
                c["top_scale"] = json!(if o.object_type == "cone" { 0.1 } else { 1.0 });
                e["cylinders"] = json!([c]);
            } else {
                e["cubes"] = json!([body]);
            }
            e["texts"] = json!([label(x, y, height + 0.4, &name)]);
        }
    }
    e
}

/// What one world-model change does to the scene.
pub fn world_change(change: &ChangeKind, unix_ns: u64) -> Value {
    match change {
        ChangeKind::Inserted(o) | ChangeKind::Modified(o) => {
            json!({"deletions": [], "entities": [object_entity(o, unix_ns)]})
        }
        ChangeKind::Deleted(id) => json!({
            "deletions": [{"timestamp": time(unix_ns), "type": 0, "id": id.to_string()}],
            "entities": [],
        }),
    }
}

/// The whole world at once (a recording's start).
pub fn world_snapshot(objects: &[WorldObject], unix_ns: u64) -> Value {
    json!({
        "deletions": [{"timestamp": time(unix_ns), "type": 1, "id": ""}],
        "entities": objects.iter().map(|o| object_entity(o, unix_ns)).collect::<Vec<_>>(),
    })
}

/// A robot as the scene shows it: a box for its base, an arrow for its heading, its name.
pub fn robot_entity(s: &RobotState, unix_ns: u64) -> Value {
    let mut metadata = vec![
        ("platform".to_string(), s.platform.name().to_string()),
        ("battery".to_string(), format!("{:.2}", s.battery)),
    ];
    if let Some((id, status)) = s.mission {
        metadata.push(("mission".to_string(), format!("{id} {status:?}")));
    }
    let mut e = entity(unix_ns, &format!("robot/{}", s.robot), metadata);
    let (x, y, yaw) = (s.pose.x, s.pose.y, s.pose.yaw);
    e["cubes"] = json!([{
        "pose": pose(x, y, 0.25, yaw),
        "size": {"x": 0.99, "y": 0.67, "z": 0.5},
        "color": rgba(0.95, 0.77, 0.06, 1.0),
    }]);
    e["arrows"] = json!([{
        "pose": pose(x, y, 0.6, yaw),
        "shaft_length": 0.6, "shaft_diameter": 0.08, "head_length": 0.25, "head_diameter": 0.2,
        "color": rgba(0.05, 0.42, 0.8, 1.0),
    }]);
    e["texts"] = json!([label(x, y, 1.2, &s.robot)]);
    e
}

pub fn robot_scene(s: &RobotState, unix_ns: u64) -> Value {
    json!({"deletions": [], "entities": [robot_entity(s, unix_ns)]})
}

/// The robot's pose as a transform from the map to its base frame (named after it).
pub fn robot_transform(s: &RobotState, unix_ns: u64) -> Value {
    json!({
        "timestamp": time(unix_ns),
        "parent_frame_id": MAP_FRAME,
        "child_frame_id": s.robot,
        "translation": {"x": s.pose.x, "y": s.pose.y, "z": 0.0},
        "rotation": yaw_quaternion(s.pose.yaw),
    })
}

/// The path the robot follows, as poses heading from each point to the next.
pub fn robot_path(s: &RobotState, unix_ns: u64) -> Value {
    let poses: Vec<Value> = s
        .path
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let next = s.path.get(i + 1).unwrap_or(p);
            let prev = if i > 0 { s.path[i - 1] } else { *p };
            let (dx, dy) = if next != p {
                (next.x - p.x, next.y - p.y)
            } else {
                (p.x - prev.x, p.y - prev.y)
            };
            pose(p.x, p.y, 0.05, dy.atan2(dx))
        })
        .collect();
    json!({"timestamp": time(unix_ns), "frame_id": MAP_FRAME, "poses": poses})
}

/// One line of the conversation.
pub fn log(unix_ns: u64, level: Level, name: &str, message: &str) -> Value {
    json!({
        "timestamp": time(unix_ns),
        "level": level as u8,
        "message": message,
        "name": name,
        "file": "",
        "line": 0,
    })
}

/// An exchange (`operator/<o>/said`): what was said, to whom, and how it was understood.
pub fn exchange_log(said: &Value, unix_ns: u64) -> Value {
    let operator = said["operator"].as_str().unwrap_or("operator");
    let reply = &said["reply"];
    let kind = reply["type"].as_str().unwrap_or_default();
    let answer = match kind {
        "dispatched" => format!(
            "understood: {}",
            reply["summary"].as_str().unwrap_or_default()
        ),
        _ => reply["text"].as_str().unwrap_or_default().to_string(),
    };
    let level = match kind {
        "dispatched" | "noted" => Level::Info,
        "question" => Level::Warning,
        _ => Level::Error,
    };
    let to = said["robot"]
        .as_str()
        .or_else(|| reply["robot"].as_str())
        .map(|r| format!(" → {r}"))
        .unwrap_or_default();
    let text = said["text"].as_str().unwrap_or_default();
    log(
        unix_ns,
        level,
        &format!("operator/{operator}"),
        &format!("{operator}{to}: \"{text}\" — {answer}"),
    )
}

/// A robot's word about a command (`operator/<o>/replies`).
pub fn event_log(event: &Value, unix_ns: u64) -> Value {
    let robot = event["robot"].as_str().unwrap_or("robot");
    let level = match event["status"].as_str() {
        Some("failed" | "canceled") => Level::Error,
        _ => Level::Info,
    };
    log(
        unix_ns,
        level,
        &format!("robot/{robot}"),
        &format!("{robot}: {}", event["text"].as_str().unwrap_or_default()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::common::{Platform, Pose2, Twist2, Vec2};

    #[test]
    fn a_yaw_is_a_rotation_about_z() {
        let q = yaw_quaternion(std::f64::consts::FRAC_PI_2);
        assert!((q["z"].as_f64().unwrap() - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((q["w"].as_f64().unwrap() - 0.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_robot_state_becomes_a_transform_and_a_path() {
        let s = RobotState {
            robot: "husky".into(),
            platform: Platform::Husky,
            capabilities: vec![],
            pose: Pose2::new(1.0, 2.0, 0.0),
            twist: Twist2::default(),
            battery: 0.9,
            mission: None,
            path: vec![Vec2::new(0.0, 0.0), Vec2::new(0.0, 1.0)],
            unix_ms: 1,
            world_revision: None,
        };
        let t = robot_transform(&s, 1_500_000_000);
        assert_eq!(t["timestamp"], json!({"sec": 1, "nsec": 500_000_000}));
        assert_eq!(t["child_frame_id"], "husky");
        let p = robot_path(&s, 0);
        assert_eq!(p["poses"].as_array().unwrap().len(), 2);
        // Both poses head north, along the path.
        let z = p["poses"][1]["orientation"]["z"].as_f64().unwrap();
        assert!((z - 0.5f64.sqrt()).abs() < 1e-12);
    }
}
