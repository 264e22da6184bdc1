//! Mapping and localisation from wheel odometry and the 360° range scanner (paper §3.1.2).
//!
//! The robot keeps a correction from its odometry frame to the map frame. Each scan is
//! matched against a likelihood field (distance to the nearest obstacle surface) built from
//! what the world model knows (buildings, object footprints) and from the robot's own
//! occupancy grid: Gauss–Newton over (x, y, yaw) from the odometry prediction, with far
//! points ignored as outliers (people, unmapped things). The match is a measurement with
//! the covariance its normal equations give, fused with the odometry prediction as in an
//! extended Kalman filter: a corridor's walls fix the robot across the corridor and leave
//! the along-corridor estimate to odometry, and a robot standing still averages its scans
//! instead of jumping with each. The scan is then added to the occupancy grid (log-odds,
//! 0.2 m) at the fused pose. Known landmarks keep the estimate anchored to the map; the
//! robot's own grid keeps it consistent where the world model knows nothing.

use std::collections::HashMap;

use schemas::common::{Pose2, Vec2, angle_diff};
use schemas::sim::LaserScan;
use schemas::world::WorldObject;

use nalgebra::{Matrix3, Vector3};

use crate::navigation::arastar::Costmap;
use crate::navigation::field::DistanceField;
use crate::navigation::grid::{Grid, RESOLUTION};
use crate::perception::likelihood::LikelihoodField;

/// The inverse of a pose as a transform: `a.compose(invert(a))` is the identity. Its yaw is
/// left unwrapped; [`Pose2::compose`] wraps the sum.
pub fn invert(a: Pose2) -> Pose2 {
    let (s, c) = a.yaw.sin_cos();
    Pose2::new(-c * a.x - s * a.y, s * a.x - c * a.y, -a.yaw)
}

const LOG_ODDS_HIT: f32 = 0.9;
const LOG_ODDS_MISS: f32 = -0.4;
const LOG_ODDS_LIMIT: f32 = 5.0;
/// A cell counts as occupied above this log-odds (p ≈ 0.8).
pub const OCCUPIED: f32 = 1.4;
/// Free space is carved only this far along a beam, m.
const CARVE_RANGE: f64 = 10.0;

/// The robot's own occupancy grid, log-odds per 0.2 m cell, sparse. Each cell also keeps
/// where in it the hits fell (a running mean), so a wall is placed to the centimetre, not
/// to the cell.
#[derive(Debug, Clone, Default)]
pub struct OccupancyMap {
    cells: HashMap<(i32, i32), MapCell>,
}

#[derive(Debug, Clone, Copy, Default)]
struct MapCell {
    log_odds: f32,
    /// Mean hit position, and how many hits it averages (capped, so it can follow).
    hit: Vec2,
    hits: u32,
}

/// The hit mean follows the last this many hits.
const HIT_MEMORY: u32 = 20;

impl OccupancyMap {
    fn cell(p: Vec2) -> (i32, i32) {
        (
            (p.x / RESOLUTION).floor() as i32,
            (p.y / RESOLUTION).floor() as i32,
        )
    }

    fn add(&mut self, c: (i32, i32), v: f32) {
        let e = self.cells.entry(c).or_default();
        e.log_odds = (e.log_odds + v).clamp(-LOG_ODDS_LIMIT, LOG_ODDS_LIMIT);
    }

    fn add_hit(&mut self, c: (i32, i32), at: Vec2) {
        self.add(c, LOG_ODDS_HIT);
        let e = self.cells.entry(c).or_default();
        e.hits = (e.hits + 1).min(HIT_MEMORY);
        let w = 1.0 / f64::from(e.hits);
        e.hit = Vec2::new(
            e.hit.x + w * (at.x - e.hit.x),
            e.hit.y + w * (at.y - e.hit.y),
        );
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
                self.add_hit(end_cell, end);
            }
        }
    }

    /// Where the hits of the occupied cells within `radius` of `around` lie.
    pub fn occupied_near(&self, around: Vec2, radius: f64) -> Vec<Vec2> {
        self.cells
            .values()
            .filter(|v| v.log_odds > OCCUPIED && v.hits > 0)
            .map(|v| v.hit)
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
/// The spread of one return about the modelled surface, m: sensor noise and the model's
/// own error (perceived footprints carry no heading, sizes are averages).
const POINT_SIGMA: f64 = 0.1;
/// Odometry's uncertainty per scan: a floor, and growth per metre driven and radian turned.
const ODOM_FLOOR: f64 = 0.004;
const ODOM_PER_METRE: f64 = 0.05;
const YAW_FLOOR: f64 = 0.002;
const YAW_PER_RADIAN: f64 = 0.05;
const YAW_PER_METRE: f64 = 0.02;
/// The start pose is known to about this, m and rad.
const START_SIGMA: (f64, f64) = (0.3, 0.1);
/// Innovations beyond this squared Mahalanobis distance are wrong matches.
const GATE: f64 = 25.0;
/// A match moving the estimate more than this is not believed: between two scans (0.2 s)
/// odometry drifts by centimetres, so a bigger jump is a wrong match (a corridor, a lookalike).
const MAX_SHIFT: f64 = 0.5;
const MAX_TURN: f64 = 0.15;

/// The robot's localisation: odometry correction, its uncertainty, and its own map.
#[derive(Debug, Clone)]
pub struct Localiser {
    /// Map ← odometry.
    correction: Pose2,
    /// Covariance of the map-frame pose (x, y, yaw).
    covariance: Matrix3<f64>,
    /// The odometry pose of the last scan, for the motion since.
    last_odom: Option<Pose2>,
    pub map: OccupancyMap,
    pub scans: u64,
    pub accepted: u64,
}

impl Default for Localiser {
    fn default() -> Self {
        let (p, a) = START_SIGMA;
        Self {
            correction: Pose2::default(),
            covariance: Matrix3::from_diagonal(&Vector3::new(p * p, p * p, a * a)),
            last_odom: None,
            map: OccupancyMap::default(),
            scans: 0,
            accepted: 0,
        }
    }
}

impl Localiser {
    pub fn new() -> Self {
        Self::default()
    }

    /// The standard deviations of the estimate (x, y in m, yaw in rad).
    pub fn spread(&self) -> (f64, f64, f64) {
        let c = &self.covariance;
        (c[(0, 0)].sqrt(), c[(1, 1)].sqrt(), c[(2, 2)].sqrt())
    }

    /// The map-frame pose for an odometry pose.
    pub fn estimate(&self, odom: Pose2) -> Pose2 {
        self.correction.compose(odom)
    }

    /// A point given in the odometry frame, in the map frame.
    pub fn to_map(&self, p: Vec2) -> Vec2 {
        self.correction.to_world(p)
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
        // Predict: odometry's uncertainty grows with the motion since the last scan.
        let (moved, turned) = self.last_odom.map_or((0.0, 0.0), |last| {
            (
                last.position().distance(scan.odom_pose.position()),
                angle_diff(scan.odom_pose.yaw, last.yaw).abs(),
            )
        });
        self.last_odom = Some(scan.odom_pose);
        let sp = ODOM_FLOOR + ODOM_PER_METRE * moved;
        let sa = YAW_FLOOR + YAW_PER_RADIAN * turned + YAW_PER_METRE * moved;
        let predicted_cov =
            self.covariance + Matrix3::from_diagonal(&Vector3::new(sp * sp, sp * sp, sa * sa));
        let predicted = outcome.predicted;
        let mut report = outcome.report.clone();
        let fused = match (&outcome.matched, report.accepted) {
            (Some(m), true) => {
                let innovation = Vector3::new(
                    m.pose.x - predicted.x,
                    m.pose.y - predicted.y,
                    angle_diff(m.pose.yaw, predicted.yaw),
                );
                let s = predicted_cov + m.covariance;
                match s.try_inverse() {
                    Some(s_inv) if (innovation.transpose() * s_inv * innovation)[0] <= GATE => {
                        let gain = predicted_cov * s_inv;
                        let step = gain * innovation;
                        self.covariance = (Matrix3::identity() - gain) * predicted_cov;
                        self.covariance = (self.covariance + self.covariance.transpose()) * 0.5;
                        Some(Pose2::new(
                            predicted.x + step[0],
                            predicted.y + step[1],
                            angle_diff(predicted.yaw + step[2], 0.0),
                        ))
                    }
                    _ => None,
                }
            }
            _ => None,
        };
        let pose = match fused {
            Some(pose) => {
                self.accepted += 1;
                // The new correction maps this scan's odometry pose to the fused pose.
                self.correction = pose.compose(invert(scan.odom_pose));
                pose
            }
            None => {
                report.accepted = false;
                self.covariance = predicted_cov;
                predicted
            }
        };
        self.map.integrate(pose, scan);
        report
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
    matched: Option<Match>,
    pub report: MatchReport,
}

/// A matched pose as a measurement: the pose and its covariance.
#[derive(Debug, Clone)]
struct Match {
    pose: Pose2,
    covariance: Matrix3<f64>,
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
        let near = self.near(known);
        if near.is_empty() && self.own.is_empty() {
            return ScanOutcome {
                predicted,
                matched: None,
                report,
            };
        }
        // Coarse to fine: the filled field brings the pose to the right side of each wall,
        // the signed field then puts it on the surfaces.
        let (coarse, _, _) = match_scan(&self.coarse(&near), &points, predicted);
        let fine = LikelihoodField::build(
            coarse.position(),
            self.reach,
            &near,
            &self.own,
            INLIER_DISTANCE + 0.2,
        );
        let (matched, inliers, information) = match_scan(&fine, &points, coarse);
        report.inliers = inliers;
        report.shift = matched.position().distance(predicted.position());
        report.turn = angle_diff(matched.yaw, predicted.yaw).abs();
        report.accepted = inliers >= 30
            && inliers * 2 >= points.len()
            && report.shift <= MAX_SHIFT
            && report.turn <= MAX_TURN;
        // Where the walls leave a direction free (a corridor), the information is nearly
        // singular and the measurement says nothing along it.
        let regularised = information + Matrix3::from_diagonal(&Vector3::new(1e-2, 1e-2, 1e-2));
        let matched = regularised.try_inverse().map(|inverse| Match {
            pose: matched,
            covariance: inverse * (POINT_SIGMA * POINT_SIGMA),
        });
        if matched.is_none() {
            report.accepted = false;
        }
        ScanOutcome {
            predicted,
            matched,
            report,
        }
    }

    /// The obstacles near the prediction: known ones and the robot's occupied cells.
    fn near<'k>(&self, known: &'k [WorldObject]) -> Vec<&'k WorldObject> {
        let at = self.predicted.position();
        known
            .iter()
            .filter(|o| {
                o.is_obstacle() && crate::navigation::grid::distance_to_object(o, at) <= self.reach
            })
            .collect()
    }

    /// The coarse field: distance to the nearest filled obstacle cell (0.2 m). Its basin
    /// spans a wall's whole thickness, so it pulls a prediction that is off by decimetres
    /// to the right side of every wall.
    fn coarse(&self, near: &[&WorldObject]) -> DistanceField {
        let (at, reach) = (self.predicted.position(), self.reach);
        let corners = [
            Vec2::new(at.x - reach, at.y - reach),
            Vec2::new(at.x + reach, at.y + reach),
        ];
        let owned: Vec<WorldObject> = near.iter().map(|o| (*o).clone()).collect();
        let grid = Grid::build(&owned, None, RESOLUTION * 0.5, &corners);
        let mut costmap = Costmap::from_grid(&grid);
        for p in &self.own {
            let c = costmap.cell(*p);
            if c.0 >= 0 && c.1 >= 0 && c.0 < costmap.width && c.1 < costmap.height {
                costmap.cost[(c.1 * costmap.width + c.0) as usize] = f32::INFINITY;
            }
        }
        DistanceField::new(&costmap)
    }
}

/// A field the matcher descends: distance (signed or not) and gradient at a point.
trait Field {
    fn sample(&self, p: Vec2) -> (f64, f64, f64);
}

impl Field for DistanceField {
    fn sample(&self, p: Vec2) -> (f64, f64, f64) {
        self.smooth(p)
    }
}

impl Field for LikelihoodField {
    fn sample(&self, p: Vec2) -> (f64, f64, f64) {
        self.smooth(p)
    }
}

/// Gauss–Newton on the scan's distances to the field, from `start`; returns the pose, its
/// inlier count and the information matrix (JᵀJ) at the pose.
fn match_scan(field: &impl Field, points: &[Vec2], start: Pose2) -> (Pose2, usize, Matrix3<f64>) {
    let mut pose = start;
    let mut inliers = 0;
    let mut information = Matrix3::zeros();
    for _ in 0..15 {
        let (s, c) = pose.yaw.sin_cos();
        // Normal equations of the 3-parameter problem.
        let mut h = [[0.0f64; 3]; 3];
        let mut b = [0.0f64; 3];
        inliers = 0;
        for p in points {
            let q = Vec2::new(pose.x + c * p.x - s * p.y, pose.y + s * p.x + c * p.y);
            let (d, gx, gy) = field.sample(q);
            if d.abs() > INLIER_DISTANCE {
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
        information = Matrix3::from_fn(|r, k| h[r][k]);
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
    (pose, inliers, information)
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
                        .any(|b| crate::navigation::grid::distance_to_object(b, p) <= 0.0)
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
        let back = invert(a).compose(a.compose(b));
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

    /// The passage of paper §5.5 seen from its mouth: two thin barriers along x, debris
    /// between, a building far ahead; few returns. A robot standing still stays put.
    #[test]
    fn standing_still_with_few_returns_the_estimate_stays_put() {
        let walls = vec![
            wall(6.0, 10.0, 2.0, 0.4),
            wall(6.0, 6.0, 2.0, 0.4),
            wall(6.0, 8.0, 0.5, 0.3),
            wall(13.0, 8.0, 6.0, 10.0),
        ];
        let truth = Pose2::new(0.0, 8.0, 0.0);
        let clean = scan(truth, truth, &walls);
        let mut loc = Localiser::new();
        let mut worst: f64 = 0.0;
        for k in 0..100u32 {
            // Range noise of a few centimetres, different each sweep.
            let mut noisy = clean.clone();
            for (i, r) in noisy.ranges.iter_mut().enumerate() {
                *r += 0.03 * ((i as f32) * 7.3 + k as f32 * 1.7).sin();
            }
            loc.on_scan(&noisy, &walls);
            let est = loc.estimate(truth);
            worst = worst.max(est.position().distance(truth.position()));
        }
        assert!(worst < 0.03, "the estimate wandered {worst} m");
        let (sx, sy, _) = loc.spread();
        assert!(sx < 0.05 && sy < 0.05, "spread {sx} {sy}");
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
