//! The MCAP recorder: python `mcap` reads a recording and its topics, rotation by size makes
//! several complete files, and a recorder killed with SIGKILL leaves a file whose complete
//! chunks read back and that `recover` turns into a valid recording.

mod common;

use std::process::Command;
use std::time::Duration;

use driveby_acquire::recorder::Recorder;
use driveby_acquire::recover::recover;
use driveby_wire::topics;

fn python_read(path: &std::path::Path) -> serde_json::Value {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_recording.py");
    let out = Command::new("python3").arg(script).arg(path).output();
    let out = match out {
        Ok(o) => o,
        Err(e) => panic!("python3 is needed for this test and could not run: {e}"),
    };
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("No module named 'mcap'"),
        "the python `mcap` package is missing: `pip install mcap`"
    );
    assert!(
        out.status.success(),
        "python mcap failed on {}: {stderr}",
        path.display()
    );
    serde_json::from_slice(&out.stdout).expect("script prints JSON")
}

#[test]
fn python_mcap_reads_a_recording_and_its_topics() {
    let dir = common::scratch("python");
    let path = dir.join("sim.mcap");
    let summary = common::record(&mut common::sim_source(&[3], 0.0), &path);
    let v = python_read(&path);
    println!("{v}");
    let count = |t: &str| v["counts"][t].as_u64().unwrap_or(0);
    assert_eq!(count("/can/frames"), summary.counters.frames);
    assert_eq!(count("/trailer/accel"), summary.accel_batches);
    assert_eq!(count("/gnss/fix"), summary.gnss_fixes);
    assert_eq!(count("/vehicle/speed"), summary.speed_samples);
    assert_eq!(count("/sim/truth"), 1);
    assert!(count("/acquire/health") >= 2);
    assert_eq!(v["bad_log_time"], 0);
    for t in topics::ALL {
        assert_eq!(v["encodings"][t.name][0], "json", "{}", t.name);
        assert_eq!(v["encodings"][t.name][1], "jsonschema", "{}", t.name);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rotation_by_size_makes_several_complete_files() {
    let dir = common::scratch("rotate");
    let mut opts = common::recorder_options();
    opts.rotate_size_bytes = 64 * 1024;
    opts.chunk_size_bytes = 16 * 1024;
    let mut rec = Recorder::in_dir(&dir, opts, "test").expect("recorder");
    let n = 20_000u64;
    for i in 0..n {
        let msg = topics::VehicleSpeedMsg {
            t_ns: common::T0_NS + i * 1_000_000,
            speed_mps: 20.0 + (i % 7) as f64 * 0.013,
            source: topics::SpeedSource::Ccvs,
        };
        rec.write(topics::VEHICLE_SPEED, msg.t_ns, &msg)
            .expect("write");
    }
    let files = rec.finish().expect("finish");
    println!("{} files", files.len());
    assert!(files.len() >= 3, "{} files", files.len());
    let mut total = 0;
    for f in &files {
        let v = python_read(f);
        total += v["counts"]["/vehicle/speed"].as_u64().unwrap_or(0);
        let size = std::fs::metadata(f).expect("file").len();
        assert!(
            size < 2 * 64 * 1024 + 32 * 1024,
            "{} is {size} bytes",
            f.display()
        );
    }
    assert_eq!(total, n, "every message in exactly one file");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The child side of the SIGKILL test: records forever, flushing every 100 ms.
#[test]
#[ignore = "run by sigkill_leaves_readable_chunks_and_recover_repairs_them"]
fn sigkill_child() {
    let Ok(path) = std::env::var("DRIVEBY_SIGKILL_CHILD") else {
        return;
    };
    let mut opts = common::recorder_options();
    opts.flush_interval = Duration::from_millis(100);
    let mut rec = Recorder::single_file(std::path::Path::new(&path), opts, "child");
    for i in 0u64.. {
        let msg = topics::VehicleSpeedMsg {
            t_ns: common::T0_NS + i * 1_000_000,
            speed_mps: 20.0,
            source: topics::SpeedSource::Ccvs,
        };
        rec.write(topics::VEHICLE_SPEED, msg.t_ns, &msg)
            .expect("write");
        if i % 100 == 0 {
            rec.tick().expect("tick");
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

#[test]
fn sigkill_leaves_readable_chunks_and_recover_repairs_them() {
    let dir = common::scratch("sigkill");
    let path = dir.join("killed.mcap");
    let exe = std::env::current_exe().expect("test binary");
    let mut child = Command::new(exe)
        .args(["--exact", "sigkill_child", "--ignored", "--nocapture"])
        .env("DRIVEBY_SIGKILL_CHILD", &path)
        .spawn()
        .expect("spawn child");
    std::thread::sleep(Duration::from_millis(1500));
    // Child::kill sends SIGKILL.
    child.kill().expect("kill child");
    let _ = child.wait();
    let counts = common::topic_counts(&path);
    let readable = counts.get("/vehicle/speed").copied().unwrap_or(0);
    println!("killed file: {readable} readable messages");
    assert!(readable > 1000, "complete chunks read back: {readable}");
    let fixed = dir.join("recovered.mcap");
    let report = recover(&path, &fixed).expect("recover");
    assert_eq!(report.messages as usize, readable);
    let v = python_read(&fixed);
    assert_eq!(
        v["counts"]["/vehicle/speed"].as_u64(),
        Some(readable as u64)
    );
    assert!(
        v["chunks"].as_u64().unwrap_or(0) >= 1,
        "recovered file has a summary"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
