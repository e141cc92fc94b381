//! A raw-window excerpt checked independently of the Rust reader and writer: the python `mcap`
//! package reads it and the recording it was cut from (`python/read_window.py`, with the
//! interpreter of `DRIVEBY_PYTHON`, see tests/setup.sh), and what every excerpt must be is
//! asserted here; and the window read back from its trailer's bucket as the back office reads
//! it.

use std::path::Path;
use std::process::Command;

use driveby_fleet::subjects::{window_bucket, window_object};
use driveby_fleet::uplink::window::window_of;
use driveby_wire::report::CrossingReport;
use tokio::io::AsyncReadExt;

use super::FLEET;

/// The raw window of `trailer`'s crossing `(bridge_id, t_enter_ns)`, read from the trailer's
/// bucket by the crossing's identity.
pub async fn fetch_window(
    js: &async_nats::jetstream::Context,
    trailer: &str,
    bridge_id: &str,
    t_enter_ns: u64,
) -> Vec<u8> {
    let bucket = js
        .get_object_store(window_bucket(FLEET, trailer))
        .await
        .expect("the trailer's bucket");
    let mut object = bucket
        .get(window_object(bridge_id, t_enter_ns))
        .await
        .expect("the window by crossing identity");
    let mut bytes = Vec::new();
    object.read_to_end(&mut bytes).await.expect("read window");
    bytes
}

/// Reads `excerpt`, cut for `report` from `recording`, with python `mcap` and asserts: the
/// excerpt holds both axles' `/trailer/accel`, `/vehicle/speed`, `/gnss/fix` and the report
/// itself once (its schema named), and of the recording exactly the messages logged within
/// the report's window, byte for byte. Returns the script's JSON (counts per topic, time
/// range, messages outside the window in the recording) for further checks.
pub fn check_excerpt(
    excerpt: &Path,
    recording: &Path,
    report: &CrossingReport,
) -> serde_json::Value {
    let (start, end) = window_of(report);
    let python = std::env::var("DRIVEBY_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("python/read_window.py"))
        .arg(excerpt)
        .arg(recording)
        .arg(start.to_string())
        .arg(end.to_string())
        .output()
        .expect("python (set DRIVEBY_PYTHON, see tests/setup.sh)");
    assert!(
        out.status.success(),
        "read_window.py: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let counts = v["counts"].as_object().expect("counts");
    let mut topics: Vec<&str> = counts.keys().map(String::as_str).collect();
    topics.sort_unstable();
    assert_eq!(
        topics,
        [
            "/crossing/report",
            "/gnss/fix",
            "/trailer/accel",
            "/vehicle/speed"
        ],
        "{v}"
    );
    assert_eq!(
        v["axles"].as_array().map(Vec::len),
        Some(2),
        "both axles: {v}"
    );
    assert_eq!(counts["/crossing/report"], 1);
    assert_eq!(v["report"]["bridge_id"], report.bridge_id.as_str());
    assert_eq!(v["report"]["t_enter_ns"], report.t_enter_ns);
    assert_eq!(v["schemas"]["/crossing/report"], "driveby.CrossingReport");
    // Exactly the window: every recorded message of it, byte for byte, and nothing outside.
    assert_eq!(v["same_messages"], true, "{v}");
    assert!(v["t_min"].as_u64().expect("t_min") >= start, "{v}");
    assert!(v["t_max"].as_u64().expect("t_max") <= end, "{v}");
    v
}
