//! Service-manager integration: `READY=1` once sources and sinks are open, watchdog pings at
//! half the interval systemd asks for, `STOPPING=1` on the way out. Outside systemd (no
//! `NOTIFY_SOCKET`) every call is a no-op.

use std::time::{Duration, Instant};

use sd_notify::NotifyState;

use crate::daemon::Supervisor;

/// sd_notify supervisor.
pub struct SdNotify {
    watchdog: Option<Duration>,
    last_ping: Instant,
}

impl SdNotify {
    /// Reads the watchdog interval from the environment systemd set.
    pub fn from_env() -> Self {
        Self {
            watchdog: sd_notify::watchdog_enabled().map(|d| d / 2),
            last_ping: Instant::now(),
        }
    }

    fn notify(state: &[NotifyState]) {
        if let Err(e) = sd_notify::notify(state) {
            tracing::warn!(error = %e, "sd_notify failed");
        }
    }
}

impl Supervisor for SdNotify {
    fn ready(&mut self) {
        Self::notify(&[NotifyState::Ready]);
    }

    fn alive(&mut self) {
        if let Some(every) = self.watchdog
            && self.last_ping.elapsed() >= every
        {
            self.last_ping = Instant::now();
            Self::notify(&[NotifyState::Watchdog]);
        }
    }

    fn stopping(&mut self) {
        Self::notify(&[NotifyState::Stopping]);
    }
}
