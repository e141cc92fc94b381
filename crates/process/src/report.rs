//! `CrossingReport`: everything one crossing taught us, as one serde record. `driveby analyze`
//! prints it as JSON, `driveby process` logs, publishes and stores it.

use driveby_dsp::indicators::Indicators;
use serde::{Deserialize, Serialize};

use crate::baseline::ChangeStat;
use crate::damping::DampingIndicator;
use crate::detector::{GnssStats, Outcome};

/// A quality problem of one crossing's measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QualityFlag {
    /// Speed coefficient of variation above `max_speed_cv`.
    SpeedVariation,
    /// More than `max_missing_samples` samples missing (filled) on an axle.
    SampleGaps,
    /// Poor fixes or a long dead-reckoned stretch.
    GnssQuality,
    /// Samples at or beyond the saturation level.
    Saturation,
    /// Flat runs at the signal's extreme.
    Clipping,
    /// The speed track did not cover the window and was held at its ends.
    SpeedExtrapolated,
    /// The difference PSD's highest bin in the band (over the window, or over the rear sensor's
    /// time on the deck) is on the band's edge: a slope into a resonance outside the band (the
    /// trailer's wheel hop, say), not the bridge's peak. No damping indicator is made of it.
    PeakAtBandEdge,
}

/// Measurement quality of one crossing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Quality {
    /// The problems found; empty for a clean crossing.
    pub flags: Vec<QualityFlag>,
    /// Missing (filled) samples, front and rear axle.
    pub missing_samples: [usize; 2],
    /// Longest filled gap on either axle, s.
    pub longest_gap_s: f64,
    /// Samples at or beyond the saturation level, both axles.
    pub saturated_samples: usize,
    /// Flat runs at the extreme, both axles.
    pub clipped_runs: usize,
    /// Speed standard deviation over mean in the window.
    pub speed_cv: f64,
    /// GNSS support.
    pub gnss: GnssStats,
}

impl Quality {
    /// No flags.
    pub fn is_good(&self) -> bool {
        self.flags.is_empty()
    }
}

/// The `/sim/truth` of a simulated recording, beside the measured indicators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Damping ratio (0.02 = 2 %).
    pub damping: f64,
    pub damping_model: String,
    pub road: String,
    pub seed: u64,
}

/// The difference signal's PSD up to twice the band's upper edge, for plots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PsdExcerpt {
    /// Bin spacing, Hz (the first bin is 0 Hz).
    pub df_hz: f64,
    /// Densities, (m/s²)²/Hz.
    pub density: Vec<f64>,
}

/// One crossing of one bridge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossingReport {
    pub bridge_id: String,
    /// Both axles crossed the whole deck and the samples were usable: indicators are valid.
    pub complete: bool,
    pub outcome: Outcome,
    /// +1 deck_start to deck_end, -1 the other way.
    pub direction: i8,
    /// Front trailer axle entered the deck, ns.
    pub t_enter_ns: u64,
    /// Rear trailer axle left the deck (or the crossing was given up), ns.
    pub t_exit_ns: u64,
    pub t_front_exit_ns: Option<u64>,
    pub t_rear_enter_ns: Option<u64>,
    /// Analysis window (margins included), ns.
    pub window_start_ns: Option<u64>,
    pub window_end_ns: Option<u64>,
    /// Samples in the difference signal.
    pub samples: usize,
    pub fs_hz: f64,
    /// Mean speed between entry and exit, m/s.
    pub speed_mps: f64,
    pub speed_min_mps: f64,
    pub speed_max_mps: f64,
    /// Mean inter-axle lag the alignment used (spacing / speed at constant speed), s.
    pub lag_s: Option<f64>,
    /// Interpolated peak frequency of the difference PSD in the band, Hz.
    pub peak_freq_hz: Option<f64>,
    /// Highest difference-PSD bin in the band (the paper's damping indicator), (m/s²)²/Hz.
    pub peak_psd: Option<f64>,
    /// Power of the difference signal in the band, (m/s²)².
    pub band_power: Option<f64>,
    /// All indicators from driveby_dsp.
    pub indicators: Option<Indicators>,
    /// The damping indicator the baselines compare (crate::damping).
    #[serde(default)]
    pub damping: Option<DampingIndicator>,
    pub quality: Quality,
    /// Simulation ground truth, for simulated recordings.
    pub truth: Option<Truth>,
    /// Change against the bridge's baseline (live processor and `analyze` series).
    pub change: Option<ChangeStat>,
    /// Why indicators (or the damping indicator) are missing from a complete crossing.
    pub error: Option<String>,
    /// The PSD for plotting.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psd: Option<PsdExcerpt>,
}
