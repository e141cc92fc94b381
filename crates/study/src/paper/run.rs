//! Runs the planned cases in parallel over the cores (rayon), with a progress bar on a
//! terminal, and returns their outputs in plan order.

use std::io::IsTerminal;
use std::time::Instant;

use anyhow::{Context, Result, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use super::cases::Plan;
use super::simulate::{CaseOutput, run_case};

/// Outputs of every case, in plan order, and the wall time spent.
pub struct Outputs {
    pub cases: Vec<CaseOutput>,
    pub simulate_s: f64,
    pub jobs: usize,
}

fn progress(len: usize) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} crossings (eta {eta})",
    ) {
        bar.set_style(style);
    }
    bar.set_message("study paper");
    bar
}

/// Simulates every case of `plan` on `jobs` threads (0: one per core).
pub fn run_all(plan: &Plan, jobs: usize) -> Result<Outputs> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("starting the worker threads")?;
    let bar = progress(plan.cases.len());
    let start = Instant::now();
    let results: Vec<Result<CaseOutput>> = pool.install(|| {
        plan.cases
            .par_iter()
            .map(|case| {
                let out = run_case(case, plan.seed);
                bar.inc(1);
                out
            })
            .collect()
    });
    bar.finish_and_clear();
    let cases = results
        .into_iter()
        .collect::<Result<Vec<_>>>()
        .map_err(|e| anyhow!("a study case failed: {e:#}"))?;
    Ok(Outputs {
        cases,
        simulate_s: start.elapsed().as_secs_f64(),
        jobs: pool.current_num_threads(),
    })
}
