//! What every node binary does first: logs on stderr, a stop flag set by Ctrl-C or SIGTERM.

use std::io::IsTerminal as _;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// tracing to stderr, filtered by `RUST_LOG` (default: info, zenoh's own at warn), colours only
/// on a terminal so log files stay greppable.
pub fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| "info,zenoh=warn".into());
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

/// A flag that Ctrl-C or SIGTERM sets; the node's loop checks it and shuts down cleanly.
pub fn stop_on_signal() -> Result<Arc<AtomicBool>, ctrlc::Error> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, std::sync::atomic::Ordering::Relaxed))?;
    Ok(stop)
}
