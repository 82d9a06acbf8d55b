//! Log lines on stderr (`RUST_LOG` filters; `info` by default).

/// Installs the subscriber: colour only on a terminal, and never with `NO_COLOR` set
/// (<https://no-color.org>), so files and pipes get plain text.
pub fn init() {
    let colour = std::io::IsTerminal::is_terminal(&std::io::stderr())
        && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(colour)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .init();
}
