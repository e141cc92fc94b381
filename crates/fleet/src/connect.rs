//! One NATS connection from a [`NatsConfig`]: credentials, TLS, reconnects that go on for as
//! long as the process lives (a trailer's link drops for hours), and the server's complaints
//! (a refused publish, say) kept where the caller can see them.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use async_nats::{ConnectOptions, Event};

use crate::config::{Credentials, NatsConfig};
use crate::error::{FleetError, Result};

/// What the connection has heard from the servers.
#[derive(Debug, Default)]
pub struct ConnectionEvents {
    inner: Mutex<EventLog>,
}

#[derive(Debug, Default, Clone)]
pub struct EventLog {
    pub connects: u64,
    pub disconnects: u64,
    /// `-ERR` lines from a server (e.g. `Permissions Violation for Publish to ...`).
    pub server_errors: Vec<String>,
}

impl ConnectionEvents {
    /// A copy of what was heard so far.
    pub fn snapshot(&self) -> EventLog {
        self.inner.lock().map(|g| g.clone()).unwrap_or_default()
    }

    fn record(&self, e: &Event) {
        let Ok(mut g) = self.inner.lock() else { return };
        match e {
            Event::Connected => g.connects += 1,
            Event::Disconnected => g.disconnects += 1,
            Event::ServerError(err) if g.server_errors.len() < 1000 => {
                g.server_errors.push(err.to_string());
            }
            _ => {}
        }
    }
}

/// Delay before reconnect attempt `n`: 100 ms doubling to 5 s (a link that comes back is used
/// within seconds).
fn reconnect_delay(attempts: usize) -> Duration {
    let ms = 100u64.saturating_mul(1u64 << attempts.min(6));
    Duration::from_millis(ms.min(5_000))
}

/// Connects (or, when no server answers yet, keeps trying in the background: the returned
/// client queues what it is given until a server is reached).
pub async fn connect(
    cfg: &NatsConfig,
    name: &str,
) -> Result<(async_nats::Client, Arc<ConnectionEvents>)> {
    let events = Arc::new(ConnectionEvents::default());
    let ev = Arc::clone(&events);
    let mut opts = ConnectOptions::new()
        .name(name)
        .retry_on_initial_connect()
        .max_reconnects(None)
        .connection_timeout(Duration::from_secs(5))
        .reconnect_delay_callback(reconnect_delay)
        .event_callback(move |e| {
            let ev = Arc::clone(&ev);
            async move {
                match &e {
                    Event::ServerError(err) => tracing::warn!(error = %err, "nats server error"),
                    Event::Disconnected => tracing::warn!("nats disconnected"),
                    Event::Connected => tracing::info!("nats connected"),
                    other => tracing::debug!(event = %other, "nats event"),
                }
                ev.record(&e);
            }
        });
    opts = match &cfg.credentials {
        Credentials::None => opts,
        Credentials::UserPassword { user, password } => {
            opts.user_and_password(user.clone(), password.clone())
        }
        Credentials::NkeySeed(seed) => opts.nkey(seed.clone()),
    };
    if let Some(prefix) = &cfg.inbox_prefix {
        opts = opts.custom_inbox_prefix(prefix);
    }
    if cfg.tls {
        opts = opts.require_tls(true);
        if let Some(ca) = &cfg.ca_file {
            opts = opts.add_root_certificates(ca.clone());
        }
    }
    let addrs: Vec<async_nats::ServerAddr> = cfg
        .servers
        .iter()
        .map(|s| {
            s.parse()
                .map_err(|e| FleetError::nats(format!("server address {s}"), e))
        })
        .collect::<Result<_>>()?;
    let client = opts
        .connect(addrs)
        .await
        .map_err(|e| FleetError::nats(format!("connecting to {}", cfg.servers.join(",")), e))?;
    Ok((client, events))
}
