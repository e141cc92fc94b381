//! Subjects, the stream, message ids and the raw-window buckets: the names the trailers, the
//! servers and the workers agree on. Subjects are versioned and carry the fleet and the
//! trailer, so a server-side permission `driveby.v1.<fleet>.<trailer>.>` keeps a trailer to its
//! own subjects; each trailer's raw windows go to an object-store bucket of its own, named so
//! that no other (fleet, trailer) pair maps to it ([`trailer_permissions`] lists what a
//! trailer's account may publish).

use std::time::Duration;

use async_nats::jetstream::stream::{self, StorageType};

/// The one stream every fleet subject is stored in.
pub const STREAM: &str = "DRIVEBY_REPORTS";
/// The subjects the stream holds.
pub const STREAM_SUBJECTS: &str = "driveby.v1.>";
/// Every trailer's crossing reports (what the ingest workers consume).
pub const ALL_REPORTS: &str = "driveby.v1.*.*.report";
/// Every trailer's health summaries (what the ingest workers' health consumer reads).
pub const ALL_HEALTH: &str = "driveby.v1.*.*.health";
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

/// `driveby.v1.<fleet>.<trailer>.health`
pub fn health_subject(fleet: &str, trailer: &str) -> String {
    format!("driveby.v1.{fleet}.{trailer}.health")
}

/// The subjects a trailer may publish to (its server-side permission).
pub fn trailer_publish_permission(fleet: &str, trailer: &str) -> String {
    format!("driveby.v1.{fleet}.{trailer}.>")
}

/// The object-store bucket of a trailer's raw windows: `driveby-windows-<n>-<fleet>-<trailer>`
/// with `n` the fleet name's length, so that the split between fleet and trailer (both may
/// hold `-`) is unambiguous and no two trailers share a bucket.
pub fn window_bucket(fleet: &str, trailer: &str) -> String {
    format!("driveby-windows-{}-{fleet}-{trailer}", fleet.len())
}

/// The object name of a crossing's raw window in its trailer's bucket.
pub fn window_object(bridge_id: &str, t_enter_ns: u64) -> String {
    format!("{bridge_id}/{t_enter_ns}.mcap")
}

/// Everything a trailer's account may publish: its own subjects, and the object-store and
/// JetStream API subjects of its own window bucket (create it, look it up, read an object's
/// info, write chunks and metadata, purge the chunks an overwritten object leaves).
pub fn trailer_permissions(fleet: &str, trailer: &str) -> Vec<String> {
    let b = window_bucket(fleet, trailer);
    vec![
        trailer_publish_permission(fleet, trailer),
        format!("$O.{b}.>"),
        format!("$JS.API.STREAM.CREATE.OBJ_{b}"),
        format!("$JS.API.STREAM.INFO.OBJ_{b}"),
        format!("$JS.API.STREAM.MSG.GET.OBJ_{b}"),
        format!("$JS.API.DIRECT.GET.OBJ_{b}.>"),
        format!("$JS.API.STREAM.PURGE.OBJ_{b}"),
    ]
}

/// What a reader of a trailer's window bucket may publish (the dashboard's MCAP downloads): look
/// the bucket up, read an object's info and read its chunks through an ordered consumer (create
/// it, answer its flow control), and nothing that writes, purges or deletes.
pub fn window_read_permissions(fleet: &str, trailer: &str) -> Vec<String> {
    let s = format!("OBJ_{}", window_bucket(fleet, trailer));
    vec![
        format!("$JS.API.STREAM.INFO.{s}"),
        format!("$JS.API.DIRECT.GET.{s}.>"),
        format!("$JS.API.CONSUMER.CREATE.{s}"),
        format!("$JS.FC.{s}.>"),
    ]
}

/// What an ingest worker may publish: make and look up the stream and its durable consumers,
/// fetch from them and acknowledge. Nothing under `driveby.v1.>`, so a worker's credentials
/// cannot forge a trailer's report.
pub fn ingest_permissions() -> Vec<String> {
    vec![
        format!("$JS.API.STREAM.INFO.{STREAM}"),
        format!("$JS.API.STREAM.CREATE.{STREAM}"),
        format!("$JS.API.CONSUMER.INFO.{STREAM}.*"),
        format!("$JS.API.CONSUMER.CREATE.{STREAM}.>"),
        format!("$JS.API.CONSUMER.MSG.NEXT.{STREAM}.*"),
        format!("$JS.ACK.{STREAM}.>"),
    ]
}

/// What a back-office user (ingest worker, dashboard) may subscribe to: the replies to its
/// requests and JetStream publishes (the client's default `_INBOX.` prefix).
pub const REPLY_SUBSCRIBE: &str = "_INBOX.>";

/// A trailer's own reply subjects' prefix: its uplink asks for replies there
/// (crate::connect), and it may subscribe only below it ([`trailer_reply_subscribe`]), so that
/// no trailer can read another's acknowledgements and API replies.
pub fn trailer_inbox(fleet: &str, trailer: &str) -> String {
    format!("_INBOX.{fleet}.{trailer}")
}

/// What a trailer may subscribe to: its own replies.
pub fn trailer_reply_subscribe(fleet: &str, trailer: &str) -> String {
    format!("{}.>", trailer_inbox(fleet, trailer))
}

/// `(fleet, trailer)` of a report subject, or `None` for any other subject.
pub fn parse_report_subject(subject: &str) -> Option<(&str, &str)> {
    parse_trailer_subject(subject, "report")
}

/// `(fleet, trailer)` of a health subject, or `None` for any other subject.
pub fn parse_health_subject(subject: &str) -> Option<(&str, &str)> {
    parse_trailer_subject(subject, "health")
}

fn parse_trailer_subject<'a>(subject: &'a str, kind: &str) -> Option<(&'a str, &'a str)> {
    let mut it = subject.split('.');
    match (
        it.next(),
        it.next(),
        it.next(),
        it.next(),
        it.next(),
        it.next(),
    ) {
        (Some("driveby"), Some("v1"), Some(fleet), Some(trailer), Some(k), None)
            if k == kind && valid_token(fleet) && valid_token(trailer) =>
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_buckets_of_different_trailers_differ_even_when_the_names_would_join_alike() {
        // "a-b" + "c" and "a" + "b-c" would both join to "a-b-c".
        assert_ne!(window_bucket("a-b", "c"), window_bucket("a", "b-c"));
        assert_eq!(window_bucket("acme", "t1"), "driveby-windows-4-acme-t1");
    }

    #[test]
    fn subjects_parse_back_by_kind() {
        assert_eq!(
            parse_health_subject(&health_subject("f", "t")),
            Some(("f", "t"))
        );
        assert_eq!(parse_report_subject(&health_subject("f", "t")), None);
        assert_eq!(parse_health_subject(&report_subject("f", "t")), None);
    }
}
