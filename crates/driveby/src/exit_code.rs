//! The command's exit codes, after BSD sysexits(3), and the one place that turns an error into
//! one: [`classify`] walks the error's chain and maps the first library error type it knows.
//! Also prints an error chain once, without the repetition that arises when a layer's message
//! already quotes its source's.

use std::fmt;
use std::io::ErrorKind;

use driveby_acquire::{RecordError, RecoverError, SourceError};
use driveby_process::ProcessError;
use driveby_wire::can::{CodecError, DbcLoadError};
use driveby_wire::config::{BandError, ConfigError};
use driveby_wire::ipc_services::IpcError;
use driveby_wire::mcap_read::McapReadError;

/// Why the command ended; the discriminant is the process exit status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Code {
    /// Done.
    Ok = 0,
    /// The command line is wrong (EX_USAGE).
    Usage = 64,
    /// An input file or frame stream is malformed or holds nothing usable (EX_DATAERR).
    DataErr = 65,
    /// An input file does not exist or cannot be read (EX_NOINPUT).
    NoInput = 66,
    /// A service is missing or busy: no CAN interface, iceoryx2 refused, another acquisition
    /// daemon already running, a child process that did not come up (EX_UNAVAILABLE).
    Unavailable = 69,
    /// A bug or an unexpected state inside driveby (EX_SOFTWARE).
    Internal = 70,
    /// Reading or writing a file or the results store failed (EX_IOERR).
    IoErr = 74,
    /// A configuration file is missing, malformed or out of range (EX_CONFIG).
    Config = 78,
    /// Standard output was closed by its reader (`| head`): the command stops quietly, with
    /// the status a shell gives a program that SIGPIPE ended (128 + 13).
    BrokenPipe = 141,
}

impl Code {
    /// The exit status.
    pub fn status(self) -> u8 {
        self as u8
    }
}

/// The table `--help` shows under the commands.
pub const HELP: &str = "\
Exit status:
    0    success
    64   usage: the command line is wrong
    65   bad input data: a malformed recording or file with nothing driveby can use
    66   missing input: an input file does not exist or cannot be read
    69   unavailable: no CAN interface, iceoryx2 refused, another acquisition daemon is running;
         `driveby status` found something an installer must fix
    70   internal error
    74   I/O error writing or reading files or the results store
    78   configuration error: a config file is missing, malformed or out of range
    141  standard output was closed by its reader (for example `| head`); nothing is printed";

/// `bail!` with an exit code: `fail!(Code::DataErr, "{path}: no messages")`.
macro_rules! fail {
    ($code:expr, $($arg:tt)*) => {
        return Err($crate::exit_code::Failure::error($code, format!($($arg)*)))
    };
}

/// An error the command itself raises with its exit code decided (e.g. "no driveby topics").
#[derive(Debug)]
pub struct Failure {
    /// The exit code.
    pub code: Code,
    /// The one-line message.
    pub message: String,
}

impl Failure {
    /// A failure with `code`, as an `anyhow::Error`.
    pub fn error(code: Code, message: impl Into<String>) -> anyhow::Error {
        anyhow::Error::new(Self {
            code,
            message: message.into(),
        })
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Failure {}

/// Standard output could not be written.
#[derive(Debug)]
pub struct StdoutError(pub std::io::Error);

impl fmt::Display for StdoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "writing to standard output: {}", self.0)
    }
}

impl std::error::Error for StdoutError {}

/// The exit code of `err`: the first error in its chain (outermost first) of a known type.
pub fn classify(err: &anyhow::Error) -> Code {
    for cause in err.chain() {
        if let Some(code) = classify_one(cause) {
            return code;
        }
    }
    Code::Internal
}

fn classify_one(e: &(dyn std::error::Error + 'static)) -> Option<Code> {
    if let Some(f) = e.downcast_ref::<Failure>() {
        return Some(f.code);
    }
    if let Some(s) = e.downcast_ref::<StdoutError>() {
        return Some(match s.0.kind() {
            ErrorKind::BrokenPipe => Code::BrokenPipe,
            _ => Code::IoErr,
        });
    }
    if e.is::<ConfigError>() || e.is::<DbcLoadError>() || e.is::<BandError>() {
        return Some(Code::Config);
    }
    if e.is::<CodecError>() {
        return Some(Code::DataErr);
    }
    if let Some(m) = e.downcast_ref::<McapReadError>() {
        return Some(match m {
            McapReadError::Io { source, .. } => io_code(source),
            McapReadError::NotMcap { .. } | McapReadError::Corrupt { .. } => Code::DataErr,
        });
    }
    if e.is::<IpcError>() {
        return Some(Code::Unavailable);
    }
    if let Some(s) = e.downcast_ref::<SourceError>() {
        return Some(match s {
            SourceError::NoSocketCan { .. } | SourceError::Interface { .. } => Code::Unavailable,
            SourceError::Read { .. } => Code::IoErr,
            SourceError::File { source, .. } => io_code(source),
            SourceError::Mcap(_) => Code::DataErr,
            SourceError::Sim(_) => Code::Config,
        });
    }
    if e.is::<RecordError>() {
        return Some(Code::IoErr);
    }
    if let Some(r) = e.downcast_ref::<RecoverError>() {
        return Some(match r {
            RecoverError::Open { source, .. } => io_code(source),
            RecoverError::Write { .. } => Code::IoErr,
            RecoverError::Empty { .. } => Code::DataErr,
        });
    }
    if let Some(p) = e.downcast_ref::<ProcessError>() {
        return Some(match p {
            ProcessError::Recording { .. } | ProcessError::SchemaTooNew { .. } => Code::DataErr,
            ProcessError::Io { source, .. } => io_code(source),
            ProcessError::Store(_) => Code::IoErr,
            ProcessError::Ipc { .. } => Code::Unavailable,
            ProcessError::Report(driveby_wire::report::ReportError::Encode { .. }) => {
                Code::Internal
            }
            ProcessError::Report(_) => Code::DataErr,
            ProcessError::Dsp(_) | ProcessError::Window(_) => Code::Internal,
        });
    }
    if e.is::<driveby_vbi::VbiError>() {
        return Some(Code::Config);
    }
    e.downcast_ref::<std::io::Error>().map(io_code)
}

/// A missing or unreadable input is 66; any other I/O failure 74.
fn io_code(e: &std::io::Error) -> Code {
    match e.kind() {
        ErrorKind::NotFound | ErrorKind::PermissionDenied => Code::NoInput,
        ErrorKind::BrokenPipe => Code::BrokenPipe,
        _ => Code::IoErr,
    }
}

/// The error's chain on one line, outermost first, each message once: a layer whose text
/// already ends with its source's (thiserror's `"{what}: {source}"`) does not repeat it, and
/// a layer that starts by naming what was already named (`"FILE: ..."`) drops that name.
pub fn one_line(err: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in err.chain() {
        let mut text = cause.to_string();
        if parts.last().is_some_and(|prev| prev.ends_with(&text)) {
            continue;
        }
        let said = parts.join(": ");
        while let Some((head, rest)) = text.split_once(": ")
            && !head.is_empty()
            && !rest.is_empty()
            && said.contains(head)
        {
            text = rest.to_owned();
        }
        parts.push(text);
    }
    parts.join(": ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn a_source_quoted_by_its_wrapper_is_printed_once() {
        let io = std::io::Error::new(
            ErrorKind::NotFound,
            "No such file or directory (os error 2)",
        );
        let err = anyhow::Error::new(ProcessError::Io {
            what: "reading /nonexistent".into(),
            source: io,
        })
        .context("analysing /nonexistent");
        assert_eq!(
            one_line(&err),
            "analysing /nonexistent: reading /nonexistent: No such file or directory (os error 2)"
        );
        assert_eq!(classify(&err), Code::NoInput);
        let named_twice = anyhow::Error::new(Failure {
            code: Code::DataErr,
            message: "/r/x.mcap: not an MCAP file".into(),
        })
        .context("cannot read MCAP recording /r/x.mcap");
        assert_eq!(
            one_line(&named_twice),
            "cannot read MCAP recording /r/x.mcap: not an MCAP file"
        );
    }

    #[test]
    fn the_outermost_known_error_decides_the_code() {
        let cfg: anyhow::Result<()> = Err(ConfigError::Invalid {
            origin: "process.toml".into(),
            key: "k".into(),
            value: "1".into(),
            allowed: "2".into(),
        }
        .into());
        let err = cfg
            .context("loading process.toml")
            .expect_err("a config error");
        assert_eq!(classify(&err), Code::Config);
        let pipe = anyhow::Error::new(StdoutError(ErrorKind::BrokenPipe.into()));
        assert_eq!(classify(&pipe), Code::BrokenPipe);
        assert_eq!(classify(&anyhow::anyhow!("plain")), Code::Internal);
        let failure = Failure::error(Code::DataErr, "x").context("outer");
        assert_eq!(classify(&failure), Code::DataErr);
    }
}
