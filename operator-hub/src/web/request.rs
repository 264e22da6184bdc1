//! What a browser may ask of the console, parsed and bounded before anything acts on it:
//! names are checked as names, utterances and passwords capped in bytes, unknown requests
//! named back. Fuzzed by `fuzz/fuzz_targets/console.rs`.

use schemas::keys::{NameError, check_name};
use schemas::operator::{MAX_UTTERANCE_BYTES, UtteranceError};
use serde_json::Value;

/// The longest password a sign-in may carry (the router's dictionary has no longer ones
/// worth checking, and an unbounded one would only cost work).
pub const MAX_PASSWORD_BYTES: usize = 256;

/// One request of the browser.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Request {
    SignIn { operator: String, password: String },
    Say { robot: Option<String>, text: String },
    Stop { robot: String },
    StopAll,
}

/// The longest refusal the page is told: an excerpt of at most a name's length in characters
/// (up to four bytes each, escapes counted as the characters they print) and the reason.
pub const MAX_REFUSAL_BYTES: usize = 400;

/// Why a request was refused, in words for the page.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RequestError {
    #[error("not a JSON request: {0}")]
    NotJson(String),
    #[error("unknown request \"{0}\"")]
    Unknown(String),
    #[error("\"{shown}\" cannot be {what} name: {why}")]
    Name {
        what: &'static str,
        shown: String,
        why: NameError,
    },
    #[error("say something first")]
    Empty,
    #[error(transparent)]
    TooLong(#[from] UtteranceError),
    #[error("stop which robot?")]
    StopWhich,
    #[error("a password has at most {MAX_PASSWORD_BYTES} bytes")]
    Password,
}

fn name(what: &'static str, raw: &str) -> Result<String, RequestError> {
    check_name(raw).map_err(|why| RequestError::Name {
        what,
        shown: excerpt(raw),
        why,
    })?;
    Ok(raw.to_string())
}

/// What of a refused text the page is shown: escaped (control and direction characters as
/// `\u{..}`), then cut to a name's length, so that neither its length nor its escaping can
/// make the reply large.
fn excerpt(raw: &str) -> String {
    let escaped: String = raw.escape_debug().collect();
    match escaped.char_indices().nth(schemas::keys::MAX_NAME_BYTES) {
        Some((cut, _)) => format!("{}…", &escaped[..cut]),
        None => escaped,
    }
}

impl Request {
    pub fn parse(raw: &str) -> Result<Request, RequestError> {
        let req: Value =
            serde_json::from_str(raw).map_err(|e| RequestError::NotJson(e.to_string()))?;
        let field = |key: &str| req[key].as_str().unwrap_or_default();
        let robot = match field("robot") {
            "" => None,
            r => Some(name("a robot", r)?),
        };
        match field("type") {
            "sign_in" => {
                let password = field("password");
                if password.len() > MAX_PASSWORD_BYTES {
                    return Err(RequestError::Password);
                }
                Ok(Request::SignIn {
                    operator: name("an operator", field("operator").trim())?,
                    password: password.to_string(),
                })
            }
            "say" => {
                let text = field("text").trim();
                if text.is_empty() {
                    return Err(RequestError::Empty);
                }
                if text.len() > MAX_UTTERANCE_BYTES {
                    return Err(UtteranceError::TooLong(text.len()).into());
                }
                Ok(Request::Say {
                    robot,
                    text: text.to_string(),
                })
            }
            "stop" => Ok(Request::Stop {
                robot: robot.ok_or(RequestError::StopWhich)?,
            }),
            "stop_all" => Ok(Request::StopAll),
            other => Err(RequestError::Unknown(excerpt(other))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_shows_a_bounded_escaped_excerpt_of_what_was_sent() {
        // Found by the console fuzz target: 94 DEL characters, each escaped to six.
        let raw = format!(
            r#"{{"type":"sign_in","operator":"         {}       "}}"#,
            "\\u007f".repeat(94)
        );
        let e = Request::parse(&raw).expect_err("not a name");
        let text = e.to_string();
        assert!(
            text.len() <= MAX_REFUSAL_BYTES,
            "{} bytes: {text}",
            text.len()
        );
        assert!(text.len() < 200, "64 escaped characters, not 94: {text}");
        assert!(text.starts_with(r#""\u{7f}\u{7f}"#), "{text}");
        assert!(text.contains('…'), "{text}");
        let odd = format!(r#"{{"type":"{}"}}"#, "\\u202e".repeat(100));
        let text = Request::parse(&odd).expect_err("unknown").to_string();
        assert!(text.len() < 200 && !text.contains('\u{202e}'), "{text}");
        let wide = format!(r#"{{"type":"{}"}}"#, "😀".repeat(100));
        let text = Request::parse(&wide).expect_err("unknown").to_string();
        assert!(
            text.len() <= MAX_REFUSAL_BYTES,
            "{} bytes: {text}",
            text.len()
        );
    }

    #[test]
    fn requests_are_parsed_and_bounded() {
        assert_eq!(
            Request::parse(r#"{"type":"say","text":" drive to the cone ","robot":"husky"}"#),
            Ok(Request::Say {
                robot: Some("husky".into()),
                text: "drive to the cone".into()
            })
        );
        assert_eq!(
            Request::parse(r#"{"type":"stop","robot":"ur5"}"#),
            Ok(Request::Stop {
                robot: "ur5".into()
            })
        );
        assert_eq!(
            Request::parse(r#"{"type":"stop"}"#),
            Err(RequestError::StopWhich)
        );
        assert_eq!(
            Request::parse(r#"{"type":"stop_all"}"#),
            Ok(Request::StopAll)
        );
        assert!(matches!(
            Request::parse(r#"{"type":"sign_in","operator":"nul\u0000"}"#),
            Err(RequestError::Name { .. })
        ));
        assert!(matches!(
            Request::parse(r#"{"type":"say","text":"hi","robot":"a/b"}"#),
            Err(RequestError::Name { .. })
        ));
        let long = format!(r#"{{"type":"say","text":"{}"}}"#, "a".repeat(700));
        assert!(matches!(
            Request::parse(&long),
            Err(RequestError::TooLong(_))
        ));
        let password = format!(
            r#"{{"type":"sign_in","operator":"alice","password":"{}"}}"#,
            "p".repeat(MAX_PASSWORD_BYTES + 1)
        );
        assert_eq!(Request::parse(&password), Err(RequestError::Password));
        let unknown = format!(r#"{{"type":"{}"}}"#, "x".repeat(10_000));
        let RequestError::Unknown(shown) = Request::parse(&unknown).expect_err("unknown") else {
            panic!("an unknown request")
        };
        assert_eq!(
            shown,
            format!("{}…", "x".repeat(schemas::keys::MAX_NAME_BYTES))
        );
        assert!(matches!(
            Request::parse("not json"),
            Err(RequestError::NotJson(_))
        ));
    }
}
