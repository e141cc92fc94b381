//! Peak, band and half-power behaviours the scipy and SDOF suites leave unpinned: the
//! parabolic vertex on an exact parabola, peaks on the spectrum's first and last bins, the
//! smallest spectrum the PSD makes, the window-width rule on a zero-padded grid, and a peak
//! handed in with the wrong spectrum. Each expected value is worked out by hand in its test.

use driveby_dsp::indicators::{
    Band, IndicatorOptions, band_power, find_peak, half_power_damping, indicators,
};
use driveby_dsp::psd::{PeriodogramOptions, PsdEngine, Spectrum, Window, periodogram};

fn spectrum(df_hz: f64, bins: usize, density: impl Fn(f64) -> f64) -> Spectrum {
    let freq_hz: Vec<f64> = (0..bins).map(|k| k as f64 * df_hz).collect();
    let density = freq_hz.iter().map(|&f| density(f)).collect();
    Spectrum {
        freq_hz,
        density,
        resolution_hz: df_hz,
    }
}

/// Power response of a single-degree-of-freedom oscillator.
fn sdof(fn_hz: f64, xi: f64) -> impl Fn(f64) -> f64 {
    move |f: f64| 1.0 / ((fn_hz * fn_hz - f * f).powi(2) + (2.0 * xi * fn_hz * f).powi(2))
}

#[test]
fn parabolic_refinement_recovers_the_vertex_of_a_parabola() {
    // Density 100 - (f - 4.3)^2 on a 0.5 Hz grid: the highest bin is 4.5 Hz (99.96), and three
    // points of a parabola determine it, so the vertex is exactly (4.3 Hz, 100).
    let spec = spectrum(0.5, 20, |f| 100.0 - (f - 4.3) * (f - 4.3));
    let peak = find_peak(&spec, Band::new(2.0, 7.0).expect("band")).expect("peak");
    assert_eq!(peak.index, 9);
    assert!((peak.bin_psd - 99.96).abs() < 1e-12, "{peak:?}");
    assert!((peak.freq_hz - 4.3).abs() < 1e-12, "{peak:?}");
    assert!((peak.psd - 100.0).abs() < 1e-12, "{peak:?}");
    // The same through the indicators' fields.
    let ind = indicators(
        &spec,
        None,
        Band::new(2.0, 7.0).expect("band"),
        &IndicatorOptions::default(),
    )
    .expect("indicators");
    assert!((ind.peak_psd_interpolated - 100.0).abs() < 1e-12);
    assert!((ind.peak_freq_hz - 4.3).abs() < 1e-12);
    assert_eq!(ind.peak_bin_freq_hz, 4.5);
}

#[test]
fn a_peak_on_the_first_or_last_bin_of_the_spectrum_is_returned_unrefined() {
    // Falling from DC: the band's maximum is bin 0, which has no lower neighbour.
    let falling = spectrum(0.25, 40, |f| 1.0 / (1.0 + f));
    let first = find_peak(&falling, Band::new(0.0, 2.0).expect("band")).expect("peak");
    assert_eq!(first.index, 0);
    assert_eq!((first.freq_hz, first.psd), (0.0, 1.0));
    assert!(first.at_band_edge && !first.cuts_slope, "{first:?}");
    // Rising to the last bin (9.75 Hz): no upper neighbour either.
    let rising = spectrum(0.25, 40, |f| 1.0 + f);
    let last = find_peak(&rising, Band::new(8.0, 10.0).expect("band")).expect("peak");
    assert_eq!(last.index, 39);
    assert_eq!((last.freq_hz, last.psd), (9.75, 10.75));
    assert!(last.at_band_edge && !last.cuts_slope, "{last:?}");
    assert_eq!(half_power_damping(&rising, &last, 3.0), None);
}

#[test]
fn the_smallest_spectrum_the_periodogram_makes_is_usable() {
    // Two samples [1, -1] at 10 Hz: bins at 0 and 5 Hz; the DFT is [0, 2], the Nyquist bin is
    // not doubled, so its density is 2^2 / (fs * sum w^2) = 4 / 20 = 0.2.
    let spec = periodogram(&[1.0, -1.0], 10.0, &PeriodogramOptions::default()).expect("psd");
    assert_eq!(spec.freq_hz, vec![0.0, 5.0]);
    assert!(spec.density[0].abs() < 1e-15 && (spec.density[1] - 0.2).abs() < 1e-15);
    assert!(!spec.is_empty() && spec.len() == 2);
    assert!(Spectrum::default().is_empty());
    let band = Band::new(0.0, 5.0).expect("band");
    let peak = find_peak(&spec, band).expect("a two-bin spectrum is valid");
    assert_eq!((peak.index, peak.bin_psd), (1, spec.density[1]));
    // Parseval: the band holds the whole mean square, 1.
    let power = band_power(&spec, band).expect("power");
    assert!((power - 1.0).abs() < 1e-14, "{power}");
}

#[test]
fn half_power_width_must_span_three_window_widths_even_on_a_padded_grid() {
    // A 2 % mode at 5.65 Hz has a half-power width of 2 xi f = 0.226 Hz. On a 0.01 Hz grid
    // (heavy zero padding) the bins alone would accept it; the window's own width decides.
    let mut spec = spectrum(0.01, 2000, sdof(5.65, 0.02));
    let band = Band::around(5.65, 1.0).expect("band");
    let peak = find_peak(&spec, band).expect("peak");
    // Window 0.1 Hz wide: three widths are 0.3 Hz, wider than the peak.
    spec.resolution_hz = 0.1;
    assert_eq!(half_power_damping(&spec, &peak, 3.0), None);
    // Window 0.05 Hz wide: three widths are 0.15 Hz, and the estimate is the damping.
    spec.resolution_hz = 0.05;
    let hp = half_power_damping(&spec, &peak, 3.0).expect("resolved");
    assert!((hp.damping_ratio - 0.02).abs() < 2e-4, "{hp:?}");
    assert!((hp.bandwidth_hz - (hp.hi_hz - hp.lo_hz)).abs() < 1e-15);
    assert!(hp.lo_hz < 5.65 && hp.hi_hz > 5.65, "{hp:?}");
    // An unknown resolution falls back to the bin spacing.
    for unknown in [f64::NAN, f64::INFINITY, 0.0] {
        spec.resolution_hz = unknown;
        assert!(half_power_damping(&spec, &peak, 3.0).is_some(), "{unknown}");
    }
    // A larger multiple asks for more: 3 x 0.05 passes, 5 x 0.05 = 0.25 Hz does not.
    spec.resolution_hz = 0.05;
    assert_eq!(half_power_damping(&spec, &peak, 5.0), None);
}

#[test]
fn a_peak_from_another_spectrum_yields_no_estimate() {
    let long = spectrum(0.01, 2000, sdof(5.65, 0.02));
    let peak = find_peak(&long, Band::around(5.65, 1.0).expect("band")).expect("peak");
    let short = Spectrum {
        freq_hz: long.freq_hz[..300].to_vec(),
        density: long.density[..300].to_vec(),
        resolution_hz: long.resolution_hz,
    };
    assert!(peak.index >= short.len());
    assert_eq!(half_power_damping(&short, &peak, 3.0), None);
}

#[test]
fn band_membership_includes_both_edges() {
    let band = Band::new(4.0, 8.0).expect("band");
    assert!(band.contains(4.0) && band.contains(6.0) && band.contains(8.0));
    assert!(!band.contains(3.999) && !band.contains(8.001) && !band.contains(f64::NAN));
}

#[test]
fn a_band_starting_on_a_bin_includes_that_bin() {
    // Bins every 0.25 Hz: [1, 2] Hz holds bins 4 to 8, both edge bins included.
    let spec = spectrum(0.25, 40, |f| 1.0 + f);
    let band = Band::new(1.0, 2.0).expect("band");
    assert_eq!(band.bins(&spec).expect("bins"), 4..9);
    // Power by the rectangle rule: (2 + 2.25 + 2.5 + 2.75 + 3) * 0.25.
    let power = band_power(&spec, band).expect("power");
    assert!((power - 12.5 * 0.25).abs() < 1e-12, "{power}");
}

#[test]
fn a_flat_top_is_its_own_vertex() {
    // A band that starts inside a plateau: the highest bin and both neighbours are equal, no
    // parabola has a vertex there, and the bin itself is the answer (never NaN).
    let density = vec![1.0, 2.0, 2.0, 2.0, 1.0, 0.5];
    let spec = Spectrum {
        freq_hz: (0..density.len()).map(|k| k as f64).collect(),
        density,
        resolution_hz: 1.0,
    };
    let peak = find_peak(&spec, Band::new(2.0, 5.0).expect("band")).expect("peak");
    assert_eq!(peak.index, 2);
    assert_eq!((peak.freq_hz, peak.psd), (2.0, 2.0));
}

#[test]
fn half_power_points_interpolate_between_the_bracketing_bins() {
    // A Lorentzian 1 / (1 + ((f - 5) / 0.8)^2) on a 0.25 Hz grid: half power at 4.2 and 5.8 Hz.
    // Each point is the straight line through the two bins around it crossing 0.5.
    let lorentz = |f: f64| 1.0 / (1.0 + ((f - 5.0) / 0.8).powi(2));
    let spec = spectrum(0.25, 80, lorentz);
    let peak = find_peak(&spec, Band::new(3.0, 7.0).expect("band")).expect("peak");
    assert_eq!(peak.bin_freq_hz, 5.0);
    let hp = half_power_damping(&spec, &peak, 3.0).expect("wide enough");
    let line =
        |f0: f64, f1: f64| f0 + (0.5 - lorentz(f0)) / (lorentz(f1) - lorentz(f0)) * (f1 - f0);
    let (lo, hi) = (line(4.0, 4.25), line(5.75, 6.0));
    assert!((hp.lo_hz - lo).abs() < 1e-12, "{hp:?} vs {lo}");
    assert!((hp.hi_hz - hi).abs() < 1e-12, "{hp:?} vs {hi}");
    assert!(
        (hp.lo_hz - 4.2).abs() < 0.02 && (hp.hi_hz - 5.8).abs() < 0.02,
        "{hp:?}"
    );
    assert!((hp.damping_ratio - (hi - lo) / (2.0 * peak.freq_hz)).abs() < 1e-12);
}

#[test]
fn bin_spacing_of_a_grid_that_does_not_start_at_zero() {
    let spec = Spectrum {
        freq_hz: vec![2.0, 2.5, 3.0],
        density: vec![1.0, 3.0, 1.0],
        resolution_hz: 0.5,
    };
    assert_eq!(spec.df_hz(), 0.5);
    // The band [2, 3] Hz holds 5 (units)^2/Hz over 0.5 Hz bins.
    let power = band_power(&spec, Band::new(2.0, 3.0).expect("band")).expect("power");
    assert_eq!(power, 2.5);
    assert!(Spectrum::default().df_hz().is_nan());
}

#[test]
fn an_engine_reused_with_another_window_uses_that_window() {
    // One engine, one record length, the window changing between calls: each spectrum must be
    // the one a fresh computation gives.
    let x: Vec<f64> = (0..500)
        .map(|k| (k as f64 * 0.3).sin() + 0.01 * k as f64)
        .collect();
    let mut engine = PsdEngine::new();
    for window in [
        Window::Hann,
        Window::Rectangular,
        Window::Blackman,
        Window::Hann,
    ] {
        let opts = PeriodogramOptions {
            window,
            ..PeriodogramOptions::paper()
        };
        let reused = engine.periodogram(&x, 100.0, &opts).expect("psd");
        let fresh = periodogram(&x, 100.0, &opts).expect("psd");
        assert_eq!(reused, fresh, "{window:?}");
    }
}
