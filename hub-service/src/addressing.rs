//! Which robot an utterance is for, and whether it is a plain Stop: pure functions of the
//! words said and the fleet as the hub knows it, so every rule is unit-tested here.
//!
//! Who is addressed, in order: the robot the operator chose (a console's robot, `say
//! --robot`), a robot's name said first ("husky, go to the cone", also of a robot out of
//! contact), the robot a pending question is about, or the only robot there is.

/// What a console's Stop sends, and what an operator types to stop a robot at once. Said
/// alone (after the robot's name), it goes straight to the robot, without grounding.
const STOP_WORDS: &[&str] = &[
    "stop",
    "halt",
    "freeze",
    "abort",
    "stop now",
    "stop stop",
    "stop right now",
    "stop immediately",
    "e-stop",
    "estop",
    "emergency stop",
];

/// Whether `text` is only a word to stop ("Stop!", "halt", "STOP NOW").
pub fn is_plain_stop(text: &str) -> bool {
    let words: Vec<String> = text
        .split(|c: char| !(c.is_alphanumeric() || c == '-'))
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .filter(|w| w != "please")
        .collect();
    !words.is_empty() && STOP_WORDS.contains(&words.join(" ").as_str())
}

/// Whether `text` stops a robot at once: a plain Stop, alone or after one of `robots`' names.
pub fn stops_at_once(text: &str, robots: &[String]) -> bool {
    is_plain_stop(text)
        || split_addressee(text, robots).is_some_and(|(_, rest)| is_plain_stop(rest))
}

/// Splits a leading robot name off the text: "husky, go to the cone" → ("husky", "go to the cone").
pub fn split_addressee<'t>(text: &'t str, robots: &[String]) -> Option<(String, &'t str)> {
    let trimmed = text.trim_start();
    let end = trimmed
        .find(|c: char| c.is_whitespace() || c == ',' || c == ':')
        .unwrap_or(trimmed.len());
    let first = &trimmed[..end];
    let robot = robots.iter().find(|r| r.eq_ignore_ascii_case(first))?;
    let rest = trimmed[end..].trim_start_matches([',', ':']).trim_start();
    Some((robot.clone(), rest))
}

/// The fleet as addressing sees it.
#[derive(Debug, Clone, Copy)]
pub struct Fleet<'a> {
    /// Robots whose liveliness token is present.
    pub alive: &'a [String],
    /// Robots that left, whose last state the hub keeps: they can be named (and told about
    /// the world), though not commanded.
    pub departed: &'a [String],
    /// The robot the operator's pending question is about, if a question is pending.
    pub asked_about: Option<&'a str>,
}

/// An utterance with its robot found: the robot, and the words meant for it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Addressed {
    pub robot: String,
    pub text: String,
    /// The robot left the fleet (its last state is known).
    pub out_of_contact: bool,
}

/// Why no robot is addressed; the message is what the operator is told.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Unaddressed {
    #[error("No robot is connected to the fleet.")]
    NoRobot,
    #[error(
        "Which robot? Address one by name, e.g. \"{}, {text}\" (robots: {}).",
        .robots[0],
        .robots.join(", ")
    )]
    WhichRobot { text: String, robots: Vec<String> },
    #[error("I don't know a robot named {robot:?} (robots: {}).", robots_or_none(.robots))]
    UnknownRobot { robot: String, robots: Vec<String> },
}

fn robots_or_none(robots: &[String]) -> String {
    if robots.is_empty() {
        "none".into()
    } else {
        robots.join(", ")
    }
}

/// Finds the robot `text` is for. `chosen` is the robot the operator picked, if any.
pub fn address(chosen: Option<&str>, text: &str, fleet: Fleet) -> Result<Addressed, Unaddressed> {
    let known: Vec<String> = fleet.alive.iter().chain(fleet.departed).cloned().collect();
    let (robot, text) = match (chosen, split_addressee(text, &known)) {
        // Named twice ("husky, report" with husky chosen in a console): said once.
        (Some(r), _) => match split_addressee(text, &[r.to_string()]) {
            Some((_, rest)) if !rest.is_empty() => (r.to_string(), rest.to_string()),
            _ => (r.to_string(), text.trim().to_string()),
        },
        (None, Some((r, rest))) => (r, rest.to_string()),
        (None, None) => match (fleet.asked_about, fleet.alive) {
            (Some(r), _) => (r.to_string(), text.trim().to_string()),
            (None, [only]) => (only.clone(), text.trim().to_string()),
            (None, []) => return Err(Unaddressed::NoRobot),
            (None, many) => {
                return Err(Unaddressed::WhichRobot {
                    text: text.trim().to_string(),
                    robots: many.to_vec(),
                });
            }
        },
    };
    if fleet.alive.contains(&robot) {
        return Ok(Addressed {
            robot,
            text,
            out_of_contact: false,
        });
    }
    if fleet.departed.contains(&robot) {
        return Ok(Addressed {
            robot,
            text,
            out_of_contact: true,
        });
    }
    Err(Unaddressed::UnknownRobot {
        robot,
        robots: fleet.alive.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn only_a_word_to_stop_said_alone_skips_grounding() {
        for said in [
            "stop",
            "Stop!",
            "STOP NOW",
            "halt.",
            "please stop",
            "e-stop",
            "stop, stop",
        ] {
            assert!(is_plain_stop(said), "{said:?}");
        }
        // Anything more is a sentence, and grounding reads it ("don't stop" is no stop).
        for said in [
            "don't stop",
            "stop at the cone",
            "stop following me",
            "",
            "please",
        ] {
            assert!(!is_plain_stop(said), "{said:?}");
        }
        let robots = names(&["husky"]);
        assert!(stops_at_once("husky, stop!", &robots));
        assert!(!stops_at_once("husky, don't stop", &robots));
        assert!(
            !stops_at_once("roman, stop", &robots),
            "roman is no robot here"
        );
    }

    #[test]
    fn a_leading_robot_name_addresses_the_robot() {
        let robots = names(&["husky", "roman"]);
        assert_eq!(
            split_addressee("husky, drive to the cone", &robots),
            Some(("husky".into(), "drive to the cone"))
        );
        assert_eq!(
            split_addressee("Roman: report", &robots),
            Some(("roman".into(), "report"))
        );
        assert_eq!(split_addressee("drive to the cone", &robots), None);
        assert_eq!(split_addressee("huskyx go", &robots), None);
    }

    fn fleet<'a>(alive: &'a [String], departed: &'a [String], asked: Option<&'a str>) -> Fleet<'a> {
        Fleet {
            alive,
            departed,
            asked_about: asked,
        }
    }

    fn to(robot: &str, text: &str, out_of_contact: bool) -> Result<Addressed, Unaddressed> {
        Ok(Addressed {
            robot: robot.into(),
            text: text.into(),
            out_of_contact,
        })
    }

    #[test]
    fn the_robot_is_the_chosen_one_then_the_named_then_the_asked_about_then_the_only_one() {
        let (two, none) = (names(&["husky", "roman"]), names(&[]));
        let f = fleet(&two, &none, None);
        // Chosen: the name said as well is said once; another name stays in the words.
        assert_eq!(
            address(Some("husky"), "husky, report", f),
            to("husky", "report", false)
        );
        assert_eq!(
            address(Some("husky"), "roman, report", f),
            to("husky", "roman, report", false)
        );
        assert_eq!(
            address(Some("husky"), " husky ", f),
            to("husky", "husky", false)
        );
        // Named first.
        assert_eq!(
            address(None, "Roman: report", f),
            to("roman", "report", false)
        );
        // Nobody named: the robot a question is about, else which one?
        let asked = fleet(&two, &none, Some("roman"));
        assert_eq!(
            address(None, "the left one", asked),
            to("roman", "the left one", false)
        );
        assert_eq!(
            address(None, "husky, stop", asked),
            to("husky", "stop", false)
        );
        assert_eq!(
            address(None, " report ", f).map_err(|e| e.to_string()),
            Err(
                "Which robot? Address one by name, e.g. \"husky, report\" (robots: husky, roman)."
                    .into()
            )
        );
        let one = names(&["husky"]);
        assert_eq!(
            address(None, "report", fleet(&one, &none, None)),
            to("husky", "report", false)
        );
        assert_eq!(
            address(None, "report", fleet(&none, &none, None)),
            Err(Unaddressed::NoRobot)
        );
    }

    #[test]
    fn a_robot_that_left_is_out_of_contact_and_a_stranger_is_unknown() {
        let (alive, gone) = (names(&["husky"]), names(&["roman"]));
        let f = fleet(&alive, &gone, None);
        assert_eq!(
            address(None, "roman, the case is heavy", f),
            to("roman", "the case is heavy", true)
        );
        assert_eq!(
            address(Some("roman"), "report", f),
            to("roman", "report", true)
        );
        assert_eq!(
            address(Some("spot"), "report", f).map_err(|e| e.to_string()),
            Err("I don't know a robot named \"spot\" (robots: husky).".into())
        );
        let none = names(&[]);
        assert_eq!(
            address(Some("spot"), "report", fleet(&none, &gone, None)).map_err(|e| e.to_string()),
            Err("I don't know a robot named \"spot\" (robots: none).".into())
        );
    }
}
