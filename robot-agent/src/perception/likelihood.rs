//! The scan matcher's likelihood field: for each 0.1 m cell near the robot, the exact
//! signed distance to the nearest obstacle surface (a box's sides, a building's outline;
//! an occupied cell of the robot's own map counts as the point at its centre): positive
//! outside, negative inside, capped a little beyond the inlier distance.
//!
//! A signed distance is linear across a wall, so interpolating it between cell centres
//! keeps the zero on the surface itself: a match has nowhere to slide within a wall's
//! thickness or a cell's width, and a scan of a static scene puts the robot in the same
//! place every time. Inside a thin wall the far side is as near as the near one, so the
//! field refines a match that is already close (see [`crate::perception::localise`]).

use schemas::common::{Pose2, Vec2, box_signed_distance};
use schemas::world::{Geometry, WorldObject};

use crate::navigation::field::{CellGrid, bilinear};
use crate::navigation::grid::{closest_on_segment, inside};

/// Cell size, m.
pub const RESOLUTION: f64 = 0.1;

/// Signed distance to the nearest surface per cell, m, within ±`cap`.
#[derive(Debug, Clone)]
pub struct LikelihoodField {
    origin: Vec2,
    width: i32,
    height: i32,
    cap: f32,
    distance: Vec<f32>,
}

/// A surface the field measures distance to.
enum Surface<'a> {
    /// Centre, yaw, half extents.
    Box(Pose2, Vec2),
    Outline(&'a [Vec2]),
    /// An occupied cell of the robot's own map: its hits lie about its centre.
    Point(Vec2),
}

impl Surface<'_> {
    /// Signed distance: negative inside.
    fn distance(&self, p: Vec2) -> f64 {
        match self {
            Surface::Box(pose, half) => box_signed_distance(*pose, *half, p),
            Surface::Outline(poly) => {
                let d = (0..poly.len())
                    .map(|i| p.distance(closest_on_segment(p, poly[i], poly[(i + 1) % poly.len()])))
                    .fold(f64::INFINITY, f64::min);
                if inside(poly, p) { -d } else { d }
            }
            Surface::Point(c) => p.distance(*c),
        }
    }

    /// The corners of the area the surface affects within `margin`.
    fn bounds(&self, margin: f64) -> (Vec2, Vec2) {
        let (lo, hi) = match self {
            Surface::Box(pose, half) => {
                let r = half.x.hypot(half.y);
                (
                    Vec2::new(pose.x - r, pose.y - r),
                    Vec2::new(pose.x + r, pose.y + r),
                )
            }
            Surface::Point(c) => (*c, *c),
            Surface::Outline(poly) => poly.iter().fold(
                (
                    Vec2::new(f64::INFINITY, f64::INFINITY),
                    Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
                ),
                |(lo, hi), p| {
                    (
                        Vec2::new(lo.x.min(p.x), lo.y.min(p.y)),
                        Vec2::new(hi.x.max(p.x), hi.y.max(p.y)),
                    )
                },
            ),
        };
        (
            Vec2::new(lo.x - margin, lo.y - margin),
            Vec2::new(hi.x + margin, hi.y + margin),
        )
    }
}

impl LikelihoodField {
    /// The field over the square of half-side `reach` around `at`, from the obstacles
    /// among `known` and the centres of the robot's occupied `cells`.
    pub fn build(at: Vec2, reach: f64, known: &[&WorldObject], cells: &[Vec2], cap: f64) -> Self {
        let origin = Vec2::new(at.x - reach, at.y - reach);
        let side = ((2.0 * reach) / RESOLUTION).ceil() as i32;
        let mut field = Self {
            origin,
            width: side,
            height: side,
            cap: cap as f32,
            distance: vec![cap as f32; (side * side) as usize],
        };
        let surfaces = known
            .iter()
            .filter_map(|o| match &o.geometry {
                Geometry::Box { length, width } => {
                    Some(Surface::Box(o.pose, Vec2::new(length / 2.0, width / 2.0)))
                }
                Geometry::Polygon(poly) if poly.len() >= 3 => Some(Surface::Outline(poly)),
                _ => None,
            })
            .chain(cells.iter().map(|c| Surface::Point(*c)));
        for s in surfaces {
            field.draw(&s, cap);
        }
        field
    }

    fn draw(&mut self, surface: &Surface<'_>, cap: f64) {
        let (lo, hi) = surface.bounds(cap);
        let x0 = (((lo.x - self.origin.x) / RESOLUTION).floor() as i32).max(0);
        let y0 = (((lo.y - self.origin.y) / RESOLUTION).floor() as i32).max(0);
        let x1 = (((hi.x - self.origin.x) / RESOLUTION).ceil() as i32).min(self.width - 1);
        let y1 = (((hi.y - self.origin.y) / RESOLUTION).ceil() as i32).min(self.height - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = Vec2::new(
                    self.origin.x + (f64::from(x) + 0.5) * RESOLUTION,
                    self.origin.y + (f64::from(y) + 0.5) * RESOLUTION,
                );
                let i = (y * self.width + x) as usize;
                // The union of the obstacles: the least signed distance.
                let d = (surface.distance(p) as f32).max(-self.cap);
                if d < self.distance[i] {
                    self.distance[i] = d;
                }
            }
        }
    }

    /// Signed distance and its gradient at `p`, bilinear between cell centres; the cap
    /// outside the field.
    pub fn smooth(&self, p: Vec2) -> (f64, f64, f64) {
        let grid = CellGrid {
            origin: self.origin,
            width: self.width,
            height: self.height,
            resolution: RESOLUTION,
        };
        bilinear(&grid, &self.distance, p).unwrap_or((f64::from(self.cap), 0.0, 0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::world::{Category, Source};
    use uuid::Uuid;

    #[test]
    fn the_field_is_the_distance_to_the_nearest_surface_inside_and_out() {
        let mut wall = WorldObject::new(
            Uuid::new_v4(),
            Category::Object,
            "barrier",
            Pose2::new(0.0, 0.0, 0.0),
            Source::Map,
        );
        wall.geometry = Geometry::Box {
            length: 2.0,
            width: 0.4,
        };
        let f = LikelihoodField::build(Vec2::default(), 3.0, &[&wall], &[], 1.0);
        // 0.3 m outside the long side, on the side, and beyond the cap.
        assert!((f.smooth(Vec2::new(0.0, 0.5)).0 - 0.3).abs() < 0.02);
        for y in [0.2, 0.213, 0.241] {
            let d = f.smooth(Vec2::new(0.03, y)).0;
            assert!((d - (y - 0.2)).abs() < 1e-3, "{y}: {d}");
        }
        assert!(
            (f.smooth(Vec2::new(0.0, 0.1)).0 + 0.1).abs() < 0.02,
            "inside, negative"
        );
        assert!((f.smooth(Vec2::new(0.0, 2.5)).0 - 1.0).abs() < 1e-6);
        // The gradient points away from the wall.
        let (_, gx, gy) = f.smooth(Vec2::new(0.05, 0.6));
        assert!(gy > 0.9 && gx.abs() < 0.1, "{gx} {gy}");
    }
}
