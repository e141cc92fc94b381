//! Repeated trials from the simulated pools. A trial draws N baseline crossings and N current
//! crossings (with replacement, so a trial's spread is that of N independent crossings) and
//! evaluates every indicator's statistic. Null trials draw both sets from the baseline pool;
//! their statistics fix the 5 % false-alarm threshold, and the changed trials' statistics above
//! it are detections.

use anyhow::{Context as _, Result};
use driveby_dsp::roc::{OperatingPoint, auc, operating_point, roc_curve};
use driveby_dsp::stats::special::student_t_sf;
use rayon::prelude::*;
use serde::Serialize;

use super::cases::{HEADLINE_STATE, Plan, STATES};
use super::features::Features;
use super::indicators::Indicator;
use super::pool::Pool;
use crate::rng::Rng;

/// One (state, N, indicator) result (serialised compactly, four significant digits).
#[derive(Debug, Clone)]
pub struct Cell {
    pub state: &'static str,
    pub crossings: usize,
    pub indicator: &'static str,
    pub auc: f64,
    pub operating_point: OperatingPoint,
}

/// `x` rounded to four significant digits (keeps detection.json small).
pub fn sig4(x: f64) -> f64 {
    format!("{x:.3e}").parse().unwrap_or(x)
}

impl Serialize for Cell {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let op = &self.operating_point;
        let mut st = s.serialize_struct("Cell", 10)?;
        st.serialize_field("state", self.state)?;
        st.serialize_field("n", &self.crossings)?;
        st.serialize_field("indicator", self.indicator)?;
        st.serialize_field("auc", &sig4(self.auc))?;
        st.serialize_field("pd", &sig4(op.detection.rate))?;
        st.serialize_field("pd_lo", &sig4(op.detection.lo))?;
        st.serialize_field("pd_hi", &sig4(op.detection.hi))?;
        st.serialize_field("trials", &op.detection.trials)?;
        st.serialize_field("far", &sig4(op.false_alarm.rate))?;
        st.serialize_field("threshold", &sig4(op.threshold))?;
        st.end()
    }
}

/// An ROC curve kept for plotting.
#[derive(Debug, Clone, Serialize)]
pub struct Curve {
    pub state: &'static str,
    pub crossings: usize,
    pub indicator: &'static str,
    /// (false-alarm rate, detection rate), thinned.
    pub points: Vec<(f64, f64)>,
}

/// Calibration of the t statistic against its nominal Student threshold.
#[derive(Debug, Clone, Serialize)]
pub struct Calibration {
    pub crossings: usize,
    /// Nominal one-sided 5 % threshold of -t (Student, N - 2 degrees of freedom).
    pub nominal_threshold: f64,
    /// Empirical false-alarm rate of the null trials at that threshold.
    pub false_alarm_rate: f64,
}

/// All trial results of one case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseTrials {
    pub cells: Vec<Cell>,
    pub curves: Vec<Curve>,
    pub t_calibration: Vec<Calibration>,
}

fn draw<'a>(pool: &'a [Features], n: usize, rng: &mut Rng) -> Vec<&'a Features> {
    (0..n).map(|_| &pool[rng.index(pool.len())]).collect()
}

fn thin(points: Vec<(f64, f64)>, keep: usize) -> Vec<(f64, f64)> {
    if points.len() <= keep {
        return points;
    }
    let step = points.len() as f64 / keep as f64;
    let mut out: Vec<(f64, f64)> = (0..keep)
        .map(|k| points[(k as f64 * step) as usize])
        .collect();
    if let Some(last) = points.last() {
        out.push(*last);
    }
    out
}

/// Student t quantile by bisection on the survival function.
fn t_quantile(upper_tail: f64, df: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 100.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if student_t_sf(mid, df) > upper_tail {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Runs every trial of one case.
pub fn run_case(
    pool: &Pool,
    plan: &Plan,
    case_index: usize,
    keep_curves: bool,
    seed: u64,
    reference_baseline: Option<usize>,
) -> Result<CaseTrials> {
    let k = Indicator::ALL.len();
    let mut cells = Vec::new();
    let mut curves = Vec::new();
    let mut t_calibration = Vec::new();
    let base_pool = &pool.states[0];
    for &n in &plan.crossings {
        // Job (s, t): s = 0 is a null trial, s >= 1 a trial of changed state s.
        let jobs: Vec<(usize, usize)> = (0..STATES.len())
            .flat_map(|s| (0..plan.trials).map(move |t| (s, t)))
            .collect();
        let stats: Vec<Vec<f64>> = jobs
            .par_iter()
            .map(|&(s, t)| {
                let key = [case_index as u64, n as u64, s as u64, t as u64];
                let family = reference_baseline.map_or(0x7219, |r| 0x7219_0000 + r as u64);
                let mut rng = Rng::keyed(seed ^ family, &key);
                let base = draw(base_pool, reference_baseline.unwrap_or(n), &mut rng);
                let cur = draw(&pool.states[s], n, &mut rng);
                super::indicators::statistics(&base, &cur, &pool.setup)
            })
            .collect();
        let column = |s: usize, i: usize| -> Vec<f64> {
            jobs.iter()
                .zip(&stats)
                .filter(|((js, _), _)| *js == s)
                .map(|(_, v)| v[i])
                .collect()
        };
        for (i, ind) in Indicator::ALL.iter().enumerate().take(k) {
            let null = column(0, i);
            for (s, state) in STATES.iter().enumerate().skip(1) {
                let alt = column(s, i);
                let op = operating_point(&null, &alt, plan.false_alarm_rate, 0.95)
                    .with_context(|| format!("operating point of {}", ind.name()))?;
                cells.push(Cell {
                    state: state.id,
                    crossings: n,
                    indicator: ind.name(),
                    auc: auc(&null, &alt).context("ROC area")?,
                    operating_point: op,
                });
                if keep_curves && s == HEADLINE_STATE && (n == 1 || n == 10) {
                    curves.push(Curve {
                        state: state.id,
                        crossings: n,
                        indicator: ind.name(),
                        points: thin(roc_curve(&null, &alt).context("ROC curve")?, 150),
                    });
                }
            }
            if reference_baseline.is_none() && *ind == Indicator::SpeedCompPeakPsdT && n >= 3 {
                let q = t_quantile(plan.false_alarm_rate, n as f64 - 2.0);
                let alarms = null.iter().filter(|&&v| v > q).count();
                t_calibration.push(Calibration {
                    crossings: n,
                    nominal_threshold: q,
                    false_alarm_rate: alarms as f64 / null.len() as f64,
                });
            }
        }
    }
    Ok(CaseTrials {
        cells,
        curves,
        t_calibration,
    })
}

/// Smallest N whose detection rate reaches `required` for (state, indicator); None if none does.
pub fn crossings_needed(
    cells: &[Cell],
    state: &str,
    indicator: &str,
    required: f64,
) -> Option<usize> {
    let mut ns: Vec<(usize, f64)> = cells
        .iter()
        .filter(|c| c.state == state && c.indicator == indicator)
        .map(|c| (c.crossings, c.operating_point.detection.rate))
        .collect();
    ns.sort_by_key(|p| p.0);
    ns.into_iter().find(|p| p.1 >= required).map(|p| p.0)
}

/// The cell of (state, N, indicator).
pub fn cell<'a>(cells: &'a [Cell], state: &str, n: usize, indicator: &str) -> Option<&'a Cell> {
    cells
        .iter()
        .find(|c| c.state == state && c.crossings == n && c.indicator == indicator)
}
