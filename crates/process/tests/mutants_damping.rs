//! The damping indicator's rules pinned one by one (found by mutation testing of
//! `damping.rs`; each test names the rule it holds): which samples of the aligned difference
//! are the rear sensor's time on the deck, when the window is too short or does not cover it,
//! the slowest speed predicted, the prediction's mode at the band's centre when the bridge has
//! no expected f1, a crossing measuring exactly the predicted peak, no power at the peak, and
//! the paper's fallback indicator.

mod support;

use driveby_dsp::indicators::Band;
use driveby_dsp::psd::PsdEngine;
use driveby_process::damping::{
    AlignedDifference, IndicatorKind, OnDeckPeak, excitation_norm, on_deck, paper_peak,
};
use driveby_wire::config::VehicleConfig;
use support::demo_bridge;

/// 1000 samples whose values are their own indices, from 5 s.
const T0_NS: u64 = 5_000_000_000;

fn ramp() -> Vec<f64> {
    (0..1000).map(f64::from).collect()
}

fn aligned(diff: &[f64], fs_hz: f64) -> AlignedDifference<'_> {
    AlignedDifference {
        diff,
        t0_ns: T0_NS,
        fs_hz,
    }
}

/// Milliseconds after the window's start, ns.
fn ms(t_ms: u64) -> u64 {
    T0_NS + t_ms * 1_000_000
}

#[test]
fn the_on_deck_samples_are_those_between_the_rear_axles_entry_and_exit() {
    let diff = ramp();
    // At 1000 Hz the samples from 100 ms to 300 ms are 100..300 (the exit's sample excluded).
    let got = on_deck(aligned(&diff, 1000.0), (ms(100), ms(300))).expect("covered");
    assert_eq!(got, &diff[100..300]);
    // At 500 Hz the same times are samples 50..150.
    let got = on_deck(aligned(&diff, 500.0), (ms(100), ms(300))).expect("covered");
    assert_eq!(got, &diff[50..150]);
    // Times round to the nearest sample: 100.4 ms is sample 100, 100.6 ms sample 101.
    let got = on_deck(
        aligned(&diff, 1000.0),
        (ms(100) + 400_000, ms(300) + 600_000),
    )
    .expect("covered");
    assert_eq!(got, &diff[100..301]);
}

#[test]
fn the_window_must_cover_the_rear_axles_time_on_the_deck_to_within_a_sample() {
    let diff = ramp();
    // 1000 samples at 1000 Hz: the window is 5 s to 6 s; one sample is 1 ms.
    let sample_ns = 1_000_000;
    let end = T0_NS + 1_000_000_000;
    let at = |enter: u64, exit: u64| on_deck(aligned(&diff, 1000.0), (enter, exit));
    // Entry a sample before the window's first: taken from the first sample.
    assert_eq!(
        at(T0_NS - sample_ns, ms(500)).expect("covered"),
        &diff[..500]
    );
    // A nanosecond earlier still: the window starts too late.
    let err = at(T0_NS - sample_ns - 1, ms(500)).expect_err("clipped at the start");
    assert!(err.to_string().contains("does not cover"), "{err}");
    // Exit a sample past the window's end: taken to the last sample.
    assert_eq!(at(ms(500), end + sample_ns).expect("covered"), &diff[500..]);
    let err = at(ms(500), end + sample_ns + 1).expect_err("clipped at the end");
    assert!(err.to_string().contains("does not cover"), "{err}");
    // The same at 500 Hz, where a sample is 2 ms (and the window 2 s).
    let end = T0_NS + 2_000_000_000;
    let at = |enter: u64, exit: u64| on_deck(aligned(&diff, 500.0), (enter, exit));
    assert!(at(T0_NS - 2 * sample_ns, end + 2 * sample_ns).is_ok());
    assert!(at(T0_NS - 2 * sample_ns - 1, ms(500)).is_err());
    assert!(at(ms(500), end + 2 * sample_ns + 1).is_err());
}

#[test]
fn the_time_on_the_deck_needs_64_samples() {
    let diff = ramp();
    let at = |first: u64, last: u64| on_deck(aligned(&diff, 1000.0), (ms(first), ms(last)));
    assert_eq!(at(200, 264).expect("64 samples"), &diff[200..264]);
    let err = at(200, 263).expect_err("63 samples");
    assert!(
        err.to_string().contains("holds 63 aligned samples"),
        "{err}"
    );
    // Near the window's start too (no sample index below 64 to subtract from).
    assert_eq!(at(10, 74).expect("64 samples"), &diff[10..74]);
    assert!(at(10, 73).is_err());
}

/// The demo bridge's indicator at `speed_mps` of an on-deck peak `measured` in the 4-7 Hz band.
fn indicator_at(
    speed_mps: f64,
    measured: f64,
    bridge: &driveby_wire::config::BridgeEntry,
) -> driveby_process::error::Result<driveby_process::damping::DampingIndicator> {
    let band = Band::new(4.0, 7.0).expect("band");
    let on_deck = OnDeckPeak {
        peak_psd: measured,
        samples: 750,
        fs_hz: 200.0,
    };
    excitation_norm(
        on_deck,
        speed_mps,
        bridge,
        &VehicleConfig::truck_trailer(),
        band,
        &mut PsdEngine::new(),
    )
}

#[test]
fn a_crossing_measuring_exactly_the_predicted_peak_has_an_indicator_of_0() {
    let bridge = demo_bridge();
    let first = indicator_at(20.0, 1e-3, &bridge).expect("indicator");
    assert_eq!(first.kind, IndicatorKind::ExcitationNorm);
    assert_eq!((first.peak_psd, first.samples), (1e-3, 750));
    let predicted = first.predicted_peak_psd.expect("a prediction");
    assert!(predicted > 0.0 && predicted.is_finite(), "{predicted}");
    // ln(measured / predicted): 0 for the prediction itself, ln 10 for ten times it.
    let same = indicator_at(20.0, predicted, &bridge).expect("indicator");
    assert_eq!(same.value, 0.0);
    let ten = indicator_at(20.0, 10.0 * predicted, &bridge).expect("indicator");
    assert!((ten.value - 10f64.ln()).abs() < 1e-12, "{}", ten.value);
    // The expected fall depends on the prediction, not on the measurement; a rise in damping
    // lowers the predicted peak at 20 m/s, so it is a fall.
    assert_eq!(same.expected_fall, first.expected_fall);
    assert!(first.expected_fall > 0.0, "{}", first.expected_fall);
}

#[test]
fn without_an_expected_f1_the_prediction_is_made_at_the_bands_centre() {
    let bridge = demo_bridge();
    let centre = driveby_wire::config::BridgeEntry {
        expected_f1_hz: Some(5.5),
        ..bridge.clone()
    };
    let unknown = driveby_wire::config::BridgeEntry {
        expected_f1_hz: None,
        ..bridge.clone()
    };
    let a = indicator_at(20.0, 1e-3, &centre).expect("indicator");
    let b = indicator_at(20.0, 1e-3, &unknown).expect("indicator");
    assert_eq!(a, b);
    // And the demo bridge's own f1 (5.655 Hz) predicts another peak.
    let own = indicator_at(20.0, 1e-3, &bridge).expect("indicator");
    assert_ne!(own.predicted_peak_psd, a.predicted_peak_psd);
}

#[test]
fn crossings_slower_than_1_m_s_are_not_predicted() {
    let bridge = demo_bridge();
    assert!(indicator_at(1.0, 1e-3, &bridge).is_ok(), "exactly 1 m/s");
    for speed in [0.99, 0.0, -20.0, f64::NAN, f64::INFINITY] {
        let err = indicator_at(speed, 1e-3, &bridge).expect_err("too slow or not a speed");
        assert!(
            err.to_string().contains("too slow to predict"),
            "{speed}: {err}"
        );
    }
}

#[test]
fn no_measured_power_at_the_peak_makes_no_indicator() {
    let bridge = demo_bridge();
    for measured in [0.0, -1e-3] {
        let err = indicator_at(20.0, measured, &bridge).expect_err("no power");
        assert!(
            err.to_string().contains("no power at the peak"),
            "{measured}: {err}"
        );
    }
}

#[test]
fn the_fallback_is_ln_of_a_positive_finite_paper_peak() {
    let d = paper_peak(1e-4, 4096).expect("indicator");
    assert_eq!(d.kind, IndicatorKind::PaperPeak);
    assert!((d.value - 1e-4f64.ln()).abs() < 1e-12, "{}", d.value);
    assert_eq!((d.peak_psd, d.samples), (1e-4, 4096));
    assert_eq!(d.predicted_peak_psd, None);
    // No prediction, so no fall to scale by: the statistic stays in units of ln.
    assert_eq!(d.expected_fall, 1.0);
    for peak in [0.0, -1e-4, f64::NAN, f64::INFINITY] {
        assert_eq!(paper_peak(peak, 4096), None, "{peak}");
    }
}
