//! Typed errors of the CAN codec: loading a DBC, decoding received frames, encoding values.

use thiserror::Error;

/// Why a DBC file could not be turned into a codec.
#[derive(Debug, Error)]
pub enum DbcLoadError {
    /// The file could not be read.
    #[error("cannot read DBC file {path}: {source}")]
    Io {
        /// The path that was opened.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The text is not valid DBC syntax.
    #[error("DBC parse error: {0}")]
    Parse(String),
    /// The DBC lacks a message the codec needs (an empty or foreign DBC).
    #[error("the DBC has no {what}: the daemon needs it (is this the driveby DBC?)")]
    MissingMessage {
        /// The message wanted, by role and node.
        what: String,
    },
    /// A problem in the DBC file at `path`.
    #[error("DBC file {path}: {source}")]
    InFile {
        /// The file.
        path: String,
        /// What is wrong with it.
        #[source]
        source: Box<DbcLoadError>,
    },
    /// Two messages would answer the same identifier.
    #[error("DBC defines id {id:#x} (extended: {extended}) twice: {first} and {second}")]
    DuplicateId {
        /// Identifier without flag bits.
        id: u32,
        /// 29-bit identifier.
        extended: bool,
        /// Name of the first message.
        first: String,
        /// Name of the second message.
        second: String,
    },
    /// A signal does not fit in its message or has an unusable size or factor.
    #[error("signal {message}.{signal} is invalid: {reason}")]
    BadSignal {
        /// Message name.
        message: String,
        /// Signal name.
        signal: String,
        /// What is wrong.
        reason: String,
    },
    /// A message has a size no CAN frame can have, or uses an unsupported feature.
    #[error("message {message} is invalid: {reason}")]
    BadMessage {
        /// Message name.
        message: String,
        /// What is wrong.
        reason: String,
    },
    /// A message with a `DrivebyRole` lacks a signal that role needs, or the signal has the wrong unit.
    #[error("message {message} (role {role}) needs signal {signal}: {reason}")]
    RoleSignal {
        /// Message name.
        message: String,
        /// The `DrivebyRole` value.
        role: String,
        /// Signal name the role needs.
        signal: String,
        /// What is wrong.
        reason: String,
    },
}

/// Why a frame could not be decoded or values could not be encoded.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CodecError {
    /// No message in the DBC has this identifier (nor, for J1939 messages, this PGN).
    #[error("unknown CAN id {id:#x} (extended: {extended})")]
    UnknownId {
        /// Identifier without flag bits.
        id: u32,
        /// 29-bit identifier.
        extended: bool,
    },
    /// The frame's payload length differs from the DBC's message size.
    #[error("wrong length for {message} (id {id:#x}): expected {expected} bytes, got {got}")]
    WrongLength {
        /// Message name.
        message: String,
        /// Identifier without flag bits.
        id: u32,
        /// DBC message size.
        expected: usize,
        /// Received payload length.
        got: usize,
    },
    /// No message of this name.
    #[error("unknown message name {0}")]
    UnknownMessage(String),
    /// No signal of this name in the message.
    #[error("message {message} has no signal {signal}")]
    UnknownSignal {
        /// Message name.
        message: String,
        /// Signal name.
        signal: String,
    },
    /// Encoding needs a value for every signal.
    #[error("no value given for signal {message}.{signal}")]
    MissingSignal {
        /// Message name.
        message: String,
        /// Signal name.
        signal: String,
    },
    /// A value outside the signal's DBC range or outside what its bits can hold.
    #[error("value {value} for {message}.{signal} is out of range [{min}, {max}]")]
    OutOfRange {
        /// Message name.
        message: String,
        /// Signal name.
        signal: String,
        /// The value given.
        value: f64,
        /// Smallest value accepted.
        min: f64,
        /// Largest value accepted.
        max: f64,
    },
    /// An identifier too large for its kind.
    #[error("CAN id {id:#x} does not fit a {} identifier", if *.extended { "29-bit" } else { "11-bit" })]
    IdOutOfRange {
        /// The identifier.
        id: u32,
        /// 29-bit identifier.
        extended: bool,
    },
    /// A payload length that no frame of this kind can have.
    #[error("invalid payload length {len} for id {id:#x} (fd: {fd})")]
    InvalidFrameLength {
        /// The identifier.
        id: u32,
        /// CAN FD frame.
        fd: bool,
        /// The length given.
        len: usize,
    },
    /// A typed record that no message in the DBC can carry (no message with that role, node or sample count).
    #[error("no DBC message carries {0}")]
    NoMessageForRecord(String),
}
