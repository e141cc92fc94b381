//! MCAP recordings as a source: the raw `/can/frames` topic is replayed (decoded topics are
//! derived again, so replay exercises the same decode path), and `/sim/truth` passes through.
//! A truncated recording replays up to its last complete chunk.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use driveby_wire::can::{CanFrame, hex_decode};
use driveby_wire::topics::{CAN_FRAMES, CanFrameMsg, SIM_TRUTH, SimTruthMsg};
use mcap::sans_io::LinearReaderOptions;

use super::{FrameSource, RxFrame, RxKind, SourceEvent};
use crate::error::SourceError;

/// The 8 bytes every MCAP file starts with.
const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Frames of an MCAP recording, in file order.
pub struct McapSource {
    path: PathBuf,
    reader: mcap::io::MessageReader<BufReader<File>>,
    iface: String,
    done: bool,
}

impl McapSource {
    /// Opens the recording.
    pub fn open(path: &Path) -> Result<Self, SourceError> {
        let file = File::open(path).map_err(|source| SourceError::File {
            what: "MCAP recording",
            path: path.to_owned(),
            source,
        })?;
        let mut magic = [0u8; 8];
        if std::io::Read::read_exact(&mut &file, &mut magic).is_err() || &magic != MCAP_MAGIC {
            return Err(SourceError::Mcap {
                path: path.to_owned(),
                reason: "not an MCAP file (no MCAP magic at the start)".to_owned(),
            });
        }
        let file = File::open(path).map_err(|source| SourceError::File {
            what: "MCAP recording",
            path: path.to_owned(),
            source,
        })?;
        let options = LinearReaderOptions::default().with_skip_end_magic(true);
        Ok(Self {
            path: path.to_owned(),
            reader: mcap::io::MessageReader::new_with_options(BufReader::new(file), options),
            iface: "mcap".to_owned(),
            done: false,
        })
    }

    fn frame(&mut self, data: &[u8]) -> SourceEvent {
        let parsed: Result<CanFrameMsg, String> =
            serde_json::from_slice(data).map_err(|e| e.to_string());
        let frame = parsed.and_then(|m| {
            let bytes = hex_decode(&m.data_hex).ok_or("data_hex is not hex")?;
            let f = CanFrame::new(m.id, m.extended, m.fd, &bytes).map_err(|e| e.to_string())?;
            Ok((m.t_ns, m.iface, f))
        });
        match frame {
            Ok((t_ns, iface, f)) => {
                if self.iface != iface {
                    self.iface = iface;
                }
                SourceEvent::Frame(RxFrame {
                    t_ns,
                    kind: RxKind::Data(f),
                })
            }
            Err(e) => SourceEvent::Malformed {
                reason: format!(
                    "{}: bad {} message: {e}",
                    self.path.display(),
                    CAN_FRAMES.name
                ),
            },
        }
    }
}

impl FrameSource for McapSource {
    fn next_event(&mut self) -> Result<Option<SourceEvent>, SourceError> {
        while !self.done {
            let message = match self.reader.next() {
                None => break,
                Some(Ok(m)) => m,
                Some(Err(e)) => {
                    // A truncated or damaged tail ends the replay; what came before stands.
                    tracing::warn!(path = %self.path.display(), error = %e, "recording ends early");
                    self.done = true;
                    break;
                }
            };
            if message.channel.topic == CAN_FRAMES.name {
                return Ok(Some(self.frame(&message.data)));
            }
            if message.channel.topic == SIM_TRUTH.name {
                return Ok(Some(
                    match serde_json::from_slice::<SimTruthMsg>(&message.data) {
                        Ok(t) => SourceEvent::Truth(t),
                        Err(e) => SourceEvent::Malformed {
                            reason: format!(
                                "{}: bad {} message: {e}",
                                self.path.display(),
                                SIM_TRUTH.name
                            ),
                        },
                    },
                ));
            }
        }
        Ok(None)
    }

    fn iface(&self) -> &str {
        &self.iface
    }
}
