//! `driveby analyze FILE.mcap...`: the processor's analysis on recordings, no daemon needed.
//! The files form one stream (in the order given), fed through the same `Processor` the live
//! `driveby process` uses; each crossing is printed as one JSON object (`--json`, times in
//! nanoseconds since the Unix epoch) or a table row (entry time in UTC).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use driveby_acquire::utc_rfc3339_ms;
use driveby_process::processor::{Output, Processor};
use driveby_process::recording::feed_file_with;
use driveby_process::store::Store;
use driveby_wire::report::CrossingReport;

use crate::cmd::input_check;
use crate::exit_code::Code;
use crate::process_files::ProcessFiles;

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// MCAP recordings in the wire::topics format, analysed as one stream in this order.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// process.toml, as `driveby process` reads it: its settings, and the bridges and trailer
    /// files it names, relative to its folder [default: the built-in ones].
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Replaces the bridges file process.toml names.
    #[arg(long)]
    pub bridges: Option<PathBuf>,
    /// Replaces the trailer file process.toml names.
    #[arg(long)]
    pub trailer: Option<PathBuf>,
    /// One JSON object per crossing on stdout.
    #[arg(long)]
    pub json: bool,
    /// Include each crossing's PSD excerpt in the JSON.
    #[arg(long)]
    pub psd: bool,
    /// Also store the reports (and baselines) in this results database.
    #[arg(long)]
    pub db: Option<PathBuf>,
}

/// The JSON line of one report: the report plus the file it came from and the truth damping.
pub fn report_json(
    report: &CrossingReport,
    file: &str,
    with_psd: bool,
) -> serde_json::Result<serde_json::Value> {
    let mut r = report.clone();
    if !with_psd {
        r.psd = None;
    }
    // A report that cannot be encoded is an error, never a `null` line.
    let mut v = serde_json::to_value(&r)?;
    if let Some(obj) = v.as_object_mut() {
        obj.insert("file".into(), file.into());
        obj.insert(
            "truth_damping".into(),
            report.truth.as_ref().map(|t| t.damping).into(),
        );
    }
    Ok(v)
}

pub fn run(args: &AnalyzeArgs) -> Result<()> {
    let files = ProcessFiles::open(args.config.as_deref())?;
    let (bridges, trailer) =
        files.vehicle_and_bridges(args.bridges.as_deref(), args.trailer.as_deref())?;
    let config = files.config;
    // Every file first, so a wrong one is named before anything is analysed.
    for path in &args.files {
        input_check::has_analysed_topics(path)?;
    }
    let mut processor = Processor::new(&bridges.bridges, &trailer, &config);
    let mut store = match &args.db {
        Some(p) => Some(Store::open(p).with_context(|| format!("opening {}", p.display()))?),
        None => None,
    };
    let mut store_errors = Vec::new();
    let mut problems = Vec::new();
    let mut count = 0usize;
    if !args.json {
        outln!(
            "{:<12} {:<24} {:>6} {:<10} {:>8} {:>9} {:>11} {:>11} {:>8}  flags",
            "bridge",
            "entered (UTC)",
            "ok",
            "outcome",
            "v m/s",
            "f_pk Hz",
            "peak_psd",
            "band_pow",
            "truth%"
        )?;
    }
    // A closed pipe (`| head`) stops the analysis: main ends the command quietly.
    let emit = |line: String| outln!("{line}");
    let mut print = |outputs: Vec<Output>, file: &str| -> Result<()> {
        for o in outputs {
            if let (Some(st), Output::Baseline(b)) = (store.as_mut(), &o)
                && let Err(e) = st.save_baseline(b, 0)
            {
                store_errors.push(e.to_string());
            }
            let Output::Report(r) = o else { continue };
            if let Some(st) = store.as_mut()
                && let Err(e) = st.insert(&r)
            {
                store_errors.push(e.to_string());
            }
            count += 1;
            if args.json {
                emit(report_json(&r, file, args.psd)?.to_string())?;
            } else {
                let opt =
                    |x: Option<f64>, p: usize| x.map_or("-".to_owned(), |v| format!("{v:.p$e}"));
                emit(format!(
                    "{:<12} {:<24} {:>6} {:<10} {:>8.2} {:>9} {:>11} {:>11} {:>8}  {:?}",
                    r.bridge_id,
                    utc_rfc3339_ms(r.t_enter_ns),
                    r.complete,
                    serde_json::to_value(r.outcome)
                        .ok()
                        .and_then(|v| v.as_str().map(str::to_owned))
                        .unwrap_or_default(),
                    r.speed_mps,
                    r.peak_freq_hz.map_or("-".to_owned(), |f| format!("{f:.3}")),
                    opt(r.peak_psd, 3),
                    opt(r.band_power, 3),
                    r.truth
                        .as_ref()
                        .map_or("-".to_owned(), |t| format!("{:.2}", 100.0 * t.damping)),
                    r.quality.flags
                ))?;
            }
        }
        Ok(())
    };
    let mut last_file = String::new();
    for path in &args.files {
        let name = path.display().to_string();
        // Reports are printed as their crossings end, while the file streams past.
        let mut printed = Ok(());
        let summary = feed_file_with(path, &mut processor, |p| {
            let outputs = p.take_outputs();
            if printed.is_ok() && !outputs.is_empty() {
                printed = print(outputs, &name);
            }
        })
        .with_context(|| format!("analysing {name}"))?;
        printed?;
        if let Some(why) = summary.truncated {
            errln!(
                "warning: {why}; {} damaged record(s) skipped, {} messages analysed",
                summary.corrupt_records,
                summary.messages
            );
            problems.push(why);
        }
        if summary.bad_messages > 0 {
            errln!(
                "warning: {name}: {} messages did not decode",
                summary.bad_messages
            );
        }
        print(processor.take_outputs(), &name)?;
        last_file = name;
    }
    processor.finish();
    print(processor.take_outputs(), &last_file)?;
    if let Some(e) = store_errors.first() {
        fail!(
            Code::IoErr,
            "{} results could not be stored: {e}",
            store_errors.len()
        );
    }
    if count == 0 {
        errln!("no crossings of a configured bridge found");
    }
    if !problems.is_empty() {
        fail!(
            Code::DataErr,
            "{} recording(s) truncated: {}",
            problems.len(),
            problems.join("; ")
        );
    }
    Ok(())
}
