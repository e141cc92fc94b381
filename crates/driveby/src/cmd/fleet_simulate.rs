//! `driveby fleet simulate`: a simulated fleet's trailer results stores (driveby_study::fleet),
//! K trailers over M bridges for D days, some bridges with a damping step, for real uplinks to
//! send to the back office; with --recordings each crossing also as the daemon's recording
//! (OUT/<trailer>/recordings/, beside the trailer's bridges.toml and trailer.toml), from which
//! the trailer's uplink cuts its raw windows. Prints the bridges and trailers it made;
//! progress on stderr.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use driveby_study::fleet::{FleetPlan, simulate_on};

use crate::exit_code::{Code, Failure};

/// `driveby fleet simulate`: K trailers over M bridges for D days into OUT/<trailer>/results.sqlite.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Trailers (alternately truck-trailer and quarter-pair, each its own unit and payload).
    #[arg(long, default_value_t = 20)]
    pub trailers: usize,
    /// Bridges.
    #[arg(long, default_value_t = 5)]
    pub bridges: usize,
    /// The bridges' spans, m, in turn (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "15,20,25")]
    pub spans: Vec<f64>,
    /// Days; each trailer crosses the bridges of its route once a day.
    #[arg(long, default_value_t = 14)]
    pub days: usize,
    /// Bridges on each trailer's route (default: 3, or every bridge if fewer).
    #[arg(long)]
    pub route: Option<usize>,
    /// The first N bridges (sim-bridge-000 on) get the damping step.
    #[arg(long, default_value_t = 0)]
    pub damaged: usize,
    /// The day the step happens (default: half way).
    #[arg(long)]
    pub from_day: Option<usize>,
    /// Damping ratio of the bridges, percent.
    #[arg(long, default_value_t = 2.0)]
    pub damping: f64,
    /// Damping ratio of a damaged bridge from --from-day on, percent.
    #[arg(long, default_value_t = 3.0)]
    pub damaged_damping: f64,
    /// Seed of every draw (roads, trailers, trips, weather, noise).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Day 0, as Unix seconds of its midnight (default 2026-01-01).
    #[arg(long)]
    pub start: Option<u64>,
    /// Worker threads; 0 uses every core.
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Also write each crossing as the acquisition daemon records it, into
    /// OUT/<trailer>/recordings/ (point the trailer's uplink `recordings` there to send raw
    /// windows; about 140 kB a crossing), with the trailer's bridges.toml and trailer.toml for
    /// `driveby analyze`.
    #[arg(long)]
    pub recordings: bool,
    /// Output folder: OUT/<trailer>/results.sqlite and OUT/fleet.json.
    #[arg(long)]
    pub out: PathBuf,
}

/// The plan `a` asks for.
pub fn plan(a: &SimulateArgs) -> Result<FleetPlan> {
    let mut plan = FleetPlan::new(a.trailers, a.bridges, a.days);
    plan.spans_m = a.spans.clone();
    if let Some(r) = a.route {
        plan.route = r;
    }
    plan.damaged = a.damaged;
    if let Some(d) = a.from_day {
        plan.from_day = d;
    }
    plan.damping_percent = a.damping;
    plan.damaged_percent = a.damaged_damping;
    plan.seed = a.seed;
    plan.recordings = a.recordings;
    if let Some(s) = a.start {
        plan.start_ns = s
            .checked_mul(1_000_000_000)
            .ok_or_else(|| Failure::error(Code::Usage, format!("--start {s}: too late")))?;
    }
    Ok(plan)
}

pub fn run(a: &SimulateArgs) -> Result<()> {
    let plan = plan(a)?;
    plan.validate()
        .map_err(|e| Failure::error(Code::Usage, format!("{e:#}")))?;
    let run = simulate_on(&plan, &a.out, a.jobs)?;
    outln!(
        "{} trailers, {} bridges, {} days: {} crossings stored ({} with a damping indicator) in {}",
        run.trailers.len(),
        run.bridges.len(),
        plan.days,
        run.stored,
        run.with_indicator,
        a.out.display()
    )?;
    for b in &run.bridges {
        let state = match b.damaged_from_day {
            Some(d) => format!(
                "damping {} % -> {} % from day {d}",
                plan.damping_percent, plan.damaged_percent
            ),
            None => format!("damping {} %", plan.damping_percent),
        };
        outln!(
            "  {}  span {} m  f1 {:.2} Hz  {state}",
            b.id,
            b.span_m,
            b.f1_hz
        )?;
    }
    for t in &run.trailers {
        outln!(
            "  {}  {:<13}  payload x{:.2}  {} crossings ({} with an indicator)  {}",
            t.id,
            t.vehicle,
            t.payload_factor,
            t.stored,
            t.with_indicator,
            t.store.display()
        )?;
        if let Some(r) = &t.recordings {
            outln!(
                "      recordings {} ({} bytes)",
                r.display(),
                t.recording_bytes
            )?;
        }
    }
    Ok(())
}
