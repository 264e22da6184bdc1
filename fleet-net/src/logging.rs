//! Tracing set-up shared by the binaries.

/// Logs to stderr, filtered by `RUST_LOG` (default `info`, with zenoh's own chatter at `warn`,
/// or what [`set_default_level`] chose).
pub fn init() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        let level = DEFAULT_LEVEL.get().map_or("info", String::as_str);
        tracing_subscriber::EnvFilter::new(format!("{level},zenoh=warn"))
    });
    // A second call (several services in one test process) keeps the first subscriber.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

static DEFAULT_LEVEL: std::sync::OnceLock<String> = std::sync::OnceLock::new();

/// Sets the filter [`init`] uses when `RUST_LOG` is unset, in `RUST_LOG` syntax (call before
/// `init`).
pub fn set_default_level(filter: &str) {
    let _ = DEFAULT_LEVEL.set(filter.to_string());
}
