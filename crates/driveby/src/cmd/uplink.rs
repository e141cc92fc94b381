//! `driveby uplink --config uplink.toml`: the trailer's stored crossing reports to the fleet's
//! NATS JetStream, store and forward, until SIGTERM or SIGINT (`driveby_fleet::uplink`).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use driveby_fleet::FleetError;
use driveby_fleet::config::UplinkConfig;

use crate::exit_code::{Code, Failure};
use crate::logging::LogArgs;

#[derive(Args, Debug)]
pub struct UplinkArgs {
    /// uplink.toml: fleet, trailer, results store, state file, servers, TLS, credentials.
    #[arg(long)]
    pub config: PathBuf,
    #[command(flatten)]
    pub log: LogArgs,
}

/// A fleet error as the command's error, with the exit status its kind calls for.
pub fn fleet_error(e: FleetError) -> anyhow::Error {
    let code = match &e {
        FleetError::Config(_) => Code::Config,
        FleetError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            Code::NoInput
        }
        FleetError::Io { .. } | FleetError::Sqlite { .. } => Code::IoErr,
        FleetError::Nats { .. } => Code::Unavailable,
        #[cfg(feature = "fleet")]
        FleetError::Postgres { .. } => Code::Unavailable,
        FleetError::Migration(_) => Code::DataErr,
        FleetError::Runtime(_) => Code::Internal,
    };
    // The whole chain on one line: "postgres connecting (...): error connecting to server:
    // Connection refused (os error 111)".
    let mut message = e.to_string();
    let mut cause = std::error::Error::source(&e);
    while let Some(c) = cause {
        let text = c.to_string();
        if !message.contains(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
        cause = c.source();
    }
    Failure::error(code, message)
}

/// A stop signal that turns true on SIGTERM or SIGINT.
pub fn stop_on_signal() -> Result<driveby_fleet::watch::Receiver<bool>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let (tx, rx) = driveby_fleet::watch::channel(false);
    let mut signals = signal_hook::iterator::Signals::new([SIGTERM, SIGINT])
        .context("cannot install the SIGTERM/SIGINT handlers")?;
    std::thread::Builder::new()
        .name("driveby-signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                tracing::info!(signal = sig, "stopping");
                let _ = tx.send(true);
            }
        })
        .context("cannot start the signal thread")?;
    Ok(rx)
}

pub fn run(args: &UplinkArgs) -> Result<()> {
    args.log.init();
    let cfg = UplinkConfig::load(&args.config).map_err(fleet_error)?;
    tracing::info!(fleet = %cfg.fleet, trailer = %cfg.trailer, store = %cfg.store.display(),
        servers = ?cfg.nats.servers, tls = cfg.nats.tls, "uplink starting");
    let stop = stop_on_signal()?;
    driveby_fleet::uplink::run_blocking(cfg, stop).map_err(fleet_error)
}
