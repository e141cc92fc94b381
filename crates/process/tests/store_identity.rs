//! A crossing is stored once: analysing the same recording twice (as `driveby analyze --db`
//! does, a fresh processor each time), or replaying it twice into a processor resumed from the
//! store (as `driveby process` does), stores no second row and puts no crossing twice into a
//! baseline; a database that already holds duplicates migrates to its first of each.

mod support;

use driveby_process::processor::{Output, Processor};
use driveby_process::recording::feed_message;
use driveby_process::store::{Store, schema};
use driveby_wire::config::{ProcessConfig, TrailerConfig};
use support::{Msg, Run, T0_NS, demo_bridge, scratch, simulate, streams};

/// Two crossings of the demo bridge, 100 s apart (the same simulated data at two times).
fn recording() -> Vec<Msg> {
    let bridge = demo_bridge();
    let trailer = TrailerConfig::default();
    let run = Run::default();
    let c = simulate(&run);
    let mut msgs = streams(&c, &run, &bridge, &trailer, T0_NS);
    msgs.extend(streams(
        &c,
        &run,
        &bridge,
        &trailer,
        T0_NS + 100_000_000_000,
    ));
    msgs
}

fn processor() -> Processor {
    Processor::new(
        std::slice::from_ref(&demo_bridge()),
        &TrailerConfig::default(),
        &ProcessConfig::default(),
    )
}

/// Feeds `msgs` and stores every output as the commands do; returns (reports, rows added).
fn feed_and_store(p: &mut Processor, msgs: &[Msg], store: &mut Store) -> (usize, usize) {
    for m in msgs {
        feed_message(m.topic().name, &m.json(), p);
    }
    p.finish();
    let (mut reports, mut added) = (0, 0);
    for o in p.take_outputs() {
        match o {
            Output::Report(r) => {
                reports += 1;
                added += usize::from(store.insert_if_new(&r).expect("insert").is_some());
            }
            Output::Baseline(b) => store.save_baseline(&b, 0).expect("baseline"),
            Output::Axle(_) => {}
        }
    }
    (reports, added)
}

fn stored_baseline_len(store: &Store) -> usize {
    let b = store.baselines().expect("baselines");
    b.readable.first().map_or(0, |s| s.values.len())
}

#[test]
fn analysing_the_same_recording_twice_stores_each_crossing_once() {
    let dir = scratch("identity-analyze");
    let mut store = Store::open(dir.join("r.sqlite")).expect("open");
    let msgs = recording();
    let (reports, added) = feed_and_store(&mut processor(), &msgs, &mut store);
    assert_eq!((reports, added), (2, 2));
    assert_eq!(stored_baseline_len(&store), 2, "both crossings are usable");
    let (reports, added) = feed_and_store(&mut processor(), &msgs, &mut store);
    assert_eq!(
        (reports, added),
        (2, 0),
        "the second analysis stores nothing"
    );
    assert_eq!(store.count().expect("count"), 2);
    assert_eq!(stored_baseline_len(&store), 2);
    let first = store.history(&demo_bridge().id).expect("history");
    let again = store.insert(&store.report(first[0].id).expect("read").expect("stored"));
    assert_eq!(
        again.expect("insert"),
        first[0].id,
        "a duplicate names the stored row"
    );

    // The same file twice in one analysis (`analyze a.mcap a.mcap`).
    let mut p = processor();
    let mut twice = msgs.clone();
    twice.extend(msgs.iter().cloned());
    let (reports, _) = feed_and_store(&mut p, &twice, &mut store);
    assert_eq!(reports, 4);
    let b = p.baseline(&demo_bridge().id).expect("a baseline");
    assert_eq!(b.values.len(), 2, "the repeat does not enter the baseline");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_replay_into_a_resumed_processor_changes_no_baseline() {
    let dir = scratch("identity-replay");
    let mut store = Store::open(dir.join("r.sqlite")).expect("open");
    let msgs = recording();
    let mut p = processor();
    store.resume(&mut p).expect("resume an empty store");
    feed_and_store(&mut p, &msgs, &mut store);
    assert_eq!(stored_baseline_len(&store), 2);

    // What an older processor did: baselines restored, stored crossings unknown.
    let mut blind = processor();
    let restored = store.baselines().expect("baselines").readable;
    assert!(blind.restore_baselines(&restored).is_empty());
    for m in &msgs {
        feed_message(m.topic().name, &m.json(), &mut blind);
    }
    blind.finish();
    let poisoned = blind.baseline(&demo_bridge().id).expect("baseline");
    assert_eq!(
        poisoned.values.len(),
        4,
        "without identities the replay counts twice"
    );

    let mut p = processor();
    let resumed = store.resume(&mut p).expect("resume");
    assert_eq!((resumed.restored, resumed.known_crossings), (1, 2));
    let before = p.baseline(&demo_bridge().id).expect("restored baseline");
    let (reports, added) = feed_and_store(&mut p, &msgs, &mut store);
    assert_eq!((reports, added), (2, 0));
    let after = p.baseline(&demo_bridge().id).expect("baseline");
    assert_eq!(after, before, "the replay changes no baseline");
    assert_eq!(stored_baseline_len(&store), 2);
    assert_eq!(store.count().expect("count"), 2);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_database_with_duplicates_migrates_to_the_first_of_each() {
    let dir = scratch("identity-migrate");
    let path = dir.join("v3.sqlite");
    {
        let conn = rusqlite::Connection::open(&path).expect("open");
        for sql in &schema::MIGRATIONS[..3] {
            conn.execute_batch(sql).expect("v1..v3");
        }
        conn.pragma_update(None, "user_version", 3)
            .expect("version");
        for (id, bridge, t) in [
            (1, "b", 10),
            (2, "b", 10),
            (3, "b", 20),
            (4, "c", 10),
            (5, "b", 20),
        ] {
            conn.execute(
                "INSERT INTO crossings (id, bridge_id, t_enter_ns, t_exit_ns, outcome, complete,
                    direction, speed_mps, fs_hz, samples, report_json)
                 VALUES (?1, ?2, ?3, ?3 + 1, 'complete', 1, 1, 20.0, 1000.0, 900, '{}')",
                rusqlite::params![id, bridge, t],
            )
            .expect("crossing");
            conn.execute(
                "INSERT INTO quality VALUES (?1, '[]', 0, 0, 0.0, 0, 0, 0.01, 10, 0, 0.0)",
                [id],
            )
            .expect("quality");
            conn.execute(
                "INSERT INTO damping VALUES (?1, 'excitation_norm', ?2, 1.0, 1.0, 900)",
                rusqlite::params![id, id as f64],
            )
            .expect("damping");
        }
    }
    let store = Store::open(&path).expect("migrates");
    assert_eq!(
        store.schema_version().expect("v"),
        schema::current_version()
    );
    drop(store);
    let conn = rusqlite::Connection::open(&path).expect("open");
    let ids = |table: &str, col: &str| -> Vec<i64> {
        let mut st = conn
            .prepare(&format!("SELECT {col} FROM {table} ORDER BY {col}"))
            .expect("query");
        st.query_map([], |r| r.get(0))
            .expect("rows")
            .collect::<Result<_, _>>()
            .expect("ids")
    };
    assert_eq!(
        ids("crossings", "id"),
        vec![1, 3, 4],
        "the first of each identity"
    );
    assert_eq!(ids("quality", "crossing_id"), vec![1, 3, 4]);
    assert_eq!(ids("damping", "crossing_id"), vec![1, 3, 4]);
    let again = conn.execute(
        "INSERT INTO crossings (bridge_id, t_enter_ns, t_exit_ns, outcome, complete, direction,
            speed_mps, fs_hz, samples, report_json)
         VALUES ('b', 10, 11, 'complete', 1, 1, 20.0, 1000.0, 900, '{}')",
        [],
    );
    assert!(again.is_err(), "the identity is UNIQUE in the schema");
    let _ = std::fs::remove_dir_all(dir);
}
