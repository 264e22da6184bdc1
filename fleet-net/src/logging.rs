//! Tracing set-up shared by the binaries.

/// Logs to stderr, filtered by `RUST_LOG` (default `info`, with zenoh's own chatter at `warn`).
pub fn init() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,zenoh=warn"));
    // A second call (several services in one test process) keeps the first subscriber.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}
