//! The simulator's non-CSV outputs for `driveby simulate`: an MCAP recording made by the same
//! pipeline as `driveby acquire` (frames encoded by the DBC, decoded, time-stamped, recorded),
//! and transmission of the frames on a CAN interface.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use driveby_acquire::core::{AcquireCore, CoreConfig};
use driveby_acquire::daemon::{NoSupervisor, RunOptions, Sinks, run};
use driveby_acquire::recorder::{Recorder, RecorderOptions};
use driveby_acquire::source::sim::{SimCrossing, SimSource};
use driveby_acquire::source::socket::CanTransmitter;
use driveby_acquire::source::{FrameSource, RxKind, SourceEvent};
use driveby_vbi::Scenario;
use driveby_wire::config::AcquireConfig;

use crate::cmd::acquire::{load, sim_settings};

fn source(scenario: &Scenario, road_csv: Option<String>) -> Result<SimSource> {
    let loaded = load(None, None)?;
    let crossing = SimCrossing {
        scenario: scenario.clone(),
        road_csv,
    };
    Ok(SimSource::new(vec![crossing], sim_settings(&loaded, 0.0)?)?)
}

/// Records the crossing into exactly `path`.
pub fn write_mcap(path: &Path, scenario: &Scenario, road_csv: Option<String>) -> Result<()> {
    let loaded = load(None, None)?;
    let mut src = source(scenario, road_csv)?;
    let defaults = AcquireConfig::default();
    let recorder = Recorder::single_file(path, RecorderOptions::from(&defaults.record), "sim");
    let mut sinks = Sinks {
        recorder: Some(recorder),
        ipc: None,
    };
    let mut core = AcquireCore::new(loaded.codec, &loaded.trailer, CoreConfig::default());
    let opts = RunOptions {
        realtime: false,
        health_interval_ns: (defaults.health.interval_s * 1e9) as u64,
        stop: Arc::new(AtomicBool::new(false)),
    };
    run(&mut src, &mut core, &mut sinks, &opts, &mut NoSupervisor)
        .with_context(|| format!("cannot record the crossing to {}", path.display()))?;
    Ok(())
}

/// Sends the crossing's frames on `iface`, paced at the sample rate when `realtime`.
pub fn transmit(
    iface: &str,
    scenario: &Scenario,
    road_csv: Option<String>,
    realtime: bool,
) -> Result<()> {
    let tx = CanTransmitter::open(iface)?;
    let mut src = source(scenario, road_csv)?;
    let (mut first, mut sent) = (None, 0u64);
    while let Some(ev) = src.next_event()? {
        let SourceEvent::Frame(rx) = ev else { continue };
        let RxKind::Data(frame) = rx.kind else {
            continue;
        };
        if realtime {
            let (t0, w0) = *first.get_or_insert((rx.t_ns, Instant::now()));
            let due = w0 + Duration::from_nanos(rx.t_ns - t0);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        tx.send(&frame)?;
        sent += 1;
    }
    outln!("sent {sent} frames on {iface}")?;
    Ok(())
}
