//! A day of a 10 000-trailer fleet through the ingest workers: 200 000 real crossing reports
//! (20 per trailer over 500 bridges) published to the real 3-node JetStream cluster first, then
//! taken by one worker and, on a second durable consumer of the same stream and a database of
//! its own, by two; each run timed from the workers' start until every report is stored, and
//! then until every bridge's latest evaluation counts all its crossings. The workers evaluate
//! at the deployed cadence, each bridge at most once a day: the bridges' first crossings are
//! evaluated while the day is stored, and the day's evaluation of every bridge on all its
//! crossings is started once it is stored (each bridge's last evaluation moved back a day, as
//! the next day would find it). It also measures what sizing needs: bytes per report in the
//! stream and per row in PostgreSQL, and where each run's CPU time went (the workers,
//! PostgreSQL, NATS, the machine idle). A measurement, not a pass/fail check of speed (it does
//! check that every report is stored once and evaluated):
//! `cargo test -p driveby-fleet --release --test ingest_day -- --ignored --nocapture`
//! (`DRIVEBY_DAY_REPORTS=N` for a smaller day; `DRIVEBY_DAY_EVALUATE_EVERY_S=0` evaluates
//! every bridge on every change instead, as the workers did before migration 0015).

mod common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use common::bench::{load_average, progress};
use common::{FLEET, NatsCluster, Postgres, User, real_report, wait_for};
use driveby_fleet::config::FleetConfig;
use driveby_fleet::envelope::{ReportEnvelope, SCHEMA};
use driveby_fleet::ingest::{IngestStats, ensure_stream};
use driveby_fleet::subjects::report_subject;
use driveby_fleet::uplink::publish;
use tokio::sync::watch;

const TRAILERS: usize = 10_000;
const PER_TRAILER: usize = 20;
const BRIDGES: usize = 500;
const T0_NS: u64 = 1_800_000_000_000_000_000;

/// Report `k` of trailer `t`: the real report moved to one of 500 bridges and its own time.
fn envelope(t: usize, k: usize) -> ReportEnvelope {
    let mut r = real_report().clone();
    r.bridge_id = format!("bridge-{}", (t * 7 + k * 37) % BRIDGES);
    r.t_enter_ns = T0_NS + k as u64 * 3_600_000_000_000 + t as u64 * 1_000_000;
    r.t_exit_ns = r.t_enter_ns + 2_000_000_000;
    r.speed_mps = 15.0 + ((t + k) % 11) as f64;
    let json = r.to_json().expect("the report writes");
    ReportEnvelope {
        schema: SCHEMA.into(),
        fleet: FLEET.into(),
        trailer: format!("trailer-{t:05}"),
        bridge_id: r.bridge_id.clone(),
        t_enter_ns: r.t_enter_ns,
        source_row: k as i64 + 1,
        report: serde_json::value::RawValue::from_string(json).expect("a report is JSON"),
    }
}

#[tokio::test]
#[ignore = "a measurement: run by hand with --release --nocapture"]
async fn a_day_of_ten_thousand_trailers_through_one_and_two_workers() {
    let reports: usize = std::env::var("DRIVEBY_DAY_REPORTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(TRAILERS * PER_TRAILER);
    let cluster = NatsCluster::start("day", &[User::ingest()]);
    let pg = Postgres::start("day");
    let base = FleetConfig::new(cluster.urls(), User::ingest().credentials(), &pg.conn_str())
        .expect("config");
    let (client, _) = driveby_fleet::connect::connect(&base.nats, "day")
        .await
        .expect("connect");
    let js = async_nats::jetstream::new(client);
    let mut stream = wait_for("the stream", Duration::from_secs(20), || async {
        ensure_stream(&js, 3).await.ok()
    })
    .await;

    // Publish the day, 512 reports in flight at a time, each acknowledged by the stream.
    let t = Instant::now();
    let mut payload_bytes = 0usize;
    let ids: Vec<(usize, usize)> = (0..reports).map(|i| (i % TRAILERS, i / TRAILERS)).collect();
    for chunk in ids.chunks(512) {
        let mut acks = Vec::with_capacity(chunk.len());
        for &(tr, k) in chunk {
            let env = envelope(tr, k);
            payload_bytes += serde_json::to_vec(&env).expect("envelope").len();
            let (js, subject) = (js.clone(), report_subject(FLEET, &env.trailer));
            acks.push(tokio::spawn(
                async move { publish(&js, &subject, &env).await },
            ));
        }
        for a in acks {
            a.await.expect("task").expect("acked");
        }
    }
    let publish_s = t.elapsed().as_secs_f64();
    let info = stream.info().await.expect("stream info");
    let (msgs, stream_bytes) = (info.state.messages, info.state.bytes);
    assert_eq!(msgs, reports as u64, "every report in the stream once");
    println!(
        "published {reports} reports in {publish_s:.1} s ({:.0}/s); payload {:.0} B per report, \
         stream {:.0} B per report (one replica; 3 replicas hold 3 times that)",
        reports as f64 / publish_s,
        payload_bytes as f64 / reports as f64,
        stream_bytes as f64 / msgs as f64,
    );

    let admin = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("pg");
    for workers in [1usize, 2] {
        let db = format!("day{workers}");
        admin
            .batch_execute(&format!("CREATE DATABASE {db}"))
            .await
            .expect("create database");
        let mut cfg = base.clone();
        cfg.postgres = format!(
            "{} dbname={db}",
            pg.conn_str().replace("dbname=postgres", "")
        );
        cfg.durable = format!("day{workers}");
        if let Some(b) = std::env::var("DRIVEBY_DAY_BATCH")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            cfg.batch = b;
        }
        if let Some(s) = std::env::var("DRIVEBY_DAY_EVALUATE_EVERY_S")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            cfg.statistic.evaluate_every = Duration::from_secs_f64(s);
        }
        let pg_db = driveby_fleet::pg::connect(&cfg.postgres).await.expect("pg");
        let (stop_tx, stop_rx) = watch::channel(false);
        let stats: Vec<Arc<IngestStats>> = (0..workers)
            .map(|_| Arc::new(IngestStats::default()))
            .collect();
        let load_before = load_average();
        let cpu_before = common::cpu::sample();
        let t = Instant::now();
        // Each worker on its own thread and runtime, as separate processes would be.
        let threads: Vec<_> = stats
            .iter()
            .map(|st| {
                let (cfg, stop, st) = (cfg.clone(), stop_rx.clone(), Arc::clone(st));
                std::thread::spawn(move || {
                    driveby_fleet::ingest::run_blocking(&cfg, 1, Arc::clone(&st), stop)
                        .expect("worker");
                    (st.stored(), st.stage_seconds())
                })
            })
            .collect();
        let mut stored_at = None;
        loop {
            let (rows, evaluated, queued) = progress(&pg_db).await;
            if rows == reports as i64 && stored_at.is_none() {
                stored_at = Some(t.elapsed().as_secs_f64());
            }
            if stored_at.is_some() && evaluated < reports as i64 {
                // The next day: every bridge is due again (again on each poll, for a bridge
                // whose evaluation was under way, on fewer crossings, as the day was stored).
                pg_db
                    .execute(
                        "UPDATE bridge_schedule SET last_evaluated_at = '-infinity'",
                        &[],
                    )
                    .await
                    .expect("the next day");
            }
            // Every bridge's latest evaluation counts all its crossings (a bridge a trailer's
            // flag queued again may stay queued until it is due).
            if stored_at.is_some() && evaluated == reports as i64 {
                break;
            }
            assert!(
                t.elapsed() < Duration::from_secs(1800),
                "{workers} worker(s): {rows} stored, {evaluated} evaluated, {queued} queued after 30 min"
            );
            tokio::time::sleep(Duration::from_millis(500)).await;
        }
        let s = t.elapsed().as_secs_f64();
        let cpu = common::cpu::sample().since(&cpu_before);
        let load_after = load_average();
        stop_tx.send(true).expect("stop");
        let per: Vec<(u64, [f64; 4])> = threads
            .into_iter()
            .map(|h| h.join().expect("worker thread"))
            .collect();
        let stored: Vec<u64> = per.iter().map(|p| p.0).collect();
        println!(
            "{workers} worker(s), batch {}, each bridge evaluated at most every {:?}: {reports} \
             reports stored after {:.1} s and evaluated after {s:.1} s: {:.0} reports/s; stored \
             per worker {stored:?} ({:?} %); load average {load_before} at the start, \
             {load_after} at the end",
            cfg.batch,
            cfg.statistic.evaluate_every,
            stored_at.unwrap_or(s),
            reports as f64 / s,
            stored
                .iter()
                .map(|&n| (100 * n) / reports as u64)
                .collect::<Vec<_>>(),
        );
        println!("  {cpu}");
        for (i, (_, [f, st, a, e])) in per.iter().enumerate() {
            println!(
                "  worker {i}: fetching and decoding {f:.1} s, storing {st:.1} s, acknowledging \
                 {a:.1} s; its evaluator {e:.1} s alongside"
            );
        }
        assert_eq!(
            stored.iter().sum::<u64>(),
            reports as u64,
            "stored once each"
        );
        let sizes = pg_db
            .query_one(
                "SELECT pg_total_relation_size('crossings'), pg_relation_size('crossings'),
                        pg_database_size(current_database()),
                        (SELECT count(*) FROM bridge_evaluations),
                        (SELECT count(*) FROM trailer_bridge_stats)",
                &[],
            )
            .await
            .expect("sizes");
        let (total, heap, dbsize, evals, stats_rows): (i64, i64, i64, i64, i64) = (
            sizes.get(0),
            sizes.get(1),
            sizes.get(2),
            sizes.get(3),
            sizes.get(4),
        );
        println!(
            "  PostgreSQL: crossings {:.0} B per row with indexes and TOAST ({:.0} B heap), \
             database {:.1} MB; {evals} bridge evaluations, {stats_rows} trailer-bridge stats",
            total as f64 / reports as f64,
            heap as f64 / reports as f64,
            dbsize as f64 / 1e6,
        );
    }
    // Nothing left unacknowledged: the stream is not needed any more.
    stream.purge().await.expect("purge");
}
