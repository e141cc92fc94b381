//! Groups the case outputs into the paper's experiments (one per figure curve set or table)
//! and holds every number the study reports: this is what `summary.json` serialises.

use driveby_dsp::stats::summarize as stats_summary;
use driveby_vbi::{DampingModel, RoadSurface, VehiclePreset};
use serde::Serialize;

use super::analysis::{KeptSpectrum, PeakReading};
use super::cases::{NOISE_PERCENT, VehicleChoice};
use super::simulate::CaseOutput;

/// The paper's Table 3: crack delta, expected frequency, frequency read from its Fig. 8.
pub const PAPER_TABLE3: [(f64, f64, f64); 6] = [
    (0.0, 5.65, 5.676),
    (0.1, 5.53, 5.554),
    (0.2, 5.40, 5.371),
    (0.3, 5.26, 5.249),
    (0.4, 5.11, 5.127),
    (0.5, 4.97, 5.005),
];

/// One point of an experiment: a damping level (or crack depth) and its peak.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Point {
    pub damping_percent: f64,
    pub peak_psd: Option<f64>,
    pub peak_freq_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_freq_interp_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub band_power: Option<f64>,
    /// Highest density over 0.5-25 Hz (what dominates the spectrum).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub global_max_psd: Option<f64>,
    /// Frequency of that highest density, Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub global_max_freq_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub df_hz: Option<f64>,
    /// First natural frequency of the simulated bridge (own modal analysis), Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bridge_f1_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crack_delta: Option<f64>,
    /// The paper's Table 3 "expected" frequency, Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub expected_freq_hz: Option<f64>,
    /// The paper's Table 3 frequency read from its Fig. 8, Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paper_freq_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_psd_mean: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_psd_std: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    /// White density of the added noise in the difference, (m/s^2)^2/Hz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_floor_psd: Option<f64>,
}

/// A spectrum curve of a PSD figure.
#[derive(Debug, Clone, Serialize)]
pub struct Curve {
    pub label: String,
    #[serde(flatten)]
    pub spectrum: KeptSpectrum,
}

/// Two-sample comparison of adjacent damping levels over a fleet.
#[derive(Debug, Clone, Serialize)]
pub struct LevelTest {
    pub from_percent: f64,
    pub to_percent: f64,
    pub welch_p: Option<f64>,
    pub mann_whitney_p: Option<f64>,
}

/// One experiment: a curve of the paper's figure or a table.
#[derive(Debug, Clone, Serialize)]
pub struct Experiment {
    pub id: String,
    pub figure: String,
    pub vehicle: String,
    pub speed_mps: f64,
    pub road_class: String,
    pub span_m: f64,
    pub noise_percent: f64,
    pub damping_model: String,
    pub signal: String,
    pub points: Vec<Point>,
    /// Fraction of noise realisations (or fleet members) whose peak PSD falls strictly with
    /// damping.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub monotone_fraction: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realisations: Option<usize>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub level_tests: Vec<LevelTest>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub spectra: Vec<Curve>,
}

/// Bridge displacement under the axles of the quarter pair for one damping level (Fig. 3).
#[derive(Debug, Clone, Serialize)]
pub struct DisplacementCurve {
    pub damping_percent: f64,
    pub x_front_m: Vec<f64>,
    pub front_m: Vec<f64>,
    pub x_rear_m: Vec<f64>,
    pub rear_m: Vec<f64>,
    pub diff_m: Vec<f64>,
}

/// Everything the study reports.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub study: String,
    pub seed: u64,
    pub quick: bool,
    pub crossings: usize,
    pub jobs: usize,
    pub simulate_s: f64,
    pub method: super::report::Method,
    pub damping_levels_percent: Vec<f64>,
    pub experiments: Vec<Experiment>,
    pub displacement: Vec<DisplacementCurve>,
    /// The linearity check of Fig. 4 (claim C02).
    pub linearity: Option<super::linearity::Linearity>,
}

/// Which reading of a case a curve shows.
#[derive(Clone, Copy)]
pub(super) enum Signal {
    Diff,
    Front,
    Rear,
    Midspan,
    /// The mid-span sensor over the front sensor axle's window.
    MidspanFrontWindow,
}

impl Signal {
    fn reading(self, o: &CaseOutput) -> PeakReading {
        match self {
            Self::Diff => o.diff,
            Self::Front => o.front,
            Self::Rear => o.rear,
            Self::Midspan => o.midspan,
            Self::MidspanFrontWindow => o.midspan_front_window,
        }
    }

    fn spectrum(self, o: &CaseOutput) -> Option<KeptSpectrum> {
        o.spectra.as_ref().map(|s| match self {
            Self::Diff => s.diff.clone(),
            Self::Front => s.front.clone(),
            Self::Rear => s.rear.clone(),
            Self::Midspan => s.midspan.clone(),
            Self::MidspanFrontWindow => s.midspan_front_window.clone(),
        })
    }

    fn name(self, o: &CaseOutput) -> String {
        let [a, b] = o.case.model.sensor_axles.unwrap_or([1, 2]);
        match self {
            Self::Diff => "difference".into(),
            Self::Front => format!("axle{a}"),
            Self::Rear => format!("axle{b}"),
            Self::Midspan => "midspan".into(),
            Self::MidspanFrontWindow => "midspan-front-window".into(),
        }
    }
}

pub(super) fn point(o: &CaseOutput, r: &PeakReading) -> Point {
    Point {
        damping_percent: o.case.damping_percent,
        peak_psd: Some(r.peak_psd),
        peak_freq_hz: Some(r.peak_freq_hz),
        peak_freq_interp_hz: Some(r.peak_freq_interp_hz),
        band_power: Some(r.band_power),
        global_max_psd: Some(r.global_max_psd),
        global_max_freq_hz: Some(r.global_max_freq_hz),
        df_hz: Some(r.df_hz),
        bridge_f1_hz: Some(o.f1_hz),
        samples: Some(o.window_samples),
        ..Point::default()
    }
}

/// Builds an experiment from cases already ordered along its x-axis.
pub(super) fn experiment(
    id: &str,
    figure: &str,
    rows: &[&CaseOutput],
    signal: Signal,
    noisy: bool,
) -> Experiment {
    let first = rows[0];
    let c = &first.case;
    let mut points: Vec<Point> = rows.iter().map(|o| point(o, &signal.reading(o))).collect();
    let mut monotone_fraction = None;
    let mut realisations = None;
    if noisy {
        let n = rows.iter().map(|o| o.noisy_diff.len()).min().unwrap_or(0);
        for (p, o) in points.iter_mut().zip(rows) {
            let peaks: Vec<f64> = o.noisy_diff.iter().map(|r| r.peak_psd).collect();
            if let (Some(r0), Ok(s)) = (o.noisy_diff.first(), stats_summary(&peaks)) {
                *p = Point {
                    peak_psd_mean: Some(s.mean),
                    peak_psd_std: s.std,
                    noise_floor_psd: Some(o.noise_floor_psd),
                    ..point(o, r0)
                };
            }
        }
        let falling = (0..n)
            .filter(|&k| {
                strictly_falling(
                    &rows
                        .iter()
                        .map(|o| o.noisy_diff[k].peak_psd)
                        .collect::<Vec<_>>(),
                )
            })
            .count();
        monotone_fraction = (n > 0).then(|| falling as f64 / n as f64);
        realisations = Some(n);
    }
    let spectra = rows
        .iter()
        .filter_map(|o| {
            signal.spectrum(o).map(|spectrum| Curve {
                label: if id.starts_with("fig07") || id.starts_with("fig08") {
                    format!("crack {:.0} %", 100.0 * o.case.crack_delta)
                } else {
                    format!("damping {} %", o.case.damping_percent)
                },
                spectrum,
            })
        })
        .collect();
    Experiment {
        id: id.to_string(),
        figure: figure.to_string(),
        vehicle: c.vehicle.label(),
        speed_mps: c.speed_mps,
        road_class: c.road.to_string(),
        span_m: c.span_m,
        noise_percent: if noisy { NOISE_PERCENT } else { 0.0 },
        damping_model: c.damping_model.name().to_string(),
        signal: signal.name(first),
        points,
        monotone_fraction,
        realisations,
        level_tests: Vec::new(),
        spectra: if noisy { Vec::new() } else { spectra },
    }
}

/// Whether every value is below the one before it.
pub fn strictly_falling(xs: &[f64]) -> bool {
    xs.windows(2).all(|w| w[1] < w[0])
}

/// Filter over the outputs.
pub(super) struct Select<'a> {
    pub(super) all: &'a [CaseOutput],
}

impl<'a> Select<'a> {
    pub(super) fn rows(&self, pred: impl Fn(&CaseOutput) -> bool) -> Vec<&'a CaseOutput> {
        let mut rows: Vec<&CaseOutput> = self.all.iter().filter(|o| pred(o)).collect();
        rows.sort_by(|a, b| {
            (a.case.damping_percent, a.case.crack_delta)
                .partial_cmp(&(b.case.damping_percent, b.case.crack_delta))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        rows
    }
}

pub(super) fn is_tt(o: &CaseOutput) -> bool {
    o.case.vehicle == VehicleChoice::Preset(VehiclePreset::TruckTrailer)
}

/// Truck-trailer, Rayleigh, uncracked, base road seed.
pub(super) fn tt_base(o: &CaseOutput, seed: u64, speed: f64, road: RoadSurface, span: f64) -> bool {
    is_tt(o)
        && o.case.damping_model == DampingModel::Rayleigh
        && o.case.crack_delta == 0.0
        && o.case.road_seed == seed
        && o.case.speed_mps == speed
        && o.case.road == road
        && o.case.span_m == span
}
