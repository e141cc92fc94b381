//! `driveby status`: for the person installing a trailer. Attaches to the running acquisition
//! daemon (its health on iceoryx2) and processor (its iceoryx2 node and results store) and
//! shows each sensor node, GNSS, the speed source, the CAN bus, the recorder, the last crossing
//! and the uplink's backlog (`--uplink-config`), refreshed in the terminal until Ctrl-C;
//! `--once` prints it once and `--json` one snapshot as JSON. Ends with status 69 (unavailable),
//! one line per reason on standard error, when something an installer must fix is wrong
//! ([`check::problems`]).

mod check;
mod gather;
mod render;
mod snapshot;
#[cfg(feature = "uplink")]
mod uplink;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use driveby_wire::can::TypedCodec;
use driveby_wire::config::ConfigFile;
use driveby_wire::config::{AcquireConfig, Iceoryx2Config};
use serde::Serialize;

use crate::exit_code::Code;
use crate::process_files::ProcessFiles;
use check::{Limits, Problem};
use gather::{ProcessorRef, Watch};
use snapshot::{Snapshot, UplinkState};

#[derive(Args, Debug)]
pub struct StatusArgs {
    /// acquire.toml of the daemon: its iceoryx2 file and DBC [default: built-in defaults].
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// iceoryx2.toml (services, root and prefix); overrides the one acquire.toml or
    /// process.toml names.
    #[arg(long)]
    pub iceoryx2: Option<PathBuf>,
    /// process.toml of the processor: its iceoryx2 node name and results store.
    #[arg(long)]
    pub process_config: Option<PathBuf>,
    /// The results database; overrides process.toml's.
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// uplink.toml of the trailer's uplink, for its backlog [default: /etc/driveby/uplink.toml
    /// when it exists].
    #[cfg(feature = "uplink")]
    #[arg(long)]
    pub uplink_config: Option<PathBuf>,
    /// Print one snapshot as JSON and exit with the status.
    #[arg(long, conflicts_with = "once")]
    pub json: bool,
    /// Print the text once and exit with the status.
    #[arg(long)]
    pub once: bool,
    /// With --json or --once: wait this long for the health reports (two per node, for a
    /// measured sample rate), s.
    #[arg(long = "wait", value_name = "S", default_value_t = 12.0)]
    pub wait_s: f64,
    /// Refresh interval of the live view, s.
    #[arg(long = "interval", value_name = "S", default_value_t = 1.0)]
    pub interval_s: f64,
    /// No GNSS fix or no speed source this long after the daemon started is a problem, s.
    #[arg(long = "grace", value_name = "S", default_value_t = 60.0)]
    pub grace_s: f64,
}

/// The JSON form: the snapshot, what is wrong, and the exit status it gives.
#[derive(Serialize)]
struct JsonReport<'a> {
    #[serde(flatten)]
    snapshot: &'a Snapshot,
    problems: &'a [Problem],
    warnings: &'a [Problem],
    exit_status: u8,
}

/// The iceoryx2 services, DBC and processor to look at, by the same rules as `driveby
/// acquire` and `driveby process` resolve their files.
fn resolve(args: &StatusArgs) -> Result<(Iceoryx2Config, TypedCodec, f64, ProcessorRef)> {
    let acquire = match &args.config {
        Some(p) => Some(AcquireConfig::from_file(p)?),
        None => None,
    };
    let process = ProcessFiles::open(args.process_config.as_deref())?;
    let ice_file = match (&args.iceoryx2, &acquire) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(a)) => Some(a.iceoryx2.clone()),
        (None, None) => process.iceoryx2_path(None),
    };
    let ice = match ice_file {
        Some(p) => Iceoryx2Config::from_file(&p)?,
        None => Iceoryx2Config::default(),
    };
    let codec = match &acquire {
        Some(a) => TypedCodec::from_file(&a.dbc)?,
        None => TypedCodec::from_dbc_str(driveby_wire::DRIVEBY_DBC).context("the built-in DBC")?,
    };
    let silent_after_s = acquire
        .as_ref()
        .map_or_else(AcquireConfig::default, Clone::clone)
        .health
        .node_silent_after_s;
    let db = process.db(args.db.as_deref());
    Ok((
        ice,
        codec,
        silent_after_s,
        ProcessorRef {
            node_name: process.config.service.node_name,
            db,
        },
    ))
}

/// The uplink whose backlog is shown, when there is one.
#[cfg(feature = "uplink")]
type UplinkSource = Option<uplink::UplinkRef>;
/// A build without the uplink shows none.
#[cfg(not(feature = "uplink"))]
struct UplinkSource;

#[cfg(feature = "uplink")]
fn open_uplink(args: &StatusArgs) -> Result<UplinkSource> {
    const INSTALLED: &str = "/etc/driveby/uplink.toml";
    match &args.uplink_config {
        Some(p) => Ok(Some(uplink::UplinkRef::open(p)?)),
        None if std::path::Path::new(INSTALLED).is_file() => Ok(Some(uplink::UplinkRef::open(
            std::path::Path::new(INSTALLED),
        )?)),
        None => Ok(None),
    }
}

#[cfg(not(feature = "uplink"))]
fn open_uplink(_args: &StatusArgs) -> Result<UplinkSource> {
    Ok(UplinkSource)
}

#[cfg(feature = "uplink")]
fn uplink_now(u: &UplinkSource) -> Option<UplinkState> {
    u.as_ref().map(uplink::UplinkRef::state)
}

#[cfg(not(feature = "uplink"))]
fn uplink_now(_u: &UplinkSource) -> Option<UplinkState> {
    None
}

/// The snapshot now, with the uplink's backlog.
fn snapshot(watch: &Watch, processor: &ProcessorRef, uplink: &UplinkSource) -> Snapshot {
    let mut s = watch.snapshot(processor);
    s.uplink = uplink_now(uplink);
    s
}

fn seconds(what: &str, s: f64) -> Result<Duration> {
    if !(s.is_finite() && (0.0..=3600.0).contains(&s)) {
        fail!(Code::Usage, "--{what} {s}: not a time from 0 to 3600 s");
    }
    Ok(Duration::from_secs_f64(s))
}

pub fn run(args: &StatusArgs) -> Result<()> {
    let wait = seconds("wait", args.wait_s)?;
    let interval = seconds("interval", args.interval_s)?.max(Duration::from_millis(100));
    seconds("grace", args.grace_s)?;
    let limits = Limits {
        grace_s: args.grace_s,
        ..Limits::default()
    };
    let (ice, codec, silent_after_s, processor) = resolve(args)?;
    let uplink = open_uplink(args)?;
    let mut watch =
        Watch::open(&ice, codec, silent_after_s).context("attaching to the daemon's health")?;
    let problems = if args.json || args.once {
        let deadline = Instant::now() + wait;
        loop {
            watch.drain();
            let left = deadline.saturating_duration_since(Instant::now());
            if watch.settled() || left.is_zero() {
                break;
            }
            watch.wait(left.min(Duration::from_millis(200)));
        }
        let s = snapshot(&watch, &processor, &uplink);
        let (problems, warnings) = (check::problems(&s, &limits), check::warnings(&s));
        if args.json {
            let report = JsonReport {
                snapshot: &s,
                problems: &problems,
                warnings: &warnings,
                exit_status: exit_status(&problems),
            };
            let text = serde_json::to_string_pretty(&report).context("encoding the snapshot")?;
            outln!("{text}")?;
        } else {
            outln!("{}", render::text(&s, &problems, &warnings).trim_end())?;
        }
        problems
    } else {
        live(&mut watch, &processor, &uplink, &limits, interval)?
    };
    if problems.is_empty() {
        return Ok(());
    }
    for p in &problems {
        errln!("problem: {}", p.message);
    }
    fail!(
        Code::Unavailable,
        "{} problem(s) an installer must fix (listed above)",
        problems.len()
    );
}

fn exit_status(problems: &[Problem]) -> u8 {
    if problems.is_empty() {
        Code::Ok.status()
    } else {
        Code::Unavailable.status()
    }
}

/// Redraws the screen every `interval` until Ctrl-C (or SIGTERM); the last judgement decides
/// the exit status.
fn live(
    watch: &mut Watch,
    processor: &ProcessorRef,
    uplink: &UplinkSource,
    limits: &Limits,
    interval: Duration,
) -> Result<Vec<Problem>> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, stop.clone())
            .with_context(|| format!("cannot install the handler for signal {signal}"))?;
    }
    loop {
        watch.drain();
        let s = snapshot(watch, processor, uplink);
        let (problems, warnings) = (check::problems(&s, limits), check::warnings(&s));
        // Clear the screen and go home, then the text: no terminal library needed.
        outln!(
            "\x1b[2J\x1b[H{}\n\n(refreshed every {:.1} s; Ctrl-C to quit)",
            render::text(&s, &problems, &warnings).trim_end(),
            interval.as_secs_f64()
        )?;
        let next = Instant::now() + interval;
        while !stop.load(Ordering::Relaxed) {
            let left = next.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            // Wakes on the daemon's health events too; short waits keep Ctrl-C prompt.
            watch.wait(left.min(Duration::from_millis(100)));
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(problems);
        }
    }
}
