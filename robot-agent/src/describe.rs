//! Scene description: what the robot sees now, in a sentence (a first cut of paper §3.3.6).

use std::collections::BTreeMap;

use schemas::common::Pose2;
use schemas::sim::Detections;

/// Describes the union of recent camera frames: for each class the largest count seen in any
/// one frame (so a missed detection in one frame does not drop an object), with a direction
/// for classes seen once.
pub fn describe(frames: &[Detections], pose: Pose2) -> String {
    let mut counts: BTreeMap<String, (usize, f64)> = BTreeMap::new();
    for frame in frames {
        let mut in_frame: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
        for d in &frame.detections {
            let local = pose.to_local(d.position);
            in_frame
                .entry(d.object_type.as_str())
                .or_default()
                .push(local.y.atan2(local.x));
        }
        for (class, bearings) in in_frame {
            let entry = counts.entry(class.to_string()).or_insert((0, 0.0));
            if bearings.len() >= entry.0 {
                *entry = (bearings.len(), bearings[0]);
            }
        }
    }
    if counts.is_empty() {
        return "I don't see anything I recognise.".into();
    }
    let parts: Vec<String> = counts
        .iter()
        .map(|(class, (n, bearing))| {
            let word = class.replace('-', " ");
            if *n == 1 {
                format!("{} {word} {}", article(&word), direction(*bearing))
            } else {
                format!("{} {}", number(*n), plural(&word))
            }
        })
        .collect();
    format!("I see {}.", and_list(&parts))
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
