//! Replays of candump logs shaped like a real truck's J1939 bus, each through the candump
//! source and the core: several ECUs sending CCVS1, another ECU's frames on our status ids,
//! and frame times that jump (one frame from the future, the wall clock stepped back, also on
//! a live bus, whose health runs on the host's monotonic clock).
//! Expected values come from the bytes written into the log, not from our codec.

mod common;

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use driveby_acquire::core::{AcquireCore, Notice, Output};
use driveby_acquire::daemon::{NoSupervisor, RunOptions, Sinks, run};
use driveby_acquire::health::{HealthReport, StatusConflict};
use driveby_acquire::recorder::Recorder;
use driveby_acquire::source::candump::CandumpSource;
use driveby_acquire::source::{FrameSource, SourceEvent};
use driveby_wire::can::{
    AccelFrame, CanFrame, FirmwareVersion, NodeErrorFlags, NodeStatus, Record, hex_encode,
};
use driveby_wire::topics::AcquireHealthMsg;

const T0: u64 = common::T0_NS;
const MS: u64 = 1_000_000;
const S: u64 = 1_000_000_000;

/// A candump `-L` line.
fn line(log: &mut String, t_ns: u64, id: &str, data: &str) {
    let _ = writeln!(
        log,
        "({}.{:06}) can0 {id}#{data}",
        t_ns / S,
        (t_ns % S) / 1000
    );
}

fn frame_line(log: &mut String, t_ns: u64, f: &CanFrame) {
    let id = if f.extended {
        format!("{:08X}", f.id)
    } else {
        format!("{:03X}", f.id)
    };
    line(log, t_ns, &id, &hex_encode(f.data()));
}

/// CCVS1 from source address `sa` at `speed_mps`: 1/256 km/h per bit in bytes 1-2.
fn ccvs(log: &mut String, t_ns: u64, sa: u8, speed_mps: f64) -> f64 {
    let raw = (speed_mps * 3.6 * 256.0).round() as u16;
    let [lo, hi] = raw.to_le_bytes();
    line(
        log,
        t_ns,
        &format!("18FEF1{sa:02X}"),
        &format!("FF{lo:02X}{hi:02X}FFFFFFFFFF"),
    );
    f64::from(raw) / 256.0 / 3.6
}

/// Our two nodes streaming at 1 kHz from `from_ns` for `dur_ns`, with a 1 Hz status each.
fn our_nodes(log: &mut String, from_ns: u64, dur_ns: u64) {
    let codec = common::codec();
    let frames = dur_ns / (3 * MS);
    for i in 0..frames {
        let t = from_ns + i * 3 * MS + 2 * MS;
        for node in [1u8, 2] {
            let a = AccelFrame::new(node, (3 * i) as u16, &[0.1, -0.2, 0.3]).expect("3 samples");
            let f = codec.encode(&Record::Accel(a)).expect("encodes");
            frame_line(log, t + u64::from(node) * 10_000, &f);
        }
        if i % 333 == 100 {
            for node in [1u8, 2] {
                let f = codec
                    .encode(&Record::NodeStatus(our_status(node)))
                    .expect("encodes");
                frame_line(log, t + 500_000 + u64::from(node) * 10_000, &f);
            }
        }
    }
}

fn our_status(node: u8) -> NodeStatus {
    NodeStatus {
        node,
        sample_rate_hz: 1000.0,
        range_mps2: 32.0,
        temperature_c: 25.0,
        error_flags: NodeErrorFlags(0),
        firmware: FirmwareVersion {
            major: 1,
            minor: 0,
            patch: 0,
        },
    }
}

/// Writes `log`, replays it through the core, returns the outputs and the final health.
fn replay(log: &str, name: &str) -> (AcquireCore, Vec<Output>, HealthReport) {
    let dir = common::scratch(name);
    let path = dir.join("truck.log");
    std::fs::write(&path, log).expect("write log");
    let mut src = CandumpSource::open(&path).expect("opens");
    let mut core = common::core();
    let mut out = Vec::new();
    while let Some(ev) = src.next_event().expect("reads") {
        match ev {
            SourceEvent::Frame(rx) => core.push(&rx, &mut out),
            other => panic!("unexpected {other:?}"),
        }
    }
    core.flush(&mut out);
    let health = core.health();
    let _ = std::fs::remove_dir_all(&dir);
    (core, out, health)
}

#[test]
fn two_speed_senders_are_never_mixed() {
    // Engine (0x00) at 5.7 m/s, brakes (0x0B) and a trailer EBS (0xC8, not listed) at other
    // speeds, each every 100 ms. The engine stops sending after 6 s.
    let mut log = String::new();
    let (mut engine, mut brakes) = (0.0, 0.0);
    for k in 0..100u64 {
        let t = T0 + k * 100 * MS;
        if k < 60 {
            engine = ccvs(&mut log, t, 0x00, 5.7);
        }
        brakes = ccvs(&mut log, t + 50 * MS, 0x0B, 16.2);
        ccvs(&mut log, t + 70 * MS, 0xC8, 7.0);
    }
    let (mut core, out, health) = replay(&log, "speed");
    let speeds: Vec<(u64, f64)> = out
        .iter()
        .filter_map(|o| match o {
            Output::Speed(s) => Some((s.t_ns, s.speed_mps)),
            _ => None,
        })
        .collect();
    let (before, after): (Vec<_>, Vec<_>) = speeds.iter().partition(|(t, _)| *t < T0 + 6 * S);
    assert_eq!(before.len(), 60);
    let same = |a: f64, b: f64| (a - b).abs() < 1e-9;
    assert!(before.iter().all(|&&(_, v)| same(v, engine)), "{before:?}");
    // The engine's last speed was at 5.9 s: the brakes take over with their first frame more
    // than 1 s later (6.95 s) and keep it to the end (9.95 s).
    assert_eq!(after.len(), 31, "{after:?}");
    assert!(
        after
            .iter()
            .all(|&&(t, v)| same(v, brakes) && t >= T0 + 6_950 * MS),
        "{after:?} {brakes}"
    );
    let c = core.counters();
    assert_eq!(
        c.speed_source_switches, 2,
        "the first choice and one switch"
    );
    assert_eq!(c.speed_other_sources, 260 - 91);
    assert_eq!(health.speed_source_address, Some(0x0B));
    // The published /acquire/health says the same.
    assert_eq!(health.msg.speed_source_address, Some(0x0B));
    assert_eq!(health.msg.speed_other_sources, 169);
    assert_eq!(health.msg.speed_source_switches, 2);
    // And the daemon is told, to log each switch.
    let switches: Vec<(Option<u8>, u8)> = core
        .take_notices()
        .into_iter()
        .filter_map(|n| match n {
            Notice::SpeedSource { from, to, .. } => Some((from, to)),
            _ => None,
        })
        .collect();
    assert_eq!(switches, vec![(None, 0x00), (Some(0x00), 0x0B)]);
    // What averaging would have given: (5.7 + 16.2) / 2 = 10.95 m/s; nothing of the sort.
    assert!(speeds.iter().all(|&(_, v)| (v - 10.95).abs() > 1.0));
}

/// A truck ECU's frame on 0x310 / 0x311, as seen on a real bus: its bytes decode to 5.375 degC
/// and error flags 221 (node 1) or 9.375 degC and 232 (node 2), with reserved bits set.
fn foreign_status(log: &mut String, t_ns: u64) {
    // Temperature is bits 24..33 at 0.125 degC: 43 -> 5.375, 75 -> 9.375.
    line(log, t_ns, "310", "3A07002B00DD410C");
    line(log, t_ns + MS, "311", "1C02004B00E8130A");
}

#[test]
fn foreign_status_frames_are_not_our_nodes_status() {
    // Only the truck's frames: our nodes are not on this bus at all.
    let mut log = String::new();
    for k in 0..50u64 {
        foreign_status(&mut log, T0 + k * 100 * MS);
    }
    let (_, _, h) = replay(&log, "foreign-only");
    for id in [1u8, 2] {
        let n = h.msg.nodes.iter().find(|n| n.node == id).expect("listed");
        assert_eq!((n.temperature_c, n.error_flags), (None, 0), "node {id}");
        assert!(n.silent, "node {id} sent no sample");
        let k = h.conflicts.iter().find(|k| k.node == id).expect("named");
        assert_eq!(k.conflict, StatusConflict::NoSamples);
        assert_eq!(k.status_frames, 50);
        let said = n.status_conflict.as_deref().unwrap_or_default();
        assert!(said.contains("no samples"), "{said}");
    }

    // The truck's frames mixed with ours: our status stays ours, the conflict is named.
    let mut log = String::new();
    our_nodes(&mut log, T0, 5 * S);
    for k in 0..50u64 {
        foreign_status(&mut log, T0 + k * 100 * MS + 1_234_567);
    }
    // candump logs are in time order.
    let mut lines: Vec<&str> = log.lines().collect();
    lines.sort_by_key(|l| l[1..l.find(')').expect("timestamp")].to_owned());
    let (mut core, _, h) = replay(&(lines.join("\n") + "\n"), "foreign-mixed");
    for id in [1u8, 2] {
        let n = h.msg.nodes.iter().find(|n| n.node == id).expect("listed");
        assert_eq!(
            (n.temperature_c, n.error_flags),
            (Some(25.0), 0),
            "node {id}"
        );
        assert!(!n.silent);
        let ipc = h.nodes.iter().find(|n| n.node == id).expect("listed");
        assert_eq!((ipc.sample_rate_hz, ipc.firmware), (1000.0, [1, 0, 0]));
        let k = h.conflicts.iter().find(|k| k.node == id).expect("named");
        let flags = if id == 1 { 221 } else { 232 };
        assert_eq!(k.conflict, StatusConflict::ReservedBits(flags));
        assert_eq!((k.rejected, k.status_frames), (50, 55));
        let said = n.status_conflict.as_deref().unwrap_or_default();
        assert!(
            said.contains(&format!("reserved error bits set (flags {flags})")),
            "{said}"
        );
    }
    assert_eq!(core.counters().status_rejected, 100);
    assert_eq!(h.msg.status_rejected, 100);
    // One notice per node (the reason did not change), naming the id the frames came on.
    let notices: Vec<(u8, u32)> = core
        .take_notices()
        .into_iter()
        .filter_map(|n| match n {
            Notice::StatusConflict { node, id, .. } => Some((node, id)),
            _ => None,
        })
        .collect();
    assert_eq!(notices, vec![(1, 0x310), (2, 0x311)]);
}

/// `/acquire/health` messages of a recording.
fn health_messages(path: &Path) -> Vec<AcquireHealthMsg> {
    let bytes = std::fs::read(path).expect("read recording");
    let stream = mcap::MessageStream::new(&bytes).expect("mcap stream");
    stream
        .filter_map(|m| m.ok())
        .filter(|m| m.channel.topic == "/acquire/health")
        .map(|m| serde_json::from_slice(&m.data).expect("health JSON"))
        .collect()
}

#[test]
fn a_future_frame_or_the_clock_stepping_back_keeps_health_running() {
    // 12 s of our nodes. At 3 s one CCVS1 frame is stamped a year ahead; at 7 s the logging
    // PC's clock steps back an hour, so every later frame is an hour "earlier".
    let mut log = String::new();
    our_nodes(&mut log, T0, 12 * S);
    let year = 365 * 86_400 * S;
    let mut lines: Vec<String> = Vec::new();
    for l in log.lines() {
        let t: f64 = l[1..l.find(')').expect("ts")].parse().expect("seconds");
        let t_ns = (t * 1e6).round() as u64 * 1000;
        let rest = &l[l.find(')').expect("ts") + 1..];
        let shifted = if t_ns >= T0 + 7 * S {
            t_ns - 3600 * S
        } else {
            t_ns
        };
        lines.push(format!(
            "({}.{:06}){rest}",
            shifted / S,
            (shifted % S) / 1000
        ));
        if lines.len() == 2000 {
            let mut one = String::new();
            ccvs(&mut one, t_ns + year, 0x00, 20.0);
            lines.push(one.trim_end().to_owned());
        }
    }
    let dir = common::scratch("time-jumps");
    let path = dir.join("truck.log");
    std::fs::write(&path, lines.join("\n") + "\n").expect("write log");
    let mut src = CandumpSource::open(&path).expect("opens");
    let mut core = common::core();
    let rec = dir.join("run.mcap");
    let mut sinks = Sinks {
        recorder: Some(Recorder::single_file(
            &rec,
            common::recorder_options(),
            src.iface(),
        )),
        ipc: None,
    };
    let opts = RunOptions {
        realtime: false,
        health_interval_ns: S,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let summary = run(&mut src, &mut core, &mut sinks, &opts, &mut NoSupervisor).expect("run");
    assert_eq!(
        summary.counters.time_jumps, 3,
        "into the future, back, the step back"
    );
    let health = health_messages(&rec);
    // One report per second of data (the first after 1 s) and the final one.
    assert!(health.len() >= 12, "{} health reports", health.len());
    assert!(health.windows(2).all(|w| w[1].t_ns > w[0].t_ns));
    for h in &health {
        for n in &h.nodes {
            assert!(!n.silent, "node {} reported silent at {}", n.node, h.t_ns);
        }
    }
    let last = health.last().expect("a report");
    assert_eq!(last.time_jumps, 3);
    let span_s = (last.t_ns - health[0].t_ns) as f64 / 1e9;
    assert!(
        (10.0..12.0).contains(&span_s),
        "health spans {span_s} s of run clock"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A live bus in memory: frames as a socket would deliver them, host-clock health.
struct LiveBus {
    frames: std::vec::IntoIter<driveby_acquire::source::RxFrame>,
}

impl FrameSource for LiveBus {
    fn next_event(&mut self) -> Result<Option<SourceEvent>, driveby_acquire::SourceError> {
        Ok(self.frames.next().map(SourceEvent::Frame))
    }
    fn iface(&self) -> &str {
        "live0"
    }
    fn is_live(&self) -> bool {
        true
    }
}

#[test]
fn a_live_bus_whose_wall_clock_steps_back_keeps_its_nodes_alive() {
    // Kernel timestamps are wall time: 3 s of frames, then the clock steps back an hour.
    let codec = common::codec();
    let mut frames = Vec::new();
    for i in 0..1000u64 {
        let t = T0 + i * 3 * MS - if i >= 500 { 3600 * S } else { 0 };
        for node in [1u8, 2] {
            let a = AccelFrame::new(node, (3 * i) as u16, &[0.1, -0.2, 0.3]).expect("3 samples");
            let f = codec.encode(&Record::Accel(a)).expect("encodes");
            frames.push(driveby_acquire::source::RxFrame {
                t_ns: t + u64::from(node) * 10_000,
                kind: driveby_acquire::source::RxKind::Data(f),
            });
        }
    }
    let dir = common::scratch("live-step-back");
    let rec = dir.join("live.mcap");
    let mut src = LiveBus {
        frames: frames.into_iter(),
    };
    let mut core = common::core();
    let mut sinks = Sinks {
        recorder: Some(Recorder::single_file(
            &rec,
            common::recorder_options(),
            "live0",
        )),
        ipc: None,
    };
    let opts = RunOptions {
        realtime: false,
        health_interval_ns: S,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let summary = run(&mut src, &mut core, &mut sinks, &opts, &mut NoSupervisor).expect("run");
    assert_eq!(summary.counters.time_jumps, 1);
    let health = health_messages(&rec);
    let last = health.last().expect("the final report");
    assert_eq!(last.time_jumps, 1);
    for n in &last.nodes {
        assert!(!n.silent, "node {} reported silent after the step", n.node);
        assert_eq!(n.frames, 1000);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
