//! candump log files as a source: a byte-line reader (invalid UTF-8 and overlong lines cost
//! only their own line, and line numbers stay right after them) over [`parse_line`]. A line
//! that holds no frame is reported with its file and line number, counted and skipped; only a
//! failing read ends a replay.

use std::fs::File;
use std::io::{BufRead, BufReader, ErrorKind};
use std::path::{Path, PathBuf};

pub use super::candump_line::{LineError, LoggedFrame, Record, parse_line};
use super::{FrameSource, RxFrame, RxKind, SourceEvent};
use crate::error::SourceError;

/// Longest line accepted: a CAN FD frame in the long layout with an ASCII column is under 400
/// bytes, so anything near this is not a frame.
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// One line of a byte stream.
#[derive(Debug, PartialEq, Eq)]
pub struct Line<'a> {
    /// 1-based line number.
    pub number: u64,
    /// The bytes without the line break, or [`LineError::TooLong`] (the rest was skipped).
    pub bytes: Result<&'a [u8], LineError>,
}

/// Splits a byte stream into lines of at most `max` bytes without assuming any encoding.
pub struct LineReader<R> {
    inner: R,
    max: usize,
    number: u64,
    buf: Vec<u8>,
}

impl<R: BufRead> LineReader<R> {
    /// Lines of `inner`, each at most `max` bytes.
    pub fn new(inner: R, max: usize) -> Self {
        Self {
            inner,
            max,
            number: 0,
            buf: Vec::new(),
        }
    }

    /// The next line; `Ok(None)` at the end of the stream.
    pub fn next_line(&mut self) -> std::io::Result<Option<Line<'_>>> {
        self.buf.clear();
        let (mut any, mut overlong) = (false, false);
        loop {
            let chunk = match self.inner.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if chunk.is_empty() {
                break;
            }
            any = true;
            let newline = chunk.iter().position(|&b| b == b'\n');
            let take = newline.unwrap_or(chunk.len());
            if !overlong {
                if self.buf.len() + take > self.max {
                    overlong = true;
                    self.buf.clear();
                } else {
                    self.buf.extend_from_slice(&chunk[..take]);
                }
            }
            self.inner.consume(take + usize::from(newline.is_some()));
            if newline.is_some() {
                break;
            }
        }
        if !any {
            return Ok(None);
        }
        self.number += 1;
        let bytes = if overlong {
            Err(LineError::TooLong { max: self.max })
        } else {
            Ok(self.buf.strip_suffix(b"\r").unwrap_or(&self.buf))
        };
        Ok(Some(Line {
            number: self.number,
            bytes,
        }))
    }
}

/// Frames of a candump log, in file order.
pub struct CandumpSource {
    path: PathBuf,
    lines: LineReader<BufReader<File>>,
    iface: String,
}

impl CandumpSource {
    /// Opens the log.
    pub fn open(path: &Path) -> Result<Self, SourceError> {
        let file = File::open(path).map_err(|source| SourceError::File {
            what: "candump log",
            path: path.to_owned(),
            source,
        })?;
        Ok(Self {
            path: path.to_owned(),
            lines: LineReader::new(BufReader::new(file), MAX_LINE_BYTES),
            iface: "candump".to_owned(),
        })
    }
}

/// The receive kind of a logged frame.
pub fn logged_kind(frame: &LoggedFrame) -> RxKind {
    match *frame {
        LoggedFrame::Data(f) => RxKind::Data(f),
        LoggedFrame::Remote { id, extended, .. } => RxKind::Remote { id, extended },
        LoggedFrame::Error { class } => RxKind::Error { class },
    }
}

impl FrameSource for CandumpSource {
    fn next_event(&mut self) -> Result<Option<SourceEvent>, SourceError> {
        loop {
            let line = match self.lines.next_line() {
                Ok(Some(line)) => line,
                Ok(None) => return Ok(None),
                Err(source) => {
                    return Err(SourceError::File {
                        what: "candump log",
                        path: self.path.clone(),
                        source,
                    });
                }
            };
            let number = line.number;
            let parsed = line.bytes.and_then(parse_line);
            let error = match parsed {
                Ok(rec) => {
                    if let Some(i) = rec.iface
                        && i != self.iface
                    {
                        self.iface = i.to_owned();
                    }
                    return Ok(Some(SourceEvent::Frame(RxFrame {
                        t_ns: rec.t_ns,
                        kind: logged_kind(&rec.frame),
                    })));
                }
                Err(LineError::Empty) => continue,
                Err(e) => e,
            };
            return Ok(Some(SourceEvent::Malformed {
                reason: format!("{} line {number}: {error}", self.path.display()),
            }));
        }
    }

    fn iface(&self) -> &str {
        &self.iface
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(input: &[u8], max: usize) -> Vec<(u64, Result<Vec<u8>, LineError>)> {
        let mut r = LineReader::new(input, max);
        let mut v = Vec::new();
        while let Some(l) = r.next_line().expect("in-memory read") {
            v.push((l.number, l.bytes.map(<[u8]>::to_vec)));
        }
        v
    }

    #[test]
    fn line_numbers_survive_overlong_lines_and_any_bytes() {
        let mut input = b"a\r\n\xff\xfe\n".to_vec();
        input.extend(std::iter::repeat_n(b'x', 100));
        input.extend(b"\n\nlast");
        let got = lines(&input, 10);
        assert_eq!(
            got,
            vec![
                (1, Ok(b"a".to_vec())),
                (2, Ok(b"\xff\xfe".to_vec())),
                (3, Err(LineError::TooLong { max: 10 })),
                (4, Ok(Vec::new())),
                (5, Ok(b"last".to_vec())),
            ]
        );
        // A line of exactly the limit is accepted; small reads split it anywhere.
        let reader = std::io::BufReader::with_capacity(3, &b"0123456789\n01234567890\nz"[..]);
        let mut r = LineReader::new(reader, 10);
        let mut v = Vec::new();
        while let Some(l) = r.next_line().expect("in-memory read") {
            v.push((l.number, l.bytes.map(<[u8]>::to_vec)));
        }
        assert_eq!(
            v,
            vec![
                (1, Ok(b"0123456789".to_vec())),
                (2, Err(LineError::TooLong { max: 10 })),
                (3, Ok(b"z".to_vec())),
            ]
        );
    }
}
