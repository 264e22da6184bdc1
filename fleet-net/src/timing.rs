//! Stage timings. Each service reports how long a step of one of the paper's stages took
//! (grounding an utterance, generating a question or a description, planning a mission or a
//! path) as a debug-level tracing event with target [`TARGET`]; they show in any log with
//! `RUST_LOG=timing=debug`, and a [`Collector`] layer gathers them for a report (`operator-hub
//! experiments`). The wire protocol carries no timings.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tracing::field::{Field, Visit};
use tracing_subscriber::layer::Context;

/// The tracing target of timing events.
pub const TARGET: &str = "timing";

/// A stage of the architecture whose steps are timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Language understanding: an utterance to its grounding, in the grounding service.
    Grounding,
    /// Language generation: a question's phrases, a correction, a scene description.
    Generation,
    /// Mission planning (the behavior tree) and path planning.
    Planning,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Grounding => "grounding",
            Stage::Generation => "generation",
            Stage::Planning => "planning",
        }
    }

    fn from_name(name: &str) -> Option<Stage> {
        [Stage::Grounding, Stage::Generation, Stage::Planning]
            .into_iter()
            .find(|s| s.name() == name)
    }
}

/// Reports that a step of `stage` (`what`: "question", "path", …) took `elapsed`.
pub fn record(stage: Stage, what: &str, elapsed: Duration) {
    let us = u64::try_from(elapsed.as_micros()).unwrap_or(u64::MAX);
    tracing::debug!(target: TARGET, stage = stage.name(), what, us, "timed");
}

/// Runs `step`, reporting how long it took as a step of `stage`; its result.
pub fn timed<T>(stage: Stage, what: &str, step: impl FnOnce() -> T) -> T {
    let started = Instant::now();
    let out = step();
    record(stage, what, started.elapsed());
    out
}

/// One timed step, as collected.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    pub stage: Stage,
    pub what: String,
    pub elapsed: Duration,
    /// When the collector received it.
    pub at: Instant,
}

/// A tracing layer that keeps every timing event of this process.
#[derive(Debug, Clone, Default)]
pub struct Collector {
    timings: Arc<Mutex<Vec<Timing>>>,
}

impl Collector {
    /// Everything collected since the last call, oldest first.
    pub fn drain(&self) -> Vec<Timing> {
        self.timings
            .lock()
            .map(|mut t| std::mem::take(&mut *t))
            .unwrap_or_default()
    }
}

#[derive(Default)]
struct Fields {
    stage: Option<String>,
    what: String,
    us: Option<u64>,
}

impl Visit for Fields {
    fn record_str(&mut self, field: &Field, value: &str) {
        match field.name() {
            "stage" => self.stage = Some(value.to_string()),
            "what" => self.what = value.to_string(),
            _ => {}
        }
    }

    fn record_u64(&mut self, field: &Field, value: u64) {
        if field.name() == "us" {
            self.us = Some(value);
        }
    }

    fn record_debug(&mut self, _: &Field, _: &dyn std::fmt::Debug) {}
}

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for Collector {
    fn on_event(&self, event: &tracing::Event<'_>, _: Context<'_, S>) {
        if event.metadata().target() != TARGET {
            return;
        }
        let mut fields = Fields::default();
        event.record(&mut fields);
        let (Some(stage), Some(us)) = (
            fields.stage.as_deref().and_then(Stage::from_name),
            fields.us,
        ) else {
            return;
        };
        if let Ok(mut timings) = self.timings.lock() {
            timings.push(Timing {
                stage,
                what: fields.what,
                elapsed: Duration::from_micros(us),
                at: Instant::now(),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tracing_subscriber::layer::SubscriberExt;

    #[test]
    fn the_collector_keeps_timing_events_and_nothing_else() {
        let collector = Collector::default();
        let subscriber = tracing_subscriber::registry().with(collector.clone());
        tracing::subscriber::with_default(subscriber, || {
            record(Stage::Planning, "path", Duration::from_millis(12));
            tracing::info!(stage = "grounding", us = 5u64, "not a timing");
        });
        let got = collector.drain();
        assert_eq!(got.len(), 1, "{got:?}");
        assert_eq!(
            (got[0].stage, got[0].what.as_str(), got[0].elapsed),
            (Stage::Planning, "path", Duration::from_millis(12))
        );
        assert!(collector.drain().is_empty());
    }
}
