//! The processor's files, found the one way every command finds them (`driveby process`,
//! `analyze`, `status`): process.toml, and the bridges, trailer, iceoryx2 and results-store
//! paths it names, each relative to process.toml's folder; a command-line flag replaces the
//! file the config names; without process.toml and without a flag, the built-in defaults.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use driveby_wire::config::ConfigFile;
use driveby_wire::config::{BridgesConfig, Iceoryx2Config, ProcessConfig, TrailerConfig};

/// process.toml (or the defaults) and the folder its relative paths start from.
pub struct ProcessFiles {
    pub config: ProcessConfig,
    /// The folder of process.toml; `None` when none was given.
    base: Option<PathBuf>,
}

impl ProcessFiles {
    /// Reads process.toml when given, else the built-in settings.
    pub fn open(config: Option<&Path>) -> Result<Self> {
        Ok(match config {
            Some(p) => Self {
                config: ProcessConfig::from_file(p).context("loading process.toml")?,
                base: Some(p.parent().map(Path::to_path_buf).unwrap_or_default()),
            },
            None => Self {
                config: ProcessConfig::default(),
                base: None,
            },
        })
    }

    /// The file to read: the flag's, else the one process.toml names (relative to its
    /// folder), else none (the built-in).
    fn named(&self, flag: Option<&Path>, named: &str) -> Option<PathBuf> {
        match (flag, &self.base) {
            (Some(p), _) => Some(p.to_path_buf()),
            (None, Some(base)) => Some(ProcessConfig::resolve(base, named)),
            (None, None) => None,
        }
    }

    /// The bridges alone (no check against a trailer).
    pub fn bridges(&self, flag: Option<&Path>) -> Result<BridgesConfig> {
        Ok(match self.named(flag, &self.config.bridges) {
            Some(p) => BridgesConfig::from_file(&p).context("loading bridges")?,
            None => BridgesConfig::default(),
        })
    }

    /// The bridges and the trailer; a bridge without a usable analysis band with this
    /// trailer is refused here, before any crossing.
    pub fn vehicle_and_bridges(
        &self,
        bridges: Option<&Path>,
        trailer: Option<&Path>,
    ) -> Result<(BridgesConfig, TrailerConfig)> {
        let bridges = self.bridges(bridges)?;
        let trailer = match self.named(trailer, &self.config.trailer) {
            Some(p) => TrailerConfig::from_file(&p).context("loading trailer")?,
            None => TrailerConfig::default(),
        };
        bridges
            .check_bands(trailer.resonances.as_ref())
            .context("the bridges' analysis bands with this trailer")?;
        Ok((bridges, trailer))
    }

    /// The iceoryx2.toml path, when one is named (flag or process.toml).
    pub fn iceoryx2_path(&self, flag: Option<&Path>) -> Option<PathBuf> {
        self.named(flag, &self.config.iceoryx2)
    }

    /// The iceoryx2 services and settings.
    pub fn iceoryx2(&self, flag: Option<&Path>) -> Result<Iceoryx2Config> {
        Ok(match self.iceoryx2_path(flag) {
            Some(p) => Iceoryx2Config::from_file(&p).context("loading iceoryx2 services")?,
            None => Iceoryx2Config::default(),
        })
    }

    /// The results database: the flag's, else process.toml's `store.path` (relative to its
    /// folder, or to the working directory without process.toml).
    pub fn db(&self, flag: Option<&Path>) -> PathBuf {
        match flag {
            Some(p) => p.to_path_buf(),
            None => ProcessConfig::resolve(
                self.base.as_deref().unwrap_or(Path::new(".")),
                &self.config.store.path,
            ),
        }
    }
}
