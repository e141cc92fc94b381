//! SocketCAN adapter: a CAN FD raw socket (classic and FD frames) with kernel receive
//! timestamps and error frames enabled, plus a transmitter for the virtual sensor.

use std::io::ErrorKind;
use std::time::{Duration, UNIX_EPOCH};

use driveby_wire::can::CanFrame;
use socketcan::{
    CanAnyFrame, CanDataFrame, CanFdFrame, CanFdSocket, EmbeddedFrame, ExtendedId, Frame, Id,
    Socket, SocketOptions, StandardId,
};

use super::{FrameSource, RxFrame, RxKind, SourceEvent, now_ns};
use crate::error::SourceError;

/// EAFNOSUPPORT: the kernel has no AF_CAN.
const EAFNOSUPPORT: i32 = 97;
/// How long a read waits before reporting [`SourceEvent::Idle`].
const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// Turns a socketcan frame into ours.
pub fn rx_kind(frame: &CanAnyFrame) -> Result<RxKind, String> {
    let data = |id: u32, ext: bool, fd: bool, bytes: &[u8]| {
        CanFrame::new(id, ext, fd, bytes)
            .map(RxKind::Data)
            .map_err(|e| e.to_string())
    };
    match frame {
        CanAnyFrame::Normal(f) => data(f.raw_id(), f.is_extended(), false, f.data()),
        CanAnyFrame::Fd(f) => data(f.raw_id(), f.is_extended(), true, f.data()),
        CanAnyFrame::Error(f) => Ok(RxKind::Error {
            class: f.id_word() & socketcan::id::ERR_MASK_ALL,
        }),
        CanAnyFrame::Remote(f) => Ok(RxKind::Remote {
            id: f.raw_id(),
            extended: f.is_extended(),
        }),
    }
}

/// Our frame as a socketcan frame, for transmission.
pub fn to_socketcan(frame: &CanFrame) -> Option<CanAnyFrame> {
    let id: Id = if frame.extended {
        ExtendedId::new(frame.id)?.into()
    } else {
        StandardId::new(u16::try_from(frame.id).ok()?)?.into()
    };
    if frame.fd {
        CanFdFrame::new(id, frame.data()).map(CanAnyFrame::Fd)
    } else {
        CanDataFrame::new(id, frame.data()).map(CanAnyFrame::Normal)
    }
}

/// Opens an FD-capable raw socket on `iface`, telling "no SocketCAN at all" apart from
/// "no such interface".
fn open_socket(iface: &str) -> Result<CanFdSocket, SourceError> {
    // Binding to interface index 0 (all interfaces) only fails when AF_CAN itself is missing.
    if let Err(e) = CanFdSocket::open_iface(0)
        && e.raw_os_error() == Some(EAFNOSUPPORT)
    {
        return Err(SourceError::NoSocketCan {
            iface: iface.to_owned(),
            source: e,
        });
    }
    CanFdSocket::open(iface).map_err(|source| SourceError::Interface {
        iface: iface.to_owned(),
        source,
    })
}

/// A live SocketCAN interface.
pub struct SocketCanSource {
    iface: String,
    socket: CanFdSocket,
}

impl SocketCanSource {
    /// Opens `iface` with error frames and receive timestamps enabled.
    pub fn open(iface: &str) -> Result<Self, SourceError> {
        let socket = open_socket(iface)?;
        let setup = |r: std::io::Result<()>| {
            r.map_err(|source| SourceError::Interface {
                iface: iface.to_owned(),
                source,
            })
        };
        setup(socket.set_error_mask(socketcan::id::ERR_MASK_ALL))?;
        setup(socket.set_recv_timestamp(true))?;
        setup(socket.set_read_timeout(READ_TIMEOUT))?;
        Ok(Self {
            iface: iface.to_owned(),
            socket,
        })
    }
}

impl FrameSource for SocketCanSource {
    fn next_event(&mut self) -> Result<Option<SourceEvent>, SourceError> {
        match self.socket.read_frame_with_timestamp() {
            Ok((frame, at)) => {
                let t_ns = at
                    .duration_since(UNIX_EPOCH)
                    .map_or_else(|_| now_ns(), |d| d.as_nanos() as u64);
                Ok(Some(match rx_kind(&frame) {
                    Ok(kind) => SourceEvent::Frame(RxFrame { t_ns, kind }),
                    Err(reason) => SourceEvent::Malformed { reason },
                }))
            }
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                Ok(Some(SourceEvent::Idle { now_ns: now_ns() }))
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {
                Ok(Some(SourceEvent::Idle { now_ns: now_ns() }))
            }
            Err(source) => Err(SourceError::Read {
                iface: self.iface.clone(),
                source,
            }),
        }
    }

    fn iface(&self) -> &str {
        &self.iface
    }

    fn is_live(&self) -> bool {
        true
    }
}

/// Transmits frames on an interface (the simulator as a virtual sensor on vcan or can).
pub struct CanTransmitter {
    iface: String,
    socket: CanFdSocket,
}

impl CanTransmitter {
    /// Opens `iface` for sending.
    pub fn open(iface: &str) -> Result<Self, SourceError> {
        Ok(Self {
            iface: iface.to_owned(),
            socket: open_socket(iface)?,
        })
    }

    /// Sends one frame, waiting while the transmit queue is full.
    pub fn send(&self, frame: &CanFrame) -> Result<(), SourceError> {
        let Some(f) = to_socketcan(frame) else {
            return Err(SourceError::Read {
                iface: self.iface.clone(),
                source: std::io::Error::new(ErrorKind::InvalidInput, "frame not representable"),
            });
        };
        self.socket
            .write_frame_insist(&f)
            .map_err(|source| SourceError::Read {
                iface: self.iface.clone(),
                source,
            })
    }
}
