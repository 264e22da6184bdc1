//! Where an exchange's words go: standard output (`demo`), or a transcript kept line by line
//! with the time each line came (`experiments`). Clones share one transcript, so commands
//! running side by side interleave whole lines.

use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// A line of a transcript.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// When it was written.
    pub at: Instant,
    /// Which exchange wrote it (see [`Out::for_exchange`]).
    pub exchange: Option<usize>,
    pub text: String,
}

#[derive(Debug, Clone, Default)]
pub struct Out {
    captured: Option<Arc<Mutex<Vec<Line>>>>,
    exchange: Option<usize>,
    /// Bytes of a line not finished yet (this clone's own).
    pending: Vec<u8>,
}

impl Out {
    /// Writes to standard output.
    pub fn stdout() -> Out {
        Out::default()
    }

    /// Keeps what is written, for [`Out::lines`].
    pub fn capture() -> Out {
        Out {
            captured: Some(Arc::default()),
            exchange: None,
            pending: Vec::new(),
        }
    }

    /// A writer into the same transcript whose lines are marked as exchange `n`'s.
    pub fn for_exchange(&self, n: usize) -> Out {
        Out {
            captured: self.captured.clone(),
            exchange: Some(n),
            pending: Vec::new(),
        }
    }

    /// Writes `text` as one line; a closed stdout is not an error worth stopping for.
    pub fn line(&mut self, text: impl std::fmt::Display) {
        let _ = writeln!(self, "{text}");
        let _ = self.flush();
    }

    /// The lines written so far, when capturing.
    pub fn lines(&self) -> Vec<Line> {
        self.captured
            .as_ref()
            .and_then(|c| c.lock().ok().map(|l| l.clone()))
            .unwrap_or_default()
    }
}

impl Write for Out {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let Some(captured) = &self.captured else {
            return std::io::stdout().write(buf);
        };
        self.pending.extend_from_slice(buf);
        while let Some(end) = self.pending.iter().position(|b| *b == b'\n') {
            let line: Vec<u8> = self.pending.drain(..=end).collect();
            let text = String::from_utf8_lossy(&line[..end]).into_owned();
            if let Ok(mut lines) = captured.lock() {
                lines.push(Line {
                    at: Instant::now(),
                    exchange: self.exchange,
                    text,
                });
            }
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self.captured {
            None => std::io::stdout().flush(),
            Some(_) => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_whole_lines() {
        let mut a = Out::capture();
        let mut b = a.for_exchange(1);
        let _ = write!(a, "husky: On ");
        b.line("ur5: On it.");
        let _ = writeln!(a, "it.");
        let lines: Vec<(Option<usize>, String)> = a
            .lines()
            .into_iter()
            .map(|l| (l.exchange, l.text))
            .collect();
        assert_eq!(
            lines,
            [
                (Some(1), "ur5: On it.".into()),
                (None, "husky: On it.".into())
            ]
        );
    }
}
