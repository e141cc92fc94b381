//! PSD scaling checked against scipy.signal: every case in
//! `tests/reference/psd_reference.json` (made by `make_psd_reference.py`)
//! must be reproduced bin by bin to a relative error below 1e-9.

#![allow(clippy::unwrap_used)]

use std::collections::HashMap;

use driveby_dsp::psd::{
    Detrend, NfftPolicy, PeriodogramOptions, Spectrum, WelchOptions, Window, periodogram, welch,
};
use serde::Deserialize;

#[derive(Deserialize)]
struct Reference {
    fs_hz: f64,
    signals: HashMap<String, Vec<f64>>,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    name: String,
    kind: String,
    signal: String,
    window: String,
    detrend: String,
    nfft: Option<usize>,
    nperseg: Option<usize>,
    noverlap: Option<usize>,
    freq_hz: Vec<f64>,
    density: Vec<f64>,
}

fn load() -> Reference {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/psd_reference.json"
    );
    let text = std::fs::read_to_string(path).expect("reference JSON is committed");
    serde_json::from_str(&text).expect("reference JSON parses")
}

fn window(name: &str) -> Window {
    match name {
        "boxcar" => Window::Rectangular,
        "hann" => Window::Hann,
        "hamming" => Window::Hamming,
        "blackman" => Window::Blackman,
        other => panic!("unknown window {other}"),
    }
}

fn detrend(name: &str) -> Detrend {
    match name {
        "none" => Detrend::None,
        "constant" => Detrend::Constant,
        "linear" => Detrend::Linear,
        other => panic!("unknown detrend {other}"),
    }
}

fn compute(case: &Case, x: &[f64], fs_hz: f64) -> Spectrum {
    let win = window(&case.window);
    let det = detrend(&case.detrend);
    match case.kind.as_str() {
        "periodogram" => {
            // The paper's policy must agree with an explicit power of two.
            let nfft = match case.nfft {
                None => NfftPolicy::Length,
                Some(n) if n == x.len().next_power_of_two() => NfftPolicy::NextPowerOfTwo,
                Some(n) => NfftPolicy::Fixed(n),
            };
            let opts = PeriodogramOptions {
                window: win,
                detrend: det,
                nfft,
            };
            periodogram(x, fs_hz, &opts).unwrap()
        }
        "welch" => {
            let opts = WelchOptions {
                window: win,
                nperseg: case.nperseg.unwrap(),
                noverlap: case.noverlap,
                nfft: case.nfft.map_or(NfftPolicy::Length, NfftPolicy::Fixed),
                detrend: det,
            };
            welch(x, fs_hz, &opts).unwrap()
        }
        other => panic!("unknown kind {other}"),
    }
}

#[test]
fn psd_matches_scipy() {
    let reference = load();
    assert!(reference.cases.len() >= 10);
    let mut worst_overall: f64 = 0.0;
    for case in &reference.cases {
        let x = &reference.signals[&case.signal];
        let spec = compute(case, x, reference.fs_hz);
        assert_eq!(spec.len(), case.density.len(), "{}: bin count", case.name);
        let peak = case.density.iter().cloned().fold(0.0, f64::max);
        let mut worst: f64 = 0.0;
        for k in 0..spec.len() {
            let f_err = (spec.freq_hz[k] - case.freq_hz[k]).abs();
            assert!(
                f_err <= 1e-12 * case.freq_hz[k].max(1.0),
                "{}: freq bin {k}",
                case.name
            );
            let (got, want) = (spec.density[k], case.density[k]);
            // Bins that detrending or deep window side lobes drive to the
            // rounding floor (< 1e-12 of the peak) carry no relative accuracy
            // in either implementation; they are held to an absolute bound.
            if want.abs() < 1e-12 * peak {
                assert!((got - want).abs() < 1e-13 * peak, "{}: bin {k}", case.name);
                continue;
            }
            let rel = (got - want).abs() / want.abs();
            worst = worst.max(rel);
        }
        assert!(worst < 1e-9, "{}: max rel error {worst:e}", case.name);
        println!(
            "{:<36} bins {:>5}  max rel err {worst:.2e}",
            case.name,
            spec.len()
        );
        worst_overall = worst_overall.max(worst);
    }
    println!("worst relative error over all cases: {worst_overall:.2e}");
}
