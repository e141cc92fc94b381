//! The studies of drive-by bridge monitoring: research on top of the shipped code. They simulate
//! crossings with `driveby_vbi` and read them with the processor's own analysis
//! (`driveby_process`), so what they conclude is about what the trailer runs.
//!
//! | module | study |
//! |---|---|
//! | [`paper`] | `driveby study paper`: the paper's experiments, figures and a claim-by-claim report |
//! | [`detection`] | `driveby study detection`: how many crossings it takes to detect a damping change |
//! | [`fleet`] | `driveby fleet simulate`: a fleet's trailers' results stores, crossing by crossing |
//! | [`recording`] | a simulated crossing as the daemon records it, for the uplink's raw windows |
//! | [`plot_style`] | the bundled font and series colours of every PNG |
//! | [`shipped`] | the processor's own analysis on a simulated crossing: every "as shipped" number |
//! | [`rng`] | keyed seeds: every random draw from the identity of what it is for |
//! | [`template`] | reports' fixed prose in templates, filled with the run's numbers |
//!
//! The `driveby` command parses [`StudyArgs`] and calls [`run`].

pub mod detection;
pub mod fleet;
pub mod paper;
pub mod plot_style;
pub mod recording;
pub mod rng;
pub mod shipped;
pub mod template;

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

/// Arguments of `driveby study`.
#[derive(Args, Debug, Clone)]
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
    /// Detection study: the bridge's seasonal frequency swing, percent (amplitude of the
    /// yearly cosine; the plan's when absent).
    #[arg(long)]
    pub season_percent: Option<f64>,
    /// Detection study: trials per world and cell (the plan's when absent; fewer is a reduced
    /// run, and its report says so).
    #[arg(long)]
    pub trials: Option<usize>,
}

/// Runs the named study.
pub fn run(args: &StudyArgs) -> Result<()> {
    match args.name.as_str() {
        "paper" => paper::run(&paper::PaperArgs {
            out: args.out.clone(),
            seed: args.seed,
            quick: args.quick,
            jobs: args.jobs,
        }),
        "detection" => detection::run(&detection::DetectionArgs {
            out: args.out.clone(),
            seed: args.seed,
            quick: args.quick,
            jobs: args.jobs,
            season_percent: args.season_percent,
            trials: args.trials,
        }),
        other => bail!("unknown study `{other}`; available: paper, detection"),
    }
}
