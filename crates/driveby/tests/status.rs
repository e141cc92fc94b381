//! `driveby status` against the real daemons: `driveby acquire` on the simulator in real time
//! (and `driveby process`), each test in an iceoryx2 root and prefix of its own.
//!
//! - A working trailer: both nodes alive at a measured ~1000 Hz, the speed from J1939 source
//!   address 0, GNSS 3D, recording, the processor running; `--json` exits 0, and `--once`
//!   through a pipe prints the same picture as plain text.
//! - The rear node dead (`firmware-config/demo/silent-rear-node.toml`): exit 69 with one
//!   line on standard error naming node 2, and node 1 still alive.
//! - Nothing running: exit 69 within `--wait`, saying the daemon is not running.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use serde_json::Value;

fn firmware() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware-config")
}

/// A test's folder and iceoryx2 prefix; removes both when dropped (after the daemons, so
/// declare it first), iceoryx2's global counter segment of the prefix included.
struct Scratch {
    dir: PathBuf,
    prefix: String,
}

impl Scratch {
    /// Files in /dev/shm of this prefix.
    fn shm_files(&self) -> Vec<String> {
        let Ok(entries) = std::fs::read_dir("/dev/shm") else {
            return Vec::new();
        };
        entries
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.starts_with(&self.prefix))
            .collect()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        for f in self.shm_files() {
            let _ = std::fs::remove_file(Path::new("/dev/shm").join(f));
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A scratch folder with iceoryx2.toml (own root and prefix), acquire.toml (health every
/// 0.2 s, a node silent after 0.5 s, recording into `rec/`) and process.toml.
fn setup(tag: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("driveby-status-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("iox")).expect("scratch dir");
    let fw = firmware();
    for f in ["bridges.toml", "trailer.toml"] {
        std::fs::copy(fw.join(f), dir.join(f)).expect("copy config");
    }
    let services = std::fs::read_to_string(fw.join("iceoryx2.toml")).expect("iceoryx2.toml");
    // Ends in a separator, so no other run's prefix starts with it.
    let prefix = format!("st-{tag}-{}-", std::process::id());
    let ice = format!(
        "root_path = {:?}\nprefix = {prefix:?}\n{services}",
        dir.join("iox").display().to_string()
    );
    std::fs::write(dir.join("iceoryx2.toml"), ice).expect("write iceoryx2.toml");
    let acquire = format!(
        "dbc = {:?}\ntrailer = \"trailer.toml\"\niceoryx2 = \"iceoryx2.toml\"\n\n\
         [source]\nkind = \"sim\"\nscenario = \"default\"\nrealtime = true\n\n\
         [record]\nenabled = true\ndir = \"rec\"\nrotate_size_mib = 64\nrotate_interval_s = 0\n\
         chunk_size_kib = 64\nflush_interval_s = 0.2\ncompression = \"none\"\nmin_free_mib = 1\n\n\
         [health]\ninterval_s = 0.2\nnode_silent_after_s = 0.5\n",
        fw.join("driveby.dbc").display().to_string()
    );
    std::fs::write(dir.join("acquire.toml"), acquire).expect("write acquire.toml");
    let process = "bridges = \"bridges.toml\"\ntrailer = \"trailer.toml\"\n\
                   iceoryx2 = \"iceoryx2.toml\"\n\n[store]\npath = \"results.sqlite\"\n";
    std::fs::write(dir.join("process.toml"), process).expect("write process.toml");
    Scratch { dir, prefix }
}

/// A child process ended by SIGTERM when dropped.
struct Daemon(Child);

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.0.id().to_string()])
            .status();
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::yield_now();
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn driveby() -> Command {
    Command::new(env!("CARGO_BIN_EXE_driveby"))
}

/// `driveby acquire` on `route`, in real time; returns once its first health line is logged.
fn start_acquire(dir: &Path, route: &Path) -> Daemon {
    let mut child = driveby()
        .arg("acquire")
        .arg("--config")
        .arg(dir.join("acquire.toml"))
        .arg("--source")
        .arg(format!("sim:{}", route.display()))
        .args(["--realtime", "--log-format", "json"])
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start driveby acquire");
    wait_for_line(
        &mut child,
        "\"message\":\"health\"",
        "acquire's first health report",
    );
    Daemon(child)
}

/// `driveby process`; returns once it says it is ready.
fn start_process(dir: &Path) -> Daemon {
    let mut child = driveby()
        .arg("process")
        .arg("--config")
        .arg(dir.join("process.toml"))
        .args(["--log-format", "json"])
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start driveby process");
    wait_for_line(&mut child, "driveby process ready", "the processor ready");
    Daemon(child)
}

/// Reads the child's log (stdout, else stderr) until a line contains `needle`, within 60 s;
/// the rest of the log is drained in the background so the child never blocks on it.
fn wait_for_line(child: &mut Child, needle: &str, what: &str) {
    let reader: Box<dyn std::io::Read + Send> = match (child.stdout.take(), child.stderr.take()) {
        (Some(out), _) => Box::new(out),
        (None, Some(err)) => Box::new(err),
        (None, None) => panic!("no log pipe"),
    };
    let (tx, rx) = channel();
    let needle = needle.to_owned();
    std::thread::spawn(move || {
        let mut sent = false;
        for line in std::io::BufReader::new(reader).lines() {
            let Ok(line) = line else { break };
            if !sent && line.contains(&needle) {
                sent = true;
                let _ = tx.send(());
            }
        }
    });
    rx.recv_timeout(Duration::from_secs(60))
        .unwrap_or_else(|_| panic!("no sign of {what} within 60 s"));
}

fn status(dir: &Path, extra: &[&str]) -> Output {
    driveby()
        .arg("status")
        .arg("--config")
        .arg(dir.join("acquire.toml"))
        .arg("--process-config")
        .arg(dir.join("process.toml"))
        .args(["--wait", "20"])
        .args(extra)
        .output()
        .expect("run driveby status")
}

fn json(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "status --json printed no JSON ({e}):\n{}\nstderr:\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

#[test]
fn a_working_trailer_is_ok_with_both_nodes_at_1000_hz() {
    let scratch = setup("ok");
    let dir = scratch.dir.clone();
    let _process = start_process(&dir);
    let _acquire = start_acquire(&dir, Path::new("default"));
    let out = status(&dir, &["--json"]);
    let v = json(&out);
    assert_eq!(
        out.status.code(),
        Some(0),
        "problems: {}\nstderr: {}",
        v["problems"],
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(v["exit_status"], 0);
    assert_eq!(v["problems"], Value::Array(vec![]));
    assert_eq!(v["acquire"]["running"], true);
    assert_eq!(v["processor"]["running"], true);
    let r = &v["acquire"]["report"];
    let nodes = r["nodes"].as_array().expect("nodes");
    assert_eq!(nodes.len(), 2, "{nodes:?}");
    for (n, (id, axle)) in nodes.iter().zip([(1, "front"), (2, "rear")]) {
        assert_eq!(n["node"], id);
        assert_eq!(n["axle"], axle);
        assert_eq!(n["alive"], true);
        assert_eq!(n["reported_rate_hz"], 1000.0);
        // Frames counted between two reports, times the DBC's samples per frame, over the
        // reports' time apart: the simulator's 1 ms sample period, within frame granularity
        // and the pacing of a loaded machine.
        let rate = n["measured_rate_hz"].as_f64().expect("a measured rate");
        assert!((rate - 1000.0).abs() < 150.0, "node {id}: {rate} Hz");
        assert_eq!(n["counter_gaps"], 0);
        assert_eq!(n["firmware"], "1.0.0");
        assert_eq!(n["temperature_c"], 25.0);
    }
    assert_eq!(r["speed"]["source_address"], 0);
    // The simulator sends a fix and a CCVS1 frame every 100 ms; between two reports 0.2 s
    // apart that is 2 of each, give or take one at the ends.
    for rate in [&r["gnss"]["fixes_per_s"], &r["speed"]["samples_per_s"]] {
        let rate = rate.as_f64().expect("a rate");
        assert!((4.0..=16.0).contains(&rate), "{rate} per s");
    }
    assert_eq!(r["gnss"]["fix"], "3D");
    assert_eq!(r["gnss"]["satellites"], 12);
    assert_eq!(r["bus"]["bus_off"], 0);
    let rec = &r["recording"];
    let file = rec["file"].as_str().expect("a recording file");
    assert!(
        dir.join("rec").join(file).exists(),
        "{file} not in the record folder"
    );
    assert!(rec["frames_received"].as_u64().expect("frames") > 0);
    assert!(rec["disk_floor_bytes"] == 1024 * 1024, "{rec}");
    assert_eq!(v["uplink"], Value::Null);

    // The text view through a pipe (no terminal): readable, no screen control codes.
    let out = status(&dir, &["--once"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).expect("UTF-8 text");
    assert!(text.starts_with("driveby status: OK\n"), "{text}");
    assert!(!text.contains('\x1b'), "{text:?}");
    for needle in [
        "acquire    running",
        "processor  running",
        "J1939 SA 0x00",
        "fix 3D, 12 satellites",
        "uplink     no uplink",
    ] {
        assert!(text.contains(needle), "`{needle}` missing from:\n{text}");
    }
    let node_lines: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("1 ") || l.starts_with("2 "))
        .collect();
    assert_eq!(node_lines.len(), 2, "{text}");
    assert!(node_lines.iter().all(|l| l.contains(" alive ")), "{text}");
}

#[test]
fn a_silent_node_fails_the_check_naming_the_node() {
    let scratch = setup("silent");
    let dir = scratch.dir.clone();
    let route = firmware().join("demo/silent-rear-node.toml");
    let _acquire = start_acquire(&dir, &route);
    let out = status(&dir, &["--json"]);
    let v = json(&out);
    assert_eq!(out.status.code(), Some(69), "{v}");
    assert_eq!(v["exit_status"], 69);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    assert!(
        lines
            .contains(&"problem: node 2 (rear axle) is silent: no sample since the daemon started"),
        "{stderr}"
    );
    assert!(!stderr.contains("node 1"), "{stderr}");
    let problems = v["problems"].as_array().expect("problems");
    let about: Vec<&str> = problems.iter().filter_map(|p| p["what"].as_str()).collect();
    assert!(about.contains(&"node 2"), "{about:?}");
    let nodes = v["acquire"]["report"]["nodes"].as_array().expect("nodes");
    let alive: Vec<(u64, bool)> = nodes
        .iter()
        .filter_map(|n| Some((n["node"].as_u64()?, n["alive"].as_bool()?)))
        .collect();
    assert_eq!(alive, [(1, true), (2, false)]);
}

#[test]
fn with_nothing_running_status_says_the_daemon_is_not_running() {
    let scratch = setup("none");
    let dir = scratch.dir.clone();
    let out = driveby()
        .arg("status")
        .arg("--config")
        .arg(dir.join("acquire.toml"))
        .args(["--json", "--wait", "0.5"])
        .output()
        .expect("run driveby status");
    assert_eq!(out.status.code(), Some(69));
    let v = json(&out);
    assert_eq!(v["acquire"]["running"], false);
    assert_eq!(v["acquire"]["report"], Value::Null);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("problem: acquisition daemon not running"),
        "{stderr}"
    );
    assert!(
        stderr.contains("problem: processor not running"),
        "{stderr}"
    );
    // The health service it opened went with it: only iceoryx2's global counter is left.
    let left: Vec<String> = scratch
        .shm_files()
        .into_iter()
        .filter(|f| !f.ends_with(".global_mgmt"))
        .collect();
    assert_eq!(left, Vec::<String>::new());
}
