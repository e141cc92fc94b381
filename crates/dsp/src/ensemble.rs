//! Many crossings of one bridge, read together: the mean of their spectra (on one grid), and a
//! peak frequency finer than one crossing's bin.
//!
//! One 0.75 s crossing at 20 m/s resolves about 1.2 Hz, so the paper cannot see a 2 % drop of
//! a 5.65 Hz mode. Zero padding interpolates each spectrum without adding resolution, but the
//! *location* of a peak on a finely interpolated, averaged spectrum is a smooth function of the
//! bridge frequency: its noise falls as crossings are added while its bias (window, speed
//! filter) is common to the baseline and the current state and cancels in a change.

use serde::{Deserialize, Serialize};

use crate::error::{DspError, Result};
use crate::indicators::Band;
use crate::psd::Spectrum;

/// A peak located between bins.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FinePeak {
    /// Index of the highest bin in the band.
    pub index: usize,
    /// Interpolated peak frequency, Hz.
    pub freq_hz: f64,
    /// Interpolated peak density.
    pub psd: f64,
    /// The highest bin is the band's first or last (the peak may lie outside).
    pub at_band_edge: bool,
}

/// Element-wise mean of equally long density vectors (one per crossing).
pub fn mean_density(densities: &[&[f64]]) -> Result<Vec<f64>> {
    let first = densities
        .first()
        .ok_or(DspError::Empty { what: "densities" })?;
    let mut out = vec![0.0; first.len()];
    for d in densities {
        if d.len() != out.len() {
            return Err(DspError::LengthMismatch {
                what: "densities",
                expected: out.len(),
                found: d.len(),
            });
        }
        for (o, v) in out.iter_mut().zip(d.iter()) {
            *o += v;
        }
    }
    let n = densities.len() as f64;
    out.iter_mut().for_each(|o| *o /= n);
    Ok(out)
}

/// Mean of spectra on one grid (same bins, same sampling rate and FFT length).
///
/// The resolution of the mean is the coarsest of its members'.
pub fn mean_spectrum(spectra: &[Spectrum]) -> Result<Spectrum> {
    let first = spectra.first().ok_or(DspError::Empty { what: "spectra" })?;
    let df = first.df_hz();
    for s in spectra {
        let same_grid = s.freq_hz.len() == first.freq_hz.len()
            && s.density.len() == first.freq_hz.len()
            && s.freq_hz.first() == first.freq_hz.first()
            && (s.df_hz() - df).abs() <= 1e-9 * df.abs();
        if !same_grid {
            return Err(DspError::LengthMismatch {
                what: "spectra (grid)",
                expected: first.freq_hz.len(),
                found: s.freq_hz.len(),
            });
        }
    }
    let refs: Vec<&[f64]> = spectra.iter().map(|s| s.density.as_slice()).collect();
    let density = mean_density(&refs)?;
    let resolution_hz = spectra.iter().map(|s| s.resolution_hz).fold(0.0, f64::max);
    Ok(Spectrum {
        freq_hz: first.freq_hz.clone(),
        density,
        resolution_hz,
    })
}

/// The highest bin of `spec` in `band`, refined by a parabola through the logarithms of it and
/// its neighbours (a Gaussian fit: exact for a Gaussian-shaped peak, and for a finely
/// zero-padded main lobe much closer than a parabola through the linear densities).
///
/// Falls back to the linear parabola where a neighbour is zero.
pub fn fine_peak(spec: &Spectrum, band: Band) -> Result<FinePeak> {
    let range = band.bins(spec)?;
    let d = &spec.density;
    let mut index = range.start;
    for k in range.clone() {
        if d[k] > d[index] {
            index = k;
        }
    }
    let (mut offset, mut psd) = (0.0, d[index]);
    if index > 0 && index + 1 < d.len() {
        let (ym, y0, yp) = (d[index - 1], d[index], d[index + 1]);
        if ym > 0.0 && y0 > 0.0 && yp > 0.0 {
            let (lm, l0, lp) = (ym.ln(), y0.ln(), yp.ln());
            let curvature = lm - 2.0 * l0 + lp;
            if curvature < 0.0 {
                offset = (0.5 * (lm - lp) / curvature).clamp(-0.5, 0.5);
                psd = (l0 - 0.25 * (lm - lp) * offset).exp();
            }
        } else {
            let curvature = ym - 2.0 * y0 + yp;
            if curvature < 0.0 {
                offset = (0.5 * (ym - yp) / curvature).clamp(-0.5, 0.5);
                psd = y0 - 0.25 * (ym - yp) * offset;
            }
        }
    }
    Ok(FinePeak {
        index,
        freq_hz: spec.freq_hz[index] + offset * spec.df_hz(),
        psd,
        at_band_edge: index == range.start || index + 1 == range.end,
    })
}

/// The FFT length (a power of two, at least `len`) whose bin spacing is at most `max_df_hz`.
pub fn padded_nfft(len: usize, fs_hz: f64, max_df_hz: f64) -> Result<usize> {
    if !(max_df_hz.is_finite() && max_df_hz > 0.0) {
        return Err(DspError::InvalidParameter {
            what: "max_df_hz",
            value: max_df_hz,
            reason: "must be positive and finite",
        });
    }
    if !(fs_hz.is_finite() && fs_hz > 0.0) {
        return Err(DspError::InvalidParameter {
            what: "fs_hz",
            value: fs_hz,
            reason: "must be positive and finite",
        });
    }
    let needed = (fs_hz / max_df_hz).ceil() as usize;
    Ok(needed.max(len).max(2).next_power_of_two())
}
