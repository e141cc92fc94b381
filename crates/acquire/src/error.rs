//! Typed errors of the acquisition parts. Each names the file, interface or service involved;
//! the underlying error is its `source()`, so a chain printer (anyhow's `{:#}`) shows both once.

use std::path::PathBuf;

use thiserror::Error;

/// Why a source could not be opened or read.
#[derive(Debug, Error)]
pub enum SourceError {
    /// The host kernel has no SocketCAN (AF_CAN sockets are not supported).
    #[error(
        "cannot open CAN interface {iface}: this kernel has no SocketCAN support (no AF_CAN \
         sockets); use a kernel with CONFIG_CAN, or a candump/mcap/sim source"
    )]
    NoSocketCan {
        /// Interface asked for.
        iface: String,
        /// The socket error (EAFNOSUPPORT).
        source: std::io::Error,
    },
    /// The interface does not exist or cannot be bound.
    #[error("cannot open CAN interface {iface}")]
    Interface {
        /// Interface asked for.
        iface: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Reading from the interface failed.
    #[error("reading CAN interface {iface} failed")]
    Read {
        /// Interface.
        iface: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file could not be opened or read.
    #[error("cannot read {what} {path}")]
    File {
        /// What kind of file (candump log, MCAP recording, scenario).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An MCAP recording could not be parsed at all (the reader's error names the file).
    #[error(transparent)]
    Mcap(driveby_wire::mcap_read::McapReadError),
    /// The simulator could not build or run a scenario.
    #[error("simulator: {0}")]
    Sim(String),
}

/// Why the MCAP recorder failed.
#[derive(Debug, Error)]
pub enum RecordError {
    /// Creating the folder or a file failed.
    #[error("cannot create recording {path}")]
    Create {
        /// Folder or file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The MCAP writer failed, or a message could not be encoded.
    #[error("writing recording {path} failed")]
    Write {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: driveby_wire::mcap_write::WriteError,
    },
}

/// Why recovering a recording failed.
#[derive(Debug, Error)]
pub enum RecoverError {
    /// The input could not be opened.
    #[error("cannot open recording {path}")]
    Open {
        /// The input file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The output could not be written.
    #[error("cannot write recovered recording {path}: {reason}")]
    Write {
        /// The output file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// Nothing in the input could be read.
    #[error("{path} holds no readable MCAP messages: {reason}")]
    Empty {
        /// The input file.
        path: PathBuf,
        /// The first error.
        reason: String,
    },
}

/// Why an iceoryx2 node, service or port could not be set up (shared with every driveby port).
pub use driveby_wire::ipc_services::IpcError;

/// Any failure of a daemon run.
#[derive(Debug, Error)]
pub enum AcquireError {
    /// The source failed.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The recorder failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// IPC setup failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}
