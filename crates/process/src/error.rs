//! Typed errors of the processor's parts.

use thiserror::Error;

/// Something the processor could not do.
#[derive(Debug, Error)]
pub enum ProcessError {
    /// The signal chain rejected its input.
    #[error("signal processing: {0}")]
    Dsp(#[from] driveby_dsp::DspError),
    /// The crossing's window has no usable samples.
    #[error("crossing window: {0}")]
    Window(String),
    /// A recording could not be read (file and where).
    #[error("{path}: {what}")]
    Recording {
        /// The file.
        path: String,
        /// What went wrong and where.
        what: String,
    },
    /// The results store failed.
    #[error("results store: {0}")]
    Store(#[from] rusqlite::Error),
    /// The store's schema is newer than this program.
    #[error("results store schema version {found} is newer than this program's {supported}")]
    SchemaTooNew {
        /// In the file.
        found: i64,
        /// Known here.
        supported: i64,
    },
    /// An iceoryx2 node, service or port failed (which one, and iceoryx2's reason).
    #[error(transparent)]
    Ipc(#[from] driveby_wire::ipc_services::IpcError),
    /// A crossing report could not be read or written (which one, and where).
    #[error(transparent)]
    Report(#[from] driveby_wire::report::ReportError),
    /// An I/O error.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Result with [`ProcessError`].
pub type Result<T> = std::result::Result<T, ProcessError>;
