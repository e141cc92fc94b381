//! `driveby study paper --out DIR`: reproduces the paper's experiments (figures 3-16, tables
//! 2-3) with the simulator and the signal chain, and writes `summary.json`, one PNG per figure and `REPORT.md` (each claim of the paper, held or not).
//!
//! Data flow: [`cases`] plans the crossings, [`run`] simulates them in parallel
//! ([`simulate`] + [`analysis`] per case), [`grouping`] groups the outputs into the paper's
//! experiments, [`claims`] checks the paper's claims on them, and [`figures`] and [`report`]
//! write the results. Beside the paper's method, every crossing is also read by the shipped
//! processor (crate::shipped), and [`shipped_section`] reports what that indicator does.

mod analysis;
pub mod cases;
mod claim_list;
mod claim_noise;
mod claim_sweeps;
mod claim_truck;
mod claims;
mod experiments;
mod figures;
mod figures_sweeps;
mod grouping;
pub mod linearity;
pub(crate) mod plot;
mod report;
mod run;
mod shipped_section;
pub mod simulate;

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};

/// Bridge damping of the linearity check (claim C02), percent.
const LINEARITY_DAMPING_PERCENT: f64 = 2.0;

/// Largest RMS mismatch of the linearity check, relative to the difference signal, that counts
/// as the paper's "exactly": the time-stepping's own error on the two runs is about 1e-3.
pub const LINEARITY_TOLERANCE: f64 = 0.01;

/// What the paper study needs from the command line.
#[derive(Debug, Clone)]
pub struct PaperArgs {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Seed of the road profiles, noise and fleet.
    pub seed: u64,
    /// A thinned study (few damping levels, short approaches, 3 fleet members) for tests.
    pub quick: bool,
    /// Worker threads; 0 uses every core.
    pub jobs: usize,
}

/// Runs the paper study and writes its outputs.
pub fn run(args: &PaperArgs) -> Result<()> {
    let start = Instant::now();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the output folder {}", args.out.display()))?;
    let plan = cases::Plan::paper(args.seed, args.quick)?;
    let outputs = run::run_all(&plan, args.jobs)?;
    let mut summary = grouping::summarize(&plan, &outputs)?;
    summary.linearity = Some(linearity::check(args.seed, LINEARITY_DAMPING_PERCENT)?);
    let claims = claims::check(&summary);
    let figures = figures::draw_all(&summary, &args.out)?;
    let sweeps = shipped_section::sweeps(&outputs.cases);
    shipped_section::write_json(&args.out, &sweeps)?;
    let total_s = start.elapsed().as_secs_f64();
    report::write(&args.out, &summary, &claims, &figures, &sweeps, total_s)?;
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
