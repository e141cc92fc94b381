//! Half-power bandwidth damping estimate from a spectral peak.
//!
//! For a lightly damped mode the power response `|H(f)|^2` falls to half its
//! peak at `f_n (1 ± xi)`, so `xi ≈ (f_hi - f_lo) / (2 f_peak)`. The estimate is
//! only meaningful when the peak is much wider than what the record can
//! resolve; otherwise the measured width is the window's main lobe, and the
//! function says so by returning `None`.

use serde::{Deserialize, Serialize};

use super::peak::Peak;
use crate::psd::Spectrum;

/// Half-power points of a peak and the damping ratio they imply.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HalfPower {
    /// Lower half-power frequency, Hz (linear interpolation between bins).
    pub lo_hz: f64,
    /// Upper half-power frequency, Hz.
    pub hi_hz: f64,
    /// `hi_hz - lo_hz`, Hz.
    pub bandwidth_hz: f64,
    /// `bandwidth_hz / (2 f_peak)`, dimensionless (0.02 = 2 %).
    pub damping_ratio: f64,
}

/// Half-power bandwidth of `peak` in `spec`, if the resolution allows.
///
/// Returns `None` when a half-power point is not reached before the end of the
/// spectrum, when the peak sits on its band's edge, or when the bandwidth is
/// narrower than `min_resolution_multiple` times the spectrum's resolution
/// (the window's own half-power width, or the bin spacing when that is larger
/// or unknown) or than three bins.
pub fn half_power_damping(
    spec: &Spectrum,
    peak: &Peak,
    min_resolution_multiple: f64,
) -> Option<HalfPower> {
    if peak.at_band_edge || peak.bin_psd.is_nan() || peak.bin_psd <= 0.0 || peak.index >= spec.len()
    {
        return None;
    }
    let half = 0.5 * peak.bin_psd;
    let p = &spec.density;
    let f = &spec.freq_hz;
    // Walk outwards to the first bin at or below half power on each side.
    let below = (0..peak.index).rev().find(|&k| p[k] <= half)?;
    let above = (peak.index + 1..spec.len()).find(|&k| p[k] <= half)?;
    let cross = |a: usize, b: usize| f[a] + (half - p[a]) / (p[b] - p[a]) * (f[b] - f[a]);
    let lo_hz = cross(below, below + 1);
    let hi_hz = cross(above - 1, above);
    let bandwidth_hz = hi_hz - lo_hz;
    let df_hz = spec.df_hz();
    let resolution_hz = if spec.resolution_hz.is_finite() && spec.resolution_hz > 0.0 {
        spec.resolution_hz.max(df_hz)
    } else {
        df_hz
    };
    let needed_hz = (min_resolution_multiple * resolution_hz).max(3.0 * df_hz);
    if bandwidth_hz.is_nan()
        || bandwidth_hz < needed_hz
        || peak.freq_hz.is_nan()
        || peak.freq_hz <= 0.0
    {
        return None;
    }
    Some(HalfPower {
        lo_hz,
        hi_hz,
        bandwidth_hz,
        damping_ratio: bandwidth_hz / (2.0 * peak.freq_hz),
    })
}
