//! The fuzz targets' bodies, one function per input format that crosses a boundary: the CAN
//! codec, candump logs, every MCAP reading path and the config files. The libFuzzer targets in
//! `fuzz_targets/` and the stable smoke test (`crates/driveby/tests/fuzz_smoke.rs`, which
//! includes this file) call the same functions, so the two cannot drift. Each function must
//! return for any input without panicking; errors are the expected outcome for most inputs.

use std::io::{Cursor, Write};
use std::path::PathBuf;
use std::sync::OnceLock;

use driveby_acquire::recover::recover;
use driveby_acquire::source::FrameSource;
use driveby_acquire::source::candump::CandumpSource;
use driveby_acquire::source::mcap_replay::McapSource;
use driveby_process::processor::Processor;
use driveby_process::recording::feed_bytes;
use driveby_wire::can::{CanFrame, TypedCodec};
use driveby_wire::config::ConfigFile;
use driveby_wire::config::{
    AcquireConfig, BridgesConfig, Iceoryx2Config, ProcessConfig, TrailerConfig,
};
use driveby_wire::ipc::CrossingReportJson;
use driveby_wire::mcap_read::{McapReader, ReadOptions};
use driveby_wire::report::CrossingReport;
use driveby_wire::topics::{self, CanFrameMsg, CanFramesMsg, Decode, Encode, TrailerAccelMsg};

/// A target's body.
pub type Target = fn(&[u8]);

/// Every target, by the name its libFuzzer binary has.
pub const TARGETS: &[(&str, Target)] = &[
    ("can_decode", can_decode),
    ("dbc_load", dbc_load),
    ("candump", candump),
    ("mcap_read", mcap_read),
    ("analyze_feed", analyze_feed),
    ("recover", recover_file),
    ("mcap_source", mcap_source),
    ("config", config),
    ("crossing_report", crossing_report),
    ("sample_messages", sample_messages),
    ("web_cookie", web_cookie),
    ("web_forms", web_forms),
    ("statistic_usable", statistic_usable),
    ("fleet_envelopes", fleet_envelopes),
];

/// Most frames a candump or MCAP source target reads of one input (inputs are small).
const MAX_EVENTS: usize = 100_000;

fn codec() -> Option<&'static TypedCodec> {
    static CODEC: OnceLock<Option<TypedCodec>> = OnceLock::new();
    CODEC
        .get_or_init(|| TypedCodec::from_dbc_str(driveby_wire::DRIVEBY_DBC).ok())
        .as_ref()
}

/// A scratch file for the targets whose entry point takes a path, one per process and name.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("driveby-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    dir.join(name)
}

fn write_scratch(name: &str, data: &[u8]) -> Option<PathBuf> {
    let path = scratch(name);
    let mut f = std::fs::File::create(&path).ok()?;
    f.write_all(data).ok()?;
    Some(path)
}

/// The CAN codec: id (4 bytes LE), flags (bit 0 extended, bit 1 FD), then the payload.
pub fn can_decode(data: &[u8]) {
    let Some(codec) = codec() else { return };
    if data.len() < 5 {
        return;
    }
    let id = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
    let (extended, fd) = (data[4] & 1 != 0, data[4] & 2 != 0);
    let payload = &data[5..];
    let _ = codec.decode(id, extended, payload);
    let _ = codec.database().decode(id, extended, payload);
    if let Ok(frame) = CanFrame::new(id, extended, fd, payload) {
        let _ = codec.decode(frame.id, frame.extended, frame.data());
    }
}

/// The DBC loader and typed codec on any DBC text (signals, attributes, value tables); a DBC
/// that loads then decodes one frame of every message, all bits clear and all bits set.
pub fn dbc_load(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let Ok(db) = driveby_wire::can::CanDatabase::from_dbc_str(&text) else {
        return;
    };
    let typed = TypedCodec::new(db.clone()).ok();
    for m in db.messages() {
        for byte in [0x00u8, 0xFF] {
            let payload = vec![byte; m.size];
            let _ = db.decode(m.id, m.extended, &payload);
            if let Some(codec) = &typed {
                let _ = codec.decode(m.id, m.extended, &payload);
            }
        }
    }
}

/// The candump parser through its public entry point, a log file.
pub fn candump(data: &[u8]) {
    let Some(path) = write_scratch("candump.log", data) else {
        return;
    };
    let Ok(mut src) = CandumpSource::open(&path) else {
        return;
    };
    for _ in 0..MAX_EVENTS {
        match src.next_event() {
            Ok(Some(_)) => {}
            Ok(None) | Err(_) => break,
        }
    }
}

/// The hardened MCAP layer, with the default and with a small record-length limit.
pub fn mcap_read(data: &[u8]) {
    for options in [
        ReadOptions::default(),
        ReadOptions::default().with_record_length_limit(4096),
    ] {
        if let Ok(reader) = McapReader::new(Cursor::new(data), "fuzz.mcap", options) {
            for _ in reader {}
        }
    }
}

/// `driveby analyze`'s feed, through to the end of the stream.
pub fn analyze_feed(data: &[u8]) {
    let bridges = BridgesConfig::default();
    let mut p = Processor::new(
        &bridges.bridges,
        &TrailerConfig::default(),
        &ProcessConfig::default(),
    );
    if feed_bytes(data, "fuzz.mcap", &mut p).is_ok() {
        p.finish();
        let _ = p.take_outputs();
    }
}

/// `driveby recover`, file to file.
pub fn recover_file(data: &[u8]) {
    let Some(input) = write_scratch("recover-in.mcap", data) else {
        return;
    };
    let _ = recover(&input, &scratch("recover-out.mcap"));
}

/// The daemon's `mcap:` source.
pub fn mcap_source(data: &[u8]) {
    let Some(path) = write_scratch("source.mcap", data) else {
        return;
    };
    let Ok(mut src) = McapSource::open(&path) else {
        return;
    };
    for _ in 0..MAX_EVENTS {
        match src.next_event() {
            Ok(Some(_)) => {}
            Ok(None) | Err(_) => break,
        }
    }
}

/// Every config loader on the same text.
pub fn config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = AcquireConfig::from_toml_str(text, "fuzz.toml");
    let _ = ProcessConfig::from_toml_str(text, "fuzz.toml");
    let _ = TrailerConfig::from_toml_str(text, "fuzz.toml");
    let _ = BridgesConfig::from_toml_str(text, "fuzz.toml");
    let _ = Iceoryx2Config::from_toml_str(text, "fuzz.toml");
    // The hub's roster (driveby fleet hub-config): one that reads always writes an account.
    if let Ok(roster) = driveby_fleet::hub::Roster::parse("fuzz.toml", text) {
        let account = roster.account_config();
        assert!(account.contains("jetstream"), "{account}");
    }
}

/// The sample topics' message decoders (protobuf and JSON). A protobuf message that decodes
/// must encode again, plainly and as counts on the DBC's scale, and decode to itself bit for
/// bit: the protobuf form keeps every value it read (a sample that is not a count on the scale
/// is written as a double).
pub fn sample_messages(data: &[u8]) {
    let _ = TrailerAccelMsg::decode(topics::JSON, data);
    let _ = CanFrameMsg::decode(topics::JSON, data);
    if let Ok(m) = TrailerAccelMsg::decode(topics::PROTOBUF, data) {
        let bits = |m: &TrailerAccelMsg| {
            let s: Vec<u64> = m.samples_mps2.iter().map(|x| x.to_bits()).collect();
            (m.t_ns, m.axle, m.node, m.seq, m.rate_hz.to_bits(), s)
        };
        let dbc = topics::Quantum {
            scale_mps2: 0.001,
            offset_mps2: 0.0,
        };
        for quantum in [None, Some(dbc)] {
            let mut again = Vec::new();
            let q = topics::QuantizedAccel { msg: &m, quantum };
            let encoded = q.encode(topics::TRAILER_ACCEL.format, &mut again);
            let back = TrailerAccelMsg::decode(topics::PROTOBUF, &again);
            assert!(
                encoded.is_ok() && back.as_ref().is_ok_and(|b| bits(b) == bits(&m)),
                "accel {m:?} re-encoded ({quantum:?}) reads back as {back:?}"
            );
        }
    }
    if let Ok(m) = CanFramesMsg::decode(topics::PROTOBUF, data) {
        let mut again = Vec::new();
        let encoded = m.encode(topics::CAN_FRAMES.format, &mut again);
        let back = CanFramesMsg::decode(topics::PROTOBUF, &again);
        // An empty batch encodes to nothing, which reads back as no frames.
        assert!(
            encoded.is_ok() && back.as_ref().is_ok_and(|b| *b == m),
            "frames {m:?} re-encoded read back as {back:?}"
        );
    }
}

/// The crossing report reader (results store rows, iceoryx2 payloads, uplink messages): a
/// report that reads writes again, reads back, and fits an iceoryx2 payload or is refused.
pub fn crossing_report(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(report) = CrossingReport::from_json(text, "fuzz.json") else {
        return;
    };
    let again = report.to_json().expect("a report that reads writes");
    let back = CrossingReport::from_json(&again, "again").expect("a written report reads");
    assert_eq!(back.schema_version, report.schema_version);
    if let Ok(payload) = CrossingReportJson::from_report(&report) {
        let _ = payload.report("payload").expect("a payload reads back");
    }
}

/// The fleet statistic's reader of a stored report (driveby_fleet::statistic::usable, fed the
/// JSON PostgreSQL holds): it returns for any text, and what it accepts is finite with a
/// positive speed, the figures the permutation test divides and sorts by.
pub fn statistic_usable(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Some((kind, u)) = driveby_fleet::statistic::usable(text) {
        // Only a complete report without quality flags, read the same by serde_json itself.
        let r: serde_json::Value = serde_json::from_str(text).expect("usable read it as JSON");
        assert_eq!(
            r["complete"],
            serde_json::Value::Bool(true),
            "incomplete report used"
        );
        assert_eq!(
            r["quality"]["flags"],
            serde_json::json!([]),
            "flagged report used"
        );
        assert_eq!(r["damping"]["kind"].as_str(), Some(kind.as_str()));
        assert_eq!(r["damping"]["value"].as_f64(), Some(u.value));
        assert!(
            u.value.is_finite() && u.expected_fall.is_finite(),
            "usable accepted non-finite figures {u:?}"
        );
        assert!(
            u.speed_mps.is_finite() && u.speed_mps > 0.0,
            "usable accepted speed {}",
            u.speed_mps
        );
    }
}

/// The dashboard's cookie reader (driveby_web::auth::cookie_in) on one Cookie header's text;
/// the input is a cookie name, a NUL byte and the header (no NUL: the session cookie's name).
/// A value it returns is one the header gives that name (`name=value` is in it, without `;`).
pub fn web_cookie(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (name, header) = text
        .split_once('\0')
        .unwrap_or((driveby_web::auth::SESSION_COOKIE, text));
    if let Some(v) = driveby_web::auth::cookie_in(header, name) {
        assert!(!v.contains(';'), "value {v:?} runs past its pair");
        assert!(
            header.contains(&format!("{name}={v}")),
            "{name}={v} is not in {header:?}"
        );
        if driveby_web::auth::token_shaped(v) {
            assert!(v.len() == 64 && v.bytes().all(|b| b.is_ascii_hexdigit()));
        }
    }
}

/// The dashboard's form reader (driveby_web::forms::parse) on a POST body, into each form it
/// takes (login, logout's CSRF token, an acknowledgement, a new account): it returns for any
/// bytes, a refusal names the form's path, and a body without a `csrf` key gives no token.
pub fn web_forms(data: &[u8]) {
    use driveby_web::auth::{CsrfForm, LoginForm};
    use driveby_web::forms::parse;
    use driveby_web::pages::{admin::UserForm, alarms::AckForm};
    let named = |path: &str, r: Result<(), driveby_web::WebError>| {
        if let Err(e) = r {
            assert!(e.to_string().contains(path), "{e} does not name {path}");
        }
    };
    named("/login", parse::<LoginForm>("/login", data).map(drop));
    named(
        "/alarms/1/ack",
        parse::<AckForm>("/alarms/1/ack", data).map(drop),
    );
    named(
        "/admin/users",
        parse::<UserForm>("/admin/users", data).map(drop),
    );
    match parse::<CsrfForm>("/logout", data) {
        // The key may be percent-encoded (`%63srf`), so only a body with neither is checked.
        Ok(f) => assert!(
            f.csrf.is_empty() || data.windows(4).any(|w| w == b"csrf") || data.contains(&b'%'),
            "a CSRF token from a body that names none"
        ),
        Err(e) => assert!(
            e.to_string().contains("/logout"),
            "{e} does not name /logout"
        ),
    }
}

/// The back office's readers of what trailers publish (driveby_fleet::envelope): a crossing
/// report envelope and a health summary, each with the subject it arrived on. The input is the
/// subject, a newline and the payload. What decodes speaks for the trailer its subject names,
/// and a report envelope's report is one of that bridge and entry time; a decoded health
/// summary encodes again and decodes to itself.
pub fn fleet_envelopes(data: &[u8]) {
    use driveby_fleet::envelope::{HealthEnvelope, ReportEnvelope};
    use driveby_fleet::subjects::{parse_health_subject, parse_report_subject};
    let Some(split) = data.iter().position(|&b| b == b'\n') else {
        return;
    };
    let Ok(subject) = std::str::from_utf8(&data[..split]) else {
        return;
    };
    let payload = &data[split + 1..];
    if let Ok(env) = ReportEnvelope::decode(subject, payload) {
        let named = parse_report_subject(subject);
        assert_eq!(
            named,
            Some((env.fleet.as_str(), env.trailer.as_str())),
            "report envelope of {}/{} accepted on {subject:?}",
            env.fleet,
            env.trailer
        );
        let report = CrossingReport::from_json(env.report.get(), "fuzz")
            .expect("a decoded envelope's report reads");
        assert_eq!(
            (report.bridge_id.as_str(), report.t_enter_ns),
            (env.bridge_id.as_str(), env.t_enter_ns),
            "the envelope's identity is not its report's"
        );
    }
    if let Ok(h) = HealthEnvelope::decode(subject, payload) {
        assert_eq!(
            parse_health_subject(subject),
            Some((h.fleet.as_str(), h.trailer.as_str())),
            "health of {}/{} accepted on {subject:?}",
            h.fleet,
            h.trailer
        );
        let again = serde_json::to_vec(&h).expect("a health summary encodes");
        let back = HealthEnvelope::decode(subject, &again);
        assert!(
            back.as_ref().is_ok_and(|b| *b == h),
            "health {h:?} re-encoded reads back as {back:?}"
        );
    }
}
