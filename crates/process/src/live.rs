//! Live input over iceoryx2: subscribers on the acquisition daemon's services, woken by their
//! paired event services through one WaitSet (no polling), feeding a [`Processor`]; and the
//! `/crossing/report` publisher. iceoryx2 `ipc::Service` ports are not `Send`, so everything
//! here runs on the thread that calls [`run`].
//!
//! When no input arrives for `stale_after_s` (the daemon stopped or restarted), the ports are
//! dropped and re-opened with `open_or_create`, so the processor re-attaches to a restarted
//! daemon; crossings in flight end as data gaps and the gap is reported. While no sample has
//! come since the ports opened (no daemon yet, or one on other services), a warning naming the
//! services waited on is logged after `stale_after_s` and then every [`NO_INPUT_REPEAT`].

use std::time::{Duration, Instant};

use driveby_wire::config::{Iceoryx2Config, ServiceConfig};
use driveby_wire::ipc::{AccelBatch, CrossingReportJson, GnssFix, SpeedSample};
use driveby_wire::ipc_services::IpcError;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use crate::error::{ProcessError, Result};
use crate::processor::{Output, Processor};
use crate::reorder::Reorder;
use crate::report::CrossingReport;

type Svc = ipc::Service;

/// How often the "no samples yet" warning repeats after its first time.
pub const NO_INPUT_REPEAT: Duration = Duration::from_secs(60);

/// Counters of the live loop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LiveStats {
    pub accel_batches: u64,
    pub gnss_fixes: u64,
    pub speed_samples: u64,
    /// Accel batches whose first sample did not follow the node's previous batch.
    pub sequence_gaps: u64,
    /// Samples lost in those gaps.
    pub missing_samples: u64,
    /// Times the input went silent for longer than `stale_after_s` (and ports were re-opened).
    pub input_gaps: u64,
    /// Reports published.
    pub reports_published: u64,
}

/// Why [`run`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LiveExit {
    /// SIGTERM.
    Terminate,
    /// SIGINT.
    Interrupt,
    /// The hook asked to stop.
    Stopped,
}

/// What the binary plugs into the loop.
pub trait LiveHooks {
    /// Called with each output (axle event, report); publish/log/store here.
    fn output(&mut self, output: &Output, stats: &LiveStats);
    /// Called at least every `tick`; return `false` to stop. Ping the watchdog here.
    fn tick(&mut self, stats: &LiveStats) -> bool;
    /// The input was silent for `silent_s` and the ports are re-opened.
    fn input_gap(&mut self, silent_s: f64, stats: &LiveStats);
    /// The subscriptions are open (first time, and after each re-attach): samples published
    /// from now on are received. Tell systemd READY here.
    fn attached(&mut self, _stats: &LiveStats) {}
}

struct Stream<T: std::fmt::Debug + ZeroCopySend + 'static> {
    sub: Subscriber<Svc, T, ()>,
    listener: Listener<Svc>,
}

fn open_stream<T: std::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<Svc>,
    cfg: &ServiceConfig,
) -> Result<Stream<T>> {
    let service = driveby_wire::ipc_services::open_pubsub::<T>(node, cfg)?;
    let sub = service
        .subscriber_builder()
        .buffer_size(cfg.subscriber_max_buffer_size)
        .create()
        .map_err(|e| IpcError::new("subscriber", &cfg.service, e))?;
    let event = driveby_wire::ipc_services::open_event(node, cfg)?;
    let listener = event
        .listener_builder()
        .create()
        .map_err(|e| IpcError::new("listener", &cfg.event, e))?;
    Ok(Stream { sub, listener })
}

/// The `/crossing/report` publisher and its notifier, opened like every other port through
/// `driveby_wire::ipc_services` with iceoryx2.toml's `[report]` settings. A subscriber that does
/// not keep up loses the new report (its buffer is full) and never stalls the processor.
pub struct ReportPublisher {
    publisher: Publisher<Svc, CrossingReportJson, ()>,
    notifier: Notifier<Svc>,
    name: String,
    /// Reports that could not be published.
    failed: std::cell::Cell<u64>,
}

impl ReportPublisher {
    /// Opens (or creates) the report service `cfg` on `node`.
    pub fn open(node: &Node<Svc>, cfg: &ServiceConfig) -> Result<Self> {
        let service = driveby_wire::ipc_services::open_pubsub::<CrossingReportJson>(node, cfg)?;
        let publisher = service
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|e| IpcError::new("publisher", &cfg.service, e))?;
        let event = driveby_wire::ipc_services::open_event(node, cfg)?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| IpcError::new("notifier", &cfg.event, e))?;
        Ok(Self {
            publisher,
            notifier,
            name: cfg.service.clone(),
            failed: std::cell::Cell::new(0),
        })
    }

    /// Publishes a report (without its PSD if the whole does not fit). A report that cannot be
    /// written whole is an error and nothing is published: never an empty or cut payload.
    pub fn publish(&self, report: &CrossingReport) -> Result<()> {
        let sent = self.send(report);
        if sent.is_err() {
            self.failed.set(self.failed.get() + 1);
        }
        sent
    }

    /// Reports [`publish`](Self::publish) refused so far.
    pub fn failed(&self) -> u64 {
        self.failed.get()
    }

    fn send(&self, report: &CrossingReport) -> Result<()> {
        let payload = CrossingReportJson::from_report(report)?;
        self.publisher
            .send_copy(payload)
            .map_err(|e| IpcError::new("publish on", &self.name, e))?;
        self.notifier
            .notify()
            .map_err(|e| IpcError::new("notify on", &self.name, e))?;
        Ok(())
    }
}

/// Creates the processor's iceoryx2 node in `ice`'s root and prefix.
pub fn create_node(name: &str, ice: &Iceoryx2Config) -> Result<Node<Svc>> {
    driveby_wire::ipc_services::create_node(
        name,
        ice,
        SignalHandlingMode::HandleTerminationRequests,
    )
    .map_err(ProcessError::from)
}

/// One received sample of any input service.
enum Item {
    Accel(Box<AccelBatch>),
    Gnss(GnssFix),
    Speed(SpeedSample),
}

fn feed(processor: &mut Processor, item: &Item) {
    match item {
        Item::Accel(b) => {
            // A node trailer.toml does not list has no axle: not usable for the analysis.
            if let Some(axle) = b.axle() {
                processor.push_accel(axle, b.t_ns, b.rate_hz, b.samples());
            }
        }
        Item::Gnss(f) => processor.push_fix(f),
        Item::Speed(v) => processor.push_speed(v.t_ns, v.speed_mps),
    }
}

/// Feeds `items` (in time order) and hands the processor's outputs to the hooks.
fn feed_all(
    processor: &mut Processor,
    items: Vec<Item>,
    stats: &mut LiveStats,
    hooks: &mut dyn LiveHooks,
) {
    for item in &items {
        feed(processor, item);
    }
    for out in processor.take_outputs() {
        if matches!(out, Output::Report(_)) {
            stats.reports_published += 1;
        }
        hooks.output(&out, stats);
    }
}

/// Runs the live loop until a signal or the hooks stop it. `tick` bounds every wait.
pub fn run(
    node: &Node<Svc>,
    services: &Iceoryx2Config,
    stale_after: Duration,
    tick: Duration,
    processor: &mut Processor,
    hooks: &mut dyn LiveHooks,
) -> Result<LiveExit> {
    let mut stats = LiveStats::default();
    let mut next_seq: [Option<u64>; 256] = [None; 256];
    loop {
        let accel = open_stream::<AccelBatch>(node, &services.accel)?;
        let gnss = open_stream::<GnssFix>(node, &services.gnss)?;
        let speed = open_stream::<SpeedSample>(node, &services.speed)?;
        let waitset = WaitSetBuilder::new()
            .create::<Svc>()
            .map_err(|e| IpcError::new("WaitSet", "of the input services", e))?;
        let _guards = [&accel.listener, &gnss.listener, &speed.listener]
            .into_iter()
            .map(|l| waitset.attach_notification(l))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| IpcError::new("WaitSet", "attaching an input listener", e))?;
        hooks.attached(&stats);
        let mut last_input = Instant::now();
        let mut had_input = false;
        let attached_at = Instant::now();
        let mut next_warning = attached_at + stale_after;
        let mut held: Reorder<Item, 3> = Reorder::default();
        loop {
            let run = waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, tick)
                .map_err(|e| IpcError::new("WaitSet", "waiting on the input services", e))?;
            match run {
                WaitSetRunResult::TerminationRequest => {
                    feed_all(processor, held.flush(), &mut stats, hooks);
                    return Ok(LiveExit::Terminate);
                }
                WaitSetRunResult::Interrupt => {
                    feed_all(processor, held.flush(), &mut stats, hooks);
                    return Ok(LiveExit::Interrupt);
                }
                _ => {}
            }
            // Clear the notifications (level-triggered), then drain the data.
            for l in [&accel.listener, &gnss.listener, &speed.listener] {
                let _ = l.try_wait(|_| {});
            }
            let before = stats.accel_batches + stats.gnss_fixes + stats.speed_samples;
            // Feed in time order across the three queues, as a recording would be read, also
            // when a sample missed the drain before this one (see crate::reorder).
            while let Ok(Some(s)) = accel.sub.receive() {
                let b = *s.payload();
                stats.accel_batches += 1;
                let node_slot = &mut next_seq[usize::from(b.node)];
                if let Some(expected) = *node_slot
                    && b.first_seq > expected
                {
                    stats.sequence_gaps += 1;
                    stats.missing_samples += b.first_seq - expected;
                }
                *node_slot = Some(b.first_seq + u64::from(b.count));
                held.push(0, b.t_ns, Item::Accel(Box::new(b)));
            }
            while let Ok(Some(s)) = gnss.sub.receive() {
                stats.gnss_fixes += 1;
                let f = *s.payload();
                held.push(1, f.t_ns, Item::Gnss(f));
            }
            while let Ok(Some(s)) = speed.sub.receive() {
                stats.speed_samples += 1;
                let v = *s.payload();
                held.push(2, v.t_ns, Item::Speed(v));
            }
            feed_all(processor, held.ready(), &mut stats, hooks);
            if !hooks.tick(&stats) {
                feed_all(processor, held.flush(), &mut stats, hooks);
                return Ok(LiveExit::Stopped);
            }
            if stats.accel_batches + stats.gnss_fixes + stats.speed_samples > before {
                last_input = Instant::now();
                had_input = true;
            } else if !had_input && Instant::now() >= next_warning {
                tracing::warn!(
                    waited_s = attached_at.elapsed().as_secs_f64(),
                    accel = %services.accel.service,
                    gnss = %services.gnss.service,
                    speed = %services.speed.service,
                    "no samples from the acquisition daemon yet: waiting on its iceoryx2 services \
                     (is `driveby acquire` running, with the same iceoryx2.toml?)"
                );
                next_warning = Instant::now() + NO_INPUT_REPEAT;
            } else if had_input && last_input.elapsed() > stale_after {
                stats.input_gaps += 1;
                feed_all(processor, held.flush(), &mut stats, hooks);
                processor.interrupt();
                for out in processor.take_outputs() {
                    hooks.output(&out, &stats);
                }
                hooks.input_gap(last_input.elapsed().as_secs_f64(), &stats);
                next_seq = [None; 256];
                break;
            }
        }
    }
}
