//! The simulation cases of the paper study: one value per crossing to simulate, and the plan
//! that lists them (full or quick), shared between the study parts so no crossing runs twice.

use std::collections::BTreeMap;

use anyhow::{Context, Result};
use driveby_vbi::{
    DampingModel, FleetScatter, RoadClass, RoadSurface, VehicleModel, VehiclePreset, sample_fleet,
};

/// Bridge damping levels of the paper, percent.
pub const DAMPING_PERCENT: [f64; 6] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
/// Crack depths of the paper (delta = crack depth / beam depth).
pub const CRACK_DELTAS: [f64; 6] = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
/// Speeds of the paper's speed study, m/s.
pub const SPEEDS_MPS: [f64; 3] = [14.0, 20.0, 28.0];
/// Spans of the paper's span study, m.
pub const SPANS_M: [f64; 4] = [10.0, 15.0, 20.0, 25.0];
/// Road classes of the paper's roughness study.
pub const ROADS: [RoadClass; 3] = [RoadClass::A, RoadClass::B, RoadClass::C];
/// The paper's measurement noise level, percent of each channel's standard deviation.
pub const NOISE_PERCENT: f64 = 2.0;
/// The paper's overall fleet scatter, percent.
pub const FLEET_OVERALL_PERCENT: f64 = 10.0;
/// The paper's two between-axle scatters, percent.
pub const FLEET_AXLE_PERCENT: [f64; 2] = [0.5, 1.0];
/// Speed of the slow crack study, m/s.
pub const SLOW_SPEED_MPS: f64 = 1.0;
/// The simulator's default shortest road wavenumber, cycle/m.
pub const DEFAULT_ROAD_N_MAX: f64 = 4.0;
/// The finer road of the 1 m/s sensitivity run, cycle/m: at 1 m/s a road band-limited to
/// 4 cycle/m excites nothing above 4 Hz, below the bridge frequency.
pub const FINE_ROAD_N_MAX: f64 = 8.0;
/// The paper's base case: speed, span.
pub const BASE_SPEED_MPS: f64 = 20.0;
pub const BASE_SPAN_M: f64 = 15.0;

/// Which vehicle a case drives.
#[derive(Debug, Clone, PartialEq)]
pub enum VehicleChoice {
    Preset(VehiclePreset),
    /// Member `member` of the fleet drawn with this between-axle scatter.
    Fleet {
        axle_percent: f64,
        member: usize,
    },
}

impl VehicleChoice {
    /// Name used in summary.json and the report.
    pub fn label(&self) -> String {
        match self {
            Self::Preset(p) => p.name().to_string(),
            Self::Fleet {
                axle_percent,
                member,
            } => format!("fleet-axle{axle_percent}pct-{member:02}"),
        }
    }
}

/// One crossing to simulate, and what to keep from it.
#[derive(Debug, Clone)]
pub struct Case {
    pub vehicle: VehicleChoice,
    pub model: VehicleModel,
    pub speed_mps: f64,
    pub road: RoadSurface,
    pub road_seed: u64,
    pub approach_m: f64,
    pub span_m: f64,
    pub damping_model: DampingModel,
    pub damping_percent: f64,
    pub crack_delta: f64,
    /// Shortest road wavelength's wavenumber, cycle/m (the simulator's default is 4).
    pub road_n_max_cycle_per_m: f64,
    /// Settling drive before the run, s (automatic when absent).
    pub settle_s: Option<f64>,
    /// Keep the spectra (for a PSD figure).
    pub keep_spectra: bool,
    /// Keep the bridge displacement under the sensor axles (Fig. 3).
    pub keep_displacement: bool,
    /// Noise realisations of the difference signal to analyse (0: none).
    pub noise_realisations: usize,
}

impl Case {
    /// Identity of the crossing (what it simulates, not what is kept).
    pub fn key(&self) -> String {
        format!(
            "{}|{}|{}|{}|{}|{}|{}|{}|{}|{}",
            self.vehicle.label(),
            self.speed_mps,
            self.road,
            self.road_seed,
            self.approach_m,
            self.span_m,
            self.damping_model.name(),
            self.damping_percent,
            self.crack_delta,
            self.road_n_max_cycle_per_m
        )
    }
}

/// How big the study is.
#[derive(Debug, Clone, Copy)]
pub struct PlanSize {
    pub fleet_members: usize,
    pub noise_realisations: usize,
    pub extra_road_seeds: usize,
    /// Damping levels used outside the quarter-pair part (the quick mode thins them).
    pub damping_levels: &'static [f64],
    pub approach_m: f64,
    pub slow_approach_m: f64,
    /// Crack depths of the 20 m/s runs.
    pub crack_deltas: &'static [f64],
    /// Crack depths of the 1 m/s runs.
    pub slow_crack_deltas: &'static [f64],
    /// Settling drive before each run; the simulator's automatic choice when absent.
    pub settle_s: Option<f64>,
}

impl PlanSize {
    pub fn full() -> Self {
        Self {
            fleet_members: 50,
            noise_realisations: 50,
            extra_road_seeds: 4,
            damping_levels: &DAMPING_PERCENT,
            approach_m: 100.0,
            slow_approach_m: 100.0,
            crack_deltas: &CRACK_DELTAS,
            slow_crack_deltas: &CRACK_DELTAS,
            settle_s: None,
        }
    }

    /// Small enough for a debug-build test: everything present, thinned.
    pub fn quick() -> Self {
        Self {
            fleet_members: 2,
            noise_realisations: 5,
            extra_road_seeds: 0,
            damping_levels: &[0.0, 5.0],
            approach_m: 20.0,
            slow_approach_m: 2.0,
            crack_deltas: &[0.0, 0.5],
            slow_crack_deltas: &[0.0],
            settle_s: Some(4.0),
        }
    }
}

/// The deduplicated list of crossings plus the fleets' vehicles.
pub struct Plan {
    pub cases: Vec<Case>,
    pub size: PlanSize,
    pub seed: u64,
    pub quick: bool,
}

impl Plan {
    /// Builds the plan of the paper study.
    pub fn paper(seed: u64, quick: bool) -> Result<Self> {
        let size = if quick {
            PlanSize::quick()
        } else {
            PlanSize::full()
        };
        let quarter = VehiclePreset::QuarterPair
            .model()
            .context("loading the quarter-pair preset")?;
        let truck = VehiclePreset::TruckTrailer
            .model()
            .context("loading the truck-trailer preset")?;
        let base = |vehicle: VehiclePreset, model: &VehicleModel| Case {
            vehicle: VehicleChoice::Preset(vehicle),
            model: model.clone(),
            speed_mps: BASE_SPEED_MPS,
            road: RoadSurface::Iso(RoadClass::A),
            road_seed: seed,
            approach_m: size.approach_m,
            span_m: BASE_SPAN_M,
            damping_model: DampingModel::Rayleigh,
            damping_percent: 0.0,
            crack_delta: 0.0,
            road_n_max_cycle_per_m: DEFAULT_ROAD_N_MAX,
            settle_s: size.settle_s,
            keep_spectra: false,
            keep_displacement: false,
            noise_realisations: 0,
        };
        let mut cases: Vec<Case> = Vec::new();
        // Figs. 3, 5, 6: the quarter pair with every damping level, both damping models.
        for model in [DampingModel::Rayleigh, DampingModel::Hysteresis] {
            let levels: &[f64] = if model == DampingModel::Rayleigh {
                &DAMPING_PERCENT
            } else {
                size.damping_levels
            };
            for &xi in levels {
                let mut c = base(VehiclePreset::QuarterPair, &quarter);
                c.damping_model = model;
                c.damping_percent = xi;
                c.keep_spectra = true;
                c.keep_displacement = model == DampingModel::Rayleigh;
                cases.push(c);
            }
        }
        // Figs. 7, 8, Table 3: cracks at 20 and 1 m/s (truck-trailer, undamped beam).
        for (speed, approach) in [
            (BASE_SPEED_MPS, size.approach_m),
            (SLOW_SPEED_MPS, size.slow_approach_m),
        ] {
            let deltas: &[f64] = if speed == SLOW_SPEED_MPS {
                size.slow_crack_deltas
            } else {
                size.crack_deltas
            };
            for &delta in deltas {
                let mut c = base(VehiclePreset::TruckTrailer, &truck);
                c.speed_mps = speed;
                c.approach_m = approach;
                c.crack_delta = delta;
                c.keep_spectra = true;
                cases.push(c);
            }
        }
        for &delta in size.slow_crack_deltas {
            let mut c = base(VehiclePreset::TruckTrailer, &truck);
            c.speed_mps = SLOW_SPEED_MPS;
            c.approach_m = size.slow_approach_m;
            c.crack_delta = delta;
            c.road_n_max_cycle_per_m = FINE_ROAD_N_MAX;
            c.keep_spectra = true;
            cases.push(c);
        }
        let tt = |speed: f64, road: RoadSurface, span: f64, xi: f64| {
            let mut c = base(VehiclePreset::TruckTrailer, &truck);
            c.speed_mps = speed;
            c.road = road;
            c.span_m = span;
            c.damping_percent = xi;
            c
        };
        let a = RoadSurface::Iso(RoadClass::A);
        for &xi in size.damping_levels {
            // Fig. 10 (base case, all four spectra kept) and the smooth-road control.
            let mut c = tt(BASE_SPEED_MPS, a, BASE_SPAN_M, xi);
            c.keep_spectra = true;
            cases.push(c);
            cases.push(tt(BASE_SPEED_MPS, RoadSurface::Smooth, BASE_SPAN_M, xi));
            // Figs. 11, 12, the span study, and their noisy versions (Figs. 14, 15).
            for &v in &SPEEDS_MPS {
                let mut c = tt(v, a, BASE_SPAN_M, xi);
                c.noise_realisations = size.noise_realisations;
                cases.push(c);
            }
            for &r in &ROADS {
                let mut c = tt(BASE_SPEED_MPS, RoadSurface::Iso(r), BASE_SPAN_M, xi);
                c.noise_realisations = size.noise_realisations;
                cases.push(c);
            }
            for &span in &SPANS_M {
                let mut c = tt(BASE_SPEED_MPS, a, span, xi);
                c.noise_realisations = size.noise_realisations;
                cases.push(c);
            }
            // Other random class A profiles ("found to have no effect").
            for s in 1..=size.extra_road_seeds as u64 {
                let mut c = tt(BASE_SPEED_MPS, a, BASE_SPAN_M, xi);
                c.road_seed = seed.wrapping_add(100 * s);
                cases.push(c);
            }
        }
        // Fig. 16: the fleets, every member at every damping level, same road and bridge. The
        // two fleets are paired: one seed, so member k of each is the same vehicle (the same
        // normal draws) and only the between-axle scatter that multiplies them differs.
        let fleet_seed = seed.wrapping_mul(31).wrapping_add(7);
        for &axle_percent in &FLEET_AXLE_PERCENT {
            let scatter = FleetScatter {
                overall_percent: FLEET_OVERALL_PERCENT,
                axle_percent,
            };
            let fleet = sample_fleet(&truck, size.fleet_members, scatter, fleet_seed)
                .context("sampling the fleet")?;
            for (member, model) in fleet.into_iter().enumerate() {
                for &xi in size.damping_levels {
                    let mut c = tt(BASE_SPEED_MPS, a, BASE_SPAN_M, xi);
                    c.vehicle = VehicleChoice::Fleet {
                        axle_percent,
                        member,
                    };
                    c.model = model.clone();
                    cases.push(c);
                }
            }
        }
        Ok(Self {
            cases: dedupe(cases),
            size,
            seed,
            quick,
        })
    }
}

/// Merges cases that simulate the same crossing, keeping every output any of them asked for.
fn dedupe(cases: Vec<Case>) -> Vec<Case> {
    let mut by_key: BTreeMap<String, Case> = BTreeMap::new();
    let mut order = Vec::new();
    for c in cases {
        let key = c.key();
        match by_key.get_mut(&key) {
            Some(kept) => {
                kept.keep_spectra |= c.keep_spectra;
                kept.keep_displacement |= c.keep_displacement;
                kept.noise_realisations = kept.noise_realisations.max(c.noise_realisations);
            }
            None => {
                order.push(key.clone());
                by_key.insert(key, c);
            }
        }
    }
    order
        .into_iter()
        .filter_map(|k| by_key.remove(&k))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Member k of the 0.5 % fleet and member k of the 1 % fleet are the same vehicle: the
    /// same body and non-sensor draws, and sensor axles whose departure from their shared draw
    /// is exactly twice as large in the 1 % fleet.
    #[test]
    fn the_two_fleets_are_the_same_vehicles_with_only_the_axle_scatter_changed() {
        let plan = Plan::paper(1, true).expect("plan");
        let member = |pct: f64, k: usize| {
            plan.cases
                .iter()
                .find(|c| {
                    c.vehicle
                        == VehicleChoice::Fleet {
                            axle_percent: pct,
                            member: k,
                        }
                })
                .map(|c| c.model.clone())
                .expect("fleet member")
        };
        let base = VehiclePreset::TruckTrailer.model().expect("preset");
        let [s0, s1] = base
            .sensor_axles
            .map(|[a, b]| [a - 1, b - 1])
            .expect("sensors");
        for k in 0..plan.size.fleet_members {
            let (half, one) = (member(0.5, k), member(1.0, k));
            assert_ne!(half, base);
            for (a, b) in half.bodies.iter().zip(&one.bodies) {
                assert_eq!(a.mass_kg, b.mass_kg, "member {k}");
            }
            assert_eq!(half.axles[0], one.axles[0], "member {k}: a truck axle");
            // The sensor axles' tyre stiffness ratio is (1 + 0.005 z0) / (1 + 0.005 z1) in the
            // first fleet and the same with 0.01 in the second: the same z, twice the spread.
            let ratio = |v: &VehicleModel| {
                v.axles[s0].tyre_stiffness_npm / v.axles[s1].tyre_stiffness_npm - 1.0
            };
            let (r_half, r_one) = (ratio(&half), ratio(&one));
            assert!(r_half != 0.0, "member {k}");
            assert!(
                (r_one / r_half - 2.0).abs() < 0.05,
                "member {k}: {r_half} vs {r_one}"
            );
        }
    }
}
