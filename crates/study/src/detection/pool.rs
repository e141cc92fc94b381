//! The crossings of one bridge: one road profile for all of them, one trailer (its sensor axles
//! mismatched once, for good), and for each crossing its own speed, payload, tyre pressures
//! and sensor noise. Every crossing is simulated once, reduced to [`Features`] and kept; trials
//! later resample these pools.

use anyhow::{Context as _, Result};
use driveby_dsp::contact::{AxleParams, HalfCar};
use driveby_dsp::excitation::{ModeOne, MovingLoads};
use driveby_dsp::psd::PsdEngine;
use driveby_vbi::{
    Bridge, BridgeConfig, Crack, Damping, DampingModel, IsoSynthesis, RoadProfile, Scenario,
    SpeedProfile, VehicleModel, VehiclePreset,
};
use rayon::prelude::*;

use crate::shipped::ShippedDesign;
use driveby_wire::config::{AnalysisConfig, TrailerResonances};

use super::cases::{Case, STATES, Variation};
use super::features::{Features, Grid, Setup, extract};
use crate::rng::Rng;

/// The simulated crossings of one case: `states[s][i]` is crossing i in state s.
pub struct Pool {
    pub setup: Setup,
    /// First natural frequency of each state, Hz.
    pub state_f1_hz: Vec<f64>,
    pub states: Vec<Vec<Features>>,
}

fn bridge_for(span_m: f64, damping_percent: f64, crack_delta: f64) -> Result<Bridge> {
    let mut config = BridgeConfig::for_span(span_m);
    config.damping = Damping {
        model: DampingModel::default(),
        ratio_percent: damping_percent,
    };
    if crack_delta > 0.0 {
        config.cracks = vec![Crack::paper(crack_delta)];
    }
    Bridge::build(&config).context("building the bridge")
}

/// The trailer of this case: the preset with its rear sensor axle's properties moved by
/// +/- `mismatch` percent (signs drawn once from the seed).
fn mismatched_vehicle(mismatch_percent: f64, seed: u64) -> Result<VehicleModel> {
    let mut v = VehiclePreset::TruckTrailer.model()?;
    let [_, rear] = sensor_indices(&v)?;
    let mut rng = Rng::keyed(seed, &[0x7a11]);
    let mut sign = || if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
    let f = mismatch_percent / 100.0;
    let a = &mut v.axles[rear];
    a.unsprung_mass_kg *= 1.0 + f * sign();
    a.suspension_stiffness_npm *= 1.0 + f * sign();
    a.suspension_damping_nspm *= 1.0 + f * sign();
    a.tyre_stiffness_npm *= 1.0 + f * sign();
    Ok(v)
}

fn sensor_indices(v: &VehicleModel) -> Result<[usize; 2]> {
    let [a, b] = v
        .sensor_axles
        .context("the truck-trailer preset names no sensor axles")?;
    Ok([a - 1, b - 1])
}

/// This crossing's vehicle: payload, tyre pressure and suspension drift.
fn drifted(base: &VehicleModel, var: &Variation, rng: &mut Rng) -> VehicleModel {
    let mut v = base.clone();
    let factor = |percent: f64, rng: &mut Rng| (1.0 + percent / 100.0 * rng.normal()).max(0.5);
    for (k, body) in v.bodies.iter_mut().enumerate() {
        let percent = if k == 0 {
            var.truck_load_percent
        } else {
            var.trailer_load_percent
        };
        let f = factor(percent, rng);
        body.mass_kg *= f;
        if let Some(i) = body.pitch_inertia_kgm2.as_mut() {
            *i *= f;
        }
    }
    let tyre = factor(var.tyre_common_percent, rng);
    let susp = factor(var.suspension_percent, rng);
    for axle in &mut v.axles {
        axle.tyre_stiffness_npm *= tyre * factor(var.tyre_each_percent, rng);
        axle.suspension_stiffness_npm *= susp;
        axle.suspension_damping_nspm *= susp;
    }
    v
}

/// The trailer's data sheet, as the contact-point conversion knows it (nominal values).
fn nominal_half_car(v: &VehicleModel) -> Result<HalfCar> {
    let [f, r] = sensor_indices(v)?;
    let (af, ar) = (&v.axles[f], &v.axles[r]);
    let body_name = af.body.clone().context("the sensor axle has no body")?;
    let body = v
        .bodies
        .iter()
        .find(|b| b.name == body_name)
        .context("the sensor axles' body is missing")?;
    let params = |a: &driveby_vbi::Axle| AxleParams {
        unsprung_mass_kg: a.unsprung_mass_kg,
        suspension_stiffness_npm: a.suspension_stiffness_npm,
        suspension_damping_nspm: a.suspension_damping_nspm,
        tyre_stiffness_npm: a.tyre_stiffness_npm,
        tyre_damping_nspm: a.tyre_damping_nspm,
    };
    Ok(HalfCar {
        body_mass_kg: body.mass_kg,
        pitch_inertia_kgm2: body.pitch_inertia_kgm2.unwrap_or(0.0),
        front_arm_m: body.x_cg_m - af.x_m,
        rear_arm_m: ar.x_m - body.x_cg_m,
        front: params(af),
        rear: params(ar),
    })
}

/// What the extraction of every crossing of `case` shares: the fine grid, the research band,
/// the sensor axles of `vehicle` (the simulated trailer), the `nominal` vehicle's half car and
/// loads, and the processor's design (the bridge owner's configuration) for this bridge.
pub fn setup_for(
    case: &Case,
    f1_hz: f64,
    vehicle: &VehicleModel,
    nominal: &VehicleModel,
    fs_hz: f64,
) -> Result<Setup> {
    Ok(Setup {
        grid: Grid::new(fs_hz, f1_hz)?,
        f1_hz,
        band: Setup::band_for(f1_hz)?,
        sensors: sensor_indices(vehicle)?,
        spacing_m: vehicle.sensor_spacing_m().context("sensor spacing")?,
        car: nominal_half_car(nominal)?,
        mode: ModeOne {
            span_m: case.span_m,
            f1_hz,
            damping_ratio: 0.02,
        },
        loads: MovingLoads {
            offsets_m: nominal.axles.iter().map(|a| a.x_m).collect(),
            loads_n: nominal.matrices()?.static_loads_n,
        },
        // The owner configures the data sheet's trailer and the intact bridge's frequency.
        design: ShippedDesign::for_vehicle(
            &case.id,
            case.span_m,
            f1_hz,
            nominal,
            Some(TrailerResonances::truck_trailer()),
        )?,
    })
}

/// Simulates and reduces every crossing of `case` (all states), in parallel.
pub fn simulate_case(case: &Case, case_index: usize, var: &Variation, seed: u64) -> Result<Pool> {
    simulate_states(case, case_index, var, seed, STATES.len())
}

/// As [`simulate_case`] for the first `state_count` states only; each crossing gets the same
/// road, trailer, speed and draws as in the full pool.
pub fn simulate_states(
    case: &Case,
    case_index: usize,
    var: &Variation,
    seed: u64,
    state_count: usize,
) -> Result<Pool> {
    let case_key = case_index as u64;
    let nominal = VehiclePreset::TruckTrailer.model()?;
    let vehicle = mismatched_vehicle(case.axle_mismatch_percent, seed ^ (case_key << 32))?;
    let bridges: Vec<Bridge> = STATES[..state_count.min(STATES.len())]
        .iter()
        .map(|s| bridge_for(case.span_m, s.damping_percent, s.crack_delta))
        .collect::<Result<_>>()?;
    let state_f1_hz: Vec<f64> = bridges
        .iter()
        .map(|b| b.frequencies_hz().first().copied().unwrap_or(f64::NAN))
        .collect();
    let f1_hz = state_f1_hz[0];
    let mut scenario = Scenario::default_crossing()?;
    scenario.bridge = bridges[0].config.clone();
    scenario.noise.percent = var.noise_percent;
    scenario.solver.tail_s = crate::shipped::tail_s(&AnalysisConfig::default());
    let len = vehicle.length_m();
    let road_seed = Rng::keyed(seed, &[0x20ad, case_key]).next_u64();
    let road = RoadProfile::iso8608(
        case.road,
        road_seed,
        -scenario.road.approach_m - len - 10.0,
        case.span_m + len + 10.0,
        &IsoSynthesis::default(),
    )?;
    let fs_hz = 1.0 / scenario.solver.dt_s;
    let setup = setup_for(case, f1_hz, &vehicle, &nominal, fs_hz)?;
    let jobs: Vec<(usize, usize)> = (0..bridges.len())
        .flat_map(|s| (0..case.pool_per_state).map(move |i| (s, i)))
        .collect();
    let reduced: Vec<Features> = jobs
        .par_iter()
        .map_init(PsdEngine::new, |engine, &(s, i)| {
            let mut rng = Rng::keyed(seed, &[0xc055, case_key, s as u64, i as u64]);
            let speed = rng.between(var.speed_min_mps, var.speed_max_mps);
            let v = drifted(&vehicle, var, &mut rng);
            let mut sc = scenario.clone();
            sc.motion = SpeedProfile::constant(speed);
            sc.noise.seed = Some(rng.next_u64());
            let crossing = sc
                .simulate_with(&bridges[s], &v, &road)
                .with_context(|| format!("{} state {} crossing {i}", case.id, STATES[s].id))?;
            let true_loads = MovingLoads {
                offsets_m: setup.loads.offsets_m.clone(),
                loads_n: v.matrices()?.static_loads_n,
            };
            extract(&crossing, speed, &setup, &true_loads, engine)
                .with_context(|| format!("{} state {} crossing {i}", case.id, STATES[s].id))
        })
        .collect::<Result<_>>()?;
    let mut states: Vec<Vec<Features>> = vec![Vec::new(); bridges.len()];
    for ((s, _), f) in jobs.iter().zip(reduced) {
        states[*s].push(f);
    }
    Ok(Pool {
        setup,
        state_f1_hz,
        states,
    })
}
