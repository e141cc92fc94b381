//! `driveby modal`: natural frequencies of the configured bridge.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use driveby_vbi::{Bridge, BridgeConfig};
use serde::Deserialize;

use crate::bridge_args::BridgeArgs;

#[derive(Args, Debug)]
pub struct ModalArgs {
    /// Bridge file (TOML): a `[bridge]` table as in a scenario, or the bridge keys at top level.
    #[arg(long)]
    pub bridge: Option<PathBuf>,
    #[command(flatten)]
    pub overrides: BridgeArgs,
    /// Number of frequencies to print.
    #[arg(long, default_value_t = 5)]
    pub modes: usize,
    /// Print `{"frequencies_hz": [...]}` instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Deserialize)]
struct BridgeFile {
    bridge: BridgeConfig,
}

/// Reads a bridge configuration from a file holding either form.
pub fn read_bridge_file(path: &PathBuf) -> Result<BridgeConfig> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read bridge file {}", path.display()))?;
    if let Ok(file) = toml::from_str::<BridgeFile>(&text) {
        return Ok(file.bridge);
    }
    toml::from_str::<BridgeConfig>(&text)
        .with_context(|| format!("invalid bridge file {}", path.display()))
}

pub fn run(args: &ModalArgs) -> Result<()> {
    let mut cfg = match &args.bridge {
        Some(path) => read_bridge_file(path)?,
        None => BridgeConfig::paper(),
    };
    args.overrides.apply(&mut cfg);
    let bridge = Bridge::build(&cfg)?;
    let f: Vec<f64> = bridge
        .frequencies_hz()
        .into_iter()
        .take(args.modes.max(1))
        .collect();
    if args.json {
        outln!("{}", serde_json::json!({ "frequencies_hz": f }))?;
    } else {
        let p = &bridge.beam.properties;
        outln!(
            "bridge: {} m, {} elements, E = {:.3e} Pa, mu = {:.0} kg/m, J = {:.4} m^4, {} crack(s)",
            p.span_m,
            p.elements,
            p.youngs_modulus_pa,
            p.mass_per_length_kgpm,
            p.second_moment_m4,
            cfg.cracks.len()
        )?;
        for (j, fj) in f.iter().enumerate() {
            outln!("f{} = {fj:.4} Hz", j + 1)?;
        }
    }
    Ok(())
}
