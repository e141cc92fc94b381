//! The study's results as data (summary.json) and as REPORT.md: the fixed prose lives in
//! `REPORT.template.md`, every number and table row comes from this run.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use driveby_dsp::roc::Proportion;
use serde::Serialize;

use super::Timing;
use super::alarm::Indicator;
use super::cases::{HEADLINE_STATE, Plan, Role, SEASONS, STATES};
use super::choice::Choice;
use super::pool::{WorldPool, registry_f1_hz};
use super::trials::{Cell, CellResult, pooled};

const TEMPLATE: &str = include_str!("REPORT.template.md");

/// One world's crossings: how many the processor made an indicator of.
#[derive(Debug, Clone, Serialize)]
pub struct WorldSummary {
    pub case: String,
    pub world: usize,
    pub role: Role,
    pub road_seed: u64,
    pub crossings: usize,
    pub with_indicator: usize,
    /// The processor's first reason for refusing a crossing, if it refused any.
    pub refusal: Option<String>,
    /// Lowest and highest frequency factor of its crossings.
    pub frequency_factor: [f64; 2],
}

/// One number of crossings of the headline: false alarms and detection, same season and one
/// season later.
#[derive(Debug, Clone, Serialize)]
pub struct HeadRow {
    pub crossings: usize,
    pub same_false_alarm: Option<Proportion>,
    pub same_detection: Option<Proportion>,
    pub next_false_alarm: Option<Proportion>,
    pub next_detection: Option<Proportion>,
}

/// Whether the goal holds for one pairing of seasons, and by how much.
#[derive(Debug, Clone, Serialize)]
pub struct Goal {
    pub pairing: &'static str,
    /// The fewest crossings of the plan at which detection and false alarms both meet it.
    pub first_met_at: Option<usize>,
    /// At the goal's number of crossings (or the nearest the plan has below it).
    pub at_crossings: usize,
    pub met: bool,
    /// Detection minus the required rate, and the required false-alarm rate minus the measured
    /// one, at `at_crossings` (negative: short by that much).
    pub detection_margin: Option<f64>,
    pub false_alarm_margin: Option<f64>,
}

/// Everything the study found.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    pub seed: u64,
    pub quick: bool,
    pub plan: Plan,
    pub headline_f1_hz: f64,
    pub worlds: Vec<WorldSummary>,
    pub choice: Choice,
    pub training: Vec<CellResult>,
    /// Held-out results per case (plan order).
    pub heldout: Vec<Vec<CellResult>>,
    /// The chosen indicator on the headline case, held out.
    pub headline: Vec<HeadRow>,
    /// The same for the shipped indicator.
    pub headline_shipped: Vec<HeadRow>,
    pub goals: Vec<Goal>,
    pub timing: Timing,
}

fn same(c: &Cell) -> bool {
    c.baseline_season == c.current_season
}

fn next(c: &Cell) -> bool {
    (c.baseline_season + 1) % SEASONS.len() == c.current_season
}

/// The headline rows of `indicator` in `results` (one case's held-out cells).
pub fn head_rows(
    results: &[CellResult],
    indicator: Indicator,
    crossings: &[usize],
    state: usize,
) -> Vec<HeadRow> {
    crossings
        .iter()
        .map(|&n| {
            let p = |st: usize, pair: fn(&Cell) -> bool| {
                pooled(results, indicator, |c| {
                    c.crossings == n && c.state == st && pair(c)
                })
            };
            HeadRow {
                crossings: n,
                same_false_alarm: p(0, same),
                same_detection: p(state, same),
                next_false_alarm: p(0, next),
                next_detection: p(state, next),
            }
        })
        .collect()
}

fn goal(
    plan: &Plan,
    rows: &[HeadRow],
    pairing: &'static str,
    pick: fn(&HeadRow) -> [Option<Proportion>; 2],
) -> Goal {
    let meets = |r: &HeadRow| -> bool {
        let [far, det] = pick(r);
        matches!((far, det), (Some(f), Some(d)) if d.rate >= plan.required_detection && f.rate <= plan.false_alarm_rate)
    };
    let first_met_at = rows.iter().find(|r| meets(r)).map(|r| r.crossings);
    let at = rows
        .iter()
        .filter(|r| r.crossings <= plan.goal_crossings)
        .max_by_key(|r| r.crossings)
        .or(rows.first());
    let [far, det] = at.map_or([None, None], pick);
    Goal {
        pairing,
        first_met_at,
        at_crossings: at.map_or(0, |r| r.crossings),
        met: at.is_some_and(meets),
        detection_margin: det.map(|d| d.rate - plan.required_detection),
        false_alarm_margin: far.map(|f| plan.false_alarm_rate - f.rate),
    }
}

fn world_summary(plan: &Plan, p: &WorldPool) -> WorldSummary {
    let all: Vec<_> = p.readings.iter().flatten().flatten().collect();
    let lo = all
        .iter()
        .map(|r| r.frequency_factor)
        .fold(f64::INFINITY, f64::min);
    let hi = all
        .iter()
        .map(|r| r.frequency_factor)
        .fold(f64::NEG_INFINITY, f64::max);
    WorldSummary {
        case: plan
            .cases
            .get(p.world.case)
            .map_or_else(String::new, |c| c.id.clone()),
        world: p.world.index,
        role: p.world.role,
        road_seed: all.first().map_or(0, |r| r.road_seed),
        crossings: all.len(),
        with_indicator: all.iter().filter(|r| r.shipped.is_some()).count(),
        refusal: all.iter().find_map(|r| r.refusal.clone()),
        frequency_factor: [lo, hi],
    }
}

impl Study {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        plan: &Plan,
        seed: u64,
        quick: bool,
        pools: &[Vec<WorldPool>],
        training: Vec<CellResult>,
        choice: Choice,
        heldout: Vec<Vec<CellResult>>,
    ) -> Self {
        let hc = plan.headline_case;
        let head_case = &plan.cases[hc];
        let empty = Vec::new();
        let held = heldout.get(hc).unwrap_or(&empty);
        let headline = head_rows(held, choice.chosen, &head_case.crossings, HEADLINE_STATE);
        let headline_shipped = head_rows(
            held,
            Indicator::Shipped,
            &head_case.crossings,
            HEADLINE_STATE,
        );
        let goals = vec![
            goal(plan, &headline, "same_season", |r| {
                [r.same_false_alarm, r.same_detection]
            }),
            goal(plan, &headline, "next_season", |r| {
                [r.next_false_alarm, r.next_detection]
            }),
        ];
        Self {
            seed,
            quick,
            plan: plan.clone(),
            headline_f1_hz: registry_f1_hz(head_case.span_m).unwrap_or(f64::NAN),
            worlds: pools
                .iter()
                .flatten()
                .map(|p| world_summary(plan, p))
                .collect(),
            choice,
            training,
            heldout,
            headline,
            headline_shipped,
            goals,
            timing: Timing::default(),
        }
    }
}

/// A rate with its interval, in percent.
fn pct(p: Option<Proportion>) -> String {
    match p {
        Some(p) => format!(
            "{:.0} % [{:.0}-{:.0}]",
            100.0 * p.rate,
            100.0 * p.lo,
            100.0 * p.hi
        ),
        None => "not run".into(),
    }
}

fn pct1(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".into(), |x| format!("{:.0} %", 100.0 * x))
}

fn points(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".into(), |x| format!("{:+.0}", 100.0 * x))
}

fn head_table(rows: &[HeadRow]) -> String {
    rows.iter()
        .map(|r| {
            format!(
                "| {} | {} | {} | {} | {} |",
                r.crossings,
                pct(r.same_false_alarm),
                pct(r.same_detection),
                pct(r.next_false_alarm),
                pct(r.next_detection)
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn season_table(plan: &Plan, results: &[CellResult], ind: Indicator) -> String {
    let n = plan.choice_crossings;
    let mut lines = vec![
        format!(
            "| baseline learned in | {} |",
            plan.seasons
                .iter()
                .map(|&s| SEASONS[s].id)
                .collect::<Vec<_>>()
                .join(" | ")
        ),
        format!("|---|{}", "---|".repeat(plan.seasons.len())),
    ];
    for &b in &plan.seasons {
        let cells: Vec<String> = plan
            .seasons
            .iter()
            .map(|&t| {
                pct(pooled(results, ind, |c| {
                    c.state == 0
                        && c.crossings == n
                        && c.baseline_season == b
                        && c.current_season == t
                }))
            })
            .collect();
        lines.push(format!("| {} | {} |", SEASONS[b].id, cells.join(" | ")));
    }
    lines.join("\n")
}

fn change_table(plan: &Plan, results: &[CellResult], ind: Indicator) -> String {
    let case = &plan.cases[plan.headline_case];
    let mut lines = vec![
        format!(
            "| state of the bridge | {} |",
            case.crossings
                .iter()
                .map(|n| format!("{n} crossings"))
                .collect::<Vec<_>>()
                .join(" | ")
        ),
        format!("|---|{}", "---|".repeat(case.crossings.len())),
    ];
    for &s in &case.states {
        let cells: Vec<String> = case
            .crossings
            .iter()
            .map(|&n| {
                pct(pooled(results, ind, |c| {
                    c.state == s && c.crossings == n && same(c)
                }))
            })
            .collect();
        lines.push(format!("| {} | {} |", STATES[s].label, cells.join(" | ")));
    }
    lines.join("\n")
}

fn cases_table(study: &Study) -> String {
    let mut lines = Vec::new();
    for (ci, case) in study.plan.cases.iter().enumerate() {
        let results = study.heldout.get(ci).map_or(&[][..], Vec::as_slice);
        let with: usize = study
            .worlds
            .iter()
            .filter(|w| w.case == case.id && w.role == Role::HeldOut)
            .map(|w| w.with_indicator)
            .sum();
        let all: usize = study
            .worlds
            .iter()
            .filter(|w| w.case == case.id && w.role == Role::HeldOut)
            .map(|w| w.crossings)
            .sum();
        for r in head_rows(
            results,
            study.choice.chosen,
            &case.crossings,
            HEADLINE_STATE,
        ) {
            lines.push(format!(
                "| {} m, class {} | {} of {} | {} | {} | {} | {} | {} |",
                case.span_m,
                case.road.letter(),
                with,
                all,
                r.crossings,
                pct(r.same_false_alarm),
                pct(r.same_detection),
                pct(r.next_false_alarm),
                pct(r.next_detection)
            ));
        }
    }
    lines.join("\n")
}

fn choice_table(study: &Study) -> String {
    study
        .choice
        .candidates
        .iter()
        .map(|c| {
            format!(
                "| `{}` | {} | {} ({}) | {} | {} |",
                c.indicator.id(),
                if c.shipped { "shipped" } else { "research" },
                pct1(c.worst_false_alarm),
                c.worst_pair.map_or_else(
                    || "n/a".into(),
                    |[b, t]| format!("{} -> {}", SEASONS[b].id, SEASONS[t].id)
                ),
                pct1(c.detection),
                if c.indicator == study.choice.chosen {
                    "**chosen**"
                } else {
                    ""
                }
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn goal_line(g: &Goal, plan: &Plan) -> String {
    let verdict = if g.met { "met" } else { "not met" };
    let first = g.first_met_at.map_or_else(
        || {
            format!(
                "not met at any number up to {}",
                plan.cases[plan.headline_case]
                    .crossings
                    .iter()
                    .max()
                    .copied()
                    .unwrap_or(0)
            )
        },
        |n| format!("first met at {n}"),
    );
    format!(
        "| {} | {} | {} | {} points | {} points | {} |",
        g.pairing.replace('_', " "),
        g.at_crossings,
        verdict,
        points(g.detection_margin),
        points(g.false_alarm_margin),
        first
    )
}

fn refusals(study: &Study) -> String {
    let mut lines: Vec<String> = study
        .worlds
        .iter()
        .filter(|w| w.with_indicator < w.crossings)
        .map(|w| {
            format!(
                "| {} | {} ({:?}) | {} of {} | {} |",
                w.case,
                w.world,
                w.role,
                w.crossings - w.with_indicator,
                w.crossings,
                w.refusal.clone().unwrap_or_default().replace('|', "/")
            )
        })
        .collect();
    if lines.is_empty() {
        lines.push("| every case | | 0 | |".into());
    }
    lines.join("\n")
}

/// The values of every placeholder of the template.
pub fn values(study: &Study) -> BTreeMap<String, String> {
    let plan = &study.plan;
    let v = &plan.variation;
    let head = &plan.cases[plan.headline_case];
    let held_head = study
        .heldout
        .get(plan.headline_case)
        .map_or(&[][..], Vec::as_slice);
    let chosen = study.choice.chosen;
    let fa = study.worlds.iter().map(|w| w.frequency_factor);
    let (lo, hi) = fa.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), [a, b]| {
        (l.min(a), h.max(b))
    });
    let mut m = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        m.insert(k.to_string(), v);
    };
    put(
        "run_kind",
        if study.quick || plan.trials != super::cases::Plan::full().trials {
            format!(
                "a REDUCED run ({} trials per world and cell{})",
                plan.trials,
                if study.quick { ", `--quick` plan" } else { "" }
            )
        } else {
            format!("the full plan ({} trials per world and cell)", plan.trials)
        },
    );
    put("seed", study.seed.to_string());
    put("speed_min", format!("{}", v.speed_min_mps));
    put("speed_max", format!("{}", v.speed_max_mps));
    put(
        "season_amplitude",
        format!("{}", v.season_amplitude_percent),
    );
    put(
        "season_peak_to_peak",
        format!("{}", 2.0 * v.season_amplitude_percent),
    );
    put("coldest_day", format!("{}", v.coldest_day));
    put("weather", format!("{}", v.weather_percent));
    put("factor_range", format!("{:.3} to {:.3}", lo, hi));
    put("truck_load", format!("{}", v.truck_load_percent));
    put("trailer_load", format!("{}", v.trailer_load_percent));
    put("tyre_common", format!("{}", v.tyre_common_percent));
    put("tyre_each", format!("{}", v.tyre_each_percent));
    put("suspension", format!("{}", v.suspension_percent));
    put("trailer_unit", format!("{}", v.trailer_unit_percent));
    put("gnss", format!("{}", v.gnss_error_m));
    put("noise", format!("{}", v.noise_percent));
    put("head_span", format!("{}", head.span_m));
    put("head_road", head.road.letter().to_string());
    put("head_f1", format!("{:.3}", study.headline_f1_hz));
    put("training_worlds", head.training_worlds.to_string());
    put("heldout_worlds", head.heldout_worlds.to_string());
    put(
        "other_heldout_worlds",
        plan.cases
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != plan.headline_case)
            .map(|(_, c)| c.heldout_worlds)
            .max()
            .unwrap_or(0)
            .to_string(),
    );
    put("baseline_pool", head.baseline_pool.to_string());
    put("changed_pool", head.changed_pool.to_string());
    put("trials", plan.trials.to_string());
    put(
        "false_alarm_rate",
        format!("{:.0}", 100.0 * plan.false_alarm_rate),
    );
    put(
        "required_detection",
        format!("{:.0}", 100.0 * plan.required_detection),
    );
    put("goal_crossings", plan.goal_crossings.to_string());
    put("choice_crossings", plan.choice_crossings.to_string());
    put(
        "choice_max_far",
        format!("{:.0}", 100.0 * plan.choice_max_false_alarm),
    );
    put("choice_rows", choice_table(study));
    put("chosen", format!("`{}`", chosen.id()));
    put("chosen_id", chosen.id().to_string());
    put(
        "chosen_kind",
        if chosen.is_shipped() {
            "the shipped indicator".into()
        } else {
            "a research indicator, not shipped".into()
        },
    );
    put("headline_rows", head_table(&study.headline));
    put("shipped_rows", head_table(&study.headline_shipped));
    put(
        "goal_rows",
        study
            .goals
            .iter()
            .map(|g| goal_line(g, plan))
            .collect::<Vec<_>>()
            .join("\n"),
    );
    put("change_table", change_table(plan, held_head, chosen));
    put("season_table_chosen", season_table(plan, held_head, chosen));
    put(
        "season_table_shipped",
        season_table(plan, held_head, Indicator::Shipped),
    );
    put("cases_rows", cases_table(study));
    put("refusal_rows", refusals(study));
    put(
        "crossings_simulated",
        study.timing.crossings_simulated.to_string(),
    );
    put("trials_run", study.timing.trials_run.to_string());
    put("total_min", format!("{:.1}", study.timing.total_s / 60.0));
    put(
        "simulate_min",
        format!("{:.1}", study.timing.simulate_s / 60.0),
    );
    put("threads", study.timing.threads.to_string());
    m
}

/// Writes summary.json and REPORT.md.
pub fn write(out: &Path, study: &Study) -> Result<()> {
    let json = serde_json::to_string_pretty(study).context("serialising the summary")?;
    let path = out.join("summary.json");
    std::fs::write(&path, json + "\n").with_context(|| format!("writing {}", path.display()))?;
    let text = crate::template::fill("REPORT.template.md", TEMPLATE, &values(study))?;
    let path = out.join("REPORT.md");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
