//! The crossing report's spectral and damping parts: the difference PSD's indicators in the
//! analysis band, the damping indicator the baselines compare, and the change against a bridge's
//! baseline. Computed by driveby-dsp and driveby-process; defined here because they travel.

use serde::{Deserialize, Serialize};

use crate::config::VehicleConfig;

/// A closed frequency band `[lo_hz, hi_hz]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct Band {
    /// Lower edge, Hz.
    pub lo_hz: f64,
    /// Upper edge, Hz.
    pub hi_hz: f64,
}

/// The difference PSD's indicators of one crossing in one band. Densities in (m/s²)²/Hz, powers
/// in (m/s²)².
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct Indicators {
    /// The band searched.
    pub band: Band,
    /// Bin spacing of the spectrum, Hz.
    pub df_hz: f64,
    /// Resolution (window half-power width) of the spectrum, Hz.
    pub resolution_hz: f64,
    /// Highest bin density in the band (the paper's "peak PSD").
    pub peak_psd: f64,
    /// Frequency of that bin, Hz.
    pub peak_bin_freq_hz: f64,
    /// Parabolically interpolated peak frequency, Hz.
    pub peak_freq_hz: f64,
    /// Parabolically interpolated peak density.
    pub peak_psd_interpolated: f64,
    /// The highest bin is on the band edge (no true maximum inside).
    pub peak_at_band_edge: bool,
    /// Power in the band.
    pub band_power: f64,
    /// Half-power bandwidth, Hz, where the resolution allows.
    pub half_power_bandwidth_hz: Option<f64>,
    /// Half-power damping ratio (0.02 = 2 %), where the resolution allows.
    pub damping_ratio: Option<f64>,
    /// Band power of this spectrum over that of a single-axle spectrum: how much the
    /// subtraction kept.
    pub band_power_ratio: Option<f64>,
}

/// Which quantity a damping indicator is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum IndicatorKind {
    /// ln(peak / predicted peak) over the rear sensor's time on the deck (the default).
    ExcitationNorm,
    /// ln(the paper's peak PSD) over the whole window (no vehicle in trailer.toml).
    PaperPeak,
}

impl IndicatorKind {
    /// The indicator a processor with (or without) the vehicle's axles computes.
    pub fn for_vehicle(vehicle: Option<&VehicleConfig>) -> Self {
        match vehicle {
            Some(_) => Self::ExcitationNorm,
            None => Self::PaperPeak,
        }
    }

    /// The name used in logs and the store (the same as in JSON).
    pub fn name(self) -> &'static str {
        match self {
            Self::ExcitationNorm => "excitation_norm",
            Self::PaperPeak => "paper_peak",
        }
    }
}

/// One crossing's damping indicator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct DampingIndicator {
    pub kind: IndicatorKind,
    /// ln(peak_psd / predicted_peak_psd), or ln(peak_psd) for the paper's peak.
    pub value: f64,
    /// Highest difference-PSD bin in the band over the indicator's window, (m/s²)²/Hz.
    pub peak_psd: f64,
    /// The same for the moving-load prediction at the crossing's speed (arbitrary scale).
    pub predicted_peak_psd: Option<f64>,
    /// Samples of the indicator's window.
    pub samples: usize,
    /// How far the indicator falls at this speed if damping rises by the reference rise (2 % to
    /// 3 %), by the same moving-load prediction. Near a cancellation speed it is close to 0;
    /// 1 for the paper's peak, which has no model (and in reports written before it existed).
    #[serde(default = "unit_fall")]
    pub expected_fall: f64,
}

fn unit_fall() -> f64 {
    1.0
}

/// Change statistics of one crossing against its bridge's baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct ChangeStat {
    pub indicator: IndicatorKind,
    /// This crossing's damping indicator.
    pub value: f64,
    /// The baseline's indicator at this crossing's speed.
    pub expected: f64,
    pub speed_mps: f64,
    /// Crossings in the baseline.
    pub baseline_n: usize,
    /// Crossings in the sliding set (this one included).
    pub sliding_n: usize,
    /// This crossing's expected fall for the reference damping rise.
    pub expected_fall: f64,
    /// Baseline minus current at matched speed, fitted over the sliding set in units of the
    /// expected fall (positive: the indicator fell, damping rose; 1: as much as 2 % -> 3 %).
    pub statistic: f64,
    /// Alarm level of `statistic` for a set of `sliding_n` crossings.
    pub threshold: f64,
    /// `statistic > threshold`.
    pub warning: bool,
}
