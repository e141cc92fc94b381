//! The fleet end to end against real servers (a 3-node NATS JetStream cluster, PostgreSQL):
//! trailers' results stores -> uplinks -> JetStream -> ingest workers -> PostgreSQL, with every
//! report there exactly once, also across a lost ack, a link down for a while, a stopped
//! worker and a killed NATS node.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{
    FLEET, NatsCluster, Postgres, TempDir, User, fill_store, fleet_count, fleet_rows,
    log_to_test_output, wait_for,
};
use driveby_fleet::config::{FleetConfig, UplinkConfig};
use driveby_fleet::ingest::{ACK_WAIT, IngestStats, run_worker};
use driveby_fleet::uplink::source::Source;
use driveby_fleet::uplink::state::State;
use driveby_fleet::uplink::{Uplink, envelope, publish};
use driveby_process::report::CrossingReport;
use driveby_process::store::Store;
use tokio::sync::watch;
use tokio::task::JoinHandle;

const LIMIT: Duration = Duration::from_secs(25);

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

fn store_path(dir: &Path, trailer: &str) -> PathBuf {
    dir.join(format!("{trailer}.results.sqlite"))
}

fn fleet_config(cluster: &NatsCluster, pg: &Postgres) -> FleetConfig {
    let mut cfg = FleetConfig::new(cluster.urls(), User::ingest().credentials(), &pg.conn_str())
        .expect("fleet config");
    cfg.batch = 20;
    cfg
}

fn users(trailers: &[&str]) -> Vec<User> {
    let mut u: Vec<User> = trailers.iter().map(|t| User::trailer(t)).collect();
    u.push(User::ingest());
    u
}

fn spawn_worker(
    cfg: &FleetConfig,
    name: &str,
) -> (Arc<IngestStats>, watch::Sender<bool>, JoinHandle<()>) {
    let stats = Arc::new(IngestStats::default());
    let (tx, rx) = watch::channel(false);
    let (cfg, name, s) = (cfg.clone(), name.to_owned(), Arc::clone(&stats));
    let task = tokio::spawn(async move {
        run_worker(&cfg, &name, s, rx).await.expect("ingest worker");
    });
    (stats, tx, task)
}

fn spawn_uplink(cfg: UplinkConfig, stop: watch::Receiver<bool>) -> JoinHandle<()> {
    tokio::spawn(async move {
        let up = Uplink::connect(cfg).await.expect("uplink connects");
        up.run(stop).await.expect("uplink runs");
    })
}

async fn pg_client(pg: &Postgres) -> tokio_postgres::Client {
    driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres")
}

/// Waits for `n` rows.
async fn wait_count(pg: &tokio_postgres::Client, n: i64, what: &str) {
    wait_count_within(pg, n, what, LIMIT).await;
}

/// Waits up to `limit` for `n` rows; each change of the count is logged, so a timeout shows
/// how far it got.
async fn wait_count_within(pg: &tokio_postgres::Client, n: i64, what: &str, limit: Duration) {
    let last = std::cell::Cell::new(-1);
    wait_for(what, limit, || async {
        let c = fleet_count(pg).await;
        assert!(c <= n, "{what}: {c} rows, more than the {n} sent");
        if last.replace(c) != c {
            tracing::info!(rows = c, of = n, "{what}");
        }
        (c == n).then_some(())
    })
    .await;
}

fn expected(trailer: &str, ids: &BTreeSet<(String, u64)>) -> BTreeSet<(String, String, u64)> {
    ids.iter()
        .map(|(b, t)| (trailer.to_owned(), b.clone(), *t))
        .collect()
}

#[tokio::test]
async fn five_trailers_reach_postgres_exactly_once_through_two_workers() {
    log_to_test_output();
    let trailers = ["t1", "t2", "t3", "t4", "t5"];
    let mut cluster = NatsCluster::start("e2e", &users(&trailers));
    let pg = Postgres::start("e2e");
    let dir = TempDir::new("e2e");
    let mut want = BTreeSet::new();
    for (i, t) in trailers.iter().enumerate() {
        want.extend(expected(
            t,
            &fill_store(&store_path(dir.path(), t), i, 0, 40),
        ));
    }
    let fleet = fleet_config(&cluster, &pg);
    let (a_stats, a_stop, a_task) = spawn_worker(&fleet, "a");
    let (b_stats, b_stop, b_task) = spawn_worker(&fleet, "b");
    // Both workers wait on the consumer before the first report is sent.
    wait_for("both workers consuming", LIMIT, || async {
        (a_stats.consuming() == 1 && b_stats.consuming() == 1).then_some(())
    })
    .await;
    let (stop_tx, stop_rx) = watch::channel(false);
    let uplinks: Vec<_> = trailers
        .iter()
        .map(|t| spawn_uplink(uplink_config(&cluster, dir.path(), t), stop_rx.clone()))
        .collect();
    let client = pg_client(&pg).await;
    wait_count(&client, 200, "the first 200 reports").await;
    // The two workers stored them between them (how JetStream shares the pull requests out
    // under a light load is its business: sometimes one worker gets them all); then one
    // stops and the other carries on alone. A worker counts a batch just after its commit,
    // which the table may show first.
    wait_for("the workers to count their commits", LIMIT, || async {
        (a_stats.stored() + b_stats.stored() >= 200).then_some(())
    })
    .await;
    assert_eq!(a_stats.stored() + b_stats.stored(), 200);
    a_stop.send(true).expect("stop a");
    a_task.await.expect("worker a ends");
    let a_before = a_stats.stored();
    let b_before = b_stats.stored();
    // The processors go on writing while the uplinks read.
    for (i, t) in trailers.iter().enumerate() {
        want.extend(expected(
            t,
            &fill_store(&store_path(dir.path(), t), i, 40, 20),
        ));
    }
    wait_count(&client, 300, "all 300 reports").await;
    wait_for("worker b to count its commits", LIMIT, || async {
        (b_stats.stored() - b_before >= 100).then_some(())
    })
    .await;
    assert_eq!(a_stats.stored(), a_before);
    assert_eq!(
        b_stats.stored() - b_before,
        100,
        "the remaining worker took the rest"
    );
    assert_eq!(a_stats.duplicates() + b_stats.duplicates(), 0);
    let (n, got) = fleet_rows(&client).await;
    assert_eq!(n, 300);
    assert_eq!(got, want, "the same identities end to end");

    // Each uplink marked exactly its own reports sent.
    for t in trailers {
        let state = State::open(&dir.path().join(format!("{t}.uplink.sqlite"))).expect("state");
        wait_for("uplink state", LIMIT, || async {
            (state.sent_count().expect("sent") == 60).then_some(())
        })
        .await;
    }

    // The stored report is the trailer's, field for field.
    let mut source = Source::new(&store_path(dir.path(), "t3"));
    let row = source.after(0, 1).expect("read")[0].clone();
    let stored = Store::open(store_path(dir.path(), "t3"))
        .expect("store")
        .report(row.row)
        .expect("read")
        .expect("row");
    let text: String = client
        .query_one(
            "SELECT report::text FROM crossings WHERE trailer = 't3' AND bridge_id = $1 AND t_enter_ns = $2",
            &[&row.bridge_id, &(row.t_enter_ns as i64)],
        )
        .await
        .expect("row in postgres")
        .get(0);
    let back: CrossingReport = serde_json::from_str(&text).expect("a crossing report");
    assert_eq!(back, stored);

    // Every row's statistic columns are the statistic's reading of its report (migration 0016).
    let rows = client
        .query(
            "SELECT report::text, stat_read, stat_kind, stat_value, speed_mps,
                    stat_expected_fall FROM crossings",
            &[],
        )
        .await
        .expect("statistic columns");
    let mut usable = 0;
    for r in &rows {
        let want = driveby_fleet::statistic::usable(r.get(0));
        let got = r.get::<_, Option<String>>(2).map(|kind| {
            let u = driveby_fleet::statistic::Usable {
                value: r.get::<_, Option<f64>>(3).expect("a usable row's value"),
                speed_mps: r.get::<_, Option<f64>>(4).expect("a usable row's speed"),
                expected_fall: r.get::<_, Option<f64>>(5).expect("a usable row's fall"),
            };
            (kind, u)
        });
        assert!(r.get::<_, bool>(1), "the worker filled the columns");
        assert_eq!(got, want);
        usable += usize::from(got.is_some());
    }
    assert!(usable > 0, "some of the stored reports are usable");

    // The status sums to the table.
    let status = driveby_fleet::status::query(&client, None)
        .await
        .expect("status");
    assert_eq!(status.crossings, 300);
    assert_eq!(status.trailers, 5);
    assert_eq!(status.bridges.len(), 7);
    assert_eq!(status.bridges.iter().map(|b| b.crossings).sum::<i64>(), 300);
    for b in &status.bridges {
        assert_eq!(b.trailers.len(), 5, "{}", b.bridge_id);
        let in_want = want.iter().filter(|(_, br, _)| br == &b.bridge_id);
        assert_eq!(b.crossings, in_want.clone().count() as i64);
        assert_eq!(
            b.last_t_enter_ns as u64,
            in_want.map(|x| x.2).max().unwrap_or(0)
        );
    }

    stop_tx.send(true).expect("stop");
    b_stop.send(true).expect("stop b");
    for u in uplinks {
        u.await.expect("uplink ends");
    }
    b_task.await.expect("worker b ends");
    cluster.kill_all();
}

#[tokio::test]
async fn a_resend_after_a_lost_ack_stores_no_second_row() {
    log_to_test_output();
    let mut cluster = NatsCluster::start("lost-ack", &users(&["t1"]));
    let pg = Postgres::start("lost-ack");
    let dir = TempDir::new("lost-ack");
    let ids = fill_store(&store_path(dir.path(), "t1"), 0, 0, 30);
    let mut cfg = uplink_config(&cluster, dir.path(), "t1");
    // One round is to be acknowledged whole: time enough for 30 acks on a loaded machine.
    cfg.ack_timeout = Duration::from_secs(10);
    // An uplink that published the first ten and died before marking them sent.
    {
        let (client, _) = driveby_fleet::connect::connect(&cfg.nats, "crashing uplink")
            .await
            .expect("connect");
        let js = async_nats::jetstream::new(client.clone());
        // The stream exists once a worker has started; publish after that.
        let fleet = fleet_config(&cluster, &pg);
        let (_s, stop, task) = spawn_worker(&fleet, "w");
        let rows = Source::new(&cfg.store).after(0, 10).expect("rows");
        for row in &rows {
            let env = envelope(FLEET, "t1", row).expect("envelope");
            let subject = driveby_fleet::subjects::report_subject(FLEET, "t1");
            // (A try that timed out may still have been stored: the next is then a duplicate.)
            wait_for("the stream", LIMIT, || async {
                publish(&js, &subject, &env).await.ok()
            })
            .await;
        }
        stop.send(true).expect("stop");
        task.await.expect("worker ends");
    }
    // The restarted uplink sends everything again: the hub knows the ten already.
    let mut up = Uplink::connect(cfg.clone()).await.expect("uplink");
    let r = up.round().await.expect("round");
    assert_eq!((r.rows, r.acked, r.duplicates, r.failed), (30, 30, 10, 0));
    assert_eq!(r.backlog, 0);
    assert_eq!(up.sent().expect("sent"), 30);
    let fleet = fleet_config(&cluster, &pg);
    let (stats, stop, task) = spawn_worker(&fleet, "w2");
    let client = pg_client(&pg).await;
    wait_count(&client, 30, "30 reports").await;
    let (_, got) = fleet_rows(&client).await;
    assert_eq!(got, expected("t1", &ids));

    // Past the duplicate window (a new message id for the same crossing) the stream holds
    // it twice, and the table still once: the upsert is the last line of defence.
    let (c2, _) = driveby_fleet::connect::connect(&cfg.nats, "late resend")
        .await
        .expect("connect");
    let js = async_nats::jetstream::new(c2);
    let row = Source::new(&cfg.store).after(0, 1).expect("row")[0].clone();
    let env = envelope(FLEET, "t1", &row).expect("envelope");
    let payload = serde_json::to_vec(&env).expect("json");
    js.send_publish(
        driveby_fleet::subjects::report_subject(FLEET, "t1"),
        async_nats::jetstream::message::PublishMessage::build()
            .payload(payload.into())
            .message_id("outside-the-window"),
    )
    .await
    .expect("publish")
    .await
    .expect("ack");
    wait_for("the late resend to be consumed", LIMIT, || async {
        (stats.duplicates() == 1).then_some(())
    })
    .await;
    assert_eq!(fleet_count(&client).await, 30);
    stop.send(true).expect("stop");
    task.await.expect("worker ends");
    cluster.kill_all();
}

#[tokio::test]
async fn reports_wait_out_a_dead_link_and_all_arrive() {
    log_to_test_output();
    let mut cluster = NatsCluster::start("link-down", &users(&["t1"]));
    let pg = Postgres::start("link-down");
    let dir = TempDir::new("link-down");
    let mut ids = fill_store(&store_path(dir.path(), "t1"), 0, 0, 20);
    let fleet = fleet_config(&cluster, &pg);
    let (stats, stop, task) = spawn_worker(&fleet, "w");
    let mut cfg = uplink_config(&cluster, dir.path(), "t1");
    cfg.backlog_warn = 25;
    let mut up = Uplink::connect(cfg).await.expect("uplink");
    let client = pg_client(&pg).await;
    let end = Instant::now() + LIMIT;
    while up.sent().expect("sent") < 20 {
        assert!(
            Instant::now() < end,
            "timed out waiting for the first 20 acknowledged"
        );
        if up.round().await.is_err() {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
    wait_count(&client, 20, "the first 20").await;

    // The link goes down; the processor goes on storing crossings.
    cluster.kill_all();
    ids.extend(fill_store(&store_path(dir.path(), "t1"), 0, 20, 40));
    let r = up.round().await.expect("a round with the link down");
    assert_eq!((r.acked, r.failed), (0, 32));
    assert_eq!(r.backlog, 40);
    assert!(r.over_bound, "a backlog of 40 is above the bound of 25");
    assert_eq!(up.sent().expect("sent"), 20);

    // The link comes back: everything arrives, once. The restarted cluster elects its
    // leaders again and the clients reconnect with backoff first.
    cluster.start_all();
    let end = Instant::now() + ACK_WAIT + LIMIT;
    loop {
        assert!(
            Instant::now() < end,
            "timed out waiting for the backlog to drain"
        );
        match up.round().await {
            Ok(r) if r.backlog == 0 => break,
            Ok(r) if r.failed == 0 => {}
            _ => tokio::time::sleep(Duration::from_millis(20)).await,
        }
    }
    assert_eq!(up.sent().expect("sent"), 60);
    wait_count_within(&client, 60, "all 60", ACK_WAIT + LIMIT).await;
    let (n, got) = fleet_rows(&client).await;
    assert_eq!(n, 60);
    assert_eq!(got, expected("t1", &ids));
    // The stream holds each report once: the resends after the link came back were known by
    // their message ids. (The worker may still count duplicates: acks on their way when the
    // whole cluster was killed are lost with it, and their reports come back, found stored.)
    let (nats, _) = driveby_fleet::connect::connect(&fleet.nats, "stream check")
        .await
        .expect("connect");
    let js = async_nats::jetstream::new(nats);
    let in_stream = wait_for("the stream's state", LIMIT, || async {
        let mut stream = js.get_stream(driveby_fleet::subjects::STREAM).await.ok()?;
        Some(stream.info().await.ok()?.state.messages)
    })
    .await;
    assert_eq!(in_stream, 60, "reports in the stream");
    // A worker counts a batch after its commit and the next pull, which the table may show
    // first.
    wait_for("the worker to count its commits", LIMIT, || async {
        (stats.stored() >= 60).then_some(())
    })
    .await;
    assert_eq!(stats.stored(), 60);
    stop.send(true).expect("stop");
    task.await.expect("worker ends");
    cluster.kill_all();
}

#[tokio::test]
async fn a_killed_nats_node_loses_nothing_and_doubles_nothing() {
    log_to_test_output();
    let trailers = ["t1", "t2"];
    let mut cluster = NatsCluster::start("node-kill", &users(&trailers));
    let pg = Postgres::start("node-kill");
    let dir = TempDir::new("node-kill");
    let mut want = BTreeSet::new();
    for (i, t) in trailers.iter().enumerate() {
        want.extend(expected(
            t,
            &fill_store(&store_path(dir.path(), t), i, 0, 60),
        ));
    }
    let fleet = fleet_config(&cluster, &pg);
    let (a, a_stop, a_task) = spawn_worker(&fleet, "a");
    let (b, b_stop, b_task) = spawn_worker(&fleet, "b");
    let (stop_tx, stop_rx) = watch::channel(false);
    let uplinks: Vec<_> = trailers
        .iter()
        .map(|t| spawn_uplink(uplink_config(&cluster, dir.path(), t), stop_rx.clone()))
        .collect();
    let client = pg_client(&pg).await;
    wait_for("the first reports", LIMIT, || async {
        (fleet_count(&client).await >= 30).then_some(())
    })
    .await;
    tracing::info!("killing NATS node 0");
    cluster.kill_node(0);
    for (i, t) in trailers.iter().enumerate() {
        want.extend(expected(
            t,
            &fill_store(&store_path(dir.path(), t), i, 60, 60),
        ));
    }
    // A delivery on its way to a worker through the killed node is lost with it, and the
    // stream delivers it again only after the ack wait.
    wait_count_within(
        &client,
        240,
        "all 240 reports with a node down",
        ACK_WAIT + LIMIT,
    )
    .await;
    let (n, got) = fleet_rows(&client).await;
    assert_eq!(n, 240);
    assert_eq!(got, want);
    wait_for("the workers to count their commits", LIMIT, || async {
        (a.stored() + b.stored() >= 240).then_some(())
    })
    .await;
    assert_eq!(a.stored() + b.stored(), 240);
    stop_tx.send(true).expect("stop");
    a_stop.send(true).expect("stop a");
    b_stop.send(true).expect("stop b");
    for u in uplinks {
        u.await.expect("uplink ends");
    }
    a_task.await.expect("a ends");
    b_task.await.expect("b ends");
    cluster.kill_all();
}

#[tokio::test]
async fn a_message_that_is_not_a_report_is_kept_aside_with_its_reason() {
    log_to_test_output();
    let mut cluster = NatsCluster::start("reject", &users(&["t1"]));
    let pg = Postgres::start("reject");
    let dir = TempDir::new("reject");
    fill_store(&store_path(dir.path(), "t1"), 0, 0, 2);
    let fleet = fleet_config(&cluster, &pg);
    let (stats, stop, task) = spawn_worker(&fleet, "w");
    let (client, _) = driveby_fleet::connect::connect(&fleet.nats, "back office")
        .await
        .expect("connect");
    let js = async_nats::jetstream::new(client);
    let subject = driveby_fleet::subjects::report_subject(FLEET, "t1");
    let rows = Source::new(&store_path(dir.path(), "t1"))
        .after(0, 2)
        .expect("rows");
    // A report claiming another trailer than its subject, then bytes that are no JSON.
    let mut forged = envelope(FLEET, "t1", &rows[0]).expect("envelope");
    forged.trailer = "t2".into();
    let raw = |payload: Vec<u8>, id: &str| {
        let (js, subject, id) = (js.clone(), subject.clone(), id.to_owned());
        async move {
            wait_for("the stream", LIMIT, || async {
                js.send_publish(
                    subject.clone(),
                    async_nats::jetstream::message::PublishMessage::build()
                        .payload(payload.clone().into())
                        .message_id(id.clone()),
                )
                .await
                .ok()?
                .await
                .ok()
            })
            .await
        }
    };
    raw(serde_json::to_vec(&forged).expect("json"), "forged").await;
    raw(b"\x00not json".to_vec(), "garbage").await;
    let good = envelope(FLEET, "t1", &rows[1]).expect("envelope");
    assert!(!publish(&js, &subject, &good).await.expect("ack").duplicate);

    let pg_c = pg_client(&pg).await;
    wait_count(&pg_c, 1, "the one good report").await;
    wait_for("both rejections", LIMIT, || async {
        (stats.rejected() == 2).then_some(())
    })
    .await;
    let reasons: Vec<String> = pg_c
        .query(
            "SELECT reason FROM rejected_messages ORDER BY stream_seq",
            &[],
        )
        .await
        .expect("rejected")
        .iter()
        .map(|r| r.get(0))
        .collect();
    assert_eq!(reasons.len(), 2);
    assert!(
        reasons[0].contains("t2") && reasons[0].contains("subject says"),
        "{}",
        reasons[0]
    );
    assert!(reasons[1].contains("not a JSON"), "{}", reasons[1]);
    let payload: Vec<u8> = pg_c
        .query_one(
            "SELECT payload FROM rejected_messages ORDER BY stream_seq DESC LIMIT 1",
            &[],
        )
        .await
        .expect("payload")
        .get(0);
    assert_eq!(payload, b"\x00not json", "kept byte for byte");
    let (_, got) = fleet_rows(&pg_c).await;
    assert_eq!(
        got.into_iter().collect::<Vec<_>>(),
        vec![("t1".to_owned(), good.bridge_id.clone(), good.t_enter_ns)]
    );
    stop.send(true).expect("stop");
    task.await.expect("worker ends");
    cluster.kill_all();
}
