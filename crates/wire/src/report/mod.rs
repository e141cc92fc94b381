//! The crossing report: everything one crossing taught the processor, as one JSON object. It
//! crosses every boundary the processor has (the iceoryx2 `/crossing/report` payload, the
//! results store's `report_json`, `driveby analyze --json`, the fleet uplink), so it is defined
//! once, here, with its version and its JSON Schema.
//!
//! - [`SCHEMA_VERSION`]: written into every report; a reader refuses a newer one by name. A
//!   report stored before the field existed reads as version 1 (its layout is version 1's).
//! - [`SCHEMA`]: the JSON Schema (draft 2020-12) of the report, `crates/wire/schemas/
//!   crossing-report.schema.json`. It is derived from these types with `schemars` by a unit
//!   test, which fails when the shipped file differs from what the types say.
//! - [`CrossingReport::to_json`] and [`CrossingReport::from_json`]: the one writer and reader.

mod indicators;
mod quality;
#[cfg(test)]
mod schema_tests;

use serde::{Deserialize, Serialize};

pub use indicators::{Band, ChangeStat, DampingIndicator, IndicatorKind, Indicators};
pub use quality::{GnssStats, Outcome, Quality, QualityFlag};

/// The report layout this program writes and the newest it reads.
pub const SCHEMA_VERSION: u32 = 1;

/// The JSON Schema of [`CrossingReport`] (draft 2020-12), as shipped.
pub const SCHEMA: &str = include_str!("../../schemas/crossing-report.schema.json");

/// Where the shipped schema lives in the repository, for messages.
pub const SCHEMA_FILE: &str = "crates/wire/schemas/crossing-report.schema.json";

fn first_version() -> u32 {
    1
}

/// The `/sim/truth` of a simulated recording, beside the measured indicators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct Truth {
    /// Damping ratio (0.02 = 2 %).
    pub damping: f64,
    pub damping_model: String,
    pub road: String,
    pub seed: u64,
}

/// The difference signal's PSD up to twice the band's upper edge, for plots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct PsdExcerpt {
    /// Bin spacing, Hz (the first bin is 0 Hz).
    pub df_hz: f64,
    /// Densities, (m/s²)²/Hz.
    pub density: Vec<f64>,
}

/// A driveby crossing report: one crossing of one bridge, as the processor writes it (the
/// iceoryx2 report service, the results store, `driveby analyze --json`, the fleet uplink).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(test, derive(schemars::JsonSchema))]
pub struct CrossingReport {
    /// The report layout ([`SCHEMA_VERSION`]); 1 in reports written before the field existed.
    #[serde(default = "first_version")]
    pub schema_version: u32,
    pub bridge_id: String,
    /// Both axles crossed the whole deck and the samples were usable: indicators are valid.
    pub complete: bool,
    pub outcome: Outcome,
    /// +1 deck_start to deck_end, -1 the other way.
    pub direction: i8,
    /// Front trailer axle entered the deck, ns.
    pub t_enter_ns: u64,
    /// Rear trailer axle left the deck (or the crossing was given up), ns.
    pub t_exit_ns: u64,
    pub t_front_exit_ns: Option<u64>,
    pub t_rear_enter_ns: Option<u64>,
    /// Analysis window (margins included), ns.
    pub window_start_ns: Option<u64>,
    pub window_end_ns: Option<u64>,
    /// Samples in the difference signal.
    pub samples: usize,
    pub fs_hz: f64,
    /// Mean speed between entry and exit, m/s.
    pub speed_mps: f64,
    pub speed_min_mps: f64,
    pub speed_max_mps: f64,
    /// Mean inter-axle lag the alignment used (spacing / speed at constant speed), s.
    pub lag_s: Option<f64>,
    /// Interpolated peak frequency of the difference PSD in the band, Hz.
    pub peak_freq_hz: Option<f64>,
    /// Highest difference-PSD bin in the band (the paper's damping indicator), (m/s²)²/Hz.
    pub peak_psd: Option<f64>,
    /// Power of the difference signal in the band, (m/s²)².
    pub band_power: Option<f64>,
    /// All indicators of the difference PSD in the band.
    pub indicators: Option<Indicators>,
    /// The damping indicator the baselines compare.
    #[serde(default)]
    pub damping: Option<DampingIndicator>,
    pub quality: Quality,
    /// Simulation ground truth, for simulated recordings.
    pub truth: Option<Truth>,
    /// Change against the bridge's baseline (live processor and `analyze` series).
    pub change: Option<ChangeStat>,
    /// Why indicators (or the damping indicator) are missing from a complete crossing.
    pub error: Option<String>,
    /// The PSD for plotting.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psd: Option<PsdExcerpt>,
}

/// A crossing report that could not be read or written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// Not JSON, or not a crossing report of a layout this program knows.
    #[error("{origin}: not a crossing report: {message}")]
    Json {
        /// Where the text came from (a file, a row, a service).
        origin: String,
        /// The parser's description, with line and column.
        message: String,
    },
    /// Written by a newer program.
    #[error(
        "{origin}: crossing report schema_version {found} is newer than this program's {SCHEMA_VERSION}"
    )]
    TooNew {
        /// Where the text came from.
        origin: String,
        /// The version in the report.
        found: u32,
    },
    /// The report could not be written as JSON.
    #[error("crossing report of bridge {bridge_id} entered at {t_enter_ns} ns: {message}")]
    Encode {
        bridge_id: String,
        t_enter_ns: u64,
        /// What failed.
        message: String,
    },
}

impl CrossingReport {
    /// The report as one line of JSON.
    pub fn to_json(&self) -> Result<String, ReportError> {
        serde_json::to_string(self).map_err(|e| self.encode_error(e.to_string()))
    }

    /// The report as a JSON value (to add fields beside it, as `analyze --json` does).
    pub fn to_json_value(&self) -> Result<serde_json::Value, ReportError> {
        serde_json::to_value(self).map_err(|e| self.encode_error(e.to_string()))
    }

    /// An [`ReportError::Encode`] naming this report's crossing.
    pub fn encode_error(&self, message: impl Into<String>) -> ReportError {
        ReportError::Encode {
            bridge_id: self.bridge_id.clone(),
            t_enter_ns: self.t_enter_ns,
            message: message.into(),
        }
    }

    /// Reads a report; `origin` names where `text` came from in errors. A report of a newer
    /// [`SCHEMA_VERSION`] is refused as such, even when its fields happen to parse.
    pub fn from_json(text: &str, origin: &str) -> Result<Self, ReportError> {
        match serde_json::from_str::<Self>(text) {
            Ok(r) if r.schema_version > SCHEMA_VERSION => Err(ReportError::TooNew {
                origin: origin.to_owned(),
                found: r.schema_version,
            }),
            Ok(r) => Ok(r),
            Err(e) => {
                /// Only the version, to tell a newer layout from a broken report.
                #[derive(Deserialize)]
                struct Version {
                    schema_version: Option<u32>,
                }
                match serde_json::from_str::<Version>(text) {
                    Ok(Version {
                        schema_version: Some(found),
                    }) if found > SCHEMA_VERSION => Err(ReportError::TooNew {
                        origin: origin.to_owned(),
                        found,
                    }),
                    _ => Err(ReportError::Json {
                        origin: origin.to_owned(),
                        message: e.to_string(),
                    }),
                }
            }
        }
    }
}
