//! A simulated fleet through the whole chain: 20 trailers of two vehicle types with their own
//! payloads over 5 bridges, one with a damping step, every crossing simulated and read by the
//! processor's analysis into the trailer's results store (driveby_study::fleet, what `driveby
//! fleet simulate` runs), then real uplinks, the 3-node NATS JetStream cluster and an ingest
//! worker into PostgreSQL, where the fleet statistic judges the bridges. Every report arrives
//! once, the damaged bridge alarms, the others do not; every crossing's raw window, cut by the
//! uplink from the trailer's recordings, reaches its bucket (one read back with python `mcap`).
//! An ignored bench runs a large fleet the same way and measures it (BENCHMARKS.md).

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::bench::{load_average, progress, quantile, unix_now_s};
use common::{FLEET, NatsCluster, Postgres, TempDir, User, fleet_rows, uplink_config, wait_for};
use driveby_fleet::config::FleetConfig;
use driveby_fleet::ingest::{IngestStats, run_worker};
use driveby_fleet::statistic::StatConfig;
use driveby_fleet::subjects::window_bucket;
use driveby_fleet::uplink::Uplink;
use driveby_fleet::uplink::state::State;
use driveby_fleet::uplink::window::window_of;
use driveby_process::store::Store;
use driveby_study::fleet::{FleetPlan, FleetRun, simulate_on};
use driveby_testkit::fleet::windows::{check_excerpt, fetch_window};
use tokio::sync::watch;

const LIMIT: Duration = Duration::from_secs(60);

/// 20 trailers (truck-trailers and quarter-pairs in turn), each crossing 2 of the 5 bridges a
/// day for 12 days; bridge 0 goes from 2 % to 8 % damping on day 7. So large a step because
/// the shipped indicator moves little with damping and 12 days give each trailer few crossings
/// to average: at 2 % -> 3 % this fleet does not alarm (final Z 3.2, a warning; the alarm is at 3.72),
/// at 2 % -> 5 % and 8 % its final Z was 4.5 and 4.4.
fn plan() -> FleetPlan {
    let mut p = FleetPlan::new(20, 5, 12);
    // The spans on which both vehicle types get a damping indicator from most crossings.
    p.spans_m = vec![25.0, 20.0, 19.0];
    p.route = 2;
    p.damaged = 1;
    p.from_day = 7;
    p.damaged_percent = 8.0;
    p.seed = 7;
    p.recordings = true;
    p
}

/// Each trailer's baseline is its first 6 usable crossings of a bridge, its current set the
/// last 4; an alarm at 1e-4 per evaluation, and every change evaluated.
fn statistic() -> StatConfig {
    StatConfig {
        baseline: 6,
        sliding: 4,
        draws: 9999,
        alarm_rate: 1e-4,
        evaluate_every: Duration::ZERO,
        ..StatConfig::default()
    }
}

/// Every stored crossing's (trailer, bridge, entry time), read back from the trailers' stores.
fn stored(run: &FleetRun) -> BTreeSet<(String, String, u64)> {
    let mut out = BTreeSet::new();
    for t in &run.trailers {
        let store = Store::open(&t.store).expect("a trailer's results store");
        for (b, at) in store.crossing_identities().expect("identities") {
            out.insert((t.id.clone(), b, at));
        }
    }
    out
}

#[tokio::test]
async fn a_simulated_fleet_arrives_once_and_only_the_damaged_bridge_alarms() {
    let dir = TempDir::new("sim-fleet");
    let plan = plan();
    let out = dir.path().join("fleet");
    // Before anything runs on this runtime: the simulation takes its threads (rayon).
    let run = simulate_on(&plan, &out, 0).expect("simulate");
    let want = stored(&run);
    assert_eq!(run.crossings, 20 * 2 * 12);
    assert_eq!(want.len(), run.stored);
    assert_eq!(run.stored, run.crossings, "every crossing stored once");
    let types: BTreeSet<&str> = run.trailers.iter().map(|t| t.vehicle.as_str()).collect();
    assert_eq!(types.len(), 2, "{types:?}");

    let mut users: Vec<User> = run.trailers.iter().map(|t| User::trailer(&t.id)).collect();
    users.push(User::ingest());
    let mut cluster = NatsCluster::start("sim-fleet", &users);
    let pg = Postgres::start("sim-fleet");
    let mut cfg = FleetConfig::new(cluster.urls(), User::ingest().credentials(), &pg.conn_str())
        .expect("fleet config");
    cfg.batch = 50;
    cfg.statistic = statistic();
    let stats = Arc::new(IngestStats::default());
    let (stop_tx, stop_rx) = watch::channel(false);
    let worker = {
        let (cfg, s, rx) = (cfg.clone(), Arc::clone(&stats), stop_rx.clone());
        tokio::spawn(async move {
            run_worker(&cfg, "sim", s, rx).await.expect("ingest worker");
        })
    };
    wait_for("the worker consuming", LIMIT, || async {
        (stats.consuming() == 1).then_some(())
    })
    .await;
    let uplinks: Vec<_> = run
        .trailers
        .iter()
        .map(|t| {
            let mut up = uplink_config(&cluster, dir.path(), &t.id, &t.store);
            up.recordings = t.recordings.clone();
            let rx = stop_rx.clone();
            tokio::spawn(async move {
                let u = Uplink::connect(up).await.expect("uplink connects");
                u.run(rx).await.expect("uplink runs");
            })
        })
        .collect();

    let pgc = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres");
    let n = want.len() as i64;
    // Stored, and every bridge's latest evaluation counting all of its crossings.
    wait_for("every report stored and evaluated", LIMIT, || async {
        let r = pgc
            .query_one(
                "SELECT (SELECT count(*) FROM crossings),
                        (SELECT coalesce(sum(n_crossings), 0)::int8 FROM bridge_states),
                        (SELECT count(*) FROM evaluation_queue)",
                &[],
            )
            .await
            .ok()?;
        let (rows, evaluated, queued): (i64, i64, i64) = (r.get(0), r.get(1), r.get(2));
        assert!(rows <= n, "{rows} rows, more than the {n} reports stored");
        (rows == n && evaluated == n && queued == 0).then_some(())
    })
    .await;
    let (rows, got) = fleet_rows(&pgc).await;
    assert_eq!(rows, n);
    assert_eq!(got, want, "the same identities end to end");
    assert_eq!(stats.duplicates(), 0);

    let alarmed: BTreeSet<String> = pgc
        .query(
            "SELECT DISTINCT bridge_id FROM alarms WHERE fleet = $1",
            &[&FLEET],
        )
        .await
        .expect("alarms")
        .iter()
        .map(|r| r.get(0))
        .collect();
    let damaged: BTreeSet<String> = run
        .bridges
        .iter()
        .filter(|b| b.damaged_from_day.is_some())
        .map(|b| b.id.clone())
        .collect();
    assert_eq!(damaged.len(), 1);
    assert_eq!(alarmed, damaged, "only the damaged bridge alarms");
    // Every bridge was judged by several trailers' statistics, not learning.
    let judged: Vec<(String, i32, Option<f64>, String)> = pgc
        .query(
            "SELECT bridge_id, n_trailers, statistic, state FROM bridge_states
             WHERE fleet = $1 ORDER BY bridge_id",
            &[&FLEET],
        )
        .await
        .expect("states")
        .iter()
        .map(|r| (r.get(0), r.get(1), r.get(2), r.get(3)))
        .collect();
    eprintln!("bridges (id, trailers compared, Z, state): {judged:?}");
    assert_eq!(judged.len(), 5, "{judged:?}");
    for (b, k, _, _) in &judged {
        assert!(*k >= 4, "{b} judged by {k} trailers");
    }

    // Every crossing's raw window, cut from its trailer's recordings, stored by the hub.
    wait_for("every raw window sent", LIMIT, || async {
        let (sent, lost) = windows(&run, dir.path());
        assert_eq!(lost, 0, "windows dropped, unavailable or unsendable");
        (sent == run.crossings as u64).then_some(())
    })
    .await;
    check_a_window(&run, &cfg).await;

    let _ = stop_tx.send(true);
    for u in uplinks {
        u.await.expect("uplink ends");
    }
    worker.await.expect("worker ends");
    cluster.kill_all();
}

/// Waits for the uplinks (started at `since`) to send the `n` backlog crossings' raw windows and
/// prints how long it took and their bytes: the excerpts (what crosses the link) and the
/// buckets' streams per replica.
async fn window_figures(
    run: &FleetRun,
    dir: &Path,
    js: &async_nats::jetstream::Context,
    n: u64,
    since: Instant,
) {
    loop {
        let (sent, lost) = windows(run, dir);
        assert_eq!(lost, 0, "windows dropped, unavailable or unsendable");
        if sent == n {
            break;
        }
        assert!(
            since.elapsed() < Duration::from_secs(3600),
            "windows too slow"
        );
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
    let s = since.elapsed().as_secs_f64();
    let (mut excerpts, mut stored, mut recorded) = (0u64, 0u64, 0u64);
    for t in &run.trailers {
        let bucket = js
            .get_object_store(window_bucket(FLEET, &t.id))
            .await
            .expect("the trailer's bucket");
        let mut list = bucket.list().await.expect("list");
        while let Some(o) = futures_util::StreamExt::next(&mut list).await {
            excerpts += o.expect("object info").size as u64;
        }
        stored += js
            .get_stream(format!("OBJ_{}", window_bucket(FLEET, &t.id)))
            .await
            .expect("the bucket's stream")
            .info()
            .await
            .expect("its info")
            .state
            .bytes;
        recorded += t.recording_bytes;
    }
    println!(
        "{n} raw windows stored {s:.1} s after the uplinks started ({:.0}/s, {:.1} MB/s of \
         excerpts); excerpt {:.0} B per crossing on the wire, {:.0} B per crossing in the \
         buckets' streams per replica; the daemon's recordings {:.0} B per crossing; load {}",
        n as f64 / s,
        excerpts as f64 / s / 1e6,
        excerpts as f64 / n as f64,
        stored as f64 / n as f64,
        recorded as f64 / run.crossings as f64,
        load_average()
    );
}

/// Raw windows the trailers' uplinks saw stored by the hub, and those they lost (dropped,
/// unavailable or unsendable), from each uplink's own state.
fn windows(run: &FleetRun, dir: &Path) -> (u64, u64) {
    let (mut sent, mut lost) = (0, 0);
    for t in &run.trailers {
        let state = dir.join(format!("{}.uplink.sqlite", t.id));
        if let Some(c) = State::open_read_only(&state)
            .ok()
            .flatten()
            .and_then(|s| s.window_counts().ok())
        {
            sent += c.sent;
            lost += c.dropped + c.unavailable + c.unsendable;
        }
    }
    (sent, lost)
}

/// The first trailer's first crossing's window, read from its bucket by the crossing's
/// identity and checked with python `mcap` against the crossing's recording: both axles,
/// speed, GNSS and the report, exactly the recorded messages of the report's window.
async fn check_a_window(run: &FleetRun, cfg: &FleetConfig) {
    let t = &run.trailers[0];
    let report = Store::open(&t.store)
        .expect("store")
        .report(1)
        .expect("read")
        .expect("the first crossing");
    let recordings = t.recordings.as_ref().expect("recordings");
    let mut files: Vec<PathBuf> = std::fs::read_dir(recordings)
        .expect("recordings")
        .map(|e| e.expect("entry").path())
        .collect();
    files.sort();
    assert_eq!(files.len(), t.crossings, "one recording a crossing");
    let (client, _) = driveby_fleet::connect::connect(&cfg.nats, "window reader")
        .await
        .expect("connect");
    let js = async_nats::jetstream::new(client);
    let bytes = fetch_window(&js, &t.id, &report.bridge_id, report.t_enter_ns).await;
    let excerpt = recordings.with_file_name("excerpt.mcap");
    std::fs::write(&excerpt, &bytes).expect("write excerpt");
    let v = check_excerpt(&excerpt, &files[0], &report);
    let counts = v["counts"].as_object().expect("counts");
    let (start, end) = window_of(&report);
    // The window is most of the record: 64-sample batches of both axles over it.
    let accel = counts["/trailer/accel"].as_u64().expect("accel count");
    let want = 2.0 * (end - start) as f64 / 64e6;
    assert!(
        (accel as f64 - want).abs() <= 4.0,
        "{accel} accel batches over {} s",
        (end - start) as f64 / 1e9
    );
}

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A large simulated fleet through real uplinks: `DRIVEBY_SIMFLEET_TRAILERS` (500) trailers over
/// `DRIVEBY_SIMFLEET_BRIDGES` (25) bridges, `DRIVEBY_SIMFLEET_ROUTE` (4) a day each, for
/// `DRIVEBY_SIMFLEET_DAYS` (5) days,
/// one bridge damped from day 3. All days but the last are copied into the trailers' live
/// stores (the processor's store code) and sent by the trailers' own uplinks (store polled every
/// `DRIVEBY_SIMFLEET_POLL_MS`, 1000) to the 3-node cluster before any worker runs; then one
/// worker, and two on a second durable consumer and database, take the stream, timed until every
/// report is stored and every bridge's latest evaluation (each change evaluated) counts all its
/// crossings. Then, with the two workers and the uplinks running, the last day is written into
/// the stores one report every `DRIVEBY_SIMFLEET_EVERY_MS` (10) ms across the fleet, each
/// report's latency measured from its store insert to its row's `received_at`. Bytes per
/// crossing: the envelope on the wire, the stream per replica, PostgreSQL per row, the trailer's
/// results store. With `DRIVEBY_SIMFLEET_WINDOWS=1` every crossing is also recorded as the
/// daemon records it and the uplinks cut and send the backlog's raw windows too: the time until
/// the last is stored, and their bytes on the wire and in the buckets' streams per replica.
/// `cargo test -p driveby-fleet --release --test simulated_fleet -- --ignored --nocapture`
#[tokio::test]
#[ignore = "a measurement: run by hand with --release --nocapture"]
async fn bench_a_large_simulated_fleet_through_uplinks_and_workers() {
    let trailers = env_or("DRIVEBY_SIMFLEET_TRAILERS", 500);
    let bridges = env_or("DRIVEBY_SIMFLEET_BRIDGES", 25);
    let days = env_or("DRIVEBY_SIMFLEET_DAYS", 5).max(2);
    let poll_ms = env_or("DRIVEBY_SIMFLEET_POLL_MS", 1000) as u64;
    let every_ms = env_or("DRIVEBY_SIMFLEET_EVERY_MS", 10) as u64;
    let with_windows = env_or("DRIVEBY_SIMFLEET_WINDOWS", 0) == 1;
    let dir = TempDir::new("sim-fleet-bench");
    let mut plan = FleetPlan::new(trailers, bridges, days);
    plan.route = env_or("DRIVEBY_SIMFLEET_ROUTE", 4).min(bridges);
    plan.damaged = 1;
    plan.from_day = days / 2;
    plan.recordings = with_windows;
    let t = Instant::now();
    let sim = dir.path().join("simulated");
    let run = simulate_on(&plan, &sim, 0).expect("simulate");
    println!(
        "simulated {} crossings of {trailers} trailers in {:.1} s on {} threads ({:.1} ms a crossing a thread); load {}",
        run.crossings,
        t.elapsed().as_secs_f64(),
        run.threads,
        t.elapsed().as_secs_f64() * 1e3 * run.threads as f64 / run.crossings as f64,
        load_average()
    );
    // Each trailer's reports in time order, split into the backlog and the last day.
    let last_day_ns = plan.start_ns + (days as u64 - 1) * 86_400_000_000_000;
    let mut backlog = Vec::new();
    let mut live = Vec::new();
    for tr in &run.trailers {
        let s = Store::open(&tr.store).expect("simulated store");
        for id in 1..=s.count().expect("count") {
            let r = s.report(id).expect("read").expect("row");
            if r.t_enter_ns >= last_day_ns {
                live.push((tr.id.clone(), r));
            } else {
                backlog.push((tr.id.clone(), r));
            }
        }
    }
    live.sort_by_key(|(_, r)| r.t_enter_ns);
    let store_of = |t: &str| dir.path().join("live").join(t).join("results.sqlite");
    for tr in &run.trailers {
        std::fs::create_dir_all(dir.path().join("live").join(&tr.id)).expect("live dir");
    }
    {
        let mut stores: std::collections::HashMap<String, Store> = run
            .trailers
            .iter()
            .map(|t| (t.id.clone(), Store::open(store_of(&t.id)).expect("store")))
            .collect();
        for (t, r) in &backlog {
            let s = stores.get_mut(t).expect("the trailer's store");
            assert!(s.insert_if_new(r).expect("insert").is_some());
        }
    }
    let n_backlog = backlog.len() as i64;
    let store_bytes: u64 = run
        .trailers
        .iter()
        .map(|t| std::fs::metadata(&t.store).map(|m| m.len()).unwrap_or(0))
        .sum();
    // The envelopes the uplinks send.
    let mut wire_bytes = 0usize;
    for tr in &run.trailers {
        let rows = driveby_fleet::uplink::source::Source::new(&store_of(&tr.id))
            .after(0, 1_000_000)
            .expect("rows");
        for row in &rows {
            let env = driveby_fleet::uplink::envelope(FLEET, &tr.id, row).expect("envelope");
            wire_bytes += serde_json::to_vec(&env).expect("json").len();
        }
    }

    let mut users: Vec<User> = run.trailers.iter().map(|t| User::trailer(&t.id)).collect();
    users.push(User::ingest());
    let mut cluster = NatsCluster::start("sim-bench", &users);
    let pg = Postgres::start("sim-bench");
    let base = FleetConfig::new(cluster.urls(), User::ingest().credentials(), &pg.conn_str())
        .expect("config");
    let (client, _) = driveby_fleet::connect::connect(&base.nats, "bench")
        .await
        .expect("connect");
    let js = async_nats::jetstream::new(client);
    let mut stream = wait_for("the stream", Duration::from_secs(20), || async {
        driveby_fleet::ingest::ensure_stream(&js, 3).await.ok()
    })
    .await;
    let (up_stop, up_rx) = watch::channel(false);
    let t = Instant::now();
    let uplinks: Vec<_> = run
        .trailers
        .iter()
        .map(|tr| {
            let mut up = uplink_config(&cluster, dir.path(), &tr.id, &store_of(&tr.id));
            up.poll_interval = Duration::from_millis(poll_ms);
            up.recordings = tr.recordings.clone();
            let rx = up_rx.clone();
            tokio::spawn(async move {
                let u = Uplink::connect(up).await.expect("uplink connects");
                u.run(rx).await.expect("uplink runs");
            })
        })
        .collect();
    // Acknowledged by the stream, as each uplink's own state says.
    let sent = || {
        run.trailers
            .iter()
            .map(|tr| {
                driveby_fleet::uplink::state::State::open_read_only(
                    &dir.path().join(format!("{}.uplink.sqlite", tr.id)),
                )
                .ok()
                .flatten()
                .and_then(|s| s.sent_count().ok())
                .unwrap_or(0)
            })
            .sum::<u64>() as i64
    };
    loop {
        let n = sent();
        assert!(n <= n_backlog, "{n} sent of {n_backlog}");
        if n == n_backlog {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(1200), "uplinks too slow");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let up_s = t.elapsed().as_secs_f64();
    let info = stream.info().await.expect("stream info");
    println!(
        "{trailers} uplinks sent {n_backlog} reports in {up_s:.1} s ({:.0}/s); envelope {:.0} B \
         per report on the wire; stream {:.0} B per message per replica ({} messages: the \
         reports and the uplinks' health summaries); trailer results store {:.0} B per \
         crossing on disk; load {}",
        n_backlog as f64 / up_s,
        wire_bytes as f64 / n_backlog as f64,
        info.state.bytes as f64 / info.state.messages as f64,
        info.state.messages,
        store_bytes as f64 / run.crossings as f64,
        load_average()
    );
    if with_windows {
        window_figures(&run, dir.path(), &js, n_backlog as u64, t).await;
    }

    let admin = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("pg");
    let mut keep = None;
    for workers in [1usize, 2] {
        let db = format!("sim{workers}");
        admin
            .batch_execute(&format!("CREATE DATABASE {db}"))
            .await
            .expect("create database");
        let mut cfg = base.clone();
        cfg.postgres = format!(
            "{} dbname={db}",
            pg.conn_str().replace("dbname=postgres", "")
        );
        cfg.durable = format!("sim{workers}");
        cfg.statistic.evaluate_every = Duration::ZERO;
        let pg_db = driveby_fleet::pg::connect(&cfg.postgres).await.expect("pg");
        let (stop_tx, stop_rx) = watch::channel(false);
        let stats: Vec<Arc<IngestStats>> = (0..workers)
            .map(|_| Arc::new(IngestStats::default()))
            .collect();
        let load_before = load_average();
        let cpu_before = common::cpu::sample();
        let t = Instant::now();
        let threads: Vec<_> = stats
            .iter()
            .map(|st| {
                let (cfg, stop, st) = (cfg.clone(), stop_rx.clone(), Arc::clone(st));
                std::thread::spawn(move || {
                    driveby_fleet::ingest::run_blocking(&cfg, 1, st, stop).expect("worker");
                })
            })
            .collect();
        let mut stored_at = None;
        loop {
            let (rows, evaluated, _) = progress(&pg_db).await;
            assert!(rows <= n_backlog, "{rows} rows of {n_backlog}");
            if rows == n_backlog && stored_at.is_none() {
                stored_at = Some(t.elapsed().as_secs_f64());
            }
            if stored_at.is_some() && evaluated == n_backlog {
                break;
            }
            assert!(
                t.elapsed() < Duration::from_secs(1800),
                "{workers} workers: too slow"
            );
            tokio::time::sleep(Duration::from_millis(250)).await;
        }
        let s = t.elapsed().as_secs_f64();
        let cpu = common::cpu::sample().since(&cpu_before);
        // A worker counts a batch just after its commit, which the table may show first.
        wait_for("the workers to count their commits", LIMIT, || async {
            (stats.iter().map(|s| s.stored()).sum::<u64>() >= n_backlog as u64).then_some(())
        })
        .await;
        let stored: Vec<u64> = stats.iter().map(|s| s.stored()).collect();
        assert_eq!(
            stored.iter().sum::<u64>(),
            n_backlog as u64,
            "stored once each"
        );
        let stored_s = stored_at.unwrap_or(s);
        println!(
            "{workers} worker(s): {n_backlog} reports stored after {stored_s:.1} s ({:.0}/s, \
             {:.0}/s per worker) and evaluated after {s:.1} s ({:.0}/s); stored per worker \
             {stored:?}; load {load_before} at the start, {} at the end",
            n_backlog as f64 / stored_s,
            n_backlog as f64 / stored_s / workers as f64,
            n_backlog as f64 / s,
            load_average()
        );
        println!("  {cpu}");
        let sizes = pg_db
            .query_one(
                "SELECT pg_total_relation_size('crossings'), pg_database_size(current_database())",
                &[],
            )
            .await
            .expect("sizes");
        let (total, dbsize): (i64, i64) = (sizes.get(0), sizes.get(1));
        println!(
            "  PostgreSQL: crossings {:.0} B per row with indexes and TOAST, database {:.1} MB",
            total as f64 / n_backlog as f64,
            dbsize as f64 / 1e6
        );
        let (rows, got) = fleet_rows(&pg_db).await;
        assert_eq!(rows, n_backlog);
        assert_eq!(got.len() as i64, n_backlog, "every identity once");
        if workers == 2 {
            keep = Some((stop_tx, threads, pg_db));
        } else {
            stop_tx.send(true).expect("stop");
            for h in threads {
                h.join().expect("worker thread");
            }
        }
    }

    // Latency: the last day written live, the two workers and every uplink running.
    let (stop_tx, threads, pg_db) = keep.expect("the two-worker run");
    let mut inserted = std::collections::HashMap::new();
    {
        let mut stores: std::collections::HashMap<String, Store> = run
            .trailers
            .iter()
            .map(|t| (t.id.clone(), Store::open(store_of(&t.id)).expect("store")))
            .collect();
        let mut tick = tokio::time::interval(Duration::from_millis(every_ms));
        for (t, r) in &live {
            tick.tick().await;
            let s = stores.get_mut(t).expect("the trailer's store");
            assert!(s.insert_if_new(r).expect("insert").is_some());
            inserted.insert((t.clone(), r.bridge_id.clone(), r.t_enter_ns), unix_now_s());
        }
    }
    let total = n_backlog + live.len() as i64;
    wait_for("the last day stored", Duration::from_secs(600), || async {
        (progress(&pg_db).await.0 == total).then_some(())
    })
    .await;
    let rows = pg_db
        .query(
            "SELECT trailer, bridge_id, t_enter_ns, extract(epoch FROM received_at)::float8
             FROM crossings",
            &[],
        )
        .await
        .expect("rows");
    let mut lat: Vec<f64> = rows
        .iter()
        .filter_map(|r| {
            let key = (
                r.get::<_, String>(0),
                r.get::<_, String>(1),
                r.get::<_, i64>(2) as u64,
            );
            inserted.get(&key).map(|&at| r.get::<_, f64>(3) - at)
        })
        .collect();
    assert_eq!(lat.len(), live.len(), "every live report once");
    lat.sort_by(f64::total_cmp);
    println!(
        "latency of {} live reports (one every {every_ms} ms, uplinks polling every {poll_ms} \
         ms, two workers): p50 {:.0} ms, p99 {:.0} ms, max {:.0} ms; load {}",
        lat.len(),
        quantile(&lat, 0.5) * 1e3,
        quantile(&lat, 0.99) * 1e3,
        lat.last().copied().unwrap_or(f64::NAN) * 1e3,
        load_average()
    );
    stop_tx.send(true).expect("stop");
    for h in threads {
        h.join().expect("worker thread");
    }
    let _ = up_stop.send(true);
    for u in uplinks {
        u.await.expect("uplink ends");
    }
    cluster.kill_all();
}
