//! The paper's signal chain on one simulated crossing: the analysis window (the rear sensor
//! axle's time on the deck, so the difference covers every deck point once), the speed-derived
//! lag alignment, the whole-window zero-padded periodogram, and the peak near the bridge
//! frequency. This is the paper's method, which the claims are judged by; it is not what the
//! processor ships (crate::shipped runs that on the same crossings, and the report sets its
//! indicator beside the paper's).

use anyhow::{Context, Result, bail};
use driveby_dsp::align::align_constant_speed;
use driveby_dsp::indicators::{Band, band_power, find_peak};
use driveby_dsp::psd::{PeriodogramOptions, Spectrum, periodogram};
use driveby_vbi::Crossing;
use serde::Serialize;

/// Highest frequency kept in stored spectra, Hz.
pub const KEEP_UP_TO_HZ: f64 = 25.0;
/// The peak is searched within this fraction either side of the bridge's first frequency...
pub const BAND_HALF_FRACTION: f64 = 0.15;
/// ...or within this many bins either side, whichever is wider, so the band always holds at
/// least two bins: on the 10 m span at 20 m/s (500 samples, bins 1.95 Hz apart) the 15 % band
/// around f1 = 8.48 Hz holds a single bin, and a "peak" of one bin is no search at all. Not
/// wider: at 15 m a third bin (6.84 Hz) is the upper skirt of the vehicles' wheel hop, where
/// the quarter pair's "peak" then sits on the band's edge, a slope rather than the bridge.
pub const MIN_BAND_HALF_BINS: f64 = 1.0;
/// The wider band reported beside it for the quarter pair, to show what a wide band catches.
pub const WIDE_BAND_HALF_FRACTION: f64 = 0.3;

/// The peak of one spectrum near the bridge frequency.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PeakReading {
    /// Highest bin density in the band, (m/s^2)^2/Hz: the paper's "peak PSD".
    pub peak_psd: f64,
    /// Frequency of that bin, Hz (the paper reads peak frequencies off the bin grid).
    pub peak_freq_hz: f64,
    /// Parabolically interpolated peak frequency, Hz.
    pub peak_freq_interp_hz: f64,
    /// Power in the band, (m/s^2)^2.
    pub band_power: f64,
    /// Highest density over 0.5 .. 25 Hz, (m/s^2)^2/Hz: what dominates the whole spectrum.
    pub global_max_psd: f64,
    /// Frequency of that highest bin, Hz.
    pub global_max_freq_hz: f64,
    /// Bin spacing, Hz.
    pub df_hz: f64,
}

/// A stored spectrum (bins up to [`KEEP_UP_TO_HZ`]).
#[derive(Debug, Clone, Serialize)]
pub struct KeptSpectrum {
    pub freq_hz: Vec<f64>,
    pub psd: Vec<f64>,
}

impl KeptSpectrum {
    /// Highest bin within `half_fraction` of `f1_hz`: (frequency, density).
    pub fn peak_near(&self, f1_hz: f64, half_fraction: f64) -> Option<(f64, f64)> {
        let (lo, hi) = ((1.0 - half_fraction) * f1_hz, (1.0 + half_fraction) * f1_hz);
        self.freq_hz
            .iter()
            .zip(&self.psd)
            .filter(|(f, _)| (lo..=hi).contains(*f))
            .map(|(f, p)| (*f, *p))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The bins of `spec` up to [`KEEP_UP_TO_HZ`].
    pub fn of(spec: &Spectrum) -> Self {
        let n = spec
            .freq_hz
            .iter()
            .take_while(|&&f| f <= KEEP_UP_TO_HZ)
            .count();
        Self {
            freq_hz: spec.freq_hz[..n].to_vec(),
            psd: spec.density[..n].to_vec(),
        }
    }
}

/// Sample ranges where an axle at `offset_m` behind the front axle is on the deck.
pub fn on_deck(crossing: &Crossing, offset_m: f64) -> Result<std::ops::Range<usize>> {
    let span = crossing.span_m;
    let first = crossing
        .x_front_m
        .iter()
        .position(|&x| x - offset_m >= 0.0)
        .context("the axle never reaches the bridge")?;
    let last = crossing
        .x_front_m
        .iter()
        .rposition(|&x| x - offset_m <= span)
        .context("the record starts past the bridge")?;
    if last <= first + 8 {
        bail!("the axle is on the deck for fewer than 8 samples");
    }
    Ok(first..last + 1)
}

/// Band searched for the bridge peak in a spectrum of bin spacing `df_hz`: f1 +/-
/// [`BAND_HALF_FRACTION`], widened to at least [`MIN_BAND_HALF_BINS`] bins either side.
pub fn band_for(f1_hz: f64, df_hz: f64) -> Result<Band> {
    let half_hz = (BAND_HALF_FRACTION * f1_hz).max(MIN_BAND_HALF_BINS * df_hz);
    Band::new(f1_hz - half_hz, f1_hz + half_hz).context("building the peak band")
}

/// The paper's PSD of one windowed signal.
pub fn spectrum(x: &[f64], fs_hz: f64) -> Result<Spectrum> {
    periodogram(x, fs_hz, &PeriodogramOptions::paper()).context("periodogram")
}

/// Reads the peak of `spec` in `band`.
pub fn read_peak(spec: &Spectrum, band: Band) -> Result<PeakReading> {
    let peak = find_peak(spec, band).context("peak search")?;
    let (global_max_freq_hz, global_max_psd) = spec
        .freq_hz
        .iter()
        .zip(&spec.density)
        .filter(|(f, _)| (0.5..=KEEP_UP_TO_HZ).contains(*f))
        .fold(
            (0.0, 0.0),
            |best, (&f, &d)| if d > best.1 { (f, d) } else { best },
        );
    Ok(PeakReading {
        peak_psd: peak.bin_psd,
        peak_freq_hz: peak.bin_freq_hz,
        peak_freq_interp_hz: peak.freq_hz,
        band_power: band_power(spec, band).context("band power")?,
        global_max_psd,
        global_max_freq_hz,
        df_hz: spec.df_hz(),
    })
}

/// Inputs of the chain for one crossing's two sensor axles.
pub struct SensorPair<'a> {
    pub front: &'a [f64],
    pub rear: &'a [f64],
    pub spacing_m: f64,
    pub speed_mps: f64,
    pub fs_hz: f64,
    /// The rear axle's time on the deck: the window of the difference.
    pub window: std::ops::Range<usize>,
}

impl SensorPair<'_> {
    /// `rear(t) - front(t - d / v)` over the window.
    pub fn difference(&self) -> Result<Vec<f64>> {
        let aligned = align_constant_speed(
            self.front,
            self.rear,
            self.fs_hz,
            self.spacing_m,
            self.speed_mps,
        )
        .context("aligning the sensor axles")?;
        let valid = aligned.valid_range();
        if self.window.start < valid.start || self.window.end > valid.end {
            bail!(
                "the analysis window {:?} is not inside the aligned range {:?}",
                self.window,
                valid
            );
        }
        let lo = self.window.start - aligned.first_valid;
        let hi = self.window.end - aligned.first_valid;
        Ok(aligned.diff[lo..hi].to_vec())
    }
}
