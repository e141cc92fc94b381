//! `driveby recover IN OUT`: turns a truncated or damaged recording (recorder killed, power
//! cut, bad sectors) into a valid MCAP file holding every message of its chunks that validate,
//! and its metadata.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use driveby_acquire::recover::recover;

#[derive(Args, Debug)]
pub struct RecoverArgs {
    /// The damaged recording.
    pub input: PathBuf,
    /// Where to write the recovered recording.
    pub output: PathBuf,
}

pub fn run(args: &RecoverArgs) -> Result<()> {
    let report = recover(&args.input, &args.output)?;
    outln!(
        "recovered {} messages and {} metadata records from {} into {}",
        report.messages,
        report.metadata,
        args.input.display(),
        args.output.display()
    )?;
    if report.corrupt > 0 {
        outln!("{} damaged record(s):", report.corrupt)?;
        for what in &report.damage {
            outln!("  {what}")?;
        }
        if report.corrupt > report.damage.len() as u64 {
            outln!(
                "  ... and {} more",
                report.corrupt - report.damage.len() as u64
            )?;
        }
    }
    Ok(())
}
