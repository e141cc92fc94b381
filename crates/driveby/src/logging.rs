//! The one logging setup of every `driveby` command: the `--log-format` flag (`--log` is kept as
//! a hidden alias for units installed before the two were one), journal detection by
//! `JOURNAL_STREAM` as systemd.exec(5) documents it, and every log line on standard error
//! (standard output is the commands' own output). `RUST_LOG` filters (default `info`).

use clap::{Args, ValueEnum};

/// Where and how log lines go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// Journald when standard error is the journal, text on a terminal, else JSON lines.
    Auto,
    /// Human-readable lines on standard error.
    Text,
    /// One JSON object per line on standard error, the event's fields at the top level.
    Json,
    /// The journal's native protocol (JSON on standard error without a journald socket).
    Journald,
}

/// The logging flag every long-running command flattens into its arguments.
#[derive(Args, Debug, Clone, Copy)]
pub struct LogArgs {
    /// Log format: auto (journald when standard error is the journal, text on a terminal,
    /// else JSON), text, json or journald; logs go to standard error.
    #[arg(long = "log-format", alias = "log", value_enum, default_value_t = LogFormat::Auto)]
    pub log_format: LogFormat,
}

impl LogArgs {
    /// Installs the subscriber for this command.
    pub fn init(&self) {
        init(self.log_format);
    }
}

/// `JOURNAL_STREAM`'s `DEVICE:INODE`, both decimal.
fn parse_journal_stream(value: &str) -> Option<(u64, u64)> {
    let (dev, ino) = value.split_once(':')?;
    Some((dev.trim().parse().ok()?, ino.trim().parse().ok()?))
}

/// Device and inode of this process's standard error.
fn stderr_dev_ino() -> Option<(u64, u64)> {
    use std::os::fd::AsFd;
    use std::os::unix::fs::MetadataExt;
    let fd = std::io::stderr().as_fd().try_clone_to_owned().ok()?;
    let meta = std::fs::File::from(fd).metadata().ok()?;
    Some((meta.dev(), meta.ino()))
}

/// Is standard error connected to the journal? systemd sets `JOURNAL_STREAM` to the device and
/// inode of that connection; a child whose standard error was redirected inherits the variable
/// but no longer matches it, so the two are compared rather than the variable's presence.
pub fn stderr_is_journal() -> bool {
    let Some(value) = std::env::var_os("JOURNAL_STREAM") else {
        return false;
    };
    match (
        value.to_str().and_then(parse_journal_stream),
        stderr_dev_ino(),
    ) {
        (Some(expected), Some(actual)) => expected == actual,
        _ => false,
    }
}

/// The format `auto` stands for here.
fn resolve(format: LogFormat) -> LogFormat {
    use std::io::IsTerminal;
    match format {
        LogFormat::Auto if stderr_is_journal() => LogFormat::Journald,
        LogFormat::Auto if std::io::stderr().is_terminal() => LogFormat::Text,
        LogFormat::Auto => LogFormat::Json,
        f => f,
    }
}

/// Installs the tracing subscriber. A subscriber already installed (a test harness) is kept.
pub fn init(format: LogFormat) {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::{EnvFilter, fmt};

    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let registry = tracing_subscriber::registry().with(filter);
    let json = || {
        fmt::layer()
            .json()
            .flatten_event(true)
            .with_writer(std::io::stderr)
    };
    let result = match resolve(format) {
        LogFormat::Journald => match tracing_journald::layer() {
            Ok(layer) => registry.with(layer).try_init(),
            Err(e) => {
                let r = registry.with(json()).try_init();
                tracing::warn!(error = %e, "no journald socket; logging JSON to standard error");
                r
            }
        },
        LogFormat::Json => registry.with(json()).try_init(),
        LogFormat::Text | LogFormat::Auto => registry
            .with(fmt::layer().with_writer(std::io::stderr))
            .try_init(),
    };
    drop(result);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn journal_stream_is_device_colon_inode() {
        assert_eq!(parse_journal_stream("8:306630"), Some((8, 306630)));
        assert_eq!(parse_journal_stream("8"), None);
        assert_eq!(parse_journal_stream("8:x"), None);
        assert_eq!(parse_journal_stream(""), None);
    }
}
