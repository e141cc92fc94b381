//! `driveby recover IN OUT`: turns a truncated recording (recorder killed, power cut) into a
//! valid MCAP file holding every message of its complete chunks.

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
        "recovered {} messages from {} into {}",
        report.messages,
        args.input.display(),
        args.output.display()
    )?;
    if let Some(why) = report.stopped {
        outln!("reading stopped at the damaged tail: {why}")?;
    }
    Ok(())
}
