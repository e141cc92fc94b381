//! Trials: a baseline of N crossings learned in one season and a current set of N crossings of
//! one bridge state in the same or another season, drawn from one world's readings (distinct
//! crossings), and each indicator's alarm on them (super::alarm). Counting alarms over trials
//! gives the false-alarm rate (current set unchanged) and the detection rate (changed).

use anyhow::{Context as _, Result};
use driveby_dsp::roc::Proportion;
use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::Serialize;

use super::alarm::{Indicator, alarm};
use super::cases::{Case, HEADLINE_STATE, Plan, Role};
use super::pool::{ShippedPoint, WorldPool};
use crate::rng::Rng;

const KEY_TRIAL: u64 = 0x7e57;

/// What one trial compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Cell {
    /// Index into STATES of the current set's state.
    pub state: usize,
    /// Indices into SEASONS.
    pub baseline_season: usize,
    pub current_season: usize,
    /// Crossings in the baseline and in the current set.
    pub crossings: usize,
}

/// The cells of `case`: every state with baseline and current set in the same season, at every
/// number of crossings; the unchanged bridge and the headline change one season later, at
/// every number; and the unchanged bridge for every other season pair at `pair_crossings`.
/// With `training`, only the choice's cells: the unchanged bridge for every season pair and the
/// headline change in the same season, at `pair_crossings`.
pub fn cells(plan: &Plan, case: &Case, pair_crossings: usize, training: bool) -> Vec<Cell> {
    let mut out = Vec::new();
    let seasons = &plan.seasons;
    let mut push = |c: Cell| {
        if !out.contains(&c) {
            out.push(c);
        }
    };
    for &n in &case.crossings {
        if training && n != pair_crossings {
            continue;
        }
        for &s in seasons {
            for &state in &case.states {
                if !training || state == 0 || state == HEADLINE_STATE {
                    push(Cell {
                        state,
                        baseline_season: s,
                        current_season: s,
                        crossings: n,
                    });
                }
            }
            let next = (s + 1) % super::cases::SEASONS.len();
            if seasons.contains(&next) && !training {
                for state in [0, HEADLINE_STATE] {
                    if case.states.contains(&state) {
                        push(Cell {
                            state,
                            baseline_season: s,
                            current_season: next,
                            crossings: n,
                        });
                    }
                }
            }
            if n == pair_crossings {
                for &t in seasons {
                    push(Cell {
                        state: 0,
                        baseline_season: s,
                        current_season: t,
                        crossings: n,
                    });
                }
            }
        }
    }
    out
}

/// One trial's draw and alarms: the indices of its baseline and current crossings in their
/// pools (readings with an indicator, in pool order) and `(statistic, threshold)` per indicator.
#[derive(Debug, Clone)]
pub struct Trial {
    pub baseline: Vec<usize>,
    pub current: Vec<usize>,
    pub alarms: Vec<Option<(f64, f64)>>,
}

/// The readings of `pool` at (season, state) that the processor made an indicator of.
pub fn points(
    pool: &WorldPool,
    plan: &Plan,
    case: &Case,
    season: usize,
    state: usize,
) -> Vec<ShippedPoint> {
    let si = plan.seasons.iter().position(|&s| s == season);
    let ki = case.states.iter().position(|&s| s == state);
    match (si, ki) {
        (Some(si), Some(ki)) => pool.readings[si][ki]
            .iter()
            .filter_map(|r| r.shipped)
            .collect(),
        _ => Vec::new(),
    }
}

/// `n` distinct indices of `0..len` not in `taken` (a partial shuffle of the free ones).
fn distinct(len: usize, taken: &[usize], n: usize, rng: &mut Rng) -> Vec<usize> {
    let mut free: Vec<usize> = (0..len).filter(|i| !taken.contains(i)).collect();
    for k in 0..n.min(free.len()) {
        let j = k + rng.index(free.len() - k);
        free.swap(k, j);
    }
    free.truncate(n);
    free
}

/// Trial `t` of `cell` on world `pool`: `None` when the processor made too few indicators of
/// the world's crossings to fill both sets.
#[allow(clippy::too_many_arguments)]
pub fn run_trial(
    plan: &Plan,
    case: &Case,
    pool: &WorldPool,
    cell: &Cell,
    t: usize,
    indicators: &[Indicator],
    seed: u64,
) -> Option<Trial> {
    let base_pts = points(pool, plan, case, cell.baseline_season, 0);
    let cur_pts = points(pool, plan, case, cell.current_season, cell.state);
    let same_pool = cell.state == 0 && cell.baseline_season == cell.current_season;
    let n = cell.crossings;
    let need_base = if same_pool { 2 * n } else { n };
    if base_pts.len() < need_base || cur_pts.len() < n {
        return None;
    }
    let key = [
        KEY_TRIAL,
        pool.world.case as u64,
        pool.world.index as u64,
        cell.state as u64,
        cell.baseline_season as u64,
        cell.current_season as u64,
        n as u64,
        t as u64,
    ];
    let mut rng = Rng::keyed(seed, &key);
    let baseline = distinct(base_pts.len(), &[], n, &mut rng);
    let taken: &[usize] = if same_pool { &baseline } else { &[] };
    let current = distinct(cur_pts.len(), taken, n, &mut rng);
    let b: Vec<ShippedPoint> = baseline.iter().map(|&i| base_pts[i]).collect();
    let c: Vec<ShippedPoint> = current.iter().map(|&i| cur_pts[i]).collect();
    let alarms = indicators
        .iter()
        .map(|&ind| alarm(ind, &case.id, &b, &c, plan.false_alarm_rate))
        .collect();
    Some(Trial {
        baseline,
        current,
        alarms,
    })
}

/// Alarms of one indicator in one cell over a role's worlds.
#[derive(Debug, Clone, Serialize)]
pub struct CellResult {
    pub indicator: Indicator,
    pub role: Role,
    #[serde(flatten)]
    pub cell: Cell,
    /// `None` when the processor made too few indicators of the crossings to run the alarm.
    pub alarms: Option<Proportion>,
}

/// Runs `plan.trials` trials of every cell on every world of `pools` (all of one role), for
/// `indicators`, ticking `bar` per trial.
#[allow(clippy::too_many_arguments)]
pub fn run_cells(
    plan: &Plan,
    case: &Case,
    pools: &[&WorldPool],
    cells: &[Cell],
    indicators: &[Indicator],
    role: Role,
    seed: u64,
    bar: &ProgressBar,
) -> Result<Vec<CellResult>> {
    let jobs: Vec<(usize, usize, usize)> = (0..cells.len())
        .flat_map(|c| (0..pools.len()).flat_map(move |w| (0..plan.trials).map(move |t| (c, w, t))))
        .collect();
    let outcomes: Vec<(usize, Option<Vec<bool>>)> = jobs
        .par_iter()
        .map(|&(c, w, t)| {
            let trial = run_trial(plan, case, pools[w], &cells[c], t, indicators, seed);
            bar.inc(1);
            let alarms = trial.and_then(|tr| {
                tr.alarms
                    .iter()
                    .map(|a| a.map(|(stat, thr)| stat > thr))
                    .collect::<Option<Vec<bool>>>()
            });
            (c, alarms)
        })
        .collect();
    let mut out = Vec::new();
    for (ci, cell) in cells.iter().enumerate() {
        let mine: Vec<&Option<Vec<bool>>> = outcomes
            .iter()
            .filter(|(c, _)| *c == ci)
            .map(|(_, a)| a)
            .collect();
        let complete: Option<Vec<&Vec<bool>>> = mine.iter().map(|a| a.as_ref()).collect();
        for (k, &indicator) in indicators.iter().enumerate() {
            let alarms = match &complete {
                Some(trials) if !trials.is_empty() => {
                    let hits = trials.iter().filter(|a| a[k]).count();
                    Some(
                        Proportion::wilson(hits, trials.len(), 0.95)
                            .context("a detection rate's interval")?,
                    )
                }
                _ => None,
            };
            out.push(CellResult {
                indicator,
                role,
                cell: *cell,
                alarms,
            });
        }
    }
    Ok(out)
}

/// The alarms of `indicator` pooled over the cells of `results` that `keep` selects: `None` if
/// any of them could not run.
pub fn pooled(
    results: &[CellResult],
    indicator: Indicator,
    keep: impl Fn(&Cell) -> bool,
) -> Option<Proportion> {
    let mut hits = 0;
    let mut trials = 0;
    let mut any = false;
    for r in results
        .iter()
        .filter(|r| r.indicator == indicator && keep(&r.cell))
    {
        let a = r.alarms?;
        hits += a.hits;
        trials += a.trials;
        any = true;
    }
    if !any {
        return None;
    }
    Proportion::wilson(hits, trials, 0.95).ok()
}
