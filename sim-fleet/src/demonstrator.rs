//! A scripted demonstrator of covert driving (paper §3.3.3): for each pair of places it
//! plans a route that keeps to the road's edge, where a vehicle is least exposed (cheap within
//! 0.8 m of the edge, dearer towards the middle, dearest on open grass), drives it in the simulator with
//! the platform's kinematics, and records the true path. The learned covert planner of the
//! robot agent is trained on these recordings; it never sees this cost.

use std::collections::BinaryHeap;

use schemas::common::{Pose2, Twist2, Vec2};
use schemas::world::{Geometry, WorldObject};
use serde::{Deserialize, Serialize};

use crate::world::SimWorld;
use scenario::Scenario;

/// Recorded demonstrations with the map they were made in.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Demonstrations {
    pub scenario: String,
    /// What the world model knows of the scenario: regions and known objects.
    pub objects: Vec<WorldObject>,
    pub demos: Vec<Demo>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Demo {
    pub start: Vec2,
    pub goal: Vec2,
    /// True positions every ~0.5 m as the robot drove.
    pub path: Vec<Vec2>,
}

#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("the scenario has no robot to demonstrate with")]
    NoRobot,
    #[error("no route from {0:?} to {1:?} in the scenario")]
    NoRoute(Vec2, Vec2),
    #[error("the demonstrator did not reach {0:?} within the time limit")]
    DidNotArrive(Vec2),
}

const CELL: f64 = 0.5;

/// Whether `p` is inside `poly`, by parry2d as the simulator's collisions decide it.
fn inside(poly: &[Vec2], p: Vec2) -> bool {
    let outline: Vec<parry2d::math::Vector> = poly
        .iter()
        .map(|q| parry2d::math::Vector::new(q.x as f32, q.y as f32))
        .collect();
    parry2d::utils::point_in_poly2d(parry2d::math::Vector::new(p.x as f32, p.y as f32), &outline)
}

fn edge_distance(poly: &[Vec2], p: Vec2) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let len2 = (dx * dx + dy * dy).max(1e-12);
            let t = (((p.x - a.x) * dx + (p.y - a.y) * dy) / len2).clamp(0.0, 1.0);
            p.distance(Vec2::new(a.x + t * dx, a.y + t * dy))
        })
        .fold(f64::INFINITY, f64::min)
}

/// The demonstrator's own idea of exposure per metre at `p`; `None` where it cannot drive.
fn exposure(objects: &[WorldObject], p: Vec2) -> Option<f64> {
    let mut road_edge: Option<f64> = None;
    let mut on_grass = false;
    for o in objects {
        let Geometry::Polygon(poly) = &o.geometry else {
            if let Geometry::Box { length, width } = o.geometry
                && o.pose.position().distance(p) < length.max(width) / 2.0 + 1.0
            {
                return None;
            }
            continue;
        };
        if !inside(poly, p) {
            continue;
        }
        match o.object_type.as_str() {
            "building" => return None,
            "road" => {
                let d = edge_distance(poly, p);
                road_edge = Some(road_edge.map_or(d, |e: f64| e.max(d)));
            }
            "grass" => on_grass = true,
            _ => {}
        }
    }
    Some(match (road_edge, on_grass) {
        (Some(d), _) if d <= 0.8 => 1.0,
        (Some(d), _) if d <= 1.4 => 3.0,
        (Some(_), _) => 5.0,
        (None, _) => 10.0,
    })
}

#[derive(PartialEq)]
struct Open(f64, usize);
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.0.total_cmp(&self.0)
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// The least exposed route on a 0.5 m grid (Dijkstra, 8-connected).
fn route(objects: &[WorldObject], start: Vec2, goal: Vec2) -> Option<Vec<Vec2>> {
    let (lo, hi) = objects
        .iter()
        .filter_map(|o| match &o.geometry {
            Geometry::Polygon(p) => Some(p.clone()),
            _ => None,
        })
        .flatten()
        .chain([start, goal])
        .fold(
            (Vec2::new(f64::MAX, f64::MAX), Vec2::new(f64::MIN, f64::MIN)),
            |(lo, hi), p| {
                (
                    Vec2::new(lo.x.min(p.x), lo.y.min(p.y)),
                    Vec2::new(hi.x.max(p.x), hi.y.max(p.y)),
                )
            },
        );
    let w = ((hi.x - lo.x) / CELL).ceil() as usize + 1;
    let h = ((hi.y - lo.y) / CELL).ceil() as usize + 1;
    let centre = |i: usize| Vec2::new(lo.x + (i % w) as f64 * CELL, lo.y + (i / w) as f64 * CELL);
    let index = |p: Vec2| {
        let x = ((p.x - lo.x) / CELL).round() as usize;
        let y = ((p.y - lo.y) / CELL).round() as usize;
        (x.min(w - 1), y.min(h - 1))
    };
    let cost: Vec<Option<f64>> = (0..w * h).map(|i| exposure(objects, centre(i))).collect();
    let (sx, sy) = index(start);
    let (gx, gy) = index(goal);
    let (s, g) = (sy * w + sx, gy * w + gx);
    let mut dist = vec![f64::INFINITY; w * h];
    let mut prev = vec![usize::MAX; w * h];
    let mut open = BinaryHeap::new();
    dist[s] = 0.0;
    open.push(Open(0.0, s));
    while let Some(Open(d, i)) = open.pop() {
        if i == g {
            break;
        }
        if d > dist[i] {
            continue;
        }
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        for (dx, dy) in [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ] {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                continue;
            }
            let n = ny as usize * w + nx as usize;
            let Some(c) = cost[n] else { continue };
            let len = if dx != 0 && dy != 0 {
                CELL * std::f64::consts::SQRT_2
            } else {
                CELL
            };
            let nd = d + c * len;
            if nd < dist[n] {
                dist[n] = nd;
                prev[n] = i;
                open.push(Open(nd, n));
            }
        }
    }
    if !dist[g].is_finite() {
        return None;
    }
    let mut path = vec![centre(g)];
    let mut i = g;
    while i != s {
        i = prev[i];
        path.push(centre(i));
    }
    path.reverse();
    Some(path)
}

/// Drives `path` with the first robot's platform in a copy of the scenario's world and
/// records where it really went.
fn drive(scenario: &Scenario, path: &[Vec2]) -> Result<Vec<Vec2>, DemoError> {
    let mut world = SimWorld::new(scenario);
    let (Some(first), Some(goal)) = (path.first().copied(), path.last().copied()) else {
        return Ok(vec![]);
    };
    let name = world.robots.first().ok_or(DemoError::NoRobot)?.name.clone();
    let heading = path
        .get(3)
        .map_or(0.0, |p| (p.y - first.y).atan2(p.x - first.x));
    if let Some(r) = world.robot_mut(&name) {
        r.pose = Pose2::new(first.x, first.y, heading);
    }
    // The obstacles of the scenario stay; the demonstrator's route already avoids them.
    let mut recorded = vec![first];
    let mut target = 0;
    for _ in 0..20_000 {
        let Some(robot) = world.robots.first() else {
            break;
        };
        let pose = robot.pose;
        if pose.position().distance(goal) < 0.5 {
            recorded.push(pose.position());
            return Ok(recorded);
        }
        while target + 1 < path.len() && path[target].distance(pose.position()) < 1.5 {
            target += 1;
        }
        let local = pose.to_local(path[target]);
        let bearing = local.y.atan2(local.x);
        let limits = robot.limits;
        let twist = Twist2 {
            v: if bearing.abs() > 0.8 {
                0.0
            } else {
                limits.max_speed * 0.6
            },
            // `atan2` already gives (-π, π]: no wrapping needed.
            w: (2.0 * bearing).clamp(-limits.max_turn_rate, limits.max_turn_rate),
        };
        world.command(&name, twist);
        world.step(50);
        if let (Some(last), Some(now)) = (recorded.last(), world.robots.first())
            && last.distance(now.pose.position()) >= 0.5
        {
            recorded.push(now.pose.position());
        }
    }
    Err(DemoError::DidNotArrive(goal))
}

/// Demonstrations between every pair of `places`, recorded in `scenario`.
pub fn demonstrate(
    scenario: &Scenario,
    places: &[(Vec2, Vec2)],
) -> Result<Demonstrations, DemoError> {
    let objects = scenario.map_knowledge();
    let mut demos = Vec::new();
    for &(start, goal) in places {
        let path = route(&objects, start, goal).ok_or(DemoError::NoRoute(start, goal))?;
        let driven = drive(scenario, &path)?;
        demos.push(Demo {
            start,
            goal,
            path: driven,
        });
    }
    Ok(Demonstrations {
        scenario: scenario.name.clone(),
        objects,
        demos,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demonstrations_keep_to_the_road_edge() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/covert.toml");
        let scenario = Scenario::load(std::path::Path::new(path)).expect("shipped scenario");
        let demos = demonstrate(&scenario, &[(Vec2::new(0.0, 0.0), Vec2::new(30.0, 25.0))])
            .expect("demonstrated");
        let demo = &demos.demos[0];
        assert!(demo.path.len() > 40);
        assert!(
            demo.path
                .last()
                .expect("path")
                .distance(Vec2::new(30.0, 25.0))
                < 1.0
        );
        let roads: Vec<&Vec<Vec2>> = demos
            .objects
            .iter()
            .filter(|o| o.object_type == "road")
            .filter_map(|o| match &o.geometry {
                Geometry::Polygon(p) => Some(p),
                _ => None,
            })
            .collect();
        // Away from the ends, the driven path keeps within 1.5 m of a road's edge (cutting
        // the inside of the bend a little, as a driver does).
        for p in &demo.path[4..demo.path.len() - 4] {
            let near_edge = roads.iter().any(|r| edge_distance(r, *p) <= 1.5);
            assert!(near_edge, "{p:?} is away from the road edge");
        }
    }
}
