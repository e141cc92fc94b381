//! iceoryx2.toml: the shared-memory services between `driveby acquire` and `driveby process`,
//! and the processor's crossing reports, with the buffer sizes each needs. Each publish-subscribe
//! service has a paired event service, because an iceoryx2 WaitSet wakes on a Listener, not on a
//! Subscriber.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{Check, ConfigError, ConfigFile};

/// All services and the node name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Iceoryx2Config {
    /// iceoryx2 node name of the publishing daemon.
    pub node_name: String,
    /// Folder for iceoryx2's node and service files (absolute); iceoryx2's own default
    /// (/tmp/iceoryx2) when absent. The systemd units use /run/driveby/iceoryx2, so that both
    /// services can have a private /tmp.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root_path: Option<PathBuf>,
    /// Prefix of every file iceoryx2 creates, in /dev/shm and under `root_path`; iceoryx2's own
    /// default (`iox2_`) when absent. A different prefix is a separate iceoryx2 world on the same
    /// machine (tests use one per run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prefix: Option<String>,
    /// Axle sample batches (`AccelBatch`).
    pub accel: ServiceConfig,
    /// GNSS fixes (`GnssFix`).
    pub gnss: ServiceConfig,
    /// Vehicle speed samples (`SpeedSample`).
    pub speed: ServiceConfig,
    /// Node health (`NodeHealth`).
    pub health: ServiceConfig,
    /// Crossing reports of `driveby process` (`CrossingReportJson`); the built-in settings when
    /// absent (files written before it was here).
    #[serde(default = "report_service")]
    pub report: ServiceConfig,
}

fn report_service() -> ServiceConfig {
    ServiceConfig {
        history_size: 4,
        max_subscribers: 8,
        max_publishers: 2,
        ..ServiceConfig::new("driveby/crossing/report", 16)
    }
}

/// One publish-subscribe service and its event service.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceConfig {
    /// Publish-subscribe service name.
    pub service: String,
    /// Event service name; notified after each publish.
    pub event: String,
    /// Samples a subscriber can hold before the oldest is overwritten.
    pub subscriber_max_buffer_size: usize,
    /// Samples a late subscriber receives on connecting.
    pub history_size: usize,
    /// Most subscribers.
    pub max_subscribers: usize,
    /// Most publishers.
    pub max_publishers: usize,
}

impl ServiceConfig {
    fn new(service: &str, buffer: usize) -> Self {
        Self {
            service: service.to_owned(),
            event: format!("{service}/event"),
            subscriber_max_buffer_size: buffer,
            history_size: 0,
            max_subscribers: 4,
            max_publishers: 1,
        }
    }
}

impl Default for Iceoryx2Config {
    fn default() -> Self {
        Self {
            node_name: "driveby-acquire".to_owned(),
            root_path: None,
            prefix: None,
            accel: ServiceConfig::new("driveby/trailer/accel", 512),
            gnss: ServiceConfig::new("driveby/gnss/fix", 128),
            speed: ServiceConfig::new("driveby/vehicle/speed", 128),
            health: ServiceConfig::new("driveby/acquire/health", 16),
            report: report_service(),
        }
    }
}

pub(crate) fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 255
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"/_-.".contains(&b))
}

const NAME_RULE: &str = "1 to 255 characters from A-Z a-z 0-9 / _ - .";

fn valid_prefix(prefix: &str) -> bool {
    (1..=32).contains(&prefix.len())
        && prefix
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b))
}

fn valid_root(path: &Path) -> bool {
    path.is_absolute()
        && path.to_str().is_some_and(|s| {
            s.len() <= 200
                && s.bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b"/_-.".contains(&b))
        })
}

impl ConfigFile for Iceoryx2Config {
    fn check(&self, origin: &str) -> Result<(), ConfigError> {
        self.validate(origin)
    }
}

impl Iceoryx2Config {
    /// The services with their TOML table names.
    pub fn services(&self) -> [(&'static str, &ServiceConfig); 5] {
        [
            ("accel", &self.accel),
            ("gnss", &self.gnss),
            ("speed", &self.speed),
            ("health", &self.health),
            ("report", &self.report),
        ]
    }

    /// Checks names (valid and all distinct) and buffer sizes.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Check { origin };
        c.require(
            valid_name(&self.node_name),
            "node_name",
            format!("\"{}\"", self.node_name),
            NAME_RULE,
        )?;
        if let Some(root) = &self.root_path {
            c.require(
                valid_root(root),
                "root_path",
                format!("\"{}\"", root.display()),
                "an absolute path of at most 200 characters from A-Z a-z 0-9 / _ - .",
            )?;
        }
        if let Some(prefix) = &self.prefix {
            c.require(
                valid_prefix(prefix),
                "prefix",
                format!("\"{prefix}\""),
                "1 to 32 characters from A-Z a-z 0-9 _ - .",
            )?;
        }
        let mut seen: Vec<&str> = Vec::new();
        for (table, s) in self.services() {
            for (field, name) in [("service", &s.service), ("event", &s.event)] {
                let key = format!("{table}.{field}");
                c.require(valid_name(name), &key, format!("\"{name}\""), NAME_RULE)?;
                c.require(
                    !seen.contains(&name.as_str()),
                    &key,
                    format!("\"{name}\""),
                    "a name no other service uses",
                )?;
                seen.push(name);
            }
            let buf = s.subscriber_max_buffer_size;
            c.require(
                (1..=65_536).contains(&buf),
                format!("{table}.subscriber_max_buffer_size"),
                buf,
                "1 to 65536",
            )?;
            c.require(
                s.history_size <= buf,
                format!("{table}.history_size"),
                s.history_size,
                format!("0 to subscriber_max_buffer_size ({buf})"),
            )?;
            c.require(
                (1..=64).contains(&s.max_subscribers),
                format!("{table}.max_subscribers"),
                s.max_subscribers,
                "1 to 64",
            )?;
            c.require(
                (1..=16).contains(&s.max_publishers),
                format!("{table}.max_publishers"),
                s.max_publishers,
                "1 to 16",
            )?;
        }
        Ok(())
    }
}
