//! `candump -L` log files as a source: `(seconds.micros) iface ID#DATA` lines, parsed by
//! `socketcan::dump`. A malformed line is reported and skipped, never fatal.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use socketcan::dump::{ParseError, Reader};

use super::socket::rx_kind;
use super::{FrameSource, RxFrame, SourceEvent};
use crate::error::SourceError;

/// Frames of a candump log, in file order.
pub struct CandumpSource {
    path: PathBuf,
    reader: Reader<BufReader<File>>,
    iface: String,
    line: u64,
}

impl CandumpSource {
    /// Opens the log.
    pub fn open(path: &Path) -> Result<Self, SourceError> {
        let reader = Reader::from_file(path).map_err(|source| SourceError::File {
            what: "candump log",
            path: path.to_owned(),
            source,
        })?;
        Ok(Self {
            path: path.to_owned(),
            reader,
            iface: "candump".to_owned(),
            line: 0,
        })
    }
}

impl FrameSource for CandumpSource {
    fn next_event(&mut self) -> Result<Option<SourceEvent>, SourceError> {
        self.line += 1;
        match self.reader.next_record() {
            Ok(None) => Ok(None),
            Ok(Some(rec)) => {
                if self.iface != rec.device {
                    self.iface = rec.device;
                }
                let t_ns = rec.t_us.saturating_mul(1000);
                Ok(Some(match rx_kind(&rec.frame) {
                    Ok(kind) => SourceEvent::Frame(RxFrame { t_ns, kind }),
                    Err(reason) => SourceEvent::Malformed {
                        reason: format!("{} line {}: {reason}", self.path.display(), self.line),
                    },
                }))
            }
            Err(ParseError::Io(source)) => Err(SourceError::File {
                what: "candump log",
                path: self.path.clone(),
                source,
            }),
            Err(e) => Ok(Some(SourceEvent::Malformed {
                reason: format!("{} line {}: {e}", self.path.display(), self.line),
            })),
        }
    }

    fn iface(&self) -> &str {
        &self.iface
    }
}
