//! Node clock model paths the jitter-and-drift suite (clock_model.rs) leaves unpinned: a host
//! clock step, a backlog that drains, drift beyond the configured clamp, the measured rate, the
//! latency a deployment configures, and the model's answers before and after its first frame.
//! Truth is synthetic: a node sampling at a known rate, frames of 3 samples received after a
//! known latency plus a bounded delay.

use driveby_acquire::clock::{ClockConfig, Discontinuity, NodeClock};

/// Small deterministic generator (xorshift), so the test needs no RNG crate.
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

const T0_NS: f64 = 1.7e18;

/// A node whose clock runs `drift_ppm` fast, sending frames of 3 samples.
struct Node {
    period_ns: f64,
    latency_ns: f64,
    rng: Rng,
}

impl Node {
    fn new(drift_ppm: f64, latency_ns: u64, seed: u64) -> Self {
        Self {
            period_ns: 1e6 / (1.0 + drift_ppm * 1e-6),
            latency_ns: latency_ns as f64,
            rng: Rng(seed),
        }
    }

    /// True host time of sample `k`, ns (before any host clock step).
    fn sample_t(&self, k: u64) -> f64 {
        T0_NS + k as f64 * self.period_ns
    }

    /// Receive time of frame `i` (samples 3i..3i+2) with up to 300 us of delay, plus `extra_ns`.
    fn rx(&mut self, i: u64, extra_ns: f64) -> u64 {
        let jitter = self.rng.next_f64() * 300e3;
        (self.sample_t(3 * i + 2) + self.latency_ns + jitter + extra_ns) as u64
    }
}

/// Largest |model - truth| over the three samples of frame `i`, ns; `offset_ns` moves the truth.
fn frame_error(clock: &NodeClock, node: &Node, i: u64, offset_ns: f64) -> f64 {
    (0..3)
        .map(|j| {
            let t = clock.sample_t_ns(3 * i + j).expect("clock has data") as f64;
            (t - (node.sample_t(3 * i + j) + offset_ns)).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_host_clock_step_is_followed_after_three_blocks_and_not_before() {
    let cfg = ClockConfig::default();
    let mut clock = NodeClock::new(cfg);
    let mut node = Node::new(50.0, cfg.latency_ns, 11);
    let step_ns = 20e6;
    let step_at = 2000u64;
    let block = cfg.block_frames as u64;
    let mut worst_before: f64 = 0.0;
    let mut worst_after: f64 = 0.0;
    for i in 0..step_at + 1000 {
        let extra = if i >= step_at { step_ns } else { 0.0 };
        let t = node.rx(i, extra);
        let obs = clock.observe((3 * i) as u16, 3, t);
        assert_eq!(obs.seq, 3 * i);
        assert_eq!(obs.discontinuity, None, "a clock step is not a counter gap");
        if (step_at..step_at + 2 * block).contains(&i) {
            // The first two late blocks may still be a backlog: the model keeps the old line.
            worst_before = worst_before.max(frame_error(&clock, &node, i, 0.0));
        }
        if i >= step_at + 5 * block {
            // From the third late block on, the step is taken: times follow the new host clock.
            worst_after = worst_after.max(frame_error(&clock, &node, i, step_ns));
        }
    }
    println!(
        "host step of 20 ms: {:.1} us before it is taken, {:.1} us after",
        worst_before / 1e3,
        worst_after / 1e3
    );
    assert!(worst_before < 50e3, "moved early: {worst_before} ns");
    assert!(
        worst_after < 50e3,
        "did not follow the step: {worst_after} ns"
    );
}

#[test]
fn a_draining_backlog_does_not_move_the_model() {
    // A 20 ms stall whose queued frames then drain, the delay shrinking by 6 ms a block: every
    // block's best frame is late, but never equally late three times, so it is not a clock step.
    let cfg = ClockConfig::default();
    let mut clock = NodeClock::new(cfg);
    let mut node = Node::new(-80.0, cfg.latency_ns, 12);
    let stall_at = 2000u64;
    let drain_frames = 4 * cfg.block_frames as u64;
    let mut worst: f64 = 0.0;
    for i in 0..stall_at + 1000 {
        let extra = if (stall_at..stall_at + drain_frames).contains(&i) {
            let into = (i - stall_at) as f64 / cfg.block_frames as f64;
            (20e6 - 6e6 * into).max(0.0)
        } else {
            0.0
        };
        let t = node.rx(i, extra);
        let obs = clock.observe((3 * i) as u16, 3, t);
        assert_eq!(obs.discontinuity, None);
        if i >= 333 {
            worst = worst.max(frame_error(&clock, &node, i, 0.0));
        }
    }
    println!("draining 20 ms backlog: max error {:.1} us", worst / 1e3);
    assert!(worst < 50e3, "the backlog moved the model: {worst} ns");
}

#[test]
fn measured_rate_is_the_node_rate_in_host_time() {
    let cfg = ClockConfig::default();
    for drift_ppm in [100.0, -150.0] {
        let mut clock = NodeClock::new(cfg);
        let mut node = Node::new(drift_ppm, cfg.latency_ns, 13);
        for i in 0..333 * 20 {
            let t = node.rx(i, 0.0);
            clock.observe((3 * i) as u16, 3, t);
        }
        let want = 1000.0 * (1.0 + drift_ppm * 1e-6);
        let got = clock.rate_hz();
        println!("drift {drift_ppm:+} ppm: rate {got:.5} Hz (truth {want:.5})");
        // 10 ppm of tolerance against effects of 100 and 150 ppm.
        assert!((got - want).abs() < 1e-2, "{got} vs {want}");
    }
}

#[test]
fn drift_beyond_the_clamp_is_held_at_the_clamp() {
    // A node 1000 ppm fast against a 300 ppm bound: the fitted period stops at
    // period (1 - 300 ppm), so the rate is 1000 / (1 - 3e-4) Hz, not the node's 1001 Hz.
    let cfg = ClockConfig::default();
    for (drift_ppm, sign) in [(1000.0, -1.0), (-1000.0, 1.0)] {
        let mut clock = NodeClock::new(cfg);
        let mut node = Node::new(drift_ppm, cfg.latency_ns, 14);
        for i in 0..333 * 10 {
            let t = node.rx(i, 0.0);
            clock.observe((3 * i) as u16, 3, t);
        }
        let want = 1000.0 / (1.0 + sign * cfg.max_drift_ppm * 1e-6);
        let got = clock.rate_hz();
        println!("drift {drift_ppm:+} ppm: clamped rate {got:.6} Hz (bound {want:.6})");
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
}

#[test]
fn configured_latency_is_taken_off_the_receive_time() {
    // A slow node link: 2 ms from the last sample to reception.
    let cfg = ClockConfig {
        latency_ns: 2_000_000,
        ..ClockConfig::default()
    };
    let mut clock = NodeClock::new(cfg);
    let mut node = Node::new(30.0, cfg.latency_ns, 15);
    let mut worst: f64 = 0.0;
    for i in 0..333 * 5 {
        let t = node.rx(i, 0.0);
        clock.observe((3 * i) as u16, 3, t);
        if i >= 333 {
            worst = worst.max(frame_error(&clock, &node, i, 0.0));
        }
    }
    assert!(worst < 50e3, "{worst} ns");
}

#[test]
fn before_and_after_the_first_frame() {
    let cfg = ClockConfig {
        nominal_rate_hz: 512.0,
        ..ClockConfig::default()
    };
    let mut clock = NodeClock::new(cfg);
    assert_eq!(clock.sample_t_ns(0), None);
    assert_eq!(clock.next_seq(), None);
    assert_eq!(clock.rate_hz(), 512.0);
    // A first frame of 4 samples from counter 700, received 150 us after its last sample.
    let period_ns = 1e9 / 512.0;
    let t_rx = 1_000_000_000_000u64;
    let obs = clock.observe(700, 4, t_rx);
    assert_eq!(obs.seq, 700);
    assert_eq!(obs.discontinuity, None);
    assert_eq!(clock.next_seq(), Some(704));
    // With one frame the line has the nominal slope through its last sample.
    let last = clock.sample_t_ns(703).expect("time") as f64;
    assert!((last - (t_rx as f64 - 150e3)).abs() <= 1.0, "{last}");
    let first = clock.sample_t_ns(700).expect("time") as f64;
    assert!((last - first - 3.0 * period_ns).abs() <= 1.0, "{first}");
    assert_eq!(clock.rate_hz(), 512.0);
    // An empty frame counts as one sample, so the counter still advances.
    let obs = clock.observe(704, 0, t_rx + period_ns as u64);
    assert_eq!(obs.seq, 704);
    assert_eq!(clock.next_seq(), Some(705));
}

#[test]
fn a_node_reset_reports_its_estimated_loss() {
    let mut clock = NodeClock::new(ClockConfig::default());
    let mut node = Node::new(0.0, 150_000, 16);
    for i in 0..200u64 {
        let t = node.rx(i, 0.0);
        clock.observe((5000 + 3 * i) as u16, 3, t);
    }
    // The counter restarts at 0 where sample 600 + 60 would have been: 60 samples lost.
    let t = node.rx(220, 0.0);
    let obs = clock.observe(0, 3, t);
    let d = obs.discontinuity.expect("reset reported");
    assert!(
        matches!(d, Discontinuity::Backwards { back_by: 5600, .. }),
        "{d:?}"
    );
    // Jitter stays below 300 us, under half a sample, so the estimate rounds to the truth.
    assert_eq!(d.missing(), 60, "{d:?}");
    // The model restarted on the new counter: the frames that follow carry on without a break,
    // and after a second of them the sample times are as good as before the reset.
    let mut worst: f64 = 0.0;
    for j in 1..1000u64 {
        let t = node.rx(220 + j, 0.0);
        let next = clock.observe((3 * j) as u16, 3, t);
        assert_eq!(next.discontinuity, None, "frame {j} after the reset");
        assert_eq!(next.seq, obs.seq + 3 * j);
        if j >= 333 {
            let got = clock.sample_t_ns(next.seq).expect("time") as f64;
            worst = worst.max((got - node.sample_t(3 * (220 + j))).abs());
        }
    }
    assert!(worst < 50e3, "after the reset: {worst} ns");
}

#[test]
fn a_change_of_drift_is_tracked_within_the_fitting_window() {
    // The node's oscillator warms up: -100 ppm for 60 s, then +100 ppm. The fit looks at the
    // last 32 blocks (about 3 s), so 3 s after the change the old slope is forgotten; a fit over
    // the whole history would lag by far more than 50 us.
    let cfg = ClockConfig::default();
    let mut clock = NodeClock::new(cfg);
    let mut rng = Rng(17);
    let (slow_ns, fast_ns) = (1e6 / (1.0 - 100e-6), 1e6 / (1.0 + 100e-6));
    let change_k = 60_000u64;
    let sample_t = |k: u64| {
        if k < change_k {
            T0_NS + k as f64 * slow_ns
        } else {
            T0_NS + change_k as f64 * slow_ns + (k - change_k) as f64 * fast_ns
        }
    };
    let mut worst: f64 = 0.0;
    for i in 0..30_000u64 {
        let t = sample_t(3 * i + 2) + cfg.latency_ns as f64 + rng.next_f64() * 300e3;
        let obs = clock.observe((3 * i) as u16, 3, t as u64);
        assert_eq!(obs.discontinuity, None);
        if 3 * i >= change_k + 4_000 {
            for j in 0..3 {
                let got = clock.sample_t_ns(3 * i + j).expect("time") as f64;
                worst = worst.max((got - sample_t(3 * i + j)).abs());
            }
        }
    }
    println!(
        "drift change -100 -> +100 ppm: max error {:.1} us",
        worst / 1e3
    );
    assert!(worst < 50e3, "{worst} ns");
    assert!(
        (clock.rate_hz() - 1000.1).abs() < 1e-2,
        "{}",
        clock.rate_hz()
    );
}

#[test]
fn a_frame_earlier_than_the_line_lowers_it_at_once() {
    // The first frame is held 2 ms on the bus; the next arrives on time. The line may not stay
    // above a frame that exists: from the second frame on, the times are right, without waiting
    // for the first block's fit.
    let cfg = ClockConfig::default();
    let mut clock = NodeClock::new(cfg);
    let mut node = Node::new(0.0, cfg.latency_ns, 18);
    let t = node.rx(0, 2e6);
    clock.observe(0, 3, t);
    for i in 1..10u64 {
        let t = node.rx(i, 0.0);
        clock.observe((3 * i) as u16, 3, t);
        let err = frame_error(&clock, &node, i, 0.0);
        assert!(err < 350e3, "frame {i}: {err} ns");
    }
}
