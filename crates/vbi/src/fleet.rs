//! Fleet (Monte Carlo) sampling after the paper's study: every property of the vehicle drawn
//! with an overall normal scatter, and the two instrumented axles, nominally identical, sharing
//! that draw and differing from each other by a separate, smaller scatter.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{Result, VbiError};
use crate::vehicle::VehicleModel;

/// Relative scatters (standard deviations) in percent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetScatter {
    /// Scatter of every mass, inertia, stiffness and damping across the fleet (paper: 10 %).
    pub overall_percent: f64,
    /// Scatter between the two sensor axles of one vehicle (paper: 0.5 % and 1 %).
    pub axle_percent: f64,
}

impl FleetScatter {
    fn validate(&self) -> Result<()> {
        for (key, v) in [
            ("fleet.overall_percent", self.overall_percent),
            ("fleet.axle_percent", self.axle_percent),
        ] {
            if !(v.is_finite() && (0.0..=30.0).contains(&v)) {
                return Err(VbiError::config(
                    key,
                    format!("must lie in [0, 30] %, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Draws `count` vehicles around `base`, seeded. Positions are not scattered.
///
/// Each factor is 1 + s N(0, 1), floored at 0.2 so no property can turn non-physical.
pub fn sample_fleet(
    base: &VehicleModel,
    count: usize,
    scatter: FleetScatter,
    seed: u64,
) -> Result<Vec<VehicleModel>> {
    scatter.validate()?;
    base.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut draw = |percent: f64| -> f64 {
        let z: f64 = StandardNormal.sample(&mut rng);
        (1.0 + percent / 100.0 * z).max(0.2)
    };
    let sensors = base.sensor_axles.map(|[a, b]| [a - 1, b - 1]);
    let mut fleet = Vec::with_capacity(count);
    for _ in 0..count {
        let mut v = base.clone();
        for body in &mut v.bodies {
            body.mass_kg *= draw(scatter.overall_percent);
            if let Some(i) = body.pitch_inertia_kgm2.as_mut() {
                *i *= draw(scatter.overall_percent);
            }
        }
        // Five properties per axle: unsprung mass, suspension k and c, tyre k and c.
        let shared: [f64; 5] = std::array::from_fn(|_| draw(scatter.overall_percent));
        for (i, axle) in v.axles.iter_mut().enumerate() {
            let is_sensor = sensors.is_some_and(|s| s.contains(&i));
            let f: [f64; 5] = if is_sensor {
                std::array::from_fn(|k| shared[k] * draw(scatter.axle_percent))
            } else {
                std::array::from_fn(|_| draw(scatter.overall_percent))
            };
            axle.unsprung_mass_kg *= f[0];
            axle.suspension_stiffness_npm *= f[1];
            axle.suspension_damping_nspm *= f[2];
            axle.tyre_stiffness_npm *= f[3];
            axle.tyre_damping_nspm *= f[4];
        }
        fleet.push(v);
    }
    Ok(fleet)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::VehiclePreset;

    #[test]
    fn sensor_axles_share_the_overall_draw_and_differ_by_the_axle_scatter() {
        let base = VehiclePreset::TruckTrailer.model().expect("preset");
        let scatter = FleetScatter {
            overall_percent: 10.0,
            axle_percent: 1.0,
        };
        let fleet = sample_fleet(&base, 400, scatter, 11).expect("fleet");
        let rel = |v: &VehicleModel, i: usize| {
            v.axles[i].tyre_stiffness_npm / base.axles[i].tyre_stiffness_npm
        };
        let spread = |xs: &[f64]| {
            let m = xs.iter().sum::<f64>() / xs.len() as f64;
            (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / xs.len() as f64).sqrt()
        };
        let overall: Vec<f64> = fleet.iter().map(|v| rel(v, 3)).collect();
        let between: Vec<f64> = fleet.iter().map(|v| rel(v, 4) / rel(v, 3)).collect();
        let s_overall = spread(&overall);
        let s_between = spread(&between);
        assert!((s_overall - 0.10).abs() < 0.015, "overall {s_overall}");
        // Ratio of two independent 1 % factors: sqrt(2) %.
        assert!((s_between - 0.0141).abs() < 0.002, "between {s_between}");
        let again = sample_fleet(&base, 400, scatter, 11).expect("fleet");
        assert_eq!(fleet, again);
    }
}
