//! Fault injection into the core: wrong lengths, unknown ids, error frames and bus-off,
//! counter jumps, a node that falls silent, and a burst far above the bus rate. The core must
//! count each, keep going, and never invent samples.

mod common;

use driveby_acquire::core::Output;
use driveby_acquire::source::{CAN_ERR_BUSOFF, RxFrame, RxKind};
use driveby_wire::can::{AccelFrame, CanFrame, Record};
use driveby_wire::ipc::AccelBatch;

const T0: u64 = common::T0_NS;

fn accel(node: u8, counter: u16, t_ns: u64) -> RxFrame {
    static CODEC: std::sync::OnceLock<driveby_wire::can::TypedCodec> = std::sync::OnceLock::new();
    let rec = AccelFrame::new(node, counter, &[0.5, -0.5, 1.0]).expect("3 samples");
    let codec = CODEC.get_or_init(common::codec);
    let frame = codec.encode(&Record::Accel(rec)).expect("encodes");
    RxFrame {
        t_ns,
        kind: RxKind::Data(frame),
    }
}

fn raw(id: u32, data: &[u8], t_ns: u64) -> RxFrame {
    RxFrame {
        t_ns,
        kind: RxKind::Data(CanFrame::new(id, false, false, data).expect("valid frame")),
    }
}

/// Receive time of the frame whose first sample is `k`.
fn t_of(k: u64) -> u64 {
    T0 + (k + 2) * 1_000_000 + 150_000
}

fn batches(out: &[Output]) -> Vec<AccelBatch> {
    out.iter()
        .filter_map(|o| match o {
            Output::Accel(b) => Some(*b),
            _ => None,
        })
        .collect()
}

#[test]
fn bad_frames_are_counted_and_survived() {
    let mut core = common::core();
    let mut out = Vec::new();
    core.push(&accel(1, 0, t_of(0)), &mut out);
    core.push(&raw(0x110, &[0; 7], t_of(1)), &mut out);
    core.push(&raw(0x555, &[1, 2, 3], t_of(1)), &mut out);
    core.push(&raw(0x7FF, &[], t_of(1)), &mut out);
    for class in [0x04, CAN_ERR_BUSOFF, 0x20] {
        let rx = RxFrame {
            t_ns: t_of(1),
            kind: RxKind::Error { class },
        };
        core.push(&rx, &mut out);
    }
    core.push(&accel(1, 3, t_of(3)), &mut out);
    core.flush(&mut out);
    let c = core.counters();
    assert_eq!(c.frames, 8);
    assert_eq!(c.bad_lengths, 1);
    assert_eq!(c.unknown_ids, 2);
    assert_eq!((c.error_frames, c.bus_off), (3, 1));
    assert_eq!(c.counter_gaps, 0);
    let b = batches(&out);
    assert_eq!(b.len(), 1);
    assert_eq!(b[0].count, 6);
    let h = core.health();
    assert_eq!(
        (h.msg.bad_lengths, h.msg.unknown_ids, h.msg.bus_off),
        (1, 2, 1)
    );
}

#[test]
fn counter_jumps_are_reported_and_flag_the_next_batch() {
    let mut core = common::core();
    let mut out = Vec::new();
    for i in 0..10u64 {
        core.push(&accel(1, (3 * i) as u16, t_of(3 * i)), &mut out);
    }
    // 30 samples (10 frames) never arrive.
    for i in 20..30u64 {
        core.push(&accel(1, (3 * i) as u16, t_of(3 * i)), &mut out);
    }
    core.flush(&mut out);
    let gaps: Vec<_> = out
        .iter()
        .filter_map(|o| match o {
            Output::Gap { what, .. } => Some(what.missing()),
            _ => None,
        })
        .collect();
    assert_eq!(gaps, vec![30]);
    assert_eq!(core.counters().counter_gaps, 1);
    assert_eq!(core.counters().missing_samples, 30);
    let b = batches(&out);
    assert_eq!(b.len(), 2);
    assert_eq!(b[0].flags & AccelBatch::GAP_BEFORE, 0);
    assert_ne!(b[1].flags & AccelBatch::GAP_BEFORE, 0);
    assert_eq!(b[1].first_seq, 60);
    let total: u16 = b.iter().map(|b| b.count).sum();
    assert_eq!(total, 60, "no sample invented");
    let dt = b[1].t_ns as i64 - (T0 + 60 * 1_000_000) as i64;
    assert!(dt.abs() < 50_000, "time after gap off by {dt} ns");
}

#[test]
fn a_silent_node_is_reported_while_the_other_streams() {
    let mut core = common::core();
    let mut out = Vec::new();
    for i in 0..2000u64 {
        let k = 3 * i;
        core.push(&accel(1, k as u16, t_of(k)), &mut out);
        if i < 300 {
            core.push(&accel(2, k as u16, t_of(k) + 10_000), &mut out);
        }
    }
    let h = core.health();
    let node = |id: u8| {
        h.msg
            .nodes
            .iter()
            .find(|n| n.node == id)
            .expect("node listed")
    };
    assert!(!node(1).silent);
    assert!(node(2).silent, "node 2 has sent nothing for 5 s");
    assert!(h.nodes.iter().any(|n| n.node == 2 && n.silent));
    assert_eq!(node(1).frames, 2000);
    assert_eq!(node(2).frames, 300);
    assert_eq!(core.counters().counter_gaps, 0);
}

#[test]
fn a_burst_far_above_rate_keeps_every_sample_and_sane_times() {
    let mut core = common::core();
    let mut out = Vec::new();
    for i in 0..400u64 {
        core.push(&accel(1, (3 * i) as u16, t_of(3 * i)), &mut out);
    }
    // The driver stalls for 1 s, then delivers the backlog of 333 frames within 2 ms.
    let burst_t = t_of(3 * 400) + 1_000_000_000;
    for j in 0..333u64 {
        let i = 400 + j;
        core.push(&accel(1, (3 * i) as u16, burst_t + j * 6_000), &mut out);
    }
    for i in 733..1200u64 {
        core.push(&accel(1, (3 * i) as u16, t_of(3 * i)), &mut out);
    }
    core.flush(&mut out);
    assert_eq!(core.counters().counter_gaps, 0);
    let b = batches(&out);
    let total: u64 = b.iter().map(|b| u64::from(b.count)).sum();
    assert_eq!(total, 3 * 1200);
    for w in b.windows(2) {
        assert_eq!(w[0].first_seq + u64::from(w[0].count), w[1].first_seq);
        assert!(w[1].t_ns > w[0].t_ns);
    }
    let worst = b
        .iter()
        .map(|b| (b.t_ns as i64 - (T0 + b.first_seq * 1_000_000) as i64).abs())
        .max()
        .unwrap_or(0);
    println!("burst: worst batch time error {:.1} us", worst as f64 / 1e3);
    assert!(worst < 50_000);
}
