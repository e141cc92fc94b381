//! `analyze`'s feed on hostile recordings: damage after a crossing leaves its report exactly as
//! the intact file gives it, damage is named with its byte offset, a forged sample rate cannot
//! grow the gap-fill grid, and seeded mutations of every replay recording never panic.

#[path = "../../wire/tests/support/mcap_files.rs"]
mod support;

use std::borrow::Cow;
use std::io::Cursor;
use std::sync::Arc;

use driveby_process::processor::{Output, Processor};
use driveby_process::recording::{ReadSummary, feed_bytes};
use driveby_process::report::CrossingReport;
use driveby_wire::config::{BridgesConfig, ProcessConfig, TrailerConfig};
use support::{Reference, Rng, chunks, forge_len, mutate, rechunk, replay_files};

fn analyze(bytes: &[u8]) -> (ReadSummary, Vec<CrossingReport>) {
    let bridges = BridgesConfig::default();
    let mut p = Processor::new(
        &bridges.bridges,
        &TrailerConfig::default(),
        &ProcessConfig::default(),
    );
    let summary = feed_bytes(bytes, "damaged.mcap", &mut p).expect("MCAP magic intact");
    p.finish();
    let reports = p
        .take_outputs()
        .into_iter()
        .filter_map(|o| match o {
            Output::Report(r) => Some(*r),
            _ => None,
        })
        .collect();
    (summary, reports)
}

/// A replay recording with one crossing of the demo bridge, in ~4 KiB chunks.
fn recording() -> Reference {
    let path = replay_files()
        .into_iter()
        .find(|p| p.ends_with("d2-v20-A.mcap"))
        .expect("d2-v20-A.mcap in replay/");
    let bytes = std::fs::read(path).expect("replay file");
    Reference::new(rechunk(&bytes, 4096, Some(mcap::Compression::Zstd)))
}

/// The first chunk whose messages all come 0.1 s or more after every report's window.
fn chunk_after(bytes: &[u8], reports: &[CrossingReport]) -> support::Rec {
    let after_ns = reports
        .iter()
        .filter_map(|r| r.window_end_ns)
        .max()
        .expect("a report with a window")
        + 100_000_000;
    *chunks(bytes)
        .iter()
        .find(|c| {
            let at = c.offset as usize + 9;
            let mut start = [0u8; 8];
            start.copy_from_slice(&bytes[at..at + 8]);
            u64::from_le_bytes(start) > after_ns
        })
        .expect("chunks after the crossing")
}

#[test]
fn damage_after_a_crossing_leaves_its_report_exactly_as_the_intact_file_gives_it() {
    let r = recording();
    let (intact_summary, intact) = analyze(&r.bytes);
    assert_eq!(intact_summary.corrupt_records, 0);
    assert!(intact.iter().any(|c| c.complete), "{intact:#?}");
    let victim = chunk_after(&r.bytes, &intact);
    let mut cases: Vec<(&str, Vec<u8>)> = Vec::new();
    for len in support::forged_lengths(r.bytes.len() as u64) {
        let mut b = r.bytes.clone();
        forge_len(&mut b, victim.offset, len);
        // The header's compressed size too, so the chunk cannot be read by its header.
        let at = victim.offset as usize + 9 + 36;
        b[at..at + 8].copy_from_slice(&len.to_le_bytes());
        cases.push(("forged chunk length", b));
    }
    let mut b = r.bytes.clone();
    b[victim.offset as usize + 9 + 24] ^= 0x01;
    cases.push(("bad chunk CRC", b));
    cases.push((
        "cut inside it",
        r.bytes[..victim.offset as usize + 100].to_vec(),
    ));
    for (what, bad) in cases {
        let (summary, reports) = analyze(&bad);
        assert_eq!(reports, intact, "{what}");
        let why = summary.truncated.expect("damage reported");
        assert!(
            why.starts_with("damaged.mcap: unreadable after message")
                && why.contains(&format!("byte {}", victim.offset)),
            "{what}: {why}"
        );
        assert!(summary.corrupt_records >= 1);
        assert!(summary.messages >= r.kept_before(victim.offset).len() as u64);
    }
}

#[test]
fn a_forged_sample_rate_cannot_grow_the_gap_fill_grid() {
    let r = recording();
    let (_, intact) = analyze(&r.bytes);
    let crossing = &intact[0];
    let (from_ns, to_ns) = (
        crossing.t_enter_ns - 10_000_000_000,
        crossing.t_exit_ns + 10_000_000_000,
    );
    // Every trailer batch around the crossing claims 1 GHz: gap-filling its window on that
    // grid would take 1e9 samples a second (the field's 9.7 GB). They are refused, counted,
    // and the crossing is reported without them.
    let stream = mcap::MessageStream::new(&r.bytes).expect("intact");
    let mut out = Vec::new();
    {
        let mut w = mcap::WriteOptions::new()
            .chunk_size(Some(4096))
            .create(Cursor::new(&mut out))
            .expect("writer");
        for m in stream {
            let m = m.expect("intact");
            let mut data = m.data.to_vec();
            if m.channel.topic == driveby_wire::topics::TRAILER_ACCEL.name
                && (from_ns..to_ns).contains(&m.log_time)
            {
                let mut v: serde_json::Value = serde_json::from_slice(&data).expect("json");
                v["rate_hz"] = 1e9.into();
                data = serde_json::to_vec(&v).expect("json");
            }
            let channel = Arc::new(mcap::Channel {
                schema: None,
                ..(*m.channel).clone()
            });
            w.write(&mcap::Message {
                channel,
                data: Cow::Owned(data),
                ..m
            })
            .expect("write");
        }
        w.finish().expect("finish");
    }
    let (summary, reports) = analyze(&out);
    assert_eq!(summary.corrupt_records, 0);
    assert_eq!(reports.len(), intact.len());
    assert!(!reports[0].complete);
    assert_eq!(
        reports[0].error.as_deref(),
        Some("crossing window: no front axle samples")
    );
}

#[test]
fn seeded_mutations_of_every_recording_never_panic_the_feed() {
    let mut rng = Rng(12);
    let files: Vec<Reference> = replay_files()
        .iter()
        .map(|p| Reference::new(std::fs::read(p).expect("replay file")))
        .collect();
    for round in 0..120 {
        let reference = &files[round % files.len()];
        let (bad, at) = mutate(&reference.bytes, &mut rng);
        if bad.len() < 8 {
            continue;
        }
        let (summary, _) = analyze(&bad);
        let kept = reference.kept_before(at).len() as u64;
        assert!(
            summary.messages >= kept,
            "mutation {round} at {at}: {} of {kept} messages fed",
            summary.messages
        );
        if summary.corrupt_records > 0 {
            assert!(summary.truncated.is_some());
        }
    }
}
