//! What a recorder killed with SIGKILL leaves behind: a file killed before its first flush still
//! recovers to a valid recording with every channel, a file killed later recovers every frame
//! the recorder had reported durable (and loses only what came after the last sync),
//! retention deletes the oldest files first and never the open one, and a burst of stream time
//! is synced before the wall interval.

mod common;

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::Duration;

use driveby_acquire::recorder::Recorder;
use driveby_acquire::recover::recover;
use driveby_acquire::retention::{self, Retention};
use driveby_wire::topics::{self, CanFrameMsg, CanFramesMsg, Decode};

const CHILD_ENV: &str = "DRIVEBY_DURABLE_CHILD";
const FLUSH_ENV: &str = "DRIVEBY_DURABLE_FLUSH_MS";

fn frame(i: u64) -> CanFrameMsg {
    CanFrameMsg {
        t_ns: common::T0_NS + i * 1_000_000,
        iface: "test".to_owned(),
        id: 0x101,
        extended: false,
        fd: false,
        data_hex: format!("{i:016x}"),
    }
}

/// The child: a recorder driven over stdin (`write N`), ticking every few milliseconds and
/// printing `@@ written W` after each command and `@@ durable D` whenever D frames are synced.
#[test]
#[ignore = "run by the kill tests below"]
fn durable_child() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    let flush_ms = std::env::var(FLUSH_ENV)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    let mut opts = common::recorder_options();
    opts.flush_interval = Duration::from_millis(flush_ms);
    let mut rec = Recorder::single_file(Path::new(&path), opts, "child");
    let (tx, rx) = std::sync::mpsc::channel::<u64>();
    std::thread::spawn(move || {
        for line in std::io::stdin().lock().lines() {
            let Ok(line) = line else { return };
            if let Some(n) = line.strip_prefix("write ").and_then(|n| n.parse().ok()) {
                let _ = tx.send(n);
            }
        }
    });
    let mut written = 0u64;
    let mut reported = 0u64;
    loop {
        while let Ok(n) = rx.try_recv() {
            for _ in 0..n {
                let m = frame(written);
                rec.write(topics::CAN_FRAMES, m.t_ns, &m).expect("write");
                written += 1;
            }
            println!("@@ written {written}");
        }
        rec.tick().expect("tick");
        let durable = rec.counters().frames_durable;
        if durable != reported {
            reported = durable;
            println!("@@ durable {durable}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

struct ChildRecorder {
    child: Child,
    lines: BufReader<ChildStdout>,
}

impl ChildRecorder {
    fn spawn(path: &Path, flush_ms: u64) -> Self {
        let exe = std::env::current_exe().expect("test binary");
        let mut child = Command::new(exe)
            .args(["--exact", "durable_child", "--ignored", "--nocapture"])
            .env(CHILD_ENV, path)
            .env(FLUSH_ENV, flush_ms.to_string())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("spawn child");
        let lines = BufReader::new(child.stdout.take().expect("child stdout"));
        Self { child, lines }
    }

    fn send(&mut self, line: &str) {
        let stdin = self.child.stdin.as_mut().expect("child stdin");
        writeln!(stdin, "{line}").expect("write to child");
        stdin.flush().expect("flush to child");
    }

    /// Reads the child's lines until one `@@ WHAT N` with N >= `at_least`; returns N.
    fn wait_for(&mut self, what: &str, at_least: u64) -> u64 {
        let prefix = format!("@@ {what} ");
        let mut line = String::new();
        loop {
            line.clear();
            let n = self.lines.read_line(&mut line).expect("read child");
            assert!(n > 0, "child ended before reporting {what} {at_least}");
            if let Some(v) = line.trim().strip_prefix(&prefix)
                && let Ok(v) = v.parse::<u64>()
                && v >= at_least
            {
                return v;
            }
        }
    }

    /// SIGKILL (what `Child::kill` sends), then reap.
    fn kill(mut self) {
        self.child.kill().expect("kill child");
        let _ = self.child.wait();
    }
}

/// Frames of a recovered file, in order, as their indices.
fn recovered_frames(path: &Path) -> Vec<u64> {
    let bytes = std::fs::read(path).expect("read recovered");
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).expect("a valid recording") {
        let m = m.expect("every message of a recovered file reads");
        assert_eq!(m.channel.topic, topics::CAN_FRAMES.name);
        let batch = CanFramesMsg::decode(&m.channel.message_encoding, &m.data).expect("frames");
        assert_eq!(batch.frames.first().map(|f| f.t_ns), Some(m.log_time));
        for v in batch.frames {
            out.push((v.t_ns - common::T0_NS) / 1_000_000);
        }
    }
    out
}

/// The topics of the channel records a (possibly unfinished) file holds, read record by
/// record through its chunks, stopping at the cut.
fn channel_topics(path: &Path) -> Vec<String> {
    let bytes = std::fs::read(path).expect("read file");
    let records = mcap::read::ChunkFlattener::new_with_options(
        &bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .expect("starts as an MCAP file");
    let mut t = Vec::new();
    for r in records {
        let Ok(r) = r else { break };
        if let mcap::records::Record::Channel(c) = r {
            t.push(c.topic);
        }
    }
    t.sort();
    t
}

#[test]
fn killed_before_the_first_flush_recovers_to_a_valid_recording() {
    let dir = common::scratch("durable-early");
    let path = dir.join("early.mcap");
    // A flush interval far beyond the test: the kill comes before the first one.
    let mut child = ChildRecorder::spawn(&path, 60_000);
    child.send("write 50");
    child.wait_for("written", 50);
    child.kill();
    let size = std::fs::metadata(&path).expect("the file exists").len();
    println!("killed file: {size} bytes");
    let mut want: Vec<String> = topics::ALL.iter().map(|t| t.name.to_owned()).collect();
    want.sort();
    assert_eq!(
        channel_topics(&path),
        want,
        "every channel reached the disk at creation"
    );
    let fixed = dir.join("recovered.mcap");
    let report = recover(&path, &fixed).expect("an early kill recovers");
    println!("{report:?}");
    assert_eq!(
        report.messages, 0,
        "nothing was synced, nothing is invented"
    );
    assert!(recovered_frames(&fixed).is_empty(), "a valid, empty file");
    mcap::read::footer(&std::fs::read(&fixed).expect("read")).expect("a finished file");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killed_later_loses_only_what_came_after_the_last_sync() {
    let dir = common::scratch("durable-late");
    let path = dir.join("late.mcap");
    let mut child = ChildRecorder::spawn(&path, 100);
    child.send("write 2000");
    child.wait_for("written", 2000);
    let durable = child.wait_for("durable", 2000);
    child.send("write 700");
    let written = child.wait_for("written", 2700);
    child.kill();
    let fixed = dir.join("recovered.mcap");
    let report = recover(&path, &fixed).expect("recover");
    let frames = recovered_frames(&fixed);
    println!(
        "durable {durable}, written {written}, recovered {} ({:?})",
        frames.len(),
        report.stopped
    );
    // Frames are recorded in batches: the report counts messages.
    let messages = common::topic_counts(&fixed)
        .get(topics::CAN_FRAMES.name)
        .copied()
        .unwrap_or(0);
    assert_eq!(report.messages as usize, messages);
    assert!(
        frames.len() as u64 >= durable,
        "every frame reported durable is recovered"
    );
    assert!(frames.len() as u64 <= written);
    let prefix: Vec<u64> = (0..frames.len() as u64).collect();
    assert_eq!(
        frames, prefix,
        "a contiguous prefix, in order, no duplicates"
    );
    assert!(
        written - frames.len() as u64 <= written - durable,
        "loses at most what came after the last sync"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn retention_deletes_the_oldest_first_and_never_the_open_file() {
    let dir = common::scratch("retention");
    let mut opts = common::recorder_options();
    // Small files: batched protobuf frames take about a third of the bytes JSON took.
    opts.rotate_size_bytes = 8 * 1024;
    opts.chunk_size_bytes = 4 * 1024;
    let quota = 25 * 1024;
    let policy = Retention {
        quota_bytes: Some(quota),
        min_free_bytes: None,
    };
    let mut rec = Recorder::in_dir(&dir, opts, "test")
        .expect("recorder")
        .with_retention(policy);
    let mut last_index = 0;
    for i in 0..40_000u64 {
        let m = frame(i);
        rec.write(topics::CAN_FRAMES, m.t_ns, &m).expect("write");
        if i % 500 == 0 {
            rec.sync().expect("sync");
            rec.apply_retention();
            let open = rec.files().last().expect("an open file").clone();
            assert!(open.exists(), "the open file is never deleted");
            last_index = rec.files().len();
        }
    }
    let made = rec.files().to_vec();
    let c = rec.counters();
    rec.finish().expect("finish");
    println!("{} files made, {c:?}", made.len());
    assert!(last_index >= 8, "enough files to need the quota");
    let left: Vec<_> = retention::recordings(&dir, "driveby")
        .expect("list")
        .into_iter()
        .map(|(p, _)| p)
        .collect();
    // What is left is the newest files, in creation order; the oldest went first.
    assert_eq!(left.as_slice(), &made[made.len() - left.len()..]);
    assert!(left.len() < made.len());
    assert_eq!(c.files_deleted as usize, made.len() - left.len());
    assert!(c.bytes_freed > 0);
    // The quota held at the last sweep (the open file may have grown since).
    assert!(c.usage_bytes <= quota, "{} > {quota}", c.usage_bytes);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_free_space_floor_deletes_until_it_holds() {
    let dir = common::scratch("retention-floor");
    let mut made = Vec::new();
    for i in 0..6 {
        let p = dir.join(format!("driveby-20260101T00000{i}Z-000.mcap"));
        std::fs::write(&p, vec![0u8; 1000]).expect("write");
        made.push(p);
    }
    std::fs::write(dir.join("other.mcap"), b"not ours").expect("write");
    // A filesystem of 10 000 bytes with 4 000 taken by something else: 0 free now.
    let capacity: u64 = 10_000;
    let mut free = |d: &Path| {
        let used: u64 = retention::recordings(d, "driveby")
            .map(|v| v.iter().map(|f| f.1).sum())
            .unwrap_or(0);
        Ok::<u64, retention::RetentionError>(capacity - 4_000 - used)
    };
    let policy = Retention {
        quota_bytes: None,
        min_free_bytes: Some(2_500),
    };
    let open = made[0].clone();
    let s = retention::sweep(&dir, "driveby", Some(&open), &policy, &mut free).expect("sweep");
    // The oldest is open, so the next three go to free 3 000 bytes.
    assert_eq!(s.deleted, made[1..4].to_vec());
    assert_eq!(s.freed_bytes, 3_000);
    assert_eq!(s.usage_bytes, 3_000);
    assert!(open.exists() && dir.join("other.mcap").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_burst_of_stream_time_is_synced_before_the_wall_interval() {
    let dir = common::scratch("durable-burst");
    let mut opts = common::recorder_options();
    // An interval far longer than the test: its 0.9 of wall time never passes here, so every
    // sync below is the burst rule's, whatever the machine's load. The burst rule waits a
    // hundredth of the interval (1 s) after the last sync.
    opts.flush_interval = Duration::from_secs(100);
    let mut rec = Recorder::single_file(&dir.join("burst.mcap"), opts, "test");
    // 150 s of stream at once, as after a stall: more stream than the interval.
    let spaced = |i: u64| CanFrameMsg {
        t_ns: common::T0_NS + i * 50_000_000,
        ..frame(i)
    };
    for i in 0..3000 {
        let m = spaced(i);
        rec.write(topics::CAN_FRAMES, m.t_ns, &m).expect("write");
    }
    // Synced once the hundredth has passed: polled until it happens, bounded well inside the
    // 90 s the wall rule would need.
    let polled = std::time::Instant::now();
    while rec.counters().frames_durable == 0 {
        assert!(
            polled.elapsed() < Duration::from_secs(60),
            "150 s of stream were never synced (the wall interval is 100 s)"
        );
        std::thread::sleep(Duration::from_millis(5));
        rec.tick().expect("tick");
    }
    assert_eq!(
        rec.counters().frames_durable,
        3000,
        "the whole burst at once"
    );
    // Less stream than the interval waits for the wall interval, however often it ticks.
    for i in 3000..3100 {
        let m = spaced(i);
        rec.write(topics::CAN_FRAMES, m.t_ns, &m).expect("write");
        rec.tick().expect("tick");
    }
    assert_eq!(rec.counters().frames_durable, 3000, "5 s of stream waits");
    rec.finish().expect("finish");
    // recovered_frames counts in milliseconds of stream, 50 a frame here.
    let frames = recovered_frames(&dir.join("burst.mcap"));
    let expected: Vec<u64> = (0..3100).map(|i| i * 50).collect();
    assert_eq!(frames, expected, "finish writes the rest");
    let _ = std::fs::remove_dir_all(&dir);
}
