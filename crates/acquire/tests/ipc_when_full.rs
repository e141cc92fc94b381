//! What the daemon's publishers do for a subscriber too slow for them, through real iceoryx2
//! services: waiting for it (a replay or the simulator) delivers every batch in order and
//! counts no overrun; discarding (a live bus) delivers some and counts every other one as an
//! overrun, exactly; and a subscriber that takes nothing at all is waited for once, then given
//! up on, so the publisher finishes with the rest counted as overruns instead of hanging; and
//! a stop request (the daemon's SIGTERM) ends a wait at once, however long it was to last.

mod common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use driveby_acquire::ipc::{IpcPublisher, WhenFull, create_node, open_pubsub};
use driveby_wire::axle::Axle;
use driveby_wire::config::Iceoryx2Config;
use driveby_wire::ipc::AccelBatch;

const BATCHES: u64 = 300;
/// The subscriber's buffer: far smaller than what is published, so it fills.
const BUFFER: usize = 2;

/// A subscriber on its own thread: it says when it has the first batch (iceoryx2 connects a
/// subscriber at its first receive; before that a full buffer is dropped uncounted), then takes
/// one batch every `pause` (none at all, for `None`, until the publisher is done) until
/// `BATCHES` came or the publisher is done and nothing is left. Returns the batches' sequence
/// numbers in the order received.
fn slow_subscriber(
    cfg: &Iceoryx2Config,
    pause: Option<Duration>,
    ready: mpsc::Sender<()>,
    done: mpsc::Receiver<()>,
) -> std::thread::JoinHandle<Vec<u64>> {
    let cfg = cfg.clone();
    std::thread::spawn(move || {
        let node = create_node("when-full-subscriber", &cfg).expect("node");
        let service = open_pubsub::<AccelBatch>(&node, &cfg.accel).expect("accel service");
        let sub = service
            .subscriber_builder()
            .buffer_size(BUFFER)
            .create()
            .expect("subscriber");
        ready.send(()).expect("ready");
        let mut got = Vec::new();
        let end = Instant::now() + Duration::from_secs(120);
        let mut publisher_done = false;
        while (got.len() as u64) < BATCHES && Instant::now() < end {
            publisher_done |= done.try_recv().is_ok();
            if pause.is_none() && !got.is_empty() && !publisher_done {
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
            match sub.receive().expect("receive") {
                Some(s) => {
                    got.push(s.first_seq);
                    if got.len() == 1 {
                        ready.send(()).expect("first batch");
                    }
                }
                None if publisher_done => break,
                None => {}
            }
            std::thread::sleep(pause.unwrap_or_default());
        }
        got
    })
}

/// Publishes `BATCHES` batches with `when_full` to a subscriber taking one every `pause`
/// (after the first); returns what it received and the overruns counted.
fn publish_to_slow_subscriber(
    tag: &str,
    when_full: WhenFull,
    pause: Option<Duration>,
) -> (Vec<u64>, u64) {
    publish_with_stop(tag, when_full, pause, None)
}

/// Batch `seq` of node 1.
fn batch(seq: u64) -> AccelBatch {
    AccelBatch::new(Some(Axle::Front), 1, seq, seq * 1_000_000, 1000.0)
}

/// [`publish_to_slow_subscriber`], its waits ended by `stop` when given.
fn publish_with_stop(
    tag: &str,
    when_full: WhenFull,
    pause: Option<Duration>,
    stop: Option<Arc<AtomicBool>>,
) -> (Vec<u64>, u64) {
    let cfg = common::unique_ipc_config(&format!("when-full-{tag}"));
    let (ready_tx, ready_rx) = mpsc::channel();
    let (done_tx, done_rx) = mpsc::channel();
    let subscriber = slow_subscriber(&cfg, pause, ready_tx, done_rx);
    ready_rx.recv().expect("subscriber ready");
    let mut ipc = IpcPublisher::open(&cfg, when_full).expect("publishers");
    if let Some(stop) = stop {
        ipc = ipc.stop_waiting_on(stop);
    }
    ipc.accel(&batch(0)).expect("publish");
    ready_rx.recv().expect("the first batch taken");
    for seq in 1..BATCHES {
        ipc.accel(&batch(seq)).expect("publish");
    }
    done_tx.send(()).expect("done");
    let got = subscriber.join().expect("subscriber thread");
    (got, ipc.overruns())
}

#[test]
fn a_replay_waits_for_a_slow_subscriber_and_loses_nothing() {
    let (got, overruns) = publish_to_slow_subscriber(
        "wait",
        WhenFull::Wait(WhenFull::REPLAY_WAIT),
        Some(Duration::from_micros(300)),
    );
    assert_eq!(overruns, 0);
    assert_eq!(
        got,
        (0..BATCHES).collect::<Vec<_>>(),
        "every batch, in order"
    );
}

#[test]
fn a_live_bus_discards_for_a_slow_subscriber_and_counts_each_one() {
    let (got, overruns) =
        publish_to_slow_subscriber("discard", WhenFull::Discard, Some(Duration::from_millis(2)));
    assert!(overruns > 0, "a subscriber this slow overran");
    assert_eq!(
        got.len() as u64 + overruns,
        BATCHES,
        "each batch either received or counted"
    );
    assert!(got.windows(2).all(|w| w[0] < w[1]), "in order: {got:?}");
}

#[test]
fn a_subscriber_that_takes_nothing_is_given_up_on_and_the_rest_counted() {
    let (got, overruns) =
        publish_to_slow_subscriber("stuck", WhenFull::Wait(Duration::from_millis(200)), None);
    // The first, then its buffer's worth.
    let buffered = 1 + BUFFER as u64;
    assert_eq!(got, (0..buffered).collect::<Vec<_>>());
    assert_eq!(overruns, BATCHES - buffered);
}

#[test]
fn a_stop_request_ends_a_wait_for_a_stuck_subscriber_at_once() {
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            // A wait of an hour, which only the stop request can end.
            let r = publish_with_stop(
                "stop",
                WhenFull::Wait(Duration::from_secs(3600)),
                None,
                Some(stop),
            );
            let _ = tx.send(r);
        });
    }
    std::thread::sleep(Duration::from_millis(200));
    stop.store(true, Ordering::Relaxed);
    // A liveness bound, not a speed target: the wait was to last an hour.
    let (got, overruns) = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("the stop request did not end the wait");
    let buffered = 1 + BUFFER as u64;
    assert_eq!(got, (0..buffered).collect::<Vec<_>>());
    assert_eq!(overruns, BATCHES - buffered);
}

#[test]
fn a_stuck_subscriber_is_given_up_on_while_a_slow_one_is_still_waited_for() {
    let cfg = common::unique_ipc_config("when-full-two");
    let (stuck_ready, stuck_ready_rx) = mpsc::channel();
    let (slow_ready, slow_ready_rx) = mpsc::channel();
    let (stuck_done, stuck_done_rx) = mpsc::channel();
    let (slow_done, slow_done_rx) = mpsc::channel();
    let stuck = slow_subscriber(&cfg, None, stuck_ready, stuck_done_rx);
    let slow = slow_subscriber(
        &cfg,
        Some(Duration::from_micros(300)),
        slow_ready,
        slow_done_rx,
    );
    for r in [&stuck_ready_rx, &slow_ready_rx] {
        r.recv().expect("subscriber ready");
    }
    let ipc =
        IpcPublisher::open(&cfg, WhenFull::Wait(Duration::from_millis(200))).expect("publishers");
    ipc.accel(&batch(0)).expect("publish");
    for r in [&stuck_ready_rx, &slow_ready_rx] {
        r.recv().expect("the first batch taken");
    }
    for seq in 1..BATCHES {
        ipc.accel(&batch(seq)).expect("publish");
    }
    for d in [stuck_done, slow_done] {
        d.send(()).expect("done");
    }
    let buffered = 1 + BUFFER as u64;
    assert_eq!(
        stuck.join().expect("stuck subscriber"),
        (0..buffered).collect::<Vec<_>>()
    );
    assert_eq!(
        slow.join().expect("slow subscriber"),
        (0..BATCHES).collect::<Vec<_>>(),
        "the slow subscriber, still waited for, got every batch in order"
    );
    assert_eq!(ipc.overruns(), BATCHES - buffered, "the stuck one's, only");
}
