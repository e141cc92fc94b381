//! A crossing report for the baseline tests: complete and clean, with only the shipped damping
//! indicator set.

// Every test binary that declares `mod support;` compiles this; only the baseline tests use it.
#![allow(dead_code)]

use driveby_process::damping::{DampingIndicator, IndicatorKind};
use driveby_process::detector::Outcome;
use driveby_process::report::{CrossingReport, Quality};

/// A complete, clean crossing of the demo bridge with the shipped indicator.
pub fn clean_report(i: usize, value: f64, speed_mps: f64, fall: f64) -> CrossingReport {
    CrossingReport {
        schema_version: driveby_process::report::SCHEMA_VERSION,
        bridge_id: "demo-15m".into(),
        complete: true,
        outcome: Outcome::Complete,
        direction: 1,
        t_enter_ns: i as u64 * 60_000_000_000,
        t_exit_ns: i as u64 * 60_000_000_000 + 1_000_000_000,
        t_front_exit_ns: None,
        t_rear_enter_ns: None,
        window_start_ns: None,
        window_end_ns: None,
        samples: 1000,
        fs_hz: 1000.0,
        speed_mps,
        speed_min_mps: speed_mps,
        speed_max_mps: speed_mps,
        lag_s: None,
        peak_freq_hz: None,
        peak_psd: None,
        band_power: None,
        indicators: None,
        damping: Some(DampingIndicator {
            kind: IndicatorKind::ExcitationNorm,
            value,
            peak_psd: value.exp(),
            predicted_peak_psd: Some(1.0),
            samples: 750,
            expected_fall: fall,
        }),
        quality: Quality::default(),
        truth: None,
        change: None,
        error: None,
        psd: None,
    }
}
