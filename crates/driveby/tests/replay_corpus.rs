//! The replay regression suite: every recording in replay/ against replay/manifest.toml.
//!
//! - Offline: `driveby analyze FILE --json` per file gives the expected number of crossings,
//!   outcome, completeness, quality flags and indicators within the manifest's tolerances, the
//!   truth damping recorded in the file, and the physics the manifest names (peak PSD, band power
//!   and the shipped damping indicator falling with damping, each read only from crossings whose
//!   peak is a maximum inside the band, not on its edge).
//! - Alarm: the shipped change alarm, with a baseline of the manifest's 2 % crossings, fires on
//!   the damped file and not on the baseline's own crossings nor the undamped one.
//! - Live: `driveby replay --to ipc` plays the files marked `live` into a running
//!   `driveby process` (its own iceoryx2 service names, as in process_live.rs); its crossing
//!   reports (indicators, damping indicator, quality flags) equal the offline ones within
//!   `live_rel`.
//! - Live alarm: the alarm's baseline files, then its alarm and quiet files, replayed into a
//!   processor with the alarm's baseline settings: every crossing's change statistic, threshold
//!   and warning equal `driveby analyze` on the same files as one stream, and the first file
//!   compared (a damped one) raises the alarm live too.
//!
//! The subscribers' buffers hold the whole replay (checked against the counts the replay
//! logs), so an unpaced replay loses nothing however the two processes are scheduled; the
//! processor's log is read to its end before "no extra crossing" is decided.

use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use driveby_testkit::publisher::{iceoryx2_toml, unique_services};
use driveby_testkit::scratch;
use driveby_wire::config::Iceoryx2Config;
use serde::Deserialize;
use serde_json::Value;

#[derive(Debug, Deserialize)]
struct Manifest {
    tolerance: Tolerance,
    physics: Vec<Physics>,
    alarm: Alarm,
    recording: Vec<Recording>,
}

#[derive(Debug, Deserialize)]
struct Alarm {
    what: String,
    crossings: usize,
    sliding: usize,
    false_alarm_rate: f64,
    baseline: Vec<String>,
    alarms: Vec<String>,
    quiet: Vec<String>,
}

#[derive(Debug, Deserialize)]
struct Tolerance {
    rel: f64,
    freq_abs_hz: f64,
    speed_abs_mps: f64,
    truth_speed_abs_mps: f64,
    live_rel: f64,
}

#[derive(Debug, Deserialize)]
struct Physics {
    what: String,
    indicator: String,
    decreasing: Vec<String>,
}

#[derive(Debug, Deserialize)]
struct Recording {
    file: String,
    scenario: String,
    live: bool,
    truth: Truth,
    expect: Expect,
}

#[derive(Debug, Deserialize)]
struct Truth {
    damping_percent: f64,
    speed_mps: f64,
    accel_mps2: f64,
    on_bridge: bool,
}

#[derive(Debug, Deserialize)]
struct Expect {
    analyze_ok: bool,
    crossings: usize,
    #[serde(default)]
    crossing: Vec<Crossing>,
}

#[derive(Debug, Deserialize)]
struct Crossing {
    bridge_id: String,
    complete: bool,
    outcome: String,
    speed_mps: f64,
    peak_freq_hz: f64,
    peak_psd: f64,
    band_power: f64,
    /// The highest bin in the band is on its edge (then flagged, and no damping indicator).
    peak_at_band_edge: bool,
    flags: Vec<String>,
    /// The damping indicator's value, when there is one.
    #[serde(default)]
    damping: Option<f64>,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn manifest() -> Manifest {
    let path = root().join("replay/manifest.toml");
    let text = std::fs::read_to_string(&path).expect("read replay/manifest.toml");
    toml::from_str(&text).unwrap_or_else(|e| panic!("replay/manifest.toml: {e}"))
}

/// The number at `key`, a dotted path (`damping.value`).
fn num(v: &Value, key: &str) -> f64 {
    key.split('.')
        .fold(v, |v, k| &v[k])
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key} in {v}"))
}

fn flags(r: &Value) -> Vec<String> {
    r["quality"]["flags"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|f| f.as_str().map(str::to_owned))
                .collect()
        })
        .unwrap_or_default()
}

fn at_band_edge(r: &Value) -> bool {
    r["indicators"]["peak_at_band_edge"] == true
}

fn rel_close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// `driveby analyze FILE --json`: its reports and whether it exited 0.
fn analyze(file: &str) -> (Vec<Value>, bool) {
    analyze_stream(&[file], None)
}

/// `driveby analyze FILES... --json [--config CONFIG]`, the files as one stream.
fn analyze_stream(files: &[&str], config: Option<&Path>) -> (Vec<Value>, bool) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_driveby"));
    cmd.arg("analyze")
        .args(files.iter().map(|f| root().join("replay").join(f)))
        .arg("--json");
    if let Some(c) = config {
        cmd.arg("--config").arg(c);
    }
    let out = cmd.output().expect("run driveby analyze");
    let file = files.join(" ");
    let reports = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{file}: bad JSON ({e}): {l}")))
        .collect();
    (reports, out.status.success())
}

/// The manifest lines that would make `r` pass, for a deliberate update.
fn as_manifest(r: &Value) -> String {
    format!(
        "bridge_id = {}\ncomplete = {}\noutcome = {}\nspeed_mps = {:?}\npeak_freq_hz = {:?}\n\
         peak_psd = {:?}\nband_power = {:?}\npeak_at_band_edge = {}\nflags = {:?}{}",
        r["bridge_id"],
        r["complete"],
        r["outcome"],
        num(r, "speed_mps"),
        num(r, "peak_freq_hz"),
        num(r, "peak_psd"),
        num(r, "band_power"),
        at_band_edge(r),
        flags(r),
        r["damping"]["value"]
            .as_f64()
            .map_or(String::new(), |d| format!("\ndamping = {d:?}"))
    )
}

/// Problems of one offline report against its expectation.
fn check_crossing(rec: &Recording, e: &Crossing, r: &Value, tol: &Tolerance) -> Vec<String> {
    let mut bad = Vec::new();
    let mut want = |ok: bool, what: String| {
        if !ok {
            bad.push(what);
        }
    };
    want(r["bridge_id"] == e.bridge_id.as_str(), "bridge_id".into());
    want(r["complete"] == e.complete, "complete".into());
    want(r["outcome"] == e.outcome.as_str(), "outcome".into());
    let close = |key: &str, want: f64| rel_close(num(r, key), want, tol.rel);
    want(close("peak_psd", e.peak_psd), "peak_psd".into());
    want(close("band_power", e.band_power), "band_power".into());
    want(
        (num(r, "peak_freq_hz") - e.peak_freq_hz).abs() <= tol.freq_abs_hz,
        "peak_freq_hz".into(),
    );
    want(
        (num(r, "speed_mps") - e.speed_mps).abs() <= tol.speed_abs_mps,
        "speed_mps".into(),
    );
    want(
        at_band_edge(r) == e.peak_at_band_edge,
        "peak_at_band_edge".into(),
    );
    want(flags(r) == e.flags, "quality flags".into());
    let damping = r["damping"]["value"].as_f64();
    want(
        match (damping, e.damping) {
            (Some(a), Some(b)) => rel_close(a, b, tol.rel),
            (a, b) => a.is_none() && b.is_none(),
        },
        "damping".into(),
    );
    let truth_damping = r["truth_damping"].as_f64();
    want(
        truth_damping.is_some_and(|d| (100.0 * d - rec.truth.damping_percent).abs() < 1e-9),
        format!("truth_damping {truth_damping:?} (the file's /sim/truth)"),
    );
    if rec.truth.accel_mps2 == 0.0 {
        want(
            (num(r, "speed_mps") - rec.truth.speed_mps).abs() <= tol.truth_speed_abs_mps,
            "speed_mps against the simulated speed".into(),
        );
    }
    bad
}

#[test]
fn corpus_matches_manifest_offline_and_live() {
    let started = Instant::now();
    let m = manifest();
    let tol = &m.tolerance;
    let mut failures = Vec::new();
    let mut offline: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    for rec in &m.recording {
        assert!(
            root().join("replay").join(&rec.scenario).exists(),
            "{}: scenario {} missing",
            rec.file,
            rec.scenario
        );
        let (reports, ok) = analyze(&rec.file);
        if ok != rec.expect.analyze_ok {
            failures.push(format!("{}: analyze exit status ok = {ok}", rec.file));
        }
        if reports.len() != rec.expect.crossings || rec.expect.crossing.len() != reports.len() {
            failures.push(format!(
                "{}: {} crossings, manifest expects {} (lists {})",
                rec.file,
                reports.len(),
                rec.expect.crossings,
                rec.expect.crossing.len()
            ));
        }
        if !rec.truth.on_bridge && !reports.is_empty() {
            failures.push(format!("{}: off the bridge, yet a crossing", rec.file));
        }
        for (e, r) in rec.expect.crossing.iter().zip(&reports) {
            let bad = check_crossing(rec, e, r, tol);
            if !bad.is_empty() {
                failures.push(format!(
                    "{}: {} differ; measured:\n{}",
                    rec.file,
                    bad.join(", "),
                    as_manifest(r)
                ));
            }
        }
        offline.insert(rec.file.clone(), reports);
    }
    for p in &m.physics {
        let mut values = Vec::new();
        for f in &p.decreasing {
            let r = offline
                .get(f)
                .and_then(|v| v.first())
                .unwrap_or_else(|| panic!("physics check names {f}: no crossing"));
            // A peak on the band's edge is not the bridge's: it cannot show the bridge's physics.
            if at_band_edge(r) || !flags(r).is_empty() {
                failures.push(format!(
                    "physics: {}: {f} has its peak on the band's edge or quality flags {:?}",
                    p.what,
                    flags(r)
                ));
                continue;
            }
            values.push(num(r, &p.indicator));
        }
        if !values.windows(2).all(|w| w[0] > w[1]) {
            failures.push(format!("physics: {} fails: {values:?}", p.what));
        }
    }
    failures.extend(check_alarm(&m.alarm));
    eprintln!(
        "offline: {} recordings in {:.1} s",
        m.recording.len(),
        started.elapsed().as_secs_f64()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));

    let live_files: Vec<&Recording> = m.recording.iter().filter(|r| r.live).collect();
    let live_started = Instant::now();
    let names: Vec<&str> = live_files.iter().map(|r| r.file.as_str()).collect();
    let want = live_files.iter().map(|r| r.expect.crossings).sum();
    let live = replay_live("all", &names, want, None);
    let expected: Vec<(&str, &Value)> = live_files
        .iter()
        .flat_map(|r| offline[&r.file].iter().map(|v| (r.file.as_str(), v)))
        .collect();
    assert_eq!(
        live.len(),
        expected.len(),
        "live crossings: {live:#?}\noffline: {expected:#?}"
    );
    for ((file, off), on) in expected.iter().zip(&live) {
        for key in ["bridge_id", "complete", "outcome"] {
            assert_eq!(on[key], off[key], "{file}: live {key}: {on}");
        }
        assert_eq!(flags(on), flags(off), "{file}: live quality flags");
        match (
            on["damping"]["value"].as_f64(),
            off["damping"]["value"].as_f64(),
        ) {
            (Some(a), Some(b)) => assert!(
                rel_close(a, b, tol.live_rel),
                "{file}: live damping {a} against offline {b}"
            ),
            (a, b) => assert_eq!(a, b, "{file}: live damping"),
        }
        for key in ["peak_psd", "band_power", "peak_freq_hz", "speed_mps"] {
            let (a, b) = (num(on, key), num(off, key));
            assert!(
                rel_close(a, b, tol.live_rel),
                "{file}: live {key} {a} against offline {b}"
            );
        }
    }
    eprintln!(
        "live: {} recordings, {} crossings in {:.1} s",
        live_files.len(),
        live.len(),
        live_started.elapsed().as_secs_f64()
    );
    check_alarm_live(&m.alarm, tol);
}

/// The alarm live and offline on one stream: the baseline files, then the alarm files, then the
/// quiet ones. Each crossing's change (statistic, threshold, warning) is the same both ways, and
/// the first crossing compared, the first alarm file's, raises the alarm live.
fn check_alarm_live(a: &Alarm, tol: &Tolerance) {
    let files: Vec<&str> = a
        .baseline
        .iter()
        .chain(&a.alarms)
        .chain(&a.quiet)
        .map(String::as_str)
        .collect();
    let dir = scratch("replay-alarm-offline");
    let config = dir.join("process.toml");
    std::fs::write(&config, baseline_toml(a)).expect("write process.toml");
    for f in ["bridges.toml", "trailer.toml"] {
        std::fs::copy(root().join("firmware-config").join(f), dir.join(f)).expect("copy config");
    }
    let (offline, ok) = analyze_stream(&files, Some(&config));
    assert!(ok, "driveby analze of the alarm stream failed");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(offline.len(), files.len(), "one crossing per file offline");
    let live = replay_live("alarm", &files, files.len(), Some(a));
    for ((file, off), on) in files.iter().zip(&offline).zip(&live) {
        let (c_on, c_off) = (&on["change"], &off["change"]);
        assert_eq!(
            c_on.is_null(),
            c_off.is_null(),
            "{file}: live change {c_on}, offline {c_off}"
        );
        if c_off.is_null() {
            continue;
        }
        assert_eq!(
            c_on["warning"], c_off["warning"],
            "{file}: live warning: {c_on}"
        );
        assert_eq!(
            c_on["sliding_n"], c_off["sliding_n"],
            "{file}: live sliding_n"
        );
        assert_eq!(
            c_on["baseline_n"], c_off["baseline_n"],
            "{file}: live baseline_n"
        );
        for key in ["statistic", "threshold", "value", "expected"] {
            let (x, y) = (num(c_on, key), num(c_off, key));
            assert!(
                rel_close(x, y, tol.live_rel),
                "{file}: live change.{key} {x} against offline {y}"
            );
        }
    }
    let first = &live[a.baseline.len()];
    assert_eq!(
        (
            first["change"]["warning"].as_bool(),
            first["change"]["sliding_n"].as_u64()
        ),
        (Some(true), Some(1)),
        "{}: the first crossing compared, live: {}",
        a.alarms[0],
        first["change"]
    );
    assert!(
        live[..a.baseline.len()]
            .iter()
            .all(|r| r["change"].is_null()),
        "the baseline's crossings are not compared live"
    );
}

/// process.toml's `[baseline]` table for the alarm check.
fn baseline_toml(a: &Alarm) -> String {
    format!(
        "\n[baseline]\ncrossings = {}\nsliding = {}\nfalse_alarm_rate = {}\n",
        a.crossings, a.sliding, a.false_alarm_rate
    )
}

/// The shipped change alarm on the corpus: each file of `alarms` and `quiet`, analysed after the
/// `baseline` files in one stream with the alarm's baseline settings, is the first crossing
/// compared; it must alarm (or not).
fn check_alarm(a: &Alarm) -> Vec<String> {
    let dir = scratch("replay-alarm");
    let config = dir.join("process.toml");
    std::fs::write(&config, baseline_toml(a)).expect("write process.toml");
    // process.toml's bridges and trailer files are beside it, as for `driveby process`.
    for f in ["bridges.toml", "trailer.toml"] {
        std::fs::copy(root().join("firmware-config").join(f), dir.join(f)).expect("copy config");
    }
    let mut failures = Vec::new();
    let cases = a.alarms.iter().map(|f| (f, true));
    for (file, want) in cases.chain(a.quiet.iter().map(|f| (f, false))) {
        let mut files: Vec<&str> = a.baseline.iter().map(String::as_str).collect();
        files.push(file);
        let (reports, _) = analyze_stream(&files, Some(&config));
        let learned = reports[..reports.len().saturating_sub(1)]
            .iter()
            .all(|r| r["change"].is_null() && r["quality"]["flags"] == serde_json::json!([]));
        let change = reports.last().map(|r| &r["change"]);
        let warning = change.and_then(|c| c["warning"].as_bool());
        eprintln!(
            "alarm: {file} after the baseline: statistic {:?}, threshold {:?}, warning {warning:?}",
            change.and_then(|c| c["statistic"].as_f64()),
            change.and_then(|c| c["threshold"].as_f64()),
        );
        if reports.len() != files.len() || !learned || warning != Some(want) {
            failures.push(format!(
                "alarm: {}: {file} after the baseline: {} reports (want {}), clean baseline \
                 {learned}, warning {warning:?} (want {want})",
                a.what,
                reports.len(),
                files.len()
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    failures
}

/// Samples each input subscriber holds: a small part of what the corpus sends (about 1 500
/// accel batches, 500 fixes, 1 000 speed samples), so the unpaced replay finds the buffers full
/// again and again and must wait for the processor (a replay loses nothing).
const REPLAY_BUFFER: usize = 16;

/// A scratch folder `tag` with iceoryx2.toml (names unique to this test, buffers of
/// [`REPLAY_BUFFER`]), process.toml for the processor (with `baseline`'s settings when given)
/// and acquire.toml for the replay, beside copies of the committed config files.
fn setup(tag: &str, baseline: Option<&Alarm>) -> (PathBuf, String) {
    let dir = scratch(&format!("replay-corpus-{tag}"));
    let firmware = root().join("firmware-config");
    for f in ["bridges.toml", "trailer.toml", "driveby.dbc"] {
        std::fs::copy(firmware.join(f), dir.join(f)).expect("copy config");
    }
    let mut ice = unique_services(&format!("replay-{tag}"));
    for s in [&mut ice.accel, &mut ice.gnss, &mut ice.speed] {
        s.subscriber_max_buffer_size = REPLAY_BUFFER;
    }
    let pid = std::process::id();
    let file = Iceoryx2Config {
        node_name: format!("driveby-replay-{tag}-{pid}"),
        ..ice.clone()
    };
    let text = iceoryx2_toml(&file);
    std::fs::write(dir.join("iceoryx2.toml"), text).expect("write iceoryx2.toml");
    let node_name = format!("driveby-process-replay-{tag}-{pid}");
    let mut process = format!(
        "bridges = \"bridges.toml\"\ntrailer = \"trailer.toml\"\niceoryx2 = \"iceoryx2.toml\"\n\n\
         [store]\npath = \"results.sqlite\"\n\n\
         [service]\nnode_name = {node_name:?}\nstale_after_s = 5.0\n",
    );
    if let Some(a) = baseline {
        process += &baseline_toml(a);
    }
    std::fs::write(dir.join("process.toml"), process).expect("write process.toml");
    let acquire = std::fs::read_to_string(firmware.join("acquire.toml"))
        .expect("read acquire.toml")
        .replace("enabled = true", "enabled = false")
        .replace("/var/lib/driveby/recordings", "recordings");
    std::fs::write(dir.join("acquire.toml"), acquire).expect("write acquire.toml");
    (dir, node_name)
}

/// JSON log lines of a child's stderr, one per message.
fn lines_of(child: &mut Child) -> Receiver<String> {
    let stderr = child.stderr.take().expect("stderr");
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// The next event matching `pred` within `timeout`, or a panic with the log so far.
fn wait_for(
    lines: &Receiver<String>,
    seen: &mut Vec<String>,
    what: &str,
    timeout: Duration,
    pred: impl Fn(&Value) -> bool,
) -> Value {
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left) {
            Ok(line) => {
                seen.push(line.clone());
                let Ok(v) = serde_json::from_str::<Value>(&line) else {
                    continue;
                };
                if pred(&v) {
                    return v;
                }
            }
            Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {
                panic!("no {what}; log so far:\n{}", seen.join("\n"))
            }
        }
    }
}

/// Starts `driveby process` (with `baseline`'s settings when given), replays `files` (of
/// replay/) into it and returns its crossing reports, `want` of them.
fn replay_live(tag: &str, files: &[&str], want: usize, baseline: Option<&Alarm>) -> Vec<Value> {
    let (dir, _node) = setup(tag, baseline);
    let mut processor = Command::new(env!("CARGO_BIN_EXE_driveby"))
        .arg("process")
        .arg("--config")
        .arg(dir.join("process.toml"))
        .args(["--log-format", "json"])
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start driveby process");
    let p_lines = lines_of(&mut processor);
    let mut seen = Vec::new();
    wait_for(&p_lines, &mut seen, "ready", Duration::from_secs(20), |v| {
        v["message"] == "driveby process ready"
    });

    let replay = Command::new(env!("CARGO_BIN_EXE_driveby"))
        .arg("replay")
        .args(files.iter().map(|f| root().join("replay").join(f)))
        .args(["--to", "ipc", "--log-format", "json"])
        .arg("--config")
        .arg(dir.join("acquire.toml"))
        .env("RUST_LOG", "info")
        .output()
        .expect("run driveby replay");
    let log = String::from_utf8_lossy(&replay.stderr);
    assert!(replay.status.success(), "driveby replay failed:\n{log}");
    let finished: Value = log
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .find(|v| v["message"] == "replay finished")
        .unwrap_or_else(|| panic!("no 'replay finished' line:\n{log}"));
    // The premise of an unpaced replay without loss: no stream sent more than a buffer holds.
    let mut sent = [0u64; 3];
    for v in log
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|v| v["message"] == "replayed")
    {
        for (n, key) in sent
            .iter_mut()
            .zip(["accel_batches", "gnss_fixes", "speed_samples"])
        {
            *n += v[key].as_u64().unwrap_or_else(|| panic!("no {key} in {v}"));
        }
    }
    assert!(
        sent.iter().all(|&n| n > 10 * REPLAY_BUFFER as u64),
        "accel, gnss, speed sent {sent:?}: each many buffers of {REPLAY_BUFFER}"
    );
    let overruns = finished["ipc_overruns"].as_u64();
    assert_eq!(overruns, Some(0), "the replay dropped samples:\n{log}");

    let mut reports = Vec::new();
    for _ in 0..want {
        let v = wait_for(
            &p_lines,
            &mut seen,
            "crossing",
            Duration::from_secs(20),
            |v| v["target"] == "driveby::crossing",
        );
        let report: Value = v["report"]
            .as_str()
            .and_then(|s| serde_json::from_str(s).ok())
            .unwrap_or_else(|| panic!("no report in {v}"));
        reports.push(report);
    }
    let ok = Command::new("kill")
        .args(["-TERM", &processor.id().to_string()])
        .status()
        .expect("kill");
    assert!(ok.success());
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(s) = processor.try_wait().expect("wait") {
            break s;
        }
        assert!(Instant::now() < deadline, "no exit after SIGTERM");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "driveby process: {status}");
    // No further crossing (the off-bridge file must not make one): the whole log, to its end
    // (the reader thread closes the channel at end of file).
    while let Ok(line) = p_lines.recv() {
        assert!(
            !line.contains("driveby::crossing"),
            "extra crossing: {line}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    reports
}
