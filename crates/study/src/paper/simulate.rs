//! One case of the study: simulate the crossing, run the signal chain on the sensor axles, the
//! single axles and the bridge mid-span, and keep only the small outputs (peaks, spectra, the
//! displacement traces of Fig. 3), so hundreds of cases fit in memory.

use anyhow::{Context, Result};
use driveby_vbi::noise::{add_noise, std_dev};
use driveby_vbi::{
    Bridge, BridgeConfig, Crack, Damping, IsoSynthesis, NoiseConfig, RoadConfig, Scenario,
    SolverSettings, SpeedProfile, VehicleConfig,
};

use super::analysis::{
    KeptSpectrum, PeakReading, SensorPair, band_for, on_deck, read_peak, spectrum,
};
use driveby_vbi::VehiclePreset;
use driveby_wire::config::{AnalysisConfig, TrailerResonances};
use serde::Serialize;

use super::cases::{Case, NOISE_PERCENT, VehicleChoice};
use crate::rng::{Rng, text_key};
use crate::shipped::{self, ShippedDesign};

/// Bridge displacement under the two sensor axles against position on the deck (Fig. 3).
#[derive(Debug, Clone)]
pub struct Displacement {
    /// Deck position of the front axle's samples, m.
    pub x_front_m: Vec<f64>,
    pub front_m: Vec<f64>,
    /// Deck position of the rear axle's samples (and of the difference), m.
    pub x_rear_m: Vec<f64>,
    pub rear_m: Vec<f64>,
    /// rear(x) - front(x): each axle's excitation at the same deck point.
    pub diff_m: Vec<f64>,
}

/// The four spectra of Fig. 10.
#[derive(Debug, Clone)]
pub struct Spectra {
    pub diff: KeptSpectrum,
    pub front: KeptSpectrum,
    pub rear: KeptSpectrum,
    pub midspan: KeptSpectrum,
    pub midspan_front_window: KeptSpectrum,
}

/// What the study keeps of one case.
#[derive(Debug, Clone)]
pub struct CaseOutput {
    pub case: Case,
    /// First natural frequency of this (possibly cracked) bridge, Hz.
    pub f1_hz: f64,
    pub window_samples: usize,
    pub diff: PeakReading,
    pub front: PeakReading,
    pub rear: PeakReading,
    /// The mid-span sensor over the rear sensor axle's time on the deck (the difference's
    /// window: the choice the claims use)...
    pub midspan: PeakReading,
    /// ...and over the front sensor axle's time on the deck, reported beside it (C13).
    pub midspan_front_window: PeakReading,
    /// Difference-signal peaks with [`NOISE_PERCENT`] noise, one per realisation.
    pub noisy_diff: Vec<PeakReading>,
    /// Density of the added noise in the difference, (m/s^2)^2/Hz: white, 2 (s_f^2 + s_r^2) / fs.
    pub noise_floor_psd: f64,
    pub spectra: Option<Spectra>,
    pub displacement: Option<Displacement>,
    /// The processor's own reading of the noise-free crossing (crate::shipped).
    pub shipped: ShippedReading,
    /// Its damping indicator on each noisy realisation (`None` where it made none).
    pub shipped_noisy: Vec<Option<f64>>,
}

/// What the shipped processor made of one crossing (crate::shipped::analyze): the numbers
/// its baselines would compare.
#[derive(Debug, Clone, Serialize)]
pub struct ShippedReading {
    /// The damping indicator (ln of the on-deck peak over the moving-load prediction).
    pub value: Option<f64>,
    /// The on-deck difference peak it divides, (m/s^2)^2/Hz.
    pub peak_psd: Option<f64>,
    /// How far it should fall for 2 % -> 3 % damping at this speed, by the prediction.
    pub expected_fall: Option<f64>,
    /// Why there is no indicator, as the processor's report says.
    pub refusal: Option<String>,
}

impl ShippedReading {
    fn of(report: &driveby_process::CrossingReport) -> Self {
        Self {
            value: report.damping.map(|d| d.value),
            peak_psd: report.damping.map(|d| d.peak_psd),
            expected_fall: report.damping.map(|d| d.expected_fall),
            refusal: report.error.clone(),
        }
    }
}

/// What the processor would be configured with for `case`: the intact bridge's first frequency
/// (what a bridge owner knows), the nominal vehicle (a fleet member's owner configures the data
/// sheet, not the drawn vehicle), and the truck-trailer's resonances (none are known for the
/// quarter pair).
pub fn shipped_design(case: &Case) -> Result<ShippedDesign> {
    let intact = Bridge::build(&BridgeConfig::for_span(case.span_m))?;
    let f1_hz = *intact
        .frequencies_hz()
        .first()
        .context("the bridge has no mode")?;
    let (nominal, resonances) = match case.vehicle {
        VehicleChoice::Preset(VehiclePreset::TruckTrailer) | VehicleChoice::Fleet { .. } => (
            VehiclePreset::TruckTrailer.model()?,
            Some(TrailerResonances::truck_trailer()),
        ),
        _ => (case.model.clone(), None),
    };
    ShippedDesign::for_vehicle("study", case.span_m, f1_hz, &nominal, resonances)
}

/// The scenario that simulates `case`.
pub fn scenario(case: &Case) -> Scenario {
    let mut bridge = BridgeConfig::for_span(case.span_m);
    bridge.damping = Damping {
        model: case.damping_model,
        ratio_percent: case.damping_percent,
    };
    if case.crack_delta > 0.0 {
        bridge.cracks.push(Crack::paper(case.crack_delta));
    }
    Scenario {
        seed: case.road_seed,
        bridge,
        vehicle: VehicleConfig {
            preset: None,
            model: Some(case.model.clone()),
        },
        road: RoadConfig {
            class: case.road,
            approach_m: case.approach_m,
            seed: Some(case.road_seed),
            synthesis: IsoSynthesis {
                n_max_cycle_per_m: case.road_n_max_cycle_per_m,
                ..IsoSynthesis::default()
            },
            ..RoadConfig::default()
        },
        motion: SpeedProfile::constant(case.speed_mps),
        solver: SolverSettings {
            settle_s: case.settle_s,
            tail_s: shipped::tail_s(&AnalysisConfig::default()),
            ..SolverSettings::default()
        },
        noise: NoiseConfig::default(),
        gnss: Default::default(),
    }
}

/// Key of the noise draws in [`crate::rng::Rng::keyed`].
const NOISE_STREAM: u64 = 0x006e_6f69_7365;

/// The seed of the noise added to sensor channel `channel` (0 front, 1 rear) in realisation
/// `realisation` of `case`: drawn from the study seed and the case's identity, so every case
/// (every damping level, speed, road, span, vehicle) gets its own noise, and comparing two
/// cases compares two independent noise draws, as two crossings of a real bridge would.
pub fn noise_seed(study_seed: u64, case: &Case, realisation: u64, channel: u64) -> u64 {
    Rng::keyed(
        study_seed,
        &[NOISE_STREAM, text_key(&case.key()), realisation, channel],
    )
    .next_u64()
}

/// Simulates and analyses one case; `study_seed` keys its noise ([`noise_seed`]).
pub fn run_case(case: &Case, study_seed: u64) -> Result<CaseOutput> {
    let sim = scenario(case)
        .simulate(None)
        .with_context(|| format!("simulating {}", case.key()))?;
    let crossing = &sim.crossing;
    let f1_hz = *sim
        .bridge
        .frequencies_hz()
        .first()
        .context("the bridge has no mode")?;
    let [a, b] = sim
        .vehicle
        .sensor_axles
        .context("the vehicle names no sensor axles")?;
    let (fi, ri) = (a - 1, b - 1);
    let spacing_m = sim
        .vehicle
        .sensor_spacing_m()
        .context("sensor axle spacing")?;
    let offsets = &crossing.axle_offsets_m;
    let rear_window = on_deck(crossing, offsets[ri])?;
    let front_window = on_deck(crossing, offsets[fi])?;
    let fs_hz = crossing.fs_hz();
    let (front_acc, rear_acc) = (
        &crossing.axles[fi].accel_mps2,
        &crossing.axles[ri].accel_mps2,
    );
    let pair = SensorPair {
        front: front_acc,
        rear: rear_acc,
        spacing_m,
        speed_mps: case.speed_mps,
        fs_hz,
        window: rear_window.clone(),
    };
    let diff_spec = spectrum(&pair.difference()?, fs_hz)?;
    let band = band_for(f1_hz, diff_spec.df_hz())?;
    let front_spec = spectrum(&front_acc[front_window.clone()], fs_hz)?;
    let rear_spec = spectrum(&rear_acc[rear_window.clone()], fs_hz)?;
    let mid_spec = spectrum(&crossing.midspan_accel_mps2[rear_window.clone()], fs_hz)?;
    let mid_front_spec = spectrum(&crossing.midspan_accel_mps2[front_window.clone()], fs_hz)?;

    let design = shipped_design(case)?;
    let shipped = ShippedReading::of(&shipped::analyze(crossing, &design)?);
    let mut shipped_noisy = Vec::with_capacity(case.noise_realisations);
    let mut noisy_diff = Vec::with_capacity(case.noise_realisations);
    for r in 0..case.noise_realisations as u64 {
        let mut front = front_acc.clone();
        let mut rear = rear_acc.clone();
        add_noise(
            &mut front,
            NOISE_PERCENT,
            noise_seed(study_seed, case, r, 0),
        )
        .context("adding noise")?;
        add_noise(&mut rear, NOISE_PERCENT, noise_seed(study_seed, case, r, 1))
            .context("adding noise")?;
        let noisy = SensorPair {
            front: &front,
            rear: &rear,
            window: rear_window.clone(),
            ..pair
        };
        noisy_diff.push(read_peak(&spectrum(&noisy.difference()?, fs_hz)?, band)?);
        let report = shipped::analyze_axles(crossing, &front, &rear, &design)?;
        shipped_noisy.push(report.damping.map(|d| d.value));
    }

    let spectra = case.keep_spectra.then(|| Spectra {
        diff: KeptSpectrum::of(&diff_spec),
        front: KeptSpectrum::of(&front_spec),
        rear: KeptSpectrum::of(&rear_spec),
        midspan: KeptSpectrum::of(&mid_spec),
        midspan_front_window: KeptSpectrum::of(&mid_front_spec),
    });
    let displacement = if case.keep_displacement {
        Some(displacement(crossing, fi, ri, spacing_m, case.speed_mps)?)
    } else {
        None
    };
    Ok(CaseOutput {
        case: case.clone(),
        f1_hz,
        window_samples: rear_window.len(),
        diff: read_peak(&diff_spec, band)?,
        front: read_peak(&front_spec, band)?,
        rear: read_peak(&rear_spec, band)?,
        midspan: read_peak(&mid_spec, band)?,
        midspan_front_window: read_peak(&mid_front_spec, band)?,
        noisy_diff,
        noise_floor_psd: {
            let sf = NOISE_PERCENT / 100.0 * std_dev(front_acc);
            let sr = NOISE_PERCENT / 100.0 * std_dev(rear_acc);
            2.0 * (sf * sf + sr * sr) / fs_hz
        },
        spectra,
        displacement,
        shipped,
        shipped_noisy,
    })
}

fn displacement(
    crossing: &driveby_vbi::Crossing,
    fi: usize,
    ri: usize,
    spacing_m: f64,
    speed_mps: f64,
) -> Result<Displacement> {
    let offsets = &crossing.axle_offsets_m;
    let fw = on_deck(crossing, offsets[fi])?;
    let rw = on_deck(crossing, offsets[ri])?;
    let front_all = &crossing.axles[fi].bridge_defl_m;
    let rear_all = &crossing.axles[ri].bridge_defl_m;
    let pair = SensorPair {
        front: front_all,
        rear: rear_all,
        spacing_m,
        speed_mps,
        fs_hz: crossing.fs_hz(),
        window: rw.clone(),
    };
    let x = |w: &std::ops::Range<usize>, off: f64| -> Vec<f64> {
        crossing.x_front_m[w.clone()]
            .iter()
            .map(|x| x - off)
            .collect()
    };
    Ok(Displacement {
        x_front_m: x(&fw, offsets[fi]),
        front_m: front_all[fw].to_vec(),
        x_rear_m: x(&rw, offsets[ri]),
        rear_m: rear_all[rw].to_vec(),
        diff_m: pair.difference()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paper::cases::Plan;

    /// The noise of a realisation is the case's own: the same case draws the same noise, two
    /// damping levels of one set-up draw different noise, and the two channels differ.
    #[test]
    fn every_case_and_channel_gets_its_own_noise() {
        let plan = Plan::paper(1, true).expect("plan");
        let a = plan
            .cases
            .iter()
            .find(|c| c.noise_realisations > 0)
            .expect("a noisy case");
        // The same crossing but for its damping.
        let b = plan
            .cases
            .iter()
            .find(|c| {
                c.damping_percent != a.damping_percent
                    && Case {
                        damping_percent: a.damping_percent,
                        ..(*c).clone()
                    }
                    .key()
                        == a.key()
            })
            .expect("the same set-up at another damping");
        assert_eq!(noise_seed(1, a, 0, 0), noise_seed(1, a, 0, 0));
        assert_ne!(noise_seed(1, a, 0, 0), noise_seed(1, b, 0, 0));
        assert_ne!(noise_seed(1, a, 0, 0), noise_seed(1, a, 0, 1));
        assert_ne!(noise_seed(1, a, 0, 0), noise_seed(1, a, 1, 0));
        assert_ne!(noise_seed(1, a, 0, 0), noise_seed(2, a, 0, 0));
    }
}
