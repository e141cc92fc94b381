//! `driveby study detection`: how many crossings of one bridge does it take to detect a change,
//! and how often does the alarm cry wolf?
//!
//! Pipeline: [`cases`] (what is simulated) → [`pool`] (every crossing simulated once, reduced
//! to [`features`]) → [`trials`] (resampled baseline/current sets, every [`indicators`]
//! statistic, ROC area and detection rate at 5 % false alarms) and [`deployed`] (the processor's
//! own self-calibrated alarm on the same crossings) → [`report`] (detection.json, REPORT.md) and
//! [`plot`] (PNG figures). [`budget`] re-simulates the headline bridge one nuisance at a time
//! to show where the indicator's scatter comes from.

pub mod budget;
pub mod cases;
pub mod deployed;
pub mod features;
pub mod indicators;
pub mod plot;
pub mod pool;
pub mod report;
pub mod report_advice;
pub mod report_notes;
pub mod report_text;
pub mod trials;

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;

use cases::Plan;

/// Arguments of `driveby study detection`.
#[derive(Debug, Clone, Args)]
pub struct DetectionArgs {
    /// Directory for detection.json, REPORT.md and the PNG figures (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of every random draw (road, trailer, speeds, drifts, noise, trials).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A seconds-long run of the headline bridge only (few crossings and trials), for tests.
    #[arg(long)]
    pub quick: bool,
}

/// Wall-clock time of each phase, seconds.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Timing {
    pub simulate_s: f64,
    pub trials_s: f64,
    pub output_s: f64,
    pub total_s: f64,
    pub threads: usize,
    pub crossings_simulated: usize,
    pub budget_s: f64,
}

/// Runs the study and writes its outputs.
pub fn run(args: &DetectionArgs) -> Result<()> {
    let start = Instant::now();
    let plan = if args.quick {
        Plan::quick()
    } else {
        Plan::full()
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut timing = Timing {
        threads: rayon::current_num_threads(),
        ..Timing::default()
    };
    let mut outcomes = Vec::with_capacity(plan.cases.len());
    for (i, case) in plan.cases.iter().enumerate() {
        let t0 = Instant::now();
        let pool = pool::simulate_case(case, i, &plan.variation, args.seed)
            .with_context(|| format!("simulating {}", case.id))?;
        timing.simulate_s += t0.elapsed().as_secs_f64();
        timing.crossings_simulated += pool.states.iter().map(Vec::len).sum::<usize>();
        let t1 = Instant::now();
        let trials = trials::run_case(&pool, &plan, i, i == plan.headline_case, args.seed, None)
            .with_context(|| format!("trials of {}", case.id))?;
        let reference = trials::run_case(
            &pool,
            &plan,
            i,
            false,
            args.seed,
            Some(plan.reference_baseline),
        )
        .with_context(|| format!("reference-baseline trials of {}", case.id))?;
        let deployed = deployed::run_case(&pool, &plan, i, &case.id, args.seed)
            .with_context(|| format!("the processor's alarm on {}", case.id))?;
        timing.trials_s += t1.elapsed().as_secs_f64();
        eprintln!(
            "detection: {} done ({:.1} s so far)",
            case.id,
            start.elapsed().as_secs_f64()
        );
        outcomes.push(report::CaseOutcome::new(
            case.clone(),
            &pool,
            trials,
            reference,
            deployed,
            &plan,
        ));
    }
    let t_budget = Instant::now();
    let head = plan
        .cases
        .get(plan.headline_case)
        .context("the plan has no headline case")?;
    let budget = budget::run(
        head,
        plan.headline_case,
        &plan.variation,
        args.seed,
        plan.budget_crossings,
    )
    .context("the error budget")?;
    timing.budget_s = t_budget.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let mut study = report::Study::new(&plan, args.seed, args.quick, outcomes, budget)?;
    plot::write_all(&args.out, &study, &plan)?;
    timing.output_s = t2.elapsed().as_secs_f64();
    timing.total_s = start.elapsed().as_secs_f64();
    study.timing = timing;
    report::write(&args.out, &study, &plan)?;
    eprintln!(
        "detection: wrote {} in {:.1} s",
        args.out.display(),
        study.timing.total_s
    );
    Ok(())
}
