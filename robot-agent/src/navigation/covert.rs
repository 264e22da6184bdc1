//! The learned covert planner's cost (paper §3.3.3): a linear reward over semantic features
//! of the terrain, learned by maximum-entropy inverse optimal control (Ziebart et al. 2008)
//! from demonstrations that keep to the road's edge.
//!
//! Features per cell: a constant, road, grass, obstacles, each of the three blurred
//! (Gaussian, σ = 1 m), and the road's edge (where blurred road and blurred grass meet,
//! 4 · road_blur · grass_blur), so the reward can tell the edge from the middle and from the
//! open grass. The
//! reward of driving a metre through a cell is `θ · f`; the planner's cost is its negation,
//! kept positive. Training runs soft value iteration towards each demonstration's goal on a
//! 1 m grid, propagates the expected visits of the resulting stochastic policy from its
//! start, and climbs the log-likelihood gradient: demonstrated minus expected feature counts.
//! The features are defined in metres, so weights learned on the 1 m grid hold on the
//! planner's 0.2 m grid.

use std::path::Path;
use std::time::{Duration, Instant};

use schemas::common::Vec2;
use schemas::world::{Geometry, WorldObject};
use serde::{Deserialize, Serialize};

use crate::navigation::grid::inside;

/// Names of the features, in order.
pub const FEATURES: [&str; 8] = [
    "bias",
    "road",
    "grass",
    "obstacle",
    "road_blur",
    "grass_blur",
    "obstacle_blur",
    "road_edge",
];
const N: usize = FEATURES.len();
/// Blur of the blurred features, m.
const BLUR_SIGMA: f64 = 1.0;
/// The cheapest a metre may cost the planner, so costs stay positive.
const MIN_COST: f64 = 0.05;

/// The shipped weights.
pub const SHIPPED: &str = include_str!("../../data/covert.toml");

#[derive(Debug, thiserror::Error)]
pub enum CovertError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {problem}")]
    Format { path: String, problem: String },
    #[error("demonstration {0} has fewer than two positions inside the map")]
    ShortDemo(usize),
}

/// Semantic features of the terrain on a grid.
#[derive(Debug, Clone)]
pub struct SemanticMap {
    pub origin: Vec2,
    pub width: i32,
    pub height: i32,
    pub resolution: f64,
    pub features: Vec<[f32; N]>,
    /// Cells a robot cannot drive through (buildings, object footprints).
    pub blocked: Vec<bool>,
}

/// The planner's costmap for covert driving: `base` (the occupancy costmap) with each free
/// cell's cost the learned cost of its terrain, scaled so the cheapest terrain costs 1 (the
/// lattice search's heuristic counts distance).
pub fn covert_costmap(
    base: &crate::navigation::arastar::Costmap,
    objects: &[WorldObject],
    weights: &CovertWeights,
) -> crate::navigation::arastar::Costmap {
    let lo = base.origin;
    let map = SemanticMap::on_grid(objects, lo, base.width, base.height, base.resolution);
    let costs: Vec<f64> = map.features.iter().map(|f| weights.cost(f)).collect();
    let cheapest = costs
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .max(MIN_COST);
    let mut out = base.clone();
    for (i, c) in out.cost.iter_mut().enumerate() {
        if c.is_finite()
            && let Some(terrain) = costs.get(i)
        {
            *c *= (terrain / cheapest) as f32;
        }
    }
    out
}

impl SemanticMap {
    /// The features of `objects`' regions and obstacles over `[lo, hi]`.
    pub fn build(objects: &[WorldObject], lo: Vec2, hi: Vec2, resolution: f64) -> Self {
        let width = (((hi.x - lo.x) / resolution).ceil() as i32).clamp(1, 3000);
        let height = (((hi.y - lo.y) / resolution).ceil() as i32).clamp(1, 3000);
        Self::on_grid(objects, lo, width, height, resolution)
    }

    /// The features on a given grid (cell (0, 0)'s corner at `lo`).
    pub fn on_grid(
        objects: &[WorldObject],
        lo: Vec2,
        width: i32,
        height: i32,
        resolution: f64,
    ) -> Self {
        let n = (width * height) as usize;
        let mut raw = vec![[0.0f32; 3]; n];
        let mut blocked = vec![false; n];
        let centre = |i: usize| {
            Vec2::new(
                lo.x + ((i as i32 % width) as f64 + 0.5) * resolution,
                lo.y + ((i as i32 / width) as f64 + 0.5) * resolution,
            )
        };
        for (i, cell) in raw.iter_mut().enumerate() {
            let p = centre(i);
            for o in objects {
                match (&o.geometry, o.object_type.as_str()) {
                    (Geometry::Polygon(poly), kind) if poly.len() >= 3 && inside(poly, p) => {
                        match kind {
                            "road" => cell[0] = 1.0,
                            "grass" => cell[1] = 1.0,
                            "building" => {
                                cell[2] = 1.0;
                                blocked[i] = true;
                            }
                            _ => {}
                        }
                    }
                    (Geometry::Box { .. }, _)
                        if o.is_obstacle()
                            && crate::navigation::grid::distance_to_object(o, p) <= 0.3 =>
                    {
                        cell[2] = 1.0;
                        blocked[i] = true;
                    }
                    _ => {}
                }
            }
        }
        let blurred: Vec<Vec<f32>> = (0..3)
            .map(|k| {
                let layer: Vec<f32> = raw.iter().map(|c| c[k]).collect();
                blur(&layer, width, height, BLUR_SIGMA / resolution)
            })
            .collect();
        let features = (0..n)
            .map(|i| {
                [
                    1.0,
                    raw[i][0],
                    raw[i][1],
                    raw[i][2],
                    blurred[0][i],
                    blurred[1][i],
                    blurred[2][i],
                    // Where road and grass blur into each other: the road's edge.
                    4.0 * blurred[0][i] * blurred[1][i],
                ]
            })
            .collect();
        Self {
            origin: lo,
            width,
            height,
            resolution,
            features,
            blocked,
        }
    }

    pub fn cell(&self, p: Vec2) -> Option<usize> {
        let x = ((p.x - self.origin.x) / self.resolution).floor() as i32;
        let y = ((p.y - self.origin.y) / self.resolution).floor() as i32;
        (x >= 0 && y >= 0 && x < self.width && y < self.height)
            .then(|| (y * self.width + x) as usize)
    }
}

/// Separable Gaussian blur with σ in cells.
fn blur(layer: &[f32], w: i32, h: i32, sigma: f64) -> Vec<f32> {
    let r = (3.0 * sigma).ceil() as i32;
    let kernel: Vec<f32> = (-r..=r)
        .map(|d| (-(f64::from(d * d)) / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
        let mut out = vec![0.0f32; src.len()];
        for y in 0..h {
            for x in 0..w {
                let (mut sum, mut weight) = (0.0f32, 0.0f32);
                for (k, kv) in kernel.iter().enumerate() {
                    let d = k as i32 - r;
                    let (nx, ny) = if horizontal { (x + d, y) } else { (x, y + d) };
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        continue;
                    }
                    sum += kv * src[(ny * w + nx) as usize];
                    weight += kv;
                }
                out[(y * w + x) as usize] = sum / weight.max(1e-6);
            }
        }
        out
    };
    pass(&pass(layer, true), false)
}

/// Learned weights, with how they were learned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CovertWeights {
    /// Feature names, in the order of `weights`.
    pub features: Vec<String>,
    pub weights: Vec<f64>,
    pub trained_on: String,
    pub demonstrations: usize,
    pub iterations: usize,
    /// Mean log-likelihood of a demonstrated step at the end of training.
    pub log_likelihood: f64,
}

impl CovertWeights {
    pub fn shipped() -> Result<Self, CovertError> {
        Self::parse(SHIPPED, "robot-agent/data/covert.toml")
    }

    pub fn load(path: &Path) -> Result<Self, CovertError> {
        let text = std::fs::read_to_string(path).map_err(|source| CovertError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    pub fn parse(text: &str, path: &str) -> Result<Self, CovertError> {
        let w: CovertWeights = toml::from_str(text).map_err(|e| CovertError::Format {
            path: path.into(),
            problem: e.to_string(),
        })?;
        if w.features != FEATURES
            || w.weights.len() != N
            || w.weights.iter().any(|x| !x.is_finite())
        {
            return Err(CovertError::Format {
                path: path.into(),
                problem: format!("expected {N} finite weights for the features {FEATURES:?}"),
            });
        }
        Ok(w)
    }

    /// The planner's cost per metre through a cell with these features.
    pub fn cost(&self, f: &[f32; N]) -> f64 {
        let reward: f64 = self
            .weights
            .iter()
            .zip(f)
            .map(|(w, x)| w * f64::from(*x))
            .sum();
        (-reward).max(MIN_COST)
    }
}

/// A demonstration as cells of the training map.
struct CellPath {
    cells: Vec<usize>,
}

const STEPS: [(i32, i32); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// Soft value iteration towards `goal` under reward `theta`, then the expected feature counts
/// of the stochastic policy from `start`. Returns the counts and the demonstration's
/// log-likelihood under the policy.
fn expected_counts(map: &SemanticMap, theta: &[f64; N], demo: &CellPath) -> ([f64; N], f64) {
    let n = map.features.len();
    let (w, h) = (map.width, map.height);
    let reward: Vec<f64> = map
        .features
        .iter()
        .map(|f| {
            theta
                .iter()
                .zip(f)
                .map(|(t, x)| t * f64::from(*x))
                .sum::<f64>()
                .min(-MIN_COST)
        })
        .collect();
    let goal = demo.cells[demo.cells.len() - 1];
    let start = demo.cells[0];
    let step_len = |k: usize| if k < 4 { 1.0 } else { std::f64::consts::SQRT_2 } * map.resolution;
    let neighbour = |i: usize, k: usize| {
        let (x, y) = ((i as i32 % w) + STEPS[k].0, (i as i32 / w) + STEPS[k].1);
        (x >= 0 && y >= 0 && x < w && y < h).then(|| (y * w + x) as usize)
    };
    let mut v = vec![f64::NEG_INFINITY; n];
    v[goal] = 0.0;
    let sweeps = 2 * (w + h) as usize;
    for _ in 0..sweeps {
        let mut changed = 0.0f64;
        for i in 0..n {
            if i == goal || map.blocked[i] {
                continue;
            }
            let mut best = f64::NEG_INFINITY;
            let mut q = [f64::NEG_INFINITY; 8];
            for (k, qk) in q.iter_mut().enumerate() {
                if let Some(j) = neighbour(i, k)
                    && !map.blocked[j]
                    && v[j].is_finite()
                {
                    *qk = reward[j] * step_len(k) + v[j];
                    best = best.max(*qk);
                }
            }
            if !best.is_finite() {
                continue;
            }
            let sum: f64 = q
                .iter()
                .filter(|x| x.is_finite())
                .map(|x| (x - best).exp())
                .sum();
            let new = best + sum.ln();
            changed = changed.max((new - v[i]).abs().min(1e6));
            v[i] = new;
        }
        if changed < 1e-4 {
            break;
        }
    }
    // Log-likelihood of the demonstrated steps.
    let mut log_likelihood = 0.0;
    for pair in demo.cells.windows(2) {
        let (i, j) = (pair[0], pair[1]);
        let k = (0..8).find(|&k| neighbour(i, k) == Some(j));
        if let Some(k) = k {
            log_likelihood += reward[j] * step_len(k) + v[j] - v[i];
        }
    }
    // Expected visits, forward from the start; the goal absorbs.
    let mut counts = [0.0; N];
    let mut d = vec![0.0f64; n];
    d[start] = 1.0;
    for _ in 0..sweeps {
        let mut next = vec![0.0f64; n];
        let mut mass = 0.0;
        for i in 0..n {
            if d[i] < 1e-9 || i == goal || !v[i].is_finite() {
                continue;
            }
            for k in 0..8 {
                let Some(j) = neighbour(i, k) else { continue };
                if map.blocked[j] || !v[j].is_finite() {
                    continue;
                }
                let p = (reward[j] * step_len(k) + v[j] - v[i]).exp();
                let flow = d[i] * p;
                if flow < 1e-12 {
                    continue;
                }
                next[j] += flow;
                mass += flow;
                for (c, f) in counts.iter_mut().zip(&map.features[j]) {
                    *c += flow * step_len(k) * f64::from(*f);
                }
            }
        }
        if mass < 1e-6 {
            break;
        }
        d = next;
    }
    (counts, log_likelihood)
}

/// Demonstrated feature counts along a path of cells.
fn demo_counts(map: &SemanticMap, demo: &CellPath) -> [f64; N] {
    let mut counts = [0.0; N];
    for pair in demo.cells.windows(2) {
        let (a, b) = (pair[0] as i32, pair[1] as i32);
        let diagonal = (a % map.width != b % map.width) && (a / map.width != b / map.width);
        let len = if diagonal {
            std::f64::consts::SQRT_2
        } else {
            1.0
        } * map.resolution;
        for (c, f) in counts.iter_mut().zip(&map.features[pair[1]]) {
            *c += len * f64::from(*f);
        }
    }
    counts
}

/// A demonstration's positions as a chain of 8-connected cells.
fn to_cells(map: &SemanticMap, path: &[Vec2]) -> Vec<usize> {
    let mut cells: Vec<usize> = Vec::new();
    for w in path.windows(2) {
        let steps = ((w[0].distance(w[1]) / (map.resolution * 0.3)).ceil() as usize).max(1);
        for s in 0..=steps {
            let f = s as f64 / steps as f64;
            let p = Vec2::new(
                w[0].x + f * (w[1].x - w[0].x),
                w[0].y + f * (w[1].y - w[0].y),
            );
            if let Some(c) = map.cell(p)
                && cells.last() != Some(&c)
                && !map.blocked[c]
            {
                cells.push(c);
            }
        }
    }
    cells
}

/// What training did.
#[derive(Debug, Clone)]
pub struct TrainReport {
    pub weights: CovertWeights,
    pub elapsed: Duration,
}

/// Learns the weights from `demos` (each a list of positions) over `objects`' terrain.
pub fn train(
    objects: &[WorldObject],
    demos: &[Vec<Vec2>],
    trained_on: &str,
    iterations: usize,
) -> Result<TrainReport, CovertError> {
    let began = Instant::now();
    let points = demos.iter().flatten();
    let (mut lo, mut hi) = (Vec2::new(f64::MAX, f64::MAX), Vec2::new(f64::MIN, f64::MIN));
    for p in points {
        lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    let margin = 6.0;
    let map = SemanticMap::build(
        objects,
        Vec2::new(lo.x - margin, lo.y - margin),
        Vec2::new(hi.x + margin, hi.y + margin),
        1.0,
    );
    let paths: Vec<CellPath> = demos
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let cells = to_cells(&map, d);
            if cells.len() < 2 {
                Err(CovertError::ShortDemo(i))
            } else {
                Ok(CellPath { cells })
            }
        })
        .collect::<Result<_, _>>()?;
    let empirical: Vec<[f64; N]> = paths.iter().map(|p| demo_counts(&map, p)).collect();
    let steps: usize = paths.iter().map(|p| p.cells.len() - 1).sum();
    // Start from "every metre costs one".
    let mut theta = [0.0; N];
    theta[0] = -1.0;
    let mut log_likelihood = f64::NEG_INFINITY;
    let mut rate = 0.3;
    let mut done = 0;
    for _ in 0..iterations {
        let mut grad = [0.0; N];
        let mut ll = 0.0;
        for (p, e) in paths.iter().zip(&empirical) {
            let (expected, l) = expected_counts(&map, &theta, p);
            ll += l;
            for k in 0..N {
                grad[k] += e[k] - expected[k];
            }
        }
        ll /= steps as f64;
        if ll < log_likelihood {
            rate *= 0.5;
        }
        log_likelihood = ll;
        let norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt().max(1e-9);
        for k in 0..N {
            theta[k] += rate * grad[k] / norm;
        }
        done += 1;
        if norm < 1e-3 {
            break;
        }
    }
    Ok(TrainReport {
        weights: CovertWeights {
            features: FEATURES.iter().map(|s| s.to_string()).collect(),
            weights: theta.to_vec(),
            trained_on: trained_on.into(),
            demonstrations: demos.len(),
            iterations: done,
            log_likelihood,
        },
        elapsed: began.elapsed(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_weights_load_and_prefer_the_road_edge_to_the_middle_and_the_grass() {
        let w = CovertWeights::shipped().expect("loads");
        let mut edge = [0.0f32; N];
        edge[0] = 1.0;
        edge[1] = 1.0;
        edge[4] = 0.75;
        edge[5] = 0.25;
        edge[7] = 0.75;
        let mut middle = [0.0f32; N];
        middle[0] = 1.0;
        middle[1] = 1.0;
        middle[4] = 1.0;
        let mut grass = [0.0f32; N];
        grass[0] = 1.0;
        grass[2] = 1.0;
        grass[5] = 1.0;
        assert!(w.cost(&edge) < w.cost(&middle), "{w:?}");
        assert!(w.cost(&edge) < w.cost(&grass), "{w:?}");
    }

    /// The covert scenario's map, as the shipped demonstrations file holds it.
    fn covert_map() -> Vec<WorldObject> {
        #[derive(serde::Deserialize)]
        struct File {
            objects: Vec<WorldObject>,
        }
        let file: File =
            serde_json::from_str(include_str!("../../data/covert-demos.json")).expect("demos file");
        file.objects
    }

    fn road_edge_distance(objects: &[WorldObject], p: Vec2) -> f64 {
        objects
            .iter()
            .filter(|o| o.object_type == "road")
            .filter_map(|o| match &o.geometry {
                Geometry::Polygon(poly) => Some(
                    (0..poly.len())
                        .map(|i| {
                            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                            p.distance(crate::navigation::grid::closest_on_segment(p, a, b))
                        })
                        .fold(f64::INFINITY, f64::min),
                ),
                _ => None,
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn the_covert_path_keeps_to_the_road_edge_where_the_shortest_cuts_across_grass() {
        let objects = covert_map();
        let weights = CovertWeights::shipped().expect("loads");
        let (start, goal) = (
            schemas::common::Pose2::new(0.0, 0.0, 0.0),
            Vec2::new(30.0, 25.0),
        );
        let grid =
            crate::navigation::grid::Grid::build(&objects, None, 0.65, &[start.position(), goal]);
        let base = crate::navigation::arastar::Costmap::from_grid(&grid);
        let lattice = std::sync::Arc::new(crate::navigation::lattice::Lattice::new(0.2, 0.4));
        let plan = |map: crate::navigation::arastar::Costmap| {
            let mut search = crate::navigation::arastar::AraStar::new(lattice.clone(), map, goal)
                .expect("goal free");
            let solutions = search
                .search(start, Duration::from_secs(30))
                .expect("a path");
            solutions.last().expect("a solution").path.clone()
        };
        let shortest = plan(base.clone());
        let covert = plan(covert_costmap(&base, &objects, &weights));
        let farthest = |path: &[schemas::common::Pose2]| {
            path.iter()
                .map(|p| road_edge_distance(&objects, p.position()))
                .fold(0.0f64, f64::max)
        };
        // Leaving the start in the road's middle (2 m from either edge) and arriving there.
        let middle = |path: &[schemas::common::Pose2]| -> Vec<schemas::common::Pose2> {
            path.iter()
                .copied()
                .filter(|p| {
                    p.position().distance(start.position()) > 3.0
                        && p.position().distance(goal) > 3.0
                })
                .collect()
        };
        assert!(
            farthest(&middle(&shortest)) > 5.0,
            "the shortest path cuts across the grass"
        );
        let covert_far = farthest(&middle(&covert));
        assert!(
            covert_far <= 1.5,
            "the covert path strays {covert_far:.2} m from the road edge"
        );
    }

    #[test]
    fn a_bad_weights_file_is_refused_naming_it() {
        let err = CovertWeights::parse("features = [\"bias\"]\nweights = [1.0]\ntrained_on = \"x\"\ndemonstrations = 1\niterations = 1\nlog_likelihood = 0.0\n", "w.toml")
            .expect_err("refused")
            .to_string();
        assert!(
            err.starts_with("w.toml:") && err.contains("8 finite weights"),
            "{err}"
        );
    }
}
