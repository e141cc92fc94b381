//! Cost of one crossing's analysis (2 x 2 s at 1 kHz): alignment, two
//! periodograms and the indicators. Ignored by default because timings are
//! meaningless in debug builds; run with
//! `cargo test -p driveby-dsp --release --test timing -- --ignored --nocapture`.

#![allow(clippy::unwrap_used)]

use std::f64::consts::PI;
use std::time::Instant;

use driveby_dsp::align::{align_by_distance, distance_from_speed};
use driveby_dsp::indicators::{Band, IndicatorOptions, indicators};
use driveby_dsp::psd::{PeriodogramOptions, PsdEngine, Spectrum};

#[test]
#[ignore = "timing; run in release"]
fn one_crossing_cost() {
    let (fs_hz, n) = (1000.0, 2000);
    let s_m = distance_from_speed(&vec![20.0; n], fs_hz).unwrap();
    let front: Vec<f64> = s_m.iter().map(|s| (2.0 * PI * 0.3 * s).sin()).collect();
    let rear: Vec<f64> = s_m
        .iter()
        .enumerate()
        .map(|(k, s)| (2.0 * PI * 0.3 * (s - 2.0)).sin() + 1e-3 * (k as f64 * 0.0355).sin())
        .collect();
    let band = Band::around(5.65, 2.0).unwrap();
    let opts = PeriodogramOptions::paper();
    let mut engine = PsdEngine::new();
    let (mut diff_psd, mut rear_psd) = (Spectrum::default(), Spectrum::default());
    let rounds = 2000;
    let start = Instant::now();
    let mut checksum = 0.0;
    for _ in 0..rounds {
        let al = align_by_distance(&front, &rear, fs_hz, 2.0, &s_m).unwrap();
        engine
            .periodogram_into(&al.diff, fs_hz, &opts, &mut diff_psd)
            .unwrap();
        engine
            .periodogram_into(&rear[al.valid_range()], fs_hz, &opts, &mut rear_psd)
            .unwrap();
        let ind = indicators(
            &diff_psd,
            Some(&rear_psd),
            band,
            &IndicatorOptions::default(),
        )
        .unwrap();
        checksum += ind.peak_psd;
    }
    let per_crossing_us = start.elapsed().as_secs_f64() / rounds as f64 * 1e6;
    let start = Instant::now();
    for _ in 0..rounds {
        let al = align_by_distance(&front, &rear, fs_hz, 2.0, &s_m).unwrap();
        checksum += al.diff[0];
    }
    let align_us = start.elapsed().as_secs_f64() / rounds as f64 * 1e6;
    println!("one crossing: {per_crossing_us:.1} us, of which alignment {align_us:.1} us");
    assert!(checksum.is_finite());
}
