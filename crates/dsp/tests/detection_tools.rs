//! Analytic checks of the detection-study tools: ROC machinery against two normal
//! distributions, Wilson intervals against published values, the ensemble peak, the mode fit,
//! the speed line, speed matching and the spacing gain.

use std::f64::consts::PI;

use driveby_dsp::ensemble::{fine_peak, mean_spectrum, padded_nfft};
use driveby_dsp::indicators::Band;
use driveby_dsp::modal_fit::{FitOptions, fit_mode, mode_shape};
use driveby_dsp::normalise::{fit_line, spacing_gain, speed_compensated_change};
use driveby_dsp::psd::{NfftPolicy, PeriodogramOptions, Spectrum, Window, periodogram};
use driveby_dsp::roc::{
    auc, normal_quantile, operating_point, roc_curve, threshold_at_far, wilson_interval,
};
use driveby_dsp::stats::special::normal_sf;
use realfft::num_complex::Complex64;

/// Normal samples placed exactly at the quantiles (i + 0.5) / n: deterministic, and their
/// empirical distribution converges to N(mean, 1) with error O(1/n).
fn quantile_samples(n: usize, mean: f64) -> Vec<f64> {
    (0..n)
        .map(|i| mean + normal_quantile((i as f64 + 0.5) / n as f64))
        .collect()
}

fn phi(x: f64) -> f64 {
    1.0 - normal_sf(x)
}

#[test]
fn normal_quantile_inverts_the_independent_normal_tail() {
    for p in [1e-6, 0.001, 0.025, 0.05, 0.3, 0.5, 0.9, 0.975, 0.999_999] {
        let x = normal_quantile(p);
        assert!(
            (phi(x) - p).abs() < 1e-12 * p.max(1e-3) * 1e3,
            "p {p}: x {x}"
        );
    }
    assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-9);
    assert!(normal_quantile(0.0).is_nan() && normal_quantile(1.0).is_nan());
}

#[test]
fn auc_and_detection_rate_of_two_normals_match_the_closed_forms() {
    let n = 4000;
    for d in [0.0, 1.0, 2.0] {
        let null = quantile_samples(n, 0.0);
        let alt = quantile_samples(n, d);
        let area = auc(&null, &alt).expect("auc");
        let expected = phi(d / 2f64.sqrt());
        assert!(
            (area - expected).abs() < 2e-3,
            "d {d}: auc {area} vs {expected}"
        );
        let op = operating_point(&null, &alt, 0.05, 0.95).expect("op");
        assert!((op.false_alarm.rate - 0.05).abs() < 1e-3);
        let pd = phi(d - normal_quantile(0.95));
        assert!(
            (op.detection.rate - pd).abs() < 3e-3,
            "d {d}: rate {} vs {pd}",
            op.detection.rate
        );
        assert!(op.detection.lo <= op.detection.rate && op.detection.rate <= op.detection.hi);
    }
}

#[test]
fn roc_curve_runs_from_one_to_zero_and_its_area_is_the_auc() {
    let null = quantile_samples(500, 0.0);
    let alt = quantile_samples(500, 1.3);
    let curve = roc_curve(&null, &alt).expect("curve");
    assert_eq!(curve.first(), Some(&(1.0, 1.0)));
    assert_eq!(curve.last(), Some(&(0.0, 0.0)));
    let trapezoid: f64 = curve
        .windows(2)
        .map(|w| (w[0].0 - w[1].0) * 0.5 * (w[0].1 + w[1].1))
        .sum();
    let area = auc(&null, &alt).expect("auc");
    assert!((trapezoid - area).abs() < 1e-9, "{trapezoid} vs {area}");
}

#[test]
fn threshold_holds_the_false_alarm_rate_and_nan_never_alarms() {
    let null: Vec<f64> = (0..100).map(f64::from).collect();
    let t = threshold_at_far(&null, 0.05).expect("threshold");
    assert_eq!(t, 94.0);
    let alt = [f64::NAN, 200.0];
    let op = operating_point(&null, &alt, 0.05, 0.95).expect("op");
    assert_eq!(op.detection.hits, 1);
    assert_eq!(auc(&[0.0], &[f64::NAN]).expect("auc"), 0.0);
    assert!(threshold_at_far(&[], 0.05).is_err());
    assert!(threshold_at_far(&null, 1.5).is_err());
}

#[test]
fn wilson_interval_matches_published_values() {
    // Newcombe (1998), Stat. Med. 17, table I: 81/263 -> 0.2553 .. 0.3662; 0/10 -> 0 .. 0.2775.
    let (lo, hi) = wilson_interval(81, 263, 0.95).expect("ci");
    assert!(
        (lo - 0.2553).abs() < 1e-4 && (hi - 0.3662).abs() < 1e-4,
        "{lo} {hi}"
    );
    let (lo, hi) = wilson_interval(0, 10, 0.95).expect("ci");
    assert!(lo.abs() < 1e-12 && (hi - 0.2775).abs() < 1e-4, "{lo} {hi}");
    assert!(wilson_interval(3, 2, 0.95).is_err());
}

fn tone(n: usize, fs: f64, f: f64, amp: f64, phase: f64) -> Vec<f64> {
    (0..n)
        .map(|k| amp * (2.0 * PI * f * k as f64 / fs + phase).sin())
        .collect()
}

#[test]
fn ensemble_peak_locates_a_tone_far_inside_one_bin() {
    // 0.75 s records: bins of 1.33 Hz without padding; a tone at 5.53 Hz.
    let (fs, n, f0) = (1000.0, 750, 5.53);
    let nfft = padded_nfft(n, fs, 0.05).expect("nfft");
    assert!(nfft >= 20_000 && nfft.is_power_of_two());
    let opts = PeriodogramOptions {
        window: Window::Hann,
        nfft: NfftPolicy::Fixed(nfft),
        ..PeriodogramOptions::default()
    };
    let spectra: Vec<Spectrum> = (0..8)
        .map(|i| periodogram(&tone(n, fs, f0, 1.0, 0.7 * i as f64), fs, &opts).expect("psd"))
        .collect();
    let mean = mean_spectrum(&spectra).expect("mean");
    let band = Band::new(4.0, 7.5).expect("band");
    let peak = fine_peak(&mean, band).expect("peak");
    // A Hann main lobe over phases averaging out: the peak sits on the tone.
    assert!((peak.freq_hz - f0).abs() < 0.02, "peak {}", peak.freq_hz);
    let mismatched = [spectra[0].clone(), Spectrum::default()];
    assert!(mean_spectrum(&mismatched).is_err());
}

#[test]
fn mode_fit_recovers_frequency_and_damping_of_an_exact_mode_shape() {
    let (fn_hz, xi, a, b) = (5.6, 0.03, 2.0, 20.0);
    let freq_hz: Vec<f64> = (0..400).map(|k| k as f64 * 0.025).collect();
    let density = freq_hz
        .iter()
        .map(|f| a * mode_shape(f / fn_hz, xi) + b)
        .collect();
    let spec = Spectrum {
        freq_hz,
        density,
        resolution_hz: 0.025,
    };
    let fit = fit_mode(
        &spec,
        Band::new(4.5, 6.8).expect("band"),
        &FitOptions::default(),
    )
    .expect("fit");
    assert!((fit.natural_freq_hz - fn_hz).abs() < 0.01, "{fit:?}");
    assert!((fit.damping_ratio - xi).abs() < 0.002, "{fit:?}");
    assert!((fit.background - b).abs() < 2.0, "{fit:?}");
}

#[test]
fn speed_line_removes_a_linear_speed_effect_and_spacing_gain_is_the_difference_filter() {
    let speeds = [18.0, 19.0, 20.0, 21.0, 22.0, 18.5, 21.5];
    let noise = [0.01, -0.02, 0.015, 0.0, -0.01, 0.005, 0.0];
    let y: Vec<f64> = speeds
        .iter()
        .zip(noise)
        .map(|(v, e)| 1.0 + 0.3 * v + e)
        .collect();
    let line = fit_line(&speeds, &y).expect("line");
    assert!(
        (line.slope - 0.3).abs() < 0.02 && line.residual_std < 0.03,
        "{line:?}"
    );
    // Current crossings: same line shifted down by 0.5, at other speeds.
    let cur_v = [18.2, 21.7, 20.1];
    let cur_y: Vec<f64> = cur_v.iter().map(|v| 0.5 + 0.3 * v).collect();
    let c = speed_compensated_change(&y, &speeds, &cur_y, &cur_v, 3).expect("change");
    assert!((c.shift + 0.5).abs() < 0.03 && c.t < -10.0, "{c:?}");
    // |1 - exp(-i w d / v)|^2 evaluated directly.
    let (f, d, v) = (5.65, 2.0, 20.0);
    let z = Complex64::new(1.0, 0.0) - Complex64::from_polar(1.0, -2.0 * PI * f * d / v);
    let g = spacing_gain(f, d, v).expect("gain");
    assert!((g - z.norm_sqr()).abs() < 1e-12);
}

#[test]
fn speed_matched_baseline_interpolates_between_neighbouring_speeds() {
    use driveby_dsp::normalise::{speed_matched_baseline, speed_matched_change};
    // A non-linear response y = sin(v): exact at the knots, linear between, flat beyond.
    let speeds = [21.0, 18.0, 19.5, 19.5, 20.0];
    let y: Vec<f64> = speeds.iter().map(|v: &f64| v.sin()).collect();
    let f = speed_matched_baseline(&y, &speeds).expect("baseline");
    assert!((f(18.0) - 18f64.sin()).abs() < 1e-12);
    assert!((f(17.0) - 18f64.sin()).abs() < 1e-12 && (f(23.0) - 21f64.sin()).abs() < 1e-12);
    let mid = 0.5 * (20f64.sin() + 21f64.sin());
    assert!((f(20.5) - mid).abs() < 1e-12);
    let cur_v = [18.0, 20.5];
    let cur_y = [18f64.sin() - 0.2, mid - 0.4];
    let c = speed_matched_change(&y, &speeds, &cur_y, &cur_v).expect("change");
    assert!((c + 0.3).abs() < 1e-12, "{c}");
    assert!(speed_matched_change(&[], &[], &cur_y, &cur_v).is_err());
}
