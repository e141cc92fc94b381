//! The message a trailer publishes for one stored crossing: the processor's stored report as
//! it is, with the identity fields the back office keys on.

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
    /// The stored `report_json` (a `driveby_process::report::CrossingReport`), byte for byte.
    pub report: Box<serde_json::value::RawValue>,
}

/// The report's fields the fleet's table keeps in columns of their own.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct ReportColumns {
    pub t_exit_ns: Option<u64>,
    pub outcome: Option<String>,
    pub complete: Option<bool>,
    pub speed_mps: Option<f64>,
}

/// Why a message is not a report the back office can store.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvelopeError {
    #[error("not a JSON report envelope: {0}")]
    Json(String),
    #[error("schema {found:?}, expected {SCHEMA:?}")]
    Schema { found: String },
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
        if !env.report.get().starts_with('{') {
            return Err(EnvelopeError::Json("report is not a JSON object".into()));
        }
        Ok(env)
    }

    /// The report's column fields (absent or mistyped ones are `None`).
    pub fn columns(&self) -> ReportColumns {
        #[derive(Deserialize)]
        struct Loose {
            t_exit_ns: Option<serde_json::Value>,
            outcome: Option<serde_json::Value>,
            complete: Option<serde_json::Value>,
            speed_mps: Option<serde_json::Value>,
        }
        let Ok(l) = serde_json::from_str::<Loose>(self.report.get()) else {
            return ReportColumns::default();
        };
        ReportColumns {
            t_exit_ns: l.t_exit_ns.and_then(|v| v.as_u64()),
            outcome: l.outcome.and_then(|v| v.as_str().map(str::to_owned)),
            complete: l.complete.and_then(|v| v.as_bool()),
            speed_mps: l.speed_mps.and_then(|v| v.as_f64()),
        }
    }
}
