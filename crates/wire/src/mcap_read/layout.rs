//! Byte-level checks of MCAP records before anything is handed to the `mcap` crate, and the
//! opening of one chunk. mcap 0.26 trusts the length prefixes of strings, maps and inner chunk
//! records (it reserves what they claim, up to 4 GiB for a string), so every prefix is checked
//! here against the bytes that are really there.

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// Bytes of an opcode and a record length.
pub(super) const RECORD_HEADER_LEN: usize = 9;

/// The fixed part of a chunk header: start, end, uncompressed size, CRC, compression string
/// length, compressed size.
const CHUNK_HEADER_FIXED_LEN: usize = 8 + 8 + 8 + 4 + 4 + 8;

/// Fixed bytes of a message record before its data: channel, sequence, log and publish time.
const MESSAGE_HEADER_LEN: usize = 2 + 4 + 8 + 8;

/// A little-endian cursor that fails instead of reading past the end.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let left = self.bytes.len() - self.at;
        if n > left {
            return Err(format!(
                "{what} needs {n} bytes at record byte {}, only {left} left",
                self.at
            ));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    /// A u32-length-prefixed string (bytes only; UTF-8 is the parser's job).
    fn string(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.u32(what)?;
        self.take(n as usize, what)
    }

    /// A u32-byte-length-prefixed map of strings, each entry checked inside the map's bytes.
    fn string_map(&mut self, what: &str) -> Result<(), String> {
        let n = self.u32(what)?;
        let mut inner = Cursor::new(self.take(n as usize, what)?);
        while inner.at < inner.bytes.len() {
            inner.string(what)?;
            inner.string(what)?;
        }
        Ok(())
    }
}

/// Checks that every length prefix inside a schema, channel, message or metadata record fits in
/// the record, so that `mcap::parse_record` cannot be asked to reserve more than the record holds.
pub(super) fn check_record_layout(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut c = Cursor::new(body);
    match opcode {
        op::SCHEMA => {
            c.take(2, "schema id")?;
            c.string("schema name")?;
            c.string("schema encoding")?;
            c.string("schema data")?;
        }
        op::CHANNEL => {
            c.take(4, "channel and schema ids")?;
            c.string("channel topic")?;
            c.string("channel message encoding")?;
            c.string_map("channel metadata")?;
        }
        op::MESSAGE => {
            c.take(MESSAGE_HEADER_LEN, "message header")?;
        }
        op::METADATA => {
            c.string("metadata name")?;
            c.string_map("metadata map")?;
        }
        _ => {}
    }
    Ok(())
}

/// What the header of a chunk says, checked against the chunk's own bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct ChunkLayout {
    /// CRC32 of the uncompressed records; 0 when the writer did not compute it.
    pub crc: u32,
    /// `""`, `"zstd"` or `"lz4"`.
    pub compression: String,
    /// Offset of the records (compressed) from the start of the chunk body.
    pub records_at: usize,
}

/// Checks a chunk body: header fields in bounds, the compressed records inside the record, the
/// uncompressed size within `limit`, a known compression, and for an uncompressed chunk that
/// every inner record fits (mcap 0.26 would read past the chunk otherwise).
pub(super) fn check_chunk(body: &[u8], limit: usize) -> Result<ChunkLayout, String> {
    let mut c = Cursor::new(body);
    c.take(16, "chunk start and end times")?;
    let uncompressed_size = c.u64("chunk uncompressed size")?;
    let crc = c.u32("chunk CRC")?;
    let compression = c.string("chunk compression")?;
    let compressed_size = c.u64("chunk compressed size")?;
    let records_at = c.at;
    let left = (body.len() - records_at) as u64;
    if compressed_size != left {
        return Err(format!(
            "chunk claims {compressed_size} compressed bytes, its record holds {left}"
        ));
    }
    if uncompressed_size > limit as u64 {
        return Err(format!(
            "chunk claims {uncompressed_size} uncompressed bytes, over the {limit}-byte record limit"
        ));
    }
    let compression = match compression {
        b"" => "",
        b"zstd" => "zstd",
        b"lz4" => "lz4",
        other => {
            return Err(format!(
                "chunk compression {:?} is not supported",
                String::from_utf8_lossy(other)
            ));
        }
    };
    if compression.is_empty() {
        if compressed_size != uncompressed_size {
            return Err(format!(
                "uncompressed chunk has {compressed_size} bytes but claims {uncompressed_size}"
            ));
        }
        let records = &body[records_at..records_at + compressed_size as usize];
        check_inner_framing(records)?;
    }
    debug_assert!(records_at >= CHUNK_HEADER_FIXED_LEN);
    Ok(ChunkLayout {
        crc,
        compression: compression.to_owned(),
        records_at,
    })
}

/// The length of a chunk record according to the chunk's own header (`head`: the first bytes
/// of its body), or `None` if `head` is too short to tell.
pub(super) fn chunk_len_from_header(head: &[u8]) -> Option<u64> {
    let mut c = Cursor::new(head);
    c.take(28, "").ok()?;
    let compression = c.string("").ok()?;
    let compressed_size = c.u64("").ok()?;
    (CHUNK_HEADER_FIXED_LEN as u64 + compression.len() as u64).checked_add(compressed_size)
}

/// Bytes of a chunk body enough for [`chunk_len_from_header`] with any supported compression.
pub(super) const CHUNK_HEAD_PROBE_LEN: usize = CHUNK_HEADER_FIXED_LEN + 4;

/// Checks that the records of an uncompressed chunk tile its bytes exactly.
fn check_inner_framing(records: &[u8]) -> Result<(), String> {
    let mut at = 0usize;
    while at < records.len() {
        let left = records.len() - at;
        if left < RECORD_HEADER_LEN {
            return Err(format!(
                "chunk record at chunk byte {at} is cut: {left} bytes left"
            ));
        }
        let mut len = [0u8; 8];
        len.copy_from_slice(&records[at + 1..at + RECORD_HEADER_LEN]);
        let len = u64::from_le_bytes(len);
        if len > (left - RECORD_HEADER_LEN) as u64 {
            return Err(format!(
                "chunk record at chunk byte {at} claims {len} bytes, the chunk holds {}",
                left - RECORD_HEADER_LEN
            ));
        }
        at += RECORD_HEADER_LEN + len as usize;
    }
    Ok(())
}

/// An inner record of a chunk, owned.
pub(super) struct InnerRecord {
    pub opcode: u8,
    pub body: Vec<u8>,
}

/// Opens chunks already checked by [`check_chunk`]: decompression and CRC validation by mcap's
/// sans-io `LinearReader` (CRC checked over the whole chunk before any record is yielded), with
/// the record-length limit. One `LinearReader` serves chunk after chunk, so that its
/// decompressors' contexts and its buffers are made once per file rather than once per chunk;
/// after a chunk that fails it is replaced, so no state of a damaged chunk reaches the next.
pub(super) struct ChunkOpener {
    reader: LinearReader,
    limit: usize,
}

impl ChunkOpener {
    pub(super) fn new(limit: usize) -> Self {
        Self {
            reader: Self::fresh(limit),
            limit,
        }
    }

    fn fresh(limit: usize) -> LinearReader {
        let options = LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(limit);
        LinearReader::new_with_options(options)
    }

    /// Feeds one chunk `record` (its opcode, length and body) and hands each inner record to
    /// `each`, borrowed from the reader's buffer. Returns why reading stopped early, if it did.
    pub(super) fn open(
        &mut self,
        record: &[u8],
        mut each: impl FnMut(u8, &[u8]),
    ) -> Option<String> {
        let mut fed = 0usize;
        let damage = loop {
            let Some(event) = self.reader.next_event() else {
                // The reader only ends at an end of input, which it is never given.
                break Some("chunk reader ended early".to_owned());
            };
            match event {
                // Asked for more once the whole chunk is in: it waits at the next record's
                // start, ready for the next chunk.
                Ok(LinearReadEvent::ReadRequest(_)) if fed == record.len() => break None,
                Ok(LinearReadEvent::ReadRequest(want)) => {
                    let n = want.min(record.len() - fed);
                    self.reader.insert(n).copy_from_slice(&record[fed..fed + n]);
                    self.reader.notify_read(n);
                    fed += n;
                }
                Ok(LinearReadEvent::Record { opcode, data }) => each(opcode, data),
                Err(e) => break Some(chunk_error(e)),
            }
        };
        if damage.is_some() {
            self.reader = Self::fresh(self.limit);
        }
        damage
    }

    /// As [`open`](Self::open), the records collected.
    pub(super) fn open_owned(&mut self, record: &[u8]) -> (Vec<InnerRecord>, Option<String>) {
        let mut out = Vec::new();
        let damage = self.open(record, |opcode, data| {
            out.push(InnerRecord {
                opcode,
                body: data.to_vec(),
            })
        });
        (out, damage)
    }
}

/// mcap's chunk errors in words.
fn chunk_error(e: mcap::McapError) -> String {
    match e {
        mcap::McapError::BadChunkCrc { saved, calculated } => {
            format!("chunk CRC mismatch (stored {saved:#010x}, computed {calculated:#010x})")
        }
        mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc => {
            "chunk ends inside a record".to_owned()
        }
        other => format!("chunk unreadable: {other}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_string_longer_than_its_record_is_refused() {
        // Metadata name claiming 4 GiB in a 12-byte record.
        let mut body = u32::MAX.to_le_bytes().to_vec();
        body.extend_from_slice(b"abcd\0\0\0\0");
        let e = check_record_layout(op::METADATA, &body).expect_err("refused");
        assert!(e.contains("metadata name needs 4294967295 bytes"), "{e}");
    }

    #[test]
    fn a_map_entry_is_checked_inside_the_map() {
        // Metadata "m" with a 6-byte map whose key claims 100 bytes; the record itself is longer.
        let mut body = 1u32.to_le_bytes().to_vec();
        body.push(b'm');
        body.extend_from_slice(&6u32.to_le_bytes());
        body.extend_from_slice(&100u32.to_le_bytes());
        body.extend_from_slice(&[0u8; 200]);
        assert!(check_record_layout(op::METADATA, &body).is_err());
    }

    #[test]
    fn an_uncompressed_chunk_must_tile_its_records() {
        let mut inner = vec![op::MESSAGE];
        inner.extend_from_slice(&1000u64.to_le_bytes());
        inner.extend_from_slice(&[0u8; 30]);
        let mut body = vec![0u8; 16];
        body.extend_from_slice(&(inner.len() as u64).to_le_bytes());
        body.extend_from_slice(&0u32.to_le_bytes());
        body.extend_from_slice(&0u32.to_le_bytes());
        body.extend_from_slice(&(inner.len() as u64).to_le_bytes());
        body.extend_from_slice(&inner);
        let e = check_chunk(&body, 1 << 20).expect_err("refused");
        assert!(e.contains("claims 1000 bytes"), "{e}");
    }
}
