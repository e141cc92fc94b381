//! The per-bridge alarm threshold: `normalise::split_null` with the speed-matched change against a hand-computed
//! enumeration, and the false-alarm rate it gives checked by brute force, with fresh independent
//! baseline and current sets drawn from a known model in every trial (the truth the threshold
//! only estimates from one baseline). The scatter-weighted statistic
//! (`normalise::speed_weighted_change`): its leave-one-out residuals by hand, and on a model
//! whose scatter changes with speed, a smaller spread than the unweighted one with the split
//! threshold still holding its false-alarm rate. The matched-filter form
//! (`normalise::sensitivity_weighted_change`, of which the scatter-weighted mean is the case of
//! equal sensitivities): it recovers the amplitude of a change whose size varies with speed,
//! and `split_null_by` gives the same splits as `split_null`.

use driveby_dsp::normalise::{
    gross_outliers, leave_one_out_residuals, sensitivity_weighted_change, speed_matched_change,
    speed_weighted_change, split_null, split_null_by,
};
use driveby_dsp::roc::{count_above, threshold_at_far};

/// A small generator for the test's own draws (xorshift64*), and normals by Box-Muller.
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

#[test]
fn small_baselines_enumerate_every_split() {
    // One speed: the change of pseudo-current {i} is v_i minus the mean of the others.
    let v = [0.0, 1.0, 2.0, 3.0];
    let s = [20.0; 4];
    let null = split_null(&v, &s, 1, 100, 7, speed_matched_change).expect("null");
    let want = [-2.0, 1.0 - 5.0 / 3.0, 2.0 - 4.0 / 3.0, 2.0];
    assert_eq!(null.len(), 4);
    for (a, b) in null.iter().zip(want) {
        assert!((a - b).abs() < 1e-12, "{null:?}");
    }
    // Pairs out of five: all ten, whatever the seed.
    let v5 = [0.1, -0.3, 0.2, 0.5, -0.1];
    let a = split_null(&v5, &[20.0; 5], 2, 100, 1, speed_matched_change).expect("null");
    let b = split_null(&v5, &[20.0; 5], 2, 100, 2, speed_matched_change).expect("null");
    assert_eq!(a.len(), 10);
    assert_eq!(a, b);
    // Random splits are reproducible from the seed, and differ between seeds.
    let big: Vec<f64> = (0..30).map(|k| (k as f64 * 0.7).sin()).collect();
    let speeds: Vec<f64> = (0..30).map(|k| 18.0 + 4.0 * k as f64 / 29.0).collect();
    let r1 = split_null(&big, &speeds, 5, 200, 9, speed_matched_change).expect("null");
    let r2 = split_null(&big, &speeds, 5, 200, 9, speed_matched_change).expect("null");
    let r3 = split_null(&big, &speeds, 5, 200, 10, speed_matched_change).expect("null");
    assert_eq!(r1.len(), 200);
    assert_eq!(r1, r2);
    assert_ne!(r1, r3);
    // A current set as large as the baseline leaves no pseudo-baseline.
    assert!(split_null(&v, &s, 4, 100, 7, speed_matched_change).is_err());
    assert!(split_null(&v, &s[..3], 1, 100, 7, speed_matched_change).is_err());
}

/// `count` events in `trials` independent trials match the probability `target` within three
/// binomial standard deviations, `3 sqrt(target (1 - target) / trials)`: for a 5 % target over
/// 600 trials 0.027, so an alarm that fires 2.3 % or 7.7 % of the time instead fails (half of
/// its runs at those rates, nearly all of them at 1 % or 10 %). A right rate fails one run in
/// 370 (seeds are fixed, so a given run passes or fails every time). Measured over 5000 trials
/// (two seeds, 300-400 splits each): 5.2 % for the speed-matched change and 5.8 % for the
/// scatter-weighted one, which the split null thus slightly underestimates on this model.
fn assert_rate(what: &str, count: usize, trials: usize, target: f64) {
    let seen = count as f64 / trials as f64;
    let sigma = (target * (1.0 - target) / trials as f64).sqrt();
    assert!(
        (seen - target).abs() <= 3.0 * sigma,
        "{what} {seen:.4} over {trials} trials against {target} (3 sigma = {:.4})",
        3.0 * sigma
    );
}

/// The model of one crossing's indicator: a smooth, strongly non-linear speed effect (as over one
/// road) plus independent scatter.
fn indicator(speed: f64, r: &mut Draws) -> f64 {
    1.5 * (1.3 * speed).sin() + 0.3 * r.normal()
}

#[test]
fn split_threshold_holds_the_false_alarm_rate_on_independent_trials() {
    const TRIALS: usize = 600;
    let (n_base, n_cur, far) = (40, 10, 0.05);
    let mut r = Draws(0x5eed_1234_abcd_0001);
    let draw_set = |n: usize, shift: f64, r: &mut Draws| -> (Vec<f64>, Vec<f64>) {
        let speeds: Vec<f64> = (0..n).map(|_| 18.0 + 4.0 * r.uniform()).collect();
        let values = speeds.iter().map(|&v| indicator(v, r) + shift).collect();
        (values, speeds)
    };
    let (mut false_alarms, mut detections) = (0, 0);
    for trial in 0..TRIALS {
        let (bv, bs) = draw_set(n_base, 0.0, &mut r);
        let null: Vec<f64> = split_null(&bv, &bs, n_cur, 200, trial as u64, speed_matched_change)
            .expect("null")
            .iter()
            .map(|c| -c)
            .collect();
        let threshold = threshold_at_far(&null, far).expect("threshold");
        for (shift, count) in [(0.0, &mut false_alarms), (-0.35, &mut detections)] {
            let (cv, cs) = draw_set(n_cur, shift, &mut r);
            let stat = -speed_matched_change(&bv, &bs, &cv, &cs).expect("change");
            *count += count_above(&[stat], threshold);
        }
    }
    let far_seen = false_alarms as f64 / TRIALS as f64;
    let pd_seen = detections as f64 / TRIALS as f64;
    eprintln!(
        "split threshold over {TRIALS} independent trials: false alarms {far_seen:.3} \
         (target {far}), detection of a 0.35 drop {pd_seen:.3}"
    );
    assert_rate("false-alarm rate", false_alarms, TRIALS, far);
    // A drop of 0.35 (about 1.2 scatter std) in 10 crossings is found most of the time.
    assert!(pd_seen > 0.6, "detection {pd_seen}");
}

#[test]
fn leave_one_out_residuals_match_a_hand_computation() {
    // Neighbours joined by a line; at the ends the nearest other speed.
    let r = leave_one_out_residuals(&[1.0, 2.0, 4.0, 3.0], &[18.0, 19.0, 20.0, 21.0]).expect("r");
    for (a, b) in r.iter().zip([1.0 - 2.0, 2.0 - 2.5, 4.0 - 2.5, 3.0 - 4.0]) {
        assert!((a - b).abs() < 1e-12, "{r:?}");
    }
    // Crossings at one speed are left out together.
    let r = leave_one_out_residuals(&[1.0, 3.0, 5.0], &[18.0, 18.0, 20.0]).expect("r");
    for (a, b) in r.iter().zip([-4.0, -2.0, 3.0]) {
        assert!((a - b).abs() < 1e-12, "{r:?}");
    }
    assert!(leave_one_out_residuals(&[1.0], &[18.0]).is_err());
    // With every crossing at one speed the weights are equal: plain speed matching.
    let (bv, cv) = ([0.1, -0.2, 0.3, 0.0, 0.05, -0.1], [0.4, -0.3]);
    let w = speed_weighted_change(&bv, &[20.0; 6], &cv, &[20.0; 2]).expect("w");
    let m = speed_matched_change(&bv, &[20.0; 6], &cv, &[20.0; 2]).expect("m");
    assert!((w - m).abs() < 1e-12, "{w} vs {m}");
}

#[test]
fn scatter_weights_narrow_the_statistic_where_scatter_depends_on_speed() {
    const TRIALS: usize = 600;
    let (n_base, n_cur, far) = (50, 10, 0.05);
    let mut r = Draws(0x7e57_0000_5ca7_7e12);
    // Scatter 0.4 below 19.5 m/s (a cancellation speed), 0.1 above.
    let draw_set = |n: usize, shift: f64, r: &mut Draws| -> (Vec<f64>, Vec<f64>) {
        let speeds: Vec<f64> = (0..n).map(|_| 18.0 + 4.0 * r.uniform()).collect();
        let values = speeds
            .iter()
            .map(|&v| {
                let sd = if v < 19.5 { 0.4 } else { 0.1 };
                (1.3 * v).sin() + sd * r.normal() + shift
            })
            .collect();
        (values, speeds)
    };
    let (mut plain, mut weighted) = (Vec::new(), Vec::new());
    let (mut false_alarms, mut detections) = (0, 0);
    for trial in 0..TRIALS {
        let (bv, bs) = draw_set(n_base, 0.0, &mut r);
        let (cv, cs) = draw_set(n_cur, 0.0, &mut r);
        plain.push(speed_matched_change(&bv, &bs, &cv, &cs).expect("plain"));
        let w = speed_weighted_change(&bv, &bs, &cv, &cs).expect("weighted");
        weighted.push(w);
        let null: Vec<f64> = split_null(&bv, &bs, n_cur, 200, trial as u64, speed_weighted_change)
            .expect("null")
            .iter()
            .map(|c| -c)
            .collect();
        let threshold = threshold_at_far(&null, far).expect("threshold");
        false_alarms += count_above(&[-w], threshold);
        let (dv, ds) = draw_set(n_cur, -0.15, &mut r);
        let d = speed_weighted_change(&bv, &bs, &dv, &ds).expect("weighted");
        detections += count_above(&[-d], threshold);
    }
    let sd = |x: &[f64]| {
        let m = x.iter().sum::<f64>() / x.len() as f64;
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
    };
    let (sp, sw) = (sd(&plain), sd(&weighted));
    let far_seen = false_alarms as f64 / TRIALS as f64;
    let pd_seen = detections as f64 / TRIALS as f64;
    eprintln!(
        "no-change spread over {TRIALS} trials: plain {sp:.3}, weighted {sw:.3}; weighted with \
         the split threshold: false alarms {far_seen:.3}, detection of a 0.15 drop {pd_seen:.3}"
    );
    // Inverse-variance weights over a 16-fold variance contrast: well under the plain spread.
    assert!(sw < 0.75 * sp, "weighted {sw} against plain {sp}");
    assert_rate("false-alarm rate", false_alarms, TRIALS, far);
    assert!(pd_seen > 0.6, "detection {pd_seen}");
}

#[test]
fn sensitivity_weights_recover_a_change_that_depends_on_speed() {
    let mut r = Draws(0x5e45_0000_0000_0001);
    let shape = |v: f64| (1.3 * v).sin();
    // How much the change moves each crossing: nothing at 18 m/s, fully at 22 m/s.
    let sens = |v: f64| (v - 18.0) / 4.0;
    let bs: Vec<f64> = (0..200).map(|_| 18.0 + 4.0 * r.uniform()).collect();
    let bv: Vec<f64> = bs.iter().map(|&v| shape(v) + 0.05 * r.normal()).collect();
    let cs: Vec<f64> = (0..400).map(|_| 18.0 + 4.0 * r.uniform()).collect();
    let cv: Vec<f64> = cs
        .iter()
        .map(|&v| shape(v) - 0.3 * sens(v) + 0.05 * r.normal())
        .collect();
    let cw: Vec<f64> = cs.iter().map(|&v| sens(v)).collect();
    let a = sensitivity_weighted_change(&bv, &bs, &cv, &cs, &cw).expect("amplitude");
    eprintln!("fitted amplitude {a:.4} (true -0.3)");
    assert!((a + 0.3).abs() < 0.02, "amplitude {a}");
    // The amplitude is in units of the sensitivity: doubling it halves the amplitude.
    let doubled: Vec<f64> = cw.iter().map(|w| 2.0 * w).collect();
    let half = sensitivity_weighted_change(&bv, &bs, &cv, &cs, &doubled).expect("doubled");
    assert!((half - a / 2.0).abs() < 1e-12, "{half} against {a} / 2");
    // No crossing responds: refused, not a division by zero.
    let zeros = vec![0.0; cs.len()];
    assert!(sensitivity_weighted_change(&bv, &bs, &cv, &cs, &zeros).is_err());
    assert!(sensitivity_weighted_change(&bv, &bs, &cv, &cs, &zeros[..3]).is_err());
}

#[test]
fn split_null_by_gives_the_splits_of_split_null() {
    let mut r = Draws(0x5e45_0000_0000_0002);
    let speeds: Vec<f64> = (0..30).map(|_| 18.0 + 4.0 * r.uniform()).collect();
    let values: Vec<f64> = speeds.iter().map(|&v| v.sin() + r.normal()).collect();
    for (m, draws) in [(2, 1000), (5, 300)] {
        let a = split_null(&values, &speeds, m, draws, 11, speed_weighted_change).expect("a");
        // The mask by hand, not through `partition`.
        let b = split_null_by(values.len(), m, draws, 11, |in_current| {
            let pick = |x: &[f64], keep: bool| -> Vec<f64> {
                (0..x.len())
                    .filter(|&i| in_current[i] == keep)
                    .map(|i| x[i])
                    .collect()
            };
            let current = in_current.iter().filter(|c| **c).count();
            assert_eq!(current, m, "a split of {m}");
            speed_weighted_change(
                &pick(&values, false),
                &pick(&speeds, false),
                &pick(&values, true),
                &pick(&speeds, true),
            )
        })
        .expect("b");
        assert_eq!(a, b, "m = {m}");
    }
}

/// A baseline of `n` crossings from the model whose scatter is 0.4 below 19.5 m/s (a
/// cancellation speed) and 0.1 above.
fn wide_narrow_baseline(n: usize, r: &mut Draws) -> (Vec<f64>, Vec<f64>) {
    let speeds: Vec<f64> = (0..n).map(|_| 18.0 + 4.0 * r.uniform()).collect();
    let values = speeds
        .iter()
        .map(|&v| {
            let sd = if v < 19.5 { 0.4 } else { 0.1 };
            (1.3 * v).sin() + sd * r.normal()
        })
        .collect();
    (values, speeds)
}

#[test]
fn the_outlier_screen_finds_a_gross_outlier_and_spares_clean_baselines() {
    const TRIALS: usize = 1000;
    // The processor's cut (driveby_process::baseline::OUTLIER_CUT_SIGMAS) and budget.
    let (cut, max_excluded) = (8.0, 5);
    let mut r = Draws(0x0071_1e55_0000_0001);
    // Clean baselines: the wide scatter below 19.5 m/s is judged on its own local scale. The
    // leave-one-out residuals over a scale from a few neighbours are heavier-tailed than a
    // normal (measured over these trials: a cut of 6 excluded 49 good crossings), which is why
    // the cut is 8: 10 good crossings in 1000 baselines here, where the scatter jumps four-fold
    // at one speed, and 1 with one scatter throughout (0.1 everywhere).
    let mut excluded = 0;
    for _ in 0..TRIALS {
        let (v, s) = wide_narrow_baseline(50, &mut r);
        excluded += gross_outliers(&v, &s, cut, max_excluded)
            .expect("screen")
            .len();
    }
    eprintln!("outlier screen: {excluded} crossings excluded from {TRIALS} clean baselines of 50");
    assert!(excluded <= TRIALS / 50, "{excluded} excluded");
    // One crossing 3.0 low in the narrow stretch (30 of its sigmas, 7.5 of the wide ones): found,
    // and only it, wherever it sits.
    for at in [0, 17, 49] {
        let (mut v, mut s) = wide_narrow_baseline(50, &mut r);
        s[at] = 20.5;
        v[at] = (1.3f64 * 20.5).sin() - 3.0;
        assert_eq!(
            gross_outliers(&v, &s, cut, max_excluded).expect("screen"),
            vec![at]
        );
    }
    // Two of them: both, worst first, and no more than the budget.
    let (mut v, mut s) = wide_narrow_baseline(50, &mut r);
    (s[3], v[3]) = (21.0, (1.3f64 * 21.0).sin() - 2.0);
    (s[30], v[30]) = (20.2, (1.3f64 * 20.2).sin() + 4.0);
    assert_eq!(gross_outliers(&v, &s, cut, 5).expect("screen"), vec![30, 3]);
    assert_eq!(gross_outliers(&v, &s, cut, 1).expect("screen"), vec![30]);
    // Too few crossings for a local scale: nothing is excluded; mismatched input is an error.
    assert!(
        gross_outliers(&v[..9], &s[..9], cut, 5)
            .expect("screen")
            .is_empty()
    );
    assert!(gross_outliers(&v, &s[..9], cut, 5).is_err());
}
