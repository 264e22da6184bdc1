//! Command scripts: what `demo` reads from a pipe, and what the acceptance tests play through
//! `operator-hub say`. One utterance a line, run after the previous one's mission ended;
//! `#` starts a comment; a line ending in `&` is sent without waiting for its mission (so the
//! next can change it while it runs: "go to waypoint alpha &", then "go covertly");
//! `!sleep SECONDS` waits; `!join ROBOT` starts a robot's agent (a robot switched on, joining
//! the fleet; scenario robots with `joins_later` wait for it) and `!leave ROBOT` shuts one
//! down (it leaves the fleet, ending its mission); `quit` or `exit` ends the script.

use std::time::Duration;

/// One line of a script.
#[derive(Debug, Clone, PartialEq)]
pub enum ScriptLine {
    /// Blank or a comment.
    Skip,
    Quit,
    Say {
        text: String,
        /// Sent without waiting for its mission to end.
        background: bool,
    },
    Sleep(Duration),
    /// The robot's agent starts and joins the fleet.
    Join(String),
    /// The robot's agent shuts down and leaves the fleet.
    Leave(String),
}

/// Why a line is not a script line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScriptError {
    #[error(
        "unknown directive {0:?} (the directives are !sleep SECONDS, !join ROBOT, !leave ROBOT)"
    )]
    UnknownDirective(String),
    #[error("!sleep needs a number of seconds from 0 to 600, not {0:?}")]
    BadSleep(String),
    #[error("{0:?} needs one robot name")]
    BadRobot(String),
}

pub fn parse_line(line: &str) -> Result<ScriptLine, ScriptError> {
    let text = line.trim();
    if text.is_empty() || text.starts_with('#') {
        return Ok(ScriptLine::Skip);
    }
    if matches!(text, "quit" | "exit") {
        return Ok(ScriptLine::Quit);
    }
    if let Some(directive) = text.strip_prefix('!') {
        let mut words = directive.split_whitespace();
        return match (words.next(), words.next(), words.next()) {
            (Some("sleep"), Some(s), None) => match s.parse::<f64>() {
                Ok(secs) if (0.0..=600.0).contains(&secs) => {
                    Ok(ScriptLine::Sleep(Duration::from_secs_f64(secs)))
                }
                _ => Err(ScriptError::BadSleep(s.to_string())),
            },
            (Some("sleep"), _, _) => Err(ScriptError::BadSleep(directive.to_string())),
            (Some("join"), Some(robot), None) if schemas::keys::valid_name(robot) => {
                Ok(ScriptLine::Join(robot.to_string()))
            }
            (Some("leave"), Some(robot), None) if schemas::keys::valid_name(robot) => {
                Ok(ScriptLine::Leave(robot.to_string()))
            }
            (Some("join" | "leave"), _, _) => Err(ScriptError::BadRobot(text.to_string())),
            _ => Err(ScriptError::UnknownDirective(text.to_string())),
        };
    }
    match text.strip_suffix('&') {
        Some(rest) if !rest.trim().is_empty() => Ok(ScriptLine::Say {
            text: rest.trim().to_string(),
            background: true,
        }),
        _ => Ok(ScriptLine::Say {
            text: text.to_string(),
            background: false,
        }),
    }
}

/// Every line of `script`, or the first bad one with its line number (from 1).
pub fn parse(script: &str) -> Result<Vec<ScriptLine>, (usize, ScriptError)> {
    script
        .lines()
        .enumerate()
        .map(|(i, l)| parse_line(l).map_err(|e| (i + 1, e)))
        .filter(|l| l != &Ok(ScriptLine::Skip))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_directives_and_background_commands() {
        let script =
            "# §5.6\nhusky, go to waypoint alpha &\n!sleep 2.5\n\nhusky, go covertly\nquit\n";
        assert_eq!(
            parse(script).unwrap(),
            vec![
                ScriptLine::Say {
                    text: "husky, go to waypoint alpha".into(),
                    background: true
                },
                ScriptLine::Sleep(Duration::from_millis(2500)),
                ScriptLine::Say {
                    text: "husky, go covertly".into(),
                    background: false
                },
                ScriptLine::Quit,
            ]
        );
    }

    #[test]
    fn a_bad_directive_names_its_line() {
        assert_eq!(
            parse("report\n!wait 3\n"),
            Err((2, ScriptError::UnknownDirective("!wait 3".into())))
        );
        assert_eq!(
            parse("!sleep soon"),
            Err((1, ScriptError::BadSleep("soon".into())))
        );
        assert_eq!(
            parse("!join roman\n!leave ur5\n!leave\n"),
            Err((3, ScriptError::BadRobot("!leave".into())))
        );
        assert_eq!(
            parse("!join roman\n!leave ur5\n"),
            Ok(vec![
                ScriptLine::Join("roman".into()),
                ScriptLine::Leave("ur5".into())
            ])
        );
        assert_eq!(
            parse_line("&"),
            Ok(ScriptLine::Say {
                text: "&".into(),
                background: false
            })
        );
    }
}
