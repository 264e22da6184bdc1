//! The state lattice of the global planner (paper §3.3.3): 16 headings on the 0.2 m grid and
//! motion primitives that respect a maximum curvature.
//!
//! The headings are the directions of the lattice vectors (1,0), (2,1), (1,1), (1,2), … so a
//! straight move ends exactly on a cell centre. A turn to a neighbouring heading is the
//! shortest "straight then arc" or "arc then straight" curve that ends on a cell centre with
//! a radius of at least 1 / curvature; its swept cells are kept for collision checks. A
//! skid-steer base can also turn on the spot; that primitive costs extra, so the planner
//! uses it only where arcs do not fit.

use schemas::common::angle_diff;

/// Number of headings.
pub const HEADINGS: usize = 16;

/// Lattice direction of each heading, counter-clockwise from +x.
pub const DIRECTIONS: [(i32, i32); HEADINGS] = [
    (1, 0),
    (2, 1),
    (1, 1),
    (1, 2),
    (0, 1),
    (-1, 2),
    (-1, 1),
    (-2, 1),
    (-1, 0),
    (-2, -1),
    (-1, -1),
    (-1, -2),
    (0, -1),
    (1, -2),
    (1, -1),
    (2, -1),
];

/// Cost of turning on the spot by one heading step, in metres of driving.
pub const TURN_IN_PLACE_COST: f64 = 0.8;

/// The angle of heading `h`, radians in (-π, π].
pub fn heading_angle(h: usize) -> f64 {
    let (dx, dy) = DIRECTIONS[h % HEADINGS];
    f64::from(dy).atan2(f64::from(dx))
}

/// The heading nearest to `theta`.
pub fn nearest_heading(theta: f64) -> usize {
    (0..HEADINGS)
        .min_by(|&a, &b| {
            angle_diff(heading_angle(a), theta)
                .abs()
                .total_cmp(&angle_diff(heading_angle(b), theta).abs())
        })
        .unwrap_or(0)
}

/// One motion primitive, relative to its start cell.
#[derive(Debug, Clone)]
pub struct Primitive {
    pub start: u8,
    pub end: u8,
    /// End cell offset.
    pub dx: i32,
    pub dy: i32,
    /// Length driven, m (0 for a turn on the spot).
    pub length: f64,
    /// Cost in metres of driving before cell costs: the length, or the turn-on-spot cost.
    pub base_cost: f64,
    /// Cells the footprint's centre passes through, start excluded, end included.
    pub cells: Vec<(i32, i32)>,
    /// Poses along the primitive every ~5 cm (x, y in m from the start cell's centre; yaw).
    pub poses: Vec<(f64, f64, f64)>,
}

/// All primitives, by start heading and by end heading.
#[derive(Debug, Clone)]
pub struct Lattice {
    pub resolution: f64,
    pub max_curvature: f64,
    pub primitives: Vec<Primitive>,
    /// Indices into `primitives`, by start heading.
    pub by_start: Vec<Vec<u16>>,
    /// Indices into `primitives`, by end heading (for the backward search).
    pub by_end: Vec<Vec<u16>>,
}

impl Lattice {
    /// The lattice for a grid of `resolution` metres and a turning curvature of at most
    /// `max_curvature` 1/m.
    pub fn new(resolution: f64, max_curvature: f64) -> Self {
        let mut primitives = Vec::new();
        for (h, &(dx, dy)) in DIRECTIONS.iter().enumerate() {
            // Straight: one lattice step, and about a metre of steps.
            let step = f64::from(dx).hypot(f64::from(dy)) * resolution;
            let long = ((1.0 / step).round() as i32).max(2);
            for k in [1, long] {
                primitives.push(straight(h, dx * k, dy * k, resolution));
            }
            for turn in [-1i32, 1] {
                let end = (h as i32 + turn).rem_euclid(HEADINGS as i32) as usize;
                primitives.extend(turns(h, end, resolution, max_curvature));
                primitives.push(Primitive {
                    start: h as u8,
                    end: end as u8,
                    dx: 0,
                    dy: 0,
                    length: 0.0,
                    base_cost: TURN_IN_PLACE_COST,
                    cells: vec![],
                    poses: vec![(0.0, 0.0, heading_angle(h)), (0.0, 0.0, heading_angle(end))],
                });
            }
        }
        let mut by_start = vec![Vec::new(); HEADINGS];
        let mut by_end = vec![Vec::new(); HEADINGS];
        for (i, p) in primitives.iter().enumerate() {
            by_start[p.start as usize].push(i as u16);
            by_end[p.end as usize].push(i as u16);
        }
        Self {
            resolution,
            max_curvature,
            primitives,
            by_start,
            by_end,
        }
    }
}

fn straight(h: usize, dx: i32, dy: i32, res: f64) -> Primitive {
    let (x1, y1) = (f64::from(dx) * res, f64::from(dy) * res);
    let length = x1.hypot(y1);
    let yaw = heading_angle(h);
    let n = ((length / 0.05).ceil() as usize).max(1);
    let poses: Vec<(f64, f64, f64)> = (0..=n)
        .map(|i| {
            let f = i as f64 / n as f64;
            (f * x1, f * y1, yaw)
        })
        .collect();
    Primitive {
        start: h as u8,
        end: h as u8,
        dx,
        dy,
        length,
        base_cost: length,
        cells: swept(&poses, res),
        poses,
    }
}

/// A turn found by the search: length, end cell, straight length, signed radius.
type Candidate = (f64, i32, i32, f64, f64);

/// The shortest straight-then-arc and arc-then-straight curves from heading `h` to `end`
/// ending on a cell centre.
fn turns(h: usize, end: usize, res: f64, max_curvature: f64) -> Vec<Primitive> {
    let (t0, t1) = (heading_angle(h), heading_angle(end));
    let delta = angle_diff(t1, t0);
    let u0 = (t0.cos(), t0.sin());
    let u1 = (t1.cos(), t1.sin());
    // Arc displacement per unit of signed radius.
    let w = (t1.sin() - t0.sin(), t0.cos() - t1.cos());
    let min_radius = 1.0 / max_curvature;
    let mut best: [Option<Candidate>; 2] = [None, None];
    let reach = ((4.0 * min_radius) / res).ceil() as i32;
    for dx in -reach..=reach {
        for dy in -reach..=reach {
            let p = (f64::from(dx) * res, f64::from(dy) * res);
            for (form, a, b) in [(0, u0, w), (1, w, u1)] {
                // p = s·a + ρ·b (form 0: straight then arc) or p = ρ·a + s·b (form 1).
                let det = a.0 * b.1 - a.1 * b.0;
                if det.abs() < 1e-9 {
                    continue;
                }
                let first = (p.0 * b.1 - p.1 * b.0) / det;
                let second = (a.0 * p.1 - a.1 * p.0) / det;
                let (s, rho) = if form == 0 {
                    (first, second)
                } else {
                    (second, first)
                };
                if s < -1e-9 || rho * delta <= 0.0 || rho.abs() < min_radius - 1e-9 {
                    continue;
                }
                let length = s + rho * delta;
                if best[form].is_none_or(|(l, ..)| length < l) {
                    best[form] = Some((length, dx, dy, s, rho));
                }
            }
        }
    }
    let mut out = Vec::new();
    for (form, b) in best.iter().enumerate() {
        let Some((length, dx, dy, s, rho)) = *b else {
            continue;
        };
        let n = ((length / 0.05).ceil() as usize).max(2);
        let arc = rho * delta;
        let poses: Vec<(f64, f64, f64)> = (0..=n)
            .map(|i| {
                let d = length * i as f64 / n as f64;
                let (straight_first, straight_len) = (form == 0, s);
                let pose_on_arc = |from: (f64, f64), l: f64| {
                    let yaw = t0 + l / rho;
                    (
                        from.0 + rho * (yaw.sin() - t0.sin()),
                        from.1 + rho * (t0.cos() - yaw.cos()),
                        yaw,
                    )
                };
                if straight_first {
                    if d <= straight_len {
                        (d * u0.0, d * u0.1, t0)
                    } else {
                        pose_on_arc((s * u0.0, s * u0.1), d - straight_len)
                    }
                } else if d <= arc {
                    pose_on_arc((0.0, 0.0), d)
                } else {
                    let (ax, ay) = (rho * w.0, rho * w.1);
                    let l = d - arc;
                    (ax + l * u1.0, ay + l * u1.1, t1)
                }
            })
            .collect();
        out.push(Primitive {
            start: h as u8,
            end: end as u8,
            dx,
            dy,
            length,
            base_cost: length,
            cells: swept(&poses, res),
            poses,
        });
    }
    out
}

/// The cells a sequence of poses passes through, in order, start cell excluded.
fn swept(poses: &[(f64, f64, f64)], res: f64) -> Vec<(i32, i32)> {
    let mut cells: Vec<(i32, i32)> = Vec::new();
    for &(x, y, _) in poses {
        let c = ((x / res).round() as i32, (y / res).round() as i32);
        if c != (0, 0) && cells.last() != Some(&c) && !cells.contains(&c) {
            cells.push(c);
        }
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn every_heading_has_straight_turning_and_spot_primitives() {
        let lattice = Lattice::new(0.2, 0.4);
        for h in 0..HEADINGS {
            let from_h = &lattice.by_start[h];
            assert!(from_h.len() >= 6, "heading {h}: {}", from_h.len());
            for &i in from_h {
                let p = &lattice.primitives[i as usize];
                if p.length > 0.0 {
                    // Ends on the cell it says, with the heading it says.
                    let (x, y, yaw) = *p.poses.last().expect("poses");
                    assert!((x - f64::from(p.dx) * 0.2).abs() < 1e-6, "{p:?}");
                    assert!((y - f64::from(p.dy) * 0.2).abs() < 1e-6, "{p:?}");
                    assert!(angle_diff(yaw, heading_angle(p.end as usize)).abs() < 1e-6);
                    assert_eq!(p.cells.last(), Some(&(p.dx, p.dy)));
                }
            }
        }
    }

    #[test]
    fn turns_respect_the_maximum_curvature() {
        let lattice = Lattice::new(0.2, 0.4);
        for p in lattice
            .primitives
            .iter()
            .filter(|p| p.start != p.end && p.length > 0.0)
        {
            for w in p.poses.windows(2) {
                let ds = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
                let dyaw = angle_diff(w[1].2, w[0].2).abs();
                assert!(dyaw <= 0.4 * ds + 1e-6, "curvature {} in {p:?}", dyaw / ds);
            }
        }
    }

    #[test]
    fn nearest_heading_rounds_to_the_lattice() {
        assert_eq!(nearest_heading(0.05), 0);
        assert_eq!(nearest_heading(PI / 4.0), 2);
        assert_eq!(nearest_heading(-PI / 2.0), 12);
        assert_eq!(nearest_heading(PI), 8);
    }
}
