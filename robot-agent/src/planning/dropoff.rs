//! Where to put what the robot clears out of the way (paper §5.5): a drop-off clear of the
//! passage, chosen from the world model when the mission begins.
//!
//! The passage is the corridor the robot was driving along: the line from the robot through
//! the object, as wide as a robot needs to pass the object's place. A drop-off lies outside
//! that corridor, with room around it for the object, and with a place beside it where the
//! base can stand to set the object down; among those, the nearest to the object and the
//! robot wins.

use schemas::common::Vec2;
use schemas::world::{Geometry, WorldObject};
use uuid::Uuid;

use crate::navigation::grid::distance_to_object;

/// Where the object goes and where the base stands to put it there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DropOff {
    pub place: Vec2,
    pub stand: Vec2,
}

/// Room a passing robot needs beside its own radius, m.
const PASSING_ROOM: f64 = 0.5;
/// Free space kept around the set-down object, m.
const OBJECT_ROOM: f64 = 0.3;
/// Free space kept around the standing base, m.
const BASE_ROOM: f64 = 0.25;
/// Gap between the base and the object it sets down, m.
const SET_DOWN_GAP: f64 = 0.15;

/// Half the diagonal of an object's footprint (its reach from its centre), m.
pub fn extent(o: &WorldObject) -> f64 {
    match &o.geometry {
        Geometry::Box { length, width } => length.hypot(*width) / 2.0,
        _ => 0.25,
    }
}

/// A drop-off for `object` clear of the passage a robot of `radius` at `robot` drives along,
/// among `objects` (the world model); `None` when no free place is within 6 m.
pub fn choose(
    objects: &[WorldObject],
    object: &WorldObject,
    robot: Vec2,
    radius: f64,
) -> Option<DropOff> {
    let centre = object.pose.position();
    let size = extent(object);
    let (dx, dy) = (centre.x - robot.x, centre.y - robot.y);
    let len = dx.hypot(dy);
    let along = if len > 1e-6 {
        Vec2::new(dx / len, dy / len)
    } else {
        Vec2::new(1.0, 0.0)
    };
    let corridor = radius + PASSING_ROOM + size;
    let obstacles: Vec<&WorldObject> = objects
        .iter()
        .filter(|o| o.id != object.id && o.is_obstacle())
        .collect();
    let clearance = |p: Vec2, skip: Option<Uuid>| {
        obstacles
            .iter()
            .filter(|o| Some(o.id) != skip)
            .map(|o| distance_to_object(o, p))
            .fold(f64::INFINITY, f64::min)
    };
    let mut best: Option<(f64, DropOff)> = None;
    for ring in 0..=18 {
        let r = 1.5 + 0.25 * f64::from(ring);
        for step in 0..24 {
            let a = f64::from(step) * std::f64::consts::TAU / 24.0;
            let place = Vec2::new(centre.x + r * a.cos(), centre.y + r * a.sin());
            let lateral = (along.x * (place.y - centre.y) - along.y * (place.x - centre.x)).abs();
            if lateral < corridor || clearance(place, None) < size + OBJECT_ROOM {
                continue;
            }
            // The base stands between the place and where the object was.
            let back = Vec2::new(centre.x - place.x, centre.y - place.y);
            let d = radius + size + SET_DOWN_GAP;
            let stand = Vec2::new(place.x + back.x / r * d, place.y + back.y / r * d);
            if clearance(stand, None) < radius + BASE_ROOM {
                continue;
            }
            let cost = r + 0.3 * place.distance(robot);
            if best.is_none_or(|(c, _)| cost < c) {
                best = Some((
                    cost,
                    DropOff {
                        place: round(place),
                        stand: round(stand),
                    },
                ));
            }
        }
    }
    best.map(|(_, d)| d)
}

/// To the centimetre, as facts carry their numbers.
fn round(p: Vec2) -> Vec2 {
    Vec2::new((p.x * 100.0).round() / 100.0, (p.y * 100.0).round() / 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::common::Pose2;
    use schemas::world::{Category, Source};

    fn boxed(x: f64, y: f64, length: f64, width: f64, yaw: f64) -> WorldObject {
        let mut o = WorldObject::new(
            Uuid::new_v4(),
            Category::Object,
            "barrier",
            Pose2::new(x, y, yaw),
            Source::Map,
        );
        o.geometry = Geometry::Box { length, width };
        o
    }

    /// The field scenario's passage: barriers along x at y = 6 and y = 10, debris between.
    #[test]
    fn the_drop_off_is_outside_the_passage_with_room_to_stand() {
        let debris = boxed(6.0, 8.0, 0.5, 0.3, 0.3);
        let objects = vec![
            boxed(6.0, 10.0, 2.0, 0.4, 0.0),
            boxed(6.0, 6.0, 2.0, 0.4, 0.0),
            debris.clone(),
        ];
        let d = choose(&objects, &debris, Vec2::new(0.0, 8.0), 0.6).expect("a drop-off");
        let in_passage = (5.0..=7.0).contains(&d.place.x) && (6.2..=9.8).contains(&d.place.y);
        assert!(!in_passage, "{d:?}");
        assert!(
            (d.place.y - 8.0).abs() >= 0.6 + 0.5,
            "{d:?} off the robot's line"
        );
        for o in &objects[..2] {
            assert!(distance_to_object(o, d.place) >= 0.59, "{d:?}");
            assert!(distance_to_object(o, d.stand) >= 0.85, "{d:?}");
        }
        let gap = d.place.distance(d.stand);
        assert!((gap - (0.6 + extent(&debris) + SET_DOWN_GAP)).abs() < 0.02);
    }

    #[test]
    fn no_drop_off_when_everything_around_is_taken() {
        let debris = boxed(0.0, 0.0, 0.5, 0.3, 0.0);
        // A wall of crates all around.
        let mut objects = vec![debris.clone()];
        for i in -8..=8 {
            for j in -8..=8 {
                if i != 0 || j != 0 {
                    objects.push(boxed(f64::from(i), f64::from(j), 0.9, 0.9, 0.0));
                }
            }
        }
        assert_eq!(choose(&objects, &debris, Vec2::new(-3.0, 0.0), 0.6), None);
    }
}
