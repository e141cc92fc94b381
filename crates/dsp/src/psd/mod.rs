//! One-sided power spectral densities scaled exactly like `scipy.signal`.
//!
//! Density scaling: `P[k] = c_k |X[k]|^2 / (fs * sum(w^2))` with `c_k = 2`
//! for every bin except DC and (even `nfft`) Nyquist, which have no negative
//! frequency twin; units are (signal units)^2 / Hz.

mod engine;
mod window;

pub use engine::PsdEngine;
pub use window::{Detrend, Window};

use serde::{Deserialize, Serialize};

use crate::error::{DspError, Result};

/// A one-sided density on the uniform grid `freq_hz[k] = k * fs / nfft`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Spectrum {
    /// Bin frequencies, Hz.
    pub freq_hz: Vec<f64>,
    /// Power spectral density, (units)^2/Hz.
    pub density: Vec<f64>,
    /// Half-power (-3 dB) width of the window's main lobe, Hz: the narrowest
    /// peak the estimate can resolve, whatever the zero padding. A measured
    /// half-power bandwidth near this value is the window's, not the system's.
    pub resolution_hz: f64,
}

impl Spectrum {
    /// Bin spacing `fs / nfft` in Hz; NaN for a spectrum of fewer than two bins.
    pub fn df_hz(&self) -> f64 {
        match self.freq_hz.as_slice() {
            [f0, f1, ..] => f1 - f0,
            _ => f64::NAN,
        }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.density.len()
    }

    /// Whether the spectrum holds no bin.
    pub fn is_empty(&self) -> bool {
        self.density.is_empty()
    }
}

/// How the FFT length follows from the segment length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NfftPolicy {
    /// `nfft` equals the segment length (scipy `nfft=None`).
    #[default]
    Length,
    /// Zero-pad to the next power of two (the whole-crossing periodogram of the
    /// drive-by literature); a length that already is one is kept.
    NextPowerOfTwo,
    /// A fixed length; it must not be shorter than the segment.
    Fixed(usize),
}

impl NfftPolicy {
    /// FFT length for a segment of `segment` samples.
    pub fn resolve(self, segment: usize) -> Result<usize> {
        match self {
            NfftPolicy::Length => Ok(segment),
            NfftPolicy::NextPowerOfTwo => Ok(segment.next_power_of_two()),
            NfftPolicy::Fixed(nfft) if nfft >= segment => Ok(nfft),
            NfftPolicy::Fixed(nfft) => Err(DspError::NfftTooSmall { nfft, segment }),
        }
    }
}

/// Options of [`periodogram`]; defaults are scipy's (boxcar, constant, nfft = len).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PeriodogramOptions {
    /// Taper over the whole record.
    pub window: Window,
    /// Trend removed before windowing.
    pub detrend: Detrend,
    /// FFT length rule.
    pub nfft: NfftPolicy,
}

impl PeriodogramOptions {
    /// The paper's convention (REFERENCE.md section 3): an FFT of the whole
    /// crossing window with no taper, zero-padded to the next power of two, so
    /// that bins sit at multiples of `fs / 2^m`. The paper does not state a
    /// detrend; the mean is removed here so that a residual offset cannot leak
    /// into the first bins, which at 1 m/s lie close to the bridge frequency.
    pub fn paper() -> Self {
        Self {
            window: Window::Rectangular,
            detrend: Detrend::Constant,
            nfft: NfftPolicy::NextPowerOfTwo,
        }
    }
}

/// Options of [`welch`]; defaults are scipy's (Hann, 256, half overlap, constant).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WelchOptions {
    /// Taper applied to each segment.
    pub window: Window,
    /// Segment length in samples.
    pub nperseg: usize,
    /// Overlap in samples; `None` means `nperseg / 2` as in scipy.
    pub noverlap: Option<usize>,
    /// FFT length rule, relative to `nperseg`.
    pub nfft: NfftPolicy,
    /// Trend removed from each segment.
    pub detrend: Detrend,
}

impl Default for WelchOptions {
    fn default() -> Self {
        Self {
            window: Window::Hann,
            nperseg: 256,
            noverlap: None,
            nfft: NfftPolicy::Length,
            detrend: Detrend::Constant,
        }
    }
}

/// Periodogram of `x`, matching `scipy.signal.periodogram(x, fs, window,
/// nfft, detrend, return_onesided=True, scaling='density')`.
///
/// Builds a throw-away [`PsdEngine`]; keep an engine when computing many spectra.
pub fn periodogram(x: &[f64], fs_hz: f64, options: &PeriodogramOptions) -> Result<Spectrum> {
    PsdEngine::new().periodogram(x, fs_hz, options)
}

/// Welch average of modified periodograms, matching `scipy.signal.welch(x, fs,
/// window, nperseg, noverlap, nfft, detrend, scaling='density', average='mean')`.
///
/// Unlike scipy, which silently shrinks `nperseg` to the signal length, a
/// signal shorter than `nperseg` is an error here.
pub fn welch(x: &[f64], fs_hz: f64, options: &WelchOptions) -> Result<Spectrum> {
    PsdEngine::new().welch(x, fs_hz, options)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_is_fs_over_next_power_of_two() {
        // A 15 m crossing at 1 m/s is 15 000 samples at 1 kHz: bins at
        // multiples of 1000/16384 Hz, as in the paper's Table 3.
        let x: Vec<f64> = (0..15_000).map(|k| (k as f64 * 0.0355).sin()).collect();
        let spec = periodogram(&x, 1000.0, &PeriodogramOptions::paper()).expect("valid");
        assert_eq!(spec.len(), 16_384 / 2 + 1);
        assert!((spec.df_hz() - 1000.0 / 16_384.0).abs() < 1e-15);
        assert!((spec.resolution_hz - 0.8859 * 1000.0 / 15_000.0).abs() < 1e-12);
        assert_eq!(NfftPolicy::NextPowerOfTwo.resolve(1024), Ok(1024));
        assert_eq!(NfftPolicy::NextPowerOfTwo.resolve(1025), Ok(2048));
    }
}
