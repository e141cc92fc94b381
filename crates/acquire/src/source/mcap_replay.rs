//! MCAP recordings as a source: the raw `/can/frames` topic (a frame a message in older
//! recordings, batches of frames in newer ones) is replayed (decoded topics are
//! derived again, so replay exercises the same decode path), and `/sim/truth` passes through.
//! The file is streamed through wire's hardened reader: a damaged record is a `Malformed`
//! event naming its byte offset (counted like any bad frame), and replay goes on with every
//! chunk that still validates; a truncated recording replays up to its last complete chunk.

use std::collections::VecDeque;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use driveby_wire::can::{CanFrame, hex_decode};
use driveby_wire::mcap_read::{McapItem, McapReadError, McapReader, ReadOptions};
use driveby_wire::topics::{CAN_FRAMES, CanFramesMsg, Decode, SIM_TRUTH, SimTruthMsg};

use super::{FrameSource, RxFrame, RxKind, SourceEvent};
use crate::error::SourceError;

/// Frames of an MCAP recording, in file order.
pub struct McapSource {
    path: PathBuf,
    reader: McapReader<BufReader<File>>,
    iface: String,
    /// Frames of the last `/can/frames` message not yet returned.
    queue: VecDeque<SourceEvent>,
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
            queue: VecDeque::new(),
        })
    }

    /// Queues the frames of one `/can/frames` message (one in older recordings, a batch in
    /// newer ones), or a `Malformed` event if it does not decode.
    fn frames(&mut self, encoding: &str, data: &[u8]) {
        let bad = |path: &Path, e: String| SourceEvent::Malformed {
            reason: format!("{}: bad {} message: {e}", path.display(), CAN_FRAMES.name),
        };
        let batch = match CanFramesMsg::decode(encoding, data) {
            Ok(b) => b,
            Err(e) => {
                self.queue.push_back(bad(&self.path, e.to_string()));
                return;
            }
        };
        for m in batch.frames {
            let frame = hex_decode(&m.data_hex)
                .ok_or_else(|| "data_hex is not hex".to_owned())
                .and_then(|bytes| {
                    CanFrame::new(m.id, m.extended, m.fd, &bytes).map_err(|e| e.to_string())
                });
            match frame {
                Ok(f) => {
                    if self.iface != m.iface {
                        self.iface = m.iface;
                    }
                    self.queue.push_back(SourceEvent::Frame(RxFrame {
                        t_ns: m.t_ns,
                        kind: RxKind::Data(f),
                    }));
                }
                Err(e) => self.queue.push_back(bad(&self.path, e)),
            }
        }
    }
}

impl FrameSource for McapSource {
    fn next_event(&mut self) -> Result<Option<SourceEvent>, SourceError> {
        loop {
            if let Some(event) = self.queue.pop_front() {
                return Ok(Some(event));
            }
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
                self.frames(&message.channel.message_encoding, &message.data);
                continue;
            }
            if message.channel.topic == SIM_TRUTH.name {
                return Ok(Some(
                    match SimTruthMsg::decode(&message.channel.message_encoding, &message.data) {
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
