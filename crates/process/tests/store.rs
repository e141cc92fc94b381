//! Results store: migrations from an older schema keep data, WAL journal, and a writer killed
//! with SIGKILL mid-write leaves a consistent database with every committed crossing.

mod support;

use std::time::Duration;

use driveby_process::processor::{Output, Processor};
use driveby_process::recording::feed_message;
use driveby_process::report::CrossingReport;
use driveby_process::store::{Store, StoreWriter, schema};
use driveby_wire::config::{ProcessConfig, TrailerConfig};
use support::{Run, T0_NS, demo_bridge, scratch, simulate, streams};

fn one_report() -> CrossingReport {
    let bridge = demo_bridge();
    let trailer = TrailerConfig::default();
    let run = Run::default();
    let c = simulate(&run);
    let mut p = Processor::new(
        std::slice::from_ref(&bridge),
        &trailer,
        &ProcessConfig::default(),
    );
    for m in streams(&c, &run, &bridge, &trailer, T0_NS) {
        feed_message(m.topic().name, &m.json(), &mut p);
    }
    p.finish();
    p.take_outputs()
        .into_iter()
        .find_map(|o| match o {
            Output::Report(r) => Some(*r),
            _ => None,
        })
        .expect("a report")
}

#[test]
fn migrations_upgrade_an_old_file_and_keep_its_rows() {
    let dir = scratch("migrate");
    let path = dir.join("old.sqlite");
    {
        // A version-1 file, as the first release wrote it.
        let conn = rusqlite::Connection::open(&path).expect("open");
        conn.execute_batch(schema::MIGRATIONS[0])
            .expect("v1 schema");
        conn.pragma_update(None, "user_version", 1)
            .expect("version");
        conn.execute(
            "INSERT INTO crossings (bridge_id, t_enter_ns, t_exit_ns, outcome, complete, direction,
               speed_mps, fs_hz, samples, report_json) VALUES ('demo-15m', 1, 2, 'stopped', 0, 1, 0.0, 0.0, 0, '{}')",
            [],
        )
        .expect("row");
    }
    let mut store = Store::open(&path).expect("migrates");
    assert_eq!(
        store.schema_version().expect("version"),
        schema::current_version()
    );
    assert_eq!(store.journal_mode().expect("mode"), "wal");
    assert_eq!(store.count().expect("count"), 1);
    let r = one_report();
    let id = store.insert(&r).expect("insert");
    // JSON keeps the report to the last digit or so of each float.
    let back = store.report(id).expect("read").expect("stored");
    assert_eq!(
        (&back.bridge_id, back.t_enter_ns, back.outcome),
        (&r.bridge_id, r.t_enter_ns, r.outcome)
    );
    let (a, b) = (back.peak_psd.expect("peak"), r.peak_psd.expect("peak"));
    assert!(((a - b) / b).abs() < 1e-12);
    let h = store.history("demo-15m").expect("history");
    assert_eq!(h.len(), 2);
    assert_eq!(h[1].peak_psd, r.peak_psd);
    let d = r.damping.expect("damping indicator");
    assert_eq!(h[1].damping_value, Some(d.value));
    assert_eq!(h[1].damping_indicator.as_deref(), Some("excitation_norm"));
    drop(store);
    // A file from the future is refused, not damaged.
    {
        let conn = rusqlite::Connection::open(&path).expect("open");
        conn.pragma_update(None, "user_version", 99)
            .expect("version");
    }
    assert!(Store::open(&path).is_err());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn version_2_change_rows_are_kept_and_its_baselines_rebuilt() {
    let dir = scratch("migrate-v2");
    let path = dir.join("v2.sqlite");
    {
        // A version-2 file: log10-peak change rows and a baseline in the old snapshot format.
        let conn = rusqlite::Connection::open(&path).expect("open");
        conn.execute_batch(schema::MIGRATIONS[0]).expect("v1");
        conn.execute_batch(schema::MIGRATIONS[1]).expect("v2");
        conn.pragma_update(None, "user_version", 2)
            .expect("version");
        conn.execute_batch(
            "INSERT INTO crossings (id, bridge_id, t_enter_ns, t_exit_ns, outcome, complete,
                direction, speed_mps, fs_hz, samples, report_json)
             VALUES (1, 'demo-15m', 1, 2, 'complete', 1, 1, 20.0, 1000.0, 900, '{}');
             INSERT INTO change VALUES (1, -3.2, -1.5, -0.2, 0.01, 1);
             INSERT INTO baselines VALUES ('demo-15m', 5, -3.0, 0.05,
                '{\"bridge_id\":\"demo-15m\",\"values_log10\":[-3.0],\"recent_log10\":[]}', 7);",
        )
        .expect("rows");
    }
    let store = Store::open(&path).expect("migrates");
    assert_eq!(
        store.schema_version().expect("version"),
        schema::current_version()
    );
    let kept: (f64, bool) = rusqlite::Connection::open(&path)
        .expect("open")
        .query_row(
            "SELECT shift_log10, warning FROM change_log10_peak WHERE crossing_id = 1",
            [],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .expect("the old change row");
    assert_eq!(kept, (-0.2, true));
    let stored = store.baselines().expect("baselines");
    assert!(stored.readable.is_empty());
    assert_eq!(stored.unreadable, vec!["demo-15m".to_string()]);
    let h = store.history("demo-15m").expect("history");
    assert_eq!((h.len(), h[0].warning, h[0].statistic), (1, None, None));
    let _ = std::fs::remove_dir_all(dir);
}

/// The child side of the kill test: writes reports until killed.
#[test]
fn child_writer_until_killed() {
    let Ok(path) = std::env::var("DRIVEBY_STORE_CHILD_DB") else {
        return;
    };
    let mut r = one_report();
    let writer = StoreWriter::spawn(&path, 64).expect("writer");
    let marker = format!("{path}.started");
    std::fs::write(&marker, b"1").expect("marker");
    loop {
        // A new crossing each time: the store keeps one row per crossing.
        r.t_enter_ns += 1;
        if !writer.submit(&r) {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

#[test]
fn database_survives_kill_9_mid_write() {
    let dir = scratch("kill9");
    let path = dir.join("live.sqlite");
    let exe = std::env::current_exe().expect("test binary");
    let mut child = std::process::Command::new(exe)
        .args(["child_writer_until_killed", "--exact", "--nocapture"])
        .env("DRIVEBY_STORE_CHILD_DB", &path)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("child");
    // Kill it once it has committed crossings and is still writing: poll the file read-only
    // until 50 rows are in (a generous deadline, not a guess at how long that takes).
    let committed = || {
        let flags = rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY;
        rusqlite::Connection::open_with_flags(&path, flags)
            .and_then(|c| {
                c.busy_timeout(Duration::from_secs(5))?;
                c.query_row("SELECT count(*) FROM crossings", [], |r| r.get::<_, i64>(0))
            })
            .unwrap_or(0)
    };
    let t0 = std::time::Instant::now();
    while committed() < 50 {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the child committed no 50 crossings in 2 minutes"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    let store = Store::open(&path).expect("reopens after kill -9");
    assert!(store.integrity_ok().expect("check"));
    let n = store.count().expect("count");
    eprintln!("crossings committed before SIGKILL: {n}");
    assert!(n >= 50, "{n}");
    // Every committed crossing is whole: its quality row is there too.
    let h = store.history("demo-15m").expect("history");
    assert_eq!(h.len() as i64, n);
    assert!(
        h.iter()
            .all(|row| row.flags.is_some() && row.peak_psd.is_some())
    );
    let _ = std::fs::remove_dir_all(dir);
}
