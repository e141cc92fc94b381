//! Alignment by travelled distance against analytic answers: fractional
//! delays of band-limited signals, the constant-speed lag `d / v`, and
//! accelerating and braking crossings with a closed-form passage time.

#![allow(clippy::unwrap_used)]

use std::f64::consts::PI;

use driveby_dsp::align::{
    align_by_distance, align_constant_speed, distance_from_positions, distance_from_speed,
    distance_from_speed_samples, resample_to_grid,
};

const FS_HZ: f64 = 1000.0;
const SPACING_M: f64 = 2.0;

/// A road-like spatial profile: a few sines from 0.2 to 2 cycles/m.
fn road(x_m: f64) -> f64 {
    let parts = [
        (0.2, 1.0, 0.3),
        (0.55, 0.6, 1.1),
        (1.3, 0.3, 2.0),
        (2.0, 0.2, 0.7),
    ];
    parts
        .iter()
        .map(|&(n, a, phi)| a * (2.0 * PI * n * x_m + phi).sin())
        .sum()
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

#[test]
fn fractional_delay_of_band_limited_signals() {
    // d / v = 2 / 13.7 s = 145.985... samples: a non-integer delay.
    let speed_mps = 13.7;
    let lag_s = SPACING_M / speed_mps;
    let n = 2000;
    let mut worst: f64 = 0.0;
    for f_hz in [0.5, 1.0, 5.65, 10.0, 22.6, 35.0, 50.0] {
        let x = |t: f64| (2.0 * PI * f_hz * t + 0.7).sin();
        let front: Vec<f64> = (0..n).map(|k| x(k as f64 / FS_HZ)).collect();
        let rear: Vec<f64> = (0..n).map(|k| x(k as f64 / FS_HZ - lag_s)).collect();
        let al = align_constant_speed(&front, &rear, FS_HZ, SPACING_M, speed_mps).unwrap();
        assert!(al.diff.len() > n / 2);
        // The difference of identical, shifted signals is pure interpolation error.
        let err = al.diff.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        assert!(err < 1e-3, "{f_hz} Hz: relative error {err:e}");
        worst = worst.max(err);
    }
    // A multi-tone record with random-ish phases up to 50 Hz.
    let tone = |t: f64| -> f64 {
        (1..=50)
            .map(|j| (2.0 * PI * j as f64 * t + 0.37 * (j * j) as f64).sin() / j as f64)
            .sum()
    };
    let front: Vec<f64> = (0..n).map(|k| tone(k as f64 / FS_HZ)).collect();
    let rear: Vec<f64> = (0..n).map(|k| tone(k as f64 / FS_HZ - lag_s)).collect();
    let al = align_constant_speed(&front, &rear, FS_HZ, SPACING_M, speed_mps).unwrap();
    let valid = &rear[al.valid_range()];
    let rel = rms(&al.diff) / rms(valid);
    assert!(rel < 1e-3, "multi-tone relative rms error {rel:e}");
    println!("fractional delay: worst sine error {worst:.2e}, multi-tone rms {rel:.2e}");
}

#[test]
fn constant_speed_is_the_fixed_lag() {
    let speed_mps = 20.0;
    let n = 1500;
    let s_m = distance_from_speed(&vec![speed_mps; n], FS_HZ).unwrap();
    let front: Vec<f64> = s_m.iter().map(|&s| road(s)).collect();
    let rear: Vec<f64> = s_m.iter().map(|&s| road(s - SPACING_M)).collect();
    let by_distance = align_by_distance(&front, &rear, FS_HZ, SPACING_M, &s_m).unwrap();
    let by_lag = align_constant_speed(&front, &rear, FS_HZ, SPACING_M, speed_mps).unwrap();
    // 2 m at 20 m/s is the paper's 0.1 s = 100 samples; the interpolator's
    // support (15 samples before the point) delays the first valid sample.
    assert_eq!(by_lag.first_valid, 100 + 15);
    // Rounding in the integrated track may shift the edge by one sample.
    assert!(by_distance.first_valid.abs_diff(by_lag.first_valid) <= 1);
    let start = by_distance.first_valid.max(by_lag.first_valid);
    let end = by_distance.valid_range().end.min(by_lag.valid_range().end);
    assert!(end - start > 1300);
    for k in start..end {
        let a = by_distance.diff[k - by_distance.first_valid];
        let b = by_lag.diff[k - by_lag.first_valid];
        assert!((a - b).abs() < 1e-9, "sample {k}: {a} vs {b}");
    }
    for (i, tau) in by_distance.tau_s.iter().enumerate() {
        let t = (by_distance.first_valid + i) as f64 / FS_HZ;
        assert!((tau - (t - 0.1)).abs() < 1e-9, "tau {tau} at t {t}");
    }
    // An integer lag subtracts samples exactly: the road cancels to rounding.
    assert!(by_lag.diff.iter().all(|d| d.abs() < 1e-12));
}

/// Passage time of s(t) = v0 t + a t^2 / 2 over s(t) - d.
fn analytic_tau(v0: f64, a: f64, t: f64) -> f64 {
    let target = v0 * t + 0.5 * a * t * t - SPACING_M;
    (-v0 + (v0 * v0 + 2.0 * a * target).sqrt()) / a
}

#[test]
fn variable_speed_matches_analytic_passage_time() {
    // Braking 25 -> 9 m/s and accelerating 5 -> 17 m/s over 4 s.
    for (v0, a) in [(25.0, -4.0), (5.0, 3.0)] {
        let n = 4000;
        let t = |k: usize| k as f64 / FS_HZ;
        let speed: Vec<f64> = (0..n).map(|k| v0 + a * t(k)).collect();
        let s_m = distance_from_speed(&speed, FS_HZ).unwrap();
        let front: Vec<f64> = s_m.iter().map(|&s| road(s)).collect();
        let rear: Vec<f64> = s_m.iter().map(|&s| road(s - SPACING_M)).collect();
        let al = align_by_distance(&front, &rear, FS_HZ, SPACING_M, &s_m).unwrap();
        let mut worst_tau: f64 = 0.0;
        for (i, tau) in al.tau_s.iter().enumerate() {
            let k = al.first_valid + i;
            worst_tau = worst_tau.max((tau - analytic_tau(v0, a, t(k))).abs());
        }
        // Piecewise-linear inversion: |a| dt^2 / (8 v) <= 4e-6 / 8 / 5 s.
        assert!(
            worst_tau < 2e-7,
            "v0 {v0}, a {a}: tau error {worst_tau:e} s"
        );
        let rel = rms(&al.diff) / rms(&rear[al.valid_range()]);
        assert!(rel < 1e-3, "v0 {v0}, a {a}: road residue {rel:e}");
        println!("v0 {v0} a {a}: tau error {worst_tau:.2e} s, road residue {rel:.2e}");

        // The same crossing from a 10 Hz speed message and from 10 Hz positions.
        let t10: Vec<f64> = (0..=40).map(|k| 0.1 * k as f64).collect();
        let v10: Vec<f64> = t10.iter().map(|t| v0 + a * t).collect();
        let s10 = distance_from_speed_samples(&t10, &v10).unwrap();
        let s_grid = resample_to_grid(&t10, &s10, FS_HZ, n).unwrap();
        let east: Vec<f64> = s10.iter().map(|s| 0.6 * s).collect();
        let north: Vec<f64> = s10.iter().map(|s| -0.8 * s).collect();
        let s_pos = distance_from_positions(&east, &north).unwrap();
        for (track, what) in [
            (s_grid, "speed"),
            (
                resample_to_grid(&t10, &s_pos, FS_HZ, n).unwrap(),
                "positions",
            ),
        ] {
            let al = align_by_distance(&front, &rear, FS_HZ, SPACING_M, &track).unwrap();
            let worst = al
                .tau_s
                .iter()
                .enumerate()
                .map(|(i, tau)| (tau - analytic_tau(v0, a, t(al.first_valid + i))).abs())
                .fold(0.0f64, f64::max);
            // Linear interpolation between 0.1 s fixes: |a| dT^2 / (8 v) ~ 1e-3 s.
            assert!(worst < 2e-3, "{what} at 10 Hz: tau error {worst:e} s");
        }
    }
}

#[test]
fn standstill_keeps_tau_monotone() {
    // Creep, stop for 0.5 s, move on: the flat track must not break inversion.
    let n = 3000;
    let speed: Vec<f64> = (0..n)
        .map(|k| if (1000..1500).contains(&k) { 0.0 } else { 4.0 })
        .collect();
    let s_m = distance_from_speed(&speed, FS_HZ).unwrap();
    let x: Vec<f64> = s_m.iter().map(|&s| road(s)).collect();
    let al = align_by_distance(&x, &x, FS_HZ, SPACING_M, &s_m).unwrap();
    assert!(al.tau_s.windows(2).all(|w| w[1] >= w[0]));
    assert!(al.diff.iter().all(|d| d.is_finite()));
}
