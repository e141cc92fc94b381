//! iceoryx2 sinks: one publish-subscribe service per stream (accel batches, GNSS fixes, speed
//! samples, node health), each paired with an event service that is notified after every
//! publish, so subscribers sleep on a WaitSet instead of polling.
//!
//! Services are created with safe overflow off and the publisher discards a sample for a
//! subscriber whose buffer is full (counted as an IPC overrun) rather than block the daemon or
//! silently overwrite older samples. Subscribers should size their buffer with
//! [`ServiceConfig::subscriber_max_buffer_size`]. iceoryx2 ports are not `Send`: create the
//! publisher in the thread that uses it.

use std::fmt::Debug;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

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
        overruns: &Arc<AtomicU64>,
    ) -> Result<Self, IpcError> {
        let service = open_pubsub::<T>(node, cfg)?;
        let counter = overruns.clone();
        let publisher = service
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .set_backpressure_handler(move |_info: &iceoryx2::port::BackpressureInfo| {
                counter.fetch_add(1, Ordering::Relaxed);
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
    overruns: Arc<AtomicU64>,
}

impl IpcPublisher {
    /// Opens every service of `cfg`.
    pub fn open(cfg: &Iceoryx2Config) -> Result<Self, IpcError> {
        let node = create_node(&cfg.node_name, cfg)?;
        let overruns = Arc::new(AtomicU64::new(0));
        Ok(Self {
            accel: Stream::open(&node, &cfg.accel, &overruns)?,
            gnss: Stream::open(&node, &cfg.gnss, &overruns)?,
            speed: Stream::open(&node, &cfg.speed, &overruns)?,
            health: Stream::open(&node, &cfg.health, &overruns)?,
            _node: node,
            overruns,
        })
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
        self.overruns.load(Ordering::Relaxed)
    }
}
