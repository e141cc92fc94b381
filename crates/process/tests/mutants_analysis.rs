//! The per-crossing analysis (`analyze_crossing`) on hand-built inputs whose expected report is
//! known without running it: quality counts and flags at their configured limits, the speed
//! statistics of a hand-written track, the rear axle put on the front axle's grid from its own
//! clock (offsets of whole samples, half a sample and more than a second, a sub-ppm rate), the
//! speed track held beyond its ends, a peak on a hand-set band's edge and the PSD excerpt's
//! length. Written against the mutants `cargo mutants` found the older tests let through.

use std::f64::consts::PI;

use driveby_process::detector::{CrossingEvent, GnssStats, Outcome};
use driveby_process::report::{CrossingReport, QualityFlag};
use driveby_process::series::AxleSeries;
use driveby_process::{CrossingInput, analyze_crossing};
use driveby_wire::config::{AnalysisConfig, BridgeEntry, LatLon, TrailerResonances};

const FS: f64 = 1000.0;
/// The front axle's first sample, ns (small, so that times convert to f64 exactly).
const T0: u64 = 2_000_000_000;
/// Front axle samples: 4 s.
const N: usize = 4000;
/// 1000 Hz / 4096, the bin spacing of the paper's periodogram of 2049 to 4096 samples.
const DF: f64 = FS / 4096.0;

/// A small signal with a line at `f_hz` and no flat run: distinct values everywhere.
fn tone(n: usize, f_hz: f64, amp: f64, phase: f64) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let t = k as f64 / FS;
            amp * (2.0 * PI * f_hz * t + phase).sin() + 0.05 * (2.0 * PI * 17.3 * t).sin()
        })
        .collect()
}

fn series(t0_ns: u64, rate_hz: f64, samples: Vec<f64>) -> AxleSeries {
    AxleSeries {
        t0_ns,
        rate_hz,
        samples_mps2: samples,
        missing: 0,
        longest_gap_s: 0.0,
    }
}

fn bridge(band_hz: Option<[f64; 2]>) -> BridgeEntry {
    BridgeEntry {
        id: "b".into(),
        name: "b".into(),
        span_m: 15.0,
        deck_start: LatLon {
            lat_deg: 48.0,
            lon_deg: 11.0,
        },
        deck_end: LatLon {
            lat_deg: 48.0,
            lon_deg: 11.0002,
        },
        expected_f1_hz: Some(5.0),
        band_hz,
    }
}

/// One crossing's inputs; each test changes what it is about.
struct Case {
    front: AxleSeries,
    rear: AxleSeries,
    /// `(t_ns, speed)`.
    speed: Vec<(u64, f64)>,
    gnss: GnssStats,
    bridge: BridgeEntry,
    resonances: Option<TrailerResonances>,
    config: AnalysisConfig,
}

impl Case {
    /// Both axles on one clock from `T0`, 20 m/s every 0.1 s over the whole window.
    fn new() -> Self {
        Self {
            front: series(T0, FS, tone(N, 5.0, 1.0, 0.0)),
            rear: series(T0, FS, tone(N, 3.0, 0.3, 1.0)),
            speed: (0..=40).map(|k| (T0 + k * 100_000_000, 20.0)).collect(),
            gnss: GnssStats::default(),
            bridge: bridge(Some([4.0, 8.0])),
            resonances: None,
            config: AnalysisConfig::default(),
        }
    }

    fn report(&self) -> CrossingReport {
        let event = CrossingEvent {
            bridge_id: "b".into(),
            direction: 1,
            outcome: Outcome::Complete,
            t_front_enter_ns: T0 + 200_000_000,
            t_front_exit_ns: Some(T0 + 1_000_000_000),
            t_rear_enter_ns: Some(T0 + 300_000_000),
            t_rear_exit_ns: Some(T0 + 3_800_000_000),
            t_end_ns: T0 + 3_800_000_000,
            gnss: self.gnss,
        };
        analyze_crossing(&CrossingInput {
            event: &event,
            front: Some(&self.front),
            rear: Some(&self.rear),
            speed: &self.speed,
            bridge: &self.bridge,
            axle_spacing_m: 2.0,
            vehicle: None,
            resonances: self.resonances.as_ref(),
            config: &self.config,
        })
    }
}

fn analysed(case: &Case) -> CrossingReport {
    let r = case.report();
    assert!(r.complete, "{r:#?}");
    assert!(r.indicators.is_some(), "{r:#?}");
    r
}

fn has(r: &CrossingReport, flag: QualityFlag) -> bool {
    r.quality.flags.contains(&flag)
}

#[test]
fn the_plain_case_is_a_clean_crossing() {
    let r = analysed(&Case::new());
    assert!(r.quality.flags.is_empty(), "{:?}", r.quality);
    assert_eq!(r.quality.saturated_samples, 0);
    assert_eq!(r.quality.clipped_runs, 0);
    assert_eq!(r.quality.speed_cv, 0.0);
    assert_eq!(r.speed_mps, 20.0);
    // 2 m at 20 m/s.
    let lag = r.lag_s.expect("lag");
    assert!((lag - 0.1).abs() < 1e-6, "{lag}");
    // The window: 0.2 s before the front axle's entry (0.2 s) to 0.2 s after the rear axle's
    // exit (3.8 s).
    assert_eq!(r.window_start_ns, Some(T0));
    assert_eq!(r.window_end_ns, Some(T0 + 4_000_000_000));
}

#[test]
fn more_than_max_missing_samples_on_either_axle_flags_sample_gaps() {
    let mut case = Case::new();
    let max = case.config.max_missing_samples;
    case.front.missing = max;
    case.rear.missing = max;
    let r = analysed(&case);
    assert_eq!(r.quality.missing_samples, [max, max]);
    assert!(r.quality.flags.is_empty(), "{:?}", r.quality);
    case.rear.missing = max + 1;
    let r = analysed(&case);
    assert_eq!(r.quality.missing_samples, [max, max + 1]);
    assert_eq!(r.quality.flags, [QualityFlag::SampleGaps]);
    case.rear.missing = 0;
    case.front.missing = max + 1;
    assert_eq!(analysed(&case).quality.flags, [QualityFlag::SampleGaps]);
}

#[test]
fn a_gap_of_exactly_max_gap_fill_s_is_filled_and_a_longer_one_is_a_data_gap() {
    let mut case = Case::new();
    case.front.longest_gap_s = case.config.max_gap_fill_s;
    let r = analysed(&case);
    assert_eq!(r.outcome, Outcome::Complete);
    assert_eq!(r.quality.longest_gap_s, 0.05);

    case.rear.longest_gap_s = 0.051;
    let r = case.report();
    assert!(!r.complete);
    assert_eq!(r.outcome, Outcome::DataGap);
    assert!(r.indicators.is_none());
}

#[test]
fn saturated_samples_and_flat_tops_are_counted_on_both_axles() {
    let mut case = Case::new();
    // Six samples at 200 m/s² on the front axle (at or above 156: saturated, and a flat run at
    // the signal's extreme), one at exactly -156 on the rear axle and a flat top of five at its
    // extreme, 150 m/s², elsewhere.
    for v in &mut case.front.samples_mps2[1000..1006] {
        *v = 200.0;
    }
    case.rear.samples_mps2[500] = -156.0;
    for v in &mut case.rear.samples_mps2[2000..2005] {
        *v = 156.0;
    }
    let r = analysed(&case);
    assert_eq!(r.quality.saturated_samples, 6 + 1 + 5);
    assert_eq!(r.quality.clipped_runs, 2);
    assert!(has(&r, QualityFlag::Saturation), "{:?}", r.quality);
    assert!(has(&r, QualityFlag::Clipping), "{:?}", r.quality);

    // Just below the level: no sample saturated, the two flat tops still clipped.
    case.config.saturation_mps2 = 200.5;
    let r = analysed(&case);
    assert_eq!(r.quality.saturated_samples, 0);
    assert!(!has(&r, QualityFlag::Saturation), "{:?}", r.quality);
    assert_eq!(r.quality.clipped_runs, 2);
}

#[test]
fn the_speed_statistics_are_those_of_the_samples_on_the_deck() {
    let mut case = Case::new();
    // 16 and 24 m/s alternating: mean 20, population standard deviation 4, cv 0.2; the samples
    // before the front axle's entry (0.2 s) and after the rear axle's exit (3.8 s) are not
    // counted, though they are far off.
    case.speed = (0..=40)
        .map(|k| {
            let v = match k {
                0 | 1 | 39 | 40 => 30.0,
                _ if k % 2 == 0 => 16.0,
                _ => 24.0,
            };
            (T0 + k * 100_000_000, v)
        })
        .collect();
    let r = analysed(&case);
    // On the deck: k = 2..=38, 19 at 16 and 18 at 24 m/s.
    let mean = (19.0 * 16.0 + 18.0 * 24.0) / 37.0;
    let var = (19.0 * (16.0f64 - mean).powi(2) + 18.0 * (24.0f64 - mean).powi(2)) / 37.0;
    assert!((r.speed_mps - mean).abs() < 1e-12, "{}", r.speed_mps);
    assert_eq!(r.speed_min_mps, 16.0);
    assert_eq!(r.speed_max_mps, 24.0);
    let cv = var.sqrt() / mean;
    assert!((0.19..0.21).contains(&cv));
    assert!(
        (r.quality.speed_cv - cv).abs() < 1e-12,
        "{}",
        r.quality.speed_cv
    );
    assert!(has(&r, QualityFlag::SpeedVariation), "{:?}", r.quality);

    // A limit of exactly the crossing's cv flags nothing ("above which"): here 0 at 0.
    let mut steady = Case::new();
    steady.config.max_speed_cv = 0.0;
    let r = analysed(&steady);
    assert_eq!(r.quality.speed_cv, 0.0);
    assert!(!has(&r, QualityFlag::SpeedVariation), "{:?}", r.quality);
}

#[test]
fn poor_fixes_alone_or_a_long_dead_reckoning_alone_flag_the_gnss() {
    let mut case = Case::new();
    case.gnss = GnssStats {
        fixes: 10,
        poor_fixes: 1,
        max_dead_reckoning_s: 0.0,
    };
    assert!(has(&analysed(&case), QualityFlag::GnssQuality));
    case.gnss.poor_fixes = 0;
    case.gnss.max_dead_reckoning_s = 2.5;
    assert!(has(&analysed(&case), QualityFlag::GnssQuality));
    // Exactly the limit is not longer than it.
    case.gnss.max_dead_reckoning_s = case.config.max_dead_reckoning_s;
    assert!(!has(&analysed(&case), QualityFlag::GnssQuality));
    case.gnss.max_dead_reckoning_s = 0.5;
    assert!(analysed(&case).quality.flags.is_empty());
}

#[test]
fn axle_rates_must_be_positive_numbers_within_1e_3_of_each_other() {
    for rear_rate in [f64::NAN, 0.0, -1000.0, FS * 1.002, FS * 0.998] {
        let mut case = Case::new();
        case.rear.rate_hz = rear_rate;
        let r = case.report();
        assert!(!r.complete, "{rear_rate}: {r:#?}");
        let e = r.error.as_deref().unwrap_or_default();
        assert!(e.contains("sample rates"), "{rear_rate}: {e}");
    }
    let mut case = Case::new();
    case.front.rate_hz = f64::NAN;
    assert!(!case.report().complete);
    // 500 ppm apart is one stream, and so is exactly 1e-3 (1 Hz in 1000) either way: the
    // largest difference that still is.
    for rear_rate in [FS * 1.0005, FS + 1.0, FS - 1.0] {
        let mut case = Case::new();
        case.rear.rate_hz = rear_rate;
        analysed(&case);
    }
}

#[test]
fn a_rear_axle_starting_later_cuts_the_front_axles_earlier_samples() {
    let mut case = Case::new();
    // The rear's first sample is the front's fourth: the common grid starts there, so the
    // front's saturated sample 2 is outside it and sample 3 inside; the rear's first sample is
    // the grid's first (read once, not held over several grid samples) and its sample 3994 is
    // the grid's 3994th of 3997.
    case.rear = series(T0 + 3_000_000, FS, tone(N, 3.0, 0.3, 1.0));
    case.front.samples_mps2[2] = 180.0;
    case.front.samples_mps2[3] = 170.0;
    case.rear.samples_mps2[0] = 190.0;
    case.rear.samples_mps2[3994] = 190.0;
    let r = analysed(&case);
    assert_eq!(r.quality.saturated_samples, 3, "{:?}", r.quality);
    assert_eq!(r.window_start_ns, Some(T0));

    // Starting on the same sample, both of the front's count.
    let mut same = Case::new();
    same.front.samples_mps2[0] = 180.0;
    same.front.samples_mps2[1] = 170.0;
    same.rear.samples_mps2[0] = 190.0;
    assert_eq!(analysed(&same).quality.saturated_samples, 3);
}

#[test]
fn a_rear_axle_starting_more_than_a_second_earlier_is_read_from_its_own_clock() {
    let mut case = Case::new();
    // The rear started 1.5 s (1500 samples) before the front: the grid's sample k is the rear's
    // 1500 + k. Its saturated sample 1600 is the grid's 100th, 1400 is before the grid.
    let mut rear = tone(N + 1500, 3.0, 0.3, 1.0);
    rear[1600] = 170.0;
    rear[1400] = 170.0;
    // A whole number of samples apart, so its samples are used as they are: a flat top of six
    // at its extreme (and saturated) stays flat.
    for v in &mut rear[1757..1763] {
        *v = 180.0;
    }
    case.rear = series(T0 - 1_500_000_000, FS, rear);
    let r = analysed(&case);
    assert_eq!(r.quality.saturated_samples, 1 + 6, "{:?}", r.quality);
    assert_eq!(r.quality.clipped_runs, 1, "{:?}", r.quality);
}

#[test]
fn a_rear_axle_ending_within_half_a_sample_of_the_grids_last_point_is_held_at_its_last_sample() {
    let mut case = Case::new();
    // 0.7 of a sample off the grid and 3000 samples long: the grid's last point (3 s after the
    // front's first sample) is 2999.7 samples into the rear's record, beyond its last sample,
    // which stands for it.
    case.rear = series(T0 + 300_000, FS, tone(3000, 3.0, 0.3, 1.0));
    let r = analysed(&case);
    assert!((2800..2900).contains(&r.samples), "{}", r.samples);
}

#[test]
fn a_rear_axle_half_a_sample_late_is_interpolated_not_copied() {
    let mut case = Case::new();
    // Half a sample later: the grid starts on the front's second sample, half way between the
    // rear's samples, so an isolated rear sample at 170 m/s² is read at half a sample on each
    // side: about 2/pi of it (108 m/s²), not saturated. The front's sample at 170 is.
    case.rear = series(T0 + 500_000, FS, tone(N, 3.0, 0.3, 1.0));
    case.rear.samples_mps2[2000] = 170.0;
    case.front.samples_mps2[1000] = 170.0;
    let r = analysed(&case);
    assert_eq!(r.quality.saturated_samples, 1, "{:?}", r.quality);
    // The same spike read from a rear axle on the front's own samples is saturated.
    case.rear.t0_ns = T0;
    assert_eq!(analysed(&case).quality.saturated_samples, 2);
}

#[test]
fn a_rear_clock_within_1_ppm_is_the_same_clock_and_its_samples_are_used_as_they_are() {
    let mut case = Case::new();
    // 0.5 ppm fast: read at its own rate the grid's sample 3000 would lie 1.5e-3 samples off the
    // rear's, and an interpolated flat top would not stay flat; as one clock it is copied.
    case.rear.rate_hz = FS * (1.0 + 5e-7);
    for v in &mut case.rear.samples_mps2[3000..3006] {
        *v = 150.0;
    }
    let r = analysed(&case);
    assert_eq!(r.quality.clipped_runs, 1, "{:?}", r.quality);
    assert!(has(&r, QualityFlag::Clipping));
    // 2 ppm fast is another clock: the top is interpolated between samples and not flat.
    case.rear.rate_hz = FS * (1.0 + 2e-6);
    assert_eq!(analysed(&case).quality.clipped_runs, 0);
}

#[test]
fn a_speed_track_short_of_the_windows_ends_by_more_than_0_2_s_is_extrapolated() {
    let track = |from_ms: u64, to_ms: u64| -> Vec<(u64, f64)> {
        (from_ms..=to_ms)
            .step_by(100)
            .map(|ms| (T0 + ms * 1_000_000, 20.0))
            .collect()
    };
    // The grid runs from 0 to 3.999 s.
    for (from_ms, to_ms, extrapolated) in [
        (0, 4000, false),
        // Exactly 0.2 s late is not more than 0.2 s.
        (200, 4000, false),
        (300, 4000, true),
        // 0.099 s early and 0.699 s early.
        (0, 3900, false),
        (0, 3300, true),
        // Short at both ends.
        (300, 3300, true),
    ] {
        let mut case = Case::new();
        case.speed = track(from_ms, to_ms);
        let r = analysed(&case);
        assert_eq!(
            has(&r, QualityFlag::SpeedExtrapolated),
            extrapolated,
            "{from_ms}..{to_ms}: {:?}",
            r.quality
        );
        // The track is held at 20 m/s beyond its ends: the lag stays 2 m / 20 m/s.
        let lag = r.lag_s.expect("lag");
        assert!((lag - 0.1).abs() < 1e-6, "{from_ms}..{to_ms}: {lag}");
    }
}

#[test]
fn the_psd_excerpt_keeps_the_bins_up_to_twice_the_bands_top() {
    let case = Case::new();
    let r = analysed(&case);
    let psd = r.psd.as_ref().expect("psd");
    // 4000 samples less the 0.1 s lag and the interpolator's support: a 4096-point periodogram.
    assert!((2049..=4096).contains(&r.samples), "{}", r.samples);
    assert_eq!(psd.df_hz, DF);
    // Bins 0 .. 16 Hz: 16 / (1000 / 4096) = 65.5, so bins 0 to 65.
    assert_eq!(psd.density.len(), 66);
}

#[test]
fn a_peak_on_a_hand_set_bands_edge_is_refused_even_with_the_trailers_resonances() {
    // A line exactly on the band's top bin (bin 24 of 4096 at 1000 Hz): the top bin is the
    // band's highest and a local maximum of the spectrum. A hand-set band proves nothing about
    // what lies beyond its edge, so the crossing is flagged whether or not the trailer's
    // resonances are known (here well outside the band).
    let top = 24.0 * DF;
    for resonances in [
        None,
        Some(TrailerResonances {
            body_bounce_hz: 1.5,
            wheel_hop_hz: 12.0,
        }),
    ] {
        let mut case = Case::new();
        case.front = series(T0, FS, tone(N, top, 1.0, 0.0));
        case.bridge = bridge(Some([4.0, top]));
        case.resonances = resonances;
        let r = case.report();
        assert!(r.complete, "{r:#?}");
        assert_eq!(
            r.peak_freq_hz.map(|f| (f - top).abs() < DF),
            Some(true),
            "{r:#?}"
        );
        assert!(
            has(&r, QualityFlag::PeakAtBandEdge),
            "{resonances:?}: {:?}",
            r.quality
        );
        assert!(r.damping.is_none());
        let e = r.error.as_deref().unwrap_or_default();
        assert!(e.contains("on its edge"), "{e}");
    }
}

#[test]
fn a_rear_axle_ending_earlier_ends_the_common_grid() {
    let mut case = Case::new();
    // The rear's 3000 samples end 1 s before the front's: the front's saturated sample 2500 is
    // on the common grid, its sample 3500 after it.
    case.rear.samples_mps2.truncate(3000);
    case.front.samples_mps2[2500] = 170.0;
    case.front.samples_mps2[3500] = 170.0;
    let r = analysed(&case);
    assert_eq!(r.quality.saturated_samples, 1, "{:?}", r.quality);
    // 3000 grid samples less the 0.1 s lag and the interpolator's support.
    assert!((2800..2900).contains(&r.samples), "{}", r.samples);
}

#[test]
fn a_trailer_standing_still_has_a_speed_cv_of_0() {
    // A mean speed of 0 has no coefficient of variation: 0 is reported, not 0 / 0.
    let mut case = Case::new();
    case.speed = (0..=40).map(|k| (T0 + k * 100_000_000, 0.0)).collect();
    let r = case.report();
    assert_eq!(r.speed_mps, 0.0);
    assert_eq!(r.speed_max_mps, 0.0);
    assert_eq!(r.quality.speed_cv, 0.0);
}
