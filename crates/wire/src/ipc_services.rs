//! How every driveby port opens its iceoryx2 node and services, defined once: the publisher (the
//! acquisition daemon) and the subscribers (the processor, tests) must ask for identical
//! settings and live in the same iceoryx2 root and prefix, or they never meet.
//!
//! Overflow is not "safe" (overwriting the oldest sample): a full subscriber makes the publisher
//! drop the new sample, which the daemon counts as an IPC overrun instead of losing it silently.

use std::fmt::Debug;

use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::prelude::{
    FileName, NodeBuilder, NodeName, Path, SemanticString, ServiceName, SignalHandlingMode,
    ZeroCopySend,
};
use iceoryx2::service::ipc;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::config::{Iceoryx2Config, ServiceConfig};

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

/// iceoryx2's settings for the root folder and file prefix that `ice` names (its defaults
/// where `ice` names none).
pub fn node_config(ice: &Iceoryx2Config) -> Result<Config, IpcError> {
    let mut config = Config::default();
    if let Some(root) = &ice.root_path {
        let text = root.to_string_lossy();
        // iceoryx2 joins entries to the root as text: keep exactly one trailing separator.
        let text = format!("{}/", text.trim_end_matches('/'));
        let path = Path::new(text.as_bytes()).map_err(|e| IpcError::new("root path", &text, e))?;
        config.global.set_root_path(&path);
    }
    if let Some(prefix) = &ice.prefix {
        config.global.prefix =
            FileName::new(prefix.as_bytes()).map_err(|e| IpcError::new("prefix", prefix, e))?;
    }
    Ok(config)
}

/// Creates the node `name` in the iceoryx2 root and prefix of `ice`. `signals` says whether
/// iceoryx2 may install its own signal handlers (a daemon with its own handling disables them).
pub fn create_node(
    name: &str,
    ice: &Iceoryx2Config,
    signals: SignalHandlingMode,
) -> Result<Node<ipc::Service>, IpcError> {
    let node_name = NodeName::new(name).map_err(|e| IpcError::new("node", name, e))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&node_config(ice)?)
        .signal_handling_mode(signals)
        .create::<ipc::Service>()
        .map_err(|e| IpcError::new("node", name, e))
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
