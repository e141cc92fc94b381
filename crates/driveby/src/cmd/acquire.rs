//! `driveby acquire`: the acquisition daemon. Reads frames from SocketCAN, a candump log, an
//! MCAP recording or the built-in simulator; decodes, time-stamps and publishes them over
//! iceoryx2; records raw and decoded topics to rotating MCAP files. Exits 0 when a file or
//! simulator source is exhausted or on SIGTERM/SIGINT (recording finished either way).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use clap::Args;
use driveby_acquire::core::speed::SpeedPriority;
use driveby_acquire::core::{AcquireCore, CoreConfig};
use driveby_acquire::daemon::{RunOptions, Sinks, run as run_loop};
use driveby_acquire::ipc::{IpcPublisher, WhenFull};
use driveby_acquire::recorder::{Recorder, RecorderOptions};
use driveby_acquire::retention::Retention;
use driveby_acquire::service::SdNotify;
use driveby_acquire::source::candump::CandumpSource;
use driveby_acquire::source::mcap_replay::McapSource;
use driveby_acquire::source::sim::{SimSettings, SimSource};
use driveby_acquire::source::socket::SocketCanSource;
use driveby_acquire::source::{FrameSource, now_ns, sim_route};
use driveby_wire::can::TypedCodec;
use driveby_wire::config::ConfigFile;
use driveby_wire::config::{
    AcquireConfig, BridgesConfig, Iceoryx2Config, SourceConfig, TrailerConfig,
};

use crate::exit_code::{Code, Failure};
use crate::logging::LogArgs;

#[derive(Args, Debug)]
pub struct AcquireArgs {
    /// Frame source: can:IFACE, candump:FILE, mcap:FILE or sim:SCENARIO (default, route, or a
    /// scenario/route TOML); replaces acquire.toml's [source].
    #[arg(long)]
    pub source: Option<SourceConfig>,
    /// Record MCAP files into this folder (overrides acquire.toml's record.dir and enables it).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// acquire.toml; without it the built-in DBC, trailer and iceoryx2 defaults are used and
    /// nothing is recorded unless --record is given.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// bridges.toml for the simulator's route [default: beside --config, else built in].
    #[arg(long)]
    pub bridges: Option<PathBuf>,
    /// iceoryx2.toml (services, iceoryx2 root and prefix); overrides acquire.toml's.
    #[arg(long)]
    pub iceoryx2: Option<PathBuf>,
    /// Replay files and the simulator at their recorded rate.
    #[arg(long, conflicts_with = "fast")]
    pub realtime: bool,
    /// Replay files and the simulator as fast as possible (the default).
    #[arg(long)]
    pub fast: bool,
    /// Do not publish over iceoryx2.
    #[arg(long)]
    pub no_ipc: bool,
    #[command(flatten)]
    pub log: LogArgs,
}

/// Everything the daemon needs, from acquire.toml or built-in defaults.
pub struct Loaded {
    pub config: AcquireConfig,
    pub codec: TypedCodec,
    pub trailer: TrailerConfig,
    pub iceoryx2: Iceoryx2Config,
    pub bridges: BridgesConfig,
}

/// Loads the configuration files, naming the one at fault.
pub fn load(config: Option<&Path>, bridges: Option<&Path>) -> Result<Loaded> {
    let Some(path) = config else {
        let mut config = AcquireConfig::default();
        config.record.enabled = false;
        let bridges = match bridges {
            Some(p) => BridgesConfig::from_file(p)?,
            None => BridgesConfig::default(),
        };
        return Ok(Loaded {
            config,
            codec: TypedCodec::from_dbc_str(driveby_wire::DRIVEBY_DBC)
                .context("the built-in DBC")?,
            trailer: TrailerConfig::default(),
            iceoryx2: Iceoryx2Config::default(),
            bridges,
        });
    };
    let config = AcquireConfig::from_file(path)?;
    let codec = TypedCodec::from_file(&config.dbc)?;
    let trailer = TrailerConfig::from_file(&config.trailer)?;
    let iceoryx2 = Iceoryx2Config::from_file(&config.iceoryx2)?;
    let beside = path.parent().unwrap_or(Path::new(".")).join("bridges.toml");
    let bridges = match bridges {
        Some(p) => BridgesConfig::from_file(p)?,
        None if beside.exists() => BridgesConfig::from_file(&beside)?,
        None => BridgesConfig::default(),
    };
    Ok(Loaded {
        config,
        codec,
        trailer,
        iceoryx2,
        bridges,
    })
}

/// Simulator settings for the trailer and the first bridge; time starts now.
pub fn sim_settings(loaded: &Loaded, gap_s: f64) -> Result<SimSettings> {
    let Some(bridge) = loaded.bridges.bridges.first() else {
        fail!(
            Code::Config,
            "bridges.toml lists no bridge for the simulated route"
        );
    };
    Ok(SimSettings {
        codec: loaded.codec.clone(),
        trailer: loaded.trailer.clone(),
        bridge: bridge.clone(),
        start_t_ns: now_ns(),
        gap_s,
        latency_ns: CoreConfig::default().clock.latency_ns,
        counter_start: 0,
    })
}

/// Opens the configured source; `realtime` is the source's pacing.
fn open_source(loaded: &Loaded) -> Result<(Box<dyn FrameSource>, bool)> {
    Ok(match &loaded.config.source {
        SourceConfig::Can { interface } => (Box::new(SocketCanSource::open(interface)?), false),
        SourceConfig::Candump { path } => (Box::new(CandumpSource::open(path)?), false),
        SourceConfig::Mcap { path, realtime } => (Box::new(McapSource::open(path)?), *realtime),
        SourceConfig::Sim { scenario, realtime } => {
            let route = sim_route::load(scenario)?;
            let settings = sim_settings(loaded, route.gap_s)?;
            (
                Box::new(
                    SimSource::new(route.crossings, settings)?
                        .with_silent_nodes(&route.silent_nodes),
                ),
                *realtime,
            )
        }
    })
}

pub fn run(args: &AcquireArgs) -> Result<()> {
    args.log.init();
    let mut loaded = load(args.config.as_deref(), args.bridges.as_deref())?;
    if let Some(p) = &args.iceoryx2 {
        loaded.iceoryx2 = Iceoryx2Config::from_file(p)?;
    }
    if let Some(s) = &args.source {
        loaded.config.source = s.clone();
    } else if args.config.is_none() {
        fail!(
            Code::Usage,
            "give --source KIND:ARG or --config acquire.toml"
        );
    }
    if let Some(dir) = &args.record {
        loaded.config.record.enabled = true;
        loaded.config.record.dir = dir.clone();
    }
    let (mut source, mut realtime) = open_source(&loaded)?;
    if args.realtime {
        realtime = true;
    }
    if args.fast {
        realtime = false;
    }
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, stop.clone())
            .with_context(|| format!("cannot install the handler for signal {signal}"))?;
    }
    // Before the recorder, so a daemon that cannot publish leaves no recording behind.
    let ipc = if args.no_ipc {
        None
    } else {
        Some(open_ipc(&loaded.iceoryx2, source.is_live(), &stop)?)
    };
    let cfg = &loaded.config;
    let recorder = if cfg.record.enabled {
        let opts = RecorderOptions::from(&cfg.record);
        let retention = Retention::from(&cfg.record);
        Some(Recorder::in_dir(&cfg.record.dir, opts, source.iface())?.with_retention(retention))
    } else {
        None
    };
    let core_cfg = CoreConfig {
        silent_after_ns: (cfg.health.node_silent_after_s * 1e9) as u64,
        speed_priority: SpeedPriority::new(&cfg.speed.ccvs_source_addresses)
            .context("acquire.toml speed.ccvs_source_addresses: 1 to 16 distinct addresses")?,
        speed_silent_after_ns: (cfg.speed.source_silent_after_s * 1e9) as u64,
        ..CoreConfig::default()
    };
    let mut core = AcquireCore::new(loaded.codec.clone(), &loaded.trailer, core_cfg);
    let mut sinks = Sinks { recorder, ipc };
    let opts = RunOptions {
        realtime,
        health_interval_ns: (cfg.health.interval_s * 1e9) as u64,
        stop,
    };
    tracing::info!(source = ?cfg.source, realtime, record = cfg.record.enabled, "acquiring");
    let summary = run_loop(
        source.as_mut(),
        &mut core,
        &mut sinks,
        &opts,
        &mut SdNotify::from_env(),
    )?;
    let c = &summary.counters;
    tracing::info!(
        frames = c.frames,
        accel_batches = summary.accel_batches,
        gnss_fixes = summary.gnss_fixes,
        counter_gaps = c.counter_gaps,
        unknown_ids = c.unknown_ids,
        bad_lengths = c.bad_lengths,
        frames_durable = summary.record.frames_durable,
        recordings_deleted = summary.record.files_deleted,
        stopped_by_signal = summary.stopped,
        files = ?summary.files,
        "acquisition finished"
    );
    let file = match &cfg.source {
        SourceConfig::Candump { path } => Some(("a candump log", path)),
        SourceConfig::Mcap { path, .. } => Some(("an MCAP recording with /can/frames", path)),
        _ => None,
    };
    if let Some((kind, path)) = file
        && c.frames == 0
        && !summary.stopped
    {
        fail!(
            Code::DataErr,
            "{}: no CAN frames in it (expected {kind})",
            path.display()
        );
    }
    Ok(())
}

/// Opens the daemon's publishers (discarding for a full subscriber from a live bus, waiting for
/// it from a replay or the simulator, until `stop`: `live`); a service that already has its
/// publisher means another daemon is running (iceoryx2 calls it
/// `ExceedsMaxSupportedPublishers`).
pub fn open_ipc(ice: &Iceoryx2Config, live: bool, stop: &Arc<AtomicBool>) -> Result<IpcPublisher> {
    let publisher = IpcPublisher::open(ice, WhenFull::for_source(live)).map_err(|e| {
        if e.reason.contains("ExceedsMaxSupportedPublishers") {
            Failure::error(
                Code::Unavailable,
                format!(
                    "another acquisition daemon is already running: iceoryx2 service `{}` \
                     already has its publisher; stop it first (systemctl stop driveby-acquire)",
                    e.name
                ),
            )
        } else {
            e.into()
        }
    })?;
    Ok(publisher.stop_waiting_on(Arc::clone(stop)))
}
