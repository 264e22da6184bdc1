//! Obstacles a scenario places: object footprints (which move when an arm carries them) and
//! buildings, as parry2d shapes. The loader checks that no robot starts inside one; the
//! simulator collides robots and carried objects with them and casts its lidar against them.

use parry2d::math::{Pose, Vector};
use parry2d::query::RayCast;
use parry2d::shape::{Ball, Cuboid, Polyline};
use schemas::common::{Pose2, Vec2};

use crate::Scenario;

/// Obstacles: object footprints (which move when an arm carries them) and buildings.
#[derive(Debug, Clone, Default)]
pub struct Obstacles {
    boxes: Vec<BoxObstacle>,
    buildings: Vec<(String, Vec<Vector>, Polyline)>,
}

/// One object's footprint. A lifted object is off the ground: nothing bumps into it or
/// scans it until it is set down.
#[derive(Debug, Clone)]
struct BoxObstacle {
    name: String,
    object: String,
    pose: Pose,
    cuboid: Cuboid,
    lifted: bool,
}

fn parry_pose(p: Pose2) -> Pose {
    Pose::new(Vector::new(p.x as f32, p.y as f32), p.yaw as f32)
}

fn vector(p: Vec2) -> Vector {
    Vector::new(p.x as f32, p.y as f32)
}

impl Obstacles {
    pub fn from_scenario(s: &Scenario) -> Obstacles {
        let mut obs = Obstacles::default();
        for o in &s.objects {
            if let Some(size) = &o.size {
                let size = size.get_ref();
                let half = Vector::new((size.x / 2.0) as f32, (size.y / 2.0) as f32);
                obs.boxes.push(BoxObstacle {
                    name: format!("{} {:?}", o.object_type, o.id.get_ref()),
                    object: o.id.get_ref().clone(),
                    pose: parry_pose(o.pose.into()),
                    cuboid: Cuboid::new(half),
                    lifted: false,
                });
            }
        }
        for r in s.regions.iter().filter(|r| r.region_type == "building") {
            let pts: Vec<Vector> = r
                .polygon
                .get_ref()
                .iter()
                .map(|p| Vector::new(p[0] as f32, p[1] as f32))
                .collect();
            let mut closed = pts.clone();
            closed.push(pts[0]);
            obs.buildings.push((
                format!("building {:?}", r.id.get_ref()),
                pts,
                Polyline::new(closed, None),
            ));
        }
        obs
    }

    /// The obstacle a disk of `radius` at `p` overlaps, if any.
    pub fn colliding(&self, p: Vec2, radius: f64) -> Option<&str> {
        self.colliding_except(p, radius, None)
    }

    /// As [`Obstacles::colliding`], not counting object `except` (the one being grasped).
    pub fn colliding_except(&self, p: Vec2, radius: f64, except: Option<&str>) -> Option<&str> {
        let ball = Ball::new(radius as f32);
        let at = Pose::from_translation(vector(p));
        self.touching(&at, &ball, except)
            .or_else(|| self.in_building(p))
    }

    /// The obstacle a `size` box at `pose` overlaps, not counting object `except`.
    pub fn box_colliding(&self, pose: Pose2, size: Vec2, except: Option<&str>) -> Option<&str> {
        let cuboid = Cuboid::new(Vector::new((size.x / 2.0) as f32, (size.y / 2.0) as f32));
        self.touching(&parry_pose(pose), &cuboid, except)
            .or_else(|| self.in_building(pose.position()))
    }

    fn touching(
        &self,
        at: &Pose,
        shape: &dyn parry2d::shape::Shape,
        except: Option<&str>,
    ) -> Option<&str> {
        for b in self.boxes.iter().filter(|b| !b.lifted) {
            if Some(b.object.as_str()) == except {
                continue;
            }
            if parry2d::query::intersection_test(at, shape, &b.pose, &b.cuboid)
                .is_ok_and(|i| i.intersecting)
            {
                return Some(&b.name);
            }
        }
        for (name, _, polyline) in &self.buildings {
            if parry2d::query::intersection_test(at, shape, &Pose::identity(), polyline)
                .is_ok_and(|i| i.intersecting)
            {
                return Some(name);
            }
        }
        None
    }

    fn in_building(&self, p: Vec2) -> Option<&str> {
        self.buildings
            .iter()
            .find(|(_, outline, _)| parry2d::utils::point_in_poly2d(vector(p), outline))
            .map(|(name, _, _)| name.as_str())
    }

    /// Moves object `id`'s footprint: lifted off the ground, or set down at `pose`.
    pub fn set_object(&mut self, id: &str, pose: Pose2, lifted: bool) {
        for b in self.boxes.iter_mut().filter(|b| b.object == id) {
            b.pose = parry_pose(pose);
            b.lifted = lifted;
        }
    }
}

impl Obstacles {
    /// Distance along the ray from `origin` at `angle` to the first obstacle surface, within
    /// `max` metres.
    pub fn cast_ray(&self, origin: Vec2, angle: f64, max: f64) -> Option<f64> {
        let ray = parry2d::query::Ray::new(
            vector(origin),
            Vector::new(angle.cos() as f32, angle.sin() as f32),
        );
        let mut best: Option<f32> = None;
        let reach = max as f32;
        for b in self.boxes.iter().filter(|b| !b.lifted) {
            // Boxes beyond the range cannot be hit; skip the exact test.
            let centre = b.pose.translation;
            let extent = b.cuboid.half_extents.length();
            if (centre - vector(origin)).length() - extent > reach {
                continue;
            }
            if let Some(t) = b
                .cuboid
                .cast_ray(&b.pose, &ray, best.unwrap_or(reach), true)
            {
                best = Some(t);
            }
        }
        for (_, _, polyline) in &self.buildings {
            if let Some(t) =
                polyline.cast_ray(&Pose::identity(), &ray, best.unwrap_or(reach), false)
            {
                best = Some(t);
            }
        }
        best.map(f64::from)
    }
}
