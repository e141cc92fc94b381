//! Detection at fleet scale: K trailers cross a bridge once a day each; how many days after a
//! 2 % -> 3 % damping change does the bridge's alarm fire, at the shipped statistic (each
//! trailer's 50-crossing baseline, its last 20 crossings, 9 999 splits) and the alarm threshold
//! of 5 % false alarms per bridge per year evaluated daily (`alarm_rate` 0.05 / 365)?
//!
//! The crossings are the indicator-level simulated fleets of tests/synth (each trailer its own
//! level, the scatter and the expected fall of docs/study-detection's processor indicator), at
//! two change sizes: the nominal one and the smaller one the full detection run measured
//! (`synth::STUDY_DELTA`); not
//! vbi-simulated crossings through the processor: a trial is up to 130 crossings per trailer
//! and the table needs thousands of trials, hours of simulation per K on this machine. Each
//! trailer's history: 50 baseline crossings, 20 more before the change (monitoring in steady
//! state, so the current set slides over the change), then one changed crossing a day. The
//! bridge is evaluated once a day with the fleet's own functions (trailer_stat, stouffer).
//! A measurement for BENCHMARKS.md and the README, run in release:
//! `cargo test -p driveby-fleet --release --test days_to_detect -- --ignored --nocapture`

mod synth;

use driveby_fleet::statistic::{StatConfig, alarm_threshold, stouffer, trailer_stat};
use synth::{Rng, crossing};

/// Days followed after the change.
const DAYS: usize = 60;

/// The first day (1-based) after the change on which the bridge's Z passes the alarm threshold
/// for a bridge crossed by `k` trailers, or `None` within [`DAYS`].
fn days_to_alarm(
    k: usize,
    bridge: usize,
    seed: u64,
    delta: f64,
    cfg: &StatConfig,
) -> Option<usize> {
    let mut rng = Rng::new(seed);
    let threshold = alarm_threshold(cfg);
    let mut histories: Vec<(f64, Vec<driveby_fleet::statistic::Usable>)> = (0..k)
        .map(|_| {
            let level = 0.5 * rng.normal();
            let h = (0..cfg.baseline + cfg.sliding)
                .map(|_| crossing(&mut rng, bridge % 7, level, 0.0, 1.0))
                .collect();
            (level, h)
        })
        .collect();
    for day in 1..=DAYS {
        let mut p = Vec::with_capacity(k);
        for (t, (level, h)) in histories.iter_mut().enumerate() {
            h.push(crossing(&mut rng, bridge % 7, *level, delta, 1.0));
            let s = trailer_stat(&format!("b{bridge}/t{t}/d{day}"), h, cfg);
            p.extend(s.p_value);
        }
        if stouffer(&p).is_some_and(|(z, _)| z > threshold) {
            return Some(day);
        }
    }
    None
}

/// The q-quantile of detection days, undetected trials counted as beyond [`DAYS`].
fn quantile(days: &[Option<usize>], q: f64) -> String {
    let mut d: Vec<usize> = days.iter().map(|d| d.unwrap_or(usize::MAX)).collect();
    d.sort_unstable();
    let i = ((d.len() as f64 * q).ceil() as usize).clamp(1, d.len()) - 1;
    match d[i] {
        usize::MAX => format!("> {DAYS}"),
        v => v.to_string(),
    }
}

#[test]
#[ignore = "a measurement, run in release"]
fn days_until_a_two_to_three_percent_change_is_flagged_for_1_5_and_20_trailers() {
    let cfg = StatConfig::default();
    let trials: usize = std::env::var("DRIVEBY_DETECT_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100);
    println!(
        "| change size | trailers K | trials | flagged within {DAYS} days | median days | 90 % of bridges flagged by day |"
    );
    println!("|---|---|---|---|---|---|");
    let mut medians = Vec::new();
    for (name, delta) in [
        ("nominal (delta 1)", 1.0),
        ("as the detection study measured", synth::STUDY_DELTA),
    ] {
        let mut of_delta = Vec::new();
        for k in [1usize, 5, 20] {
            let days: Vec<Option<usize>> = (0..trials)
                .map(|b| days_to_alarm(k, b, 1000 * k as u64 + b as u64, delta, &cfg))
                .collect();
            let found = days.iter().filter(|d| d.is_some()).count();
            println!(
                "| {name} | {k} | {trials} | {found} ({:.0} %) | {} | {} |",
                100.0 * found as f64 / trials as f64,
                quantile(&days, 0.5),
                quantile(&days, 0.9),
            );
            let mut d: Vec<usize> = days.iter().map(|d| d.unwrap_or(DAYS + 1)).collect();
            d.sort_unstable();
            of_delta.push(d[d.len() / 2]);
        }
        medians.push(of_delta);
    }
    // More trailers never take longer: the evidence adds up across them.
    for m in &medians {
        assert!(m[0] >= m[1] && m[1] >= m[2], "{medians:?}");
    }
}
