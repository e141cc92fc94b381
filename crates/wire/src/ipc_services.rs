//! How every driveby port opens its iceoryx2 services, defined once: the publisher (the
//! acquisition daemon) and the subscribers (the processor, tests) must ask for identical
//! settings, or iceoryx2 refuses to open a service the other side created.
//!
//! Overflow is not "safe" (overwriting the oldest sample): a full subscriber makes the publisher
//! drop the new sample, which the daemon counts as an IPC overrun instead of losing it silently.

use std::fmt::Debug;

use iceoryx2::node::Node;
use iceoryx2::prelude::{ServiceName, ZeroCopySend};
use iceoryx2::service::ipc;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::config::ServiceConfig;

/// An iceoryx2 node, service or port that could not be set up.
#[derive(Debug, thiserror::Error)]
#[error("iceoryx2 {what} `{name}`: {reason}")]
pub struct IpcError {
    /// "node", "service", "event service", "publisher" ...
    pub what: &'static str,
    /// Its name.
    pub name: String,
    /// iceoryx2's description.
    pub reason: String,
}

impl IpcError {
    /// The error `e` iceoryx2 gave setting up the `what` called `name`.
    pub fn new(what: &'static str, name: &str, e: impl Debug) -> Self {
        Self {
            what,
            name: name.to_owned(),
            reason: format!("{e:?}"),
        }
    }
}

/// Opens (or creates) the publish-subscribe service of `cfg` for payload `T`.
pub fn open_pubsub<T: Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    cfg: &ServiceConfig,
) -> Result<publish_subscribe::PortFactory<ipc::Service, T, ()>, IpcError> {
    let name =
        ServiceName::new(&cfg.service).map_err(|e| IpcError::new("service", &cfg.service, e))?;
    node.service_builder(&name)
        .publish_subscribe::<T>()
        .enable_safe_overflow(false)
        .subscriber_max_buffer_size(cfg.subscriber_max_buffer_size)
        .history_size(cfg.history_size)
        .max_subscribers(cfg.max_subscribers)
        .max_publishers(cfg.max_publishers)
        .open_or_create()
        .map_err(|e| IpcError::new("service", &cfg.service, e))
}

/// Opens (or creates) the event service paired with `cfg`.
pub fn open_event(
    node: &Node<ipc::Service>,
    cfg: &ServiceConfig,
) -> Result<event::PortFactory<ipc::Service>, IpcError> {
    let name =
        ServiceName::new(&cfg.event).map_err(|e| IpcError::new("event service", &cfg.event, e))?;
    node.service_builder(&name)
        .event()
        .max_listeners(cfg.max_subscribers)
        .max_notifiers(cfg.max_publishers)
        .open_or_create()
        .map_err(|e| IpcError::new("event service", &cfg.event, e))
}
