//! The processor's alarm as it runs on the trailer, checked on the study's crossings. The
//! trials in [`super::trials`] read detection at a threshold fixed from hundreds of independent
//! null trials, which no bridge owner has; the processor instead calibrates its threshold on the
//! bridge's own crossings (driveby_process::baseline::change_alarm). Here each trial gives the
//! processor one baseline of distinct crossings and one sliding set, through the processor's own
//! functions, and counts how often it alarms: on the unchanged bridge (its real false-alarm
//! rate) and after each change (its real detection rate).

use anyhow::{Context as _, Result};
use driveby_dsp::roc::Proportion;
use driveby_process::baseline::change_alarm;
use driveby_wire::config::BaselineConfig;
use rayon::prelude::*;
use serde::Serialize;

use super::cases::{Plan, STATES};
use super::features::Features;
use super::pool::Pool;
use crate::rng::Rng;

/// The processor's alarm over one state of one case.
#[derive(Debug, Clone, Serialize)]
pub struct DeployedRow {
    pub state: &'static str,
    pub baseline_crossings: usize,
    pub sliding: usize,
    /// Alarms with the current set drawn from this state (from the baseline state: false
    /// alarms); `None` when the processor made too few indicators of this case's crossings to
    /// fill a baseline and a sliding set.
    pub alarms: Option<Proportion>,
    /// Crossings of this state the processor made an indicator of, of all simulated.
    pub with_indicator: usize,
    pub crossings: usize,
    /// The processor's reason for refusing a crossing of this state (the first one met).
    pub refusal: Option<String>,
}

/// The processor's own readings of a pool's crossings (crate::shipped), those it made an
/// indicator of: the value it compares, its speed and its expected fall.
fn shipped_points(pool: &[Features]) -> Vec<[f64; 3]> {
    pool.iter().filter_map(|f| f.shipped.point()).collect()
}

/// `n` distinct crossings of `pool` not among `taken` (a partial shuffle of the free ones).
fn distinct(pool: &[[f64; 3]], taken: &[usize], n: usize, rng: &mut Rng) -> Vec<usize> {
    let mut free: Vec<usize> = (0..pool.len()).filter(|i| !taken.contains(i)).collect();
    for k in 0..n.min(free.len()) {
        let j = k + rng.index(free.len() - k);
        free.swap(k, j);
    }
    free.truncate(n);
    free
}

/// Values, speeds and expected falls of the crossings `idx` of `pool`.
fn split(pool: &[[f64; 3]], idx: &[usize]) -> [Vec<f64>; 3] {
    let points: Vec<[f64; 3]> = idx.iter().map(|&i| pool[i]).collect();
    [0, 1, 2].map(|k| points.iter().map(|p| p[k]).collect())
}

/// Runs the processor's alarm `plan.trials` times on one case's pools, for every design.
pub fn run_case(
    pool: &Pool,
    plan: &Plan,
    case_index: usize,
    case_id: &str,
    seed: u64,
) -> Result<Vec<DeployedRow>> {
    let mut rows = Vec::new();
    for &[nb, m] in &plan.deployed {
        rows.extend(run_design(pool, plan, case_index, case_id, seed, nb, m)?);
    }
    Ok(rows)
}

fn run_design(
    pool: &Pool,
    plan: &Plan,
    case_index: usize,
    case_id: &str,
    seed: u64,
    nb: usize,
    m: usize,
) -> Result<Vec<DeployedRow>> {
    // Only the crossings the processor made an indicator of can enter its baseline or a
    // comparison; a bridge it refuses (a trailer resonance on f1, a peak on the band's edge)
    // leaves too few, and then the alarm cannot run: the rows say so instead.
    let states: Vec<Vec<[f64; 3]>> = pool.states.iter().map(|s| shipped_points(s)).collect();
    let rows = |alarms: &dyn Fn(usize) -> Option<Proportion>| -> Vec<DeployedRow> {
        STATES
            .iter()
            .enumerate()
            .map(|(s, state)| DeployedRow {
                state: state.id,
                baseline_crossings: nb,
                sliding: m,
                alarms: alarms(s),
                with_indicator: states[s].len(),
                crossings: pool.states[s].len(),
                refusal: pool.states[s]
                    .iter()
                    .find_map(|f| f.shipped.refusal.clone()),
            })
            .collect()
    };
    let base_pool = &states[0];
    if nb + m > base_pool.len() || states.iter().any(|p| p.len() < m) {
        note_refused(case_id, nb, m, &states);
        return Ok(rows(&|_| None));
    }
    // Per trial: alarm (true/false) for each state's sliding set against one baseline, at the
    // false-alarm rate the processor ships with.
    let shipped_far = BaselineConfig::default().false_alarm_rate;
    let design = ((nb as u64) << 32) | m as u64;
    let alarms: Vec<Vec<bool>> = (0..plan.trials)
        .into_par_iter()
        .map(|t| -> Result<Vec<bool>> {
            let key = [case_index as u64, design, t as u64];
            let mut rng = Rng::keyed(seed ^ 0xde91_0ed0, &key);
            let base = distinct(base_pool, &[], nb, &mut rng);
            let [bv, bs, bf] = split(base_pool, &base);
            (0..STATES.len())
                .map(|s| {
                    let taken: &[usize] = if s == 0 { &base } else { &[] };
                    let cur = distinct(&states[s], taken, m, &mut rng);
                    let [cv, cs, cf] = split(&states[s], &cur);
                    let (stat, threshold) =
                        change_alarm(case_id, [&bv, &bs, &bf], [&cv, &cs, &cf], shipped_far)
                            .context("change statistic and alarm threshold")?;
                    Ok(stat > threshold)
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    let rates: Vec<Proportion> = (0..STATES.len())
        .map(|s| {
            let hits = alarms.iter().filter(|a| a[s]).count();
            Proportion::wilson(hits, alarms.len(), 0.95)
        })
        .collect::<Result<_, _>>()?;
    Ok(rows(&|s| rates.get(s).copied()))
}

/// Says on standard error why the processor's alarm could not run on a case.
fn note_refused(case_id: &str, nb: usize, m: usize, states: &[Vec<[f64; 3]>]) {
    let counts: Vec<String> = states.iter().map(|s| s.len().to_string()).collect();
    eprintln!(
        "detection: {case_id}: the processor made too few indicators (per state: {}) for a \
         baseline of {nb} and a sliding set of {m}; its alarm is not run on this case",
        counts.join(", ")
    );
}
