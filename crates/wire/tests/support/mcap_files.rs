//! Test material for the MCAP readers: the replay recordings rewritten into many small chunks,
//! the reference reading of an intact file by the `mcap` crate's own reader, and seeded
//! corruptions (forged lengths, bad CRCs, truncation, garbage, bit flips). Shared by the wire,
//! acquire and process tests through `#[path]`, so every reader is held to the same cases.
#![allow(dead_code)]

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::PathBuf;
use std::sync::Arc;

/// One message as compared between readers: topic, log time, payload.
pub type Msg = (String, u64, Vec<u8>);

/// The recordings in `replay/`, sorted.
pub fn replay_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../replay");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("replay dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no recordings in {}", dir.display());
    files
}

/// The messages of `bytes` read by mcap's `MessageStream`, up to its first error.
pub fn reference_messages(bytes: &[u8]) -> Vec<Msg> {
    let Ok(stream) =
        mcap::MessageStream::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())
    else {
        return Vec::new();
    };
    stream
        .map_while(Result::ok)
        .map(|m| (m.channel.topic.clone(), m.log_time, m.data.into_owned()))
        .collect()
}

/// The messages of `bytes` rewritten with chunks of about `chunk_bytes` and `compression`, with
/// a `driveby.recording` metadata record first, as the recorder writes it.
pub fn rechunk(bytes: &[u8], chunk_bytes: u64, compression: Option<mcap::Compression>) -> Vec<u8> {
    rechunk_first(bytes, usize::MAX, chunk_bytes, compression)
}

/// As [`rechunk`], keeping only the first `max_messages` messages (smaller files, faster tests).
pub fn rechunk_first(
    bytes: &[u8],
    max_messages: usize,
    chunk_bytes: u64,
    compression: Option<mcap::Compression>,
) -> Vec<u8> {
    let mut out = Vec::new();
    let stream = mcap::MessageStream::new(bytes).expect("intact recording");
    let mut w = mcap::WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(chunk_bytes))
        .profile("driveby")
        .create(Cursor::new(&mut out))
        .expect("writer");
    w.write_metadata(&mcap::records::Metadata {
        name: "driveby.recording".to_owned(),
        metadata: BTreeMap::from([("source".to_owned(), "test".to_owned())]),
    })
    .expect("metadata");
    for m in stream.take(max_messages) {
        let m = m.expect("intact message");
        let channel = Arc::new(mcap::Channel {
            id: m.channel.id,
            topic: m.channel.topic.clone(),
            schema: m.channel.schema.as_ref().map(|s| {
                Arc::new(mcap::Schema {
                    id: s.id,
                    name: s.name.clone(),
                    encoding: s.encoding.clone(),
                    data: Cow::Owned(s.data.to_vec()),
                })
            }),
            message_encoding: m.channel.message_encoding.clone(),
            metadata: m.channel.metadata.clone(),
        });
        w.write(&mcap::Message {
            channel,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
            data: Cow::Owned(m.data.to_vec()),
        })
        .expect("write");
    }
    w.finish().expect("finish");
    drop(w);
    out
}

/// A top-level record of an intact file: opcode, offset, body length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rec {
    pub opcode: u8,
    pub offset: u64,
    pub len: u64,
}

impl Rec {
    pub fn end(&self) -> u64 {
        self.offset + 9 + self.len
    }
}

/// The data-section records of an intact file, up to and including its data-end record.
pub fn records(bytes: &[u8]) -> Vec<Rec> {
    let mut out = Vec::new();
    let mut p = 8usize;
    while p + 9 <= bytes.len() {
        let mut len = [0u8; 8];
        len.copy_from_slice(&bytes[p + 1..p + 9]);
        let r = Rec {
            opcode: bytes[p],
            offset: p as u64,
            len: u64::from_le_bytes(len),
        };
        out.push(r);
        if r.opcode == 0x0f {
            break;
        }
        p = r.end() as usize;
    }
    out
}

/// The chunks of an intact file.
pub fn chunks(bytes: &[u8]) -> Vec<Rec> {
    records(bytes)
        .into_iter()
        .filter(|r| r.opcode == 0x06)
        .collect()
}

/// The messages every reader must still deliver when the file is damaged from byte `offset`
/// on: those of the chunks that end at or before it (read by the reference reader).
pub fn kept_before(bytes: &[u8], offset: u64) -> Vec<Msg> {
    let end = chunks(bytes)
        .iter()
        .filter(|c| c.end() <= offset)
        .map(Rec::end)
        .max();
    match end {
        Some(end) => reference_messages(&bytes[..end as usize]),
        None => Vec::new(),
    }
}

/// An intact file with its reference reading, computed once.
pub struct Reference {
    pub bytes: Vec<u8>,
    /// Every message, as mcap's own reader reads it.
    pub all: Vec<Msg>,
    /// (end offset, messages up to and including it) of each chunk.
    chunk_ends: Vec<(u64, usize)>,
}

impl Reference {
    pub fn new(bytes: Vec<u8>) -> Self {
        let all = reference_messages(&bytes);
        let chunk_ends = chunks(&bytes)
            .iter()
            .map(|c| {
                (
                    c.end(),
                    reference_messages(&bytes[..c.end() as usize]).len(),
                )
            })
            .collect();
        Self {
            bytes,
            all,
            chunk_ends,
        }
    }

    /// As [`kept_before`].
    pub fn kept_before(&self, offset: u64) -> &[Msg] {
        let n = self
            .chunk_ends
            .iter()
            .filter(|(end, _)| *end <= offset)
            .map(|&(_, n)| n)
            .max()
            .unwrap_or(0);
        &self.all[..n]
    }

    /// The messages of the chunk starting at `offset`, as a range of `all`.
    pub fn chunk_range(&self, chunk_end: u64) -> std::ops::Range<usize> {
        let k = self
            .chunk_ends
            .iter()
            .position(|(end, _)| *end == chunk_end)
            .expect("a chunk end");
        let from = if k == 0 { 0 } else { self.chunk_ends[k - 1].1 };
        from..self.chunk_ends[k].1
    }
}

/// Whether `got` is `all` with some messages left out, in order.
pub fn is_subsequence(got: &[Msg], all: &[Msg]) -> bool {
    let mut it = all.iter();
    got.iter().all(|g| it.any(|a| a == g))
}

/// A small seeded generator (splitmix64), so corruptions are the same on every run.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 { 0 } else { self.next_u64() % n }
    }
}

/// Lengths a forger would write: 2^64-1, 3.4e18, more than the file, a little too much.
pub fn forged_lengths(file_len: u64) -> [u64; 4] {
    [
        u64::MAX,
        3_400_000_000_000_000_000,
        2 * file_len,
        file_len / 3,
    ]
}

/// Sets the length field of the record at `offset`.
pub fn forge_len(bytes: &mut [u8], offset: u64, len: u64) {
    let o = offset as usize + 1;
    bytes[o..o + 8].copy_from_slice(&len.to_le_bytes());
}

/// One seeded corruption of `bytes`: the damaged file and the first damaged offset.
pub fn mutate(bytes: &[u8], rng: &mut Rng) -> (Vec<u8>, u64) {
    let mut b = bytes.to_vec();
    let n = b.len() as u64;
    let recs = records(bytes);
    match rng.below(6) {
        0 => {
            // Bit flips, 1 to 4 of them, from one offset on.
            let at = 8 + rng.below(n - 8);
            for k in 0..=rng.below(4) {
                let i = (at + k * rng.below(64)).min(n - 1) as usize;
                b[i] ^= 1 << rng.below(8);
            }
            (b, at)
        }
        1 => {
            // A forged record length.
            let r = recs[rng.below(recs.len() as u64) as usize];
            let forged = forged_lengths(n);
            let len = forged[rng.below(forged.len() as u64) as usize];
            forge_len(&mut b, r.offset, len);
            (b, r.offset)
        }
        2 => {
            // Truncation.
            let at = rng.below(n);
            b.truncate(at as usize);
            (b, at)
        }
        3 => {
            // A garbage region inserted at a record boundary.
            let r = recs[rng.below(recs.len() as u64) as usize];
            let garbage: Vec<u8> = (0..1 + rng.below(3000))
                .map(|_| rng.next_u64() as u8)
                .collect();
            let at = r.offset as usize;
            b.splice(at..at, garbage);
            (b, r.offset)
        }
        4 => {
            // A zeroed stretch.
            let at = 8 + rng.below(n - 8);
            let end = (at + 1 + rng.below(512)).min(n);
            b[at as usize..end as usize].fill(0);
            (b, at)
        }
        _ => {
            // A chunk's CRC changed.
            let cs = chunks(bytes);
            let c = cs[rng.below(cs.len() as u64) as usize];
            let i = c.offset as usize + 9 + 24;
            b[i] ^= 0x5a;
            (b, c.offset)
        }
    }
}
