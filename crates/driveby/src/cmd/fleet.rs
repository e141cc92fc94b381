//! `driveby fleet ingest|status --config fleet.toml`: the back office. `ingest` runs workers on
//! the stream's shared durable consumer (JetStream to PostgreSQL, exactly once); `status` lists
//! the bridges, their crossings and the trailers behind them. The fleet statistic and the
//! bridges' states are not computed yet.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Result;
use clap::{Args, Subcommand};
use driveby_fleet::config::FleetConfig;
use driveby_fleet::ingest::IngestStats;

use crate::cmd::uplink::{fleet_error, stop_on_signal};
use crate::logging::LogArgs;

#[derive(Args, Debug)]
pub struct FleetArgs {
    #[command(subcommand)]
    pub command: FleetCommand,
}

#[derive(Subcommand, Debug)]
pub enum FleetCommand {
    /// Ingest workers: reports from JetStream into PostgreSQL, until SIGTERM.
    Ingest(IngestArgs),
    /// Bridges, crossings and the trailers behind them, from PostgreSQL.
    Status(StatusArgs),
}

#[derive(Args, Debug)]
pub struct IngestArgs {
    /// fleet.toml: servers, TLS, credentials, PostgreSQL, durable consumer.
    #[arg(long)]
    pub config: PathBuf,
    /// Workers in this process (more processes may share the same consumer).
    #[arg(long, default_value_t = 1)]
    pub workers: usize,
    #[command(flatten)]
    pub log: LogArgs,
}

#[derive(Args, Debug)]
pub struct StatusArgs {
    /// fleet.toml (only its `postgres` is used).
    #[arg(long)]
    pub config: PathBuf,
    /// One JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &FleetArgs) -> Result<()> {
    match &args.command {
        FleetCommand::Ingest(a) => {
            a.log.init();
            let cfg = FleetConfig::load(&a.config).map_err(fleet_error)?;
            let stop = stop_on_signal()?;
            let stats = Arc::new(IngestStats::default());
            driveby_fleet::ingest::run_blocking(&cfg, a.workers, Arc::clone(&stats), stop)
                .map_err(fleet_error)?;
            tracing::info!(
                stored = stats.stored(),
                duplicates = stats.duplicates(),
                rejected = stats.rejected(),
                "ingest stopped"
            );
            Ok(())
        }
        FleetCommand::Status(a) => {
            let cfg = FleetConfig::load(&a.config).map_err(fleet_error)?;
            let status =
                driveby_fleet::status::query_blocking(&cfg.postgres).map_err(fleet_error)?;
            if a.json {
                outln!("{}", serde_json::to_string_pretty(&status)?)?;
            } else {
                outln!("{}", driveby_fleet::status::render(&status).trim_end())?;
            }
            Ok(())
        }
    }
}
