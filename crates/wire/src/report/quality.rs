//! The crossing report's measurement quality: how the crossing ended, its GNSS support and the
//! problems found in its samples.

use serde::{Deserialize, Serialize};

/// How a crossing ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Both axles crossed the whole deck.
    Complete,
    /// Stood on the deck longer than `max_stop_s`.
    Stopped,
    /// Progress fell back by more than `reverse_tolerance_m` (or the course turned round).
    Reversed,
    /// Left the deck corridor before the rear axle left the deck.
    TurnedOff,
    /// No GNSS fix and no speed sample for longer than `max_gap_s`, or samples missing.
    DataGap,
    /// The stream ended (recording end, processor stopped) mid-crossing.
    Ended,
    /// The processor started (or resumed after a gap) with the trailer already on the deck.
    JoinedLate,
}

impl Outcome {
    /// The name used in JSON, logs and the stores' `outcome` columns.
    pub fn name(self) -> &'static str {
        match self {
            Self::Complete => "complete",
            Self::Stopped => "stopped",
            Self::Reversed => "reversed",
            Self::TurnedOff => "turned_off",
            Self::DataGap => "data_gap",
            Self::Ended => "ended",
            Self::JoinedLate => "joined_late",
        }
    }
}

/// GNSS support of one crossing.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct GnssStats {
    /// Fixes received during the crossing.
    pub fixes: u32,
    /// Of those, fixes poorer than `min_fix_type` (dead-reckoned through).
    pub poor_fixes: u32,
    /// Longest stretch without a usable fix during the crossing, s.
    pub max_dead_reckoning_s: f64,
}

/// A quality problem of one crossing's measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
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
#[cfg_attr(test, derive(schemars::JsonSchema))]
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
