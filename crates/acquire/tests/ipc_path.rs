//! The IPC path end to end inside one test: the simulator through the core into the iceoryx2
//! publishers, and a subscriber that sleeps on a WaitSet (woken by the paired event service)
//! receives every batch, fix and health record in order: each node's samples, value for
//! value, are those its frames carried (decoded independently from the frames the simulator
//! emits), and each batch's time is its first sample's simulated time.

mod common;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use driveby_acquire::daemon::{NoSupervisor, RunOptions, Sinks, run};
use driveby_acquire::ipc::{IpcPublisher, WhenFull, create_node, open_event, open_pubsub};
use driveby_wire::ipc::{AccelBatch, GnssFix, NodeHealth};
use iceoryx2::prelude::*;

#[test]
fn publisher_to_subscriber_through_iceoryx2() {
    let cfg = common::unique_ipc_config("test");
    // The subscriber side, as driveby process would set it up.
    let node = create_node("test-subscriber", &cfg).expect("node");
    let accel_service = open_pubsub::<AccelBatch>(&node, &cfg.accel).expect("accel service");
    let accel_sub = accel_service
        .subscriber_builder()
        .buffer_size(cfg.accel.subscriber_max_buffer_size)
        .create()
        .expect("subscriber");
    let gnss_service = open_pubsub::<GnssFix>(&node, &cfg.gnss).expect("gnss service");
    let gnss_sub = gnss_service
        .subscriber_builder()
        .buffer_size(cfg.gnss.subscriber_max_buffer_size)
        .create()
        .expect("subscriber");
    let health_service = open_pubsub::<NodeHealth>(&node, &cfg.health).expect("health");
    let health_sub = health_service
        .subscriber_builder()
        .buffer_size(cfg.health.subscriber_max_buffer_size)
        .create()
        .expect("subscriber");
    let accel_event = open_event(&node, &cfg.accel).expect("event service");
    let listener = accel_event.listener_builder().create().expect("listener");

    let mut sinks = Sinks {
        recorder: None,
        ipc: Some(IpcPublisher::open(&cfg, WhenFull::Discard).expect("publishers")),
    };
    let mut core = common::core();
    let opts = RunOptions {
        realtime: false,
        health_interval_ns: 1_000_000_000,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let summary = run(
        &mut common::sim_source(&[4], 0.0),
        &mut core,
        &mut sinks,
        &opts,
        &mut NoSupervisor,
    )
    .expect("run");

    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .expect("waitset");
    let guard = waitset.attach_notification(&listener).expect("attach");
    let mut woke = false;
    waitset
        .wait_and_process_once_with_timeout(
            |id| {
                if id.has_event_from(&guard) {
                    woke = true;
                    listener.try_wait(|_| {}).expect("drain events");
                }
                CallbackProgression::Continue
            },
            Duration::from_secs(2),
        )
        .expect("wait");
    assert!(woke, "the event service woke the WaitSet");

    let mut batches = Vec::new();
    while let Some(s) = accel_sub.receive().expect("receive") {
        batches.push(*s);
    }
    let mut fixes = 0;
    while gnss_sub.receive().expect("receive").is_some() {
        fixes += 1;
    }
    let mut health = Vec::new();
    while let Some(s) = health_sub.receive().expect("receive") {
        health.push(*s);
    }
    println!(
        "{} batches, {fixes} fixes, {} health records received",
        batches.len(),
        health.len()
    );
    assert_eq!(batches.len() as u64, summary.accel_batches);
    assert_eq!(fixes, summary.gnss_fixes);
    assert_eq!(summary.counters.ipc_overruns, 0);
    for axle in [0u8, 1] {
        let b: Vec<_> = batches.iter().filter(|b| b.axle == axle).collect();
        assert!(!b.is_empty());
        for w in b.windows(2) {
            assert_eq!(w[0].first_seq + u64::from(w[0].count), w[1].first_seq);
            assert_eq!(w[1].flags & AccelBatch::GAP_BEFORE, 0);
        }
    }
    // Values and times against the source: the same simulated crossing, its frames decoded.
    let fed = common::fed(&mut common::sim_source(&[4], 0.0));
    assert_eq!(fed.samples.len(), 2, "two accel nodes fed");
    for (&node, want) in &fed.samples {
        let b: Vec<&AccelBatch> = batches.iter().filter(|b| b.node == node).collect();
        let got: Vec<f64> = b.iter().flat_map(|b| b.samples().iter().copied()).collect();
        assert_eq!(got.len(), want.len(), "node {node}: samples received");
        assert!(
            got.iter()
                .zip(want)
                .all(|(a, w)| a.to_bits() == w.to_bits()),
            "node {node}: received samples differ from the frames fed"
        );
        // Sample k of the simulation is at T0 + k ms; the counter started at 65 000.
        let first = b[0].first_seq;
        assert_eq!(
            first % 65_536,
            65_000,
            "node {node}: first sample's counter"
        );
        let worst = b
            .iter()
            .map(|b| {
                let want = common::T0_NS + (b.first_seq - first) * 1_000_000;
                b.t_ns.abs_diff(want)
            })
            .max()
            .unwrap_or(0);
        println!("node {node}: batch times within {worst} ns of the simulated sample times");
        // The rear node's frames go on the bus 10 us after the front's (the simulator's
        // arbitration order), which the clock model cannot tell from later samples.
        assert!(
            worst <= 11_000,
            "node {node}: a batch time is {worst} ns off"
        );
        assert!(b.iter().all(|b| b.rate_hz == 1000.0), "node {node}: rate");
    }
    assert!(
        health
            .iter()
            .any(|h| h.node == 1 && h.frames > 0 && !h.silent)
    );
}
