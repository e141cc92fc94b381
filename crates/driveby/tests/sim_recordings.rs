//! `driveby acquire --source sim:... --record DIR` records whole crossings: the simulator runs on
//! past the bridge long enough for the processor's window, so `driveby analyze` on the
//! recording reports every crossing complete, the last one included; and `analyze --db` run
//! twice on the same recording stores each crossing once.

use std::path::{Path, PathBuf};
use std::process::Command;

fn driveby(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_driveby"))
        .args(args)
        .output()
        .expect("the driveby binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("driveby-sim-rec-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn recordings(dir: &Path) -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .expect("recording dir")
        .filter_map(|e| e.ok())
        .map(|e| e.path().display().to_string())
        .filter(|p| p.ends_with(".mcap"))
        .collect();
    files.sort();
    files
}

/// Records `scenario` into `dir`; returns the files.
fn record(scenario: &str, dir: &Path) -> Vec<String> {
    let source = format!("sim:{scenario}");
    let rec = dir.display().to_string();
    let (ok, _, err) = driveby(&[
        "acquire", "--source", &source, "--record", &rec, "--no-ipc", "--log", "json",
    ]);
    assert!(ok, "acquire failed: {err}");
    let files = recordings(dir);
    assert!(!files.is_empty(), "no recording in {rec}");
    files
}

/// Records `scenario` and returns `analyze --json`'s reports.
fn record_and_analyze(scenario: &str) -> Vec<serde_json::Value> {
    let dir = scratch(scenario);
    let files = record(scenario, &dir);
    let mut args = vec!["analyze", "--json"];
    args.extend(files.iter().map(String::as_str));
    let (ok, out, err) = driveby(&args);
    assert!(ok, "analyze failed: {err}");
    let reports: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    reports
}

fn assert_complete(reports: &[serde_json::Value], n: usize) {
    assert_eq!(reports.len(), n, "{reports:?}");
    for (i, r) in reports.iter().enumerate() {
        assert_eq!(r["outcome"], "complete", "crossing {i}: {}", r["outcome"]);
        assert_eq!(r["complete"], true, "crossing {i}");
        let samples = r["samples"].as_u64().unwrap_or(0);
        // The window is the deck (15 m) plus the axle spacing at about 20 m/s, with margins.
        assert!(samples > 500, "crossing {i}: {samples} samples");
        assert!(
            r["peak_psd"].as_f64().is_some(),
            "crossing {i} has indicators"
        );
    }
}

#[test]
fn sim_default_records_a_complete_crossing() {
    assert_complete(&record_and_analyze("default"), 1);
}

#[test]
fn sim_route_records_three_complete_crossings() {
    assert_complete(&record_and_analyze("route"), 3);
}

#[test]
fn analyze_twice_into_one_database_stores_each_crossing_once() {
    let dir = scratch("db-twice");
    let files = record("route", &dir.join("rec"));
    let db = dir.join("results.sqlite").display().to_string();
    for _ in 0..2 {
        let mut args = vec!["analyze", "--json", "--db", &db];
        args.extend(files.iter().map(String::as_str));
        let (ok, out, err) = driveby(&args);
        assert!(ok, "analyze failed: {err}");
        assert_eq!(out.lines().count(), 3, "three crossings reported each time");
    }
    let store = driveby_process::store::Store::open(&db).expect("open the results store");
    assert_eq!(store.count().expect("count"), 3, "stored once each");
    let _ = std::fs::remove_dir_all(&dir);
}
