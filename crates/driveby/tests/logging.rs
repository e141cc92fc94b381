//! The one logging setup, through the real binary: every long-running command takes
//! `--log-format` (with `--log` as a hidden alias), logs go to standard error and never to
//! standard output, JSON lines carry the event's fields at the top level, and `auto` picks the
//! journal only when standard error is the stream `JOURNAL_STREAM` names (systemd.exec(5)).

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde_json::Value;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("driveby-logging-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A short candump log: the first `n` frames of the fuzz seed.
fn candump(dir: &Path, n: usize) -> PathBuf {
    let seed = std::fs::read_to_string(repo().join("fuzz/seeds/candump/replay-frames.log"))
        .expect("the candump seed");
    let lines: Vec<&str> = seed
        .lines()
        .filter(|l| !l.trim().is_empty())
        .take(n)
        .collect();
    assert_eq!(lines.len(), n, "the seed has {n} frames");
    let path = dir.join("frames.log");
    std::fs::write(&path, lines.join("\n") + "\n").expect("write candump");
    path
}

/// `driveby acquire` on the candump log with `log_args`, standard error into `err_file`;
/// returns (exit status, stdout, stderr).
fn acquire(
    log: &Path,
    log_args: &[&str],
    env: &[(&str, String)],
    err_file: &Path,
) -> (Option<i32>, String, String) {
    let err = std::fs::File::create(err_file).expect("stderr file");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_driveby"));
    cmd.args(["acquire", "--no-ipc", "--source"])
        .arg(format!("candump:{}", log.display()))
        .args(log_args)
        .env_remove("JOURNAL_STREAM")
        .env_remove("INVOCATION_ID")
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(Stdio::from(err));
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("run driveby acquire");
    let stderr = std::fs::read_to_string(err_file).expect("read stderr");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr,
    )
}

fn json_lines(text: &str) -> Vec<Value> {
    text.lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .collect()
}

#[test]
fn json_logs_go_to_stderr_with_fields_at_the_top_level_under_either_flag_name() {
    let dir = scratch("json");
    let log = candump(&dir, 25);
    for flag in ["--log-format", "--log"] {
        let (status, stdout, stderr) = acquire(&log, &[flag, "json"], &[], &dir.join("err"));
        assert_eq!(status, Some(0), "{flag}: {stderr}");
        assert!(stdout.is_empty(), "{flag}: nothing on stdout: {stdout:?}");
        let lines = json_lines(&stderr);
        assert_eq!(
            lines.len(),
            stderr.lines().count(),
            "{flag}: every stderr line is JSON: {stderr}"
        );
        assert!(
            lines.iter().any(|v| v["message"] == "acquiring"),
            "{flag}: {stderr}"
        );
        let finished = lines
            .iter()
            .find(|v| v["message"] == "acquisition finished")
            .unwrap_or_else(|| panic!("{flag}: no final line: {stderr}"));
        assert_eq!(
            finished["frames"], 25,
            "{flag}: the file's frames: {finished}"
        );
        assert_eq!(finished["level"], "INFO");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn auto_chooses_the_journal_only_when_stderr_is_the_stream_journal_stream_names() {
    let dir = scratch("auto");
    let log = candump(&dir, 5);
    let err_file = dir.join("err");
    std::fs::write(&err_file, "").expect("create");
    let meta = std::fs::metadata(&err_file).expect("stat");
    let this_stream = format!("{}:{}", meta.dev(), meta.ino());
    // File::create truncates in place: the same inode the child writes to.
    let (status, _, stderr) = acquire(
        &log,
        &[],
        &[("JOURNAL_STREAM", this_stream.clone())],
        &err_file,
    );
    assert_eq!(status, Some(0), "{stderr}");
    assert_eq!(
        std::fs::metadata(&err_file).expect("stat").ino(),
        meta.ino(),
        "the stderr file kept its inode"
    );
    let journal_socket = Path::new("/run/systemd/journal/socket").exists();
    let lines = json_lines(&stderr);
    if journal_socket {
        // The events went to the journal, not to standard error.
        assert!(
            !lines.iter().any(|v| v["message"] == "acquiring"),
            "JOURNAL_STREAM {this_stream}: {stderr}"
        );
    } else {
        // The journal was chosen, found absent, and JSON on stderr took its place.
        assert!(
            lines.iter().any(|v| v["message"]
                .as_str()
                .is_some_and(|m| m.contains("no journald socket"))),
            "JOURNAL_STREAM {this_stream} names stderr: the journal is tried: {stderr}"
        );
        assert!(
            lines.iter().any(|v| v["message"] == "acquiring"),
            "{stderr}"
        );
    }
    // Inherited by a process whose stderr is elsewhere, or systemd's other variable alone:
    // not the journal. Stderr is a file, not a terminal: JSON.
    for env in [
        vec![(
            "JOURNAL_STREAM",
            format!("{}:{}", meta.dev(), meta.ino() + 1),
        )],
        vec![(
            "INVOCATION_ID",
            "0123456789abcdef0123456789abcdef".to_string(),
        )],
    ] {
        let (status, _, stderr) = acquire(&log, &["--log-format", "auto"], &env, &err_file);
        assert_eq!(status, Some(0), "{env:?}: {stderr}");
        let lines = json_lines(&stderr);
        assert!(
            lines.iter().any(|v| v["message"] == "acquiring"),
            "{env:?}: JSON on stderr: {stderr}"
        );
        assert!(!stderr.contains("journald"), "{env:?}: {stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn text_logs_are_lines_on_stderr() {
    let dir = scratch("text");
    let log = candump(&dir, 5);
    let (status, stdout, stderr) = acquire(&log, &["--log-format", "text"], &[], &dir.join("err"));
    assert_eq!(status, Some(0), "{stderr}");
    assert!(stdout.is_empty(), "{stdout:?}");
    assert!(json_lines(&stderr).is_empty(), "not JSON: {stderr}");
    assert!(
        stderr
            .lines()
            .any(|l| l.contains("INFO") && l.contains("acquisition finished")),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_long_running_command_takes_the_same_log_flag() {
    let mut commands = vec![vec!["acquire"], vec!["process"], vec!["replay"]];
    if cfg!(feature = "uplink") {
        commands.push(vec!["uplink"]);
    }
    if cfg!(feature = "fleet") {
        commands.push(vec!["fleet", "ingest"]);
    }
    for cmd in commands {
        let out = Command::new(env!("CARGO_BIN_EXE_driveby"))
            .args(&cmd)
            .arg("--help")
            .output()
            .expect("run --help");
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{cmd:?} --help");
        assert!(
            help.contains("--log-format <LOG_FORMAT>"),
            "{cmd:?}: {help}"
        );
        assert!(
            !help.contains("--log <"),
            "{cmd:?}: the old name stays hidden: {help}"
        );
    }
}
