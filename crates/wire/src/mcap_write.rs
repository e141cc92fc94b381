//! The one MCAP writer of driveby recordings, used by the acquisition recorder, `driveby
//! recover` and the test streams: every topic's schema and channel is registered here, when the
//! file is opened (so a recording cut off after its first flush already names every topic), and
//! each message is encoded in its topic's format ([`crate::topics::Format`]).
//!
//! Chunk compression defaults to zstd at [`ZSTD_LEVEL`]; a chunk closes at the chunk size or
//! when the caller flushes (the recorder does every flush interval, so a chunk holds about a
//! second of stream).

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use mcap::records::{MessageHeader, Metadata};

use crate::config::Compression;
use crate::topics::{self, CodecError, Encode, Topic};

/// zstd level of the chunks: zstd's default. On a second of stream, level 19 saves about 5 %
/// (BENCHMARKS.md) but a level-19 context takes tens of MB, against the daemon's 30 MB budget.
pub const ZSTD_LEVEL: u32 = 3;

/// Default uncompressed chunk size, bytes.
pub const CHUNK_SIZE: u64 = 1 << 20;

/// Settings of a [`RecordingWriter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriterOptions {
    /// Chunk compression.
    pub compression: Compression,
    /// Uncompressed chunk size, bytes.
    pub chunk_size: u64,
    /// zstd level (0: zstd's default, 3).
    pub zstd_level: u32,
    /// Build chunks in memory and write each whole, never seeking back (the recorder's
    /// durability rests on this: the file only ever grows by complete records).
    pub no_seek: bool,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            compression: Compression::Zstd,
            chunk_size: CHUNK_SIZE,
            zstd_level: ZSTD_LEVEL,
            no_seek: false,
        }
    }
}

/// Why writing failed.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The message could not be encoded.
    #[error("{topic}: {source}")]
    Encode {
        /// The topic.
        topic: &'static str,
        /// Why.
        source: CodecError,
    },
    /// The MCAP writer or its output failed.
    #[error(transparent)]
    Mcap(#[from] mcap::McapError),
}

/// An MCAP recording of the `topics` format being written.
pub struct RecordingWriter<W: Write + Seek> {
    writer: mcap::Writer<W>,
    /// Each topic written so far (or registered at the start) and its channel.
    channels: Vec<(Topic, u16)>,
    /// Schema records written, by name and encoding.
    schemas: BTreeMap<(&'static str, &'static str), u16>,
    sequence: u32,
    buf: Vec<u8>,
}

impl<W: Write + Seek> RecordingWriter<W> {
    /// Starts a recording on `out`, with every topic of [`topics::ALL`] registered.
    pub fn new(out: W, options: WriterOptions) -> Result<Self, WriteError> {
        let mut w = Self::copying(out, options)?;
        for topic in topics::ALL {
            w.channel(topic)?;
        }
        Ok(w)
    }

    /// Starts a recording with no topic registered: for [`Self::copy`]ing another
    /// recording's messages on their own channels (a topic written later registers itself).
    pub fn copying(out: W, options: WriterOptions) -> Result<Self, WriteError> {
        Ok(Self {
            writer: Self::options(options).create(out)?,
            channels: Vec::with_capacity(topics::ALL.len()),
            schemas: BTreeMap::new(),
            sequence: 0,
            buf: Vec::with_capacity(1024),
        })
    }

    /// The channel of `topic`, registered (with its schema, once) on first use.
    fn channel(&mut self, topic: Topic) -> Result<u16, WriteError> {
        if let Some(&(_, id)) = self.channels.iter().find(|(t, _)| *t == topic) {
            return Ok(id);
        }
        let key = (topic.schema_name, topic.schema_encoding());
        let schema = match self.schemas.get(&key) {
            Some(&id) => id,
            None => {
                let id = self.writer.add_schema(
                    topic.schema_name,
                    topic.schema_encoding(),
                    &topic.schema_data(),
                )?;
                self.schemas.insert(key, id);
                id
            }
        };
        let id = self.writer.add_channel(
            schema,
            topic.name,
            topic.message_encoding(),
            &BTreeMap::new(),
        )?;
        self.channels.push((topic, id));
        Ok(id)
    }

    fn options(options: WriterOptions) -> mcap::WriteOptions {
        let (compression, level) = match options.compression {
            Compression::Zstd => (Some(mcap::Compression::Zstd), options.zstd_level),
            Compression::Lz4 => (Some(mcap::Compression::Lz4), 0),
            Compression::None => (None, 0),
        };
        mcap::WriteOptions::new()
            .compression(compression)
            .compression_level(level)
            .chunk_size(Some(options.chunk_size))
            .disable_seeking(options.no_seek)
            .profile("driveby")
    }

    /// Writes `msg` on `topic`, encoded in the topic's format; `t_ns` is its log and publish time.
    pub fn write<T: Encode>(&mut self, topic: Topic, t_ns: u64, msg: &T) -> Result<(), WriteError> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        let r = msg
            .encode(topic.format, &mut buf)
            .map_err(|source| WriteError::Encode {
                topic: topic.name,
                source,
            })
            .and_then(|()| self.write_encoded(topic, t_ns, &buf));
        self.buf = buf;
        r
    }

    /// Writes one message already encoded in `topic`'s format.
    pub fn write_encoded(
        &mut self,
        topic: Topic,
        t_ns: u64,
        data: &[u8],
    ) -> Result<(), WriteError> {
        let channel_id = self.channel(topic)?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.writer.write_to_known_channel(&header, data)?;
        Ok(())
    }

    /// Copies a message read from another recording, on a channel like its own.
    pub fn copy(&mut self, message: &mcap::Message) -> Result<(), WriteError> {
        Ok(self.writer.write(message)?)
    }

    /// Writes a metadata record.
    pub fn write_metadata(&mut self, metadata: &Metadata) -> Result<(), WriteError> {
        Ok(self.writer.write_metadata(metadata)?)
    }

    /// Closes the open chunk and writes it out.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        Ok(self.writer.flush()?)
    }

    /// Writes the summary and footer.
    pub fn finish(&mut self) -> Result<(), WriteError> {
        self.writer.finish()?;
        Ok(())
    }

    /// The output (finish first).
    pub fn into_inner(self) -> W {
        self.writer.into_inner()
    }
}
