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
