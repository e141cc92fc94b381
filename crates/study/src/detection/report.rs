//! The study's results as data (detection.json) and as prose with tables (REPORT.md).

use std::path::Path;

use anyhow::{Context, Result};
use driveby_dsp::normalise::fit_line;
use serde::Serialize;

use super::Timing;
use super::budget::ErrorBudget;
use super::cases::{Case, HEADLINE_STATE, Plan, STATES};
use super::deployed::DeployedRow;
use super::indicators::{Indicator, Target};
use super::pool::Pool;
use super::trials::{CaseTrials, cell, crossings_needed, sig4};

/// Spread of the crossings of one state.
#[derive(Debug, Clone, Serialize)]
pub struct StateSummary {
    pub state: &'static str,
    pub damping_percent: f64,
    pub crack_delta: f64,
    pub f1_hz: f64,
    pub crossings: usize,
    pub mean_ln_peak_psd: f64,
    pub std_ln_peak_psd: f64,
    pub mean_fine_freq_hz: f64,
    pub std_fine_freq_hz: f64,
    /// ln(peak / predicted peak): mean and standard deviation.
    pub mean_ln_excitation_norm: f64,
    pub std_ln_excitation_norm: f64,
    /// Damping fitted to the moving-load prediction: mean and standard deviation.
    pub mean_fitted_damping: f64,
    pub std_fitted_damping: f64,
}

/// One case with its trials and derived tables.
#[derive(Debug, Clone, Serialize)]
pub struct CaseOutcome {
    pub case: Case,
    pub states: Vec<StateSummary>,
    /// R^2 of ln(peak PSD) against speed over the baseline pool.
    pub speed_r2_ln_peak: f64,
    /// crossings_needed[state][indicator], None where the largest N is not enough.
    pub crossings_needed: Vec<NeededRow>,
    /// Per crossing of every state: (state index, speed m/s, ln peak PSD, fine peak Hz,
    /// ln predicted peak PSD).
    pub scatter: Vec<(usize, f64, f64, f64, f64)>,
    pub trials: CaseTrials,
    /// The second design: a baseline of `plan.reference_baseline` crossings against N current.
    pub reference_needed: Vec<NeededRow>,
    pub reference_trials: CaseTrials,
    /// The processor's own alarm, per state (the baseline state's row: false alarms).
    pub deployed: Vec<DeployedRow>,
}

#[derive(Debug, Clone, Serialize)]
pub struct NeededRow {
    pub state: &'static str,
    pub indicator: &'static str,
    pub crossings_needed: Option<usize>,
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, v.sqrt())
}

impl CaseOutcome {
    pub fn new(
        case: Case,
        pool: &Pool,
        trials: CaseTrials,
        reference_trials: CaseTrials,
        deployed: Vec<DeployedRow>,
        plan: &Plan,
    ) -> Self {
        let states = STATES
            .iter()
            .zip(&pool.states)
            .zip(&pool.state_f1_hz)
            .map(|((s, xs), f1)| {
                let lp: Vec<f64> = xs.iter().map(|x| x.peak_psd.ln()).collect();
                let ff: Vec<f64> = xs.iter().map(|x| x.fine_freq_hz).collect();
                let (ml, sl) = mean_std(&lp);
                let (mf, sf) = mean_std(&ff);
                let en: Vec<f64> = xs
                    .iter()
                    .map(|x| (x.peak_psd / x.predicted_peak_psd).ln())
                    .collect();
                let (me, se) = mean_std(&en);
                let fd: Vec<f64> = xs.iter().map(|x| x.fitted_damping).collect();
                let (md, sd) = mean_std(&fd);
                StateSummary {
                    state: s.id,
                    damping_percent: s.damping_percent,
                    crack_delta: s.crack_delta,
                    f1_hz: *f1,
                    crossings: xs.len(),
                    mean_ln_peak_psd: ml,
                    std_ln_peak_psd: sl,
                    mean_fine_freq_hz: mf,
                    std_fine_freq_hz: sf,
                    mean_ln_excitation_norm: me,
                    std_ln_excitation_norm: se,
                    mean_fitted_damping: md,
                    std_fitted_damping: sd,
                }
            })
            .collect();
        let base = &pool.states[0];
        let v: Vec<f64> = base.iter().map(|x| x.speed_mps).collect();
        let y: Vec<f64> = base.iter().map(|x| x.peak_psd.ln()).collect();
        let speed_r2_ln_peak = fit_line(&v, &y).map_or(f64::NAN, |l| {
            let (_, sd) = mean_std(&y);
            1.0 - (l.residual_std / sd).powi(2)
        });
        let crossings_needed = needed_rows(&trials, plan);
        let reference_needed = needed_rows(&reference_trials, plan);
        let scatter = pool
            .states
            .iter()
            .enumerate()
            .flat_map(|(s, xs)| {
                xs.iter().map(move |x| {
                    (
                        s,
                        sig4(x.speed_mps),
                        sig4(x.peak_psd.ln()),
                        sig4(x.fine_freq_hz),
                        sig4(x.predicted_peak_psd.ln()),
                    )
                })
            })
            .collect();
        Self {
            case,
            states,
            speed_r2_ln_peak,
            scatter,
            crossings_needed,
            trials,
            reference_needed,
            reference_trials,
            deployed,
        }
    }

    /// Crossings needed in the reference-baseline design.
    pub fn needed_reference(&self, state: &str, indicator: &str) -> Option<usize> {
        self.reference_needed
            .iter()
            .find(|r| r.state == state && r.indicator == indicator)
            .and_then(|r| r.crossings_needed)
    }

    pub fn needed(&self, state: &str, indicator: &str) -> Option<usize> {
        self.crossings_needed
            .iter()
            .find(|r| r.state == state && r.indicator == indicator)
            .and_then(|r| r.crossings_needed)
    }
}

fn needed_rows(trials: &CaseTrials, plan: &Plan) -> Vec<NeededRow> {
    let mut rows = Vec::new();
    for s in STATES.iter().skip(1) {
        for ind in Indicator::ALL {
            rows.push(NeededRow {
                state: s.id,
                indicator: ind.name(),
                crossings_needed: crossings_needed_of(trials, s.id, ind, plan),
            });
        }
    }
    rows
}

fn crossings_needed_of(t: &CaseTrials, state: &str, ind: Indicator, plan: &Plan) -> Option<usize> {
    crossings_needed(&t.cells, state, ind.name(), plan.required_detection)
}

/// The best indicator for (state) in a case: fewest crossings needed, then highest detection
/// rate at that N, then highest AUC at the largest N.
pub fn best_for(
    outcome: &CaseOutcome,
    state: &str,
    target: Option<Target>,
) -> (Indicator, Option<usize>) {
    best_in(outcome, state, target, false)
}

/// As [`best_for`], in either design.
pub fn best_in(
    outcome: &CaseOutcome,
    state: &str,
    target: Option<Target>,
    reference: bool,
) -> (Indicator, Option<usize>) {
    let cells = if reference {
        &outcome.reference_trials.cells
    } else {
        &outcome.trials.cells
    };
    let needed = |name: &str| {
        if reference {
            outcome.needed_reference(state, name)
        } else {
            outcome.needed(state, name)
        }
    };
    let score = |ind: Indicator| {
        let need = needed(ind.name());
        let at = need.and_then(|n| cell(cells, state, n, ind.name()));
        let rate = at.map_or(0.0, |c| c.operating_point.detection.rate);
        let max_auc = cells
            .iter()
            .filter(|c| c.state == state && c.indicator == ind.name())
            .max_by_key(|c| c.crossings)
            .map_or(0.0, |c| c.auc);
        (need.unwrap_or(usize::MAX), -rate, -max_auc)
    };
    let best = Indicator::ALL
        .into_iter()
        .filter(|i| !i.is_oracle() && target.is_none_or(|t| i.target() == t))
        .min_by(|a, b| {
            score(*a)
                .partial_cmp(&score(*b))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .unwrap_or(Indicator::PaperPeakPsd);
    (best, needed(best.name()))
}

/// The indicator recommended as the processor default: the highest detection rate averaged
/// over every N and both designs for the headline comparison (smoother than the first N that
/// crosses 95 %, which moves by a grid step with the road realisation); oracles excluded.
pub fn recommended(outcome: &CaseOutcome, state: &str) -> (Indicator, f64) {
    let score = |ind: Indicator| {
        let rates: Vec<f64> = outcome
            .trials
            .cells
            .iter()
            .chain(&outcome.reference_trials.cells)
            .filter(|c| c.state == state && c.indicator == ind.name())
            .map(|c| c.operating_point.detection.rate)
            .collect();
        rates.iter().sum::<f64>() / rates.len().max(1) as f64
    };
    Indicator::ALL
        .into_iter()
        .filter(|i| !i.is_oracle())
        .map(|i| (i, score(i)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((Indicator::PaperPeakPsd, 0.0))
}

#[derive(Debug, Clone, Serialize)]
pub struct Best {
    pub indicator: &'static str,
    pub crossings_needed: Option<usize>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Headline {
    pub case: String,
    pub comparison: String,
    pub paper_peak_psd: Option<usize>,
    pub best: Best,
    /// The same with a long-established baseline of `baseline_crossings` crossings.
    pub with_reference_baseline: ReferenceHeadline,
    /// The processor default this study recommends ([`recommended`]) and its mean detection
    /// rate over all N and both designs.
    pub recommended_indicator: &'static str,
    pub recommended_mean_detection: f64,
    /// The processor's shipped alarm on the headline case: false alarms and detection.
    pub processor_alarm: ProcessorAlarm,
    /// The same alarm with every design of `plan.deployed` (the shipped one first).
    pub processor_alarm_designs: Vec<ProcessorAlarm>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ProcessorAlarm {
    pub indicator: &'static str,
    pub baseline_crossings: usize,
    pub sliding: usize,
    pub false_alarm_rate: Option<f64>,
    pub detection_rate: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ReferenceHeadline {
    pub baseline_crossings: usize,
    pub paper_peak_psd: Option<usize>,
    pub best: Best,
}

#[derive(Debug, Clone, Serialize)]
pub struct IndicatorInfo {
    pub name: &'static str,
    pub target: Target,
    pub description: &'static str,
}

/// Everything detection.json holds.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    pub headline: Headline,
    pub seed: u64,
    pub quick: bool,
    pub timing: Timing,
    pub plan: Plan,
    pub indicators: Vec<IndicatorInfo>,
    pub cases: Vec<CaseOutcome>,
    pub error_budget: ErrorBudget,
}

impl Study {
    pub fn new(
        plan: &Plan,
        seed: u64,
        quick: bool,
        mut cases: Vec<CaseOutcome>,
        error_budget: ErrorBudget,
    ) -> Result<Self> {
        // Per-crossing scatter and the second design's cells only for the headline case.
        for (i, c) in cases.iter_mut().enumerate() {
            if i != plan.headline_case {
                c.scatter.clear();
                c.reference_trials.cells.clear();
            }
        }
        let head = cases
            .get(plan.headline_case)
            .context("the plan has no headline case")?;
        let state = STATES[HEADLINE_STATE].id;
        let (best, needed) = best_for(head, state, None);
        let (rec, rec_rate) = recommended(head, state);
        let designs: Vec<ProcessorAlarm> = plan
            .deployed
            .iter()
            .map(|&[nb, m]| {
                let rate = |st: &str| {
                    head.deployed
                        .iter()
                        .find(|r| r.state == st && r.baseline_crossings == nb && r.sliding == m)
                        .and_then(|r| r.alarms.map(|a| sig4(a.rate)))
                };
                ProcessorAlarm {
                    indicator: Indicator::ExcitationNormSensitivityWeighted.name(),
                    baseline_crossings: nb,
                    sliding: m,
                    false_alarm_rate: rate(STATES[0].id),
                    detection_rate: rate(state),
                }
            })
            .collect();
        let headline = Headline {
            case: head.case.id.clone(),
            comparison: format!(
                "damping 2 % -> 3 %, {} m span, class {}, 18-22 m/s, 2 % noise",
                head.case.span_m,
                head.case.road.letter()
            ),
            paper_peak_psd: head.needed(state, Indicator::PaperPeakPsd.name()),
            best: Best {
                indicator: best.name(),
                crossings_needed: needed,
            },
            recommended_indicator: rec.name(),
            recommended_mean_detection: sig4(rec_rate),
            processor_alarm: designs.first().cloned().context("no processor design")?,
            processor_alarm_designs: designs,
            with_reference_baseline: {
                let (rb, rn) = best_in(head, state, None, true);
                ReferenceHeadline {
                    baseline_crossings: plan.reference_baseline,
                    paper_peak_psd: head.needed_reference(state, Indicator::PaperPeakPsd.name()),
                    best: Best {
                        indicator: rb.name(),
                        crossings_needed: rn,
                    },
                }
            },
        };
        let indicators = Indicator::ALL
            .iter()
            .map(|i| IndicatorInfo {
                name: i.name(),
                target: i.target(),
                description: i.description(),
            })
            .collect();
        Ok(Self {
            headline,
            seed,
            quick,
            timing: Timing::default(),
            plan: plan.clone(),
            indicators,
            cases,
            error_budget,
        })
    }
}

/// Writes detection.json and REPORT.md.
pub fn write(dir: &Path, study: &Study, plan: &Plan) -> Result<()> {
    let json = serde_json::to_string(study).context("serialising the study")?;
    let path = dir.join("detection.json");
    std::fs::write(&path, json).with_context(|| format!("writing {}", path.display()))?;
    let md = super::report_text::markdown(study, plan);
    let path = dir.join("REPORT.md");
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))
}
