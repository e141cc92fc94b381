//! Results store: migrations from an older schema keep data (among them a frozen database
//! made with the first release's schema, version 2), a migration killed half-way is redone on
//! the next start, WAL journal, and a writer killed with SIGKILL mid-write leaves a consistent
//! database with every committed crossing.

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

/// `data/store_v2.sqlite` was made once, outside this code, by running the version 1 and 2
/// migration SQL of the first release (taken from git history) with python's sqlite3 and
/// inserting four crossings by hand: two of them the same crossing stored twice (ids 1 and 3,
/// the duplicate earlier versions allowed), each with indicators, quality and change rows,
/// a stopped crossing of another bridge with quality only, and one baseline.
fn frozen_v2(dir: &std::path::Path) -> std::path::PathBuf {
    let frozen = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/store_v2.sqlite");
    let path = dir.join("v2.sqlite");
    std::fs::copy(frozen, &path).expect("copy the frozen database");
    path
}

fn rows(path: &std::path::Path, sql: &str) -> Vec<Vec<rusqlite::types::Value>> {
    let c = rusqlite::Connection::open(path).expect("open");
    let mut stmt = c.prepare(sql).expect(sql);
    let n = stmt.column_count();
    stmt.query_map([], |r| (0..n).map(|i| r.get(i)).collect())
        .expect(sql)
        .collect::<Result<_, _>>()
        .expect(sql)
}

/// What the frozen database must hold after migrating to the current version: every row but
/// the duplicate's (id 3), values untouched, the old change rows under their new name and the
/// baseline's statistics under theirs.
fn assert_migrated_v2(path: &std::path::Path) {
    use rusqlite::types::Value::{Integer as I, Null, Real as R, Text as T};
    let t = |s: &str| T(s.into());
    let version: i64 = rusqlite::Connection::open(path)
        .expect("open")
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .expect("version");
    assert_eq!(version, schema::current_version());
    assert_eq!(
        rows(
            path,
            "SELECT id, bridge_id, t_enter_ns, t_exit_ns, outcome, complete, direction, \
             speed_mps, lag_s, samples, truth_damping, report_json FROM crossings ORDER BY id"
        ),
        vec![
            vec![
                I(1),
                t("demo-15m"),
                I(6_000_000_000),
                I(7_500_000_000),
                t("complete"),
                I(1),
                I(1),
                R(20.0),
                R(0.1),
                I(3000),
                R(0.02),
                t(r#"{"bridge_id":"demo-15m","v":1}"#)
            ],
            vec![
                I(2),
                t("demo-15m"),
                I(9_000_000_000),
                I(10_400_000_000),
                t("complete"),
                I(1),
                I(-1),
                R(21.5),
                Null,
                I(2900),
                Null,
                t(r#"{"bridge_id":"demo-15m","v":2}"#)
            ],
            vec![
                I(4),
                t("other"),
                I(6_000_000_000),
                I(7_000_000_000),
                t("stopped"),
                I(0),
                I(1),
                R(3.0),
                Null,
                I(0),
                Null,
                t(r#"{"bridge_id":"other","v":4}"#)
            ],
        ]
    );
    assert_eq!(
        rows(
            path,
            "SELECT crossing_id, peak_freq_hz, peak_psd FROM indicators ORDER BY 1"
        ),
        vec![
            vec![I(1), R(5.6 + 1.0 / 100.0), R(1e-3 * 1.0)],
            vec![I(2), R(5.6 + 2.0 / 100.0), R(1e-3 * 2.0)]
        ]
    );
    assert_eq!(
        rows(
            path,
            "SELECT crossing_id, flags, gnss_poor_fixes FROM quality ORDER BY 1"
        ),
        vec![
            vec![I(1), t("[]"), I(0)],
            vec![I(2), t("[]"), I(0)],
            vec![I(4), t(r#"["stopped"]"#), I(2)],
        ]
    );
    assert_eq!(
        rows(
            path,
            "SELECT crossing_id, value_log10, z FROM change_log10_peak ORDER BY 1"
        ),
        vec![
            vec![I(1), R(-3.0 + 1.0 / 10.0), R(0.5)],
            vec![I(2), R(-3.0 + 2.0 / 10.0), R(1.0)]
        ]
    );
    assert!(rows(path, "SELECT * FROM change").is_empty());
    assert!(rows(path, "SELECT * FROM damping").is_empty());
    assert_eq!(
        rows(
            path,
            "SELECT bridge_id, n, mean, std, indicator FROM baselines"
        ),
        vec![vec![t("demo-15m"), I(12), R(-3.1), R(0.05), Null]]
    );
}

#[test]
fn a_frozen_version_2_database_migrates_with_its_rows() {
    let dir = scratch("store-frozen");
    let path = frozen_v2(&dir);
    let before: i64 = rusqlite::Connection::open(&path)
        .expect("open")
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .expect("version");
    assert_eq!(before, 2, "the frozen file is version 2");
    let store = Store::open(&path).expect("migrates");
    assert!(store.integrity_ok().expect("check"));
    drop(store);
    assert_migrated_v2(&path);
    // A second start finds nothing to do and changes nothing.
    drop(Store::open(&path).expect("reopens"));
    assert_migrated_v2(&path);
    let _ = std::fs::remove_dir_all(dir);
}

/// A process killed in the middle of migration 3 (its first two statements run inside the
/// migration's transaction, then SIGKILL) leaves the database at version 2, and the next
/// start migrates it as if nothing had happened. The half migration is run by python's
/// sqlite3 in a child that says when it is half-way, so the kill lands there, not by timing.
#[test]
fn a_migration_killed_half_way_is_redone_on_the_next_start() {
    use std::io::{BufRead, BufReader};
    let dir = scratch("store-half-migrated");
    let path = frozen_v2(&dir);
    let python = std::env::var("DRIVEBY_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = "import sqlite3, sys\n\
        c = sqlite3.connect(sys.argv[1], isolation_level=None)\n\
        c.execute('BEGIN')\n\
        c.execute('ALTER TABLE change RENAME TO change_log10_peak')\n\
        c.execute('CREATE TABLE damping (crossing_id INTEGER PRIMARY KEY)')\n\
        print('half-way', flush=True)\n\
        sys.stdin.read()\n";
    let mut child = std::process::Command::new(&python)
        .args(["-c", script])
        .arg(&path)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run `{python}`: {e}"));
    let mut line = String::new();
    BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("read");
    assert_eq!(line.trim(), "half-way");
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    let store = Store::open(&path).expect("migrates after the crash");
    assert!(store.integrity_ok().expect("check"));
    drop(store);
    assert_migrated_v2(&path);
    // The damping table is migration 3's, not the killed one's.
    let cols = rows(
        &path,
        "SELECT name FROM pragma_table_info('damping') ORDER BY cid",
    );
    assert_eq!(cols.len(), 6, "{cols:?}");
    let _ = std::fs::remove_dir_all(dir);
}
