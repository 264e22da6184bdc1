//! What the world looks like from the robot, for the things one phrase may mean: raw,
//! viewpoint-relative observations with no word's meaning in them. Features cross these with
//! the phrase's words, and the weights learn which observation a word asks for: that
//! "leftmost" wants the first from the left, "second … from the right" the second from the
//! right, "behind" the thing beyond the landmark nearest to it.
//!
//! The things compared are those of a candidate's class that agree with it on every
//! descriptive adjective of the phrase ("red", "full": an adjective some candidate's colour or
//! property beliefs carry), so "the leftmost red barrel" ranks the red barrels among
//! themselves. Ranks and offsets are observations, not choices: every candidate gets them,
//! and no rule says which rank a word picks.

use schemas::common::Vec2;

use super::keys::key;
use crate::semantics::world::GroundingWorld;

/// A world observation's key: its name and its bucket.
const fn observation(name: u64, bucket: u64) -> u64 {
    (name ^ bucket.wrapping_mul(0x9e37_79b9_7f4a_7c15)).rotate_left(17)
}

/// Ranks and counts are told apart up to this many; beyond, one bucket.
const RANK_BUCKETS: usize = 4;
/// Offsets normalised over the compared things, in this many bins.
const OFFSET_BINS: f64 = 5.0;

const LEFT_RANK: u64 = key("rank-from-left");
const RIGHT_RANK: u64 = key("rank-from-right");
const NEAR_RANK: u64 = key("rank-from-near");
const FAR_RANK: u64 = key("rank-from-far");
const CENTRE_RANK: u64 = key("rank-from-centre");
const LATERAL: u64 = key("lateral-offset");
const RANGE: u64 = key("range-offset");
const COMPARED: u64 = key("compared");
const LANDMARK_ITSELF: u64 = key("landmark-itself");
const LANDMARK_RANK: u64 = key("landmark-rank");
const LANDMARKS: u64 = key("landmarks");
const HALF_PLANE: u64 = key("half-plane");
const DOMINANT: u64 = key("dominant-axis");
const BETWEEN_ALONG: u64 = key("between-along");
const BETWEEN_ASIDE: u64 = key("between-aside-rank");

fn bucket(rank: usize) -> u64 {
    rank.min(RANK_BUCKETS) as u64
}

/// `value` in `lo..=hi` as one of [`OFFSET_BINS`] bins (the middle one when all are equal).
fn bin(value: f64, lo: f64, hi: f64) -> u64 {
    if hi - lo < 1e-9 {
        return (OFFSET_BINS / 2.0) as u64;
    }
    (((value - lo) / (hi - lo)) * OFFSET_BINS).clamp(0.0, OFFSET_BINS - 1.0) as u64
}

/// The observations of one candidate.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Placement {
    /// Of the candidate among the things it is compared with, from the robot.
    pub intrinsic: Vec<u64>,
    /// Of the candidate relative to the phrase's landmark(s).
    pub landmark: Vec<u64>,
}

/// Observations of `candidates` (world indices), each compared with those of `candidates`
/// in its group (`group[k]` for `candidates[k]`), and relative to `landmarks` (the things a
/// prepositional phrase expressed; with two, also as the ends of a segment, for "between").
pub fn placements(
    world: &GroundingWorld,
    candidates: &[usize],
    group: &[u64],
    landmarks: &[usize],
) -> Vec<Placement> {
    let local: Vec<Vec2> = candidates.iter().map(|&i| world.local(i)).collect();
    let range: Vec<f64> = candidates.iter().map(|&i| world.distance(i)).collect();
    let mut out = vec![Placement::default(); candidates.len()];
    for (k, p) in out.iter_mut().enumerate() {
        let peers: Vec<usize> = (0..candidates.len())
            .filter(|&j| group[j] == group[k])
            .collect();
        let n = peers.len();
        // Ties fall to world order, as everywhere an ordering is read.
        let before = |better: &dyn Fn(usize) -> bool| peers.iter().filter(|&&j| better(j)).count();
        let left = before(&|j| {
            local[j].y > local[k].y || (local[j].y == local[k].y && candidates[j] < candidates[k])
        });
        let near = before(&|j| {
            range[j] < range[k] || (range[j] == range[k] && candidates[j] < candidates[k])
        });
        let centre = (2.0 * left as f64 - (n as f64 - 1.0)).abs().round() as usize;
        let (ys, rs): (Vec<f64>, Vec<f64>) = peers.iter().map(|&j| (local[j].y, range[j])).unzip();
        let (y_lo, y_hi) = bounds(&ys);
        let (r_lo, r_hi) = bounds(&rs);
        p.intrinsic = vec![
            observation(LEFT_RANK, bucket(left)),
            observation(RIGHT_RANK, bucket(n - 1 - left)),
            observation(NEAR_RANK, bucket(near)),
            observation(FAR_RANK, bucket(n - 1 - near)),
            observation(CENTRE_RANK, bucket(centre)),
            // 0 is the left edge of the group.
            observation(LATERAL, bin(y_hi - local[k].y, 0.0, y_hi - y_lo)),
            observation(RANGE, bin(range[k], r_lo, r_hi)),
            observation(COMPARED, bucket(n - 1)),
        ];
        p.landmark = match landmarks {
            [] => Vec::new(),
            [a, b] => {
                let mut out = around(world, candidates, &peers, k, landmarks);
                out.extend(between(world, candidates, &peers, k, (*a, *b)));
                out
            }
            _ => around(world, candidates, &peers, k, landmarks),
        };
    }
    out
}

fn bounds(values: &[f64]) -> (f64, f64) {
    values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

/// Where candidate `k` lies from the landmarks (the things the prepositional phrase
/// expressed, one or several): its rank among its peers by distance to the nearest of them,
/// and, in a frame at that nearest landmark with the robot's axes (x away from the robot, y
/// to its left), which half-planes hold it, its rank by that distance among the peers each
/// holds, and the axis it lies mostly along; and how many landmarks there are.
fn around(
    world: &GroundingWorld,
    candidates: &[usize],
    peers: &[usize],
    k: usize,
    landmarks: &[usize],
) -> Vec<u64> {
    if landmarks.contains(&candidates[k]) {
        return vec![observation(LANDMARK_ITSELF, 1)];
    }
    let marks: Vec<Vec2> = landmarks.iter().map(|&l| world.local(l)).collect();
    // Offset from, and distance to, the nearest landmark.
    let nearest = |j: usize| {
        let p = world.local(candidates[j]);
        marks
            .iter()
            .map(|m| Vec2::new(p.x - m.x, p.y - m.y))
            .min_by(|a, b| a.x.hypot(a.y).total_cmp(&b.x.hypot(b.y)))
            .unwrap_or(Vec2::new(f64::INFINITY, f64::INFINITY))
    };
    let offsets: Vec<(usize, Vec2, f64)> = peers
        .iter()
        .copied()
        .filter(|&j| !landmarks.contains(&candidates[j]))
        .map(|j| {
            let d = nearest(j);
            (j, d, d.x.hypot(d.y))
        })
        .collect();
    let d = nearest(k);
    let dist = d.x.hypot(d.y);
    let rank_among = |keep: &dyn Fn(Vec2) -> bool| {
        offsets
            .iter()
            .filter(|(j, o, r)| {
                keep(*o) && (*r < dist || (*r == dist && candidates[*j] < candidates[k]))
            })
            .count()
    };
    let mut out = vec![
        observation(LANDMARK_ITSELF, 0),
        observation(LANDMARKS, bucket(landmarks.len() - 1)),
        observation(LANDMARK_RANK, bucket(rank_among(&|_| true))),
        observation(
            DOMINANT,
            u64::from(d.x.abs() >= d.y.abs()) * 2 + u64::from(d.x > 0.0),
        ),
    ];
    // Half-planes: beyond (x > 0), before (x < 0), left (y > 0), right (y < 0).
    let planes: [(u64, fn(Vec2) -> bool); 4] = [
        (0, |p| p.x > 0.0),
        (1, |p| p.x < 0.0),
        (2, |p| p.y > 0.0),
        (3, |p| p.y < 0.0),
    ];
    for (plane, inside) in planes {
        let rank = if inside(d) {
            1 + bucket(rank_among(&|p| inside(p)))
        } else {
            0
        };
        out.push(observation(HALF_PLANE ^ plane, rank));
    }
    out
}

/// Where candidate `k` lies from two landmarks: how far along the segment between them (in
/// bins, outside it at either end), and its rank among its peers by distance from the segment.
fn between(
    world: &GroundingWorld,
    candidates: &[usize],
    peers: &[usize],
    k: usize,
    (a, b): (usize, usize),
) -> Vec<u64> {
    if candidates[k] == a || candidates[k] == b {
        return vec![observation(LANDMARK_ITSELF, 1)];
    }
    let (pa, pb) = (world.things[a].position, world.things[b].position);
    let axis = Vec2::new(pb.x - pa.x, pb.y - pa.y);
    let length2 = (axis.x * axis.x + axis.y * axis.y).max(1e-9);
    let project = |j: usize| {
        let p = world.things[candidates[j]].position;
        let v = Vec2::new(p.x - pa.x, p.y - pa.y);
        let t = (v.x * axis.x + v.y * axis.y) / length2;
        let aside = (v.x * axis.y - v.y * axis.x).abs() / length2.sqrt();
        (t, aside)
    };
    let (t, aside) = project(k);
    let along = if t < 0.0 {
        0
    } else if t > 1.0 {
        6
    } else {
        1 + bin(t, 0.0, 1.0)
    };
    let closer = peers
        .iter()
        .filter(|&&j| candidates[j] != a && candidates[j] != b)
        .filter(|&&j| {
            let (tj, sj) = project(j);
            (0.0..=1.0).contains(&tj) && sj < aside
        })
        .count();
    vec![
        observation(LANDMARK_ITSELF, 0),
        observation(BETWEEN_ALONG, along),
        observation(BETWEEN_ASIDE, bucket(closer)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::semantics::world::Thing;
    use schemas::common::Pose2;
    use schemas::world::Category;

    fn world(points: &[(f64, f64)]) -> GroundingWorld {
        GroundingWorld {
            viewpoint: Pose2::default(),
            things: points
                .iter()
                .enumerate()
                .map(|(i, &(x, y))| Thing {
                    id: format!("t{i}"),
                    class: "barrel".into(),
                    category: Category::Object,
                    position: Vec2::new(x, y),
                    label: None,
                    color: None,
                    subtype: None,
                    properties: Default::default(),
                })
                .collect(),
            speaker: "operator".into(),
            robot: "husky".into(),
        }
    }

    #[test]
    fn ranks_are_counted_from_each_side_within_a_group() {
        // Robot at the origin looking along +x: larger y is further left.
        let w = world(&[(5.0, 2.0), (6.0, 0.0), (7.0, -2.0), (3.0, -1.0)]);
        let all = [0, 1, 2, 3];
        let one_group = placements(&w, &all, &[0; 4], &[]);
        assert!(one_group[0].intrinsic.contains(&observation(LEFT_RANK, 0)));
        assert!(one_group[2].intrinsic.contains(&observation(RIGHT_RANK, 0)));
        assert!(one_group[3].intrinsic.contains(&observation(NEAR_RANK, 0)));
        assert!(one_group[2].intrinsic.contains(&observation(FAR_RANK, 0)));
        assert!(one_group[1].intrinsic.contains(&observation(LEFT_RANK, 1)));
        // Split into two groups, thing 3 is the leftmost of its own.
        let two = placements(&w, &all, &[0, 0, 1, 1], &[]);
        assert!(two[3].intrinsic.contains(&observation(LEFT_RANK, 0)));
        assert!(two[2].intrinsic.contains(&observation(RIGHT_RANK, 0)));
        assert!(two[2].intrinsic.contains(&observation(COMPARED, 1)));
    }

    #[test]
    fn a_landmark_frame_has_the_robot_s_axes() {
        // Landmark at (5, 0); thing 1 beyond it, thing 2 before it, thing 3 to its left.
        let w = world(&[(5.0, 0.0), (8.0, 0.5), (2.0, -0.2), (5.5, 4.0)]);
        let p = placements(&w, &[0, 1, 2, 3], &[0; 4], &[0]);
        assert_eq!(p[0].landmark, [observation(LANDMARK_ITSELF, 1)]);
        assert!(p[1].landmark.contains(&observation(LANDMARK_RANK, 1)));
        assert!(p[2].landmark.contains(&observation(LANDMARK_RANK, 0)));
        let beyond = |k: usize| p[k].landmark.contains(&observation(HALF_PLANE, 1));
        assert!(beyond(1) && !beyond(2) && !beyond(3));
        let before = |k: usize| p[k].landmark.contains(&observation(HALF_PLANE ^ 1, 1));
        assert!(before(2) && !before(1));
        // Of the things to the landmark's left (1 and 3), 1 is nearer to it.
        assert!(p[1].landmark.contains(&observation(HALF_PLANE ^ 2, 1)));
        assert!(p[3].landmark.contains(&observation(HALF_PLANE ^ 2, 2)));
        assert!(p[2].landmark.contains(&observation(HALF_PLANE ^ 2, 0)));
    }

    #[test]
    fn with_several_landmarks_each_candidate_is_placed_from_its_nearest() {
        // Landmarks 0 and 1; thing 2 is just beyond 1, thing 3 far beyond 0.
        let w = world(&[(5.0, 0.0), (5.0, 10.0), (6.0, 10.0), (12.0, 0.0)]);
        let p = placements(&w, &[0, 1, 2, 3], &[0; 4], &[0, 1]);
        assert!(p[2].landmark.contains(&observation(LANDMARK_RANK, 0)));
        assert!(p[3].landmark.contains(&observation(LANDMARK_RANK, 1)));
        assert!(p[2].landmark.contains(&observation(HALF_PLANE, 1)));
        assert!(p[3].landmark.contains(&observation(LANDMARKS, 1)));
    }

    #[test]
    fn between_two_landmarks_is_along_the_segment_joining_them() {
        let w = world(&[(0.0, 5.0), (10.0, 5.0), (5.0, 5.5), (5.0, 9.0), (15.0, 5.0)]);
        let p = placements(&w, &[0, 1, 2, 3, 4], &[0; 5], &[0, 1]);
        assert!(p[2].landmark.contains(&observation(BETWEEN_ASIDE, 0)));
        assert!(p[3].landmark.contains(&observation(BETWEEN_ASIDE, 1)));
        assert!(p[4].landmark.contains(&observation(BETWEEN_ALONG, 6)));
    }
}
