//! The indicators compared, each with the change statistic it is judged by: a number computed
//! from a set of baseline crossings and a set of current crossings, larger when the current set
//! looks more like the damage it targets (damping up, or frequency down).
//!
//! Two kinds: per-crossing indicators (one value per crossing; the statistic compares the two
//! sets' means, or a speed-compensated residual), and ensemble indicators (the set's spectra
//! are averaged first and the indicator is read once per set).
//!
//! These are research indicators: every one, the `excitation_norm_*` family included, is read
//! on the study's own chain and band (super::features, RESEARCH_BAND_HALF_FRACTION), so they can
//! be compared on equal terms. The shipped processor's indicator and alarm are not among them:
//! super::deployed runs those on the processor's own readings (crate::shipped).

use driveby_dsp::ensemble::{fine_peak, mean_density};
use driveby_dsp::indicators::find_peak;
use driveby_dsp::indicators::half_power_damping;
use driveby_dsp::modal_fit::{FitOptions, fit_mode};
use driveby_dsp::normalise::{
    sensitivity_weighted_change, spacing_gain, speed_compensated_change, speed_matched_change,
    speed_weighted_change,
};
use driveby_dsp::psd::Spectrum;
use serde::Serialize;

use super::features::{Features, Setup};

/// The excitation-normalised indicator `ln(peak / predicted peak)` and the speed of each crossing.
fn excitation_points(xs: &[&Features]) -> [Vec<f64>; 2] {
    [
        xs.iter()
            .map(|x| (x.peak_psd / x.predicted_peak_psd).ln())
            .collect(),
        xs.iter().map(|x| x.speed_mps).collect(),
    ]
}

/// Crossings a baseline needs before the speed line's slope is used.
pub const MIN_FOR_SLOPE: usize = 5;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Indicator {
    PaperPeakPsd,
    LogPeakPsd,
    SpeedCompPeakPsd,
    SpeedCompPeakPsdT,
    SpeedMatchedPeakPsd,
    ExcitationNormPeakPsd,
    ExcitationNormSpeedMatched,
    ExcitationNormSpeedWeighted,
    ExcitationNormSensitivityWeighted,
    ExcitationNormBandPower,
    ExcitationNormBandPowerMedian,
    ExcitationNormKnownLoad,
    PredictionFitDamping,
    GainNormPeakPsd,
    BandPowerRatio,
    ContactPeakPsd,
    ContactSpeedComp,
    ContactSpeedMatched,
    EnsembleRectPeak,
    EnsembleHannPeak,
    EnsembleWelchPeak,
    EnsembleContactPeak,
    EnsembleFitDamping,
    EnsembleHalfPower,
    PaperPeakFreq,
    FineFreqMean,
    SpeedMatchedFreq,
    EnsembleRectFreq,
    EnsembleHannFreq,
}

/// What an indicator is meant to detect.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    DampingUp,
    FrequencyDown,
}

impl Indicator {
    pub const ALL: [Self; 29] = [
        Self::PaperPeakPsd,
        Self::LogPeakPsd,
        Self::SpeedCompPeakPsd,
        Self::SpeedCompPeakPsdT,
        Self::SpeedMatchedPeakPsd,
        Self::ExcitationNormPeakPsd,
        Self::ExcitationNormSpeedMatched,
        Self::ExcitationNormSpeedWeighted,
        Self::ExcitationNormSensitivityWeighted,
        Self::ExcitationNormBandPower,
        Self::ExcitationNormBandPowerMedian,
        Self::ExcitationNormKnownLoad,
        Self::PredictionFitDamping,
        Self::GainNormPeakPsd,
        Self::BandPowerRatio,
        Self::ContactPeakPsd,
        Self::ContactSpeedComp,
        Self::ContactSpeedMatched,
        Self::EnsembleRectPeak,
        Self::EnsembleHannPeak,
        Self::EnsembleWelchPeak,
        Self::EnsembleContactPeak,
        Self::EnsembleFitDamping,
        Self::EnsembleHalfPower,
        Self::PaperPeakFreq,
        Self::FineFreqMean,
        Self::SpeedMatchedFreq,
        Self::EnsembleRectFreq,
        Self::EnsembleHannFreq,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::PaperPeakPsd => "paper_peak_psd",
            Self::LogPeakPsd => "log_peak_psd",
            Self::SpeedCompPeakPsd => "speed_comp_peak_psd",
            Self::SpeedCompPeakPsdT => "speed_comp_peak_psd_t",
            Self::SpeedMatchedPeakPsd => "speed_matched_peak_psd",
            Self::ExcitationNormPeakPsd => "excitation_norm_peak_psd",
            Self::ExcitationNormSpeedMatched => "excitation_norm_speed_matched",
            Self::ExcitationNormSpeedWeighted => "excitation_norm_speed_weighted",
            Self::ExcitationNormSensitivityWeighted => "excitation_norm_sensitivity_weighted",
            Self::ExcitationNormBandPower => "excitation_norm_band_power",
            Self::ExcitationNormBandPowerMedian => "excitation_norm_band_power_median",
            Self::ExcitationNormKnownLoad => "oracle_known_load_band_power",
            Self::PredictionFitDamping => "prediction_fit_damping",
            Self::GainNormPeakPsd => "gain_norm_peak_psd",
            Self::BandPowerRatio => "band_power_ratio",
            Self::ContactPeakPsd => "contact_peak_psd",
            Self::ContactSpeedComp => "contact_speed_comp",
            Self::ContactSpeedMatched => "contact_speed_matched",
            Self::EnsembleRectPeak => "ensemble_rect_peak",
            Self::EnsembleHannPeak => "ensemble_hann_peak",
            Self::EnsembleWelchPeak => "ensemble_welch_peak",
            Self::EnsembleContactPeak => "ensemble_contact_peak",
            Self::EnsembleFitDamping => "ensemble_fit_damping",
            Self::EnsembleHalfPower => "ensemble_half_power",
            Self::PaperPeakFreq => "paper_peak_freq",
            Self::FineFreqMean => "fine_freq_mean",
            Self::SpeedMatchedFreq => "speed_matched_freq",
            Self::EnsembleRectFreq => "ensemble_rect_freq",
            Self::EnsembleHannFreq => "ensemble_hann_freq",
        }
    }

    /// Uses information a deployed system does not have (kept to size a possible gain).
    pub fn is_oracle(self) -> bool {
        self == Self::ExcitationNormKnownLoad
    }

    pub fn target(self) -> Target {
        match self {
            Self::PaperPeakFreq
            | Self::FineFreqMean
            | Self::SpeedMatchedFreq
            | Self::EnsembleRectFreq
            | Self::EnsembleHannFreq => Target::FrequencyDown,
            _ => Target::DampingUp,
        }
    }

    /// One line for the report.
    pub fn description(self) -> &'static str {
        match self {
            Self::PaperPeakPsd => {
                "the paper's: highest bin of the difference PSD near f1 (whole-window periodogram, pow2 padding); statistic mean(baseline) - mean(current)"
            }
            Self::LogPeakPsd => {
                "same peak, statistic on ln(peak): mean ln(baseline) - mean ln(current)"
            }
            Self::SpeedCompPeakPsd => {
                "ln(peak) minus the baseline's straight line against speed (slope used from 5 baseline crossings); statistic -mean residual of the current crossings"
            }
            Self::SpeedCompPeakPsdT => {
                "as speed_comp_peak_psd, statistic -t (residual over its standard error; needs 3 baseline crossings)"
            }
            Self::SpeedMatchedPeakPsd => {
                "ln(peak) minus the baseline read at the same speed (piecewise-linear through the baseline crossings sorted by speed); statistic -mean residual"
            }
            Self::ExcitationNormPeakPsd => {
                "ln(peak / predicted peak): the peak divided by the moving-load prediction at the crossing's speed (excitation::predicted_difference: nominal axle loads, intact f1, assumed 2 % damping); mean difference"
            }
            Self::ExcitationNormSpeedMatched => {
                "excitation-normalised peak, then speed-matched against the baseline"
            }
            Self::ExcitationNormSpeedWeighted => {
                "as excitation_norm_speed_matched, the residuals weighted by the inverse of the baseline's own scatter near each crossing's speed (normalise::speed_weighted_change); statistic -weighted mean residual"
            }
            Self::ExcitationNormSensitivityWeighted => {
                "as excitation_norm_speed_weighted, each residual also weighted by how much the moving-load prediction says 2 % -> 3 % damping moves the indicator at that crossing's speed (normalise::sensitivity_weighted_change, the matched filter); statistic the fitted amplitude of that change"
            }
            Self::ExcitationNormBandPower => {
                "ln(band power near f1 / predicted band power); mean difference"
            }
            Self::ExcitationNormBandPowerMedian => {
                "as excitation_norm_band_power, statistic median(baseline) - median(current)"
            }
            Self::ExcitationNormKnownLoad => {
                "ORACLE, not deployable as is: as excitation_norm_band_power with each crossing's true (drifted) axle loads in the prediction; shows what recording the payload would add"
            }
            Self::PredictionFitDamping => {
                "per-crossing damping of the moving-load prediction fitted (spectral shape, free complex scale, f1 +/- 30 %) to the contact-point difference (excitation::fit_damping_to_prediction); mean(current) - mean(baseline)"
            }
            Self::GainNormPeakPsd => {
                "ln(peak / 4 sin^2(pi f1 d / v)): the axle-spacing filter divided out; mean difference"
            }
            Self::BandPowerRatio => {
                "ln(difference band power / single-axle band power) near f1; mean difference"
            }
            Self::ContactPeakPsd => {
                "the paper's peak on the contact-point difference (trailer inverted with its nominal parameters); ln, mean difference"
            }
            Self::ContactSpeedComp => {
                "contact-point peak, speed-compensated as speed_comp_peak_psd"
            }
            Self::ContactSpeedMatched => {
                "contact-point peak, speed-matched as speed_matched_peak_psd"
            }
            Self::EnsembleRectPeak => {
                "ln peak of the set's averaged rectangular periodogram (fine zero-padded grid); baseline - current"
            }
            Self::EnsembleHannPeak => {
                "ln peak of the set's averaged Hann periodogram; baseline - current"
            }
            Self::EnsembleWelchPeak => {
                "ln peak of the set's averaged Welch PSD (Hann, half-window segments, 50 % overlap); baseline - current"
            }
            Self::EnsembleContactPeak => {
                "ln peak of the set's averaged contact-point periodogram; baseline - current"
            }
            Self::EnsembleFitDamping => {
                "damping ratio of a one-mode fit to the averaged rectangular periodogram; current - baseline"
            }
            Self::EnsembleHalfPower => {
                "half-power damping of the averaged rectangular periodogram (no resolution guard); current - baseline"
            }
            Self::PaperPeakFreq => {
                "the paper's frequency: bin of the peak (pow2 grid); mean(baseline) - mean(current)"
            }
            Self::FineFreqMean => {
                "per-crossing interpolated peak frequency on the fine grid; mean difference"
            }
            Self::SpeedMatchedFreq => {
                "per-crossing fine peak frequency minus the baseline's at the same speed; statistic -mean residual"
            }
            Self::EnsembleRectFreq => {
                "interpolated peak frequency of the averaged rectangular periodogram; baseline - current"
            }
            Self::EnsembleHannFreq => {
                "interpolated peak frequency of the averaged Hann periodogram; baseline - current"
            }
        }
    }
}

fn mean_of(set: &[&Features], f: impl Fn(&Features) -> f64) -> f64 {
    set.iter().map(|x| f(x)).sum::<f64>() / set.len() as f64
}

fn median_of(set: &[&Features], f: impl Fn(&Features) -> f64) -> f64 {
    let mut v: Vec<f64> = set.iter().map(|x| f(x)).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn mean_diff(base: &[&Features], cur: &[&Features], f: impl Fn(&Features) -> f64 + Copy) -> f64 {
    mean_of(base, f) - mean_of(cur, f)
}

fn speed_comp(
    base: &[&Features],
    cur: &[&Features],
    f: impl Fn(&Features) -> f64 + Copy,
    use_t: bool,
) -> f64 {
    let bv: Vec<f64> = base.iter().map(|x| f(x)).collect();
    let bs: Vec<f64> = base.iter().map(|x| x.speed_mps).collect();
    let cv: Vec<f64> = cur.iter().map(|x| f(x)).collect();
    let cs: Vec<f64> = cur.iter().map(|x| x.speed_mps).collect();
    match speed_compensated_change(&bv, &bs, &cv, &cs, MIN_FOR_SLOPE) {
        Ok(c) if use_t => -c.t,
        Ok(c) => -c.shift,
        Err(_) => f64::NAN,
    }
}

fn speed_matched(
    base: &[&Features],
    cur: &[&Features],
    f: impl Fn(&Features) -> f64 + Copy,
) -> f64 {
    let bv: Vec<f64> = base.iter().map(|x| f(x)).collect();
    let bs: Vec<f64> = base.iter().map(|x| x.speed_mps).collect();
    let cv: Vec<f64> = cur.iter().map(|x| f(x)).collect();
    let cs: Vec<f64> = cur.iter().map(|x| x.speed_mps).collect();
    speed_matched_change(&bv, &bs, &cv, &cs).map_or(f64::NAN, |c| -c)
}

/// Averaged fine spectra of one set.
struct SetSpectra {
    rect: Spectrum,
    hann: Spectrum,
    welch: Spectrum,
    contact: Spectrum,
}

fn averaged(set: &[&Features], setup: &Setup) -> Option<SetSpectra> {
    let mean = |pick: fn(&Features) -> &[f64]| -> Option<Spectrum> {
        let refs: Vec<&[f64]> = set.iter().map(|x| pick(x)).collect();
        let d = mean_density(&refs).ok()?;
        let res = set.iter().map(|x| x.rect_resolution_hz).fold(0.0, f64::max);
        Some(setup.grid.spectrum(d, res))
    };
    Some(SetSpectra {
        rect: mean(|x| &x.rect)?,
        hann: mean(|x| &x.hann)?,
        welch: mean(|x| &x.welch)?,
        contact: mean(|x| &x.contact)?,
    })
}

fn ln_peak(spec: &Spectrum, setup: &Setup) -> f64 {
    fine_peak(spec, setup.band).map_or(f64::NAN, |p| p.psd.ln())
}

fn peak_freq(spec: &Spectrum, setup: &Setup) -> f64 {
    fine_peak(spec, setup.band).map_or(f64::NAN, |p| p.freq_hz)
}

fn fit_damping(spec: &Spectrum, setup: &Setup) -> f64 {
    let opts = FitOptions {
        grid: 10,
        ..FitOptions::default()
    };
    fit_mode(spec, setup.band, &opts).map_or(f64::NAN, |f| f.damping_ratio)
}

fn half_power(spec: &Spectrum, setup: &Setup) -> f64 {
    find_peak(spec, setup.band)
        .ok()
        .and_then(|p| half_power_damping(spec, &p, 0.0))
        .map_or(f64::NAN, |h| h.damping_ratio)
}

/// Every indicator's statistic for one trial, in the order of [`Indicator::ALL`].
pub fn statistics(base: &[&Features], cur: &[&Features], setup: &Setup) -> Vec<f64> {
    let (sb, sc) = (averaged(base, setup), averaged(cur, setup));
    let gain =
        |x: &Features| spacing_gain(setup.f1_hz, setup.spacing_m, x.speed_mps).unwrap_or(f64::NAN);
    Indicator::ALL
        .iter()
        .map(|ind| match ind {
            Indicator::PaperPeakPsd => mean_diff(base, cur, |x| x.peak_psd),
            Indicator::LogPeakPsd => mean_diff(base, cur, |x| x.peak_psd.ln()),
            Indicator::SpeedCompPeakPsd => speed_comp(base, cur, |x| x.peak_psd.ln(), false),
            Indicator::SpeedCompPeakPsdT => speed_comp(base, cur, |x| x.peak_psd.ln(), true),
            Indicator::ExcitationNormPeakPsd => {
                mean_diff(base, cur, |x| (x.peak_psd / x.predicted_peak_psd).ln())
            }
            Indicator::ExcitationNormSpeedMatched => {
                speed_matched(base, cur, |x| (x.peak_psd / x.predicted_peak_psd).ln())
            }
            Indicator::ExcitationNormSpeedWeighted => {
                let ([bv, bs], [cv, cs]) = (excitation_points(base), excitation_points(cur));
                speed_weighted_change(&bv, &bs, &cv, &cs).map_or(f64::NAN, |c| -c)
            }
            Indicator::ExcitationNormSensitivityWeighted => {
                let ([bv, bs], [cv, cs]) = (excitation_points(base), excitation_points(cur));
                let falls: Vec<f64> = cur.iter().map(|x| x.predicted_fall).collect();
                sensitivity_weighted_change(&bv, &bs, &cv, &cs, &falls).map_or(f64::NAN, |c| -c)
            }
            Indicator::ExcitationNormBandPower => mean_diff(base, cur, |x| {
                (x.diff_band_power / x.predicted_band_power).ln()
            }),
            Indicator::ExcitationNormBandPowerMedian => {
                median_of(base, |x| (x.diff_band_power / x.predicted_band_power).ln())
                    - median_of(cur, |x| (x.diff_band_power / x.predicted_band_power).ln())
            }
            Indicator::ExcitationNormKnownLoad => mean_diff(base, cur, |x| {
                (x.diff_band_power / x.predicted_band_power_true_load).ln()
            }),
            Indicator::PredictionFitDamping => -mean_diff(base, cur, |x| x.fitted_damping),
            Indicator::SpeedMatchedPeakPsd => speed_matched(base, cur, |x| x.peak_psd.ln()),
            Indicator::ContactSpeedMatched => speed_matched(base, cur, |x| x.contact_peak_psd.ln()),
            Indicator::SpeedMatchedFreq => speed_matched(base, cur, |x| x.fine_freq_hz),
            Indicator::GainNormPeakPsd => mean_diff(base, cur, |x| (x.peak_psd / gain(x)).ln()),
            Indicator::BandPowerRatio => mean_diff(base, cur, |x| {
                (x.diff_band_power / x.single_band_power).ln()
            }),
            Indicator::ContactPeakPsd => mean_diff(base, cur, |x| x.contact_peak_psd.ln()),
            Indicator::ContactSpeedComp => {
                speed_comp(base, cur, |x| x.contact_peak_psd.ln(), false)
            }
            Indicator::PaperPeakFreq => mean_diff(base, cur, |x| x.peak_bin_hz),
            Indicator::FineFreqMean => mean_diff(base, cur, |x| x.fine_freq_hz),
            ensemble => match (&sb, &sc) {
                (Some(b), Some(c)) => match ensemble {
                    Indicator::EnsembleRectPeak => {
                        ln_peak(&b.rect, setup) - ln_peak(&c.rect, setup)
                    }
                    Indicator::EnsembleHannPeak => {
                        ln_peak(&b.hann, setup) - ln_peak(&c.hann, setup)
                    }
                    Indicator::EnsembleWelchPeak => {
                        ln_peak(&b.welch, setup) - ln_peak(&c.welch, setup)
                    }
                    Indicator::EnsembleContactPeak => {
                        ln_peak(&b.contact, setup) - ln_peak(&c.contact, setup)
                    }
                    Indicator::EnsembleFitDamping => {
                        fit_damping(&c.rect, setup) - fit_damping(&b.rect, setup)
                    }
                    Indicator::EnsembleHalfPower => {
                        half_power(&c.rect, setup) - half_power(&b.rect, setup)
                    }
                    Indicator::EnsembleRectFreq => {
                        peak_freq(&b.rect, setup) - peak_freq(&c.rect, setup)
                    }
                    Indicator::EnsembleHannFreq => {
                        peak_freq(&b.hann, setup) - peak_freq(&c.hann, setup)
                    }
                    _ => f64::NAN,
                },
                _ => f64::NAN,
            },
        })
        .collect()
}
