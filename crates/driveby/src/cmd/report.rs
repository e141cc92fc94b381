//! `driveby report --bridge ID`: a bridge's crossing history from the results store as a
//! table (entry times in UTC), a PNG trend plot of the damping indicator per crossing number (ln
//! of the peak over the moving-load prediction, or ln peak PSD without the vehicle's axles) with
//! the baseline band (mean ± 2 std) and the alarmed crossings marked, and the PSD plot of one
//! crossing (`--crossing ID`, else the latest complete) with its analysis band, its peak and the
//! bridge's expected f1 (from the bridges file `--config` names).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use driveby_acquire::utc_rfc3339_ms;
use driveby_process::store::Store;

use crate::exit_code::Code;
use crate::process_files::ProcessFiles;

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Bridge id as in bridges.toml.
    #[arg(long)]
    pub bridge: String,
    /// Results database.
    #[arg(long, default_value = "/var/lib/driveby/process.sqlite")]
    pub db: PathBuf,
    /// Write the PNG plots here (no plots without it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Crossing id whose PSD to plot; the latest complete one when absent.
    #[arg(long)]
    pub crossing: Option<i64>,
    /// process.toml, for the bridge's expected f1 marked on the PSD plot (from the bridges file
    /// it names, as `driveby process` reads it) [default: the built-in bridges].
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Replaces the bridges file process.toml names.
    #[arg(long)]
    pub bridges: Option<PathBuf>,
}

pub fn run(args: &ReportArgs) -> Result<()> {
    // A build without plots refuses --out before printing anything.
    #[cfg(not(feature = "plots"))]
    if let Some(out) = &args.out {
        return write_plots_absent(out);
    }
    // Opening would create an empty database where none is.
    if !args.db.is_file() {
        fail!(
            Code::NoInput,
            "{}: no results database there",
            args.db.display()
        );
    }
    let store = Store::open(&args.db)
        .with_context(|| format!("opening the results store {}", args.db.display()))?;
    let rows = store.history(&args.bridge).context("reading the history")?;
    if rows.is_empty() {
        fail!(
            Code::DataErr,
            "no crossings of bridge {} in {}",
            args.bridge,
            args.db.display()
        );
    }
    outln!(
        "{:>5} {:<24} {:<11} {:>5} {:>7} {:>8} {:>11} {:>8} {:>9} {:>7} {:>7} {:>4}  flags",
        "id",
        "entered (UTC)",
        "outcome",
        "ok",
        "v m/s",
        "f_pk Hz",
        "peak_psd",
        "truth%",
        "indicator",
        "stat",
        "thresh",
        "warn"
    )?;
    for r in &rows {
        outln!(
            "{:>5} {:<24} {:<11} {:>5} {:>7.2} {:>8} {:>11} {:>8} {:>9} {:>7} {:>7} {:>4}  {}",
            r.id,
            utc_rfc3339_ms(r.t_enter_ns),
            r.outcome,
            r.complete,
            r.speed_mps,
            r.peak_freq_hz.map_or("-".into(), |f| format!("{f:.3}")),
            r.peak_psd.map_or("-".into(), |p| format!("{p:.3e}")),
            r.truth_damping
                .map_or("-".into(), |d| format!("{:.2}", 100.0 * d)),
            r.damping_value.map_or("-".into(), |v| format!("{v:.3}")),
            r.statistic.map_or("-".into(), |s| format!("{s:+.3}")),
            r.threshold.map_or("-".into(), |t| format!("{t:.3}")),
            match r.warning {
                Some(true) => "YES",
                Some(false) => "no",
                None => "-",
            },
            r.flags.as_deref().unwrap_or("-")
        )?;
    }
    let Some(out) = &args.out else { return Ok(()) };
    let bridges = ProcessFiles::open(args.config.as_deref())?.bridges(args.bridges.as_deref())?;
    let f1_hz = bridges
        .bridges
        .iter()
        .find(|b| b.id == args.bridge)
        .and_then(|b| b.expected_f1_hz);
    write_plots(&store, &args.bridge, &rows, out, args.crossing, f1_hz)
}

#[cfg(feature = "plots")]
pub use super::report_plots::write_plots;

/// A build without the `plots` feature (the trailer's) draws no PNGs; it says so.
#[cfg(not(feature = "plots"))]
fn write_plots_absent(out: &std::path::Path) -> Result<()> {
    fail!(
        Code::Usage,
        "{}: this driveby was built without plots (cargo feature `plots`); run `driveby report` \
         without --out",
        out.display()
    )
}

/// The demo's call in a build without plots: nothing drawn, said once.
#[cfg(not(feature = "plots"))]
pub fn write_plots(
    _store: &Store,
    _bridge: &str,
    _rows: &[driveby_process::store::HistoryRow],
    out: &std::path::Path,
    _crossing: Option<i64>,
    _f1_hz: Option<f64>,
) -> Result<()> {
    write_plots_absent(out)
}
