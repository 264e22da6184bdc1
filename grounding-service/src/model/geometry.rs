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
/// Two things closer than this (metres) along the robot's lateral axis, or in distance from
/// it, are level: neither is the nearer or the more to the left, so both get the same rank.
/// An operator could not tell them apart that way, and a rank that fell to world order would
/// let a question call one of two equally far things "the nearest".
const LEVEL: f64 = 0.1;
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

/// A half-plane of a landmark's frame: its number and whether an offset lies in it.
type HalfPlane = (u64, fn(Vec2) -> bool);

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
        // Things level with each other share a rank (see [`LEVEL`]).
        let before = |better: &dyn Fn(usize) -> bool| peers.iter().filter(|&&j| better(j)).count();
        let left = before(&|j| local[j].y > local[k].y + LEVEL);
        let right = before(&|j| local[j].y < local[k].y - LEVEL);
        let near = before(&|j| range[j] < range[k] - LEVEL);
        let far = before(&|j| range[j] > range[k] + LEVEL);
        let centre = left.abs_diff(right);
        let (ys, rs): (Vec<f64>, Vec<f64>) = peers.iter().map(|&j| (local[j].y, range[j])).unzip();
        let (y_lo, y_hi) = bounds(&ys);
        let (r_lo, r_hi) = bounds(&rs);
        p.intrinsic = vec![
            observation(LEFT_RANK, bucket(left)),
            observation(RIGHT_RANK, bucket(right)),
            observation(NEAR_RANK, bucket(near)),
            observation(FAR_RANK, bucket(far)),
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
            .filter(|(_, o, r)| keep(*o) && *r < dist - LEVEL)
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
    let planes: [HalfPlane; 4] = [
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
            (0.0..=1.0).contains(&tj) && sj < aside - LEVEL
        })
        .count();
    vec![
        observation(LANDMARK_ITSELF, 0),
        observation(BETWEEN_ALONG, along),
        observation(BETWEEN_ASIDE, bucket(closer)),
    ]
}

/// One observation a feature can cross a word with, named for people (`model::explain`).
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// "2nd from the left", "beyond the landmark, 1st by distance".
    pub name: String,
    pub key: u64,
    /// Observed relative to a landmark (crossed with the landmark phrase's words) rather
    /// than among the compared things.
    pub of_landmark: bool,
}

fn nth(rank: u64) -> String {
    match rank {
        0 => "1st".into(),
        1 => "2nd".into(),
        2 => "3rd".into(),
        r if r as usize >= RANK_BUCKETS => format!("{}th or later", r + 1),
        r => format!("{}th", r + 1),
    }
}

/// Every observation [`placements`] can make, with a name.
pub fn catalogue() -> Vec<Observation> {
    let mut out = Vec::new();
    let mut push = |name: String, key: u64, of_landmark: bool| {
        out.push(Observation {
            name,
            key,
            of_landmark,
        })
    };
    let ranks = 0..=RANK_BUCKETS as u64;
    for r in ranks.clone() {
        push(
            format!("{} from the left", nth(r)),
            observation(LEFT_RANK, r),
            false,
        );
        push(
            format!("{} from the right", nth(r)),
            observation(RIGHT_RANK, r),
            false,
        );
        push(
            format!("{} nearest", nth(r)),
            observation(NEAR_RANK, r),
            false,
        );
        push(
            format!("{} farthest", nth(r)),
            observation(FAR_RANK, r),
            false,
        );
        push(
            format!("{} from the centre", nth(r)),
            observation(CENTRE_RANK, r),
            false,
        );
        push(
            format!("compared with {r} others"),
            observation(COMPARED, r),
            false,
        );
    }
    for b in 0..OFFSET_BINS as u64 {
        push(
            format!("lateral fifth {} (1 = left edge)", b + 1),
            observation(LATERAL, b),
            false,
        );
        push(
            format!("range fifth {} (1 = nearest)", b + 1),
            observation(RANGE, b),
            false,
        );
    }
    push(
        "is the landmark".into(),
        observation(LANDMARK_ITSELF, 1),
        true,
    );
    push(
        "is not the landmark".into(),
        observation(LANDMARK_ITSELF, 0),
        true,
    );
    for r in ranks.clone() {
        push(
            format!("{} nearest the landmark", nth(r)),
            observation(LANDMARK_RANK, r),
            true,
        );
        push(
            format!("{} landmarks", r + 1),
            observation(LANDMARKS, r),
            true,
        );
    }
    let axes = [
        "mostly beside the landmark, on the robot's side",
        "mostly beside the landmark, beyond it",
        "mostly on the robot's side of the landmark",
        "mostly beyond the landmark",
    ];
    for (d, name) in axes.iter().enumerate() {
        push((*name).into(), observation(DOMINANT, d as u64), true);
    }
    let planes = [
        "beyond the landmark",
        "on the robot's side of the landmark",
        "left of the landmark",
        "right of the landmark",
    ];
    for (plane, name) in planes.iter().enumerate() {
        push(
            format!("not {name}"),
            observation(HALF_PLANE ^ plane as u64, 0),
            true,
        );
        for r in ranks.clone() {
            push(
                format!("{name}, {} by distance", nth(r)),
                observation(HALF_PLANE ^ plane as u64, 1 + r),
                true,
            );
        }
    }
    push(
        "before the first landmark".into(),
        observation(BETWEEN_ALONG, 0),
        true,
    );
    for b in 0..OFFSET_BINS as u64 {
        push(
            format!("between the landmarks, fifth {} along", b + 1),
            observation(BETWEEN_ALONG, 1 + b),
            true,
        );
    }
    push(
        "past the second landmark".into(),
        observation(BETWEEN_ALONG, 6),
        true,
    );
    for r in ranks {
        push(
            format!("{} closest to the segment between the landmarks", nth(r)),
            observation(BETWEEN_ASIDE, r),
            true,
        );
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_catalogue_names_every_observation_placements_make() {
        let names: std::collections::HashMap<u64, String> =
            catalogue().into_iter().map(|o| (o.key, o.name)).collect();
        let w = world(&[(2.0, 1.0), (3.0, -1.0), (5.0, 0.0), (4.0, 2.0)]);
        let all = [0, 1, 2, 3];
        for landmarks in [&[][..], &[2][..], &[2, 3][..]] {
            for p in placements(&w, &all, &[0; 4], landmarks) {
                for k in p.intrinsic.iter().chain(&p.landmark) {
                    assert!(names.contains_key(k), "an observation without a name");
                }
            }
        }
        assert_eq!(
            names.len(),
            catalogue().len(),
            "two observations share a key"
        );
    }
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

    /// Two things equally far away are both the nearest and both the farthest; two level
    /// across the robot's view are both the leftmost. No world order breaks the tie.
    #[test]
    fn things_level_with_each_other_share_a_rank() {
        let w = world(&[(6.0, 2.0), (6.0, -2.0), (3.0, 2.05)]);
        let p = placements(&w, &[0, 1, 2], &[0; 3], &[]);
        let has =
            |k: usize, name: u64, rank: u64| p[k].intrinsic.contains(&observation(name, rank));
        assert!(has(0, FAR_RANK, 0) && has(1, FAR_RANK, 0));
        assert!(has(0, NEAR_RANK, 1) && has(1, NEAR_RANK, 1));
        assert!(has(0, LEFT_RANK, 0) && has(2, LEFT_RANK, 0));
        assert!(has(1, LEFT_RANK, 2) && has(1, RIGHT_RANK, 0));
        // 15 cm apart is no longer level.
        let w = world(&[(6.0, 2.0), (6.15, -2.0)]);
        let p = placements(&w, &[0, 1], &[0; 2], &[]);
        assert!(p[0].intrinsic.contains(&observation(NEAR_RANK, 0)));
        assert!(p[1].intrinsic.contains(&observation(NEAR_RANK, 1)));
    }

    #[test]
    fn a_landmark_frame_has_the_robot_s_axes() {
        // Landmark at (5, 0); thing 1 beyond it, thing 2 before it, thing 3 to its left.
        let w = world(&[(5.0, 0.0), (8.0, 0.5), (2.5, -0.2), (5.5, 4.0)]);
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
