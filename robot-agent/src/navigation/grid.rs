//! The occupancy grid navigation plans on, rasterised from the world model's obstacles and
//! inflated by the robot's footprint.

use schemas::common::{Pose2, Vec2, box_distance};
use schemas::world::{Geometry, WorldObject};
use uuid::Uuid;

/// Cell size, metres (paper §3.3.3 plans on 0.2 m occupancy grids).
pub const RESOLUTION: f64 = 0.2;

/// Clearance kept from obstacles when planning, beyond the robot's radius, m. Perceived
/// footprints carry no heading, so a rotated box reaches a little beyond its grid cells.
pub const PLANNING_MARGIN: f64 = 0.2;

/// A grid cell index.
pub type Cell = (i32, i32);

#[derive(Debug, Clone)]
pub struct Grid {
    origin: Vec2,
    width: i32,
    height: i32,
    blocked: Vec<bool>,
}

/// An obstacle as the planner sees it.
#[derive(Debug, Clone, PartialEq)]
enum Shape {
    /// Oriented box: centre and yaw, half extents.
    Box {
        pose: Pose2,
        half: Vec2,
    },
    Polygon(Vec<Vec2>),
}

impl Shape {
    /// Distance from `p` to the shape (0 inside).
    fn distance(&self, p: Vec2) -> f64 {
        match self {
            Shape::Box { pose, half } => box_distance(*pose, *half, p),
            Shape::Polygon(poly) => {
                if inside(poly, p) {
                    return 0.0;
                }
                (0..poly.len())
                    .map(|i| segment_distance(p, poly[i], poly[(i + 1) % poly.len()]))
                    .fold(f64::INFINITY, f64::min)
            }
        }
    }

    fn bounds(&self) -> (Vec2, Vec2) {
        match self {
            Shape::Box { pose, half } => {
                let r = half.x.hypot(half.y);
                (
                    Vec2::new(pose.x - r, pose.y - r),
                    Vec2::new(pose.x + r, pose.y + r),
                )
            }
            Shape::Polygon(poly) => bounds_of(poly.iter().copied()),
        }
    }
}

/// Whether `p` is inside the simple polygon `poly` (even–odd rule).
pub fn inside(poly: &[Vec2], p: Vec2) -> bool {
    let mut inside = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// The point of segment `a`–`b` nearest to `p`.
pub fn closest_on_segment(p: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let (abx, aby) = (b.x - a.x, b.y - a.y);
    let len2 = abx * abx + aby * aby;
    let t = if len2 == 0.0 {
        0.0
    } else {
        (((p.x - a.x) * abx + (p.y - a.y) * aby) / len2).clamp(0.0, 1.0)
    };
    Vec2::new(a.x + t * abx, a.y + t * aby)
}

fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    p.distance(closest_on_segment(p, a, b))
}

fn bounds_of(points: impl Iterator<Item = Vec2>) -> (Vec2, Vec2) {
    points.fold(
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
    )
}

fn shape_of(o: &WorldObject) -> Option<Shape> {
    if !o.is_obstacle() {
        return None;
    }
    match &o.geometry {
        Geometry::Box { length, width } => Some(Shape::Box {
            pose: o.pose,
            half: Vec2::new(length / 2.0, width / 2.0),
        }),
        Geometry::Polygon(p) if p.len() >= 3 => Some(Shape::Polygon(p.clone())),
        _ => None,
    }
}

/// Distance from `p` to the surface of `o` (its centre for objects without a footprint).
pub fn distance_to_object(o: &WorldObject, p: Vec2) -> f64 {
    match &o.geometry {
        Geometry::Box { length, width } => {
            box_distance(o.pose, Vec2::new(length / 2.0, width / 2.0), p)
        }
        Geometry::Polygon(poly) if poly.len() >= 3 => Shape::Polygon(poly.clone()).distance(p),
        _ => o.pose.position().distance(p),
    }
}

/// The corners of a box around `o`'s footprint (its centre for objects without one).
fn object_bounds(o: &WorldObject) -> (Vec2, Vec2) {
    match &o.geometry {
        Geometry::Box { length, width } => {
            let r = length.hypot(*width) / 2.0;
            let c = o.pose.position();
            (Vec2::new(c.x - r, c.y - r), Vec2::new(c.x + r, c.y + r))
        }
        Geometry::Polygon(poly) if poly.len() >= 3 => bounds_of(poly.iter().copied()),
        _ => (o.pose.position(), o.pose.position()),
    }
}

/// Where to drive to reach `o` from `p`: its centre, or the nearest point of a region's
/// outline (the inside of a building is not a place to drive to).
pub fn approach_point(o: &WorldObject, p: Vec2) -> Vec2 {
    match &o.geometry {
        Geometry::Polygon(poly) if poly.len() >= 3 => (0..poly.len())
            .map(|i| closest_on_segment(p, poly[i], poly[(i + 1) % poly.len()]))
            .min_by(|a, b| p.distance(*a).total_cmp(&p.distance(*b)))
            .unwrap_or_else(|| o.pose.position()),
        _ => o.pose.position(),
    }
}

impl Grid {
    /// Rasterises every obstacle except `ignore` (the goal itself), inflated by `inflation`
    /// metres, over an area covering `must_cover` plus a margin.
    pub fn build(
        objects: &[WorldObject],
        ignore: Option<Uuid>,
        inflation: f64,
        must_cover: &[Vec2],
    ) -> Grid {
        let shapes: Vec<Shape> = objects
            .iter()
            .filter(|o| Some(o.id) != ignore)
            .filter_map(shape_of)
            .collect();
        let margin = 6.0;
        let (lo, hi) = bounds_of(
            must_cover
                .iter()
                .copied()
                .chain(shapes.iter().flat_map(|s| {
                    let (a, b) = s.bounds();
                    [a, b]
                })),
        );
        let origin = Vec2::new(lo.x - margin, lo.y - margin);
        // Large worlds are capped so one bad coordinate cannot exhaust memory.
        let width = (((hi.x - lo.x + 2.0 * margin) / RESOLUTION).ceil() as i32).clamp(1, 2500);
        let height = (((hi.y - lo.y + 2.0 * margin) / RESOLUTION).ceil() as i32).clamp(1, 2500);
        let mut grid = Grid {
            origin,
            width,
            height,
            blocked: vec![false; (width * height) as usize],
        };
        for s in &shapes {
            let (a, b) = s.bounds();
            let (c0, c1) = (
                grid.cell(Vec2::new(a.x - inflation, a.y - inflation)),
                grid.cell(Vec2::new(b.x + inflation, b.y + inflation)),
            );
            for cy in c0.1.max(0)..=c1.1.min(height - 1) {
                for cx in c0.0.max(0)..=c1.0.min(width - 1) {
                    if s.distance(grid.centre((cx, cy))) <= inflation {
                        grid.blocked[(cy * width + cx) as usize] = true;
                    }
                }
            }
        }
        grid
    }

    /// Blocks the cells within `inflation` of any of `points` (obstacles the robot's own
    /// scans found), except within `keep_clear` of `clear_around` (the goal's own body).
    pub fn block_points(
        &mut self,
        points: &[Vec2],
        inflation: f64,
        clear_around: Option<(Vec2, f64)>,
    ) {
        let reach = (inflation / RESOLUTION).ceil() as i32;
        for p in points {
            if clear_around.is_some_and(|(c, r)| p.distance(c) <= r) {
                continue;
            }
            let c = self.cell(*p);
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    let n = (c.0 + dx, c.1 + dy);
                    if self.in_bounds(n) && self.centre(n).distance(*p) <= inflation {
                        self.blocked[(n.1 * self.width + n.0) as usize] = true;
                    }
                }
            }
        }
    }

    /// Blocks every cell whose centre is within `within` of `object`'s surface, or of `at`
    /// when there is no object (what the robot keeps away from).
    pub fn block_around(&mut self, object: Option<&WorldObject>, at: Vec2, within: f64) {
        let (lo, hi) = object.map_or((at, at), object_bounds);
        let c0 = self.cell(Vec2::new(lo.x - within, lo.y - within));
        let c1 = self.cell(Vec2::new(hi.x + within, hi.y + within));
        for cy in c0.1.max(0)..=c1.1.min(self.height - 1) {
            for cx in c0.0.max(0)..=c1.0.min(self.width - 1) {
                let p = self.centre((cx, cy));
                let gap = object.map_or_else(|| at.distance(p), |o| distance_to_object(o, p));
                if gap <= within {
                    self.blocked[(cy * self.width + cx) as usize] = true;
                }
            }
        }
    }

    /// Width and height in cells.
    pub fn size(&self) -> (i32, i32) {
        (self.width, self.height)
    }

    /// The corner of cell (0, 0).
    pub fn origin(&self) -> Vec2 {
        self.origin
    }

    pub fn resolution(&self) -> f64 {
        RESOLUTION
    }

    pub fn cell(&self, p: Vec2) -> Cell {
        (
            ((p.x - self.origin.x) / RESOLUTION).floor() as i32,
            ((p.y - self.origin.y) / RESOLUTION).floor() as i32,
        )
    }

    pub fn centre(&self, c: Cell) -> Vec2 {
        Vec2::new(
            self.origin.x + (c.0 as f64 + 0.5) * RESOLUTION,
            self.origin.y + (c.1 as f64 + 0.5) * RESOLUTION,
        )
    }

    pub fn in_bounds(&self, c: Cell) -> bool {
        c.0 >= 0 && c.1 >= 0 && c.0 < self.width && c.1 < self.height
    }

    pub fn is_free(&self, c: Cell) -> bool {
        self.in_bounds(c) && !self.blocked[(c.1 * self.width + c.0) as usize]
    }

    /// The free cell nearest to `c` within `max_cells`, searching outward ring by ring.
    pub fn nearest_free(&self, c: Cell, max_cells: i32) -> Option<Cell> {
        (0..=max_cells).find_map(|r| {
            let ring = (-r..=r).flat_map(move |dx| (-r..=r).map(move |dy| (dx, dy)));
            ring.filter(|(dx, dy)| dx.abs() == r || dy.abs() == r)
                .map(|(dx, dy)| (c.0 + dx, c.1 + dy))
                .filter(|&n| self.is_free(n))
                .min_by_key(|n| (n.0 - c.0).pow(2) + (n.1 - c.1).pow(2))
        })
    }

    /// Whether the straight segment from `a` to `b` crosses only free cells.
    pub fn line_free(&self, a: Vec2, b: Vec2) -> bool {
        let steps = (a.distance(b) / (RESOLUTION / 2.0)).ceil().max(1.0) as i32;
        (0..=steps).all(|i| {
            let t = i as f64 / steps as f64;
            self.is_free(self.cell(Vec2::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y))))
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use schemas::world::{Category, Source};

    pub(crate) fn barrel(x: f64, y: f64) -> WorldObject {
        let mut o = WorldObject::new(
            Uuid::new_v4(),
            Category::Object,
            "barrel",
            Pose2::new(x, y, 0.0),
            Source::Map,
        );
        o.geometry = Geometry::Box {
            length: 0.6,
            width: 0.6,
        };
        o
    }

    #[test]
    fn obstacles_are_inflated_and_the_goal_ignored() {
        let b = barrel(3.0, 0.0);
        let g = Grid::build(std::slice::from_ref(&b), None, 0.5, &[Vec2::new(0.0, 0.0)]);
        assert!(!g.is_free(g.cell(Vec2::new(3.0, 0.0))));
        assert!(
            !g.is_free(g.cell(Vec2::new(3.7, 0.0))),
            "0.3 half width + 0.5 inflation"
        );
        assert!(g.is_free(g.cell(Vec2::new(3.9, 0.0))));
        let g = Grid::build(
            std::slice::from_ref(&b),
            Some(b.id),
            0.5,
            &[Vec2::new(0.0, 0.0)],
        );
        assert!(g.is_free(g.cell(Vec2::new(3.0, 0.0))));
        assert!((distance_to_object(&b, Vec2::new(4.0, 0.0)) - 0.7).abs() < 1e-9);
    }
}
