//! Node clock model against synthetic truth: receive jitter (with bursts), node clock drift of
//! +-100 ppm, dropped frames, counter wrap, a silence longer than the counter's range, and a
//! node reset. Reconstructed sample times must lie within 50 us of the true sample times.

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

struct Run {
    max_err_ns: f64,
    gaps: Vec<Discontinuity>,
    dropped_runs: usize,
    dropped_samples: u64,
}

/// Simulates `frames` frames of 3 samples from a node whose clock runs `drift_ppm` fast.
fn run(drift_ppm: f64, frames: usize, drop_prob: f64, seed: u64, warmup_frames: usize) -> Run {
    let cfg = ClockConfig::default();
    let mut clock = NodeClock::new(cfg);
    let mut rng = Rng(seed);
    let period_ns = 1e6 / (1.0 + drift_ppm * 1e-6);
    let t0_ns = 1.7e18;
    let start_counter: u16 = 65_000;
    let mut max_err_ns: f64 = 0.0;
    let mut gaps = Vec::new();
    let (mut dropped_runs, mut dropped_samples, mut in_drop) = (0, 0, false);
    for i in 0..frames {
        let k = 3 * i as u64;
        if rng.next_f64() < drop_prob {
            dropped_samples += 3;
            if !in_drop {
                dropped_runs += 1;
            }
            in_drop = true;
            continue;
        }
        in_drop = false;
        let sample_t = |k: u64| t0_ns + k as f64 * period_ns;
        // Jitter: 0..300 us, plus a 2 ms burst delay on 2 % of frames.
        let mut jitter = rng.next_f64() * 300e3;
        if rng.next_f64() < 0.02 {
            jitter += 2e6;
        }
        let t_rx = sample_t(k + 2) + cfg.latency_ns as f64 + jitter;
        let counter = start_counter.wrapping_add(k as u16);
        let obs = clock.observe(counter, 3, t_rx as u64);
        assert_eq!(obs.seq, u64::from(start_counter) + k, "unwrapped counter");
        gaps.extend(obs.discontinuity);
        if i >= warmup_frames {
            for j in 0..3 {
                let t = clock.sample_t_ns(obs.seq + j).expect("clock has data") as f64;
                max_err_ns = max_err_ns.max((t - sample_t(k + j)).abs());
            }
        }
    }
    Run {
        max_err_ns,
        gaps,
        dropped_runs,
        dropped_samples,
    }
}

#[test]
fn jitter_and_drift_stay_within_50_us() {
    for (drift_ppm, seed) in [(0.0, 1), (100.0, 2), (-100.0, 3), (60.0, 4)] {
        // 333 frames = 1 s of warm-up, then 60 s checked.
        let r = run(drift_ppm, 333 * 61, 0.0, seed, 333);
        println!(
            "drift {drift_ppm:+} ppm: max error {:.1} us",
            r.max_err_ns / 1e3
        );
        assert!(
            r.max_err_ns < 50e3,
            "drift {drift_ppm}: {} ns",
            r.max_err_ns
        );
        assert!(r.gaps.is_empty());
    }
}

#[test]
fn warm_up_error_is_bounded_by_jitter() {
    let r = run(100.0, 333, 0.0, 9, 1);
    println!("first second: max error {:.1} us", r.max_err_ns / 1e3);
    assert!(r.max_err_ns < 350e3);
}

#[test]
fn dropped_frames_are_reported_never_filled() {
    let r = run(100.0, 333 * 30, 0.03, 5, 333);
    println!(
        "3 % drops: max error {:.1} us, {} gaps, {} samples missing",
        r.max_err_ns / 1e3,
        r.gaps.len(),
        r.dropped_samples
    );
    assert!(r.max_err_ns < 50e3);
    // A run of drops that ends the stream is not seen; every other run is one gap.
    assert!(r.gaps.len() == r.dropped_runs || r.gaps.len() + 1 == r.dropped_runs);
    let reported: u64 = r.gaps.iter().map(Discontinuity::missing).sum();
    assert!(reported <= r.dropped_samples && reported + 3 * 50 >= r.dropped_samples);
    assert!(
        r.gaps
            .iter()
            .all(|g| matches!(g, Discontinuity::Gap { .. }))
    );
}

#[test]
fn silence_longer_than_the_counter_range_counts_the_wraps() {
    let mut clock = NodeClock::new(ClockConfig::default());
    let t0 = 1_700_000_000_000_000_000u64;
    for i in 0..1000u64 {
        clock.observe((3 * i) as u16, 3, t0 + (3 * i + 2) * 1_000_000 + 150_000);
    }
    // 100 s of silence (100 000 samples, more than one wrap), then frames again.
    let k = 3000 + 100_000;
    let obs = clock.observe(k as u16, 3, t0 + (k + 2) * 1_000_000 + 150_000);
    assert_eq!(obs.seq, k);
    assert_eq!(
        obs.discontinuity,
        Some(Discontinuity::Gap { missing: 100_000 })
    );
    let t = clock.sample_t_ns(k).expect("time") as i64;
    assert!((t - (t0 + k * 1_000_000) as i64).abs() < 50_000);
}

#[test]
fn counter_going_back_restarts_the_model() {
    let mut clock = NodeClock::new(ClockConfig::default());
    let t0 = 1_700_000_000_000_000_000u64;
    for i in 0..100u64 {
        clock.observe(
            (1000 + 3 * i) as u16,
            3,
            t0 + (3 * i + 2) * 1_000_000 + 150_000,
        );
    }
    // The node resets: counter 0 arrives 30 ms after the last frame.
    let obs = clock.observe(0, 3, t0 + (300 + 30) * 1_000_000 + 150_000);
    match obs.discontinuity {
        Some(Discontinuity::Backwards { back_by, missing }) => {
            assert_eq!(back_by, 1300);
            assert!((25..=35).contains(&missing), "missing {missing}");
        }
        other => panic!("expected a backwards jump, got {other:?}"),
    }
    assert!(obs.seq > 1000 + 300, "unwrapped counter stays monotonic");
}

/// Frames of 3 samples from a node `drift_ppm` fast whose frames really take `latency_ns` to
/// arrive (plus 0-300 us of jitter), received on a host clock offset by `host_offset_ns(i)`
/// at frame `i`. Per frame: the reconstructed time of its first sample minus the true one on
/// the host clock, ns.
fn errors(
    cfg: ClockConfig,
    frames: usize,
    drift_ppm: f64,
    latency_ns: f64,
    seed: u64,
    host_offset_ns: impl Fn(usize) -> f64,
) -> (NodeClock, Vec<f64>) {
    let mut clock = NodeClock::new(cfg);
    let mut rng = Rng(seed);
    let period_ns = 1e6 / (1.0 + drift_ppm * 1e-6);
    let t0_ns = 1.7e18;
    let mut out = Vec::with_capacity(frames);
    for i in 0..frames {
        let k = 3 * i as u64;
        let sample_t = |k: u64| t0_ns + k as f64 * period_ns + host_offset_ns(i);
        let t_rx = sample_t(k + 2) + latency_ns + rng.next_f64() * 300e3;
        let obs = clock.observe(k as u16, 3, t_rx as u64);
        let t = clock.sample_t_ns(obs.seq).expect("clock has data") as f64;
        out.push(t - sample_t(k));
    }
    (clock, out)
}

fn max_abs(e: &[f64]) -> f64 {
    e.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// A host clock that steps 20 ms forward (NTP) moves the model after STEP_BLOCKS (3) blocks
/// of 32 frames that are all equally late, and no sooner: the first block after the step is
/// still on the old line (20 ms off the stepped clock), from the fifth on it is within 50 us
/// again. A backlog after a 20 ms stall that drains within one block (the delay shrinking
/// 1 ms a frame) never moves it.
#[test]
fn a_host_clock_step_moves_the_model_and_a_backlog_does_not() {
    let cfg = ClockConfig::default();
    let step_at = 3000;
    let (_, e) = errors(cfg, 6000, 50.0, cfg.latency_ns as f64, 11, |i| {
        if i >= step_at { 20e6 } else { 0.0 }
    });
    let block = cfg.block_frames;
    assert!(max_abs(&e[1000..step_at]) < 50e3, "before the step");
    let first_block = &e[step_at..step_at + block];
    assert!(
        first_block.iter().all(|x| (x + 20e6).abs() < 1e6),
        "one late block does not move the model: {:?}",
        &first_block[..4]
    );
    let settled = step_at + 5 * block;
    assert!(
        max_abs(&e[settled..]) < 50e3,
        "after the step: {}",
        max_abs(&e[settled..])
    );

    // A stall: frames 3000.. are held and then delivered late, 20 ms at first and 1 ms less
    // with each frame, so the delay is gone after 20 frames, inside one block.
    let mut clock = NodeClock::new(cfg);
    let mut rng = Rng(12);
    let mut worst: f64 = 0.0;
    for i in 0..6000usize {
        let k = 3 * i as u64;
        let sample_t = |k: u64| 1.7e18 + k as f64 * 1e6;
        let backlog = if i >= step_at {
            (20e6 - 1e6 * (i - step_at) as f64).max(0.0)
        } else {
            0.0
        };
        let t_rx = sample_t(k + 2) + cfg.latency_ns as f64 + rng.next_f64() * 300e3 + backlog;
        let obs = clock.observe(k as u16, 3, t_rx as u64);
        if i >= 1000 {
            let t = clock.sample_t_ns(obs.seq).expect("data") as f64;
            worst = worst.max((t - sample_t(k)).abs());
        }
    }
    assert!(worst < 50e3, "a backlog moved the model: {worst} ns");
}

/// Drift within `max_drift_ppm` is tracked (rate within 5 ppm of the truth); drift beyond it
/// is clamped at the bound exactly, and the model then stays under the frames by resetting
/// its offset, so the time error stays below one fitting window's worth of excess drift.
#[test]
fn drift_beyond_the_clamp_is_held_at_the_bound() {
    let cfg = ClockConfig::default();
    let (clock, e) = errors(cfg, 20_000, 200.0, cfg.latency_ns as f64, 21, |_| 0.0);
    let true_rate = 1000.0 * (1.0 + 200e-6);
    assert!(
        // Measured 1.4 ppm.
        (clock.rate_hz() / true_rate - 1.0).abs() < 5e-6,
        "{} vs {true_rate}",
        clock.rate_hz()
    );
    assert!(max_abs(&e[2000..]) < 50e3);

    for drift in [600.0, -600.0] {
        let (clock, e) = errors(cfg, 20_000, drift, cfg.latency_ns as f64, 22, |_| 0.0);
        let bound = 1e3 / (1.0 - drift.signum() * cfg.max_drift_ppm * 1e-6);
        assert!(
            (clock.rate_hz() - bound).abs() < 1e-9,
            "{drift} ppm: rate {} vs the clamp's {bound}",
            clock.rate_hz()
        );
        // 300 ppm of excess over the 32 x 32 x 3 ms window is 0.9 ms at most.
        let worst = max_abs(&e[2000..]);
        eprintln!("{drift} ppm: worst error {worst:.0} ns with the rate clamped");
        assert!(worst < 1.0e6, "{drift} ppm: {worst} ns");
    }
}

/// Two nodes with unequal latency (150 us and 400 us), each configured with its own: both
/// reconstruct the true sample times within 50 us, so their streams line up. A node whose
/// real latency is 250 us more than configured is late by exactly that (the latency is not
/// observable from timestamps), which is why it is configured per node.
#[test]
fn unequal_per_node_latency_is_removed_by_each_nodes_own_setting() {
    for (latency, seed) in [(150_000u64, 31), (400_000, 32)] {
        let cfg = ClockConfig {
            latency_ns: latency,
            ..ClockConfig::default()
        };
        let (_, e) = errors(cfg, 5000, 80.0, latency as f64, seed, |_| 0.0);
        assert!(
            max_abs(&e[1000..]) < 50e3,
            "{latency} ns: {}",
            max_abs(&e[1000..])
        );
    }
    let cfg = ClockConfig::default();
    let (_, e) = errors(cfg, 5000, 80.0, cfg.latency_ns as f64 + 250e3, 33, |_| 0.0);
    let tail = &e[1000..];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    assert!((mean - 250e3).abs() < 50e3, "mean error {mean} ns");
}
