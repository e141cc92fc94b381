//! `driveby replay FILE.mcap... --to ipc`: plays recorded crossings into a live processor. It is
//! the acquisition daemon's MCAP source path (`McapSource` → `AcquireCore` → daemon loop →
//! iceoryx2 publisher) with several files in a row and nothing recorded. Files that are already
//! in time order (a daemon's rotated recordings) play with their recorded times; a file that
//! starts before the previous one ended (separate recordings) is shifted by whole seconds to
//! start at least `--gap-s` after it, so the processor sees one forward-running stream.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use driveby_acquire::core::{AcquireCore, CoreConfig};
use driveby_acquire::daemon::{NoSupervisor, RunOptions, Sinks, run as run_loop};
use driveby_acquire::error::SourceError;
use driveby_acquire::ipc::IpcPublisher;
use driveby_acquire::source::mcap_replay::McapSource;
use driveby_acquire::source::{FrameSource, SourceEvent};

use crate::cmd::acquire::{load, open_ipc};
use crate::exit_code::Code;
use crate::logging::LogArgs;

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// MCAP recordings (their raw /can/frames topic is decoded again), played in this order.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Where the decoded streams go.
    #[arg(long, value_enum)]
    pub to: ReplayTarget,
    /// acquire.toml (DBC, trailer, iceoryx2 service names); built-in defaults when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Play at the recorded rate instead of as fast as possible.
    #[arg(long)]
    pub realtime: bool,
    /// Quiet time inserted before a file that would otherwise start before the previous one
    /// ended, s (more than the processor's detector.max_gap_s keeps crossings apart).
    #[arg(long, default_value_t = 5.0)]
    pub gap_s: f64,
    #[command(flatten)]
    pub log: LogArgs,
}

/// Replay targets; more (a CAN interface, a candump log) can join later.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReplayTarget {
    /// The iceoryx2 services a live `driveby process` subscribes to.
    Ipc,
}

const SECOND_NS: u64 = 1_000_000_000;

/// A recording whose times are moved forward by a fixed offset, decided from its first timed
/// event: zero when it starts after `after_ns`, else enough to start `gap_ns` after it.
struct Shifted {
    inner: McapSource,
    /// Events read ahead to find the first time, already shifted.
    ahead: std::collections::VecDeque<SourceEvent>,
    offset_ns: u64,
    last_ns: Option<u64>,
}

fn event_t_ns(e: &mut SourceEvent) -> Option<&mut u64> {
    match e {
        SourceEvent::Frame(rx) => Some(&mut rx.t_ns),
        SourceEvent::Truth(t) => Some(&mut t.t_ns),
        _ => None,
    }
}

impl Shifted {
    fn open(path: &std::path::Path, after_ns: Option<u64>, gap_ns: u64) -> Result<Self> {
        let mut inner = McapSource::open(path)?;
        let mut ahead = std::collections::VecDeque::new();
        let mut first = None;
        while first.is_none() {
            let Some(mut e) = inner.next_event()? else {
                break;
            };
            first = event_t_ns(&mut e).map(|t| *t);
            ahead.push_back(e);
        }
        let offset_ns = match (first, after_ns) {
            // Whole seconds, so every sample and fix keeps its place on the grids that
            // analysis windows and resampling use (1 kHz, 10 Hz).
            (Some(t), Some(end)) if t <= end => {
                ((end + gap_ns) - t).div_ceil(SECOND_NS) * SECOND_NS
            }
            _ => 0,
        };
        let mut s = Self {
            inner,
            ahead: std::collections::VecDeque::new(),
            offset_ns,
            last_ns: None,
        };
        for mut e in ahead {
            s.shift(&mut e);
            s.ahead.push_back(e);
        }
        Ok(s)
    }

    fn shift(&mut self, e: &mut SourceEvent) {
        if let Some(t) = event_t_ns(e) {
            *t = t.saturating_add(self.offset_ns);
            self.last_ns = Some(self.last_ns.map_or(*t, |l| l.max(*t)));
        }
    }
}

impl FrameSource for Shifted {
    fn next_event(&mut self) -> Result<Option<SourceEvent>, SourceError> {
        if let Some(e) = self.ahead.pop_front() {
            return Ok(Some(e));
        }
        let mut event = self.inner.next_event()?;
        if let Some(e) = event.as_mut() {
            self.shift(e);
        }
        Ok(event)
    }

    fn iface(&self) -> &str {
        self.inner.iface()
    }
}

pub fn run(args: &ReplayArgs) -> Result<()> {
    args.log.init();
    if !(args.gap_s.is_finite() && args.gap_s >= 0.0) {
        fail!(
            Code::Usage,
            "--gap-s must be a non-negative number of seconds"
        );
    }
    let loaded = load(args.config.as_deref(), None)?;
    let ReplayTarget::Ipc = args.to;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, stop.clone())
            .with_context(|| format!("cannot install the handler for signal {signal}"))?;
    }
    // A recording replayed waits for a slow processor rather than lose samples.
    let ipc = open_ipc(&loaded.iceoryx2, false, &stop).context("opening the iceoryx2 services")?;
    let cfg = &loaded.config;
    let core_cfg = CoreConfig {
        silent_after_ns: (cfg.health.node_silent_after_s * 1e9) as u64,
        ..CoreConfig::default()
    };
    let opts = RunOptions {
        realtime: args.realtime,
        health_interval_ns: (cfg.health.interval_s * 1e9) as u64,
        stop: stop.clone(),
    };
    let mut sinks = Sinks {
        recorder: None,
        ipc: Some(ipc),
    };
    let new_core = || AcquireCore::new(loaded.codec.clone(), &loaded.trailer, core_cfg);
    let mut core = new_core();
    let mut after_ns = None;
    for path in &args.files {
        let gap_ns = (args.gap_s * 1e9) as u64;
        // The source's error names the file.
        let mut source = Shifted::open(path, after_ns, gap_ns)?;
        if source.offset_ns > 0 {
            // A separate recording: its node clocks start afresh too.
            core = new_core();
        }
        let summary = run_loop(&mut source, &mut core, &mut sinks, &opts, &mut NoSupervisor)
            .with_context(|| format!("replaying {}", path.display()))?;
        after_ns = source.last_ns.or(after_ns);
        tracing::info!(
            file = %path.display(),
            offset_ns = source.offset_ns,
            frames = summary.counters.frames,
            accel_batches = summary.accel_batches,
            gnss_fixes = summary.gnss_fixes,
            speed_samples = summary.speed_samples,
            "replayed"
        );
        if summary.stopped {
            break;
        }
    }
    let overruns = sinks.ipc.as_ref().map_or(0, IpcPublisher::overruns);
    tracing::info!(
        files = args.files.len(),
        ipc_overruns = overruns,
        "replay finished"
    );
    Ok(())
}
