//! Turning detections into objects: each frame's detections of a class are assigned to that
//! class's tracks by optimal matching within a gate, each matched track's Kalman filter
//! takes the detection, unmatched detections start tracks, and people unseen for a while
//! are dropped (see [`crate::track`]).

use std::collections::BTreeMap;

use schemas::common::{Pose2, Vec2};
use schemas::sim::{Detection, Detections, LidarFrame};
use schemas::world::{Category, Geometry, Source, WorldChange, WorldObject};
use uuid::Uuid;

use crate::store::Store;
use crate::track::{Filter, LidarTrack, Noise, Tracks, assign};

/// Association gates and track lifetimes.
#[derive(Debug, Clone, Copy)]
pub struct Gates {
    /// Metres: a detection farther than this from every free track of its class starts a
    /// new one.
    pub object: f64,
    pub person: f64,
    /// A person's track unseen this long is dropped (ms).
    pub person_lost_ms: u64,
    /// A perceived object unseen this long is aged out (ms), unless someone named it or
    /// declared something of it: the world model is also the map, so this is long.
    pub object_stale_ms: u64,
    pub noise: Noise,
}

impl Default for Gates {
    fn default() -> Self {
        Self {
            object: 1.0,
            person: 1.5,
            person_lost_ms: 10_000,
            object_stale_ms: 30 * 60_000,
            noise: Noise::default(),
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
    tracks: &mut Tracks,
    frame: &Detections,
    gates: Gates,
    now_unix_ms: u64,
) -> Vec<WorldChange> {
    let mut changes = Vec::new();
    if !pose_finite(frame) {
        tracing::warn!(
            "detections of {} refused: its pose is not finite",
            frame.robot
        );
        return changes;
    }
    let mut by_class: BTreeMap<(bool, &str), Vec<&Detection>> = BTreeMap::new();
    for d in &frame.detections {
        if position_finite(d) {
            by_class
                .entry((d.is_person, d.object_type.as_str()))
                .or_default()
                .push(d);
        } else {
            tracing::warn!(
                "a detection of {} refused: its position is not finite",
                frame.robot
            );
        }
    }
    let noise = gates.noise;
    for ((is_person, class), detections) in by_class {
        let (category, gate, q) = if is_person {
            (Category::Person, gates.person, noise.person_accel)
        } else {
            (Category::Object, gates.object, noise.object_accel)
        };
        // Only what prediction needs; an object is copied when a detection updates it.
        let candidates: Vec<&WorldObject> = store
            .objects()
            .filter(|o| o.category == category && o.object_type == class)
            .collect();
        let ids: Vec<Uuid> = candidates.iter().map(|o| o.id).collect();
        let predicted: Vec<Filter> = candidates
            .iter()
            .map(|o| {
                let filter = tracks.filters.get(&o.id).cloned().unwrap_or_else(|| {
                    let mut f = Filter::new(o.pose.x, o.pose.y, o.updated_unix_ms, noise);
                    f.state[2] = o.velocity.x;
                    f.state[3] = o.velocity.y;
                    f
                });
                filter.predicted(now_unix_ms, q)
            })
            .collect();
        let distance: Vec<Vec<f64>> = detections
            .iter()
            .map(|d| {
                predicted
                    .iter()
                    .map(|f| {
                        let (x, y) = f.position();
                        d.position.distance(Vec2::new(x, y))
                    })
                    .collect()
            })
            .collect();
        for (d, matched) in detections.iter().zip(assign(&distance, gate)) {
            let result = match matched {
                Some(t) => {
                    let Some(mut o) = store.get(ids[t]).cloned() else {
                        continue;
                    };
                    let filter = predicted[t].updated(d.position.x, d.position.y, noise);
                    let (x, y) = filter.position();
                    let (vx, vy) = filter.velocity();
                    let n = f64::from(o.observations.min(20));
                    if is_person {
                        o.velocity = Vec2::new(vx, vy);
                        let yaw = if vx.hypot(vy) > 0.2 {
                            vy.atan2(vx)
                        } else {
                            o.pose.yaw
                        };
                        o.pose = Pose2::new(x, y, yaw);
                    } else {
                        o.pose = Pose2::new(x, y, o.pose.yaw);
                    }
                    if let (Some(size), Geometry::Box { length, width }) = (d.size, &mut o.geometry)
                    {
                        *length = (*length * n + size.x) / (n + 1.0);
                        *width = (*width * n + size.y) / (n + 1.0);
                    }
                    o.observations = o.observations.saturating_add(1);
                    o.updated_unix_ms = now_unix_ms;
                    o.source = Source::Robot(frame.robot.clone());
                    tracks.filters.insert(o.id, filter);
                    if is_person {
                        link(tracks, o.id, (x, y), gate);
                    }
                    store.modify_seen(o)
                }
                None => {
                    let o = new_object(d, category, &frame.robot, now_unix_ms);
                    if is_person {
                        link(tracks, o.id, (d.position.x, d.position.y), gate);
                    }
                    tracks.filters.insert(
                        o.id,
                        Filter::new(d.position.x, d.position.y, now_unix_ms, noise),
                    );
                    store.insert(o)
                }
            };
            match result {
                Ok(change) => changes.push(change),
                Err(e) => tracing::error!("detection lost: {e}"),
            }
        }
    }
    // People move on: a person's track unseen for a while is gone. A perceived object unseen
    // for much longer is aged out, unless it carries what someone said of it.
    let lost: Vec<Uuid> = store
        .objects()
        .filter(|o| {
            let unseen = now_unix_ms.saturating_sub(o.updated_unix_ms);
            let said = o.label.is_some() || o.properties.values().any(|b| b.declared.is_some());
            matches!(o.source, Source::Robot(_))
                && match o.category {
                    Category::Person => unseen > gates.person_lost_ms,
                    Category::Object => unseen > gates.object_stale_ms && !said,
                    _ => false,
                }
        })
        .map(|o| o.id)
        .collect();
    for id in lost {
        tracks.filters.remove(&id);
        match store.delete(id) {
            Ok(change) => changes.push(change),
            Err(e) => tracing::error!("lost track {id}: {e}"),
        }
    }
    changes
}

/// Hands a person the camera sees to the lidar track where it is, so that the lidar keeps
/// following them out of the camera's view.
fn link(tracks: &mut Tracks, person: Uuid, (x, y): (f64, f64), gate: f64) {
    let nearest = tracks
        .lidar
        .iter()
        .map(|t| {
            let (tx, ty) = t.filter.position();
            ((tx - x).hypot(ty - y), t.id)
        })
        .filter(|(d, _)| *d <= gate)
        .min_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((_, id)) = nearest {
        // One person per lidar track.
        tracks.links.retain(|_, l| *l != id);
        tracks.links.insert(person, id);
    }
}

/// How long the lidar tracker keeps a track it no longer sees (ms).
const LIDAR_LOST_MS: u64 = 2_000;
/// A person the camera has not seen for this long is followed by their lidar track (ms).
const CAMERA_GAP_MS: u64 = 300;

/// One lidar sweep: its clusters assigned to the lidar's tracks; a person the camera lost
/// sight of moves with the lidar track linked to them, so they keep their id until the
/// camera sees them again. Returns the changes made.
pub fn ingest_lidar(
    store: &mut Store,
    tracks: &mut Tracks,
    frame: &LidarFrame,
    gates: Gates,
    now_unix_ms: u64,
) -> Vec<WorldChange> {
    let p = frame.robot_pose;
    if ![p.x, p.y, p.yaw].iter().all(|v| v.is_finite()) {
        tracing::warn!("lidar of {} refused: its pose is not finite", frame.robot);
        return vec![];
    }
    let noise = gates.noise;
    let points: Vec<Vec2> = frame
        .points
        .iter()
        .copied()
        .filter(|v| v.x.is_finite() && v.y.is_finite())
        .collect();
    let predicted: Vec<Filter> = tracks
        .lidar
        .iter()
        .map(|t| t.filter.predicted(now_unix_ms, noise.person_accel))
        .collect();
    let distance: Vec<Vec<f64>> = points
        .iter()
        .map(|v| {
            predicted
                .iter()
                .map(|f| {
                    let (x, y) = f.position();
                    v.distance(Vec2::new(x, y))
                })
                .collect()
        })
        .collect();
    let mut updated = Vec::new();
    for (v, matched) in points.iter().zip(assign(&distance, gates.person)) {
        match matched {
            Some(t) => {
                tracks.lidar[t].filter = predicted[t].updated(v.x, v.y, noise);
                tracks.lidar[t].seen_ms = now_unix_ms;
                updated.push(tracks.lidar[t].id);
            }
            None => {
                let id = tracks.new_lidar_id();
                tracks.lidar.push(LidarTrack {
                    id,
                    filter: Filter::new(v.x, v.y, now_unix_ms, noise),
                    seen_ms: now_unix_ms,
                });
                updated.push(id);
            }
        }
    }
    tracks
        .lidar
        .retain(|t| now_unix_ms.saturating_sub(t.seen_ms) <= LIDAR_LOST_MS);
    let alive: Vec<u64> = tracks.lidar.iter().map(|t| t.id).collect();
    tracks.links.retain(|_, l| alive.contains(l));
    let mut changes = Vec::new();
    let followed: Vec<(Uuid, u64)> = tracks.links.iter().map(|(p, l)| (*p, *l)).collect();
    for (person, lidar) in followed {
        let Some(track) = tracks
            .lidar
            .iter()
            .find(|t| t.id == lidar && updated.contains(&t.id))
        else {
            continue;
        };
        let Some(mut o) = store.get(person).cloned() else {
            tracks.links.remove(&person);
            continue;
        };
        if now_unix_ms.saturating_sub(o.updated_unix_ms) < CAMERA_GAP_MS {
            continue;
        }
        let (x, y) = track.filter.position();
        let (vx, vy) = track.filter.velocity();
        o.pose = Pose2::new(
            x,
            y,
            if vx.hypot(vy) > 0.2 {
                vy.atan2(vx)
            } else {
                o.pose.yaw
            },
        );
        o.velocity = Vec2::new(vx, vy);
        o.updated_unix_ms = now_unix_ms;
        o.source = Source::Robot(frame.robot.clone());
        // The camera's filter follows the hand-off, so its next sighting fits.
        let mut filter = track.filter.clone();
        filter.at_ms = now_unix_ms;
        tracks.filters.insert(person, filter);
        match store.modify_seen(o) {
            Ok(change) => changes.push(change),
            Err(e) => tracing::error!("lidar hand-off lost: {e}"),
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
    use schemas::world::WorldObject;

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
        let mut t = Tracks::default();
        for i in 0..10 {
            let jitter = if i % 2 == 0 { 0.05 } else { -0.05 };
            ingest(
                &mut s,
                &mut t,
                &frame("a", vec![det("cone", 6.0 + jitter, 1.5)]),
                Gates::default(),
                i,
            );
        }
        ingest(
            &mut s,
            &mut t,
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
        let mut t = Tracks::default();
        let changes = ingest(
            &mut s,
            &mut t,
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
            &mut t,
            &frame("a", vec![det("cone", 6.0, 1.5), det("cone", 6.2, 1.5)]),
            Gates::default(),
            1,
        );
        assert_eq!(s.len(), 4);
    }

    #[test]
    fn detections_that_are_not_finite_change_nothing() {
        let mut s = Store::new();
        let mut t = Tracks::default();
        let bad = frame("a", vec![det("cone", f64::NAN, 1.0), det("cone", 6.0, 1.0)]);
        assert_eq!(refused(&bad), 1);
        assert_eq!(ingest(&mut s, &mut t, &bad, Gates::default(), 0).len(), 1);
        let mut lost = frame("a", vec![det("cone", 2.0, 1.0)]);
        lost.robot_pose.x = f64::INFINITY;
        assert_eq!(refused(&lost), 1);
        assert!(ingest(&mut s, &mut t, &lost, Gates::default(), 1).is_empty());
        assert_eq!(s.len(), 1);
    }

    fn person(x: f64, y: f64) -> Detection {
        Detection {
            is_person: true,
            ..det("person", x, y)
        }
    }

    #[test]
    fn a_walking_person_keeps_one_id_and_a_velocity_and_is_dropped_when_long_unseen() {
        let mut s = Store::new();
        let mut t = Tracks::default();
        let g = Gates::default();
        for k in 0..30u64 {
            // 1.2 m/s along x, seen by two robots in turn.
            let robot = if k % 2 == 0 { "a" } else { "b" };
            let x = 1.2 * k as f64 / 10.0;
            ingest(
                &mut s,
                &mut t,
                &frame(robot, vec![person(x, 2.0)]),
                g,
                k * 100,
            );
        }
        assert_eq!(s.len(), 1, "one person, one track");
        let p = s.objects().next().expect("tracked").clone();
        assert!((p.velocity.x - 1.2).abs() < 0.15, "{:?}", p.velocity);
        // Out of sight for a while, then seen again where the track predicts: same id.
        ingest(&mut s, &mut t, &frame("a", vec![]), g, 3900);
        ingest(&mut s, &mut t, &frame("a", vec![person(4.6, 2.0)]), g, 4000);
        assert_eq!(s.objects().map(|o| o.id).collect::<Vec<_>>(), [p.id]);
        // Unseen past the limit: gone.
        let changes = ingest(
            &mut s,
            &mut t,
            &frame("a", vec![]),
            g,
            4000 + g.person_lost_ms + 1,
        );
        assert_eq!(changes.len(), 1);
        assert!(s.is_empty());
    }

    #[test]
    fn close_objects_are_assigned_optimally_not_nearest_first() {
        let mut s = Store::new();
        let mut t = Tracks::default();
        let g = Gates::default();
        ingest(
            &mut s,
            &mut t,
            &frame("a", vec![det("cone", 0.0, 0.0), det("cone", 1.0, 0.0)]),
            g,
            0,
        );
        let ids: Vec<Uuid> = s.objects().map(|o| o.id).collect();
        // The first detection is nearer the second cone, but giving it that one would leave
        // the other detection beyond the gate of the first: both go to their own.
        ingest(
            &mut s,
            &mut t,
            &frame("b", vec![det("cone", 0.55, 0.0), det("cone", 1.6, 0.0)]),
            g,
            100,
        );
        assert_eq!(s.len(), 2);
        assert_eq!(s.objects().map(|o| o.id).collect::<Vec<_>>(), ids);
    }

    #[test]
    fn stale_perceived_objects_age_out_unless_something_was_said_of_them() {
        let mut s = Store::new();
        let mut t = Tracks::default();
        let g = Gates::default();
        ingest(
            &mut s,
            &mut t,
            &frame("a", vec![det("cone", 1.0, 0.0), det("barrel", 5.0, 0.0)]),
            g,
            0,
        );
        let barrel = s.objects().find(|o| o.object_type == "barrel").unwrap().id;
        s.observe(schemas::world::Evidence {
            object: barrel,
            property: "full".into(),
            source: Source::Operator("op".into()),
            observation: schemas::world::Observation::Declared(true),
            unix_ms: 0,
        })
        .unwrap();
        ingest(&mut s, &mut t, &frame("a", vec![]), g, g.object_stale_ms);
        assert_eq!(s.len(), 2, "not yet stale");
        ingest(
            &mut s,
            &mut t,
            &frame("a", vec![]),
            g,
            g.object_stale_ms + 1,
        );
        assert_eq!(s.objects().map(|o| o.id).collect::<Vec<_>>(), [barrel]);
    }

    #[test]
    fn a_person_out_of_the_camera_s_view_is_followed_by_the_lidar_and_keeps_their_id() {
        let mut s = Store::new();
        let mut t = Tracks::default();
        let g = Gates::default();
        let sweep = |x: f64| LidarFrame {
            robot: "a".into(),
            sim_time_ms: 0,
            robot_pose: Pose2::default(),
            // The person, and another mover far off.
            points: vec![Vec2::new(x, 2.0), Vec2::new(-8.0, -8.0)],
        };
        let mut id = None;
        // 1 m/s along x for 20 s: the camera sees the first 3 s and the last 2 s, the lidar
        // all of it. The gap (15 s) is longer than a person's track lives without sightings.
        for k in 0..=200u64 {
            let (now, x) = (k * 100, k as f64 / 10.0);
            ingest_lidar(&mut s, &mut t, &sweep(x), g, now);
            let camera = if k <= 30 || k >= 180 {
                vec![person(x, 2.0)]
            } else {
                vec![]
            };
            ingest(&mut s, &mut t, &frame("a", camera), g, now);
            let people: Vec<&WorldObject> = s
                .objects()
                .filter(|o| o.category == Category::Person)
                .collect();
            assert_eq!(people.len(), 1, "one person at step {k}");
            assert_eq!(
                *id.get_or_insert(people[0].id),
                people[0].id,
                "same id at step {k}"
            );
            if k == 120 {
                assert!(
                    (people[0].pose.x - 12.0).abs() < 0.3,
                    "followed: {:?}",
                    people[0].pose
                );
            }
        }
    }
}
