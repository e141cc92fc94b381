//! Faults of the back office against real servers, each counting every report end to end
//! (nothing lost, nothing doubled): an ingest worker process killed (SIGKILL) in the middle of
//! a batch's transaction and another started; PostgreSQL restarted (pg_ctl restart) while two workers
//! ingest. (A killed NATS node and a trailer's link down are in pipeline.rs.)

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use common::{
    FLEET, NatsCluster, Postgres, TempDir, User, fill_store, fleet_count, fleet_rows,
    log_to_test_output, wait_for,
};
use driveby_fleet::config::{FleetConfig, UplinkConfig};
use driveby_fleet::ingest::{IngestStats, run_worker};
use driveby_fleet::uplink::Uplink;
use tokio::sync::watch;
use tokio::task::JoinHandle;

/// A killed worker's unacknowledged messages come back after the consumer's ack wait
/// (ingest::ACK_WAIT, 30 s).
const LIMIT: Duration = Duration::from_secs(120);
const WORKER_ENV: &str = "DRIVEBY_FLEET_TEST_WORKER";

fn store_path(dir: &Path, trailer: &str) -> PathBuf {
    dir.join(format!("{trailer}.results.sqlite"))
}

fn uplink_config(cluster: &NatsCluster, dir: &Path, trailer: &str) -> UplinkConfig {
    let mut cfg = UplinkConfig::new(
        FLEET,
        trailer,
        store_path(dir, trailer),
        dir.join(format!("{trailer}.uplink.sqlite")),
        cluster.urls(),
        User::trailer(trailer).credentials(),
    )
    .expect("uplink config");
    cfg.poll_interval = Duration::from_millis(50);
    cfg.ack_timeout = Duration::from_secs(1);
    cfg.backoff_min = Duration::from_millis(50);
    cfg.backoff_max = Duration::from_millis(500);
    cfg.batch = 32;
    cfg
}

fn fleet_config(servers: Vec<String>, postgres: &str) -> FleetConfig {
    let mut cfg =
        FleetConfig::new(servers, User::ingest().credentials(), postgres).expect("fleet config");
    cfg.batch = 10;
    // Every change evaluated, so that the queue empties once every report is evaluated.
    cfg.statistic.evaluate_every = Duration::ZERO;
    cfg
}

fn users(trailers: &[&str]) -> Vec<User> {
    let mut u: Vec<User> = trailers.iter().map(|t| User::trailer(t)).collect();
    u.push(User::ingest());
    u
}

fn spawn_uplink(cfg: UplinkConfig, stop: watch::Receiver<bool>) -> JoinHandle<()> {
    tokio::spawn(async move {
        let up = Uplink::connect(cfg).await.expect("uplink connects");
        up.run(stop).await.expect("uplink runs");
    })
}

/// Fills each trailer's store with `n` reports; returns every (trailer, bridge, time).
fn fill(dir: &Path, trailers: &[&str], n: usize) -> BTreeSet<(String, String, u64)> {
    let mut want = BTreeSet::new();
    for (i, t) in trailers.iter().enumerate() {
        for (b, time) in fill_store(&store_path(dir, t), i, 0, n) {
            want.insert((t.to_string(), b, time));
        }
    }
    want
}

async fn wait_all(pg: &tokio_postgres::Client, want: &BTreeSet<(String, String, u64)>) {
    let n = want.len() as i64;
    wait_for("every report in postgres", LIMIT, || async {
        let c = fleet_count(pg).await;
        assert!(c <= n, "{c} rows, more than the {n} sent");
        (c == n).then_some(())
    })
    .await;
    let (rows, got) = fleet_rows(pg).await;
    assert_eq!(rows, n, "one row per report");
    assert_eq!(&got, want, "every report");
    // And every stored report queued its bridge, and every queued bridge was evaluated.
    wait_for("the evaluation queue to empty", LIMIT, || async {
        let q: i64 = pg
            .query_one("SELECT count(*) FROM evaluation_queue", &[])
            .await
            .ok()?
            .get(0);
        (q == 0).then_some(())
    })
    .await;
}

/// Not a test of its own: run by [`a_worker_process_killed_mid_batch_loses_and_doubles_nothing`]
/// as a child process (the real worker code in a process that can be killed), and a no-op
/// otherwise.
#[test]
fn worker_process() {
    let Ok(spec) = std::env::var(WORKER_ENV) else {
        return;
    };
    let (servers, postgres) = spec.split_once('|').expect("servers|postgres");
    let cfg = fleet_config(servers.split(',').map(str::to_owned).collect(), postgres);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime");
    let (_tx, rx) = watch::channel(false);
    rt.block_on(run_worker(
        &cfg,
        "child",
        Arc::new(IngestStats::default()),
        rx,
    ))
    .expect("worker");
}

fn worker_child(cluster: &NatsCluster, pg: &Postgres) -> Child {
    let spec = format!("{}|{}", cluster.urls().join(","), pg.conn_str());
    Command::new(std::env::current_exe().expect("test binary"))
        .args([
            "--exact",
            "worker_process",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(WORKER_ENV, spec)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("worker process")
}

#[tokio::test]
async fn a_worker_process_killed_mid_batch_loses_and_doubles_nothing() {
    log_to_test_output();
    let trailers = ["t1", "t2"];
    let mut cluster = NatsCluster::start("kill-worker", &users(&trailers));
    let pg = Postgres::start("kill-worker");
    let dir = TempDir::new("kill-worker");
    let want = fill(dir.path(), &trailers, 150);
    // The test holds a lock that a batch's queue insert waits for, so the worker dies with its
    // first batch's crossings inserted but not committed.
    let mut client = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres");
    driveby_fleet::pg::migrate(&mut client)
        .await
        .expect("migrate");
    let mut holder = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres");
    let lock = holder.transaction().await.expect("transaction");
    lock.batch_execute("LOCK TABLE evaluation_queue IN SHARE ROW EXCLUSIVE MODE")
        .await
        .expect("lock");
    let mut first = worker_child(&cluster, &pg);
    let (stop_tx, stop_rx) = watch::channel(false);
    let uplinks: Vec<_> = trailers
        .iter()
        .map(|t| spawn_uplink(uplink_config(&cluster, dir.path(), t), stop_rx.clone()))
        .collect();
    wait_for("a batch waiting in its transaction", LIMIT, || async {
        let waiting: i64 = client
            .query_one(
                "SELECT count(*) FROM pg_stat_activity WHERE wait_event_type = 'Lock'
                 AND query LIKE 'INSERT INTO evaluation_queue%'",
                &[],
            )
            .await
            .ok()?
            .get(0);
        (waiting > 0).then_some(())
    })
    .await;
    let at_kill = fleet_count(&client).await;
    first.kill().expect("SIGKILL the worker");
    first.wait().expect("reaped");
    lock.commit().await.expect("release the lock");
    assert_eq!(at_kill, 0, "the first batch was not committed");
    // Its uncommitted batch is gone with it; its messages come back after the ack wait.
    assert_eq!(fleet_count(&client).await, at_kill);
    let mut second = worker_child(&cluster, &pg);
    wait_all(&client, &want).await;
    second.kill().expect("stop the second worker");
    second.wait().expect("reaped");
    stop_tx.send(true).expect("stop");
    for u in uplinks {
        u.await.expect("uplink ends");
    }
    cluster.kill_all();
}

#[tokio::test]
async fn postgres_restarted_under_load_loses_and_doubles_nothing() {
    log_to_test_output();
    let trailers = ["t1", "t2"];
    let mut cluster = NatsCluster::start("pg-restart", &users(&trailers));
    let pg = Postgres::start("pg-restart");
    let dir = TempDir::new("pg-restart");
    let want = fill(dir.path(), &trailers, 150);
    let cfg = fleet_config(cluster.urls(), &pg.conn_str());
    let mut workers = Vec::new();
    for name in ["a", "b"] {
        let (tx, rx) = watch::channel(false);
        let (cfg, stats) = (cfg.clone(), Arc::new(IngestStats::default()));
        let s = Arc::clone(&stats);
        let task = tokio::spawn(async move { run_worker(&cfg, name, s, rx).await });
        workers.push((stats, tx, task));
    }
    let (stop_tx, stop_rx) = watch::channel(false);
    let uplinks: Vec<_> = trailers
        .iter()
        .map(|t| spawn_uplink(uplink_config(&cluster, dir.path(), t), stop_rx.clone()))
        .collect();
    {
        let client = driveby_fleet::pg::connect(&pg.conn_str())
            .await
            .expect("postgres");
        wait_for("the first reports", LIMIT, || async {
            (fleet_count(&client).await >= 20).then_some(())
        })
        .await;
    }
    // Blocking the runtime for the restart's few hundred ms is part of the load: the workers'
    // connections are cut meanwhile.
    pg.restart();
    let client = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres after the restart");
    let at_restart = fleet_count(&client).await;
    assert!(
        at_restart < want.len() as i64,
        "restarted under load: {at_restart}"
    );
    wait_all(&client, &want).await;
    let n = want.len() as u64;
    let stored = || workers.iter().map(|w| w.0.stored()).sum::<u64>();
    // A worker counts a batch just after its commit, which the table may show first.
    wait_for("the workers to count their commits", LIMIT, || async {
        (stored() >= n).then_some(())
    })
    .await;
    assert_eq!(stored(), n, "stored once each");
    let errors: u64 = workers
        .iter()
        .map(|w| w.0.errors.load(std::sync::atomic::Ordering::Relaxed))
        .sum();
    assert!(errors > 0, "the restart was felt");
    for (_, tx, task) in workers {
        tx.send(true).expect("stop");
        task.await
            .expect("worker task")
            .expect("worker ends cleanly");
    }
    stop_tx.send(true).expect("stop");
    for u in uplinks {
        u.await.expect("uplink ends");
    }
    cluster.kill_all();
}
