//! End-to-end latency of a crossing report, from the moment the processor's results store on a
//! trailer holds it to its row in the fleet's PostgreSQL: four trailers' stores written one
//! report at a time (one every 50 ms across the fleet) while each trailer's real uplink, with
//! the shipped defaults (it polls its store every 2 s), publishes to the real 3-node JetStream
//! cluster and one ingest worker stores. The row's `received_at` is its storing transaction's
//! start (the commit follows within the batch's store time). A measurement for BENCHMARKS.md
//! (it checks that every report arrives once):
//! `cargo test -p driveby-fleet --release --test latency -- --ignored --nocapture`
//! (`DRIVEBY_LATENCY_POLL_MS=N` polls the stores every N ms instead, to see the rest of the chain).

mod common;

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use common::bench::{quantile, unix_now_s};
use common::{FLEET, NatsCluster, Postgres, TempDir, User, fill_store, wait_for};
use driveby_fleet::config::{FleetConfig, UplinkConfig};
use driveby_fleet::ingest::{IngestStats, run_worker};
use driveby_fleet::uplink::Uplink;
use tokio::sync::watch;

const TRAILERS: usize = 4;
const PER_TRAILER: usize = 50;

#[tokio::test]
#[ignore = "a measurement: run by hand with --release --nocapture"]
async fn a_report_from_the_trailer_store_to_its_postgres_row() {
    let names: Vec<String> = (0..TRAILERS).map(|i| format!("lat{i}")).collect();
    let mut users: Vec<User> = names.iter().map(|t| User::trailer(t)).collect();
    users.push(User::ingest());
    let cluster = NatsCluster::start("latency", &users);
    let pg = Postgres::start("latency");
    let dir = TempDir::new("latency");
    let fleet = FleetConfig::new(cluster.urls(), User::ingest().credentials(), &pg.conn_str())
        .expect("fleet config");
    let stats = Arc::new(IngestStats::default());
    let (stop_tx, stop_rx) = watch::channel(false);
    let worker = {
        let (cfg, s, stop) = (fleet.clone(), Arc::clone(&stats), stop_rx.clone());
        tokio::spawn(async move { run_worker(&cfg, "lat", s, stop).await.expect("worker") })
    };
    wait_for("the worker consuming", Duration::from_secs(30), || async {
        (stats.consuming() == 1).then_some(())
    })
    .await;
    let store = |t: &str| dir.path().join(format!("{t}.results.sqlite"));
    let poll: Option<u64> = std::env::var("DRIVEBY_LATENCY_POLL_MS")
        .ok()
        .and_then(|v| v.parse().ok());
    let mut uplinks = Vec::new();
    let mut poll_used = 0.0;
    for t in &names {
        // An empty store first, so the uplink starts on it.
        fill_store(&store(t), 0, 0, 0);
        let mut cfg = UplinkConfig::new(
            FLEET,
            t,
            store(t),
            dir.path().join(format!("{t}.uplink.sqlite")),
            cluster.urls(),
            User::trailer(t).credentials(),
        )
        .expect("uplink config");
        if let Some(ms) = poll {
            cfg.poll_interval = Duration::from_millis(ms);
        }
        poll_used = cfg.poll_interval.as_secs_f64();
        let stop = stop_rx.clone();
        uplinks.push(tokio::spawn(async move {
            let up = Uplink::connect(cfg).await.expect("uplink connects");
            up.run(stop).await.expect("uplink runs");
        }));
    }
    // (trailer, bridge, entry time) -> when its store held it.
    let mut stored_at: BTreeMap<(String, String, i64), f64> = BTreeMap::new();
    for k in 0..PER_TRAILER {
        for (i, t) in names.iter().enumerate() {
            let ids = fill_store(&store(t), i, k, 1);
            let at = unix_now_s();
            for (b, te) in ids {
                stored_at.insert((t.clone(), b, te as i64), at);
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
    let client = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres");
    let n = (TRAILERS * PER_TRAILER) as i64;
    wait_for("every report stored", Duration::from_secs(60), || async {
        let c: i64 = client
            .query_one("SELECT count(*) FROM crossings", &[])
            .await
            .ok()?
            .get(0);
        assert!(c <= n, "{c} rows, more than the {n} sent");
        (c == n).then_some(())
    })
    .await;
    let rows = client
        .query(
            "SELECT trailer, bridge_id, t_enter_ns, extract(epoch FROM received_at)::float8
             FROM crossings",
            &[],
        )
        .await
        .expect("rows");
    let mut latency: Vec<f64> = rows
        .iter()
        .map(|r| {
            let key = (r.get(0), r.get(1), r.get(2));
            let at = stored_at.get(&key).expect("a row of a stored report");
            r.get::<_, f64>(3) - at
        })
        .collect();
    assert_eq!(latency.len(), stored_at.len(), "each report once");
    latency.sort_by(f64::total_cmp);
    println!(
        "{n} reports, store -> PostgreSQL row: p50 {:.0} ms, p99 {:.0} ms, max {:.0} ms \
         (uplink poll {:.2} s, worker batch {})",
        1e3 * quantile(&latency, 0.5),
        1e3 * quantile(&latency, 0.99),
        1e3 * quantile(&latency, 1.0),
        poll_used,
        fleet.batch,
    );
    stop_tx.send(true).expect("stop");
    for u in uplinks {
        u.await.expect("uplink ends");
    }
    worker.await.expect("worker ends");
}
