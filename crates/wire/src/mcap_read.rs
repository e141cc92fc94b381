//! The one hardened reader of MCAP recordings, used by every tool that reads them (`analyze`,
//! `recover`, replay, the daemon's `mcap:` source). It streams the file record by record, so a
//! day's recording is never held in memory, and it treats every length in the file as a claim to
//! check, never as an allocation to make.
//!
//! What it guarantees, on any input:
//!
//! - no panic and no allocation larger than the record-length limit
//!   ([`ReadOptions::record_length_limit`], 64 MiB by default) or than the bytes the file
//!   still holds after a record's header;
//! - every chunk's CRC is checked (by mcap's sans-io `LinearReader`) before any of its messages
//!   is delivered: a chunk is delivered whole or not at all;
//! - a corrupt record is reported as [`McapReadError::Corrupt`] naming the file and the byte
//!   offset, counted in [`ReadStats::corrupt`], and reading goes on.
//!
//! How it goes on: after a corrupt record the lengths around it cannot be trusted, so the reader
//! scans forward from the byte after the corrupt record's start for the next chunk whose header
//! is in bounds and whose CRC validates, and resumes normal reading there. Every message before
//! the corruption is delivered; messages of the damaged chunk are lost; messages of later intact
//! chunks are delivered if their channel was defined before (our recorder defines each channel
//! in the chunk of its first message). A file that ends without its data-end record is reported
//! as truncated. The summary section is not read: it only repeats what the data section holds.
//!
//! ```
//! use std::io::Cursor;
//! use driveby_wire::mcap_read::{McapItem, McapReader, ReadOptions};
//!
//! let mut bytes = Vec::new();
//! {
//!     let mut w = mcap::Writer::new(Cursor::new(&mut bytes))?;
//!     let ch = w.add_channel(0, "/t", "json", &Default::default())?;
//!     w.write_to_known_channel(
//!         &mcap::records::MessageHeader { channel_id: ch, sequence: 0, log_time: 5, publish_time: 5 },
//!         b"{}",
//!     )?;
//!     w.finish()?;
//! }
//! let mut reader = McapReader::new(Cursor::new(&bytes), "mem.mcap", ReadOptions::default())?;
//! let Some(Ok(McapItem::Message(m))) = reader.next() else { panic!("one message") };
//! assert_eq!((m.channel.topic.as_str(), m.log_time), ("/t", 5));
//! assert!(reader.next().is_none());
//! assert_eq!(reader.stats().corrupt, 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod layout;
mod resync;
mod summary;

use std::borrow::Cow;
use std::collections::{HashMap, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;
use std::sync::Arc;

use mcap::records::{Metadata, Record, op};
use mcap::{Channel, Message, Schema};

use layout::{ChunkOpener, RECORD_HEADER_LEN, check_chunk, check_record_layout};

/// The 8 bytes every MCAP file starts with.
pub const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Default record-length limit: no record or decompressed chunk may be larger, 64 MiB.
pub const DEFAULT_RECORD_LENGTH_LIMIT: usize = 64 << 20;

/// Options of [`McapReader`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadOptions {
    /// Largest record, or decompressed chunk, accepted, bytes.
    pub record_length_limit: usize,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            record_length_limit: DEFAULT_RECORD_LENGTH_LIMIT,
        }
    }
}

impl ReadOptions {
    /// Sets the record-length limit, bytes.
    pub fn with_record_length_limit(mut self, bytes: usize) -> Self {
        self.record_length_limit = bytes;
        self
    }
}

/// Why a recording, or part of it, could not be read.
#[derive(Debug, thiserror::Error)]
pub enum McapReadError {
    /// The file does not start with the MCAP magic (fatal).
    #[error("{origin}: not an MCAP file (no MCAP magic at byte 0)")]
    NotMcap {
        /// The file.
        origin: String,
    },
    /// Reading the file failed (fatal: iteration ends after it).
    #[error("{origin}: cannot read at byte {offset}: {source}")]
    Io {
        /// The file.
        origin: String,
        /// Where.
        offset: u64,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A record is damaged; reading goes on after it.
    #[error("{origin}: byte {offset}: {what}")]
    Corrupt {
        /// The file.
        origin: String,
        /// Offset of the damaged record (or of the end of a truncated file).
        offset: u64,
        /// What is wrong.
        what: String,
    },
}

/// One thing read from a recording.
#[derive(Debug)]
pub enum McapItem {
    /// A message, with its channel (and the channel's schema).
    Message(Message<'static>),
    /// A metadata record (the recorder writes `driveby.recording`).
    Metadata(Metadata),
}

/// What a reader has seen so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReadStats {
    /// Messages delivered.
    pub messages: u64,
    /// Corrupt records reported.
    pub corrupt: u64,
    /// Bytes passed over while looking for the next valid chunk.
    pub skipped_bytes: u64,
}

/// Streams the messages and metadata of an MCAP file; see the module documentation.
pub struct McapReader<R> {
    src: R,
    /// Position of `src`.
    src_at: u64,
    origin: String,
    file_len: u64,
    /// Start of the next record to read.
    pos: u64,
    limit: usize,
    /// Looking for the next valid chunk after a corruption.
    resync: bool,
    /// Start of the last chunk delivered.
    last_chunk_at: Option<u64>,
    done: bool,
    seen_data_end: bool,
    schemas: HashMap<u16, Arc<Schema<'static>>>,
    channels: HashMap<u16, Arc<Channel<'static>>>,
    /// Channels defined in the summary section (CRC-checked), for messages whose definition
    /// was in a lost chunk.
    summary_channels: HashMap<u16, Arc<Channel<'static>>>,
    queue: VecDeque<Result<McapItem, McapReadError>>,
    stats: ReadStats,
    /// Opens the chunks, one decompression context for the whole file (out only while a chunk
    /// is being opened).
    opener: Option<ChunkOpener>,
    /// The chunk being opened (opcode, length, body), its allocation kept between chunks.
    chunk: Vec<u8>,
}

impl McapReader<BufReader<File>> {
    /// Opens the file at `path`.
    pub fn open(path: &Path, options: ReadOptions) -> Result<Self, McapReadError> {
        let origin = path.display().to_string();
        let file = File::open(path).map_err(|source| McapReadError::Io {
            origin: origin.clone(),
            offset: 0,
            source,
        })?;
        Self::new(BufReader::with_capacity(1 << 16, file), origin, options)
    }
}

impl<R: Read + Seek> McapReader<R> {
    /// Reads from `src`; `origin` names it in errors. Fails only if `src` is not MCAP.
    pub fn new(
        mut src: R,
        origin: impl Into<String>,
        options: ReadOptions,
    ) -> Result<Self, McapReadError> {
        let origin = origin.into();
        let io = |offset, source| McapReadError::Io {
            origin: origin.clone(),
            offset,
            source,
        };
        let file_len = src.seek(SeekFrom::End(0)).map_err(|e| io(0, e))?;
        src.seek(SeekFrom::Start(0)).map_err(|e| io(0, e))?;
        let mut magic = [0u8; 8];
        if file_len < 8 || src.read_exact(&mut magic).is_err() || &magic != MCAP_MAGIC {
            return Err(McapReadError::NotMcap { origin });
        }
        let limit = options.record_length_limit;
        let summary_channels = summary::channels(&mut src, file_len, limit).unwrap_or_default();
        src.seek(SeekFrom::Start(8)).map_err(|e| io(8, e))?;
        Ok(Self {
            src,
            src_at: 8,
            origin,
            file_len,
            pos: 8,
            limit,
            resync: false,
            last_chunk_at: None,
            done: false,
            seen_data_end: false,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            summary_channels,
            queue: VecDeque::new(),
            stats: ReadStats::default(),
            opener: Some(ChunkOpener::new(limit)),
            chunk: Vec::new(),
        })
    }

    /// What has been read so far.
    pub fn stats(&self) -> ReadStats {
        self.stats
    }

    /// The file's name as used in errors.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    fn corrupt(&mut self, offset: u64, what: String) {
        self.stats.corrupt += 1;
        self.queue.push_back(Err(McapReadError::Corrupt {
            origin: self.origin.clone(),
            offset,
            what,
        }));
    }

    fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> std::io::Result<()> {
        if offset != self.src_at {
            let delta = i64::try_from(i128::from(offset) - i128::from(self.src_at))
                .map_err(|_| std::io::Error::other("seek out of range"))?;
            self.src.seek_relative(delta)?;
        }
        self.src_at = offset;
        self.src.read_exact(buf)?;
        self.src_at = offset + buf.len() as u64;
        Ok(())
    }

    /// Reads the `len`-byte body of the record at `offset`: the caller has checked `len`.
    fn read_body(&mut self, offset: u64, len: usize) -> std::io::Result<Vec<u8>> {
        let mut body = vec![0u8; len];
        self.read_at(offset + RECORD_HEADER_LEN as u64, &mut body)?;
        Ok(body)
    }

    /// Checks a record's length against the limit and the file; the error says which failed.
    fn check_len(&self, offset: u64, opcode: u8, len: u64) -> Result<usize, String> {
        let room = self.file_len - offset - RECORD_HEADER_LEN as u64;
        if len > room {
            return Err(format!(
                "record 0x{opcode:02x} claims {len} bytes, the file holds {room} after its header \
                 (truncated or forged length)"
            ));
        }
        if len > self.limit as u64 {
            return Err(format!(
                "record 0x{opcode:02x} claims {len} bytes, over the {}-byte record limit",
                self.limit
            ));
        }
        Ok(len as usize)
    }

    /// Reads one record at `self.pos` in normal mode, queueing what it yields.
    fn step(&mut self) -> std::io::Result<()> {
        let offset = self.pos;
        let left = self.file_len - offset;
        if left == 0 {
            if !self.seen_data_end && self.stats.corrupt == 0 {
                self.corrupt(
                    offset,
                    "file ends without a data-end record (truncated after the last complete record)"
                        .to_owned(),
                );
            }
            self.done = true;
            return Ok(());
        }
        if left < RECORD_HEADER_LEN as u64 {
            self.corrupt(
                offset,
                format!("file ends inside a record header ({left} bytes)"),
            );
            self.done = true;
            return Ok(());
        }
        let mut header = [0u8; RECORD_HEADER_LEN];
        self.read_at(offset, &mut header)?;
        let opcode = header[0];
        let mut len = [0u8; 8];
        len.copy_from_slice(&header[1..]);
        let len = u64::from_le_bytes(len);
        if !(op::HEADER..=op::DATA_END).contains(&opcode) && opcode < 0x80 {
            self.corrupt(offset, format!("unknown record opcode 0x{opcode:02x}"));
            self.start_resync(offset);
            return Ok(());
        }
        let len = match self.check_len(offset, opcode, len) {
            Ok(len) => len,
            Err(what) => {
                if opcode == op::CHUNK && self.repair_chunk_len(offset, len)? {
                    return Ok(());
                }
                self.corrupt(offset, what);
                self.start_resync(offset);
                return Ok(());
            }
        };
        let next = offset + (RECORD_HEADER_LEN + len) as u64;
        match opcode {
            op::DATA_END | op::FOOTER => {
                let expected = if opcode == op::DATA_END { 4 } else { 20 };
                if len != expected {
                    self.corrupt(
                        offset,
                        format!("record 0x{opcode:02x} has length {len}, expected {expected}"),
                    );
                    self.start_resync(offset);
                } else {
                    // The data section is over; the summary only repeats it.
                    self.seen_data_end = true;
                    self.done = true;
                }
            }
            op::CHUNK => {
                if self.repair_chunk_len(offset, len as u64)? {
                    return Ok(());
                }
                let body = self.read_body(offset, len)?;
                if let Err(what) = self.take_chunk(offset, header, &body, false) {
                    self.corrupt(offset, what);
                    self.start_resync(offset);
                } else {
                    self.pos = next;
                }
            }
            op::SCHEMA | op::CHANNEL | op::MESSAGE | op::METADATA => {
                let body = self.read_body(offset, len)?;
                if let Err(what) = self.take_record(opcode, &body) {
                    self.corrupt(offset, what);
                    self.start_resync(offset);
                } else {
                    self.pos = next;
                }
            }
            // Header, indexes, statistics, attachments, extensions: not needed here.
            _ => self.pos = next,
        }
        Ok(())
    }

    /// Validates and opens a chunk, queueing its records. A candidate found by scanning must
    /// carry a CRC (only a CRC tells a real chunk from bytes that look like one) and must open
    /// whole; a chunk met in normal reading keeps the records before its damage.
    fn take_chunk(
        &mut self,
        offset: u64,
        header: [u8; RECORD_HEADER_LEN],
        body: &[u8],
        candidate: bool,
    ) -> Result<(), String> {
        let layout = check_chunk(body, self.limit)?;
        if candidate && layout.crc == 0 {
            return Err("chunk without CRC".to_owned());
        }
        let mut record = std::mem::take(&mut self.chunk);
        record.clear();
        record.extend_from_slice(&header);
        record.extend_from_slice(body);
        let limit = self.limit;
        let mut opener = self
            .opener
            .take()
            .unwrap_or_else(|| ChunkOpener::new(limit));
        let damage = if candidate {
            // A candidate must open whole before any of its records is taken.
            let (records, damage) = opener.open_owned(&record);
            if damage.is_none() {
                for (k, r) in records.into_iter().enumerate() {
                    self.take_chunk_record(offset, &layout.compression, k, r.opcode, &r.body);
                }
            }
            damage
        } else {
            // A chunk met in normal reading: each record taken straight from the reader's
            // buffer, copied once (a message's data into the message).
            let mut k = 0usize;
            opener.open(&record, |opcode, body| {
                self.take_chunk_record(offset, &layout.compression, k, opcode, body);
                k += 1;
            })
        };
        self.opener = Some(opener);
        self.chunk = record;
        if candidate && damage.is_some() {
            return Err(damage.unwrap_or_default());
        }
        self.last_chunk_at = Some(offset);
        match damage {
            Some(what) => Err(what),
            None => Ok(()),
        }
    }

    /// Takes record `k` of the chunk at `offset`; a record that does not parse is reported and
    /// reading goes on inside the chunk (it validated, or has no CRC).
    fn take_chunk_record(
        &mut self,
        offset: u64,
        compression: &str,
        k: usize,
        opcode: u8,
        body: &[u8],
    ) {
        if let Err(what) = self.take_record(opcode, body) {
            self.corrupt(
                offset,
                format!("record {k} of the {} chunk: {what}", describe(compression)),
            );
        }
    }

    /// Parses a schema, channel, message or metadata record and queues what it yields.
    fn take_record(&mut self, opcode: u8, body: &[u8]) -> Result<(), String> {
        if !matches!(
            opcode,
            op::SCHEMA | op::CHANNEL | op::MESSAGE | op::METADATA
        ) {
            return Ok(());
        }
        check_record_layout(opcode, body)?;
        let record = mcap::parse_record(opcode, body).map_err(|e| e.to_string())?;
        match record {
            Record::Schema { header, data } => {
                if header.id == 0 {
                    return Err("schema with the reserved id 0".to_owned());
                }
                let schema = Schema {
                    id: header.id,
                    name: header.name,
                    encoding: header.encoding,
                    data: Cow::Owned(data.into_owned()),
                };
                self.define(header.id, schema, |r| &mut r.schemas, "schema")?;
            }
            Record::Channel(c) => {
                let schema = match c.schema_id {
                    0 => None,
                    id => Some(self.schemas.get(&id).cloned().ok_or_else(|| {
                        format!("channel {} refers to undefined schema {id}", c.id)
                    })?),
                };
                let channel = Channel {
                    id: c.id,
                    topic: c.topic,
                    schema,
                    message_encoding: c.message_encoding,
                    metadata: c.metadata,
                };
                self.define(c.id, channel, |r| &mut r.channels, "channel")?;
            }
            Record::Message { header, data } => {
                let id = header.channel_id;
                let channel = match self.channels.get(&id) {
                    Some(c) => c.clone(),
                    None => {
                        let c = self
                            .summary_channels
                            .get(&id)
                            .cloned()
                            .ok_or_else(|| format!("message on undefined channel {id}"))?;
                        self.channels.insert(id, c.clone());
                        c
                    }
                };
                self.stats.messages += 1;
                self.queue.push_back(Ok(McapItem::Message(Message {
                    channel,
                    sequence: header.sequence,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    data: Cow::Owned(data.into_owned()),
                })));
            }
            Record::Metadata(m) => self.queue.push_back(Ok(McapItem::Metadata(m))),
            _ => {}
        }
        Ok(())
    }

    /// Defines a schema or channel; a second definition must repeat the first.
    fn define<T: PartialEq>(
        &mut self,
        id: u16,
        value: T,
        table: fn(&mut Self) -> &mut HashMap<u16, Arc<T>>,
        what: &str,
    ) -> Result<(), String> {
        let map = table(self);
        match map.get(&id) {
            Some(old) if **old == value => Ok(()),
            Some(_) => Err(format!("{what} {id} redefined differently")),
            None => {
                map.insert(id, Arc::new(value));
                Ok(())
            }
        }
    }
}

fn describe(compression: &str) -> &str {
    if compression.is_empty() {
        "uncompressed"
    } else {
        compression
    }
}

impl<R: Read + Seek> Iterator for McapReader<R> {
    type Item = Result<McapItem, McapReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(item) = self.queue.pop_front() {
                return Some(item);
            }
            if self.done {
                return None;
            }
            let at = self.pos;
            let step = if self.resync {
                self.scan()
            } else {
                self.step()
            };
            if let Err(source) = step {
                self.done = true;
                return Some(Err(McapReadError::Io {
                    origin: self.origin.clone(),
                    offset: at,
                    source,
                }));
            }
        }
    }
}
