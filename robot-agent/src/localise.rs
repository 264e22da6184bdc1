//! Mapping and localisation from wheel odometry and the 360° range scanner (paper §3.1.2).
//!
//! The robot keeps a correction from its odometry frame to the map frame. Each scan is
//! matched against a likelihood field (distance to the nearest obstacle) built from what the
//! world model knows (buildings, object footprints) and from the robot's own occupancy grid:
//! Gauss–Newton over (x, y, yaw) from the odometry prediction, with far points ignored as
//! outliers (people, unmapped things). The match moves the correction; the scan is then
//! added to the occupancy grid (log-odds, 0.2 m) at the matched pose. Known landmarks keep
//! the estimate anchored to the map; the robot's own grid keeps it consistent where the world
//! model knows nothing.

use std::collections::HashMap;

use schemas::common::{Pose2, Vec2};
use schemas::sim::LaserScan;
use schemas::world::WorldObject;

use crate::arastar::Costmap;
use crate::field::DistanceField;
use crate::grid::{Grid, RESOLUTION};
use crate::lattice::angle_diff;

/// `a ⊕ b`: pose `b` given in frame `a`.
pub fn compose(a: Pose2, b: Pose2) -> Pose2 {
    let (s, c) = a.yaw.sin_cos();
    Pose2::new(
        a.x + c * b.x - s * b.y,
        a.y + s * b.x + c * b.y,
        crate::lattice::angle_diff(a.yaw + b.yaw, 0.0),
    )
}

/// The inverse of a pose as a transform.
pub fn invert(a: Pose2) -> Pose2 {
    let (s, c) = a.yaw.sin_cos();
    Pose2::new(-c * a.x - s * a.y, s * a.x - c * a.y, -a.yaw)
}

fn transform_point(a: Pose2, p: Vec2) -> Vec2 {
    let (s, c) = a.yaw.sin_cos();
    Vec2::new(a.x + c * p.x - s * p.y, a.y + s * p.x + c * p.y)
}

const LOG_ODDS_HIT: f32 = 0.9;
const LOG_ODDS_MISS: f32 = -0.4;
const LOG_ODDS_LIMIT: f32 = 5.0;
/// A cell counts as occupied above this log-odds (p ≈ 0.8).
pub const OCCUPIED: f32 = 1.4;
/// Free space is carved only this far along a beam, m.
const CARVE_RANGE: f64 = 10.0;

/// The robot's own occupancy grid, log-odds per 0.2 m cell, sparse.
#[derive(Debug, Clone, Default)]
pub struct OccupancyMap {
    cells: HashMap<(i32, i32), f32>,
}

impl OccupancyMap {
    fn cell(p: Vec2) -> (i32, i32) {
        (
            (p.x / RESOLUTION).floor() as i32,
            (p.y / RESOLUTION).floor() as i32,
        )
    }

    fn centre(c: (i32, i32)) -> Vec2 {
        Vec2::new(
            (f64::from(c.0) + 0.5) * RESOLUTION,
            (f64::from(c.1) + 0.5) * RESOLUTION,
        )
    }

    fn add(&mut self, c: (i32, i32), v: f32) {
        let e = self.cells.entry(c).or_insert(0.0);
        *e = (*e + v).clamp(-LOG_ODDS_LIMIT, LOG_ODDS_LIMIT);
    }

    /// Adds one scan taken at `pose` (map frame).
    pub fn integrate(&mut self, pose: Pose2, scan: &LaserScan) {
        let origin = pose.position();
        for (i, &r) in scan.ranges.iter().enumerate() {
            let angle =
                pose.yaw + f64::from(scan.angle_min) + i as f64 * f64::from(scan.angle_increment);
            let (hit, range) = if r.is_finite() && r < scan.max_range {
                (true, f64::from(r))
            } else {
                (false, f64::from(scan.max_range))
            };
            let carve = range.min(CARVE_RANGE);
            let steps = (carve / (RESOLUTION * 0.5)) as usize;
            let end = Vec2::new(
                origin.x + range * angle.cos(),
                origin.y + range * angle.sin(),
            );
            let end_cell = Self::cell(end);
            let mut last = None;
            for k in 0..steps {
                let d = k as f64 * RESOLUTION * 0.5;
                let c = Self::cell(Vec2::new(
                    origin.x + d * angle.cos(),
                    origin.y + d * angle.sin(),
                ));
                if Some(c) != last && (!hit || c != end_cell) {
                    self.add(c, LOG_ODDS_MISS);
                    last = Some(c);
                }
            }
            if hit {
                self.add(end_cell, LOG_ODDS_HIT);
            }
        }
    }

    /// Centres of the occupied cells within `radius` of `around`.
    pub fn occupied_near(&self, around: Vec2, radius: f64) -> Vec<Vec2> {
        self.cells
            .iter()
            .filter(|(_, v)| **v > OCCUPIED)
            .map(|(c, _)| Self::centre(*c))
            .filter(|p| p.distance(around) <= radius)
            .collect()
    }

    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
}

/// How one scan matched.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchReport {
    /// Points within the inlier distance of an obstacle, of the scan's returns.
    pub inliers: usize,
    pub returns: usize,
    /// Whether the match was good enough to move the estimate.
    pub accepted: bool,
    /// How far the match moved the pose from the odometry prediction.
    pub shift: f64,
    pub turn: f64,
}

/// Points farther than this from any obstacle are outliers, m.
const INLIER_DISTANCE: f64 = 0.6;
/// A match moving the estimate more than this is not believed: between two scans (0.2 s)
/// odometry drifts by centimetres, so a bigger jump is a wrong match (a corridor, a lookalike).
const MAX_SHIFT: f64 = 0.5;
const MAX_TURN: f64 = 0.15;

/// The robot's localisation: odometry correction and its own map.
#[derive(Debug, Clone, Default)]
pub struct Localiser {
    /// Map ← odometry.
    correction: Pose2,
    pub map: OccupancyMap,
    pub scans: u64,
    pub accepted: u64,
}

impl Localiser {
    pub fn new() -> Self {
        Self::default()
    }

    /// The map-frame pose for an odometry pose.
    pub fn estimate(&self, odom: Pose2) -> Pose2 {
        compose(self.correction, odom)
    }

    /// A point given in the odometry frame, in the map frame.
    pub fn to_map(&self, p: Vec2) -> Vec2 {
        transform_point(self.correction, p)
    }

    /// Matches `scan` against the known obstacles and the robot's own map, moves the
    /// correction if the match is good, and adds the scan to the map.
    pub fn on_scan(&mut self, scan: &LaserScan, known: &[WorldObject]) -> MatchReport {
        let job = self.prepare(scan);
        let outcome = job.run(scan, known);
        self.finish(scan, &outcome)
    }

    /// What matching `scan` needs from the localiser: cheap, so the lock is held briefly.
    pub fn prepare(&self, scan: &LaserScan) -> ScanJob {
        let predicted = self.estimate(scan.odom_pose);
        let reach = f64::from(scan.max_range) + 1.0;
        ScanJob {
            predicted,
            own: self.map.occupied_near(predicted.position(), reach),
            reach,
        }
    }

    /// Takes a match: moves the correction if it is good, and adds the scan to the map.
    pub fn finish(&mut self, scan: &LaserScan, outcome: &ScanOutcome) -> MatchReport {
        self.scans += 1;
        let pose = match outcome.matched {
            Some(matched) if outcome.report.accepted => {
                self.accepted += 1;
                // The new correction maps this scan's odometry pose to the matched pose.
                self.correction = compose(matched, invert(scan.odom_pose));
                matched
            }
            _ => outcome.predicted,
        };
        self.map.integrate(pose, scan);
        outcome.report.clone()
    }
}

/// A scan match to run without holding the localiser.
#[derive(Debug, Clone)]
pub struct ScanJob {
    predicted: Pose2,
    own: Vec<Vec2>,
    reach: f64,
}

/// A scan match's result.
#[derive(Debug, Clone)]
pub struct ScanOutcome {
    predicted: Pose2,
    matched: Option<Pose2>,
    pub report: MatchReport,
}

impl ScanJob {
    /// Matches the scan against the known obstacles and the robot's own occupied cells.
    pub fn run(&self, scan: &LaserScan, known: &[WorldObject]) -> ScanOutcome {
        let predicted = self.predicted;
        let points: Vec<Vec2> = scan
            .ranges
            .iter()
            .enumerate()
            .filter(|(_, r)| r.is_finite() && **r < scan.max_range && **r > 0.05)
            .map(|(i, &r)| {
                let a = f64::from(scan.angle_min) + i as f64 * f64::from(scan.angle_increment);
                Vec2::new(f64::from(r) * a.cos(), f64::from(r) * a.sin())
            })
            .collect();
        let mut report = MatchReport {
            inliers: 0,
            returns: points.len(),
            accepted: false,
            shift: 0.0,
            turn: 0.0,
        };
        let Some(field) = self.reference(known) else {
            return ScanOutcome {
                predicted,
                matched: None,
                report,
            };
        };
        let (matched, inliers) = match_scan(&field, &points, predicted);
        report.inliers = inliers;
        report.shift = matched.position().distance(predicted.position());
        report.turn = angle_diff(matched.yaw, predicted.yaw).abs();
        report.accepted = inliers >= 30
            && inliers * 2 >= points.len()
            && report.shift <= MAX_SHIFT
            && report.turn <= MAX_TURN;
        ScanOutcome {
            predicted,
            matched: Some(matched),
            report,
        }
    }

    /// The likelihood field around the prediction: known obstacles and the robot's occupied
    /// cells.
    fn reference(&self, known: &[WorldObject]) -> Option<DistanceField> {
        let (at, reach) = (self.predicted.position(), self.reach);
        let near: Vec<WorldObject> = known
            .iter()
            .filter(|o| o.is_obstacle() && crate::grid::distance_to_object(o, at) <= reach)
            .cloned()
            .collect();
        if near.is_empty() && self.own.is_empty() {
            return None;
        }
        let corners = [
            Vec2::new(at.x - reach, at.y - reach),
            Vec2::new(at.x + reach, at.y + reach),
        ];
        let grid = Grid::build(&near, None, RESOLUTION * 0.5, &corners);
        let mut costmap = Costmap::from_grid(&grid);
        for p in &self.own {
            let c = costmap.cell(*p);
            if c.0 >= 0 && c.1 >= 0 && c.0 < costmap.width && c.1 < costmap.height {
                costmap.cost[(c.1 * costmap.width + c.0) as usize] = f32::INFINITY;
            }
        }
        Some(DistanceField::new(&costmap))
    }
}

/// Gauss–Newton on the scan's distances to the field, from `start`; returns the pose and its
/// inlier count.
fn match_scan(field: &DistanceField, points: &[Vec2], start: Pose2) -> (Pose2, usize) {
    let mut pose = start;
    let mut inliers = 0;
    for _ in 0..15 {
        let (s, c) = pose.yaw.sin_cos();
        // Normal equations of the 3-parameter problem.
        let mut h = [[0.0f64; 3]; 3];
        let mut b = [0.0f64; 3];
        inliers = 0;
        for p in points {
            let q = Vec2::new(pose.x + c * p.x - s * p.y, pose.y + s * p.x + c * p.y);
            let (d, gx, gy) = field.smooth(q);
            if d > INLIER_DISTANCE {
                continue;
            }
            inliers += 1;
            let j = [gx, gy, gx * (-s * p.x - c * p.y) + gy * (c * p.x - s * p.y)];
            for r in 0..3 {
                b[r] += j[r] * d;
                for k in 0..3 {
                    h[r][k] += j[r] * j[k];
                }
            }
        }
        if inliers < 10 {
            break;
        }
        // Damping keeps the step sane where the field is flat in some direction.
        for (r, row) in h.iter_mut().enumerate() {
            row[r] += 1e-3 + 0.1 * row[r];
        }
        let Some(delta) = solve3(h, b) else { break };
        pose = Pose2::new(pose.x - delta[0], pose.y - delta[1], pose.yaw - delta[2]);
        if delta[0].hypot(delta[1]) < 1e-4 && delta[2].abs() < 1e-5 {
            break;
        }
    }
    (pose, inliers)
}

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let m = nalgebra::Matrix3::from_row_slice(&[
        a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2], a[2][0], a[2][1], a[2][2],
    ]);
    let x = m.lu().solve(&nalgebra::Vector3::new(b[0], b[1], b[2]))?;
    Some([x[0], x[1], x[2]])
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::common::Vec2;
    use schemas::world::{Category, Geometry, Source};
    use uuid::Uuid;

    fn wall(x: f64, y: f64, length: f64, width: f64) -> WorldObject {
        WorldObject {
            id: Uuid::new_v4(),
            category: Category::Object,
            object_type: "barrier".into(),
            subtype: None,
            label: None,
            pose: Pose2::new(x, y, 0.0),
            velocity: Vec2::default(),
            geometry: Geometry::Box { length, width },
            color: None,
            properties: Default::default(),
            source: Source::Map,
            observations: 1,
            updated_unix_ms: 0,
            revision: 1,
            provenance: vec![],
        }
    }

    /// A scan from `truth` against axis-aligned boxes, by marching each beam.
    fn scan(truth: Pose2, odom: Pose2, boxes: &[WorldObject]) -> LaserScan {
        let ranges = (0..360)
            .map(|i| {
                let a =
                    truth.yaw - std::f64::consts::PI + f64::from(i) * std::f64::consts::TAU / 360.0;
                let mut d = 0.0;
                while d < 20.0 {
                    let p = Vec2::new(truth.x + d * a.cos(), truth.y + d * a.sin());
                    if boxes
                        .iter()
                        .any(|b| crate::grid::distance_to_object(b, p) <= 0.0)
                    {
                        return d as f32;
                    }
                    d += 0.01;
                }
                f32::INFINITY
            })
            .collect();
        LaserScan {
            robot: "r".into(),
            sim_time_ms: 0,
            odom_pose: odom,
            angle_min: -std::f32::consts::PI,
            angle_increment: std::f32::consts::TAU / 360.0,
            max_range: 20.0,
            ranges,
        }
    }

    #[test]
    fn compose_and_invert_are_inverse() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let b = Pose2::new(0.3, 0.4, -0.2);
        let back = compose(invert(a), compose(a, b));
        assert!((back.x - b.x).abs() < 1e-9 && (back.y - b.y).abs() < 1e-9);
        assert!((back.yaw - b.yaw).abs() < 1e-9);
    }

    #[test]
    fn a_scan_corrects_drifted_odometry_against_known_walls() {
        let walls = vec![
            wall(6.0, 0.0, 0.4, 8.0),
            wall(0.0, 5.0, 10.0, 0.4),
            wall(-3.0, -3.0, 1.0, 1.0),
        ];
        let truth = Pose2::new(1.0, 0.5, 0.2);
        // Odometry believes the robot is 0.4 m and 5° off.
        let odom = Pose2::new(1.3, 0.25, 0.29);
        let mut loc = Localiser::new();
        let report = loc.on_scan(&scan(truth, odom, &walls), &walls);
        assert!(report.accepted, "{report:?}");
        let est = loc.estimate(odom);
        assert!(est.position().distance(truth.position()) < 0.08, "{est:?}");
        assert!(angle_diff(est.yaw, truth.yaw).abs() < 0.02, "{est:?}");
        assert!(!loc.map.is_empty());
    }

    #[test]
    fn without_any_reference_the_first_scan_only_maps() {
        let walls = vec![wall(6.0, 0.0, 0.4, 8.0)];
        let truth = Pose2::new(0.0, 0.0, 0.0);
        let mut loc = Localiser::new();
        let report = loc.on_scan(&scan(truth, truth, &walls), &[]);
        assert!(!report.accepted);
        assert_eq!(loc.estimate(truth), truth);
        // The wall is now in the robot's own map, and the next scan matches against it.
        assert!(!loc.map.occupied_near(Vec2::new(5.8, 0.0), 1.0).is_empty());
        let drifted = Pose2::new(0.2, 0.1, 0.03);
        let report = loc.on_scan(&scan(truth, drifted, &walls), &[]);
        assert!(report.accepted, "{report:?}");
        let est = loc.estimate(drifted);
        // A single wall fixes x and yaw, not y along it.
        assert!((est.x - truth.x).abs() < 0.1, "{est:?}");
        assert!(angle_diff(est.yaw, truth.yaw).abs() < 0.03, "{est:?}");
    }
}
