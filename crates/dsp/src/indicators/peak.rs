//! Frequency bands on a spectrum, the peak inside one, and the power it holds.

use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::error::{DspError, Result, check_finite};
use crate::psd::Spectrum;

/// A closed frequency band `[lo_hz, hi_hz]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Band {
    /// Lower edge, Hz.
    pub lo_hz: f64,
    /// Upper edge, Hz.
    pub hi_hz: f64,
}

impl Band {
    /// A band with `0 <= lo_hz < hi_hz`, both finite.
    pub fn new(lo_hz: f64, hi_hz: f64) -> Result<Self> {
        if !(lo_hz.is_finite() && lo_hz >= 0.0) {
            return Err(DspError::InvalidParameter {
                what: "lo_hz",
                value: lo_hz,
                reason: "must be finite and >= 0",
            });
        }
        if !(hi_hz.is_finite() && hi_hz > lo_hz) {
            return Err(DspError::InvalidParameter {
                what: "hi_hz",
                value: hi_hz,
                reason: "must be finite and above lo_hz",
            });
        }
        Ok(Self { lo_hz, hi_hz })
    }

    /// `centre_hz ± half_width_hz`, the lower edge clipped at 0 Hz.
    pub fn around(centre_hz: f64, half_width_hz: f64) -> Result<Self> {
        crate::error::check_positive("centre_hz", centre_hz)?;
        crate::error::check_positive("half_width_hz", half_width_hz)?;
        Self::new(
            (centre_hz - half_width_hz).max(0.0),
            centre_hz + half_width_hz,
        )
    }

    /// Whether `freq_hz` lies in the band (edges included).
    pub fn contains(&self, freq_hz: f64) -> bool {
        freq_hz >= self.lo_hz && freq_hz <= self.hi_hz
    }

    /// Indices of the bins of `spec` whose frequency lies in the band.
    pub fn bins(&self, spec: &Spectrum) -> Result<Range<usize>> {
        check_spectrum(spec)?;
        let start = spec.freq_hz.partition_point(|&f| f < self.lo_hz);
        let end = spec.freq_hz.partition_point(|&f| f <= self.hi_hz);
        if start >= end {
            return Err(DspError::EmptyBand {
                lo_hz: self.lo_hz,
                hi_hz: self.hi_hz,
            });
        }
        Ok(start..end)
    }
}

/// The highest bin of a band and its parabolic refinement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Index of the highest bin in the band.
    pub index: usize,
    /// That bin's frequency, Hz.
    pub bin_freq_hz: f64,
    /// That bin's density: the "peak PSD" of the drive-by literature.
    pub bin_psd: f64,
    /// Vertex of the parabola through the bin and its two neighbours, Hz.
    pub freq_hz: f64,
    /// Density at the vertex.
    pub psd: f64,
    /// The highest bin is the band's first or last: the band may cut a slope
    /// rather than hold a true maximum.
    pub at_band_edge: bool,
    /// Stricter: the highest bin is on the band's edge and its neighbour outside
    /// the band is at least as high, so the band holds no maximum of the
    /// spectrum (a resonance beyond the edge, or the flank of one). An edge bin
    /// that is itself a local maximum is not: on a short record a band holds
    /// only a few bins, and a true peak often falls on an edge one.
    pub cuts_slope: bool,
}

/// Finds the highest bin of `spec` inside `band` and refines it.
///
/// The refinement fits a parabola to the linear densities of the bin and its
/// neighbours (taken from the whole spectrum, so a band edge does not hide
/// them) and keeps the vertex within half a bin; on the spectrum's first or
/// last bin no refinement is possible and the bin itself is returned.
pub fn find_peak(spec: &Spectrum, band: Band) -> Result<Peak> {
    let range = band.bins(spec)?;
    let mut index = range.start;
    for k in range.clone() {
        if spec.density[k] > spec.density[index] {
            index = k;
        }
    }
    let y0 = spec.density[index];
    let (mut offset, mut psd) = (0.0, y0);
    if index > 0 && index + 1 < spec.len() {
        let (ym, yp) = (spec.density[index - 1], spec.density[index + 1]);
        let curvature = ym - 2.0 * y0 + yp;
        if curvature < 0.0 {
            offset = (0.5 * (ym - yp) / curvature).clamp(-0.5, 0.5);
            psd = y0 - 0.25 * (ym - yp) * offset;
        }
    }
    let df_hz = spec.df_hz();
    let beyond = if index == range.start {
        index.checked_sub(1)
    } else if index + 1 == range.end {
        Some(index + 1)
    } else {
        None
    };
    let cuts_slope = beyond
        .and_then(|k| spec.density.get(k))
        .is_some_and(|&d| d >= y0);
    Ok(Peak {
        index,
        bin_freq_hz: spec.freq_hz[index],
        bin_psd: y0,
        freq_hz: spec.freq_hz[index] + offset * df_hz,
        psd,
        at_band_edge: index == range.start || index + 1 == range.end,
        cuts_slope,
    })
}

/// Power in `band`: the rectangle-rule integral `sum P[k] * df` over the bins
/// whose centre lies in the band, in (signal units)^2.
///
/// Zero padding does not change it: the padded bins interpolate the same
/// spectrum, and the sum of `P * df` over all bins stays the mean square.
pub fn band_power(spec: &Spectrum, band: Band) -> Result<f64> {
    let range = band.bins(spec)?;
    Ok(spec.density[range].iter().sum::<f64>() * spec.df_hz())
}

/// Rejects spectra that cannot have come from this crate's PSD functions:
/// unequal lengths, fewer than two bins, a non-increasing uniform grid or
/// non-finite values (a deserialised spectrum is external input).
pub(crate) fn check_spectrum(spec: &Spectrum) -> Result<()> {
    if spec.freq_hz.len() != spec.density.len() {
        return Err(DspError::LengthMismatch {
            what: "spectrum density",
            expected: spec.freq_hz.len(),
            found: spec.density.len(),
        });
    }
    if spec.len() < 2 {
        return Err(DspError::TooShort {
            what: "spectrum",
            needed: 2,
            found: spec.len(),
        });
    }
    check_finite("spectrum freq_hz", &spec.freq_hz)?;
    check_finite("spectrum density", &spec.density)?;
    crate::error::check_positive("spectrum df_hz", spec.df_hz())
}
