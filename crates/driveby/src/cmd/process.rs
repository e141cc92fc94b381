//! `driveby process`: the live processor. Subscribes to the acquisition daemon's iceoryx2
//! services, reports every crossing as one structured tracing event, publishes it on
//! `/crossing/report` and stores it (SQLite, writer thread); tells systemd when it is ready and
//! that it is alive (sd_notify READY and WATCHDOG); SIGTERM ends it cleanly, reporting
//! crossings in flight as ended.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use driveby_process::live::{self, LiveExit, LiveHooks, LiveStats, ReportPublisher};
use driveby_process::processor::{Output, Processor};
use driveby_process::report::CrossingReport;
use driveby_process::store::{Store, StoreWriter};

use crate::logging::LogArgs;
use crate::process_files::ProcessFiles;

#[derive(Args, Debug)]
pub struct ProcessArgs {
    /// process.toml; its bridges/trailer/iceoryx2 paths are relative to its folder.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Overrides the bridges file named in the config.
    #[arg(long)]
    pub bridges: Option<PathBuf>,
    /// Overrides the trailer file named in the config.
    #[arg(long)]
    pub trailer: Option<PathBuf>,
    /// Overrides the iceoryx2 file named in the config.
    #[arg(long)]
    pub iceoryx2: Option<PathBuf>,
    /// Overrides the results database of the config.
    #[arg(long)]
    pub db: Option<PathBuf>,
    #[command(flatten)]
    pub log: LogArgs,
}

/// Logs one crossing as one structured event.
pub fn log_report(r: &CrossingReport) {
    let json = serde_json::to_string(&{
        let mut slim = r.clone();
        slim.psd = None;
        slim
    })
    .unwrap_or_default();
    let outcome = serde_json::to_value(r.outcome)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default();
    tracing::info!(
        target: "driveby::crossing",
        bridge_id = %r.bridge_id,
        complete = r.complete,
        outcome = %outcome,
        t_enter_ns = r.t_enter_ns,
        t_exit_ns = r.t_exit_ns,
        speed_mps = r.speed_mps,
        peak_freq_hz = r.peak_freq_hz,
        peak_psd = r.peak_psd,
        band_power = r.band_power,
        flags = ?r.quality.flags,
        truth_damping = r.truth.as_ref().map(|t| t.damping),
        report = %json,
        "crossing"
    );
    if let Some(c) = r.change.as_ref().filter(|c| c.warning) {
        tracing::warn!(
            target: "driveby::alarm",
            bridge_id = %r.bridge_id,
            t_enter_ns = r.t_enter_ns,
            indicator = c.indicator.name(),
            statistic = c.statistic,
            threshold = c.threshold,
            sliding_n = c.sliding_n,
            baseline_n = c.baseline_n,
            "damping indicator fell below the baseline at matched speed, beyond the alarm threshold"
        );
    }
}

struct Hooks<'a> {
    publisher: ReportPublisher,
    writer: &'a StoreWriter,
    watchdog: Option<Duration>,
    last_ping: Instant,
    /// Logged (and READY sent) when the subscriptions are first open.
    ready: Option<ReadyInfo>,
}

struct ReadyInfo {
    bridges: usize,
    db: String,
    accel: String,
}

impl LiveHooks for Hooks<'_> {
    fn output(&mut self, output: &Output, _stats: &LiveStats) {
        match output {
            Output::Axle(a) => tracing::debug!(
                bridge_id = %a.bridge_id, axle = %a.axle.as_str(), kind = ?a.kind, t_ns = a.t_ns,
                "axle edge"
            ),
            Output::Report(r) => {
                log_report(r);
                if let Err(e) = self.publisher.publish(r) {
                    tracing::warn!(
                        error = %e,
                        failed = self.publisher.failed(),
                        "could not publish the crossing report"
                    );
                }
                if !self.writer.submit(r) {
                    tracing::warn!("results store queue full: report not stored");
                }
            }
            Output::Baseline(b) => {
                self.writer.submit_baseline(b, 0);
            }
        }
    }

    fn tick(&mut self, _stats: &LiveStats) -> bool {
        if let Some(interval) = self.watchdog
            && self.last_ping.elapsed() >= interval / 2
        {
            let _ = sd_notify::notify(&[sd_notify::NotifyState::Watchdog]);
            self.last_ping = Instant::now();
        }
        true
    }

    fn input_gap(&mut self, silent_s: f64, stats: &LiveStats) {
        tracing::warn!(
            silent_s,
            input_gaps = stats.input_gaps,
            sequence_gaps = stats.sequence_gaps,
            missing_samples = stats.missing_samples,
            "no input from acquisition; crossings in flight ended as data gaps, re-attaching"
        );
    }

    fn attached(&mut self, stats: &LiveStats) {
        match self.ready.take() {
            Some(r) => {
                tracing::info!(
                    bridges = r.bridges,
                    db = %r.db,
                    accel = %r.accel,
                    "driveby process ready"
                );
                let _ = sd_notify::notify(&[sd_notify::NotifyState::Ready]);
            }
            None => tracing::info!(
                input_gaps = stats.input_gaps,
                "re-attached to the acquisition services"
            ),
        }
    }
}

pub fn run(args: &ProcessArgs) -> Result<()> {
    args.log.init();
    let files = ProcessFiles::open(args.config.as_deref())?;
    let (bridges, trailer) =
        files.vehicle_and_bridges(args.bridges.as_deref(), args.trailer.as_deref())?;
    let ice = files.iceoryx2(args.iceoryx2.as_deref())?;
    let db = files.db(args.db.as_deref());
    let config = &files.config;
    if let Some(path) = args.config.as_deref() {
        for d in config.deprecations(&path.display().to_string()) {
            tracing::warn!("{d}");
        }
    }
    let mut processor = Processor::new(&bridges.bridges, &trailer, config);
    // Stored baselines go on; stored crossings, replayed again, change no baseline.
    let stored = Store::open(&db)
        .and_then(|s| s.resume(&mut processor))
        .with_context(|| format!("opening the results store {}", db.display()))?;
    for bridge in &stored.unreadable {
        tracing::warn!(
            bridge_id = %bridge,
            "stored baseline is of an older format; the bridge builds a new one"
        );
    }
    for refused in &stored.refused {
        tracing::warn!(%refused, "stored baseline not restored; the bridge builds a new one");
    }
    tracing::info!(
        indicator = processor.indicator().name(),
        restored = stored.restored,
        known_crossings = stored.known_crossings,
        "damping indicator"
    );
    let writer = StoreWriter::spawn(&db, config.store.queue)
        .with_context(|| format!("starting the store writer on {}", db.display()))?;
    let node = live::create_node(&config.service.node_name, &ice).context("iceoryx2 node")?;
    let publisher =
        ReportPublisher::open(&node, &config.report_service(&ice)).context("report service")?;
    let mut hooks = Hooks {
        publisher,
        writer: &writer,
        watchdog: sd_notify::watchdog_enabled(),
        last_ping: Instant::now(),
        ready: Some(ReadyInfo {
            bridges: bridges.bridges.len(),
            db: db.display().to_string(),
            accel: ice.accel.service.clone(),
        }),
    };
    let tick = hooks.watchdog.map_or(Duration::from_millis(500), |w| {
        (w / 4).min(Duration::from_millis(500))
    });
    let stale = Duration::from_secs_f64(config.service.stale_after_s);
    let exit = live::run(&node, &ice, stale, tick, &mut processor, &mut hooks)
        .context("live processing")?;
    let _ = sd_notify::notify(&[sd_notify::NotifyState::Stopping]);
    processor.finish();
    for out in processor.take_outputs() {
        hooks.output(&out, &LiveStats::default());
    }
    let stats = writer.stats();
    tracing::info!(
        ?exit,
        stored = stats.written.load(std::sync::atomic::Ordering::Relaxed),
        already_stored = stats.duplicates.load(std::sync::atomic::Ordering::Relaxed),
        dropped = stats.dropped.load(std::sync::atomic::Ordering::Relaxed),
        "driveby process stopping"
    );
    drop(hooks);
    writer.close();
    if exit == LiveExit::Stopped {
        tracing::info!("stopped on request");
    }
    Ok(())
}
