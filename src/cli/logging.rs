//! Structured logs for the long-running subcommands: `tracing` to stderr, filtered by
//! `ABSCOMP_LOG` (e.g. `debug`, `abscomp::daemon=debug`), default `info`.

use tracing_subscriber::EnvFilter;

/// Installs the stderr subscriber (colour only on a terminal).
pub fn init() {
    use std::io::IsTerminal;
    let filter = EnvFilter::try_from_env("ABSCOMP_LOG").unwrap_or_else(|_| EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}
