//! Where the shipped indicator's crossing-to-crossing scatter comes from. The headline bridge's
//! unchanged state is simulated again with one nuisance at a time (same road, trailer and
//! speeds), and each run's scatter is the root mean square of the leave-one-out speed-matched
//! residuals that the processor's statistic weighs. Also: how much the damping change itself
//! moves the indicator at each speed, by the moving-load prediction, which bounds what
//! weighting crossings by that sensitivity could add.

use anyhow::{Context as _, Result};
use driveby_dsp::excitation::ModeOne;
use driveby_dsp::indicators::find_peak;
use driveby_dsp::normalise::leave_one_out_residuals;
use driveby_dsp::psd::PsdEngine;
use serde::Serialize;

use super::cases::{Case, STATES, Variation};
use super::features::{Features, Setup, predicted_spectrum};
use super::pool::simulate_states;

/// One run of the budget: the nuisances it keeps, and the scatter they leave.
#[derive(Debug, Clone, Serialize)]
pub struct BudgetRow {
    pub source: &'static str,
    pub crossings: usize,
    /// RMS of the leave-one-out speed-matched residuals of ln(peak / predicted peak).
    pub residual_rms: f64,
    /// This run's residual variance over the run with every nuisance.
    pub variance_share: f64,
}

/// The predicted drop of the indicator for the headline change, over the speed range.
#[derive(Debug, Clone, Serialize)]
pub struct Sensitivity {
    pub from_damping_percent: f64,
    pub to_damping_percent: f64,
    /// ln(predicted peak at the changed damping / at the baseline damping), at each speed.
    pub speeds_mps: Vec<f64>,
    pub ln_change: Vec<f64>,
    /// 1 + CV^2 of the sensitivity over the speeds: the largest factor by which weighting each
    /// crossing by its own sensitivity could shorten the crossings needed (optimal weights
    /// against the equal ones, for speeds spread evenly).
    pub weighting_gain_bound: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ErrorBudget {
    pub case: String,
    pub rows: Vec<BudgetRow>,
    /// Sum of the single-nuisance variances (less the floor each of them includes) over the
    /// all-nuisance variance: near 1 when the sources add independently.
    pub parts_over_all: f64,
    pub sensitivity: Sensitivity,
}

/// The run with the trailer's sensor-axle mismatch alone.
pub const MISMATCH_RUN: &str = "sensor-axle mismatch";
/// The run with the sensor noise alone.
pub const NOISE_RUN: &str = "sensor noise";

/// The budget's runs: a name and the nuisances (variation and axle mismatch) it keeps.
fn runs(all: &Variation, mismatch_percent: f64) -> Vec<(&'static str, Variation, f64)> {
    let none = Variation {
        truck_load_percent: 0.0,
        trailer_load_percent: 0.0,
        tyre_common_percent: 0.0,
        tyre_each_percent: 0.0,
        suspension_percent: 0.0,
        noise_percent: 0.0,
        ..*all
    };
    vec![
        ("none (speed only)", none, 0.0),
        (
            NOISE_RUN,
            Variation {
                noise_percent: all.noise_percent,
                ..none
            },
            0.0,
        ),
        (MISMATCH_RUN, none, mismatch_percent),
        (
            "truck payload",
            Variation {
                truck_load_percent: all.truck_load_percent,
                ..none
            },
            0.0,
        ),
        (
            "trailer load, tyres, suspension",
            Variation {
                trailer_load_percent: all.trailer_load_percent,
                tyre_common_percent: all.tyre_common_percent,
                tyre_each_percent: all.tyre_each_percent,
                suspension_percent: all.suspension_percent,
                ..none
            },
            0.0,
        ),
        (
            "all of them (the study's crossings)",
            *all,
            mismatch_percent,
        ),
    ]
}

/// The scatter of the processor's own indicator (crate::shipped) around its speed trend.
fn residual_rms(xs: &[Features]) -> Result<f64> {
    let (values, speeds): (Vec<f64>, Vec<f64>) = xs
        .iter()
        .filter_map(|x| x.shipped.point().map(|[v, s, _]| (v, s)))
        .unzip();
    let r = leave_one_out_residuals(&values, &speeds).context("leave-one-out residuals")?;
    Ok((r.iter().map(|r| r * r).sum::<f64>() / r.len() as f64).sqrt())
}

/// Runs the budget on `case` with `crossings` unchanged-state crossings per run.
pub fn run(
    case: &Case,
    case_index: usize,
    var: &Variation,
    seed: u64,
    crossings: usize,
) -> Result<ErrorBudget> {
    let mut rows = Vec::new();
    let mut setup = None;
    for (source, v, mismatch) in runs(var, case.axle_mismatch_percent) {
        let run_case = Case {
            axle_mismatch_percent: mismatch,
            pool_per_state: crossings,
            ..case.clone()
        };
        let pool = simulate_states(&run_case, case_index, &v, seed, 1)
            .with_context(|| format!("error budget run '{source}'"))?;
        let xs = pool.states.first().context("no baseline crossings")?;
        rows.push(BudgetRow {
            source,
            crossings: xs.len(),
            residual_rms: residual_rms(xs)?,
            variance_share: f64::NAN,
        });
        setup = Some(pool.setup);
    }
    let all = rows.last().map_or(f64::NAN, |r| r.residual_rms.powi(2));
    for r in &mut rows {
        r.variance_share = r.residual_rms.powi(2) / all;
    }
    let floor = rows.first().map_or(0.0, |r| r.residual_rms.powi(2));
    let parts: f64 = rows[1..rows.len() - 1]
        .iter()
        .map(|r| r.residual_rms.powi(2) - floor)
        .sum::<f64>()
        + floor;
    let setup = setup.context("the budget ran no crossings")?;
    Ok(ErrorBudget {
        case: case.id.clone(),
        rows,
        parts_over_all: parts / all,
        sensitivity: sensitivity(&setup, var)?,
    })
}

/// The moving-load prediction's ln peak drop from the baseline damping to the headline state's,
/// at 17 speeds spread over the study's range.
fn sensitivity(setup: &Setup, var: &Variation) -> Result<Sensitivity> {
    let (from, to) = (
        STATES[0].damping_percent,
        STATES[super::cases::HEADLINE_STATE].damping_percent,
    );
    let offsets = &setup.loads.offsets_m;
    let [f, r] = setup.sensors;
    let sensor_offsets_m = [offsets[f] - offsets[0], offsets[r] - offsets[0]];
    let mut engine = PsdEngine::new();
    let mut ln_peak = |speed: f64, damping_percent: f64| -> Result<f64> {
        let mode = ModeOne {
            damping_ratio: damping_percent / 100.0,
            ..setup.mode
        };
        let fs_hz = setup.grid.fs_hz;
        let spec = predicted_spectrum(
            &mode,
            &setup.loads,
            speed,
            fs_hz,
            sensor_offsets_m,
            &mut engine,
        )?;
        Ok(find_peak(&spec, setup.band)?.bin_psd.ln())
    };
    let speeds: Vec<f64> = (0..17)
        .map(|i| var.speed_min_mps + (var.speed_max_mps - var.speed_min_mps) * i as f64 / 16.0)
        .collect();
    let ln_change = speeds
        .iter()
        .map(|&v| Ok(ln_peak(v, to)? - ln_peak(v, from)?))
        .collect::<Result<Vec<f64>>>()
        .context("the predicted sensitivity to damping")?;
    let n = ln_change.len() as f64;
    let mean = ln_change.iter().sum::<f64>() / n;
    let var_s = ln_change.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n;
    Ok(Sensitivity {
        from_damping_percent: from,
        to_damping_percent: to,
        speeds_mps: speeds,
        ln_change,
        weighting_gain_bound: 1.0 + var_s / (mean * mean),
    })
}
