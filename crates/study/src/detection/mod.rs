//! `driveby study detection`: how many crossings of one bridge does it take to detect a change,
//! and how often does the alarm cry wolf, measured the way the shipped alarm is used?
//!
//! Pipeline: [`cases`] (what is simulated, the worlds split into training and held-out) →
//! [`pool`] (every crossing simulated once with its season, trip and GNSS error, and read by
//! the processor's own analysis) → [`trials`] (a baseline learned in one season, a current set
//! in the same or another, each [`alarm`] with the threshold from those crossings alone) →
//! [`choice`] (the indicator chosen on the training worlds) → the held-out worlds' trials →
//! [`report`] (summary.json, REPORT.md from its template) and [`plot`] (PNG figures).

pub mod alarm;
pub mod cases;
pub mod choice;
pub mod plot;
pub mod pool;
pub mod report;
pub mod trials;

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use alarm::{INDICATORS, Indicator};
use cases::{Plan, Role};
use pool::WorldPool;

/// Arguments of `driveby study detection`.
#[derive(Debug, Clone, Args)]
pub struct DetectionArgs {
    /// Directory for summary.json, REPORT.md and the PNG figures (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of every random draw (roads, trailers, trips, seasons, noise, trials).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A seconds-long run of the headline bridge only (two seasons, few crossings and trials).
    #[arg(long)]
    pub quick: bool,
    /// Worker threads; 0 uses every core.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Seasonal swing of the bridge's frequencies, percent (amplitude of the yearly cosine).
    #[arg(long)]
    pub season_percent: Option<f64>,
    /// Trials per world and cell (the plan's number when absent).
    #[arg(long)]
    pub trials: Option<usize>,
}

/// Wall-clock time of each phase, seconds.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Timing {
    pub simulate_s: f64,
    pub training_s: f64,
    pub heldout_s: f64,
    pub total_s: f64,
    pub threads: usize,
    pub crossings_simulated: usize,
    pub trials_run: usize,
}

/// A progress bar on a terminal (hidden otherwise, so logs stay readable).
pub fn progress(len: usize, what: &str, unit: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        eprintln!("detection: {what}: {len} {unit}");
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    let template =
        format!("{{msg}} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} {unit} (eta {{eta}})");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style);
    }
    bar.set_message(what.to_string());
    bar
}

/// The plan `args` ask for.
pub fn plan_for(args: &DetectionArgs) -> Result<Plan> {
    let mut plan = if args.quick {
        Plan::quick()
    } else {
        Plan::full()
    };
    if let Some(p) = args.season_percent {
        if !(p.is_finite() && (0.0..=20.0).contains(&p)) {
            bail!("--season-percent must lie in [0, 20], got {p}");
        }
        plan.variation.season_amplitude_percent = p;
    }
    if let Some(t) = args.trials {
        if t == 0 {
            bail!("--trials must be at least 1");
        }
        plan.trials = t;
    }
    Ok(plan)
}

/// Simulates every world of every case.
pub fn simulate_all(plan: &Plan, seed: u64) -> Result<Vec<Vec<WorldPool>>> {
    let total: usize = (0..plan.cases.len())
        .map(|c| plan.worlds(c).len() * pool::crossings_of(&plan.cases[c], plan.seasons.len()))
        .sum();
    let bar = progress(total, "simulating", "crossings");
    let mut out = Vec::new();
    for c in 0..plan.cases.len() {
        let worlds = plan
            .worlds(c)
            .into_iter()
            .map(|w| {
                pool::simulate_world(plan, w, seed, &bar).with_context(|| {
                    format!("simulating world {} of {}", w.index, plan.cases[c].id)
                })
            })
            .collect::<Result<Vec<_>>>()?;
        out.push(worlds);
    }
    bar.finish_and_clear();
    Ok(out)
}

/// Runs the study and writes its outputs.
pub fn run(args: &DetectionArgs) -> Result<()> {
    let threads = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs)
        .build()
        .context("starting the worker threads")?;
    threads.install(|| run_on_pool(args))
}

fn run_on_pool(args: &DetectionArgs) -> Result<()> {
    let start = Instant::now();
    let plan = plan_for(args)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut timing = Timing {
        threads: rayon::current_num_threads(),
        ..Timing::default()
    };
    let pools = simulate_all(&plan, args.seed)?;
    timing.simulate_s = start.elapsed().as_secs_f64();
    timing.crossings_simulated = pools
        .iter()
        .flatten()
        .map(|w| w.readings.iter().flatten().map(Vec::len).sum::<usize>())
        .sum();

    // The choice: training worlds of the headline case only, every indicator.
    let t_train = Instant::now();
    let hc = plan.headline_case;
    let head = plan
        .cases
        .get(hc)
        .context("the plan has no headline case")?;
    let (training, _) = split_roles(&pools[hc]);
    let train_cells = trials::cells(&plan, head, plan.choice_crossings, true);
    let bar = progress(
        train_cells.len() * training.len() * plan.trials,
        "training trials",
        "trials",
    );
    let train_results = trials::run_cells(
        &plan,
        head,
        &training,
        &train_cells,
        &INDICATORS,
        Role::Training,
        args.seed,
        &bar,
    )?;
    bar.finish_and_clear();
    timing.trials_run += train_cells.len() * training.len() * plan.trials;
    let choice = choice::choose(&plan, &train_results, &INDICATORS);
    timing.training_s = t_train.elapsed().as_secs_f64();

    // The report: held-out worlds only, the chosen indicator and the shipped one.
    let t_held = Instant::now();
    let mut evaluated: Vec<Indicator> = vec![choice.chosen];
    if !evaluated.contains(&Indicator::Shipped) {
        evaluated.push(Indicator::Shipped);
    }
    let mut held_results = Vec::new();
    let per_case: Vec<(usize, Vec<trials::Cell>)> = plan
        .cases
        .iter()
        .enumerate()
        .map(|(c, case)| (c, trials::cells(&plan, case, plan.choice_crossings, false)))
        .collect();
    let total: usize = per_case
        .iter()
        .map(|(c, cells)| cells.len() * plan.cases[*c].heldout_worlds * plan.trials)
        .sum();
    let bar = progress(total, "held-out trials", "trials");
    for (c, cells) in &per_case {
        let (_, heldout) = split_roles(&pools[*c]);
        let r = trials::run_cells(
            &plan,
            &plan.cases[*c],
            &heldout,
            cells,
            &evaluated,
            Role::HeldOut,
            args.seed,
            &bar,
        )?;
        held_results.push(r);
    }
    bar.finish_and_clear();
    timing.trials_run += total;
    timing.heldout_s = t_held.elapsed().as_secs_f64();

    let mut study = report::Study::new(
        &plan,
        args.seed,
        args.quick,
        &pools,
        train_results,
        choice,
        held_results,
    );
    timing.total_s = start.elapsed().as_secs_f64();
    study.timing = timing;
    plot::write_all(&args.out, &study)?;
    report::write(&args.out, &study)?;
    eprintln!(
        "detection: wrote {} in {:.1} s",
        args.out.display(),
        study.timing.total_s
    );
    Ok(())
}

/// The training and the held-out worlds of one case's pools, by role.
fn split_roles(pools: &[WorldPool]) -> (Vec<&WorldPool>, Vec<&WorldPool>) {
    pools.iter().partition(|p| p.world.role == Role::Training)
}
