//! The report function on simulated crossings of the demo bridge (independent truth: the vbi
//! scenario): peak near the bridge frequency, peak PSD falling with damping, lag = d / v.

mod support;

use driveby_process::processor::{Output, Processor};
use driveby_process::recording::feed_message;
use driveby_process::report::CrossingReport;
use driveby_wire::config::{ProcessConfig, TrailerConfig};
use support::{Run, T0_NS, demo_bridge, simulate, streams};

/// Feeds a run's streams to a fresh processor and returns its reports.
pub fn reports_of(run: &Run) -> Vec<CrossingReport> {
    let bridge = demo_bridge();
    let trailer = TrailerConfig::default();
    let c = simulate(run);
    let msgs = streams(&c, run, &bridge, &trailer, T0_NS);
    let mut p = Processor::new(
        std::slice::from_ref(&bridge),
        &trailer,
        &ProcessConfig::default(),
    );
    for m in &msgs {
        assert!(feed_message(m.topic().name, &m.json(), &mut p));
    }
    p.finish();
    p.take_outputs()
        .into_iter()
        .filter_map(|o| match o {
            Output::Report(r) => Some(*r),
            _ => None,
        })
        .collect()
}

#[test]
fn peak_sits_at_the_bridge_frequency_and_falls_with_damping() {
    let mut peaks = Vec::new();
    for damping_percent in [0.0, 2.0, 5.0] {
        let reports = reports_of(&Run {
            damping_percent,
            ..Run::default()
        });
        assert_eq!(reports.len(), 1, "{reports:#?}");
        let r = &reports[0];
        assert!(r.complete, "{r:#?}");
        assert!(r.quality.flags.is_empty(), "{:?}", r.quality);
        let ind = r.indicators.as_ref().expect("indicators");
        let f = r.peak_freq_hz.expect("peak");
        eprintln!(
            "damping {damping_percent} %: peak {f:.3} Hz (df {:.3} Hz), peak_psd {:.4e}, band_power {:.4e}, lag {:.6} s, samples {}",
            ind.df_hz,
            r.peak_psd.unwrap_or(0.0),
            r.band_power.unwrap_or(0.0),
            r.lag_s.unwrap_or(0.0),
            r.samples
        );
        // Within a bin (plus the crossing's v / 2L split) of the 5.655 Hz first mode.
        let split_hz = 20.0 / (2.0 * 15.0);
        assert!((f - 5.655).abs() <= ind.df_hz + split_hz, "{f}");
        assert!((4.0..=8.0).contains(&f));
        // Speed-derived lag: spacing / speed.
        let lag = r.lag_s.expect("lag");
        assert!((lag - 2.0 / 20.0).abs() < 1e-6, "{lag}");
        assert!((r.speed_mps - 20.0).abs() < 1e-9);
        let truth = r.truth.as_ref().expect("truth");
        assert!((truth.damping - damping_percent / 100.0).abs() < 1e-12);
        peaks.push(r.peak_psd.expect("peak psd"));
    }
    assert!(peaks[0] > peaks[1] && peaks[1] > peaks[2], "{peaks:?}");
}

#[test]
fn braking_on_the_bridge_is_aligned_by_distance() {
    let reports = reports_of(&Run {
        speed_mps: 20.0,
        accel_mps2: -1.5,
        ..Run::default()
    });
    assert_eq!(reports.len(), 1);
    let r = &reports[0];
    assert!(r.complete, "{r:#?}");
    let lag = r.lag_s.expect("lag");
    // Between d / v at the window's fastest and slowest.
    let (lo, hi) = (2.0 / r.speed_max_mps, 2.0 / r.speed_min_mps);
    eprintln!(
        "braking: speed {:.2}..{:.2} m/s, lag {lag:.5} s, cv {:.3}",
        r.speed_min_mps, r.speed_max_mps, r.quality.speed_cv
    );
    assert!(lo * 0.98 <= lag && lag <= hi * 1.02, "{lo} {lag} {hi}");
    assert!(r.peak_freq_hz.is_some());
}
