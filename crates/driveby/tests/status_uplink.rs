//! `driveby status` shows the uplink's backlog: the reports in the results store that the
//! uplink's state file does not list as acknowledged, once with `--json` and `--once` and in the
//! live view. The store is filled by `driveby analyze --db`; acknowledgements are written with
//! the uplink's own state API, as the uplink records them.
#![cfg(feature = "uplink")]

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc::channel;
use std::time::Duration;

use driveby_fleet::uplink::state::{Acked, State};
use serde_json::Value;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

struct Scratch {
    dir: PathBuf,
    prefix: String,
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&self.prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A results store with the crossings of three recordings; process.toml, iceoryx2.toml (a
/// world of its own) and uplink.toml beside it. Returns the reports analyze printed.
fn setup() -> (Scratch, Vec<Value>) {
    let pid = std::process::id();
    let dir = std::env::temp_dir().join(format!("driveby-status-uplink-{pid}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("iox")).expect("scratch dir");
    let scratch = Scratch {
        dir: dir.clone(),
        prefix: format!("stu-{pid}-"),
    };
    let fw = repo().join("firmware-config");
    let services = std::fs::read_to_string(fw.join("iceoryx2.toml")).expect("iceoryx2.toml");
    let ice = format!(
        "root_path = {:?}\nprefix = {:?}\n{services}",
        dir.join("iox").display().to_string(),
        scratch.prefix
    );
    std::fs::write(dir.join("iceoryx2.toml"), ice).expect("write iceoryx2.toml");
    std::fs::write(
        dir.join("process.toml"),
        "iceoryx2 = \"iceoryx2.toml\"\n\n[store]\npath = \"results.sqlite\"\n",
    )
    .expect("write process.toml");
    std::fs::write(
        dir.join("uplink.toml"),
        format!(
            "fleet = \"acme\"\ntrailer = \"t1\"\nstore = {:?}\nstate = {:?}\n\
             servers = [\"nats://127.0.0.1:4222\"]\nbacklog_warn = 2\n",
            dir.join("results.sqlite").display().to_string(),
            dir.join("uplink.sqlite").display().to_string()
        ),
    )
    .expect("write uplink.toml");
    let db = dir.join("results.sqlite");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_driveby"));
    cmd.args(["analyze", "--json", "--db"]).arg(&db);
    for f in ["d2-v20-A.mcap", "d2-v20-B.mcap", "d5-v20-A.mcap"] {
        cmd.arg(repo().join("replay").join(f));
    }
    let out = cmd.output().expect("run analyze");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reports: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON line"))
        .collect();
    assert_eq!(reports.len(), 3);
    (scratch, reports)
}

fn status(dir: &Path) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_driveby"));
    cmd.arg("status")
        .arg("--process-config")
        .arg(dir.join("process.toml"))
        .arg("--uplink-config")
        .arg(dir.join("uplink.toml"));
    cmd
}

fn json_status(dir: &Path) -> Value {
    let out = status(dir)
        .args(["--json", "--wait", "0"])
        .output()
        .expect("run status");
    // No daemon runs here: status 69, but the snapshot is printed all the same.
    assert_eq!(out.status.code(), Some(69));
    serde_json::from_slice(&out.stdout).expect("status --json")
}

#[test]
fn status_shows_the_uplinks_backlog_in_json_once_and_live() {
    let (scratch, reports) = setup();
    let dir = scratch.dir.clone();

    // The uplink has not run: every stored report is unsent.
    let v = json_status(&dir);
    let u = &v["uplink"];
    assert_eq!(u["backlog"], 3, "{v}");
    assert_eq!(u["sent"], 0, "{v}");
    assert_eq!(u["state_exists"], false, "{v}");
    assert!(
        v["warnings"]
            .as_array()
            .is_some_and(|w| w.iter().any(|p| p["what"] == "uplink"
                && p["message"]
                    .as_str()
                    .is_some_and(|m| m.starts_with("3 reports")))),
        "3 > backlog_warn = 2 is a warning: {v}"
    );
    assert!(
        !v["problems"]
            .as_array()
            .is_some_and(|p| p.iter().any(|p| p["what"] == "uplink")),
        "a backlog is no installer's problem: {v}"
    );

    // The hub acknowledges the first stored crossing (row 1).
    let mut state = State::open(&dir.join("uplink.sqlite")).expect("state file");
    let first = &reports[0];
    state
        .settle(
            &[Acked {
                bridge_id: first["bridge_id"].as_str().expect("id").to_string(),
                t_enter_ns: first["t_enter_ns"].as_u64().expect("t"),
                source_row: 1,
                stream_seq: 1,
                duplicate: false,
            }],
            &[],
            1,
        )
        .expect("settle");
    drop(state);
    let v = json_status(&dir);
    assert_eq!(v["uplink"]["backlog"], 2, "{v}");
    assert_eq!(v["uplink"]["sent"], 1, "{v}");
    assert_eq!(v["uplink"]["state_exists"], true, "{v}");

    let out = status(&dir)
        .args(["--once", "--wait", "0"])
        .output()
        .expect("status --once");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("backlog 2 reports unsent, 1 sent"), "{text}");

    // The live view: the same line on its screen; SIGTERM ends it with the judgement's status.
    let mut child = status(&dir)
        .args(["--interval", "0.2"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("live status");
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
        {
            if line.contains("backlog 2 reports unsent, 1 sent") {
                let _ = tx.send(());
            }
        }
    });
    let seen = rx.recv_timeout(Duration::from_secs(60));
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let exit = child.wait().expect("wait");
    assert!(seen.is_ok(), "the live view shows the backlog");
    assert_eq!(exit.code(), Some(69));
}
