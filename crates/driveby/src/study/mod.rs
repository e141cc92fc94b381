//! `driveby study`: simulation studies. `driveby study paper --out DIR` reproduces the paper's
//! experiments (figures 3-16, tables 2-3) with the simulator and the signal chain, and writes
//! `summary.json`, one PNG per figure and `REPORT.md` (each claim of the paper, held or not).
//!
//! Data flow: [`cases`] plans the crossings, [`run`] simulates them in parallel
//! ([`simulate`] + [`analysis`] per case), [`grouping`] groups the outputs into the paper's
//! experiments, [`claims`] checks the paper's claims on them, and [`figures`] and [`report`]
//! write the results.

mod analysis;
mod cases;
mod claim_list;
mod claim_noise;
mod claim_sweeps;
mod claim_truck;
mod claims;
mod experiments;
mod figures;
mod figures_sweeps;
mod grouping;
mod plot;
mod report;
mod run;
mod simulate;

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;

/// Arguments of `driveby study`.
#[derive(Args, Debug)]
pub struct StudyArgs {
    /// Which study: `paper` (the drive-by damping paper's experiments) or `detection` (how many
    /// crossings it takes to detect a damping change).
    pub name: String,
    /// Output folder (created if missing).
    #[arg(long, default_value = "study-out")]
    pub out: PathBuf,
    /// Seed of the road profiles, noise and fleet.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A thinned study (few damping levels, short approaches, 3 fleet members) for tests.
    #[arg(long)]
    pub quick: bool,
    /// Worker threads; 0 uses every core.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
}

/// Runs the named study.
pub fn run(args: &StudyArgs) -> Result<()> {
    match args.name.as_str() {
        "paper" => {}
        "detection" => {
            return crate::detection::run(&crate::detection::DetectionArgs {
                out: args.out.clone(),
                seed: args.seed,
                quick: args.quick,
            });
        }
        other => bail!("unknown study `{other}`; available: paper, detection"),
    }
    let start = Instant::now();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the output folder {}", args.out.display()))?;
    let plan = cases::Plan::paper(args.seed, args.quick)?;
    let outputs = run::run_all(&plan, args.jobs)?;
    let summary = grouping::summarize(&plan, &outputs)?;
    let claims = claims::check(&summary);
    let figures = figures::draw_all(&summary, &args.out)?;
    let total_s = start.elapsed().as_secs_f64();
    report::write(&args.out, &summary, &claims, &figures, total_s)?;
    eprintln!(
        "study paper: {} crossings in {:.1} s on {} threads; {}/{} claims held; wrote {}",
        plan.cases.len(),
        total_s,
        outputs.jobs,
        claims
            .iter()
            .filter(|c| c.verdict == claims::Verdict::Held)
            .count(),
        claims.len(),
        args.out.display()
    );
    Ok(())
}
