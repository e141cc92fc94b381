//! acquire.toml: where `driveby acquire` reads frames from, where it records, how it rotates
//! recordings and how often it reports health. Relative paths are relative to the file's folder.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{Check, ConfigError, ConfigFile};

/// The daemon's configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AcquireConfig {
    /// Frame source.
    pub source: SourceConfig,
    /// The CAN database.
    pub dbc: PathBuf,
    /// The trailer description.
    pub trailer: PathBuf,
    /// The iceoryx2 service configuration.
    pub iceoryx2: PathBuf,
    /// MCAP recording.
    pub record: RecordConfig,
    /// Health reporting.
    pub health: HealthConfig,
    /// Which J1939 senders the vehicle speed may come from.
    #[serde(default)]
    pub speed: SpeedConfig,
}

/// Where frames come from; the same choices as `--source KIND:ARG` on the command line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum SourceConfig {
    /// A SocketCAN interface (classic and FD frames).
    Can {
        /// Interface name, e.g. `can0` or `vcan0`.
        interface: String,
    },
    /// A `candump -L` log file.
    Candump {
        /// The log file.
        path: PathBuf,
    },
    /// An MCAP recording.
    Mcap {
        /// The recording.
        path: PathBuf,
        /// Replay at recorded speed instead of as fast as possible.
        #[serde(default)]
        realtime: bool,
    },
    /// The built-in simulator.
    Sim {
        /// Scenario name or file.
        scenario: String,
        /// Pace frames in real time instead of as fast as possible.
        #[serde(default)]
        realtime: bool,
    },
}

/// Accepted `--source` forms.
pub const SOURCE_FORMS: &str = "can:IFACE, candump:FILE, mcap:FILE, sim:SCENARIO";

impl FromStr for SourceConfig {
    type Err = ConfigError;

    /// Parses the command-line form `KIND:ARG`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || ConfigError::Invalid {
            origin: "command line".to_owned(),
            key: "--source".to_owned(),
            value: s.to_owned(),
            allowed: SOURCE_FORMS.to_owned(),
        };
        let (kind, arg) = s.split_once(':').ok_or_else(bad)?;
        if arg.is_empty() {
            return Err(bad());
        }
        let source = match kind {
            "can" => SourceConfig::Can {
                interface: arg.to_owned(),
            },
            "candump" => SourceConfig::Candump { path: arg.into() },
            "mcap" => SourceConfig::Mcap {
                path: arg.into(),
                realtime: false,
            },
            "sim" => SourceConfig::Sim {
                scenario: arg.to_owned(),
                realtime: false,
            },
            _ => return Err(bad()),
        };
        source.validate("command line")?;
        Ok(source)
    }
}

impl SourceConfig {
    fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Check { origin };
        match self {
            SourceConfig::Can { interface } => c.require(
                !interface.is_empty()
                    && interface.len() < 16
                    && interface
                        .bytes()
                        .all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b)),
                "source.interface",
                format!("\"{interface}\""),
                "a network interface name of 1 to 15 letters, digits, '_', '-' or '.'",
            ),
            SourceConfig::Candump { path } | SourceConfig::Mcap { path, .. } => c.require(
                !path.as_os_str().is_empty(),
                "source.path",
                "\"\"",
                "a file path",
            ),
            SourceConfig::Sim { scenario, .. } => c.require(
                !scenario.is_empty(),
                "source.scenario",
                "\"\"",
                "a scenario name or file",
            ),
        }
    }
}

/// MCAP recorder settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordConfig {
    /// Record at all.
    pub enabled: bool,
    /// Folder for recordings.
    pub dir: PathBuf,
    /// Start a new file once the current one reaches this size.
    pub rotate_size_mib: u64,
    /// Start a new file after this long; 0 disables time rotation.
    pub rotate_interval_s: u64,
    /// Uncompressed chunk size; a SIGKILL loses at most the open chunk.
    pub chunk_size_kib: u64,
    /// Close the open chunk, write it out and fdatasync the file at least this often: a kill or
    /// a power cut loses at most this much of the stream.
    pub flush_interval_s: f64,
    /// Chunk compression.
    pub compression: Compression,
    /// Delete the oldest recordings once the folder holds more than this; 0 = no quota.
    #[serde(default)]
    pub quota_mib: u64,
    /// Delete the oldest recordings while the folder's filesystem has less free space than
    /// this; 0 = no floor.
    #[serde(default)]
    pub min_free_mib: u64,
}

/// MCAP chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    /// zstd.
    Zstd,
    /// lz4.
    Lz4,
    /// Uncompressed chunks.
    None,
}

/// Health reporting settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HealthConfig {
    /// Log and publish counters this often.
    pub interval_s: f64,
    /// A node with no frame for this long is reported silent.
    pub node_silent_after_s: f64,
}

/// Vehicle speed (J1939 CCVS1) settings: several ECUs of a truck send it, one is used at a time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedConfig {
    /// J1939 source addresses allowed to give the speed, best first (1 to 16, distinct).
    pub ccvs_source_addresses: Vec<u8>,
    /// The sender in use is given up after this long without a speed.
    pub source_silent_after_s: f64,
}

impl Default for SpeedConfig {
    /// Engine #1 (0x00), then the brake system controller (0x0B), then the tachograph (0xEE).
    fn default() -> Self {
        Self {
            ccvs_source_addresses: vec![0x00, 0x0B, 0xEE],
            source_silent_after_s: 1.0,
        }
    }
}

impl Default for AcquireConfig {
    fn default() -> Self {
        Self {
            source: SourceConfig::Can {
                interface: "can0".to_owned(),
            },
            dbc: "driveby.dbc".into(),
            trailer: "trailer.toml".into(),
            iceoryx2: "iceoryx2.toml".into(),
            record: RecordConfig {
                enabled: true,
                dir: "/var/lib/driveby/recordings".into(),
                rotate_size_mib: 512,
                rotate_interval_s: 3600,
                chunk_size_kib: 1024,
                flush_interval_s: 1.0,
                compression: Compression::Zstd,
                quota_mib: 0,
                min_free_mib: 0,
            },
            health: HealthConfig {
                interval_s: 10.0,
                node_silent_after_s: 2.0,
            },
            speed: SpeedConfig::default(),
        }
    }
}

impl ConfigFile for AcquireConfig {
    fn check(&self, origin: &str) -> Result<(), ConfigError> {
        self.validate(origin)
    }

    fn relative_to(&mut self, base: &Path) {
        self.resolve_paths(base);
    }
}

impl AcquireConfig {
    /// Makes every relative path relative to `base` instead of the working directory.
    pub fn resolve_paths(&mut self, base: &Path) {
        let fix = |p: &mut PathBuf| {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        };
        fix(&mut self.dbc);
        fix(&mut self.trailer);
        fix(&mut self.iceoryx2);
        fix(&mut self.record.dir);
        if let SourceConfig::Candump { path } | SourceConfig::Mcap { path, .. } = &mut self.source {
            fix(path);
        }
    }

    /// Checks every value's range.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Check { origin };
        self.source.validate(origin)?;
        for (key, p) in [
            ("dbc", &self.dbc),
            ("trailer", &self.trailer),
            ("iceoryx2", &self.iceoryx2),
        ] {
            c.require(!p.as_os_str().is_empty(), key, "\"\"", "a file path")?;
        }
        let r = &self.record;
        c.require(
            !r.dir.as_os_str().is_empty(),
            "record.dir",
            "\"\"",
            "a folder path",
        )?;
        c.require(
            (1..=65_536).contains(&r.rotate_size_mib),
            "record.rotate_size_mib",
            r.rotate_size_mib,
            "1 to 65536",
        )?;
        c.require(
            r.rotate_interval_s <= 86_400,
            "record.rotate_interval_s",
            r.rotate_interval_s,
            "0 (off) to 86400",
        )?;
        c.require(
            (16..=65_536).contains(&r.chunk_size_kib),
            "record.chunk_size_kib",
            r.chunk_size_kib,
            "16 to 65536",
        )?;
        c.range("record.flush_interval_s", r.flush_interval_s, 0.1, 600.0)?;
        c.require(
            r.quota_mib == 0 || r.quota_mib >= 2 * r.rotate_size_mib,
            "record.quota_mib",
            r.quota_mib,
            "0 (no quota) or at least twice record.rotate_size_mib",
        )?;
        c.range("health.interval_s", self.health.interval_s, 0.1, 3600.0)?;
        c.range(
            "health.node_silent_after_s",
            self.health.node_silent_after_s,
            0.01,
            3600.0,
        )?;
        let sp = &self.speed;
        let addrs = &sp.ccvs_source_addresses;
        c.require(
            (1..=16).contains(&addrs.len())
                && addrs
                    .iter()
                    .enumerate()
                    .all(|(i, a)| !addrs[..i].contains(a)),
            "speed.ccvs_source_addresses",
            format!("{addrs:?}"),
            "1 to 16 distinct J1939 source addresses (0 to 255)",
        )?;
        c.range(
            "speed.source_silent_after_s",
            sp.source_silent_after_s,
            0.05,
            60.0,
        )?;
        Ok(())
    }
}
