//! The channel definitions of an MCAP file's summary section, read only when the footer's
//! summary CRC vouches for them. The data section defines each channel once, inside the chunk
//! of its first message; if that chunk is lost, the summary's copy lets later chunks' messages
//! on the channel still be read.

use std::borrow::Cow;
use std::collections::HashMap;
use std::io::{Read, Seek, SeekFrom};
use std::sync::Arc;

use mcap::records::{Record, op};
use mcap::{Channel, Schema};

use super::MCAP_MAGIC;
use super::layout::{RECORD_HEADER_LEN, check_record_layout};

/// Footer record: opcode, length 20, summary start, summary offset start, summary CRC.
const FOOTER_LEN: u64 = RECORD_HEADER_LEN as u64 + 20;

/// The summary's channels (with their schemas), or `None` when the file has no summary, or one
/// that is larger than `limit`, or whose CRC is absent or wrong.
pub(super) fn channels<R: Read + Seek>(
    src: &mut R,
    file_len: u64,
    limit: usize,
) -> Option<HashMap<u16, Arc<Channel<'static>>>> {
    let footer_at = file_len.checked_sub(FOOTER_LEN + MCAP_MAGIC.len() as u64)?;
    let mut tail = [0u8; FOOTER_LEN as usize + 8];
    src.seek(SeekFrom::Start(footer_at)).ok()?;
    src.read_exact(&mut tail).ok()?;
    if tail[0] != op::FOOTER || tail[1..9] != 20u64.to_le_bytes() || &tail[29..] != MCAP_MAGIC {
        return None;
    }
    let u64_at = |i: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&tail[i..i + 8]);
        u64::from_le_bytes(b)
    };
    let summary_start = u64_at(9);
    let crc = u32::from_le_bytes([tail[25], tail[26], tail[27], tail[28]]);
    if crc == 0 || summary_start < 8 || summary_start >= footer_at {
        return None;
    }
    let summary_len = footer_at - summary_start;
    if summary_len > limit as u64 {
        return None;
    }
    let mut summary = vec![0u8; summary_len as usize];
    src.seek(SeekFrom::Start(summary_start)).ok()?;
    src.read_exact(&mut summary).ok()?;
    let mut hasher = crc32fast::Hasher::new();
    hasher.update(&summary);
    hasher.update(&tail[..25]);
    if hasher.finalize() != crc {
        return None;
    }
    let mut schemas: HashMap<u16, Arc<Schema<'static>>> = HashMap::new();
    let mut channels = HashMap::new();
    let mut at = 0usize;
    while at + RECORD_HEADER_LEN <= summary.len() {
        let opcode = summary[at];
        let mut len = [0u8; 8];
        len.copy_from_slice(&summary[at + 1..at + RECORD_HEADER_LEN]);
        let len = u64::from_le_bytes(len);
        let room = (summary.len() - at - RECORD_HEADER_LEN) as u64;
        if len > room {
            break;
        }
        let body = &summary[at + RECORD_HEADER_LEN..at + RECORD_HEADER_LEN + len as usize];
        at += RECORD_HEADER_LEN + len as usize;
        if !matches!(opcode, op::SCHEMA | op::CHANNEL) || check_record_layout(opcode, body).is_err()
        {
            continue;
        }
        match mcap::parse_record(opcode, body) {
            Ok(Record::Schema { header, data }) if header.id != 0 => {
                schemas.insert(
                    header.id,
                    Arc::new(Schema {
                        id: header.id,
                        name: header.name,
                        encoding: header.encoding,
                        data: Cow::Owned(data.into_owned()),
                    }),
                );
            }
            Ok(Record::Channel(c)) => {
                let schema = match c.schema_id {
                    0 => None,
                    id => match schemas.get(&id) {
                        Some(s) => Some(s.clone()),
                        None => continue,
                    },
                };
                channels.insert(
                    c.id,
                    Arc::new(Channel {
                        id: c.id,
                        topic: c.topic,
                        schema,
                        message_encoding: c.message_encoding,
                        metadata: c.metadata,
                    }),
                );
            }
            _ => {}
        }
    }
    Some(channels)
}
