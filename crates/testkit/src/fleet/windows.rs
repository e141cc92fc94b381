//! A raw-window excerpt checked independently of the Rust reader and writer: the python `mcap`
//! package reads it and the recording it was cut from (`python/read_window.py`, with the
//! interpreter of `DRIVEBY_PYTHON`, see tests/setup.sh), and what every excerpt must be is
//! asserted here.

use std::path::Path;
use std::process::Command;

use driveby_fleet::uplink::window::window_of;
use driveby_wire::report::CrossingReport;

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
