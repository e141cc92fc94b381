//! One gross outlier in a baseline: the screen applied when the baseline is complete
//! (driveby_process::baseline::OUTLIER_CUT_SIGMAS) excludes and counts it, the baseline fills up
//! again from the next crossing, and the threshold and the alarms on clean and damped test sets
//! are the clean baseline's; without the screen both would move. And the shipped alarm's
//! false-alarm rate against its target on independent trials of a short baseline.
//!
//! The crossings are drawn from a model of the shipped indicator (a smooth, non-linear speed
//! effect, scatter 0.25 below 19.5 m/s and 0.08 above, an expected fall that grows with speed),
//! with the test's own generator: the screen is about the baseline's statistics, not the
//! simulator.

mod support;

use driveby_process::baseline::{Baselines, change_alarm};
use driveby_process::report::CrossingReport;
use driveby_wire::config::{BaselineConfig, VehicleConfig};
use support::clean_report::clean_report;

/// xorshift64* and Box-Muller normals.
struct Draws(u64);

impl Draws {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// (indicator, speed, expected fall) of one crossing; `rise` is the damping rise in units of
/// the reference 2 % -> 3 % (the indicator falls by `rise` expected falls).
fn crossing(r: &mut Draws, rise: f64) -> (f64, f64, f64) {
    let v = 18.0 + 4.0 * r.uniform();
    let sd = if v < 19.5 { 0.25 } else { 0.08 };
    let fall = 0.1 + 0.3 * (v - 18.0) / 4.0;
    (
        -24.0 + 0.4 * (1.3 * v).sin() + sd * r.normal() - rise * fall,
        v,
        fall,
    )
}

fn report(i: usize, (value, speed_mps, fall): (f64, f64, f64)) -> CrossingReport {
    clean_report(i, value, speed_mps, fall)
}

/// A baseline learned from `crossings` in order: its (values, speeds, falls) and exclusions.
fn learn(crossings: &[(f64, f64, f64)]) -> ([Vec<f64>; 3], u32) {
    let cfg = BaselineConfig::default();
    let mut b = Baselines::new(cfg, Some(VehicleConfig::truck_trailer()));
    for (i, &c) in crossings.iter().enumerate() {
        assert_eq!(b.update(&report(i, c)), None, "still learning");
    }
    let s = b.snapshot("demo-15m").expect("a baseline");
    assert_eq!(s.values.len(), cfg.crossings);
    ([s.values, s.speeds_mps, s.expected_falls], s.excluded)
}

/// The alarm threshold and the statistic of each test set (of 20) against `base`.
fn judge(base: &[Vec<f64>; 3], sets: &[Vec<(f64, f64, f64)>]) -> (Vec<f64>, Vec<f64>) {
    let [v, s, f] = base;
    sets.iter()
        .map(|set| {
            let col = |k: usize| -> Vec<f64> { set.iter().map(|c| [c.0, c.1, c.2][k]).collect() };
            let (stat, threshold) =
                change_alarm("demo-15m", [v, s, f], [&col(0), &col(1), &col(2)], 0.05)
                    .expect("statistic and threshold");
            (threshold, stat)
        })
        .unzip()
}

#[test]
fn one_gross_outlier_is_screened_out_and_leaves_threshold_and_alarms_unchanged() {
    let mut r = Draws(0x0b5e_55ed_0000_0016);
    let clean: Vec<(f64, f64, f64)> = (0..50).map(|_| crossing(&mut r, 0.0)).collect();
    // The outlier: at 20.5 m/s, 2.0 below the model (25 sigmas of the scatter there; as if the
    // payload were a third lighter).
    let (v0, _, f0) = crossing(&mut r, 0.0);
    let outlier = (v0 - 2.0, 20.5, f0);
    // Test sets of 20: ten unchanged, ten after a 2 % -> 2.6 % rise (0.6 of the reference).
    let sets: Vec<Vec<(f64, f64, f64)>> = (0..20)
        .map(|k| {
            let rise = if k < 10 { 0.0 } else { 0.6 };
            (0..20).map(|_| crossing(&mut r, rise)).collect()
        })
        .collect();

    let (reference, none) = learn(&clean);
    assert_eq!(none, 0, "a clean baseline loses nothing");
    // The outlier arrives as the 26th crossing; the 51st takes its place.
    let mut with_outlier = clean[..25].to_vec();
    with_outlier.push(outlier);
    with_outlier.extend_from_slice(&clean[25..]);
    let (screened, excluded) = learn(&with_outlier);
    assert_eq!(excluded, 1);
    // What the baseline would hold without the screen: the first 50 crossings it saw.
    let unscreened = [0, 1, 2].map(|k| {
        with_outlier[..50]
            .iter()
            .map(|c| [c.0, c.1, c.2][k])
            .collect::<Vec<f64>>()
    });

    let (t_ref, s_ref) = judge(&reference, &sets);
    let (t_scr, s_scr) = judge(&screened, &sets);
    let (t_raw, s_raw) = judge(&unscreened, &sets);
    let alarms =
        |t: &[f64], s: &[f64]| s.iter().zip(t).map(|(&x, &t)| x > t).collect::<Vec<bool>>();
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    eprintln!(
        "mean threshold: clean {:.4}, screened {:.4}, unscreened {:.4}",
        mean(&t_ref),
        mean(&t_scr),
        mean(&t_raw)
    );
    eprintln!("statistics, clean baseline: {s_ref:.3?}");
    eprintln!("statistics, unscreened:     {s_raw:.3?}");
    eprintln!("alarms, clean:      {:?}", alarms(&t_ref, &s_ref));
    eprintln!("alarms, unscreened: {:?}", alarms(&t_raw, &s_raw));
    // Screened: the clean baseline's crossings in the clean baseline's order, so the same
    // thresholds, statistics and alarms (tolerance 1e-12, i.e. floating-point equality).
    assert_eq!(screened, reference);
    for (a, b) in t_scr.iter().zip(&t_ref).chain(s_scr.iter().zip(&s_ref)) {
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} against {b}");
    }
    assert_eq!(alarms(&t_scr, &s_scr), alarms(&t_ref, &s_ref));
    // The clean baseline itself: no alarm on the unchanged sets, every damped set caught.
    let a_ref = alarms(&t_ref, &s_ref);
    assert!(a_ref[..10].iter().filter(|&&a| a).count() <= 1, "{a_ref:?}");
    assert!(a_ref[10..].iter().all(|&a| a), "{a_ref:?}");
    // Unscreened: the outlier lands in the split current set of two splits in seven, so the
    // thresholds rise, and most damped sets go unflagged.
    assert!(
        mean(&t_raw) > 1.5 * mean(&t_ref),
        "{t_raw:?} against {t_ref:?}"
    );
    let caught = alarms(&t_raw, &s_raw)[10..].iter().filter(|&&a| a).count();
    assert!(
        caught < 5,
        "{caught} of 10 damped sets caught without the screen"
    );
}

/// The shipped alarm (`change_alarm`) on independent trials of a short baseline (10 crossings,
/// sets of 3: the C(13, 3) = 286 splits of the pool are all enumerated, which keeps the test
/// within seconds): its false-alarm rate must not exceed the configured 5 % by more than three
/// binomial standard deviations for the trials run (0.010 at 2000), nor fall below it by more
/// than the enumeration's granularity allows, and a 2 % -> 3 % rise is caught far more often
/// than chance (measured 39 % with 10 baseline crossings and sets of 3). The old threshold,
/// from splits of the baseline alone, gave 6.8 % here (5.3 sigmas over).
#[test]
fn the_shipped_alarm_holds_its_false_alarm_rate_on_a_short_baseline() {
    const TRIALS: usize = 2000;
    let (n_base, m, far) = (10, 3, 0.05);
    let mut r = Draws(0x0b5e_55ed_0000_0018);
    let cols = |set: &[(f64, f64, f64)]| -> [Vec<f64>; 3] {
        [0, 1, 2].map(|k| set.iter().map(|c| [c.0, c.1, c.2][k]).collect())
    };
    let (mut false_alarms, mut detections) = (0, 0);
    for trial in 0..TRIALS {
        let base: Vec<(f64, f64, f64)> = (0..n_base).map(|_| crossing(&mut r, 0.0)).collect();
        let [v, s, f] = cols(&base);
        // Detection is only checked to be well above chance: every fourth trial is enough.
        let rises: &[f64] = if trial % 4 == 0 { &[0.0, 1.0] } else { &[0.0] };
        for &rise in rises {
            let count = if rise == 0.0 {
                &mut false_alarms
            } else {
                &mut detections
            };
            let cur: Vec<(f64, f64, f64)> = (0..m).map(|_| crossing(&mut r, rise)).collect();
            let [cv, cs, cf] = cols(&cur);
            let (stat, threshold) =
                change_alarm("demo-15m", [&v, &s, &f], [&cv, &cs, &cf], far).expect("alarm");
            *count += usize::from(stat > threshold);
        }
    }
    let seen = false_alarms as f64 / TRIALS as f64;
    let detected = detections as f64 / TRIALS.div_ceil(4) as f64;
    let sigma = (far * (1.0 - far) / TRIALS as f64).sqrt();
    eprintln!(
        "shipped alarm over {TRIALS} trials: false alarms {seen:.4} (target {far}, 3 sigma \
         {:.4}), 2 % -> 3 % caught {detected:.3}",
        3.0 * sigma
    );
    // threshold_at_far lets at most floor(0.05 * 286) = 14 of 286 splits lie above the
    // threshold, so the exact rate is at most 14/286 = 4.9 %; ties and the statistic's
    // discreteness can only lower it.
    assert!(seen <= far + 3.0 * sigma, "false-alarm rate {seen}");
    assert!(
        seen >= 14.0 / 286.0 - 3.0 * sigma - 0.01,
        "false-alarm rate {seen}"
    );
    // Measured 0.39 (the exact test pays for its calibration: the old threshold alarmed more,
    // on the unchanged bridge too); 500 trials give it a standard deviation of 0.022.
    assert!(detected > 0.3, "detection {detected}");
}
