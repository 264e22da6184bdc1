//! Tracing set-up shared by the binaries.

use tracing_subscriber::Layer;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;

/// Logs to stderr, filtered by `RUST_LOG` (default `info`, with zenoh's own chatter at `warn`,
/// or what [`set_default_level`] chose).
pub fn init() {
    init_collecting(None);
}

/// As [`init`], and gives `collector` every stage timing of this process, whatever the log's
/// filter.
pub fn init_collecting(collector: Option<crate::timing::Collector>) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        let level = DEFAULT_LEVEL.get().map_or("info", String::as_str);
        tracing_subscriber::EnvFilter::new(format!("{level},zenoh=warn"))
    });
    let log = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_filter(filter);
    let timings = collector.map(|c| {
        c.with_filter(
            tracing_subscriber::filter::Targets::new()
                .with_target(crate::timing::TARGET, tracing::Level::DEBUG),
        )
    });
    // A second call (several services in one test process) keeps the first subscriber.
    let _ = tracing_subscriber::registry()
        .with(log)
        .with(timings)
        .try_init();
}

static DEFAULT_LEVEL: std::sync::OnceLock<String> = std::sync::OnceLock::new();

/// Sets the filter [`init`] uses when `RUST_LOG` is unset, in `RUST_LOG` syntax (call before
/// `init`).
pub fn set_default_level(filter: &str) {
    let _ = DEFAULT_LEVEL.set(filter.to_string());
}
