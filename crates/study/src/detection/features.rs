//! What one simulated crossing leaves for the indicators: the processor's own reading of it
//! ([`Shipped`], through crate::shipped: the damping indicator the trailer computes, with the
//! shipped band), and for the research indicators that are not shipped, the study's own chain
//! (its own band, [`RESEARCH_BAND_HALF_FRACTION`]): the paper's scalars (peak PSD and its bin
//! frequency, band powers) and, on one fine zero-padded grid shared by all crossings of a
//! bridge, the band of four spectra (rectangular and Hann periodograms and Welch of the axle
//! difference, and the periodogram of the contact-point difference) so that sets of crossings
//! can be averaged later without simulating again.

use std::ops::Range;

use anyhow::{Context as _, Result, bail};
use driveby_dsp::align::align_constant_speed;
use driveby_dsp::contact::{ContactOptions, HalfCar, contact_accelerations};
use driveby_dsp::ensemble::{fine_peak, padded_nfft};
use driveby_dsp::excitation::{
    ModeOne, MovingLoads, fit_damping_to_prediction, predicted_difference,
};
use driveby_dsp::indicators::{Band, band_power, find_peak};
use driveby_dsp::psd::{
    Detrend, NfftPolicy, PeriodogramOptions, PsdEngine, Spectrum, WelchOptions, Window,
};
use driveby_process::damping::DampingIndicator;
use driveby_vbi::Crossing;

use crate::shipped::ShippedDesign;

use super::cases::{HEADLINE_STATE, STATES};

/// Bin spacing of the fine grid at most this, Hz.
pub const FINE_DF_HZ: f64 = 0.125;
/// The research indicators' peak band: the intact first frequency plus or minus this fraction.
/// The shipped indicator does not use it: the processor chooses its own band.
pub const RESEARCH_BAND_HALF_FRACTION: f64 = 0.15;
/// Stored band of the fine spectra: the intact first frequency plus or minus this fraction.
pub const STORED_HALF_FRACTION: f64 = 0.3;

/// The fine grid's stored bins.
#[derive(Debug, Clone, Copy)]
pub struct Grid {
    pub fs_hz: f64,
    pub nfft: usize,
    pub first_bin: usize,
    pub bins: usize,
}

impl Grid {
    /// The grid for a bridge of first frequency `f1_hz`.
    pub fn new(fs_hz: f64, f1_hz: f64) -> Result<Self> {
        let nfft = padded_nfft(2, fs_hz, FINE_DF_HZ).context("fine FFT length")?;
        let df = fs_hz / nfft as f64;
        let first_bin = ((1.0 - STORED_HALF_FRACTION) * f1_hz / df).floor() as usize;
        let last = ((1.0 + STORED_HALF_FRACTION) * f1_hz / df).ceil() as usize;
        Ok(Self {
            fs_hz,
            nfft,
            first_bin,
            bins: last + 1 - first_bin,
        })
    }

    pub fn df_hz(&self) -> f64 {
        self.fs_hz / self.nfft as f64
    }

    /// A spectrum on the stored bins.
    pub fn spectrum(&self, density: Vec<f64>, resolution_hz: f64) -> Spectrum {
        let df = self.df_hz();
        Spectrum {
            freq_hz: (0..self.bins)
                .map(|k| (self.first_bin + k) as f64 * df)
                .collect(),
            density,
            resolution_hz,
        }
    }

    fn cut(&self, spec: &Spectrum) -> Result<Vec<f64>> {
        spec.density
            .get(self.first_bin..self.first_bin + self.bins)
            .map(<[f64]>::to_vec)
            .context("fine spectrum shorter than the stored band")
    }
}

/// Everything the extraction needs that is fixed for one bridge and trailer.
#[derive(Debug, Clone)]
pub struct Setup {
    pub grid: Grid,
    pub f1_hz: f64,
    pub band: Band,
    /// Indices of the front and rear sensor axles among the crossing's axles.
    pub sensors: [usize; 2],
    /// Distance between the sensor axles, m.
    pub spacing_m: f64,
    /// The trailer as its data sheet gives it (nominal, not the drifted truth).
    pub car: HalfCar,
    /// The bridge's first mode (intact frequency, assumed 2 % damping) and the vehicle's
    /// nominal axle loads, for the predicted excitation at each crossing's speed.
    pub mode: ModeOne,
    pub loads: MovingLoads,
    /// What the processor would be configured with for this bridge and trailer.
    pub design: ShippedDesign,
}

impl Setup {
    pub fn band_for(f1_hz: f64) -> Result<Band> {
        Band::new(
            (1.0 - RESEARCH_BAND_HALF_FRACTION) * f1_hz,
            (1.0 + RESEARCH_BAND_HALF_FRACTION) * f1_hz,
        )
        .context("peak band")
    }
}

/// The processor's reading of one crossing (crate::shipped::analyze).
#[derive(Debug, Clone)]
pub struct Shipped {
    /// The damping indicator the baselines would compare; `None` if the processor made none.
    pub indicator: Option<DampingIndicator>,
    /// The crossing's mean speed as the processor measured it, m/s.
    pub speed_mps: f64,
    /// Why the processor made no indicator (its report's error).
    pub refusal: Option<String>,
}

impl Shipped {
    /// `[value, speed, expected fall]` as the processor's baseline and alarm take them.
    pub fn point(&self) -> Option<[f64; 3]> {
        self.indicator
            .map(|d| [d.value, self.speed_mps, d.expected_fall])
    }
}

/// One crossing, reduced.
#[derive(Debug, Clone)]
pub struct Features {
    /// The processor's own reading: what every "as shipped" number is made of.
    pub shipped: Shipped,
    pub speed_mps: f64,
    /// The paper's indicator: highest bin of the difference PSD in the band, (m/s^2)^2/Hz.
    pub peak_psd: f64,
    /// Frequency of that bin, Hz.
    pub peak_bin_hz: f64,
    /// Peak frequency from the fine rectangular spectrum, interpolated, Hz.
    pub fine_freq_hz: f64,
    /// Band power of the difference and of the rear axle alone, (m/s^2)^2.
    pub diff_band_power: f64,
    pub single_band_power: f64,
    /// The paper's peak read on the contact-point difference.
    pub contact_peak_psd: f64,
    /// The paper's peak of the moving-load prediction at this speed (excitation::).
    pub predicted_peak_psd: f64,
    /// ln(predicted peak at the baseline's damping / at the headline state's): how far the
    /// headline change lowers the excitation-normalised indicator at this speed, by the model
    /// (the processor's `expected_fall`).
    pub predicted_fall: f64,
    /// Band power of the moving-load prediction, (m/s^2)^2 (arbitrary scale).
    pub predicted_band_power: f64,
    /// The same with the crossing's true (drifted) axle loads: an oracle showing what knowing
    /// the payload would add.
    pub predicted_band_power_true_load: f64,
    /// Damping of the moving-load prediction fitted to the contact-point difference.
    pub fitted_damping: f64,
    /// Stored bins of the fine spectra.
    pub rect: Vec<f64>,
    pub hann: Vec<f64>,
    pub welch: Vec<f64>,
    pub contact: Vec<f64>,
    pub rect_resolution_hz: f64,
}

/// Samples where the axle `offset_m` behind the front one is on the deck.
fn on_deck(crossing: &Crossing, offset_m: f64) -> Result<Range<usize>> {
    let span = crossing.span_m;
    let first = crossing
        .x_front_m
        .iter()
        .position(|&x| x - offset_m >= 0.0)
        .context("the sensor axle never reaches the bridge")?;
    let last = crossing
        .x_front_m
        .iter()
        .rposition(|&x| x - offset_m <= span)
        .context("the record starts past the bridge")?;
    if last < first + 64 {
        bail!("the sensor axle is on the deck for fewer than 64 samples");
    }
    Ok(first..last + 1)
}

/// `rear(t) - front(t - d / v)` over `window`.
fn difference(
    front: &[f64],
    rear: &[f64],
    fs_hz: f64,
    spacing_m: f64,
    speed_mps: f64,
    window: &Range<usize>,
) -> Result<Vec<f64>> {
    let aligned = align_constant_speed(front, rear, fs_hz, spacing_m, speed_mps)
        .context("aligning the sensor axles")?;
    let valid = aligned.valid_range();
    if window.start < valid.start || window.end > valid.end {
        bail!("the deck window {window:?} is outside the aligned range {valid:?}");
    }
    let lo = window.start - aligned.first_valid;
    Ok(aligned.diff[lo..lo + window.len()].to_vec())
}

/// The paper's periodogram of the moving-load prediction at `speed_mps`, for the sensor axles
/// `sensor_offsets_m` behind the first axle.
pub fn predicted_spectrum(
    mode: &ModeOne,
    loads: &MovingLoads,
    speed_mps: f64,
    fs_hz: f64,
    sensor_offsets_m: [f64; 2],
    engine: &mut PsdEngine,
) -> Result<Spectrum> {
    let [front_m, rear_m] = sensor_offsets_m;
    let d = predicted_difference(mode, loads, speed_mps, fs_hz, front_m, rear_m)?;
    Ok(engine.periodogram(&d, fs_hz, &PeriodogramOptions::paper())?)
}

/// Reduces one crossing at constant `speed_mps`.
pub fn extract(
    crossing: &Crossing,
    speed_mps: f64,
    setup: &Setup,
    true_loads: &MovingLoads,
    engine: &mut PsdEngine,
) -> Result<Features> {
    let report = crate::shipped::analyze(crossing, &setup.design)?;
    let shipped = Shipped {
        indicator: report.damping,
        speed_mps: report.speed_mps,
        refusal: report.error.clone(),
    };
    let fs = crossing.fs_hz();
    let [i_f, i_r] = setup.sensors;
    let (front, rear) = match (crossing.axles.get(i_f), crossing.axles.get(i_r)) {
        (Some(f), Some(r)) => (&f.accel_mps2, &r.accel_mps2),
        _ => bail!("the crossing lacks the sensor axles"),
    };
    let offsets = &crossing.axle_offsets_m;
    let spacing_m = offsets[i_r] - offsets[i_f];
    let window = on_deck(crossing, offsets[i_r])?;
    let diff = difference(front, rear, fs, spacing_m, speed_mps, &window)?;

    let paper = engine
        .periodogram(&diff, fs, &PeriodogramOptions::paper())
        .context("paper periodogram")?;
    let peak = find_peak(&paper, setup.band).context("peak")?;
    let diff_band_power = band_power(&paper, setup.band).context("band power")?;
    let single = engine
        .periodogram(&rear[window.clone()], fs, &PeriodogramOptions::paper())
        .context("single-axle periodogram")?;
    let single_band_power = band_power(&single, setup.band).context("band power")?;

    let fine = |w: Window| PeriodogramOptions {
        window: w,
        detrend: Detrend::Constant,
        nfft: NfftPolicy::Fixed(setup.grid.nfft),
    };
    let rect_full = engine
        .periodogram(&diff, fs, &fine(Window::Rectangular))
        .context("fine periodogram")?;
    let hann_full = engine
        .periodogram(&diff, fs, &fine(Window::Hann))
        .context("fine Hann periodogram")?;
    let nperseg = diff.len() / 2;
    let welch_full = engine
        .welch(
            &diff,
            fs,
            &WelchOptions {
                window: Window::Hann,
                nperseg,
                noverlap: Some(nperseg / 2),
                nfft: NfftPolicy::Fixed(setup.grid.nfft),
                detrend: Detrend::Constant,
            },
        )
        .context("Welch")?;

    let contact = contact_accelerations(front, rear, fs, &setup.car, &ContactOptions::default())
        .context("contact-point response")?;
    let cdiff = difference(
        &contact.front_mps2,
        &contact.rear_mps2,
        fs,
        spacing_m,
        speed_mps,
        &window,
    )?;
    let cpaper = engine
        .periodogram(&cdiff, fs, &PeriodogramOptions::paper())
        .context("contact periodogram")?;
    let contact_peak = find_peak(&cpaper, setup.band).context("contact peak")?;
    let contact_full = engine
        .periodogram(&cdiff, fs, &fine(Window::Rectangular))
        .context("fine contact periodogram")?;

    let sensor_offsets_m = [offsets[i_f] - offsets[0], offsets[i_r] - offsets[0]];
    let mut predicted_spectrum = |mode: &ModeOne, loads: &MovingLoads| {
        predicted_spectrum(mode, loads, speed_mps, fs, sensor_offsets_m, engine)
    };
    let ppaper = predicted_spectrum(&setup.mode, &setup.loads).context("predicted excitation")?;
    let predicted_peak_psd = find_peak(&ppaper, setup.band)
        .context("predicted peak")?
        .bin_psd;
    let predicted_band_power = band_power(&ppaper, setup.band).context("predicted band power")?;
    let changed_mode = ModeOne {
        damping_ratio: STATES[HEADLINE_STATE].damping_percent / 100.0,
        ..setup.mode
    };
    let changed = predicted_spectrum(&changed_mode, &setup.loads)
        .context("predicted excitation at the changed damping")?;
    let changed_peak_psd = find_peak(&changed, setup.band)
        .context("changed-damping peak")?
        .bin_psd;
    let opaper =
        predicted_spectrum(&setup.mode, true_loads).context("predicted excitation, true loads")?;
    let predicted_band_power_true_load = band_power(&opaper, setup.band).context("band power")?;
    let xi_grid: Vec<f64> = (0..24).map(|k| 0.004 * 1.15f64.powi(k)).collect();
    let fitted_damping = fit_damping_to_prediction(
        &cdiff,
        &setup.mode,
        &setup.loads,
        speed_mps,
        fs,
        sensor_offsets_m,
        (
            (1.0 - STORED_HALF_FRACTION) * setup.f1_hz,
            (1.0 + STORED_HALF_FRACTION) * setup.f1_hz,
        ),
        &xi_grid,
    )
    .map_or(f64::NAN, |f| f.damping_ratio);
    let rect = setup.grid.cut(&rect_full)?;
    let fine_spec = setup.grid.spectrum(rect.clone(), rect_full.resolution_hz);
    let fine_freq_hz = fine_peak(&fine_spec, setup.band)
        .context("fine peak")?
        .freq_hz;
    Ok(Features {
        shipped,
        speed_mps,
        peak_psd: peak.bin_psd,
        peak_bin_hz: peak.bin_freq_hz,
        fine_freq_hz,
        diff_band_power,
        single_band_power,
        contact_peak_psd: contact_peak.bin_psd,
        predicted_peak_psd,
        predicted_fall: (predicted_peak_psd / changed_peak_psd).ln(),
        predicted_band_power,
        predicted_band_power_true_load,
        fitted_damping,
        rect,
        hann: setup.grid.cut(&hann_full)?,
        welch: setup.grid.cut(&welch_full)?,
        contact: setup.grid.cut(&contact_full)?,
        rect_resolution_hz: rect_full.resolution_hz,
    })
}
