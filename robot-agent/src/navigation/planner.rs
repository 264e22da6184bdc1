//! Grid path planning for follow-me: A* over the occupancy grid (8-connected), then
//! shortcutting along free straight lines. A followed person keeps moving, so follow-me
//! replans a short way every tick, and this is fast enough for that; every other goal is
//! planned on the state lattice by [`crate::navigation::arastar`], which takes the robot's heading and
//! curvature limit into account. [`PlanError`] is the planners' shared reason for no path.

use schemas::common::Vec2;

use crate::navigation::grid::{Cell, Grid, RESOLUTION};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("I am boxed in: there is no free space around me")]
    StartBlocked,
    #[error("there is no free space near the goal")]
    GoalBlocked,
    #[error("there is no way there around the obstacles")]
    NoPath,
}

/// A path from `start` to `goal`, as waypoints in the map frame (first is `start`).
pub fn plan(grid: &Grid, start: Vec2, goal: Vec2) -> Result<Vec<Vec2>, PlanError> {
    // A robot that was nudged against an inflated obstacle starts from the nearest free cell.
    let s = grid
        .nearest_free(grid.cell(start), 5)
        .ok_or(PlanError::StartBlocked)?;
    let g = grid
        .nearest_free(grid.cell(goal), 10)
        .ok_or(PlanError::GoalBlocked)?;
    let octile = |c: &Cell| {
        let (dx, dy) = ((c.0 - g.0).unsigned_abs(), (c.1 - g.1).unsigned_abs());
        10 * dx.max(dy) + 4 * dx.min(dy)
    };
    let successors = |c: &Cell| {
        let c = *c;
        let mut next = Vec::with_capacity(8);
        for (dx, dy, cost) in [
            (1, 0, 10),
            (-1, 0, 10),
            (0, 1, 10),
            (0, -1, 10),
            (1, 1, 14),
            (1, -1, 14),
            (-1, 1, 14),
            (-1, -1, 14),
        ] {
            let n = (c.0 + dx, c.1 + dy);
            // No corner cutting: a diagonal move needs both side cells free.
            let diagonal_ok = dx == 0
                || dy == 0
                || (grid.is_free((c.0 + dx, c.1)) && grid.is_free((c.0, c.1 + dy)));
            if grid.is_free(n) && diagonal_ok {
                next.push((n, cost));
            }
        }
        next
    };
    let (cells, _) = pathfinding::prelude::astar(&s, successors, octile, |c| *c == g)
        .ok_or(PlanError::NoPath)?;
    let mut points: Vec<Vec2> = cells.iter().map(|&c| grid.centre(c)).collect();
    if let Some(first) = points.first_mut()
        && start.distance(*first) < 2.0 * RESOLUTION
    {
        *first = start;
    }
    if let Some(last) = points.last_mut()
        && goal.distance(*last) < RESOLUTION
        && grid.is_free(grid.cell(goal))
    {
        *last = goal;
    }
    Ok(shortcut(grid, &points))
}

/// Drops every waypoint that a free straight line can skip.
fn shortcut(grid: &Grid, points: &[Vec2]) -> Vec<Vec2> {
    let Some(&first) = points.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < points.len() {
        let mut j = points.len() - 1;
        while j > i + 1 && !grid.line_free(points[i], points[j]) {
            j -= 1;
        }
        out.push(points[j]);
        i = j;
    }
    out
}

/// Total length of a path, metres.
pub fn length(path: &[Vec2]) -> f64 {
    path.windows(2).map(|w| w[0].distance(w[1])).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::grid::tests::barrel;

    #[test]
    fn a_straight_run_is_one_segment() {
        let grid = Grid::build(&[], None, 0.5, &[Vec2::new(0.0, 0.0), Vec2::new(8.0, 0.0)]);
        let path = plan(&grid, Vec2::new(0.0, 0.0), Vec2::new(8.0, 0.0)).expect("free");
        assert_eq!(path.len(), 2);
        assert!((length(&path) - 8.0).abs() < 0.3);
    }

    #[test]
    fn the_path_goes_around_an_obstacle_with_clearance() {
        let b = barrel(4.0, 0.0);
        let grid = Grid::build(
            std::slice::from_ref(&b),
            None,
            0.55,
            &[Vec2::new(0.0, 0.0), Vec2::new(8.0, 0.0)],
        );
        let path = plan(&grid, Vec2::new(0.0, 0.0), Vec2::new(8.0, 0.0)).expect("way around");
        assert!(path.len() >= 3, "{path:?}");
        for w in path.windows(2) {
            assert!(grid.line_free(w[0], w[1]));
        }
        assert!(length(&path) < 10.0);
    }

    #[test]
    fn an_enclosed_goal_has_no_path() {
        let wall: Vec<_> = (-10..=10)
            .flat_map(|i| {
                let t = i as f64 * 0.5;
                [
                    barrel(5.0 + t, 5.0),
                    barrel(5.0 + t, -5.0),
                    barrel(0.0, t),
                    barrel(10.0, t),
                ]
            })
            .collect();
        let grid = Grid::build(&wall, None, 0.5, &[Vec2::new(-3.0, 0.0)]);
        assert_eq!(
            plan(&grid, Vec2::new(-3.0, 0.0), Vec2::new(5.0, 0.0)),
            Err(PlanError::NoPath)
        );
    }
}
