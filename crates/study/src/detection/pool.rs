//! The crossings of one world: its own ISO 8608 road of the case's class, its own trailer of
//! the type (each axle and body off the data sheet by the unit spread, drawn once), and for
//! each crossing its own day of the season (the bridge's temperature as a stiffness factor),
//! speed, payload, tyres, GNSS window error and sensor noise. Each crossing is simulated once
//! and read by the processor's own analysis (crate::shipped), the window placed by the
//! erroneous GNSS fix; trials later resample these readings.

use anyhow::{Context as _, Result};
use driveby_process::CrossingReport;
use driveby_vbi::{
    Bridge, BridgeConfig, Crack, Damping, DampingModel, IsoSynthesis, RoadProfile, Scenario,
    SpeedProfile, VehicleModel, VehiclePreset,
};
use driveby_wire::config::{AnalysisConfig, TrailerResonances};
use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::Serialize;

use super::cases::{Case, Plan, SEASON_DAYS, SEASONS, STATES, Variation, World};
use crate::rng::Rng;
use crate::shipped::{self, ShippedDesign};

/// Keys of the draws: every draw is keyed by one of these and the identity of what it is for.
const KEY_ROAD: u64 = 0x20ad;
const KEY_TRAILER: u64 = 0x7a11;
const KEY_TRIP: u64 = 0xc055;

/// One crossing as the study keeps it: what it was, and what the processor read of it.
#[derive(Debug, Clone, Serialize)]
pub struct Reading {
    pub world: usize,
    pub season: usize,
    pub state: usize,
    pub index: usize,
    /// Day of the year (0 = 1 January).
    pub day: f64,
    /// The bridge's frequency factor that day (season and weather), 1 = annual mean.
    pub frequency_factor: f64,
    /// Speed simulated, m/s.
    pub speed_true_mps: f64,
    /// GNSS error that placed the window, m.
    pub gnss_error_m: f64,
    /// Seeds of this crossing's road and noise (for the disjointness of the worlds).
    pub road_seed: u64,
    pub noise_seed: u64,
    /// What the processor made of it: its damping indicator, its speed, the indicator's
    /// expected fall, its peak frequency and peak PSD (None where it made no indicator).
    pub shipped: Option<ShippedPoint>,
    /// The processor's reason for making no indicator.
    pub refusal: Option<String>,
}

/// The processor's numbers of one crossing that the alarms compare.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ShippedPoint {
    pub value: f64,
    pub speed_mps: f64,
    pub expected_fall: f64,
    pub peak_freq_hz: f64,
    pub peak_psd: f64,
}

impl ShippedPoint {
    /// The numbers of a processor report, if it made an indicator.
    pub fn of(r: &CrossingReport) -> Option<Self> {
        let d = r.damping?;
        Some(Self {
            value: d.value,
            speed_mps: r.speed_mps,
            expected_fall: d.expected_fall,
            peak_freq_hz: r.peak_freq_hz?,
            peak_psd: d.peak_psd,
        })
    }
}

/// The readings of one world: `readings[season][state]` are that season's crossings of that
/// state (indexed by the plan's season and state lists).
pub struct WorldPool {
    pub world: World,
    pub readings: Vec<Vec<Vec<Reading>>>,
    /// The owner's configuration of this bridge (registry f1 = the annual mean).
    pub design: ShippedDesign,
}

/// The first natural frequency of the annual-mean intact bridge of `span_m`, Hz.
pub fn registry_f1_hz(span_m: f64) -> Result<f64> {
    let b = bridge(span_m, 2.0, 0.0, 1.0)?;
    b.frequencies_hz()
        .first()
        .copied()
        .context("the bridge has no modes")
}

/// The bridge of `span_m` with a damping ratio, a crack and its frequencies scaled by
/// `frequency_factor` (Young's modulus by its square: temperature stiffens or softens the
/// whole deck, unlike damage, which vbi's element factors model).
pub fn bridge(
    span_m: f64,
    damping_percent: f64,
    crack: f64,
    frequency_factor: f64,
) -> Result<Bridge> {
    let mut config = BridgeConfig::for_span(span_m);
    config.damping = Damping {
        model: DampingModel::default(),
        ratio_percent: damping_percent,
    };
    if crack > 0.0 {
        config.cracks = vec![Crack::paper(crack)];
    }
    let e_pa = config
        .properties()
        .context("the bridge's section")?
        .youngs_modulus_pa;
    config.youngs_modulus_pa = Some(e_pa * frequency_factor * frequency_factor);
    Bridge::build(&config).context("building the bridge")
}

/// A spread of `percent` (one standard deviation) as a factor, at least 0.5.
pub(crate) fn factor(percent: f64, rng: &mut Rng) -> f64 {
    (1.0 + percent / 100.0 * rng.normal()).max(0.5)
}

/// This world's trailer: the preset with each axle's properties and each body's mass off the
/// data sheet by the unit spread.
fn unit_vehicle(var: &Variation, rng: &mut Rng) -> Result<VehicleModel> {
    let mut v = VehiclePreset::TruckTrailer.model()?;
    unit_spread(&mut v, var.trailer_unit_percent, rng);
    Ok(v)
}

/// Each body's mass and each axle's properties off the data sheet by a spread of `percent`
/// (also the simulated fleet's units, crate::fleet).
pub(crate) fn unit_spread(v: &mut VehicleModel, percent: f64, rng: &mut Rng) {
    for body in &mut v.bodies {
        body.mass_kg *= factor(percent, rng);
    }
    for a in &mut v.axles {
        a.unsprung_mass_kg *= factor(percent, rng);
        a.suspension_stiffness_npm *= factor(percent, rng);
        a.suspension_damping_nspm *= factor(percent, rng);
        a.tyre_stiffness_npm *= factor(percent, rng);
    }
}

/// This trip's vehicle: payload, tyre pressure and suspension drift (also the simulated
/// fleet's, crate::fleet).
pub(crate) fn drifted(base: &VehicleModel, var: &Variation, rng: &mut Rng) -> VehicleModel {
    let mut v = base.clone();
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

/// The seed of world `w`'s road.
pub fn road_seed(seed: u64, w: &World) -> u64 {
    Rng::keyed(seed, &[KEY_ROAD, w.case as u64, w.index as u64]).next_u64()
}

/// Crossings a world of `case` simulates.
pub fn crossings_of(case: &Case, seasons: usize) -> usize {
    let per_season: usize = case
        .states
        .iter()
        .map(|&s| {
            if s == 0 {
                case.baseline_pool
            } else {
                case.changed_pool
            }
        })
        .sum();
    per_season * seasons
}

/// What the owner configures for `case`: the data sheet's trailer and the registry's
/// annual-mean frequency.
pub fn design_for(case: &Case) -> Result<ShippedDesign> {
    let nominal = VehiclePreset::TruckTrailer.model()?;
    ShippedDesign::for_vehicle(
        &case.id,
        case.span_m,
        registry_f1_hz(case.span_m)?,
        &nominal,
        Some(TrailerResonances::truck_trailer()),
    )
}

/// Simulates and reads every crossing of world `w`, in parallel, ticking `bar` per crossing.
pub fn simulate_world(plan: &Plan, w: World, seed: u64, bar: &ProgressBar) -> Result<WorldPool> {
    let case = plan
        .cases
        .get(w.case)
        .context("the world's case is not in the plan")?;
    let var = &plan.variation;
    let key = [w.case as u64, w.index as u64];
    let vehicle = unit_vehicle(var, &mut Rng::keyed(seed, &[KEY_TRAILER, key[0], key[1]]))?;
    let design = design_for(case)?;
    let mut scenario = Scenario::default_crossing()?;
    scenario.noise.percent = var.noise_percent;
    // The window may close up to three GNSS sigmas late: simulate that much longer.
    scenario.solver.tail_s =
        shipped::tail_s(&AnalysisConfig::default()) + 3.0 * var.gnss_error_m / var.speed_min_mps;
    let len = vehicle.length_m();
    let road_seed = road_seed(seed, &w);
    let road = RoadProfile::iso8608(
        case.road,
        road_seed,
        -scenario.road.approach_m - len - 10.0,
        case.span_m + len + 10.0,
        &IsoSynthesis::default(),
    )?;
    let mut jobs = Vec::new();
    for &season in &plan.seasons {
        for &state in &case.states {
            let n = if state == 0 {
                case.baseline_pool
            } else {
                case.changed_pool
            };
            jobs.extend((0..n).map(|i| (season, state, i)));
        }
    }
    let read: Vec<Reading> = jobs
        .par_iter()
        .map(|&(season, state, i)| {
            let id = [
                KEY_TRIP,
                key[0],
                key[1],
                season as u64,
                state as u64,
                i as u64,
            ];
            let mut rng = Rng::keyed(seed, &id);
            let day = SEASONS[season].first_day + SEASON_DAYS * rng.uniform();
            let frequency_factor =
                var.season_factor(day) * (1.0 + var.weather_percent / 100.0 * rng.normal());
            let speed = rng.between(var.speed_min_mps, var.speed_max_mps);
            let gnss_error_m = (var.gnss_error_m * rng.normal())
                .clamp(-3.0 * var.gnss_error_m, 3.0 * var.gnss_error_m);
            let v = drifted(&vehicle, var, &mut rng);
            let noise_seed = rng.next_u64();
            let st = STATES[state];
            let what = || format!("{} {} {} crossing {i}", case.id, SEASONS[season].id, st.id);
            let b = bridge(
                case.span_m,
                st.damping_percent,
                st.crack_delta,
                frequency_factor,
            )
            .with_context(what)?;
            let mut sc = scenario.clone();
            sc.bridge = b.config.clone();
            sc.motion = SpeedProfile::constant(speed);
            sc.noise.seed = Some(noise_seed);
            let crossing = sc.simulate_with(&b, &v, &road).with_context(what)?;
            let report =
                shipped::analyze_placed(&crossing, &design, gnss_error_m).with_context(what)?;
            bar.inc(1);
            let shipped = ShippedPoint::of(&report);
            let refusal = match shipped {
                Some(_) => None,
                None => Some(
                    report
                        .error
                        .clone()
                        .unwrap_or_else(|| "no indicator".into()),
                ),
            };
            Ok(Reading {
                world: w.index,
                season,
                state,
                index: i,
                day,
                frequency_factor,
                speed_true_mps: speed,
                gnss_error_m,
                road_seed,
                noise_seed,
                shipped,
                refusal,
            })
        })
        .collect::<Result<_>>()?;
    let mut readings = vec![vec![Vec::new(); case.states.len()]; plan.seasons.len()];
    for r in read {
        let si = plan.seasons.iter().position(|&s| s == r.season);
        let ki = case.states.iter().position(|&s| s == r.state);
        if let (Some(si), Some(ki)) = (si, ki) {
            readings[si][ki].push(r);
        }
    }
    Ok(WorldPool {
        world: w,
        readings,
        design,
    })
}
