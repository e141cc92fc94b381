//! The fleet statistic on simulated fleets (tests/synth): with no change its false-alarm rate
//! stays at the target as the number of trailers K grows (1, 5, 20), within a binomial
//! tolerance; on a damped bridge it detects, and more often with more trailers; and each
//! trailer's permutation p-value is itself calibrated, the sequential one (stopped after
//! `stop_after` splits reach the statistic) as well as the full one it is checked against.

mod synth;

use driveby_dsp::roc::wilson_interval;
use driveby_fleet::statistic::{
    StatConfig, permutation_p, stouffer, trailer_stat, warning_threshold,
};
use synth::{Rng, history};

/// Small sets so that a debug build runs thousands of bridges: the permutation's guarantee
/// does not depend on the sizes.
fn cfg() -> StatConfig {
    StatConfig {
        baseline: 20,
        sliding: 5,
        draws: 99,
        warning_rate: 0.05,
        ..StatConfig::default()
    }
}

/// The share of `bridges` simulated bridges, each crossed by `k` trailers, whose fleet Z
/// exceeds the warning threshold; and every trailer's p-value.
fn run(k: usize, bridges: usize, delta: f64, seed: u64) -> (usize, Vec<f64>) {
    let c = cfg();
    let mut rng = Rng::new(seed);
    let mut hits = 0;
    let mut all_p = Vec::new();
    for b in 0..bridges {
        let p: Vec<f64> = (0..k)
            .filter_map(|t| {
                let h = history(&mut rng, b % 7, c.baseline, c.sliding, delta, 1.0);
                trailer_stat(&format!("b{b}/t{t}"), &h, &c).p_value
            })
            .collect();
        assert_eq!(p.len(), k, "every trailer compared");
        let (z, _) = stouffer(&p).expect("a Z");
        hits += usize::from(z > warning_threshold(&c));
        all_p.extend(p);
    }
    (hits, all_p)
}

#[test]
fn false_alarm_rate_holds_for_1_5_and_20_trailers() {
    const BRIDGES: usize = 300;
    for (k, seed) in [(1, 11), (5, 12), (20, 13)] {
        let (hits, p) = run(k, BRIDGES, 0.0, seed);
        // The target is inside the 99.9 % Wilson interval of the measured rate.
        let (lo, hi) = wilson_interval(hits, BRIDGES, 0.999).expect("interval");
        eprintln!("K = {k}: {hits} / {BRIDGES} false alarms, 99.9 % interval [{lo:.3}, {hi:.3}]");
        assert!(lo <= 0.05 && 0.05 <= hi, "K = {k}: {hits} / {BRIDGES}");
        // And the trailers' own p-values: P(p <= a) close to a.
        for a in [0.05, 0.2, 0.5] {
            let below = p.iter().filter(|&&x| x <= a).count();
            let (lo, hi) = wilson_interval(below, p.len(), 0.999).expect("interval");
            assert!(
                lo <= a + 0.005 && a - 0.005 <= hi,
                "K = {k}, P(p <= {a}): {below} / {}",
                p.len()
            );
        }
    }
}

#[test]
fn a_damped_bridge_is_found_more_often_by_more_trailers() {
    const BRIDGES: usize = 60;
    let mut rates = Vec::new();
    for (k, seed) in [(1, 21), (5, 22), (20, 23)] {
        let (hits, _) = run(k, BRIDGES, 1.0, seed);
        eprintln!("K = {k}: 2 % -> 3 % found on {hits} / {BRIDGES} bridges");
        rates.push(hits);
    }
    // Five current crossings of one trailer, each shifted by a quarter of its scatter or less
    // (less near the cancellation speed, which also weighs less): one trailer finds the change
    // on about one bridge in eight at 5 %, five on about 45 %, twenty on over 90 % (measured on
    // 100 bridges each: 13, 44, 93).
    assert!(rates[0] < 20, "{rates:?}");
    assert!(rates[1] > rates[0] + 8, "{rates:?}");
    assert!(rates[2] >= 48 && rates[2] > rates[1] + 15, "{rates:?}");
}

/// Besag & Clifford's sequential p-value against the full one on the same splits: 400
/// unchanged and 100 changed trailers, 999 splits, stopped after 20 reach the statistic.
/// Where fewer than 20 of all 999 reach it the two are the same number (the stop never came);
/// where the stop came, at draw l, the sequential p is 20 / l and the full one counts at
/// least those 20; on the unchanged trailers the sequential p is calibrated on its own, and
/// it decides at 5 % as the full one does for all but a few trailers near the level.
#[test]
fn the_sequential_p_value_agrees_with_the_full_one_and_is_calibrated() {
    const DRAWS: usize = 999;
    const H: usize = 20;
    let c = cfg();
    let mut rng = Rng::new(31);
    let (mut null_seq, mut disagree, mut stopped, mut small) = (Vec::new(), 0, 0, 0);
    for t in 0..500 {
        let delta = if t < 400 { 0.0 } else { 2.0 };
        let h = history(&mut rng, t % 7, c.baseline, c.sliding, delta, 1.0);
        let (base, cur) = h.split_at(c.baseline);
        let key = format!("seq/{t}");
        let (s_full, p_full) = permutation_p(&key, base, cur, DRAWS, 0).expect("full p");
        let (s_seq, p_seq) = permutation_p(&key, base, cur, DRAWS, H).expect("sequential p");
        assert_eq!(s_full, s_seq, "trailer {t}: one statistic");
        // The full test's exceedances among its draws: p_full = (1 + g) / (1 + DRAWS).
        let g = (p_full * (DRAWS + 1) as f64).round() as usize - 1;
        if g < H {
            small += 1;
            assert_eq!(p_seq, p_full, "trailer {t}: never stopped, {g} exceedances");
        } else {
            stopped += 1;
            let l = H as f64 / p_seq;
            assert!(
                (l - l.round()).abs() < 1e-6 && (H as f64..=DRAWS as f64).contains(&l.round()),
                "trailer {t}: sequential p {p_seq} is not {H} / l"
            );
            assert!(
                p_full >= (H + 1) as f64 / (DRAWS + 1) as f64,
                "trailer {t}: full p {p_full} counts fewer than {H}"
            );
        }
        disagree += usize::from((p_seq <= 0.05) != (p_full <= 0.05));
        if t < 400 {
            null_seq.push(p_seq);
        }
    }
    eprintln!(
        "sequential vs full p: {stopped} stopped early, {small} drew all {DRAWS} (equal), \
         {disagree} of 500 decided otherwise at 5 %"
    );
    assert!(
        stopped > 300 && small >= 20,
        "{stopped} stopped, {small} not"
    );
    assert!(disagree <= 15, "{disagree} of 500 decided otherwise at 5 %");
    for a in [0.05, 0.2, 0.5] {
        let below = null_seq.iter().filter(|&&x| x <= a).count();
        let (lo, hi) = wilson_interval(below, null_seq.len(), 0.999).expect("interval");
        assert!(
            lo <= a + 0.005 && a - 0.005 <= hi,
            "P(p_seq <= {a}): {below} / {}",
            null_seq.len()
        );
    }
}

/// The cost of one trailer's p-value at the shipped sizes (50 / 20, 9 999 splits), for
/// BENCHMARKS.md: `cargo test -p driveby-fleet --release --test statistic -- --ignored
/// --nocapture`.
#[test]
#[ignore = "a measurement, run in release"]
fn cost_of_one_trailer_p_value_at_the_shipped_sizes() {
    let c = StatConfig::default();
    let mut rng = Rng::new(5);
    let h = history(&mut rng, 0, c.baseline, c.sliding, 0.0, 1.0);
    let runs = 5;
    for (what, stop_after) in [("in full", 0), ("sequential, h = 20", c.stop_after)] {
        let c = StatConfig { stop_after, ..c };
        let start = std::time::Instant::now();
        for i in 0..runs {
            let s = trailer_stat(&format!("cost/{i}"), &h, &c);
            assert!(s.p_value.is_some());
        }
        let per = start.elapsed().as_secs_f64() / runs as f64;
        eprintln!(
            "one unchanged trailer's p-value, 50 / 20, 9 999 splits {what}: {:.2} ms",
            per * 1e3
        );
    }
}
