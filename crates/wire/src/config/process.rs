//! process.toml: the processor's settings (crossing detector, per-crossing analysis, ring
//! buffers, baselines and change alarms, results store, the report service). Every section has
//! defaults, so a file only names what it changes; validation names the key at fault.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Check, ConfigError, ConfigFile, Iceoryx2Config, ServiceConfig};

/// The whole process.toml.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProcessConfig {
    /// bridges.toml, relative to this file's folder.
    pub bridges: String,
    /// trailer.toml, relative to this file's folder.
    pub trailer: String,
    /// iceoryx2.toml, relative to this file's folder.
    pub iceoryx2: String,
    pub detector: DetectorConfig,
    pub analysis: AnalysisConfig,
    pub buffer: BufferConfig,
    pub baseline: BaselineConfig,
    pub store: StoreConfig,
    pub service: ReportServiceConfig,
}

/// Crossing detector: when a GNSS/speed track counts as being on a deck and when a crossing
/// is aborted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// Largest distance of the trailer from the deck centreline that still counts as on it, m.
    pub corridor_half_width_m: f64,
    /// Largest angle between course and deck axis that counts as driving along it, deg.
    pub heading_tolerance_deg: f64,
    /// A crossing whose progress falls back by more than this is reversed, m.
    pub reverse_tolerance_m: f64,
    /// Below this speed the trailer is standing, m/s.
    pub stop_speed_mps: f64,
    /// Standing longer than this on the deck aborts the crossing, s.
    pub max_stop_s: f64,
    /// No GNSS fix and no speed sample for longer than this aborts the crossing, s.
    pub max_gap_s: f64,
    /// Smallest GNSS fix type used as a position (2 = 2D, 3 = 3D); poorer ones are dead-reckoned.
    pub min_fix_type: u8,
}

/// Per-crossing analysis and its quality limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisConfig {
    /// Added before the front trailer axle enters the deck, s.
    pub margin_before_s: f64,
    /// Added after the rear trailer axle leaves the deck, s.
    pub margin_after_s: f64,
    /// "periodogram" (the paper's: whole window, no taper, next power of two) or "welch".
    pub psd: PsdMethod,
    /// Welch segment length, samples (only with psd = "welch").
    pub welch_nperseg: usize,
    /// Speed coefficient of variation in the window above which `speed_variation` is flagged.
    pub max_speed_cv: f64,
    /// Missing samples (per axle) above which `sample_gaps` is flagged.
    pub max_missing_samples: usize,
    /// A single gap longer than this makes the crossing incomplete (data gap), s.
    pub max_gap_fill_s: f64,
    /// |a| at or above this counts as saturated, m/s².
    pub saturation_mps2: f64,
    /// Runs of at least this many identical consecutive samples count as clipping.
    pub clip_run_samples: usize,
    /// Longest dead-reckoned stretch before `gnss_quality` is flagged, s.
    pub max_dead_reckoning_s: f64,
}

/// PSD estimator of the difference signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PsdMethod {
    Periodogram,
    Welch,
}

/// Bounded ring buffers of the live processor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BufferConfig {
    /// Seconds of samples, fixes and speed kept; a longer crossing is reported incomplete.
    pub seconds: f64,
    /// After the window closes, wait at most this long (stream time) for late samples, s.
    pub settle_s: f64,
}

/// Baselines and change alarms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaselineConfig {
    /// Good crossings that form a bridge's baseline.
    pub crossings: usize,
    /// Recent crossings compared with the baseline as a set.
    pub sliding: usize,
    /// Share of comparisons that alarm on an unchanged bridge: the alarm threshold is this
    /// upper quantile of the change statistic over splits of the bridge's own baseline.
    pub false_alarm_rate: f64,
}

/// The SQLite results store.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StoreConfig {
    /// Database file; relative paths are relative to this file's folder.
    pub path: String,
    /// Reports queued for the writer thread before new ones are dropped (and counted).
    pub queue: usize,
}

/// The processor's iceoryx2 node. The report service it publishes on is set in iceoryx2.toml
/// `[report]`, like every other service.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportServiceConfig {
    /// iceoryx2 node name of the processor.
    pub node_name: String,
    /// Deprecated: the report service's name, now iceoryx2.toml `report.service`. Still honoured
    /// (over iceoryx2.toml) so that an old process.toml keeps its names, with a warning
    /// ([`ProcessConfig::deprecations`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub service: Option<String>,
    /// Deprecated: the report event service's name, now iceoryx2.toml `report.event`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub event: Option<String>,
    /// Without any input for this long the subscriptions are re-opened, s.
    pub stale_after_s: f64,
}

/// A key of an old process.toml that still works but belongs elsewhere now.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Deprecation {
    /// The file.
    pub origin: String,
    /// Dotted key, e.g. `service.service`.
    pub key: &'static str,
    /// Where it belongs now.
    pub instead: &'static str,
}

impl std::fmt::Display for Deprecation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} is deprecated: set {} instead (the value here is still used, over that file's)",
            self.origin, self.key, self.instead
        )
    }
}

impl Default for ProcessConfig {
    fn default() -> Self {
        Self {
            bridges: "bridges.toml".into(),
            trailer: "trailer.toml".into(),
            iceoryx2: "iceoryx2.toml".into(),
            detector: DetectorConfig::default(),
            analysis: AnalysisConfig::default(),
            buffer: BufferConfig::default(),
            baseline: BaselineConfig::default(),
            store: StoreConfig::default(),
            service: ReportServiceConfig::default(),
        }
    }
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            corridor_half_width_m: 8.0,
            heading_tolerance_deg: 45.0,
            reverse_tolerance_m: 1.0,
            stop_speed_mps: 0.5,
            max_stop_s: 5.0,
            max_gap_s: 2.0,
            min_fix_type: 2,
        }
    }
}

impl Default for AnalysisConfig {
    fn default() -> Self {
        Self {
            margin_before_s: 0.2,
            margin_after_s: 0.2,
            psd: PsdMethod::Periodogram,
            welch_nperseg: 1024,
            max_speed_cv: 0.1,
            max_missing_samples: 10,
            max_gap_fill_s: 0.05,
            saturation_mps2: 156.0,
            clip_run_samples: 5,
            max_dead_reckoning_s: 1.0,
        }
    }
}

impl Default for BufferConfig {
    fn default() -> Self {
        Self {
            seconds: 120.0,
            settle_s: 1.0,
        }
    }
}

impl Default for BaselineConfig {
    fn default() -> Self {
        Self {
            crossings: 50,
            sliding: 20,
            false_alarm_rate: 0.05,
        }
    }
}

impl Default for StoreConfig {
    fn default() -> Self {
        Self {
            path: "/var/lib/driveby/process.sqlite".into(),
            queue: 256,
        }
    }
}

impl Default for ReportServiceConfig {
    fn default() -> Self {
        Self {
            node_name: "driveby-process".into(),
            service: None,
            event: None,
            stale_after_s: 5.0,
        }
    }
}

impl ConfigFile for ProcessConfig {
    fn check(&self, origin: &str) -> Result<(), ConfigError> {
        self.validate(origin)
    }
}

impl ProcessConfig {
    /// Checks every range.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Check { origin };
        let d = &self.detector;
        c.range(
            "detector.corridor_half_width_m",
            d.corridor_half_width_m,
            0.5,
            50.0,
        )?;
        c.range(
            "detector.heading_tolerance_deg",
            d.heading_tolerance_deg,
            1.0,
            89.0,
        )?;
        c.range(
            "detector.reverse_tolerance_m",
            d.reverse_tolerance_m,
            0.05,
            50.0,
        )?;
        c.range("detector.stop_speed_mps", d.stop_speed_mps, 0.0, 10.0)?;
        c.range("detector.max_stop_s", d.max_stop_s, 0.0, 3600.0)?;
        c.range("detector.max_gap_s", d.max_gap_s, 0.01, 60.0)?;
        c.require(
            d.min_fix_type <= 5,
            "detector.min_fix_type",
            d.min_fix_type,
            "0 to 5",
        )?;
        let a = &self.analysis;
        c.range("analysis.margin_before_s", a.margin_before_s, 0.0, 60.0)?;
        c.range("analysis.margin_after_s", a.margin_after_s, 0.0, 60.0)?;
        c.require(
            (16..=1 << 20).contains(&a.welch_nperseg),
            "analysis.welch_nperseg",
            a.welch_nperseg,
            "16 to 1048576",
        )?;
        c.range("analysis.max_speed_cv", a.max_speed_cv, 0.0, 10.0)?;
        c.range("analysis.max_gap_fill_s", a.max_gap_fill_s, 0.0, 10.0)?;
        c.range("analysis.saturation_mps2", a.saturation_mps2, 0.1, 1e4)?;
        c.require(
            a.clip_run_samples >= 2,
            "analysis.clip_run_samples",
            a.clip_run_samples,
            "2 or more",
        )?;
        c.range(
            "analysis.max_dead_reckoning_s",
            a.max_dead_reckoning_s,
            0.0,
            600.0,
        )?;
        c.range("buffer.seconds", self.buffer.seconds, 1.0, 3600.0)?;
        c.range("buffer.settle_s", self.buffer.settle_s, 0.0, 60.0)?;
        let b = &self.baseline;
        c.require(
            (2..=10_000).contains(&b.crossings),
            "baseline.crossings",
            b.crossings,
            "2 to 10000",
        )?;
        c.require(
            (2..=10_000).contains(&b.sliding),
            "baseline.sliding",
            b.sliding,
            "2 to 10000",
        )?;
        c.require(
            b.crossings >= b.sliding + 2,
            "baseline.crossings",
            b.crossings,
            format!(
                "at least baseline.sliding + 2 = {} (the alarm threshold comes from splitting \
                 the baseline into a pseudo-baseline and a pseudo-current set)",
                b.sliding + 2
            ),
        )?;
        c.range("baseline.false_alarm_rate", b.false_alarm_rate, 0.001, 0.5)?;
        c.require(
            !self.store.path.trim().is_empty(),
            "store.path",
            "\"\"",
            "a file path",
        )?;
        c.require(
            (1..=1_000_000).contains(&self.store.queue),
            "store.queue",
            self.store.queue,
            "1 to 1000000",
        )?;
        let s = &self.service;
        let names = [
            ("service.node_name", Some(&s.node_name)),
            ("service.service", s.service.as_ref()),
            ("service.event", s.event.as_ref()),
        ];
        for (key, name) in names {
            let Some(name) = name else { continue };
            c.require(
                super::iceoryx::valid_name(name) && (s.service.is_none() || s.service != s.event),
                key,
                format!("\"{name}\""),
                "1 to 255 characters from A-Z a-z 0-9 / _ - ., service and event distinct",
            )?;
        }
        c.range("service.stale_after_s", s.stale_after_s, 0.1, 3600.0)?;
        Ok(())
    }

    /// The keys of this file (read from `origin`) that still work but belong elsewhere now;
    /// the processor logs each as a warning.
    pub fn deprecations(&self, origin: &str) -> Vec<Deprecation> {
        let s = &self.service;
        [
            (
                s.service.is_some(),
                "service.service",
                "report.service in iceoryx2.toml",
            ),
            (
                s.event.is_some(),
                "service.event",
                "report.event in iceoryx2.toml",
            ),
        ]
        .into_iter()
        .filter(|(present, ..)| *present)
        .map(|(_, key, instead)| Deprecation {
            origin: origin.to_owned(),
            key,
            instead,
        })
        .collect()
    }

    /// The report service: iceoryx2.toml's `[report]`, with the names a deprecated process.toml
    /// `[service]` still sets.
    pub fn report_service(&self, ice: &Iceoryx2Config) -> ServiceConfig {
        let mut report = ice.report.clone();
        if let Some(service) = &self.service.service {
            report.service.clone_from(service);
        }
        if let Some(event) = &self.service.event {
            report.event.clone_from(event);
        }
        report
    }

    /// `path` from this file resolved against the folder `base` it was read from.
    pub fn resolve(base: &Path, path: &str) -> std::path::PathBuf {
        let p = Path::new(path);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            base.join(p)
        }
    }
}

/// The committed firmware-config/process.toml, for tests.
pub const COMMITTED_PROCESS: &str = include_str!("../../../../firmware-config/process.toml");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn committed_file_equals_defaults() {
        let cfg = ProcessConfig::from_toml_str(COMMITTED_PROCESS, "process.toml").expect("valid");
        assert_eq!(cfg, ProcessConfig::default());
    }

    #[test]
    fn bad_values_name_the_key() {
        let err = ProcessConfig::from_toml_str("[baseline]\ncrossings = 1\n", "p.toml")
            .expect_err("too few");
        assert!(err.to_string().contains("baseline.crossings"), "{err}");
        let err = ProcessConfig::from_toml_str("[analysis]\npsd = \"fft\"\n", "p.toml")
            .expect_err("unknown variant");
        assert!(err.to_string().contains("periodogram"), "{err}");
        let err = ProcessConfig::from_toml_str("[detector]\nspeed = 1.0\n", "p.toml")
            .expect_err("unknown key");
        assert!(err.to_string().contains("speed"), "{err}");
    }

    #[test]
    fn an_old_report_service_section_loads_is_honoured_and_named_as_deprecated() {
        let old = "[service]\nnode_name = \"p\"\nservice = \"old/report\"\n\
                   event = \"old/report/event\"\nstale_after_s = 2.0\n";
        let cfg = ProcessConfig::from_toml_str(old, "/etc/driveby/process.toml").expect("loads");
        let ice = Iceoryx2Config::default();
        let report = cfg.report_service(&ice);
        assert_eq!(
            (report.service.as_str(), report.event.as_str()),
            ("old/report", "old/report/event")
        );
        // Every other setting is iceoryx2.toml's.
        assert_eq!(
            report.subscriber_max_buffer_size,
            ice.report.subscriber_max_buffer_size
        );
        let warnings: Vec<String> = cfg
            .deprecations("/etc/driveby/process.toml")
            .iter()
            .map(ToString::to_string)
            .collect();
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        assert!(
            warnings[0].starts_with("/etc/driveby/process.toml: service.service is deprecated")
                && warnings[0].contains("report.service in iceoryx2.toml"),
            "{warnings:?}"
        );
        assert!(warnings[1].contains("service.event"), "{warnings:?}");
        // The committed file has none, and the report service is iceoryx2.toml's alone.
        let new = ProcessConfig::from_toml_str(COMMITTED_PROCESS, "process.toml").expect("valid");
        assert!(new.deprecations("process.toml").is_empty());
        assert_eq!(new.report_service(&ice), ice.report);
    }
}
