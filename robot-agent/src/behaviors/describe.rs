//! Scene description (paper §3.3.6): what the robot sees now, in one sentence, from its
//! recent camera frames: counts, colours, sizes that stand out, directions and closeness.

use schemas::common::{Pose2, Vec2};
use schemas::sim::Detections;

/// Within this distance two detections of one class in the recent frames are one object, m.
const SAME_OBJECT: f64 = 0.8;
/// Two objects this close are "next to" each other, m.
const NEXT_TO: f64 = 1.5;

/// One object in view, merged over the recent frames.
#[derive(Debug, Clone)]
struct Seen {
    class: String,
    color: Option<String>,
    position: Vec2,
    bearing: f64,
    area: Option<f64>,
}

/// The objects of the recent frames, each once: detections of one class within
/// [`SAME_OBJECT`] of each other are one object, so an object missed in one frame is kept and
/// none is counted twice.
fn objects_in_view(frames: &[Detections], pose: Pose2) -> Vec<Seen> {
    let mut seen: Vec<(Seen, usize)> = Vec::new();
    for frame in frames {
        for d in &frame.detections {
            let class = if d.is_person {
                "person".to_string()
            } else {
                d.object_type.clone()
            };
            if let Some((s, n)) = seen
                .iter_mut()
                .find(|(s, _)| s.class == class && s.position.distance(d.position) <= SAME_OBJECT)
            {
                // Average positions: the newest frames refine the estimate.
                let k = *n as f64;
                s.position = Vec2::new(
                    (s.position.x * k + d.position.x) / (k + 1.0),
                    (s.position.y * k + d.position.y) / (k + 1.0),
                );
                *n += 1;
                continue;
            }
            let local = pose.to_local(d.position);
            seen.push((
                Seen {
                    class,
                    color: d.color.clone(),
                    position: d.position,
                    bearing: local.y.atan2(local.x),
                    area: d.size.map(|s| s.x * s.y),
                },
                1,
            ));
        }
    }
    seen.into_iter()
        .map(|(mut s, _)| {
            let local = pose.to_local(s.position);
            s.bearing = local.y.atan2(local.x);
            s
        })
        .collect()
}

/// Describes what the camera saw in the recent frames: per class the count, a shared colour,
/// where they are ("on my left", "ahead"), a size when it stands out, and for a lone object
/// the lone object of another class right next to it. Every noun names objects in view.
pub fn describe(frames: &[Detections], pose: Pose2) -> String {
    let objects = objects_in_view(frames, pose);
    if objects.is_empty() {
        return "I don't see anything I recognise.".into();
    }
    // Classes in order of their nearest member's bearing, left to right.
    let mut classes: Vec<String> = Vec::new();
    let mut sorted = objects.clone();
    sorted.sort_by(|a, b| b.bearing.total_cmp(&a.bearing));
    for o in &sorted {
        if !classes.contains(&o.class) {
            classes.push(o.class.clone());
        }
    }
    // Each part with its direction, so a direction all parts share is said once.
    let mut parts: Vec<(String, Option<&str>)> = Vec::new();
    let mut mentioned_next_to: Vec<String> = Vec::new();
    for class in &classes {
        if mentioned_next_to.contains(class) {
            continue;
        }
        let group: Vec<&Seen> = objects.iter().filter(|o| &o.class == class).collect();
        let word = class.replace('-', " ");
        let color = group[0]
            .color
            .clone()
            .filter(|c| group.iter().all(|o| o.color.as_deref() == Some(c.as_str())));
        let size = size_word(class, &group);
        let adjectives: String = [size, color.as_deref()]
            .iter()
            .flatten()
            .map(|a| format!("{a} "))
            .collect();
        let directions: Vec<&str> = group.iter().map(|o| direction(o.bearing)).collect();
        let same_direction = directions.iter().all(|d| *d == directions[0]);
        if group.len() == 1 {
            let o = group[0];
            let noun = format!("{adjectives}{word}");
            let mut text = format!("{} {noun}", article(&noun));
            // A lone object of another class right beside it.
            if let Some(other) = objects.iter().find(|p| {
                p.class != o.class
                    && !mentioned_next_to.contains(&p.class)
                    && objects.iter().filter(|q| q.class == p.class).count() == 1
                    && p.position.distance(o.position) <= NEXT_TO
                    && !parts
                        .iter()
                        .any(|(t, _)| t.contains(&p.class.replace('-', " ")))
            }) {
                let other_word = other.class.replace('-', " ");
                text = format!(
                    "{} {noun} next to {} {other_word}",
                    article(&noun),
                    article(&other_word)
                );
                mentioned_next_to.push(other.class.clone());
            }
            parts.push((text, Some(directions[0])));
        } else if same_direction {
            parts.push((
                format!("{} {adjectives}{}", number(group.len()), plural(&word)),
                Some(directions[0]),
            ));
        } else {
            let mut where_: Vec<String> = Vec::new();
            for d in ["on my left", "ahead", "on my right"] {
                let n = directions.iter().filter(|x| **x == d).count();
                if n > 0 {
                    where_.push(format!("{} {d}", number(n)));
                }
            }
            parts.push((
                format!(
                    "{} {adjectives}{} ({})",
                    number(group.len()),
                    plural(&word),
                    and_list(&where_)
                ),
                None,
            ));
        }
    }
    let shared = parts[0]
        .1
        .filter(|d| parts.iter().all(|(_, e)| *e == Some(*d)));
    let texts: Vec<String> = match shared {
        Some(_) => parts.iter().map(|(t, _)| t.clone()).collect(),
        None => parts
            .iter()
            .map(|(t, d)| match d {
                Some(d) => format!("{t} {d}"),
                None => t.clone(),
            })
            .collect(),
    };
    match shared {
        Some(d) => format!("I see {} {d}.", and_list(&texts)),
        None => format!("I see {}.", and_list(&texts)),
    }
}

/// "large" or "small" when every object of a group stands out by its footprint.
fn size_word(class: &str, group: &[&Seen]) -> Option<&'static str> {
    if class == "person" {
        return None;
    }
    let areas: Vec<f64> = group.iter().filter_map(|o| o.area).collect();
    if areas.len() != group.len() || areas.is_empty() {
        return None;
    }
    if areas.iter().all(|a| *a >= 1.5) {
        Some("large")
    } else if areas.iter().all(|a| *a <= 0.05) {
        Some("small")
    } else {
        None
    }
}

fn direction(bearing: f64) -> &'static str {
    if bearing.abs() < 12f64.to_radians() {
        "ahead"
    } else if bearing > 0.0 {
        "on my left"
    } else {
        "on my right"
    }
}

fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

fn plural(word: &str) -> String {
    match word {
        "person" => "people".into(),
        "debris" => "pieces of debris".into(),
        w if w.ends_with('s') || w.ends_with('x') || w.ends_with("ch") => format!("{w}es"),
        w => format!("{w}s"),
    }
}

fn number(n: usize) -> String {
    const WORDS: [&str; 11] = [
        "no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ];
    WORDS
        .get(n)
        .map_or_else(|| n.to_string(), |w| (*w).to_string())
}

fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [a, b] => format!("{a} and {b}"),
        [rest @ .., last] => format!("{}, and {last}", rest.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::common::Vec2;
    use schemas::sim::Detection;

    fn det(t: &str, x: f64, y: f64) -> Detection {
        Detection {
            object_type: t.into(),
            subtype: None,
            color: None,
            position: Vec2::new(x, y),
            size: None,
            confidence: 0.9,
            is_person: false,
        }
    }

    fn frame(detections: Vec<Detection>) -> Detections {
        Detections {
            robot: "h".into(),
            sim_time_ms: 0,
            robot_pose: Pose2::default(),
            detections,
        }
    }

    #[test]
    fn each_object_is_counted_once_with_colour_and_what_is_next_to_it() {
        let blue = |x: f64, y: f64| Detection {
            color: Some("blue".into()),
            ..det("barrel", x, y)
        };
        // The same two barrels in three frames, one missed once, seen a little apart.
        let frames = [
            frame(vec![blue(5.0, 2.0), blue(5.2, 3.0)]),
            frame(vec![blue(5.05, 2.05)]),
            frame(vec![
                blue(4.95, 1.95),
                blue(5.15, 3.05),
                det("gas-can", 8.0, -0.3),
                det("pelican-case", 8.8, 0.2),
            ]),
        ];
        assert_eq!(
            describe(&frames, Pose2::default()),
            "I see two blue barrels on my left and a pelican case next to a gas can ahead."
        );
    }

    #[test]
    fn counts_classes_and_places_single_objects() {
        let frames = [
            frame(vec![
                det("barrel", 5.0, 1.0),
                det("barrel", 5.0, -1.0),
                det("cone", 6.0, 0.0),
            ]),
            frame(vec![det("barrel", 5.0, 1.0)]),
        ];
        assert_eq!(
            describe(&frames, Pose2::default()),
            "I see two barrels and a cone ahead."
        );
        let frames = [frame(vec![
            det("barrel", 4.0, 3.0),
            det("barrel", 4.0, -3.0),
        ])];
        assert_eq!(
            describe(&frames, Pose2::default()),
            "I see two barrels (one on my left and one on my right)."
        );
        let frames = [frame(vec![det("gas-can", 2.0, 2.0)])];
        assert_eq!(
            describe(&frames, Pose2::default()),
            "I see a gas can on my left."
        );
        assert_eq!(
            describe(&[], Pose2::default()),
            "I don't see anything I recognise."
        );
    }
}
