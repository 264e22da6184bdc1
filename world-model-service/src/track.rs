//! Tracking (paper §3.1.2): one constant-velocity Kalman filter per object on position and
//! velocity, and each frame's detections assigned to tracks by optimal bipartite matching
//! (Kuhn–Munkres) within a gate. An unmatched detection starts a track; people unseen for a
//! while are dropped, objects stay (the world model is also the map).

use std::collections::HashMap;

use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};
use pathfinding::kuhn_munkres::kuhn_munkres;
use pathfinding::matrix::Matrix;
use uuid::Uuid;

/// Filter noise: how much a track may accelerate, how far off a detection may be.
#[derive(Debug, Clone, Copy)]
pub struct Noise {
    /// Acceleration spectral density, (m/s²)²·s: objects barely move, people walk.
    pub object_accel: f64,
    pub person_accel: f64,
    /// Standard deviation of a detection's position, metres.
    pub measurement: f64,
}

impl Default for Noise {
    fn default() -> Self {
        Self {
            object_accel: 0.01,
            person_accel: 1.0,
            measurement: 0.15,
        }
    }
}

/// A track's filter: state `[x, y, vx, vy]` and its covariance.
#[derive(Debug, Clone)]
pub struct Filter {
    pub state: Vector4<f64>,
    pub covariance: Matrix4<f64>,
    /// Time of the state, ms since the Unix epoch.
    pub at_ms: u64,
}

impl Filter {
    /// A track born from one detection: position as measured, velocity unknown.
    pub fn new(x: f64, y: f64, at_ms: u64, noise: Noise) -> Self {
        let r = noise.measurement * noise.measurement;
        Self {
            state: Vector4::new(x, y, 0.0, 0.0),
            covariance: Matrix4::from_diagonal(&Vector4::new(r, r, 1.0, 1.0)),
            at_ms,
        }
    }

    /// The state predicted for `at_ms`, with constant velocity and white acceleration `q`.
    pub fn predicted(&self, at_ms: u64, q: f64) -> Filter {
        let dt = at_ms.saturating_sub(self.at_ms) as f64 / 1000.0;
        let f = Matrix4::new(
            1.0, 0.0, dt, 0.0, //
            0.0, 1.0, 0.0, dt, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 0.0, 1.0,
        );
        let (dt2, dt3) = (dt * dt / 2.0, dt * dt * dt / 3.0);
        let noise = q * Matrix4::new(
            dt3, 0.0, dt2, 0.0, //
            0.0, dt3, 0.0, dt2, //
            dt2, 0.0, dt, 0.0, //
            0.0, dt2, 0.0, dt,
        );
        Filter {
            state: f * self.state,
            covariance: f * self.covariance * f.transpose() + noise,
            at_ms: at_ms.max(self.at_ms),
        }
    }

    /// The filter after measuring position `(x, y)`.
    pub fn updated(&self, x: f64, y: f64, noise: Noise) -> Filter {
        let h = Matrix2x4::new(
            1.0, 0.0, 0.0, 0.0, //
            0.0, 1.0, 0.0, 0.0,
        );
        let r = Matrix2::from_diagonal_element(noise.measurement * noise.measurement);
        let innovation = Vector2::new(x, y) - h * self.state;
        let s = h * self.covariance * h.transpose() + r;
        // S is the sum of a covariance and a positive diagonal: always invertible.
        let Some(s_inv) = s.try_inverse() else {
            return self.clone();
        };
        let gain = self.covariance * h.transpose() * s_inv;
        Filter {
            state: self.state + gain * innovation,
            covariance: (Matrix4::identity() - gain * h) * self.covariance,
            at_ms: self.at_ms,
        }
    }

    pub fn position(&self) -> (f64, f64) {
        (self.state[0], self.state[1])
    }

    pub fn velocity(&self) -> (f64, f64) {
        (self.state[2], self.state[3])
    }
}

/// Millimetres: assignment costs are integers.
const SCALE: f64 = 1000.0;

/// The optimal assignment of detections to tracks: `Some(track index)` per detection, or
/// `None` where the nearest free track is beyond `gate` (a new track). `distance[d][t]` is
/// the distance from detection `d` to track `t`'s prediction.
pub fn assign(distance: &[Vec<f64>], gate: f64) -> Vec<Option<usize>> {
    let detections = distance.len();
    if detections == 0 {
        return vec![];
    }
    let tracks = distance[0].len();
    // One column per track, then one "new track" column per detection, costing the gate:
    // a detection takes a track only if that is nearer than the gate.
    let columns = tracks + detections;
    let never = -(gate * SCALE * 4.0) as i64 - 1;
    let mut weights = Matrix::new(detections, columns, never);
    for (d, row) in distance.iter().enumerate() {
        for (t, &dist) in row.iter().enumerate() {
            if dist.is_finite() && dist <= gate {
                weights[(d, t)] = -(dist * SCALE) as i64;
            }
        }
        weights[(d, tracks + d)] = -(gate * SCALE) as i64;
    }
    let (_, columns_of) = kuhn_munkres(&weights);
    columns_of
        .into_iter()
        .enumerate()
        .map(|(d, c)| (c < tracks && weights[(d, c)] != never).then_some(c))
        .collect()
}

/// The filters of the tracks, by object id, and the lidar's own tracks. Kept beside the
/// store: a restart begins each track again from its stored position.
#[derive(Debug, Default)]
pub struct Tracks {
    pub filters: HashMap<Uuid, Filter>,
    /// The lidar tracker's tracks: classless, all around (paper §3.1.2).
    pub lidar: Vec<LidarTrack>,
    /// Which lidar track follows which person the camera named.
    pub links: HashMap<Uuid, u64>,
    next_lidar_id: u64,
}

/// A track of the lidar tracker: it cannot tell a person from anything else that moves.
#[derive(Debug, Clone)]
pub struct LidarTrack {
    pub id: u64,
    pub filter: Filter,
    /// Last sweep that saw it, ms since the Unix epoch.
    pub seen_ms: u64,
}

impl Tracks {
    pub(crate) fn new_lidar_id(&mut self) -> u64 {
        self.next_lidar_id += 1;
        self.next_lidar_id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_assignment_is_optimal_where_nearest_first_is_not() {
        // Tracks at 0 and 1; detections at 0.55 and 1.6. Nearest first gives the first
        // detection track 1 and leaves the second beyond the gate from track 0.
        let distance = vec![vec![0.55, 0.45], vec![1.6, 0.6]];
        assert_eq!(assign(&distance, 1.0), [Some(0), Some(1)]);
        // Beyond the gate: a new track.
        assert_eq!(assign(&[vec![2.0, 3.0]], 1.0), [None]);
        // More detections than tracks.
        assert_eq!(
            assign(&[vec![0.1], vec![0.2], vec![5.0]], 1.0),
            [Some(0), None, None]
        );
        assert!(assign(&[], 1.0).is_empty());
        assert_eq!(assign(&[vec![]], 1.0), [None]);
    }

    #[test]
    fn a_walking_person_s_velocity_is_estimated() {
        let noise = Noise::default();
        let mut f = Filter::new(0.0, 0.0, 0, noise);
        for k in 1..=20 {
            let t = k * 100;
            // 1 m/s along x.
            f = f
                .predicted(t, noise.person_accel)
                .updated(t as f64 / 1000.0, 0.0, noise);
        }
        let (vx, vy) = f.velocity();
        assert!((vx - 1.0).abs() < 0.1 && vy.abs() < 0.1, "{vx} {vy}");
        let (x, _) = f.predicted(2500, noise.person_accel).position();
        assert!((x - 2.5).abs() < 0.1, "{x}");
    }
}
