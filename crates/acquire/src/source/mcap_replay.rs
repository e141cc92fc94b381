//! MCAP recordings as a source: the raw `/can/frames` topic is replayed (decoded topics are
//! derived again, so replay exercises the same decode path), and `/sim/truth` passes through.
//! The file is streamed through wire's hardened reader: a damaged record is a `Malformed`
//! event naming its byte offset (counted like any bad frame), and replay goes on with every
//! chunk that still validates; a truncated recording replays up to its last complete chunk.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use driveby_wire::can::{CanFrame, hex_decode};
use driveby_wire::mcap_read::{McapItem, McapReadError, McapReader, ReadOptions};
use driveby_wire::topics::{CAN_FRAMES, CanFrameMsg, SIM_TRUTH, SimTruthMsg};

use super::{FrameSource, RxFrame, RxKind, SourceEvent};
use crate::error::SourceError;

/// Frames of an MCAP recording, in file order.
pub struct McapSource {
    path: PathBuf,
    reader: McapReader<BufReader<File>>,
    iface: String,
}

impl McapSource {
    /// Opens the recording.
    pub fn open(path: &Path) -> Result<Self, SourceError> {
        let reader = McapReader::open(path, ReadOptions::default()).map_err(|e| match e {
            McapReadError::Io { source, .. } => SourceError::File {
                what: "MCAP recording",
                path: path.to_owned(),
                source,
            },
            other => SourceError::Mcap(other),
        })?;
        Ok(Self {
            path: path.to_owned(),
            reader,
            iface: "mcap".to_owned(),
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
        loop {
            let message = match self.reader.next() {
                None => break,
                Some(Ok(McapItem::Message(m))) => m,
                Some(Ok(McapItem::Metadata(_))) => continue,
                Some(Err(McapReadError::Io { source, .. })) => {
                    return Err(SourceError::File {
                        what: "MCAP recording",
                        path: self.path.clone(),
                        source,
                    });
                }
                Some(Err(e)) => {
                    // Damage is counted like a bad frame; reading goes on after it.
                    tracing::warn!(error = %e, "damaged recording");
                    return Ok(Some(SourceEvent::Malformed {
                        reason: e.to_string(),
                    }));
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
