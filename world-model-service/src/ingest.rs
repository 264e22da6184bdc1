//! Turning detections into objects: nearest-neighbour association within a gate, a running
//! mean of position, new objects for what matches nothing. (Tracking with Kalman filters and
//! optimal assignment replaces this in the world-model issue.)

use std::collections::HashSet;

use schemas::common::{Pose2, Vec2};
use schemas::sim::{Detection, Detections};
use schemas::world::{Category, Geometry, Source, WorldChange, WorldObject};
use uuid::Uuid;

use crate::store::Store;

/// Association gates, metres: a detection farther than this from every object of its class
/// starts a new object.
#[derive(Debug, Clone, Copy)]
pub struct Gates {
    pub object: f64,
    pub person: f64,
    /// Observations after which the running mean stops shrinking its step (so a moved object
    /// is followed instead of averaged away).
    pub max_weight: u32,
}

impl Default for Gates {
    fn default() -> Self {
        Self {
            object: 1.0,
            person: 1.5,
            max_weight: 20,
        }
    }
}

fn pose_finite(frame: &Detections) -> bool {
    let p = frame.robot_pose;
    [p.x, p.y, p.yaw].iter().all(|v| v.is_finite())
}

fn position_finite(d: &Detection) -> bool {
    d.position.x.is_finite() && d.position.y.is_finite()
}

/// How many of a frame's detections [`ingest`] refuses for numbers that are not finite.
pub fn refused(frame: &Detections) -> usize {
    if pose_finite(frame) {
        frame
            .detections
            .iter()
            .filter(|d| !position_finite(d))
            .count()
    } else {
        frame.detections.len()
    }
}

/// Fuses one frame of detections into the store; returns the changes made. Detections
/// whose numbers are not finite (or of a robot whose pose is not) are refused.
pub fn ingest(
    store: &mut Store,
    frame: &Detections,
    gates: Gates,
    now_unix_ms: u64,
) -> Vec<WorldChange> {
    let mut changes = Vec::new();
    let mut used = HashSet::new();
    if !pose_finite(frame) {
        tracing::warn!(
            "detections of {} refused: its pose is not finite",
            frame.robot
        );
        return changes;
    }
    for d in &frame.detections {
        if !position_finite(d) {
            tracing::warn!(
                "a detection of {} refused: its position is not finite",
                frame.robot
            );
            continue;
        }
        let gate = if d.is_person {
            gates.person
        } else {
            gates.object
        };
        let category = if d.is_person {
            Category::Person
        } else {
            Category::Object
        };
        let best = store
            .objects()
            .filter(|o| {
                o.category == category && o.object_type == d.object_type && !used.contains(&o.id)
            })
            .map(|o| (o.pose.position().distance(d.position), o.id))
            .filter(|(dist, _)| *dist <= gate)
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let result = match best.and_then(|(_, id)| store.get(id).cloned()) {
            Some(mut o) => {
                used.insert(o.id);
                let n = o.observations.min(gates.max_weight) as f64;
                let old = o.pose.position();
                let new = Vec2::new(
                    (old.x * n + d.position.x) / (n + 1.0),
                    (old.y * n + d.position.y) / (n + 1.0),
                );
                if d.is_person {
                    // People move: follow the detection, and estimate velocity from the jump.
                    let dt =
                        (now_unix_ms.saturating_sub(o.updated_unix_ms) as f64 / 1000.0).max(0.05);
                    o.velocity =
                        Vec2::new((d.position.x - old.x) / dt, (d.position.y - old.y) / dt);
                    o.pose =
                        Pose2::new(d.position.x, d.position.y, o.velocity.y.atan2(o.velocity.x));
                } else {
                    o.pose = Pose2::new(new.x, new.y, o.pose.yaw);
                }
                if let (Some(size), Geometry::Box { length, width }) = (d.size, &mut o.geometry) {
                    *length = (*length * n + size.x) / (n + 1.0);
                    *width = (*width * n + size.y) / (n + 1.0);
                }
                o.observations = o.observations.saturating_add(1);
                o.updated_unix_ms = now_unix_ms;
                o.source = Source::Robot(frame.robot.clone());
                store.modify(o)
            }
            None => {
                let o = new_object(d, category, &frame.robot, now_unix_ms);
                used.insert(o.id);
                store.insert(o)
            }
        };
        match result {
            Ok(change) => changes.push(change),
            Err(e) => tracing::error!("detection lost: {e}"),
        }
    }
    changes
}

fn new_object(d: &Detection, category: Category, robot: &str, now_unix_ms: u64) -> WorldObject {
    let pose = Pose2::new(d.position.x, d.position.y, 0.0);
    let mut o = WorldObject::new(
        Uuid::new_v4(),
        category,
        d.object_type.clone(),
        pose,
        Source::Robot(robot.to_string()),
    );
    o.subtype = d.subtype.clone();
    if let Some(s) = d.size {
        o.geometry = Geometry::Box {
            length: s.x,
            width: s.y,
        };
    }
    o.color = d.color.clone();
    o.observations = 1;
    o.updated_unix_ms = now_unix_ms;
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(t: &str, x: f64, y: f64) -> Detection {
        Detection {
            object_type: t.into(),
            subtype: None,
            color: None,
            position: Vec2::new(x, y),
            size: Some(Vec2::new(0.4, 0.4)),
            confidence: 0.9,
            is_person: false,
        }
    }

    fn frame(robot: &str, detections: Vec<Detection>) -> Detections {
        Detections {
            robot: robot.into(),
            sim_time_ms: 0,
            robot_pose: Pose2::default(),
            detections,
        }
    }

    #[test]
    fn repeated_detections_of_one_cone_make_one_object() {
        let mut s = Store::new();
        for i in 0..10 {
            let jitter = if i % 2 == 0 { 0.05 } else { -0.05 };
            ingest(
                &mut s,
                &frame("a", vec![det("cone", 6.0 + jitter, 1.5)]),
                Gates::default(),
                i,
            );
        }
        ingest(
            &mut s,
            &frame("b", vec![det("cone", 6.1, 1.4)]),
            Gates::default(),
            11,
        );
        assert_eq!(s.len(), 1, "two robots, one cone");
        let o = s.objects().next().expect("one");
        assert!((o.pose.x - 6.0).abs() < 0.05 && (o.pose.y - 1.5).abs() < 0.05);
        assert_eq!(o.observations, 11);
    }

    #[test]
    fn distinct_or_far_objects_stay_apart() {
        let mut s = Store::new();
        let changes = ingest(
            &mut s,
            &frame(
                "a",
                vec![
                    det("cone", 6.0, 1.5),
                    det("cone", 6.0, -1.5),
                    det("barrel", 6.0, 1.5),
                ],
            ),
            Gates::default(),
            0,
        );
        assert_eq!(changes.len(), 3);
        assert_eq!(s.len(), 3);
        // Two cones close together in one frame are not merged into one.
        ingest(
            &mut s,
            &frame("a", vec![det("cone", 6.0, 1.5), det("cone", 6.2, 1.5)]),
            Gates::default(),
            1,
        );
        assert_eq!(s.len(), 4);
    }

    #[test]
    fn detections_that_are_not_finite_change_nothing() {
        let mut s = Store::new();
        let bad = frame("a", vec![det("cone", f64::NAN, 1.0), det("cone", 6.0, 1.0)]);
        assert_eq!(refused(&bad), 1);
        assert_eq!(ingest(&mut s, &bad, Gates::default(), 0).len(), 1);
        let mut lost = frame("a", vec![det("cone", 2.0, 1.0)]);
        lost.robot_pose.x = f64::INFINITY;
        assert_eq!(refused(&lost), 1);
        assert!(ingest(&mut s, &lost, Gates::default(), 1).is_empty());
        assert_eq!(s.len(), 1);
    }
}
