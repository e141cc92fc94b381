//! iceoryx2 sinks: one publish-subscribe service per stream (accel batches, GNSS fixes, speed
//! samples, node health), each paired with an event service that is notified after every
//! publish, so subscribers sleep on a WaitSet instead of polling.
//!
//! Services are created with safe overflow off, so older samples are never overwritten; what
//! the publisher does for a subscriber whose buffer is full is [`WhenFull`]'s choice. From a
//! live bus it discards the sample for that subscriber (counted as an IPC overrun) rather than
//! block the daemon. From a replay or the simulator, which have no deadline, it waits for the
//! subscriber to make room, so nothing is lost however slow the machine; a subscriber that takes
//! nothing for [`WhenFull::Wait`]'s time is given up on, and from then on the publisher discards
//! for it (counted) instead of waiting each time, while it still waits for the others.
//! Subscribers should size their buffer with [`ServiceConfig::subscriber_max_buffer_size`].
//! iceoryx2 ports are not `Send`: create the publisher in the thread that uses it.

use std::collections::HashSet;
use std::fmt::Debug;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use driveby_wire::config::{Iceoryx2Config, ServiceConfig};
use driveby_wire::ipc::{AccelBatch, GnssFix, NodeHealth, SpeedSample};
use iceoryx2::port::BackpressureAction;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::error::IpcError;

/// The service openers every driveby port shares.
pub use driveby_wire::ipc_services::{open_event, open_pubsub};

/// Creates an iceoryx2 node in `ice`'s root and prefix that leaves signal handling to the
/// daemon.
pub fn create_node(name: &str, ice: &Iceoryx2Config) -> Result<Node<ipc::Service>, IpcError> {
    driveby_wire::ipc_services::create_node(name, ice, SignalHandlingMode::Disabled)
}

/// What a publisher does for a subscriber whose buffer is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WhenFull {
    /// Discard the sample for that subscriber at once (counted): a live bus never waits.
    Discard,
    /// Wait up to this long for the subscriber to make room; a subscriber that takes nothing
    /// for so long is given up on, and its samples are discarded (counted) from then on.
    Wait(Duration),
}

impl WhenFull {
    /// How long a replay or the simulator waits for a subscriber that takes nothing before it
    /// gives up on it: far longer than a processor takes for any crossing.
    pub const REPLAY_WAIT: Duration = Duration::from_secs(10);

    /// The choice for a source: discard for a live one, wait for a replay or the simulator.
    pub fn for_source(live: bool) -> Self {
        if live {
            Self::Discard
        } else {
            Self::Wait(Self::REPLAY_WAIT)
        }
    }
}

/// Counters and state shared by a daemon's publishers.
#[derive(Default)]
struct Shared {
    overruns: AtomicU64,
    /// The subscribers (receiver port ids) a waiting publisher gave up on: every publisher
    /// discards for them at once. A subscriber attached later is waited for again.
    gave_up: Mutex<HashSet<u128>>,
    /// The daemon's stop request, which ends any wait at once.
    stop: OnceLock<Arc<AtomicBool>>,
}

impl Shared {
    fn stopping(&self) -> bool {
        self.stop.get().is_some_and(|s| s.load(Ordering::Relaxed))
    }

    fn given_up(&self, receiver: u128) -> bool {
        self.gave_up.lock().map_or(true, |g| g.contains(&receiver))
    }

    fn give_up(&self, receiver: u128) {
        if let Ok(mut g) = self.gave_up.lock() {
            g.insert(receiver);
        }
    }
}

struct Stream<T: Debug + ZeroCopySend + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    name: String,
    _service: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    _event: event::PortFactory<ipc::Service>,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Stream<T> {
    fn open(
        node: &Node<ipc::Service>,
        cfg: &ServiceConfig,
        shared: &Arc<Shared>,
        when_full: WhenFull,
    ) -> Result<Self, IpcError> {
        let service = open_pubsub::<T>(node, cfg)?;
        let shared = Arc::clone(shared);
        let name = cfg.service.clone();
        let publisher = service
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .set_backpressure_handler(move |info: &iceoryx2::port::BackpressureInfo| {
                // iceoryx2 calls this again after each wait of its own (spinning, then
                // yielding, then sleeping) for as long as it answers Retry.
                if let WhenFull::Wait(limit) = when_full
                    && !shared.stopping()
                    && !shared.given_up(info.receiver_port_id)
                {
                    if info.elapsed_time < limit {
                        return BackpressureAction::Retry;
                    }
                    shared.give_up(info.receiver_port_id);
                    tracing::warn!(service = %name, waited_s = info.elapsed_time.as_secs_f64(),
                        "a subscriber took nothing for this long: its samples are discarded (counted as IPC overruns) from now on");
                }
                shared.overruns.fetch_add(1, Ordering::Relaxed);
                BackpressureAction::DiscardData
            })
            .create()
            .map_err(|e| IpcError::new("publisher", &cfg.service, e))?;
        let event = open_event(node, cfg)?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| IpcError::new("notifier", &cfg.event, e))?;
        Ok(Self {
            publisher,
            notifier,
            name: cfg.service.clone(),
            _service: service,
            _event: event,
        })
    }

    fn send(&self, value: T) -> Result<(), IpcError> {
        self.publisher
            .send_copy(value)
            .map_err(|e| IpcError::new("publish on", &self.name, e))?;
        self.notifier
            .notify()
            .map_err(|e| IpcError::new("notify on", &self.name, e))?;
        Ok(())
    }
}

/// The daemon's publishers.
pub struct IpcPublisher {
    _node: Node<ipc::Service>,
    accel: Stream<AccelBatch>,
    gnss: Stream<GnssFix>,
    speed: Stream<SpeedSample>,
    health: Stream<NodeHealth>,
    shared: Arc<Shared>,
}

impl IpcPublisher {
    /// Opens every service of `cfg`, its publishers doing `when_full` for a full subscriber.
    pub fn open(cfg: &Iceoryx2Config, when_full: WhenFull) -> Result<Self, IpcError> {
        let node = create_node(&cfg.node_name, cfg)?;
        let shared = Arc::new(Shared::default());
        Ok(Self {
            accel: Stream::open(&node, &cfg.accel, &shared, when_full)?,
            gnss: Stream::open(&node, &cfg.gnss, &shared, when_full)?,
            speed: Stream::open(&node, &cfg.speed, &shared, when_full)?,
            health: Stream::open(&node, &cfg.health, &shared, when_full)?,
            _node: node,
            shared,
        })
    }

    /// Ends any wait for a full subscriber as soon as `stop` turns true (the daemon's SIGTERM):
    /// a stopping daemon discards (counted) rather than wait on a stuck processor.
    pub fn stop_waiting_on(self, stop: Arc<AtomicBool>) -> Self {
        let _ = self.shared.stop.set(stop);
        self
    }

    /// Publishes an accel batch.
    pub fn accel(&self, b: &AccelBatch) -> Result<(), IpcError> {
        self.accel.send(*b)
    }

    /// Publishes a GNSS fix.
    pub fn gnss(&self, f: &GnssFix) -> Result<(), IpcError> {
        self.gnss.send(*f)
    }

    /// Publishes a speed sample.
    pub fn speed(&self, s: &SpeedSample) -> Result<(), IpcError> {
        self.speed.send(*s)
    }

    /// Publishes a node health record.
    pub fn health(&self, h: &NodeHealth) -> Result<(), IpcError> {
        self.health.send(*h)
    }

    /// Samples dropped so far because a subscriber's buffer was full.
    pub fn overruns(&self) -> u64 {
        self.shared.overruns.load(Ordering::Relaxed)
    }
}
