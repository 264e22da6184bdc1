//! Anytime Repairing A* (Likhachev, Gordon & Thrun 2003) over the state lattice: a first
//! path fast with an inflated heuristic, then better ones down to the optimum, reusing the
//! search between iterations.
//!
//! The search runs from the goal back to the robot, so its cost-to-goal values stay valid
//! when the robot moves: a new start that the search already reached gets its path without a
//! new search ([`AraStar::path_from`]). A changed map needs a new search.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use schemas::common::{Pose2, Vec2};

use crate::navigation::grid::Grid;
use crate::navigation::lattice::{HEADINGS, Lattice, nearest_heading};
use crate::navigation::planner::PlanError;

/// Cost of driving through each cell, as a multiple of distance (`INFINITY`: blocked).
#[derive(Debug, Clone)]
pub struct Costmap {
    pub origin: Vec2,
    pub width: i32,
    pub height: i32,
    pub resolution: f64,
    pub cost: Vec<f32>,
}

impl Costmap {
    /// Cost 1 where the occupancy grid is free, blocked elsewhere.
    pub fn from_grid(grid: &Grid) -> Self {
        let (width, height) = grid.size();
        let cost = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|c| if grid.is_free(c) { 1.0 } else { f32::INFINITY })
            .collect();
        Self {
            origin: grid.origin(),
            width,
            height,
            resolution: grid.resolution(),
            cost,
        }
    }

    pub fn cell(&self, p: Vec2) -> (i32, i32) {
        (
            ((p.x - self.origin.x) / self.resolution).floor() as i32,
            ((p.y - self.origin.y) / self.resolution).floor() as i32,
        )
    }

    pub fn centre(&self, c: (i32, i32)) -> Vec2 {
        Vec2::new(
            self.origin.x + (f64::from(c.0) + 0.5) * self.resolution,
            self.origin.y + (f64::from(c.1) + 0.5) * self.resolution,
        )
    }

    /// The cost multiplier of a cell; `INFINITY` outside the map.
    pub fn at(&self, c: (i32, i32)) -> f32 {
        if c.0 < 0 || c.1 < 0 || c.0 >= self.width || c.1 >= self.height {
            return f32::INFINITY;
        }
        self.cost[(c.1 * self.width + c.0) as usize]
    }

    /// The free cell nearest to `c` within `max_cells`.
    fn nearest_free(&self, c: (i32, i32), max_cells: i32) -> Option<(i32, i32)> {
        (0..=max_cells).find_map(|r| {
            (-r..=r)
                .flat_map(move |dx| (-r..=r).map(move |dy| (dx, dy)))
                .filter(|(dx, dy)| dx.abs() == r || dy.abs() == r)
                .map(|(dx, dy)| (c.0 + dx, c.1 + dy))
                .filter(|&n| self.at(n).is_finite())
                .min_by_key(|n| (n.0 - c.0).pow(2) + (n.1 - c.1).pow(2))
        })
    }
}

/// One solution of the anytime search.
#[derive(Debug, Clone)]
pub struct Solution {
    /// The heuristic's inflation: the path costs at most `epsilon` times the optimum.
    pub epsilon: f64,
    pub cost: f64,
    /// Poses from the robot to the goal, about every 5 cm.
    pub path: Vec<Pose2>,
    /// States expanded so far in this search, all iterations together.
    pub expansions: usize,
    /// Time since the search began.
    pub elapsed: Duration,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    f: f32,
    g: f32,
    state: u32,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // BinaryHeap pops the greatest: smallest f first, then the larger g (deeper).
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(self.state.cmp(&other.state))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

const NONE: u32 = u32::MAX;

/// A backward ARA* search towards one goal on one map.
pub struct AraStar {
    lattice: Arc<Lattice>,
    map: Costmap,
    goal: (i32, i32),
    /// Cost to the goal, valid where `seen` is set.
    g: Vec<f32>,
    seen: Vec<bool>,
    /// The next state towards the goal, and the primitive that gets there.
    next: Vec<u32>,
    prim: Vec<u16>,
    /// The iteration that closed the state (0: never).
    closed: Vec<u32>,
    open: BinaryHeap<Entry>,
    incons: Vec<u32>,
    iteration: u32,
    expansions: usize,
    /// The heuristic: a 2D shortest-path distance from each cell to the start.
    to_start: Vec<f32>,
}

/// Scale of the 2D heuristic that keeps it admissible: an 8-connected grid path is up to
/// 8 % longer than a lattice curve through the same cells ((2,1) steps: √5 against 1 + √2).
const HEURISTIC_SCALE: f32 = 0.92;

/// Inflation of the first iteration, and the schedule down to 1.
pub const EPSILONS: [f64; 5] = [3.0, 2.0, 1.5, 1.2, 1.0];

impl AraStar {
    /// Prepares a search to `goal` (any heading there).
    pub fn new(lattice: Arc<Lattice>, map: Costmap, goal: Vec2) -> Result<Self, PlanError> {
        let goal = map
            .nearest_free(map.cell(goal), 10)
            .ok_or(PlanError::GoalBlocked)?;
        let n = (map.width as usize) * (map.height as usize) * HEADINGS;
        let mut search = Self {
            lattice,
            map,
            goal,
            g: vec![0.0; n],
            seen: vec![false; n],
            next: vec![NONE; n],
            prim: vec![0; n],
            closed: vec![0; n],
            open: BinaryHeap::new(),
            incons: Vec::new(),
            iteration: 0,
            expansions: 0,
            to_start: Vec::new(),
        };
        for h in 0..HEADINGS {
            let s = search.index(goal, h);
            search.g[s as usize] = 0.0;
            search.seen[s as usize] = true;
            search.open.push(Entry {
                f: 0.0,
                g: 0.0,
                state: s,
            });
        }
        Ok(search)
    }

    fn index(&self, c: (i32, i32), h: usize) -> u32 {
        ((c.1 * self.map.width + c.0) as u32) * HEADINGS as u32 + h as u32
    }

    fn unpack(&self, s: u32) -> ((i32, i32), usize) {
        let h = (s % HEADINGS as u32) as usize;
        let cell = (s / HEADINGS as u32) as i32;
        ((cell % self.map.width, cell / self.map.width), h)
    }

    fn g_of(&self, s: u32) -> f32 {
        if self.seen[s as usize] {
            self.g[s as usize]
        } else {
            f32::INFINITY
        }
    }

    /// The robot's state on the lattice, moved to the nearest free cell if it stands on an
    /// inflated obstacle.
    fn start_state(&self, start: Pose2) -> Result<u32, PlanError> {
        let c = self
            .map
            .nearest_free(self.map.cell(start.position()), 5)
            .ok_or(PlanError::StartBlocked)?;
        Ok(self.index(c, nearest_heading(start.yaw)))
    }

    /// Runs the anytime search from `start` until the optimal path is found or `budget` is
    /// spent; returns each improved solution. The first comes with ε = 3.
    pub fn search(&mut self, start: Pose2, budget: Duration) -> Result<Vec<Solution>, PlanError> {
        let began = Instant::now();
        let start_state = self.start_state(start)?;
        let start_cell = self.unpack(start_state).0;
        self.to_start = self.grid_distances(start_cell);
        if !self.to_start[(self.goal.1 * self.map.width + self.goal.0) as usize].is_finite() {
            return Err(PlanError::NoPath);
        }
        let mut solutions: Vec<Solution> = Vec::new();
        for (i, &eps) in EPSILONS.iter().enumerate() {
            if i > 0 {
                if began.elapsed() >= budget {
                    break;
                }
                // Move the inconsistent states back to OPEN and re-key it for the new ε.
                let mut states: Vec<u32> = self.open.drain().map(|e| e.state).collect();
                states.append(&mut self.incons);
                states.sort_unstable();
                states.dedup();
                for s in states {
                    let g = self.g_of(s);
                    self.open.push(Entry {
                        f: g + (eps as f32) * self.heuristic(s),
                        g,
                        state: s,
                    });
                }
            } else {
                let entries: Vec<Entry> = self.open.drain().collect();
                for e in entries {
                    self.open.push(Entry {
                        f: e.g + (eps as f32) * self.heuristic(e.state),
                        ..e
                    });
                }
            }
            self.iteration += 1;
            self.improve(start_state, eps as f32);
            let cost = self.g_of(start_state);
            if !cost.is_finite() {
                return Err(PlanError::NoPath);
            }
            let improved = solutions
                .last()
                .is_none_or(|last| f64::from(cost) < last.cost - 1e-6);
            if improved || eps <= 1.0 {
                let path = self.path_from_state(start_state).ok_or(PlanError::NoPath)?;
                solutions.push(Solution {
                    epsilon: eps,
                    cost: f64::from(cost),
                    path,
                    expansions: self.expansions,
                    elapsed: began.elapsed(),
                });
            }
        }
        Ok(solutions)
    }

    fn heuristic(&self, s: u32) -> f32 {
        let (c, _) = self.unpack(s);
        self.to_start[(c.1 * self.map.width + c.0) as usize]
    }

    /// Dijkstra over the 8-connected grid from `from`, weighted by the cell costs, scaled to
    /// stay below any lattice path: the search's heuristic, and a fast proof that no path
    /// exists when the goal is unreachable even without the turning limit.
    fn grid_distances(&self, from: (i32, i32)) -> Vec<f32> {
        let (w, h) = (self.map.width, self.map.height);
        let mut dist = vec![f32::INFINITY; (w * h) as usize];
        let mut heap = BinaryHeap::new();
        let res = self.map.resolution as f32 * HEURISTIC_SCALE;
        dist[(from.1 * w + from.0) as usize] = 0.0;
        heap.push(Entry {
            f: 0.0,
            g: 0.0,
            state: (from.1 * w + from.0) as u32,
        });
        let diagonal = std::f32::consts::SQRT_2;
        while let Some(Entry { f, state, .. }) = heap.pop() {
            if f > dist[state as usize] {
                continue;
            }
            let (x, y) = (state as i32 % w, state as i32 / w);
            let here = self.map.cost[state as usize];
            for (dx, dy, len) in [
                (1, 0, 1.0),
                (-1, 0, 1.0),
                (0, 1, 1.0),
                (0, -1, 1.0),
                (1, 1, diagonal),
                (1, -1, diagonal),
                (-1, 1, diagonal),
                (-1, -1, diagonal),
            ] {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w || ny >= h {
                    continue;
                }
                let n = (ny * w + nx) as usize;
                let c = self.map.cost[n];
                if !c.is_finite() {
                    continue;
                }
                let d = f + len * res * 0.5 * (here + c);
                if d < dist[n] {
                    dist[n] = d;
                    heap.push(Entry {
                        f: d,
                        g: 0.0,
                        state: n as u32,
                    });
                }
            }
        }
        dist
    }

    fn improve(&mut self, start_state: u32, eps: f32) {
        while let Some(top) = self.open.peek().copied() {
            if top.f >= self.g_of(start_state) {
                break;
            }
            self.open.pop();
            let s = top.state;
            if top.g > self.g_of(s) || self.closed[s as usize] == self.iteration {
                continue;
            }
            self.closed[s as usize] = self.iteration;
            self.expansions += 1;
            let g_s = self.g_of(s);
            let (cell, h) = self.unpack(s);
            let lattice = Arc::clone(&self.lattice);
            for &pi in &lattice.by_end[h] {
                let p = &lattice.primitives[pi as usize];
                let pred_cell = (cell.0 - p.dx, cell.1 - p.dy);
                let Some(cost) = self.edge_cost(pred_cell, pi) else {
                    continue;
                };
                let pred = self.index(pred_cell, p.start as usize);
                let g_new = g_s + cost;
                if g_new < self.g_of(pred) {
                    self.g[pred as usize] = g_new;
                    self.seen[pred as usize] = true;
                    self.next[pred as usize] = s;
                    self.prim[pred as usize] = pi;
                    if self.closed[pred as usize] == self.iteration {
                        self.incons.push(pred);
                    } else {
                        self.open.push(Entry {
                            f: g_new + eps * self.heuristic(pred),
                            g: g_new,
                            state: pred,
                        });
                    }
                }
            }
        }
    }

    /// The cost of primitive `pi` from `from`, or `None` where it hits an obstacle.
    fn edge_cost(&self, from: (i32, i32), pi: u16) -> Option<f32> {
        let p = &self.lattice.primitives[pi as usize];
        let here = self.map.at(from);
        if !here.is_finite() {
            return None;
        }
        if p.cells.is_empty() {
            return Some((p.base_cost as f32) * here);
        }
        let mut sum = 0.0f32;
        for &(dx, dy) in &p.cells {
            let c = self.map.at((from.0 + dx, from.1 + dy));
            if !c.is_finite() {
                return None;
            }
            sum += c;
        }
        Some((p.base_cost as f32) * sum / p.cells.len() as f32)
    }

    pub fn map(&self) -> &Costmap {
        &self.map
    }

    /// The goal cell's centre.
    pub fn goal(&self) -> Vec2 {
        self.map.centre(self.goal)
    }

    /// The path from `start` if the search has already reached its state with its current
    /// best cost; no search runs.
    pub fn path_from(&self, start: Pose2) -> Option<Vec<Pose2>> {
        let s = self.start_state(start).ok()?;
        if !self.g_of(s).is_finite() {
            return None;
        }
        self.path_from_state(s)
    }

    fn path_from_state(&self, mut s: u32) -> Option<Vec<Pose2>> {
        let mut poses = Vec::new();
        let limit = self.map.width as usize * self.map.height as usize;
        for _ in 0..limit {
            let (cell, _) = self.unpack(s);
            if cell == self.goal {
                let c = self.map.centre(cell);
                if poses.is_empty() {
                    poses.push(Pose2::new(c.x, c.y, 0.0));
                }
                return Some(poses);
            }
            let next = self.next[s as usize];
            if next == NONE {
                return None;
            }
            let p = &self.lattice.primitives[self.prim[s as usize] as usize];
            let origin = self.map.centre(cell);
            let skip = usize::from(!poses.is_empty());
            poses.extend(
                p.poses
                    .iter()
                    .skip(skip)
                    .map(|&(x, y, yaw)| Pose2::new(origin.x + x, origin.y + y, yaw)),
            );
            s = next;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open_map(w: i32, h: i32) -> Costmap {
        Costmap {
            origin: Vec2::new(0.0, 0.0),
            width: w,
            height: h,
            resolution: 0.2,
            cost: vec![1.0; (w * h) as usize],
        }
    }

    fn length(path: &[Pose2]) -> f64 {
        path.windows(2)
            .map(|w| w[0].position().distance(w[1].position()))
            .sum()
    }

    #[test]
    fn a_straight_run_is_found_and_is_optimal() {
        let lattice = Arc::new(Lattice::new(0.2, 0.4));
        let map = open_map(100, 40);
        let mut search =
            AraStar::new(lattice, map.clone(), Vec2::new(15.1, 4.1)).expect("goal free");
        let solutions = search
            .search(Pose2::new(1.1, 4.1, 0.0), Duration::from_secs(5))
            .expect("a path");
        let best = solutions.last().expect("a solution");
        assert_eq!(best.epsilon, 1.0);
        assert!((best.cost - 14.0).abs() < 0.3, "{}", best.cost);
        assert!(solutions.windows(2).all(|w| w[1].cost <= w[0].cost));
    }

    #[test]
    fn the_path_goes_around_a_wall_without_touching_it() {
        let lattice = Arc::new(Lattice::new(0.2, 0.4));
        let mut map = open_map(100, 100);
        // A wall across the direct line, with a gap at the top.
        for y in 0..80 {
            for x in 48..52 {
                map.cost[(y * 100 + x) as usize] = f32::INFINITY;
            }
        }
        let mut search =
            AraStar::new(lattice, map.clone(), Vec2::new(18.0, 4.0)).expect("goal free");
        let solutions = search
            .search(Pose2::new(2.0, 4.0, 0.0), Duration::from_secs(5))
            .expect("a path");
        let path = &solutions.last().expect("a solution").path;
        for p in path {
            assert!(
                map.at(map.cell(p.position())).is_finite(),
                "{p:?} is in the wall"
            );
        }
        assert!(path.iter().any(|p| p.y > 16.0), "it goes through the gap");
        assert!(length(path) > 30.0);
        let last = path.last().expect("poses");
        assert!(last.position().distance(Vec2::new(18.0, 4.0)) < 0.3);
    }

    #[test]
    fn the_search_is_reused_for_a_start_it_already_reached() {
        let lattice = Arc::new(Lattice::new(0.2, 0.4));
        let map = open_map(100, 40);
        let mut search =
            AraStar::new(lattice, map.clone(), Vec2::new(15.1, 4.1)).expect("goal free");
        let solutions = search
            .search(Pose2::new(1.1, 4.1, 0.0), Duration::from_secs(5))
            .expect("a path");
        // A point along the path: its cost-to-goal is known, so no new search is needed.
        let along = solutions.last().expect("a solution").path[40];
        let path = search.path_from(along).expect("reused");
        assert!(
            path.last()
                .expect("poses")
                .position()
                .distance(Vec2::new(15.1, 4.1))
                < 0.3
        );
    }

    #[test]
    fn an_enclosed_goal_has_no_path() {
        let lattice = Arc::new(Lattice::new(0.2, 0.4));
        let mut map = open_map(60, 60);
        for i in 20..40 {
            for (x, y) in [(i, 20), (i, 39), (20, i), (39, i)] {
                map.cost[(y * 60 + x) as usize] = f32::INFINITY;
            }
        }
        let mut search =
            AraStar::new(lattice, map.clone(), Vec2::new(6.0, 6.0)).expect("goal free");
        let result = search.search(Pose2::new(1.0, 1.0, 0.0), Duration::from_secs(5));
        assert!(matches!(result, Err(PlanError::NoPath)), "{result:?}");
    }
}
