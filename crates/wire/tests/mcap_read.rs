//! The hardened MCAP reader against hostile files: forged chunk and record lengths, bad CRCs,
//! truncation at many offsets, garbage between chunks, bit flips. Each case checks that nothing
//! panics, that the damage is a named error with its byte offset, and that every message before
//! the damage is delivered exactly as mcap's own reader reads it from the intact file.

#[path = "support/mcap_files.rs"]
mod support;

use std::io::Cursor;

use driveby_wire::mcap_read::{McapItem, McapReadError, McapReader, ReadOptions};
use support::{
    Msg, Reference, Rng, chunks, forge_len, forged_lengths, is_subsequence, mutate, rechunk,
    rechunk_first, reference_messages, replay_files,
};

/// What the reader delivered: messages, metadata names, and (offset, text) of each error.
struct Read {
    msgs: Vec<Msg>,
    metadata: Vec<String>,
    errors: Vec<(u64, String)>,
}

fn read(bytes: &[u8]) -> Read {
    read_with(bytes, ReadOptions::default())
}

fn read_with(bytes: &[u8], options: ReadOptions) -> Read {
    let mut out = Read {
        msgs: Vec::new(),
        metadata: Vec::new(),
        errors: Vec::new(),
    };
    let reader = match McapReader::new(Cursor::new(bytes), "test.mcap", options) {
        Ok(r) => r,
        Err(e) => {
            out.errors.push((0, e.to_string()));
            return out;
        }
    };
    for item in reader {
        match item {
            Ok(McapItem::Message(m)) => {
                out.msgs
                    .push((m.channel.topic.clone(), m.log_time, m.data.into_owned()))
            }
            Ok(McapItem::Metadata(m)) => out.metadata.push(m.name),
            Err(McapReadError::Corrupt { offset, what, .. }) => out.errors.push((offset, what)),
            Err(e) => out.errors.push((u64::MAX, e.to_string())),
        }
    }
    out
}

/// A replay recording in ~4 KiB zstd chunks (many chunks, so damage has a before and after).
fn small_chunks() -> Reference {
    let bytes = std::fs::read(&replay_files()[0]).expect("replay file");
    Reference::new(rechunk_first(
        &bytes,
        1000,
        4096,
        Some(mcap::Compression::Zstd),
    ))
}

fn assert_kept(reference: &Reference, damaged: &[u8], at: u64, case: &str) -> Read {
    let all = &reference.all;
    let r = read(damaged);
    let kept = reference.kept_before(at);
    assert!(
        r.msgs.len() >= kept.len() && r.msgs[..kept.len()] == kept[..],
        "{case}: {} of the {} messages before byte {at} delivered",
        r.msgs.iter().zip(kept).take_while(|(a, b)| a == b).count(),
        kept.len()
    );
    assert!(
        is_subsequence(&r.msgs, all),
        "{case}: a message not in the file"
    );
    r
}

#[test]
fn intact_recordings_read_exactly_as_mcaps_own_reader_reads_them() {
    for path in replay_files() {
        let bytes = std::fs::read(&path).expect("replay file");
        let r = read(&bytes);
        let reference = reference_messages(&bytes);
        let name = path.display();
        assert!(reference.len() > 100, "{name}");
        assert_eq!(r.msgs, reference, "{name}");
        assert_eq!(r.metadata, ["driveby.recording"], "{name}");
        if name.to_string().contains("truncated") {
            // The corpus's cut recording: its one chunk is whole, its message index is not.
            assert_eq!(r.errors.len(), 1, "{name}: {:?}", r.errors);
            assert!(
                r.errors[0].1.contains("truncated or forged length"),
                "{name}"
            );
        } else {
            assert!(r.errors.is_empty(), "{name}: {:?}", r.errors);
        }
    }
    let small = small_chunks();
    assert!(chunks(&small.bytes).len() > 20);
    assert_eq!(read(&small.bytes).msgs, small.all);
}

#[test]
fn a_forged_chunk_length_is_an_error_at_the_chunk_and_the_chunk_is_read_by_its_header() {
    let small = small_chunks();
    let cs = chunks(&small.bytes);
    let victim = cs[cs.len() / 2];
    for len in forged_lengths(small.bytes.len() as u64) {
        let mut bad = small.bytes.clone();
        forge_len(&mut bad, victim.offset, len);
        let r = assert_kept(&small, &bad, victim.offset, &format!("length {len}"));
        assert_eq!(r.errors.len(), 1, "length {len}: {:?}", r.errors);
        let (offset, what) = &r.errors[0];
        assert_eq!(*offset, victim.offset, "{what}");
        assert!(
            what.contains(&format!("length field says {len} bytes")),
            "{what}"
        );
        // The chunk's CRC vouches for its header's length: nothing is lost.
        assert_eq!(r.msgs, small.all, "length {len}");
    }
}

#[test]
fn a_chunk_whose_header_and_length_both_lie_is_lost_alone() {
    let small = small_chunks();
    let cs = chunks(&small.bytes);
    let victim = cs[cs.len() / 2];
    for len in forged_lengths(small.bytes.len() as u64) {
        let mut bad = small.bytes.clone();
        forge_len(&mut bad, victim.offset, len);
        // The compressed size in the chunk header, too.
        let at = victim.offset as usize + 9 + 32 + 4;
        bad[at..at + 8].copy_from_slice(&len.to_le_bytes());
        let r = assert_kept(&small, &bad, victim.offset, &format!("length {len}"));
        let (offset, what) = &r.errors[0];
        assert_eq!(*offset, victim.offset, "{what}");
        assert!(what.contains(&len.to_string()), "{what}");
        // At most the chunk's own messages are lost; those of every later chunk are not
        // (a lie that fits in the file swallows later chunks, which are then found again).
        let lost = small.chunk_range(victim.end());
        let mut expected = small.all.clone();
        expected.drain(lost);
        assert!(
            is_subsequence(&expected, &r.msgs),
            "length {len}: later chunks lost"
        );
    }
}

#[test]
fn a_record_over_the_length_limit_is_refused_not_allocated() {
    let small = small_chunks();
    let r = read_with(
        &small.bytes,
        ReadOptions::default().with_record_length_limit(1000),
    );
    assert!(r.msgs.is_empty());
    let (offset, what) = &r.errors[0];
    assert_eq!(*offset, chunks(&small.bytes)[0].offset);
    assert!(what.contains("over the 1000-byte record limit"), "{what}");
}

#[test]
fn a_bad_chunk_crc_drops_that_chunk_only() {
    let small = small_chunks();
    // The first chunk defines the channels: the summary's CRC-checked copy stands in for it.
    for victim in [chunks(&small.bytes)[0], chunks(&small.bytes)[3]] {
        let mut bad = small.bytes.clone();
        bad[victim.offset as usize + 9 + 24] ^= 0xff;
        let r = assert_kept(&small, &bad, victim.offset, "bad CRC");
        assert_eq!(r.errors.len(), 1, "{:?}", r.errors);
        assert_eq!(r.errors[0].0, victim.offset);
        assert!(r.errors[0].1.contains("CRC mismatch"), "{}", r.errors[0].1);
        let mut expected = small.all.clone();
        expected.drain(small.chunk_range(victim.end()));
        assert_eq!(r.msgs, expected);
    }
}

#[test]
fn forged_record_lengths_inside_an_uncompressed_chunk_are_caught() {
    let original = std::fs::read(&replay_files()[0]).expect("replay file");
    let reference = Reference::new(rechunk(&original, 4096, None));
    let bytes = &reference.bytes;
    let cs = chunks(bytes);
    let victim = cs[2];
    // The chunk header: 8 + 8 + 8 + 4 (CRC) + 4 (empty compression) + 8, then the records.
    let records_at = victim.offset as usize + 9 + 40;
    for len in forged_lengths(bytes.len() as u64) {
        let mut bad = bytes.clone();
        // No CRC, so only the framing check stands between the length and the reader.
        bad[victim.offset as usize + 9 + 24..victim.offset as usize + 9 + 28].fill(0);
        bad[records_at + 1..records_at + 9].copy_from_slice(&len.to_le_bytes());
        let r = assert_kept(
            &reference,
            &bad,
            victim.offset,
            &format!("inner length {len}"),
        );
        let (offset, what) = &r.errors[0];
        assert_eq!(*offset, victim.offset);
        assert!(what.contains("chunk record at chunk byte 0"), "{what}");
    }
}

#[test]
fn truncation_at_any_offset_keeps_every_complete_chunk() {
    let small = small_chunks();
    let bytes = &small.bytes;
    let data_end = support::records(bytes).last().map_or(0, |r| r.offset);
    let mut offsets: Vec<u64> = (0..200).collect();
    offsets.extend((200..bytes.len() as u64).step_by(887));
    for cut in offsets {
        let r = assert_kept(
            &small,
            &bytes[..cut as usize],
            cut,
            &format!("cut at {cut}"),
        );
        if cut < data_end {
            assert!(!r.errors.is_empty(), "cut at {cut}: not reported");
            assert!(r.errors.iter().all(|(o, _)| *o <= cut), "{:?}", r.errors);
        } else {
            assert_eq!(r.msgs, small.all, "cut at {cut} is in the summary");
        }
    }
}

#[test]
fn garbage_between_good_chunks_is_skipped_and_reported_where_it_starts() {
    let small = small_chunks();
    let cs = chunks(&small.bytes);
    let at = cs[5].offset as usize;
    let mut rng = Rng(7);
    let garbage: Vec<u8> = (0..5000).map(|_| rng.next_u64() as u8).collect();
    let mut bad = small.bytes.clone();
    bad.splice(at..at, garbage);
    let r = read(&bad);
    assert_eq!(r.msgs, small.all, "every message survives");
    assert_eq!(r.errors.len(), 1, "{:?}", r.errors);
    assert_eq!(r.errors[0].0, at as u64);
}

#[test]
fn not_an_mcap_file_is_refused_up_front() {
    let r = read(b"hello, this is not a recording");
    assert!(r.errors[0].1.contains("not an MCAP file"), "{:?}", r.errors);
}

#[test]
fn seeded_mutations_of_every_recording_never_panic_and_keep_what_came_before() {
    let mut rng = Rng(2026);
    let mut files: Vec<Reference> = replay_files()
        .iter()
        .map(|p| Reference::new(std::fs::read(p).expect("replay file")))
        .collect();
    files.push(small_chunks());
    let mut reported = 0;
    for round in 0..300 {
        let reference = &files[round % files.len()];
        let (bad, at) = mutate(&reference.bytes, &mut rng);
        let r = assert_kept(reference, &bad, at, &format!("mutation {round} at {at}"));
        if r.errors.is_empty() {
            // Damage nobody reads (header fields, indexes, summary) changes nothing.
            assert_eq!(r.msgs, reference.all, "mutation {round} at {at}");
        } else {
            reported += 1;
            assert!(
                r.errors.iter().all(|(o, _)| *o != u64::MAX),
                "{:?}",
                r.errors
            );
        }
    }
    assert!(reported > 150, "only {reported} mutations reported");
}
