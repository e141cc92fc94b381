//! The uplink as `driveby status` sees it: uplink.toml names the results store and the uplink's
//! own state file; the backlog is the stored reports the hub has not acknowledged, read from
//! both without writing either (`driveby_fleet::uplink::state::backlog`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::snapshot::UplinkState;

/// Where the uplink of this trailer keeps its state, from its uplink.toml.
pub struct UplinkRef {
    config: PathBuf,
    store: PathBuf,
    state: PathBuf,
    backlog_warn: u64,
}

impl UplinkRef {
    /// Reads uplink.toml (a malformed one is a configuration error, as for `driveby uplink`).
    pub fn open(config: &Path) -> Result<Self> {
        let cfg = driveby_fleet::config::UplinkConfig::load(config)
            .map_err(crate::cmd::uplink::fleet_error)
            .with_context(|| format!("reading the uplink's settings {}", config.display()))?;
        Ok(Self {
            config: config.to_path_buf(),
            store: cfg.store,
            state: cfg.state,
            backlog_warn: cfg.backlog_warn,
        })
    }

    /// The backlog now; an unreadable file is reported in the state, not as a failure.
    pub fn state(&self) -> UplinkState {
        let read = driveby_fleet::uplink::state::backlog(&self.store, &self.state);
        let (backlog, sent, state_exists, error) = match read {
            Ok(b) => (Some(b.unsent), Some(b.sent), b.state_exists, None),
            Err(e) => (None, None, self.state.exists(), Some(e.to_string())),
        };
        UplinkState {
            config: self.config.display().to_string(),
            state_file: self.state.display().to_string(),
            state_exists,
            backlog,
            sent,
            backlog_warn: self.backlog_warn,
            error,
        }
    }
}
