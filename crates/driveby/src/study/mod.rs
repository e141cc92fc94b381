//! `driveby study`: the simulation studies (placeholder until the study lands).

use anyhow::{Result, bail};
use clap::Args;

#[derive(Args, Debug)]
pub struct StudyArgs {
    /// Which study: paper.
    pub name: String,
}

pub fn run(args: &StudyArgs) -> Result<()> {
    bail!("study `{}` is not available yet", args.name)
}
