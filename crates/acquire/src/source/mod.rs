//! Frame sources: where received frames come from. Each adapter turns its medium (a SocketCAN
//! socket, a candump log, an MCAP recording, the simulator) into the same stream of
//! [`SourceEvent`]s, so everything downstream is one code path.

pub mod candump;
mod candump_line;
pub mod mcap_replay;
pub mod sim;
pub mod sim_route;
pub mod socket;

use driveby_wire::can::CanFrame;
use driveby_wire::topics::SimTruthMsg;

use crate::error::SourceError;

/// SocketCAN error class bit: the controller went bus-off.
pub const CAN_ERR_BUSOFF: u32 = 0x0000_0040;

/// What a received frame carried.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RxKind {
    /// A data frame (classic or FD).
    Data(CanFrame),
    /// A remote transmission request (no data; counted, never decoded).
    Remote {
        /// Identifier without flag bits.
        id: u32,
        /// 29-bit identifier.
        extended: bool,
    },
    /// A CAN error frame; `class` holds the SocketCAN error class bits of its id.
    Error {
        /// Error class bits (`CAN_ERR_*`).
        class: u32,
    },
}

/// One frame with its receive time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RxFrame {
    /// Receive time (kernel timestamp, log time or simulated time), ns since the UNIX epoch.
    pub t_ns: u64,
    /// The frame.
    pub kind: RxKind,
}

/// What a source yields.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceEvent {
    /// A frame.
    Frame(RxFrame),
    /// Ground truth of a simulated crossing that starts at `t_ns`.
    Truth(SimTruthMsg),
    /// A record the source could not parse (counted and skipped).
    Malformed {
        /// What was wrong.
        reason: String,
    },
    /// Nothing arrived for a while (live sources only); `now_ns` is the host time.
    Idle {
        /// Host time, ns since the UNIX epoch.
        now_ns: u64,
    },
}

/// A stream of received frames.
pub trait FrameSource {
    /// The next event; `Ok(None)` when a file or simulator source is exhausted.
    fn next_event(&mut self) -> Result<Option<SourceEvent>, SourceError>;
    /// Interface name recorded with each frame (`can0`, the logged device, `sim`).
    fn iface(&self) -> &str;
    /// A live bus: time comes from the host clock, not the data.
    fn is_live(&self) -> bool {
        false
    }
}

/// Host wall time, ns since the UNIX epoch.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}
