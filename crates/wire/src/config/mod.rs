//! Typed configuration files of firmware-config/: serde structs plus validation that names the
//! offending key and the values it allows. Each struct has a `Default` equal to a sensible
//! built-in configuration, so code and tests can set the same values a TOML file would.

pub mod acquire;
pub mod bridges;
pub mod iceoryx;
pub mod process;
pub mod trailer;

use std::path::Path;

use serde::de::DeserializeOwned;
use thiserror::Error;

pub use acquire::{AcquireConfig, Compression, HealthConfig, RecordConfig, SourceConfig};
pub use bridges::{BandError, BridgeEntry, BridgesConfig, DeckPosition, LatLon};
pub use iceoryx::{Iceoryx2Config, ServiceConfig};
pub use process::{
    AnalysisConfig, BaselineConfig, BufferConfig, DetectorConfig, ProcessConfig, PsdMethod,
    ReportServiceConfig, StoreConfig,
};
pub use trailer::{
    AntennaOffset, Calibration, NodeConfig, TrailerConfig, TrailerResonances, VehicleConfig,
};

/// A configuration file that could not be read, parsed or accepted.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key, a wrong type or an unknown variant (the message names the
    /// key and, for variants, the allowed values).
    #[error("{origin}: {message}")]
    Parse {
        /// The file or other origin.
        origin: String,
        /// The parser's description.
        message: String,
    },
    /// A value of the right type outside what is allowed.
    #[error("{origin}: {key} = {value} is not allowed (allowed: {allowed})")]
    Invalid {
        /// The file or other origin.
        origin: String,
        /// Dotted key path, e.g. `node[1].axle`.
        key: String,
        /// The value found.
        value: String,
        /// What would be accepted.
        allowed: String,
    },
}

/// A configuration file of firmware-config/: read, parsed and validated the same way for every
/// file, with errors that name the file and the key ([`ConfigError`]). A type gives its checks
/// (and, if it has paths, how they follow the file's folder); the loading is this trait's.
pub trait ConfigFile: DeserializeOwned {
    /// Checks every value; `origin` names the file in errors.
    fn check(&self, origin: &str) -> Result<(), ConfigError>;

    /// Makes the paths read from a file relative to its folder `base` (none by default).
    fn relative_to(&mut self, _base: &Path) {}

    /// Parses and validates TOML text; `origin` names it in errors; paths stay as written.
    fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Self = parse_toml(text, origin)?;
        cfg.check(origin)?;
        Ok(cfg)
    }

    /// Reads, parses and validates a file; relative paths in it are relative to its folder.
    fn from_file(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let mut cfg = Self::from_toml_str(&read(path)?, &path.display().to_string())?;
        cfg.relative_to(path.parent().unwrap_or(Path::new(".")));
        Ok(cfg)
    }
}

/// Parses TOML `text`; `origin` names it in errors.
pub(crate) fn parse_toml<T: DeserializeOwned>(text: &str, origin: &str) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Parse {
        origin: origin.to_owned(),
        message: e.to_string().trim_end().to_owned(),
    })
}

/// Reads a file to a string with a typed error.
pub(crate) fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Collects validation failures for one file.
pub(crate) struct Check<'a> {
    pub origin: &'a str,
}

impl Check<'_> {
    /// Fails with `key = value` and the allowed values unless `ok`.
    pub fn require(
        &self,
        ok: bool,
        key: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Result<(), ConfigError> {
        if ok {
            return Ok(());
        }
        Err(ConfigError::Invalid {
            origin: self.origin.to_owned(),
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        })
    }

    /// A finite number within `[lo, hi]`.
    pub fn range(&self, key: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
        self.require(
            value.is_finite() && (lo..=hi).contains(&value),
            key,
            value,
            format!("a number from {lo} to {hi}"),
        )
    }
}
