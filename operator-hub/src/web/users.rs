//! Who may sign in to the console: the fleet's user/password dictionary (`user:password` a
//! line, the file `zenohd` authenticates against), so one list of identities serves the
//! routers and the console.

use std::collections::HashMap;
use std::path::Path;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum UsersError {
    #[error("{path}: {message}")]
    Read { path: String, message: String },
    #[error("{path} line {line}: expected user:password")]
    Line { path: String, line: usize },
}

/// The identities of a dictionary file.
#[derive(Debug, Clone, Default)]
pub struct Users {
    passwords: HashMap<String, String>,
}

impl Users {
    pub fn load(path: &Path) -> Result<Users, UsersError> {
        let text = std::fs::read_to_string(path).map_err(|e| UsersError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    pub fn parse(text: &str, path: &str) -> Result<Users, UsersError> {
        let mut passwords = HashMap::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            match line.split_once(':') {
                Some((user, password)) if !user.is_empty() => {
                    passwords.insert(user.to_string(), password.to_string());
                }
                _ => {
                    return Err(UsersError::Line {
                        path: path.to_string(),
                        line: i + 1,
                    });
                }
            }
        }
        Ok(Users { passwords })
    }

    /// Whether `user` signs in with `password`.
    pub fn check(&self, user: &str, password: &str) -> bool {
        self.passwords
            .get(user)
            .is_some_and(|p| constant_time_eq(p.as_bytes(), password.as_bytes()))
    }
}

/// Compares without stopping at the first difference, so timing does not reveal how much of
/// a guess was right.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    let mut diff = a.len() ^ b.len();
    for (i, x) in a.iter().enumerate() {
        diff |= usize::from(x ^ b.get(i).copied().unwrap_or(0));
    }
    diff == 0
}

/// Failed sign-ins a name may have within [`FAILURE_WINDOW`] before more are refused
/// unchecked: a guesser gets a handful of tries a minute, not thousands a second.
pub const MAX_FAILURES: usize = 5;
pub const FAILURE_WINDOW: std::time::Duration = std::time::Duration::from_secs(60);
/// Names whose failures are remembered; beyond it the oldest are forgotten (names from the
/// wire are bounded, their number is not).
const NAMES_REMEMBERED: usize = 4096;

/// Recent failed sign-ins, by the name tried.
#[derive(Debug, Default)]
pub struct Attempts {
    failures: std::sync::Mutex<HashMap<String, Vec<std::time::Instant>>>,
}

impl Attempts {
    /// `Err(wait)` while `name` has had [`MAX_FAILURES`] failures within the window.
    pub fn check(&self, name: &str, now: std::time::Instant) -> Result<(), std::time::Duration> {
        let mut failures = self.failures.lock().unwrap_or_else(|p| p.into_inner());
        let Some(times) = failures.get_mut(name) else {
            return Ok(());
        };
        times.retain(|t| now.duration_since(*t) < FAILURE_WINDOW);
        match times.first() {
            Some(oldest) if times.len() >= MAX_FAILURES => {
                Err(FAILURE_WINDOW.saturating_sub(now.duration_since(*oldest)))
            }
            _ => Ok(()),
        }
    }

    pub fn failed(&self, name: &str, now: std::time::Instant) {
        let mut failures = self.failures.lock().unwrap_or_else(|p| p.into_inner());
        if failures.len() >= NAMES_REMEMBERED && !failures.contains_key(name) {
            failures.retain(|_, times| {
                times
                    .last()
                    .is_some_and(|t| now.duration_since(*t) < FAILURE_WINDOW)
            });
            if failures.len() >= NAMES_REMEMBERED {
                failures.clear();
            }
        }
        failures.entry(name.to_string()).or_default().push(now);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dictionary_admits_its_users_with_their_passwords_only() {
        let users = Users::parse("# fleet\nalice:wonder\nbob:builder\n\n", "u").unwrap();
        assert!(users.check("alice", "wonder"));
        assert!(!users.check("alice", "wonde"));
        assert!(!users.check("alice", "wonderland"));
        assert!(!users.check("mallory", "wonder"));
        assert!(!users.check("bob", ""));
    }

    #[test]
    fn a_bad_line_is_named() {
        let e = Users::parse("alice:x\nnocolon\n", "users.txt").unwrap_err();
        assert_eq!(
            e,
            UsersError::Line {
                path: "users.txt".into(),
                line: 2
            }
        );
        assert_eq!(e.to_string(), "users.txt line 2: expected user:password");
    }

    #[test]
    fn a_name_gets_a_handful_of_wrong_passwords_a_minute() {
        let attempts = Attempts::default();
        let t0 = std::time::Instant::now();
        for i in 0..MAX_FAILURES {
            assert_eq!(attempts.check("alice", t0), Ok(()), "attempt {i}");
            attempts.failed("alice", t0);
        }
        assert!(attempts.check("alice", t0).is_err());
        assert_eq!(
            attempts.check("bob", t0),
            Ok(()),
            "another name is not held up"
        );
        let later = t0 + FAILURE_WINDOW + std::time::Duration::from_millis(1);
        assert_eq!(attempts.check("alice", later), Ok(()));
    }
}
