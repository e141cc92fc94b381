//! `driveby fleet ingest|status --config fleet.toml`: the back office. `ingest` runs workers on
//! the stream's shared durable consumer (JetStream to PostgreSQL, exactly once) and evaluates
//! the bridges their reports touch; `status` lists the bridges with their states, the trailers
//! and crossings behind them, the latest alarms and the flagged trailers. `simulate` (with the
//! studies) writes a simulated fleet's trailer results stores for uplinks to send. `hub-config
//! --roster roster.toml` prints the fleet's nats-server account for a real hub.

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
    /// Bridges and their states, the trailers and crossings behind them, the latest alarms.
    Status(StatusArgs),
    /// The dashboard: web pages on the fleet's PostgreSQL, behind logins (or, with
    /// --add-user, create an account).
    Web(WebArgs),
    /// The fleet's nats-server account from its roster: every trailer, ingest worker and
    /// dashboard user with its permission lists, for the hub's `accounts { }` block.
    HubConfig(HubConfigArgs),
    /// A simulated fleet: each trailer's results store, filled by the processor's analysis of
    /// simulated crossings (several vehicle types and payloads, damping steps), for uplinks.
    #[cfg(feature = "studies")]
    Simulate(crate::cmd::fleet_simulate::SimulateArgs),
}

#[derive(Args, Debug)]
pub struct HubConfigArgs {
    /// roster.toml: the fleet, and each user's nkey public key or bcrypt password hash.
    #[arg(long)]
    pub roster: PathBuf,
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
    /// Only this bridge.
    #[arg(long, value_name = "ID")]
    pub bridge: Option<String>,
    /// One JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// `driveby fleet web`: the dashboard (crates/web) until SIGTERM, or with `--add-user` one
/// account created (its password from `--password-file` or the first line of standard input).
#[derive(Args, Debug)]
pub struct WebArgs {
    /// fleet.toml (only its `postgres` is used).
    #[arg(long)]
    pub config: PathBuf,
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub listen: std::net::SocketAddr,
    /// bridges.toml, whose coordinates place the bridges on the map.
    #[arg(long, value_name = "FILE")]
    pub bridges: Option<PathBuf>,
    /// Hours a session lasts after login.
    #[arg(long, default_value_t = 8.0)]
    pub session_hours: f64,
    /// Cookies only over HTTPS (default: unless listening on loopback; true behind a TLS proxy).
    #[arg(long, value_name = "BOOL")]
    pub secure_cookies: Option<bool>,
    /// Create this account instead of serving.
    #[arg(long, value_name = "USER")]
    pub add_user: Option<String>,
    /// The new account's fleet.
    #[arg(long, requires = "add_user", value_name = "FLEET")]
    pub fleet: Option<String>,
    /// The new account's role: viewer, engineer (acknowledges alarms) or admin (manages accounts).
    #[arg(long, default_value = "viewer")]
    pub role: String,
    /// File whose first line is the new account's password (default: standard input).
    #[arg(long, requires = "add_user", value_name = "FILE")]
    pub password_file: Option<PathBuf>,
    /// Change the account if it exists (its role, fleet and password; its sessions end).
    #[arg(long, requires = "add_user")]
    pub replace: bool,
    #[command(flatten)]
    pub log: LogArgs,
}

pub fn run(args: &FleetArgs) -> Result<()> {
    match &args.command {
        #[cfg(feature = "studies")]
        FleetCommand::Simulate(a) => crate::cmd::fleet_simulate::run(a),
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
        FleetCommand::HubConfig(a) => {
            let roster = driveby_fleet::hub::Roster::load(&a.roster).map_err(fleet_error)?;
            outln!("{}", roster.account_config().trim_end())?;
            Ok(())
        }
        FleetCommand::Status(a) => {
            let cfg = FleetConfig::load(&a.config).map_err(fleet_error)?;
            let status = driveby_fleet::status::query_blocking(&cfg.postgres, a.bridge.as_deref())
                .map_err(fleet_error)?;
            if a.json {
                outln!("{}", serde_json::to_string_pretty(&status)?)?;
            } else {
                outln!("{}", driveby_fleet::status::render(&status).trim_end())?;
            }
            Ok(())
        }
        FleetCommand::Web(a) => {
            use crate::exit_code::{Code, Failure};
            use driveby_web::WebError;
            let web_error = |e: WebError| match e {
                WebError::Fleet(f) => fleet_error(f),
                WebError::Config(c) => fleet_error(c.into()),
                e @ WebError::Invalid { .. } => Failure::error(Code::Usage, e.to_string()),
                e @ WebError::Io { .. } => Failure::error(Code::Unavailable, e.to_string()),
                e => Failure::error(Code::Internal, e.to_string()),
            };
            let cfg = FleetConfig::load(&a.config).map_err(fleet_error)?;
            if let Some(user) = &a.add_user {
                let role = driveby_web::auth::Role::parse(&a.role).ok_or_else(|| {
                    Failure::error(
                        Code::Usage,
                        format!("--role {}: viewer, engineer or admin", a.role),
                    )
                })?;
                let fleet = a
                    .fleet
                    .as_deref()
                    .ok_or_else(|| Failure::error(Code::Usage, "--add-user needs --fleet FLEET"))?;
                let text = match &a.password_file {
                    Some(p) => std::fs::read_to_string(p).map_err(|e| {
                        Failure::error(Code::NoInput, format!("{}: {e}", p.display()))
                    })?,
                    None => std::io::read_to_string(std::io::stdin()).map_err(|e| {
                        Failure::error(Code::NoInput, format!("standard input: {e}"))
                    })?,
                };
                let password = text.lines().next().unwrap_or("");
                driveby_web::accounts::add_user_blocking(
                    &cfg.postgres,
                    fleet,
                    user,
                    role,
                    password,
                    a.replace,
                )
                .map_err(web_error)?;
                outln!("account {user} ({}, fleet {fleet}) saved", role.name())?;
                return Ok(());
            }
            a.log.init();
            let hours = a.session_hours;
            if !(hours.is_finite() && hours > 0.0 && hours <= 720.0) {
                return Err(Failure::error(
                    Code::Usage,
                    format!("--session-hours {hours}: 0 < hours <= 720"),
                ));
            }
            let mut web = driveby_web::server::WebConfig::new(&cfg.postgres, a.listen);
            web.bridges = a.bridges.clone();
            web.session_ttl = std::time::Duration::from_secs_f64(hours * 3600.0);
            web.secure_cookies = a.secure_cookies;
            // The fleet's NATS: the crossings' raw windows for the MCAP downloads.
            web.nats = Some(cfg.nats.clone());
            let stop = stop_on_signal()?;
            driveby_web::server::serve_blocking(&web, stop, |addr| {
                tracing::info!(%addr, "dashboard listening");
                let _ = outln!("dashboard on http://{addr}/");
            })
            .map_err(web_error)?;
            Ok(())
        }
    }
}
