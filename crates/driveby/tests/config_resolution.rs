//! `driveby analyze --config` and `driveby process --config` read one process.toml the same
//! way: the bridges and trailer files it names, relative to its own folder, not to the working
//! directory and not the built-in ones.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("driveby-config-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("site")).expect("scratch dir");
    d
}

/// A process.toml in `dir` naming `site/bridges-a.toml` and `site/trailer.toml`, with the
/// shipped settings otherwise; the bridges file holds the shipped bridge renamed `site-a-15m`.
fn site_config(dir: &Path) -> PathBuf {
    let fw = repo().join("firmware-config");
    let shipped = std::fs::read_to_string(fw.join("process.toml")).expect("process.toml");
    let mut text = String::new();
    for line in shipped.lines() {
        let line = match line.split_once(" = ").map(|(k, _)| k) {
            Some("bridges") => "bridges = \"site/bridges-a.toml\"".to_string(),
            Some("trailer") => "trailer = \"site/trailer.toml\"".to_string(),
            Some("iceoryx2") => "iceoryx2 = \"site/iceoryx2.toml\"".to_string(),
            Some("path") => "path = \"results.sqlite\"".to_string(),
            _ => line.to_string(),
        };
        text.push_str(&line);
        text.push('\n');
    }
    assert!(text.contains("site/bridges-a.toml") && text.contains("site/trailer.toml"));
    let config = dir.join("process.toml");
    std::fs::write(&config, text).expect("write process.toml");
    std::fs::copy(fw.join("trailer.toml"), dir.join("site/trailer.toml")).expect("trailer");
    std::fs::copy(fw.join("iceoryx2.toml"), dir.join("site/iceoryx2.toml")).expect("iceoryx2");
    let bridges = std::fs::read_to_string(fw.join("bridges.toml")).expect("bridges.toml");
    let renamed = bridges.replace("id = \"demo-15m\"", "id = \"site-a-15m\"");
    assert_ne!(renamed, bridges, "the bridge was renamed");
    std::fs::write(dir.join("site/bridges-a.toml"), renamed).expect("write bridges");
    config
}

/// Runs driveby with `args` from the filesystem root, so no path resolves by accident against
/// the working directory; returns (status, stdout, stderr).
fn driveby(args: &[&std::ffi::OsStr]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_driveby"))
        .args(args)
        .current_dir("/")
        .env("RUST_LOG", "warn")
        .output()
        .expect("run driveby");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn bridge_ids(json_lines: &str) -> Vec<String> {
    json_lines
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .map(|v| v["bridge_id"].as_str().unwrap_or_default().to_string())
        .collect()
}

#[test]
fn analyze_reads_the_bridges_file_process_toml_names_relative_to_it() {
    let dir = scratch("analyze");
    let config = site_config(&dir);
    let rec = repo().join("replay/d2-v20-A.mcap");
    let (status, out, err) = driveby(&[
        "analyze".as_ref(),
        "--json".as_ref(),
        "--config".as_ref(),
        config.as_os_str(),
        rec.as_os_str(),
    ]);
    assert_eq!(status, Some(0), "{err}");
    let ids = bridge_ids(&out);
    assert!(!ids.is_empty(), "crossings found: {out} {err}");
    assert!(ids.iter().all(|id| id == "site-a-15m"), "{ids:?}");
    // Without the config: the built-in bridge.
    let (status, out, err) = driveby(&["analyze".as_ref(), "--json".as_ref(), rec.as_os_str()]);
    assert_eq!(status, Some(0), "{err}");
    let ids = bridge_ids(&out);
    assert!(
        !ids.is_empty() && ids.iter().all(|id| id == "demo-15m"),
        "{ids:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn process_and_analyze_refuse_the_same_named_bridges_file_the_same_way() {
    let dir = scratch("both");
    let config = site_config(&dir);
    // The named file (not the built-in one) gets a hand-set band holding the trailer's wheel
    // hop (8.85 Hz): both commands must read it to refuse it.
    let site = dir.join("site/bridges-a.toml");
    let text = std::fs::read_to_string(&site).expect("read");
    let banded = text.replacen("[[bridge]]\n", "[[bridge]]\nband_hz = [4.0, 9.0]\n", 1);
    assert_ne!(banded, text);
    std::fs::write(&site, banded).expect("write");
    let rec = repo().join("replay/d2-v20-A.mcap");
    let analyze = driveby(&[
        "analyze".as_ref(),
        "--config".as_ref(),
        config.as_os_str(),
        rec.as_os_str(),
    ]);
    let process = driveby(&[
        "process".as_ref(),
        "--log-format".as_ref(),
        "json".as_ref(),
        "--config".as_ref(),
        config.as_os_str(),
    ]);
    for (what, (status, out, err)) in [("analyze", &analyze), ("process", &process)] {
        assert_eq!(*status, Some(78), "{what}: {out} {err}");
        let last = err.lines().last().unwrap_or_default();
        assert!(
            last.starts_with("error: ") && last.contains("wheel_hop_hz"),
            "{what}: {err}"
        );
        assert!(out.is_empty(), "{what}: nothing analysed: {out}");
    }
    assert_eq!(
        analyze.2.lines().last(),
        process.2.lines().last(),
        "the same reason"
    );
    assert!(
        !dir.join("results.sqlite").exists(),
        "refused before the store is opened"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
