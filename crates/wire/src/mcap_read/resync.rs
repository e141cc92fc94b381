//! How the reader finds its way again after damage: a chunk whose length field lies is read
//! by its own (CRC-checked) header, and otherwise the reader scans forward for the next chunk
//! that validates. Split from `mcap_read.rs` to keep each file to one job.

use std::io::{Read, Seek};

use mcap::records::op;

use super::McapReader;
use super::layout::{CHUNK_HEAD_PROBE_LEN, RECORD_HEADER_LEN, chunk_len_from_header};

/// Bytes scanned at a time while looking for the next valid chunk.
const SCAN_BLOCK_LEN: usize = 1 << 20;

impl<R: Read + Seek> McapReader<R> {
    /// A chunk whose length field disagrees with its own header is read by its header if it
    /// then validates whole (CRC); `true` if it was.
    pub(super) fn repair_chunk_len(&mut self, offset: u64, claimed: u64) -> std::io::Result<bool> {
        let room = self.file_len - offset - RECORD_HEADER_LEN as u64;
        let mut head = vec![0u8; (room as usize).min(CHUNK_HEAD_PROBE_LEN + 16)];
        self.read_at(offset + RECORD_HEADER_LEN as u64, &mut head)?;
        let Some(real) = chunk_len_from_header(&head) else {
            return Ok(false);
        };
        if real == claimed {
            return Ok(false);
        }
        let Ok(len) = self.check_len(offset, op::CHUNK, real) else {
            return Ok(false);
        };
        let body = self.read_body(offset, len)?;
        let mut header = [0u8; RECORD_HEADER_LEN];
        header[0] = op::CHUNK;
        header[1..].copy_from_slice(&real.to_le_bytes());
        let first = self.queue.len();
        if self.take_chunk(offset, header, &body, true).is_err() {
            return Ok(false);
        }
        // Reported before the chunk's messages: the damage comes first in the file.
        self.corrupt(
            offset,
            format!(
                "chunk length field says {claimed} bytes, its CRC-checked header {real}: \
                 read by its header"
            ),
        );
        if let Some(report) = self.queue.pop_back() {
            self.queue.insert(first, report);
        }
        self.pos = offset + (RECORD_HEADER_LEN + len) as u64;
        Ok(true)
    }

    /// Scans from just after the last chunk delivered, not just after the damage: a chunk
    /// whose lengths lie consistently (its CRC covers only its uncompressed records) may have
    /// swallowed the chunks after it, and those are found again this way. Chunks are delivered
    /// in file order, so none is delivered twice.
    pub(super) fn start_resync(&mut self, corrupt_at: u64) {
        self.resync = true;
        self.pos = match self.last_chunk_at {
            Some(c) if c < corrupt_at => c + 1,
            _ => corrupt_at + 1,
        };
    }

    /// Scans from `self.pos` for the next chunk that validates; resumes normal reading after it.
    pub(super) fn scan(&mut self) -> std::io::Result<()> {
        let start = self.pos;
        let left = self.file_len - start;
        if left < RECORD_HEADER_LEN as u64 {
            self.stats.skipped_bytes += left;
            self.done = true;
            return Ok(());
        }
        let n = (left as usize).min(SCAN_BLOCK_LEN);
        let mut block = vec![0u8; n];
        self.read_at(start, &mut block)?;
        for i in 0..=n - RECORD_HEADER_LEN {
            if block[i] != op::CHUNK {
                continue;
            }
            let mut header = [0u8; RECORD_HEADER_LEN];
            header.copy_from_slice(&block[i..i + RECORD_HEADER_LEN]);
            let mut len = [0u8; 8];
            len.copy_from_slice(&header[1..]);
            let offset = start + i as u64;
            let Ok(len) = self.check_len(offset, op::CHUNK, u64::from_le_bytes(len)) else {
                continue;
            };
            let body = self.read_body(offset, len)?;
            if self.take_chunk(offset, header, &body, true).is_ok() {
                self.stats.skipped_bytes += i as u64;
                self.pos = offset + (RECORD_HEADER_LEN + len) as u64;
                self.resync = false;
                return Ok(());
            }
        }
        // Keep the last bytes: a chunk header may straddle the block boundary.
        let advance = (n - RECORD_HEADER_LEN + 1) as u64;
        self.stats.skipped_bytes += advance;
        self.pos = start + advance;
        Ok(())
    }
}
