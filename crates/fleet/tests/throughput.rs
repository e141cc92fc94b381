//! Reports per second through one ingest worker and through two, each worker on its own
//! thread and runtime (as separate processes would be), against the real 3-node cluster and
//! PostgreSQL. Run by hand, it is no pass/fail check of speed:
//! `cargo test -p driveby-fleet --release --test throughput -- --ignored --nocapture`

mod common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{FLEET, NatsCluster, Postgres, TempDir, User, fill_store, fleet_count, wait_for};
use driveby_fleet::config::FleetConfig;
use driveby_fleet::ingest::{IngestStats, ensure_stream};
use driveby_fleet::subjects::report_subject;
use driveby_fleet::uplink::source::Source;
use driveby_fleet::uplink::{envelope, publish};
use tokio::sync::watch;

const REPORTS: usize = 5000;

#[tokio::test]
#[ignore = "a measurement: run by hand with --release --nocapture"]
async fn ingest_reports_per_second_with_one_and_two_workers() {
    let cluster = NatsCluster::start("bench", &[User::ingest()]);
    let pg = Postgres::start("bench");
    let dir = TempDir::new("bench");
    let store = dir.path().join("results.sqlite");
    fill_store(&store, 0, 0, REPORTS);
    let base = FleetConfig::new(cluster.urls(), User::ingest().credentials(), &pg.conn_str())
        .expect("config");
    let (client, _) = driveby_fleet::connect::connect(&base.nats, "bench")
        .await
        .expect("connect");
    let js = async_nats::jetstream::new(client);
    let stream = wait_for("the stream", Duration::from_secs(20), || async {
        ensure_stream(&js, 3).await.ok()
    })
    .await;
    let admin = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("pg");
    let rows = Source::new(&store).after(0, REPORTS).expect("rows");
    for workers in [1usize, 2] {
        let db = format!("bench{workers}");
        admin
            .batch_execute(&format!("CREATE DATABASE {db}"))
            .await
            .expect("create database");
        let mut cfg = base.clone();
        cfg.postgres = format!(
            "{} dbname={db}",
            pg.conn_str().replace("dbname=postgres", "")
        );
        cfg.durable = format!("bench{workers}");
        let pg_db = driveby_fleet::pg::connect(&cfg.postgres).await.expect("pg");
        let (stop_tx, stop_rx) = watch::channel(false);
        let stats: Vec<Arc<IngestStats>> = (0..workers)
            .map(|_| Arc::new(IngestStats::default()))
            .collect();
        let threads: Vec<_> = stats
            .iter()
            .map(|st| {
                let (cfg, stop, st) = (cfg.clone(), stop_rx.clone(), Arc::clone(st));
                std::thread::spawn(move || {
                    driveby_fleet::ingest::run_blocking(&cfg, 1, Arc::clone(&st), stop)
                        .expect("worker");
                    st.stored()
                })
            })
            .collect();
        wait_for(
            "the workers to consume",
            Duration::from_secs(20),
            || async { stats.iter().all(|s| s.consuming() == 1).then_some(()) },
        )
        .await;
        // Each run its own trailer name, so its message ids are new to the stream.
        let trailer = format!("t{workers}");
        let subject = report_subject(FLEET, &trailer);
        let t = Instant::now();
        for chunk in rows.chunks(256) {
            let mut acks = Vec::new();
            for row in chunk {
                let (js, subject) = (js.clone(), subject.clone());
                let env = envelope(FLEET, &trailer, row).expect("envelope");
                acks.push(tokio::spawn(
                    async move { publish(&js, &subject, &env).await },
                ));
            }
            for a in acks {
                a.await.expect("task").expect("acked");
            }
        }
        let publish_s = t.elapsed().as_secs_f64();
        wait_for("every report stored", Duration::from_secs(120), || async {
            (fleet_count(&pg_db).await == REPORTS as i64).then_some(())
        })
        .await;
        let s = t.elapsed().as_secs_f64();
        stop_tx.send(true).expect("stop");
        let per: Vec<u64> = threads
            .into_iter()
            .map(|h| h.join().expect("worker thread"))
            .collect();
        println!(
            "{workers} worker(s): {REPORTS} reports published in {publish_s:.2} s ({:.0}/s) and stored in PostgreSQL after {s:.2} s: {:.0} reports/s (per worker {per:?})",
            REPORTS as f64 / publish_s,
            REPORTS as f64 / s
        );
        assert_eq!(per.iter().sum::<u64>(), REPORTS as u64);
        // The next run's new durable consumer starts on an empty stream.
        stream.purge().await.expect("purge");
    }
}
