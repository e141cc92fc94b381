//! Subjects, the stream and message ids: the names the trailers, the servers and the workers
//! agree on. Subjects are versioned and carry the fleet and the trailer, so a server-side
//! permission `driveby.v1.<fleet>.<trailer>.>` keeps a trailer to its own subjects.

use std::time::Duration;

use async_nats::jetstream::stream::{self, StorageType};

/// The one stream every fleet subject is stored in.
pub const STREAM: &str = "DRIVEBY_REPORTS";
/// The subjects the stream holds.
pub const STREAM_SUBJECTS: &str = "driveby.v1.>";
/// Every trailer's crossing reports (what the ingest workers consume).
pub const ALL_REPORTS: &str = "driveby.v1.*.*.report";
/// How long the stream remembers message ids: a resend within this window of the first
/// publish is stored once. It must outlast the longest ack the uplink can lose (a report is
/// resent at the latest on the next round after a reconnect).
pub const DUPLICATE_WINDOW: Duration = Duration::from_secs(6 * 3600);

/// A fleet or trailer name usable as one subject token: ASCII letters, digits, `-` and `_`,
/// 1 to 64 characters (no `.`, wildcards or white space, which would change the subject).
pub fn valid_token(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 64
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// `driveby.v1.<fleet>.<trailer>.report`
pub fn report_subject(fleet: &str, trailer: &str) -> String {
    format!("driveby.v1.{fleet}.{trailer}.report")
}

/// The subjects a trailer may publish to (its server-side permission).
pub fn trailer_publish_permission(fleet: &str, trailer: &str) -> String {
    format!("driveby.v1.{fleet}.{trailer}.>")
}

/// `(fleet, trailer)` of a report subject, or `None` for any other subject.
pub fn parse_report_subject(subject: &str) -> Option<(&str, &str)> {
    let mut it = subject.split('.');
    match (
        it.next(),
        it.next(),
        it.next(),
        it.next(),
        it.next(),
        it.next(),
    ) {
        (Some("driveby"), Some("v1"), Some(fleet), Some(trailer), Some("report"), None)
            if valid_token(fleet) && valid_token(trailer) =>
        {
            Some((fleet, trailer))
        }
        _ => None,
    }
}

/// The `Nats-Msg-Id` of a crossing: its identity in the fleet (fleet, trailer, bridge, time the
/// front trailer axle entered the deck). `None` when the bridge id holds characters a header
/// value cannot carry.
pub fn msg_id(fleet: &str, trailer: &str, bridge_id: &str, t_enter_ns: u64) -> Option<String> {
    if bridge_id.is_empty() || bridge_id.chars().any(char::is_control) {
        return None;
    }
    Some(format!("{fleet}/{trailer}/{bridge_id}/{t_enter_ns}"))
}

/// The stream's configuration: file storage, `replicas` copies, the duplicate window.
pub fn stream_config(replicas: usize) -> stream::Config {
    stream::Config {
        name: STREAM.into(),
        subjects: vec![STREAM_SUBJECTS.into()],
        storage: StorageType::File,
        num_replicas: replicas,
        duplicate_window: DUPLICATE_WINDOW,
        ..Default::default()
    }
}
