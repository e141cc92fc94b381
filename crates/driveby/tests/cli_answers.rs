//! What the built `driveby` binary answers a new user: the documented exit statuses, one clear
//! line naming the file for input it cannot use, and quiet ends when its reader closes the pipe.
//!
//! Inputs are made here from first principles: a 0-byte file, a text file, and a valid MCAP
//! file (written byte by byte after the MCAP specification, so not by the code under test)
//! whose only channel is a topic driveby does not know.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn driveby() -> Command {
    Command::new(env!("CARGO_BIN_EXE_driveby"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A scratch folder for this test binary and `tag`.
fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("driveby-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

fn run(cmd: &mut Command) -> (Option<i32>, String, String) {
    let Output {
        status,
        stdout,
        stderr,
    } = cmd.output().expect("driveby runs");
    (
        status.code(),
        String::from_utf8_lossy(&stdout).into_owned(),
        String::from_utf8_lossy(&stderr).into_owned(),
    )
}

/// Asserts a failure with `code` whose standard error is one line that names `file`.
fn assert_one_line_error(what: &str, got: (Option<i32>, String, String), code: i32, file: &Path) {
    let (status, stdout, stderr) = got;
    assert_eq!(
        status,
        Some(code),
        "{what}: stdout {stdout:?} stderr {stderr:?}"
    );
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{what}: one line on stderr, got {stderr:?}");
    assert!(lines[0].starts_with("error: "), "{what}: {stderr:?}");
    assert!(
        lines[0].contains(&file.display().to_string()),
        "{what}: the error names {}: {stderr:?}",
        file.display()
    );
    assert!(!stderr.contains("panicked"), "{what}: {stderr:?}");
}

/// One MCAP record: opcode, little-endian u64 length, content.
fn record(out: &mut Vec<u8>, op: u8, content: &[u8]) {
    out.push(op);
    out.extend_from_slice(&(content.len() as u64).to_le_bytes());
    out.extend_from_slice(content);
}

fn string(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

/// A valid, unchunked MCAP file with `messages` JSON messages on the one topic `topic`.
fn mcap_with_topic(topic: &str, messages: u32) -> Vec<u8> {
    const MAGIC: &[u8] = b"\x89MCAP0\r\n";
    let mut f = MAGIC.to_vec();
    let mut header = Vec::new();
    string(&mut header, "");
    string(&mut header, "hand-written test file");
    record(&mut f, 0x01, &header);
    let mut schema = Vec::new();
    schema.extend_from_slice(&1u16.to_le_bytes());
    string(&mut schema, "Weather");
    string(&mut schema, "jsonschema");
    string(&mut schema, r#"{"type":"object"}"#);
    record(&mut f, 0x03, &schema);
    let mut channel = Vec::new();
    channel.extend_from_slice(&1u16.to_le_bytes()); // channel id
    channel.extend_from_slice(&1u16.to_le_bytes()); // schema id
    string(&mut channel, topic);
    string(&mut channel, "json");
    channel.extend_from_slice(&0u32.to_le_bytes()); // empty metadata map
    record(&mut f, 0x04, &channel);
    for seq in 0..messages {
        let mut msg = Vec::new();
        msg.extend_from_slice(&1u16.to_le_bytes());
        msg.extend_from_slice(&seq.to_le_bytes());
        let t_ns = 1_000_000_000u64 * u64::from(seq + 1);
        msg.extend_from_slice(&t_ns.to_le_bytes()); // log time
        msg.extend_from_slice(&t_ns.to_le_bytes()); // publish time
        msg.extend_from_slice(br#"{"temperature_c":21.5}"#);
        record(&mut f, 0x05, &msg);
    }
    record(&mut f, 0x0F, &0u32.to_le_bytes()); // data end, no CRC
    let mut footer = Vec::new();
    footer.extend_from_slice(&0u64.to_le_bytes()); // no summary section
    footer.extend_from_slice(&0u64.to_le_bytes()); // no summary offsets
    footer.extend_from_slice(&0u32.to_le_bytes()); // no CRC
    record(&mut f, 0x02, &footer);
    f.extend_from_slice(MAGIC);
    f
}

#[test]
fn help_lists_every_exit_status_and_a_wrong_command_line_is_64() {
    let (status, stdout, _) = run(driveby().arg("--help"));
    assert_eq!(status, Some(0));
    assert!(stdout.contains("Exit status:"), "{stdout}");
    for code in ["0", "64", "65", "66", "69", "70", "74", "78", "141"] {
        assert!(
            stdout
                .lines()
                .any(|l| l.trim_start().starts_with(&format!("{code} "))),
            "--help lists exit status {code}: {stdout}"
        );
    }
    let (status, _, stderr) = run(driveby().arg("no-such-command"));
    assert_eq!(status, Some(64), "{stderr}");
    let (status, _, stderr) = run(driveby().args(["analyze", "--no-such-flag", "x.mcap"]));
    assert_eq!(status, Some(64), "{stderr}");
}

#[test]
fn analyze_names_a_missing_file_once_and_exits_66() {
    let missing = scratch("missing").join("nonexistent.mcap");
    let got = run(driveby().arg("analyze").arg(&missing));
    let stderr = got.2.clone();
    assert_one_line_error("analyze missing file", got, 66, &missing);
    let os_text = std::fs::read(&missing)
        .expect_err("the file is missing")
        .to_string();
    assert_eq!(
        stderr.matches(&os_text).count(),
        1,
        "the OS error appears once: {stderr:?}"
    );
}

#[test]
fn files_with_nothing_to_analyse_are_bad_input_not_an_empty_success() {
    let dir = scratch("nothing");
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").expect("write");
    let text = dir.join("notes.mcap");
    std::fs::write(&text, "these are notes, not a recording\n".repeat(20)).expect("write");
    let foreign = dir.join("weather.mcap");
    std::fs::write(&foreign, mcap_with_topic("/weather", 5)).expect("write");
    for (what, file) in [
        ("0-byte", &empty),
        ("text", &text),
        ("no driveby topics", &foreign),
    ] {
        let got = run(driveby().arg("analyze").arg(file));
        let stderr = got.2.clone();
        assert_one_line_error(&format!("analyze, {what} file"), got, 65, file);
        assert!(
            !stderr.contains("truncated"),
            "{what}: not a truncated recording: {stderr:?}"
        );
        let got = run(driveby()
            .args(["acquire", "--no-ipc", "--log", "json", "--source"])
            .arg(format!("mcap:{}", file.display())));
        let (status, stdout, stderr) = got;
        assert_eq!(status, Some(65), "acquire, {what}: {stdout} {stderr}");
        assert!(
            stderr.contains(&file.display().to_string()),
            "acquire, {what}: names the file: {stderr}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_broken_config_is_78_and_a_missing_source_file_66() {
    let dir = scratch("config");
    let bad = dir.join("process.toml");
    std::fs::write(&bad, "this is = = not toml\n").expect("write");
    let got = run(driveby()
        .arg("analyze")
        .arg(repo().join("replay/d2-v20-A.mcap"))
        .arg("--config")
        .arg(&bad));
    // TOML's own message points at the spot over a few lines; the first names the file.
    let (status, _, stderr) = got;
    assert_eq!(status, Some(78), "analyze --config broken: {stderr}");
    let first = stderr.lines().next().unwrap_or_default();
    assert!(
        first.starts_with("error: ") && first.contains(&bad.display().to_string()),
        "{stderr}"
    );
    assert!(stderr.contains("line 1"), "says where: {stderr}");
    let missing = dir.join("absent.log");
    let got = run(driveby()
        .args(["acquire", "--no-ipc", "--log", "json", "--source"])
        .arg(format!("candump:{}", missing.display())));
    assert_eq!(got.0, Some(66), "acquire a missing candump log: {}", got.2);
    assert!(got.2.contains(&missing.display().to_string()), "{}", got.2);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bridge_whose_band_holds_the_wheel_hop_is_refused_at_start_with_78() {
    let dir = scratch("band");
    let shipped = std::fs::read_to_string(repo().join("firmware-config/bridges.toml"))
        .expect("shipped bridges.toml");
    // The shipped bridge with the field report's hand-set 4-9 Hz band: it holds the trailer's
    // wheel hop (8.85 Hz, trailer.toml [resonances]).
    let banded = shipped.replacen("[[bridge]]\n", "[[bridge]]\nband_hz = [4.0, 9.0]\n", 1);
    assert_ne!(banded, shipped, "the band was put in");
    let bridges = dir.join("bridges.toml");
    std::fs::write(&bridges, banded).expect("write");
    let (status, stdout, stderr) = run(driveby()
        .arg("analyze")
        .arg(repo().join("replay/d2-v20-A.mcap"))
        .arg("--bridges")
        .arg(&bridges)
        .arg("--trailer")
        .arg(repo().join("firmware-config/trailer.toml")));
    assert_eq!(status, Some(78), "{stdout} {stderr}");
    assert!(
        stderr.contains("wheel_hop_hz") && stdout.is_empty(),
        "names the resonance, analyses nothing: {stdout} {stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `args` with standard output piped into `head -c1`; returns driveby's status, what
/// head printed and driveby's standard error.
fn into_head(args: &[&str]) -> (Option<i32>, Vec<u8>, String) {
    let mut child = driveby()
        .args(args)
        .current_dir(repo())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("driveby starts");
    let stdout = child.stdout.take().expect("stdout");
    let head = Command::new("head")
        .arg("-c1")
        .stdin(Stdio::from(stdout))
        .output()
        .expect("head runs");
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut stderr);
    }
    let status = child.wait().expect("driveby ends");
    (status.code(), head.stdout, stderr)
}

#[test]
fn a_reader_that_closes_the_pipe_ends_the_command_quietly() {
    // Megabytes of CSV: driveby is still writing when head has gone, so it must meet the pipe.
    let (status, head, stderr) = into_head(&["simulate", "--out", "-", "--tail-s", "0.5"]);
    assert_eq!(head, b"t", "head read the CSV header's first byte");
    assert_eq!(
        status,
        Some(141),
        "closed pipe: status 141; stderr {stderr:?}"
    );
    assert!(
        !stderr.contains("error") && !stderr.contains("panicked"),
        "quiet: {stderr:?}"
    );
    // Short outputs may fit in the pipe before head exits: 0 or 141, never a panic.
    for args in [
        &["simulate"][..],
        &["modal", "--modes", "50"],
        &["analyze", "replay/d2-v20-A.mcap", "replay/d5-v20-A.mcap"],
        &["analyze", "--json", "--psd", "replay/d2-v20-A.mcap"],
    ] {
        let (status, head, stderr) = into_head(args);
        assert_eq!(head.len(), 1, "{args:?} printed something");
        assert!(
            matches!(status, Some(0 | 141)),
            "{args:?}: status {status:?}, stderr {stderr:?}"
        );
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr:?}");
    }
}

#[test]
fn a_closed_standard_error_does_not_turn_an_error_into_a_panic() {
    let dir = scratch("stderr");
    let missing = dir.join("absent.mcap");
    let mut child = driveby()
        .arg("analyze")
        .arg(&missing)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("driveby starts");
    // Close the read end before driveby writes its error line.
    drop(child.stderr.take());
    let status = child.wait().expect("driveby ends");
    assert_eq!(status.code(), Some(66), "{status}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_on_a_missing_database_is_66_and_creates_none() {
    let dir = scratch("report");
    let db = dir.join("absent.sqlite");
    let got = run(driveby()
        .args(["report", "--bridge", "demo-15m", "--db"])
        .arg(&db));
    assert_one_line_error("report, missing database", got, 66, &db);
    assert!(!db.exists(), "no empty database made");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_to_standard_output_is_the_csv_alone() {
    let (status, stdout, stderr) = run(driveby().args(["simulate", "--out", "-", "--tail-s", "0"]));
    assert_eq!(status, Some(0), "{stderr}");
    let mut lines = stdout.lines();
    let header = lines.next().expect("a header");
    assert!(header.starts_with("t_s,x_front_m,"), "{header}");
    let columns = header.split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() > 1000, "one row per time step: {}", rows.len());
    assert!(
        rows.iter()
            .all(|r| r.split(',').count() == columns
                && r.split(',').all(|v| v.parse::<f64>().is_ok())),
        "every row is {columns} numbers"
    );
    assert!(
        stderr.contains("samples at"),
        "the summary is on stderr: {stderr}"
    );
}
