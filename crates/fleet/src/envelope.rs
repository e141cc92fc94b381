//! The message a trailer publishes for one stored crossing: the processor's stored report as
//! it is, with the identity fields the back office keys on. The report is relayed byte for byte,
//! and read on both ends with its one definition (`driveby_wire::report`), so a row or a message
//! that is no crossing report of a known `schema_version` is refused with the reason. A
//! trailer's periodic health summary ([`HealthEnvelope`]) travels beside the reports.

use driveby_wire::report::CrossingReport;
use serde::{Deserialize, Serialize};

/// The envelope's schema name; a breaking change gets a new one (and a new subject version).
pub const SCHEMA: &str = "driveby.fleet.report.v1";

/// One crossing report on its way to the back office.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReportEnvelope {
    /// Always [`SCHEMA`].
    pub schema: String,
    pub fleet: String,
    pub trailer: String,
    /// The crossing's identity on its trailer: bridge and the time the front trailer axle
    /// entered the deck.
    pub bridge_id: String,
    pub t_enter_ns: u64,
    /// The row id in the trailer's results store (for tracing a report back; not an identity:
    /// a rebuilt store numbers its rows anew).
    pub source_row: i64,
    /// The stored `report_json` (a `driveby_wire::report::CrossingReport`), byte for byte.
    pub report: Box<serde_json::value::RawValue>,
}

/// The report's fields the fleet's table keeps in columns of their own.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct ReportColumns {
    pub t_exit_ns: Option<u64>,
    pub outcome: Option<String>,
    pub complete: Option<bool>,
    pub speed_mps: Option<f64>,
    /// The fleet statistic's reading of it (crate::statistic::usable_report): its indicator
    /// kind and figures, `None` when it is not usable.
    #[serde(skip)]
    pub usable: Option<(String, crate::statistic::Usable)>,
}

/// Why a message is not a report the back office can store.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvelopeError {
    #[error("not a JSON report envelope: {0}")]
    Json(String),
    #[error("schema {found:?}, expected {SCHEMA:?}")]
    Schema { found: String },
    #[error("schema {found:?}, expected {HEALTH_SCHEMA:?}")]
    HealthSchema { found: String },
    #[error("envelope says {fleet}.{trailer}, subject says {subject}")]
    SubjectMismatch {
        fleet: String,
        trailer: String,
        subject: String,
    },
    #[error("subject {0} is not a report subject")]
    Subject(String),
    #[error("t_enter_ns {0} does not fit the table's signed 64-bit column")]
    Time(u64),
    /// The report does not read, or names another crossing than the envelope.
    #[error("{0}")]
    Report(String),
}

/// Reads `report` as a crossing report and checks that it is the crossing of `bridge_id`
/// entered at `t_enter_ns`; `origin` names it in errors.
pub fn check_report(
    report: &str,
    bridge_id: &str,
    t_enter_ns: u64,
    origin: &str,
) -> Result<CrossingReport, String> {
    let r = CrossingReport::from_json(report, origin).map_err(|e| e.to_string())?;
    if r.bridge_id != bridge_id || r.t_enter_ns != t_enter_ns {
        return Err(format!(
            "{origin}: the report is of bridge {} entered at {} ns, not of {bridge_id} at \
             {t_enter_ns} ns",
            r.bridge_id, r.t_enter_ns
        ));
    }
    Ok(r)
}

impl ReportEnvelope {
    /// Decodes a message received on `subject` and checks that it speaks for the trailer the
    /// subject names (the server's permissions vouch for the subject, not for the payload).
    pub fn decode(subject: &str, payload: &[u8]) -> Result<Self, EnvelopeError> {
        let env: ReportEnvelope =
            serde_json::from_slice(payload).map_err(|e| EnvelopeError::Json(e.to_string()))?;
        if env.schema != SCHEMA {
            return Err(EnvelopeError::Schema { found: env.schema });
        }
        let (fleet, trailer) = crate::subjects::parse_report_subject(subject)
            .ok_or_else(|| EnvelopeError::Subject(subject.to_owned()))?;
        if fleet != env.fleet || trailer != env.trailer {
            return Err(EnvelopeError::SubjectMismatch {
                fleet: env.fleet,
                trailer: env.trailer,
                subject: subject.to_owned(),
            });
        }
        if i64::try_from(env.t_enter_ns).is_err() {
            return Err(EnvelopeError::Time(env.t_enter_ns));
        }
        check_report(
            env.report.get(),
            &env.bridge_id,
            env.t_enter_ns,
            "the envelope's report",
        )
        .map_err(EnvelopeError::Report)?;
        Ok(env)
    }

    /// The report's column fields (all `None` for a report that does not read, which
    /// [`decode`](Self::decode) refuses).
    pub fn columns(&self) -> ReportColumns {
        match CrossingReport::from_json(self.report.get(), "the envelope's report") {
            Ok(r) => ReportColumns {
                t_exit_ns: Some(r.t_exit_ns),
                outcome: Some(r.outcome.name().to_owned()),
                complete: Some(r.complete),
                speed_mps: Some(r.speed_mps),
                usable: crate::statistic::usable_report(&r),
            },
            Err(_) => ReportColumns::default(),
        }
    }
}

/// The health summary's schema name.
pub const HEALTH_SCHEMA: &str = "driveby.fleet.health.v1";

/// One sensor node as the trailer's newest acquisition health saw it, with its frame rate
/// over the last two health messages.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NodeSummary {
    pub node: u8,
    /// `front`, `rear` or null (a node trailer.toml does not list).
    pub axle: Option<String>,
    pub frames: u64,
    /// Frames a second between the last two health messages; null with only one.
    pub rate_hz: Option<f64>,
    pub counter_gaps: u64,
    pub missing_samples: u64,
    pub silent: bool,
}

/// The newest GNSS fix recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GnssSummary {
    /// Trailer clock, ns.
    pub t_ns: u64,
    /// The fix as recorded (`/gnss/fix`).
    pub fix: serde_json::Value,
}

/// The uplink's own side.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct UplinkSummary {
    /// Stored reports not yet acknowledged, and acknowledged.
    pub reports_unsent: u64,
    pub reports_sent: u64,
    pub windows: crate::uplink::state::WindowCounts,
    /// When the hub last acknowledged a report (ms since 1970).
    pub last_ack_unix_ms: Option<i64>,
}

/// A trailer's health summary, sent every health interval on
/// `driveby.v1.<fleet>.<trailer>.health`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthEnvelope {
    /// Always [`HEALTH_SCHEMA`].
    pub schema: String,
    pub fleet: String,
    pub trailer: String,
    /// When the summary was made (the trailer's wall clock, ms since 1970).
    pub at_unix_ms: i64,
    /// The newest `/acquire/health` recorded (trailer clock, ns); null without recordings.
    pub acquire_t_ns: Option<u64>,
    pub nodes: Vec<NodeSummary>,
    /// Sample counter gaps of all nodes, CAN error frames and bus-off events, from the newest
    /// acquisition health.
    pub counter_gaps: Option<u64>,
    pub error_frames: Option<u64>,
    pub bus_off: Option<u64>,
    pub gnss: Option<GnssSummary>,
    pub uplink: UplinkSummary,
}

impl HealthEnvelope {
    /// Decodes a health message received on `subject`, which must name the same trailer.
    pub fn decode(subject: &str, payload: &[u8]) -> Result<Self, EnvelopeError> {
        let h: HealthEnvelope =
            serde_json::from_slice(payload).map_err(|e| EnvelopeError::Json(e.to_string()))?;
        if h.schema != HEALTH_SCHEMA {
            return Err(EnvelopeError::HealthSchema { found: h.schema });
        }
        let (fleet, trailer) = crate::subjects::parse_health_subject(subject)
            .ok_or_else(|| EnvelopeError::Subject(subject.to_owned()))?;
        if fleet != h.fleet || trailer != h.trailer {
            return Err(EnvelopeError::SubjectMismatch {
                fleet: h.fleet,
                trailer: h.trailer,
                subject: subject.to_owned(),
            });
        }
        Ok(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A report as a processor stored it before `schema_version` existed.
    const OLD: &str = include_str!("../../wire/tests/data/crossing-report-unversioned.json");

    fn message(report: &serde_json::Value, t_enter_ns: u64) -> (String, Vec<u8>) {
        let env = serde_json::json!({
            "schema": SCHEMA, "fleet": "f", "trailer": "t", "bridge_id": "demo-15m",
            "t_enter_ns": t_enter_ns, "source_row": 1, "report": report,
        });
        (
            crate::subjects::report_subject("f", "t"),
            serde_json::to_vec(&env).expect("json"),
        )
    }

    fn old() -> serde_json::Value {
        serde_json::from_str(OLD).expect("json")
    }

    fn entered(v: &serde_json::Value) -> u64 {
        v["t_enter_ns"].as_u64().expect("t_enter_ns")
    }

    #[test]
    fn an_unversioned_report_is_accepted_and_its_columns_read() {
        let v = old();
        let (subject, payload) = message(&v, entered(&v));
        let env = ReportEnvelope::decode(&subject, &payload).expect("accepted");
        let cols = env.columns();
        assert_eq!(cols.outcome.as_deref(), Some("complete"));
        assert_eq!(cols.complete, Some(true));
        assert_eq!(cols.t_exit_ns, v["t_exit_ns"].as_u64());
    }

    #[test]
    fn a_newer_or_foreign_report_is_refused_with_the_reason() {
        let mut v = old();
        v["schema_version"] = 9.into();
        let (subject, payload) = message(&v, entered(&v));
        let err = ReportEnvelope::decode(&subject, &payload).expect_err("newer");
        assert!(err.to_string().contains("schema_version 9"), "{err}");

        let v = old();
        let (subject, payload) = message(&v, entered(&v) + 1);
        let err = ReportEnvelope::decode(&subject, &payload).expect_err("another crossing");
        assert!(err.to_string().contains("not of demo-15m"), "{err}");

        let (subject, payload) = message(&serde_json::json!({"bridge_id": "demo-15m"}), 5);
        let err = ReportEnvelope::decode(&subject, &payload).expect_err("no report");
        assert!(err.to_string().contains("not a crossing report"), "{err}");
    }
}
