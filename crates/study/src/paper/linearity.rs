//! The paper's linearity check (Fig. 4, claim C02): two identical quarter cars crossing the
//! bridge 2 m apart, and one quarter car driven by the difference of their inputs (road plus
//! bridge deflection under each wheel) on a rigid road. By linearity the single car's
//! acceleration is the difference of the pair's; the check measures how exactly.

use anyhow::{Context, Result};
use driveby_vbi::{
    Bridge, BridgeConfig, RoadClass, RoadProfile, RunSpan, SolverSettings, SpeedProfile,
    VehicleBlock, VehiclePreset, run,
};
use serde::Serialize;

use super::cases::{BASE_SPEED_MPS, DEFAULT_ROAD_N_MAX};

/// What the check measured.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Linearity {
    /// Bridge damping of the run, percent.
    pub damping_percent: f64,
    /// RMS of the difference of the pair's axle accelerations, m/s^2.
    pub difference_rms_mps2: f64,
    /// RMS of (that difference - the single car's acceleration), m/s^2.
    pub mismatch_rms_mps2: f64,
    /// Their ratio.
    pub mismatch_relative: f64,
    /// Samples compared (after the start transient).
    pub samples: usize,
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// Runs the check on the paper's bridge at 20 m/s over a class A road of `seed`.
pub fn check(seed: u64, damping_percent: f64) -> Result<Linearity> {
    let mut cfg = BridgeConfig::paper();
    cfg.damping.ratio_percent = damping_percent;
    let bridge = Bridge::build(&cfg)?;
    let pair = VehicleBlock::from_model(&VehiclePreset::QuarterPair.model()?)?;
    let one = VehicleBlock::from_model(&VehiclePreset::Quarter.model()?)?;
    let speed = BASE_SPEED_MPS;
    let motion = SpeedProfile::constant(speed);
    // Both runs start quasi-static (no settling drive): by linearity their start states then
    // differ exactly as the single car's does.
    let settings = SolverSettings {
        settle_s: Some(0.0),
        ..Default::default()
    };
    let x_start_m = -20.0;
    let duration_s = (cfg.span_m - x_start_m + 5.0) / speed;
    let span = RunSpan {
        x_start_front_m: x_start_m,
        duration_s,
    };
    let synthesis = driveby_vbi::IsoSynthesis {
        n_max_cycle_per_m: DEFAULT_ROAD_N_MAX,
        ..Default::default()
    };
    let road = RoadProfile::iso8608(RoadClass::A, seed, x_start_m - 10.0, 40.0, &synthesis)?;
    let both = run(&bridge, &pair, &road, motion, span, &settings).context("the pair's run")?;
    let input = |i: usize| -> Result<Vec<f64>> {
        let a = both.axles.get(i).context("the pair has two axles")?;
        Ok(a.road_m
            .iter()
            .zip(&a.bridge_defl_m)
            .map(|(r, w)| r + w)
            .collect())
    };
    let (e1, e2) = (input(0)?, input(1)?);
    // The single car drives far from the bridge (so the deck never moves under it) over a
    // profile that is the pair's input difference.
    let x_ref_m = -10_000.0;
    let profile = RoadProfile::Samples {
        x_m: both.t_s.iter().map(|t| x_ref_m + speed * t).collect(),
        h_m: e1.iter().zip(&e2).map(|(a, b)| a - b).collect(),
    };
    let single_span = RunSpan {
        x_start_front_m: x_ref_m,
        ..span
    };
    let single =
        run(&bridge, &one, &profile, motion, single_span, &settings).context("the single run")?;
    let diff: Vec<f64> = both.axles[0]
        .accel_mps2
        .iter()
        .zip(&both.axles[1].accel_mps2)
        .map(|(a, b)| a - b)
        .collect();
    let single_acc = &single
        .axles
        .first()
        .context("the single car's axle")?
        .accel_mps2;
    let err: Vec<f64> = diff.iter().zip(single_acc).map(|(a, b)| a - b).collect();
    // The first second holds the start transient of the initial velocity, which the single car
    // takes from its piecewise-linear input rather than the road's exact slope.
    let skip = ((1.0 / settings.dt_s) as usize).min(err.len());
    let (e, d) = (&err[skip..], &diff[skip..]);
    let (mismatch, difference) = (rms(e), rms(d));
    Ok(Linearity {
        damping_percent,
        difference_rms_mps2: difference,
        mismatch_rms_mps2: mismatch,
        mismatch_relative: mismatch / difference,
        samples: e.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The single car reproduces the pair's difference to the time-stepping's accuracy (the
    /// vbi superposition test measures 9e-4), from two distinct runs.
    #[test]
    fn one_car_on_the_input_difference_is_the_pairs_difference() {
        let l = check(1, 2.0).expect("check");
        assert!(l.difference_rms_mps2 > 1e-3, "{l:?}");
        assert!(l.mismatch_relative < 0.01, "{l:?}");
        assert!(l.mismatch_rms_mps2 > 0.0, "two runs, not one: {l:?}");
    }
}
