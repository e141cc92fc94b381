//! Raw windows and health summaries, against the real 3-node JetStream cluster and a real
//! PostgreSQL: each crossing's window is cut from a recording into an MCAP excerpt, stored in
//! the trailer's own object-store bucket under the trailer's own credentials, found there by
//! crossing identity and read by python `mcap`; a full window spool drops windows, never
//! reports, and the health summary that reaches `trailer_health` counts the drops.

mod common;

use std::io::BufWriter;
use std::path::Path;
use std::time::{Duration, Instant};

use common::{
    FLEET, NatsCluster, Postgres, TempDir, User, fill_store, log_to_test_output, real_report,
    wait_for,
};
use driveby_fleet::config::{FleetConfig, UplinkConfig};
use driveby_fleet::ingest::{IngestStats, ensure_stream, run_worker};
use driveby_fleet::subjects::window_bucket;
use driveby_fleet::uplink::{Round, Uplink};
use driveby_process::store::Store;
use driveby_testkit::fleet::windows::{check_excerpt, fetch_window};
use driveby_testkit::{Msg, Run, T0_NS, demo_bridge, simulate, streams};
use driveby_wire::axle::Axle;
use driveby_wire::config::TrailerConfig;
use driveby_wire::mcap_write::{RecordingWriter, WriterOptions};
use driveby_wire::topics::{self, AcquireHealthMsg, NodeHealthMsg};

const LIMIT: Duration = Duration::from_secs(40);

/// Acquisition health at `t_ns` with both nodes at `frames` frames.
fn health_at(t_ns: u64, frames: u64, gaps: u64) -> AcquireHealthMsg {
    let node = |node, axle| NodeHealthMsg {
        node,
        axle: Some(axle),
        frames,
        counter_gaps: gaps,
        missing_samples: 3 * gaps,
        silent: false,
        last_frame_t_ns: Some(t_ns),
        temperature_c: Some(21.5),
        error_flags: 0,
        status_conflict: None,
    };
    AcquireHealthMsg {
        t_ns,
        frames: 2 * frames,
        unknown_ids: 0,
        bad_lengths: 0,
        error_frames: 1,
        bus_off: 0,
        counter_gaps: 2 * gaps,
        ipc_overruns: 0,
        remote_frames: 0,
        malformed: 0,
        time_jumps: 0,
        speed_source_address: None,
        speed_other_sources: 0,
        speed_source_switches: 0,
        status_rejected: 0,
        nodes: vec![node(1, Axle::Front), node(2, Axle::Rear)],
    }
}

/// The simulated crossing of [`real_report`] recorded as the acquisition daemon records it,
/// with two health messages (at the start and 10 s later: 500 more frames per node).
fn record(path: &Path) {
    record_split(path, None, u64::MAX);
}

/// [`record`], with the messages logged from `split_ns` on in a second file, as when the
/// recorder rotates (or has not written them yet).
fn record_split(first: &Path, second: Option<&Path>, split_ns: u64) {
    let run = Run::default();
    let c = simulate(&run);
    let msgs = streams(&c, &run, &demo_bridge(), &TrailerConfig::default(), T0_NS);
    let writer = |path: &Path| {
        let file = BufWriter::new(std::fs::File::create(path).expect("recording"));
        let options = WriterOptions {
            chunk_size: 16 * 1024,
            ..WriterOptions::default()
        };
        RecordingWriter::new(file, options).expect("writer")
    };
    let mut w = writer(first);
    let mut later = second.map(writer);
    w.write(topics::ACQUIRE_HEALTH, T0_NS, &health_at(T0_NS, 1000, 2))
        .expect("health");
    for m in &msgs {
        if matches!(m, Msg::Truth(_)) {
            continue;
        }
        let (_, bytes) = m.encoded();
        let out = match later.as_mut() {
            Some(l) if m.t_ns() >= split_ns => l,
            _ => &mut w,
        };
        out.write_encoded(m.topic(), m.t_ns(), &bytes)
            .expect("message");
    }
    let t = T0_NS + 10_000_000_000;
    let out = later.as_mut().filter(|_| t >= split_ns).unwrap_or(&mut w);
    out.write(topics::ACQUIRE_HEALTH, t, &health_at(t, 1500, 5))
        .expect("health");
    w.finish().expect("finish");
    if let Some(mut l) = later {
        l.finish().expect("finish");
    }
}

/// An ingest worker on `cluster` and `pg`, stopped by the returned sender.
fn start_worker(
    cluster: &NatsCluster,
    pg: &Postgres,
) -> (
    driveby_fleet::watch::Sender<bool>,
    tokio::task::JoinHandle<driveby_fleet::Result<()>>,
) {
    let fleet = FleetConfig::new(cluster.urls(), User::ingest().credentials(), &pg.conn_str())
        .expect("fleet config");
    let (stop, rx) = driveby_fleet::watch::channel(false);
    let stats = std::sync::Arc::new(IngestStats::default());
    let worker = tokio::spawn(async move { run_worker(&fleet, "w0", stats, rx).await });
    (stop, worker)
}

/// Uplink rounds until `done` says so, failing the test with `what` after [`LIMIT`].
async fn round_until(up: &mut Uplink, what: &str, mut done: impl FnMut(&Round) -> bool) {
    let end = Instant::now() + LIMIT;
    loop {
        let r = up.round().await.expect("round");
        if done(&r) {
            return;
        }
        assert!(Instant::now() < end, "timed out waiting for {what}: {r:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

async fn admin_js(cluster: &NatsCluster) -> async_nats::jetstream::Context {
    let fleet = FleetConfig::new(cluster.urls(), User::ingest().credentials(), "unused")
        .expect("fleet config");
    let (client, _) = driveby_fleet::connect::connect(&fleet.nats, "admin")
        .await
        .expect("connect");
    async_nats::jetstream::new(client)
}

fn uplink_config(cluster: &NatsCluster, dir: &Path, trailer: &str, user: &User) -> UplinkConfig {
    let mut c = UplinkConfig::new(
        FLEET,
        trailer,
        dir.join("results.sqlite"),
        dir.join(format!("{trailer}-as-{}.uplink.sqlite", user.name)),
        cluster.urls(),
        user.credentials(),
    )
    .expect("uplink config");
    c.ack_timeout = Duration::from_secs(2);
    c.recordings = Some(dir.join("recordings"));
    c
}

#[tokio::test]
async fn a_crossings_raw_window_reaches_its_trailers_bucket_and_python_mcap_reads_exactly_that_window()
 {
    log_to_test_output();
    let cluster = NatsCluster::start(
        "windows",
        &[User::trailer("ta"), User::trailer("tb"), User::ingest()],
    );
    let dir = TempDir::new("windows");
    std::fs::create_dir_all(dir.path().join("recordings")).expect("recordings dir");
    let recording = dir
        .path()
        .join("recordings")
        .join("trailer-20260101T000000Z-000.mcap");
    record(&recording);
    let report = real_report();
    let mut store = Store::open(dir.path().join("results.sqlite")).expect("store");
    store.insert_if_new(report).expect("stored");
    drop(store);

    let js = admin_js(&cluster).await;
    wait_for("the stream", LIMIT, || async {
        ensure_stream(&js, 3).await.ok()
    })
    .await;

    let cfg = uplink_config(&cluster, dir.path(), "ta", &User::trailer("ta"));
    let mut up = Uplink::connect(cfg).await.expect("connect");
    let mut sent = 0;
    round_until(&mut up, "the window sent", |r| {
        sent += r.windows_sent;
        sent == 1
    })
    .await;
    assert_eq!(up.sent().expect("sent"), 1, "the report went first");

    // The back office finds it by the crossing's identity, in the trailer's bucket.
    let bytes = fetch_window(&js, "ta", &report.bridge_id, report.t_enter_ns).await;
    // Sizes for BENCHMARKS.md: the excerpt is what crosses the link; the bucket's stream holds
    // it in chunks with their headers and the object's metadata, per replica.
    let on_disk = js
        .get_stream(format!("OBJ_{}", window_bucket(FLEET, "ta")))
        .await
        .expect("the bucket's stream")
        .info()
        .await
        .expect("its info")
        .state
        .bytes;
    println!(
        "raw window of one crossing: {} B excerpt on the wire, {on_disk} B in its bucket's \
         stream per replica",
        bytes.len()
    );
    let excerpt = dir.path().join("excerpt.mcap");
    std::fs::write(&excerpt, &bytes).expect("write excerpt");

    let v = check_excerpt(&excerpt, &recording, report);
    assert!(
        v["outside_messages"].as_u64().expect("outside") > 0,
        "the recording is longer than the window, so the cut is a real one: {v}"
    );
    assert!(v["window_messages"].as_u64().expect("n") > 10, "{v}");

    // Another trailer's credentials can neither open this trailer's bucket nor write a chunk
    // into it.
    let tb = User::trailer("tb");
    let cfg_b = uplink_config(&cluster, dir.path(), "tb", &tb);
    let (client_b, _) = driveby_fleet::connect::connect(&cfg_b.nats, "forger")
        .await
        .expect("connect as tb");
    let mut js_b = async_nats::jetstream::new(client_b);
    js_b.set_timeout(Duration::from_secs(2));
    assert!(
        js_b.get_object_store(window_bucket(FLEET, "ta"))
            .await
            .is_err(),
        "tb opened ta's bucket"
    );
    let forged = async {
        js_b.publish(
            format!("$O.{}.C.forged", window_bucket(FLEET, "ta")),
            "forged".into(),
        )
        .await?
        .await
    }
    .await;
    assert!(forged.is_err(), "tb wrote into ta's bucket");
    // ...while its own bucket is its to use.
    let own = uplink_config(&cluster, dir.path(), "tb", &tb);
    let mut up_b = Uplink::connect(own).await.expect("connect");
    round_until(&mut up_b, "tb's own window sent", |r| r.windows_sent == 1).await;
}

#[tokio::test]
async fn a_full_spool_drops_windows_never_reports_and_the_health_summary_in_postgres_counts_them() {
    log_to_test_output();
    let cluster = NatsCluster::start("spool", &[User::trailer("ta"), User::ingest()]);
    let pg = Postgres::start("spool");
    let dir = TempDir::new("spool");
    std::fs::create_dir_all(dir.path().join("recordings")).expect("recordings dir");
    record(
        &dir.path()
            .join("recordings")
            .join("trailer-20260101T000000Z-000.mcap"),
    );
    // Three crossings of the recorded window (the same window, three identities).
    let ids = fill_store(&dir.path().join("results.sqlite"), 0, 0, 3);

    let mut cfg = uplink_config(&cluster, dir.path(), "ta", &User::trailer("ta"));
    // Measure one window, then allow one and a half.
    let mut probe_cfg = cfg.clone();
    probe_cfg.state = dir.path().join("probe.uplink.sqlite");
    let mut probe = Uplink::connect(probe_cfg).await.expect("connect");
    let first = probe.round().await.expect("round without a stream");
    assert_eq!(
        (first.acked, first.failed),
        (0, 3),
        "no stream yet: {first:?}"
    );
    assert_eq!(first.windows_cut, 3, "{first:?}");
    let one = probe.health().expect("health").uplink.windows.spooled_bytes / 3;
    drop(probe);
    cfg.window_backlog_bytes = one * 3 / 2;

    // The hub has no stream yet: nothing is acknowledged, the windows are cut into the spool
    // and two of the three do not fit.
    let mut up = Uplink::connect(cfg).await.expect("connect");
    let r = up.round().await.expect("round");
    assert_eq!((r.acked, r.failed, r.windows_cut), (0, 3, 3), "{r:?}");
    assert_eq!(r.windows_dropped, 2, "{r:?}");
    assert_eq!(up.backlog().expect("backlog"), 3, "every report kept");

    // The hub comes up (its stream, an ingest worker on PostgreSQL).
    let js = admin_js(&cluster).await;
    wait_for("the stream", LIMIT, || async {
        ensure_stream(&js, 3).await.ok()
    })
    .await;
    let (stop, worker) = start_worker(&cluster, &pg);
    let mut sent = 0;
    round_until(&mut up, "reports and the kept window sent", |r| {
        sent += r.windows_sent;
        r.backlog == 0 && sent == 1
    })
    .await;
    assert_eq!(
        up.sent().expect("sent"),
        3,
        "all three reports reached the hub"
    );
    // Sent until acknowledged, as the uplink's loop does (an ack can be slow on a loaded
    // machine; the newest summary stored is the one read below).
    let mut tries = 0;
    let h = loop {
        match up.send_health().await {
            Ok(h) => break h,
            Err(e) => {
                tries += 1;
                assert!(tries < 10, "health summary not acknowledged: {e}");
            }
        }
    };
    assert_eq!(h.uplink.windows.dropped, 2);
    assert_eq!(h.uplink.windows.sent, 1);

    let client = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres");
    let payload: serde_json::Value = wait_for("trailer_health row", LIMIT, || async {
        let row = client
            .query_opt(
                "SELECT payload::text FROM trailer_health WHERE fleet = $1 AND trailer = $2
                 ORDER BY at DESC LIMIT 1",
                &[&FLEET, &"ta"],
            )
            .await
            .ok()??;
        serde_json::from_str(row.get::<_, &str>(0)).ok()
    })
    .await;
    let _ = stop.send(true);
    let _ = worker.await;
    assert_eq!(payload["uplink"]["windows"]["dropped"], 2, "{payload}");
    assert_eq!(payload["uplink"]["windows"]["sent"], 1, "{payload}");
    assert_eq!(payload["uplink"]["reports_unsent"], 0, "{payload}");
    assert_eq!(payload["uplink"]["reports_sent"], 3, "{payload}");
    assert!(
        payload["uplink"]["last_ack_unix_ms"].as_i64().is_some(),
        "{payload}"
    );
    // The sensor nodes from the newest two recorded health messages: 500 frames in 10 s.
    let nodes = payload["nodes"].as_array().expect("nodes");
    assert_eq!(nodes.len(), 2, "{payload}");
    for n in nodes {
        assert_eq!(n["frames"], 1500, "{payload}");
        assert_eq!(n["counter_gaps"], 5, "{payload}");
        let rate = n["rate_hz"].as_f64().expect("rate");
        assert!((rate - 50.0).abs() < 1e-9, "{payload}");
    }
    assert_eq!(payload["counter_gaps"], 10, "{payload}");
    assert!(
        payload["gnss"]["fix"]["lat_deg"].as_f64().is_some(),
        "{payload}"
    );
    assert_eq!(ids.len(), 3);
}

/// A window whose end the recordings do not reach yet (the recorder is still writing) is left
/// for a later round, with no outcome recorded, and so is the next stored crossing although its
/// window is recorded (windows are cut in row order, and the cursor must not pass the one
/// waiting). Once the rest is recorded both are cut, once, and the waiting one's excerpt holds
/// what a whole recording gives. No hub is needed: windows are cut while reports wait.
#[tokio::test]
async fn a_window_not_recorded_yet_waits_and_is_cut_once_the_recording_reaches_it() {
    log_to_test_output();
    let report = real_report();
    let (start, end) = driveby_fleet::uplink::window::window_of(report);
    // The next stored crossing's window ends where the first one's begins.
    let shift = |t: u64| t - (end - start);
    let mut earlier = report.clone();
    earlier.t_enter_ns = shift(earlier.t_enter_ns);
    earlier.t_exit_ns = shift(earlier.t_exit_ns);
    earlier.window_start_ns = earlier.window_start_ns.map(shift);
    earlier.window_end_ns = earlier.window_end_ns.map(shift);
    assert!(
        shift(start) > T0_NS,
        "the recording holds the earlier window"
    );
    let offline = vec![format!("nats://127.0.0.1:{}", common::free_port())];
    let spooled = |up: &mut Uplink| up.health().expect("health").uplink.windows;
    let uplink = |dir: &Path| {
        let mut store = Store::open(dir.join("results.sqlite")).expect("store");
        store.insert_if_new(report).expect("stored");
        store.insert_if_new(&earlier).expect("stored");
        let mut c = UplinkConfig::new(
            FLEET,
            "ta",
            dir.join("results.sqlite"),
            dir.join("uplink.sqlite"),
            offline.clone(),
            User::trailer("ta").credentials(),
        )
        .expect("uplink config");
        c.ack_timeout = Duration::from_millis(200);
        c.recordings = Some(dir.join("recordings"));
        std::fs::create_dir_all(dir.join("recordings")).expect("recordings dir");
        c
    };

    // The reference: the whole crossing in one file.
    let whole = TempDir::new("window-whole");
    let cfg = uplink(whole.path());
    record(&whole.path().join("recordings").join("r-000.mcap"));
    let mut up = Uplink::connect(cfg).await.expect("connect");
    assert_eq!(up.round().await.expect("round").windows_cut, 2);
    let want = spooled(&mut up);
    assert_eq!((want.spooled, want.unavailable), (2, 0), "{want:?}");

    // The recorder has written up to the middle of the window so far (just now: the folder
    // is not quiet).
    let split = TempDir::new("window-split");
    let cfg = uplink(split.path());
    let rec = split.path().join("recordings");
    let middle = start + (end - start) / 2;
    let staging = split.path().join("r-001.mcap");
    record_split(&rec.join("r-000.mcap"), Some(&staging), middle);
    let mut up = Uplink::connect(cfg).await.expect("connect");
    for _ in 0..3 {
        let r = up.round().await.expect("round");
        assert_eq!((r.windows_cut, r.windows_unavailable), (0, 0), "{r:?}");
    }
    let w = spooled(&mut up);
    assert_eq!((w.spooled, w.unavailable, w.unsendable), (0, 0, 0), "{w:?}");

    // The rest arrives (the recorder rotated into a second file).
    std::fs::rename(&staging, rec.join("r-001.mcap")).expect("second file");
    let r = up.round().await.expect("round");
    assert_eq!(r.windows_cut, 2, "{r:?}");
    assert_eq!(up.round().await.expect("round").windows_cut, 0, "cut once");
    assert_eq!(spooled(&mut up).spooled, 2);
    // The same messages as from the one file (the excerpts' bytes differ in channel ids and
    // sequence numbers, which follow each file).
    assert_eq!(
        excerpt_messages(split.path()),
        excerpt_messages(whole.path())
    );
}

/// The (topic, log time, payload) of every message of the excerpt cut for [`real_report`]
/// from `dir`'s recordings.
fn excerpt_messages(dir: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let report = real_report();
    let json = serde_json::to_string(&report).expect("json");
    let mut rec = driveby_fleet::uplink::window::Recordings::new(&dir.join("recordings"));
    let Ok(driveby_fleet::uplink::window::Cut::Window { mcap, messages }) = rec.cut(report, &json)
    else {
        panic!("no window cut from {}", dir.display());
    };
    let got: Vec<_> = mcap::MessageStream::new(&mcap)
        .expect("excerpt")
        .map(|m| {
            let m = m.expect("message");
            (m.channel.topic.clone(), m.log_time, m.data.into_owned())
        })
        .collect();
    assert_eq!(
        got.len() as u64,
        messages + 1,
        "the messages and the report"
    );
    got
}

/// Health summaries made while the hub cannot take them wait in the uplink's spool and reach
/// `trailer_health` once it can, each once and with its own time; the spool is then empty.
#[tokio::test]
async fn health_summaries_the_hub_missed_are_kept_and_arrive_once_it_is_back() {
    log_to_test_output();
    let cluster = NatsCluster::start("health-spool", &[User::trailer("ta"), User::ingest()]);
    let pg = Postgres::start("health-spool");
    let dir = TempDir::new("health-spool");
    std::fs::create_dir_all(dir.path().join("recordings")).expect("recordings dir");
    fill_store(&dir.path().join("results.sqlite"), 0, 0, 1);
    let cfg = uplink_config(&cluster, dir.path(), "ta", &User::trailer("ta"));
    let spooled = |cfg: &UplinkConfig| -> Vec<i64> {
        driveby_fleet::uplink::state::State::open_read_only(&cfg.state)
            .expect("state")
            .expect("the uplink's state file")
            .spooled_health(100)
            .expect("spool")
            .into_iter()
            .map(|(t, _)| t)
            .collect()
    };

    // No stream yet: three summaries are refused and kept.
    let mut up = Uplink::connect(cfg.clone()).await.expect("connect");
    for _ in 0..3 {
        assert!(up.send_health().await.is_err(), "no stream to take it");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let missed = spooled(&cfg);
    assert_eq!(missed.len(), 3, "{missed:?}");

    // The hub comes up; the next summary goes first, then the three.
    let (stop, worker) = start_worker(&cluster, &pg);
    let end = Instant::now() + LIMIT;
    let h = loop {
        match up.send_health().await {
            Ok(h) => break h,
            Err(e) => assert!(Instant::now() < end, "no summary acknowledged: {e}"),
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert!(spooled(&cfg).is_empty(), "all sent: {:?}", spooled(&cfg));

    let client = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres");
    let mut want = missed.clone();
    want.push(h.at_unix_ms);
    let stored: Vec<i64> = wait_for("the missed summaries in trailer_health", LIMIT, || async {
        let rows = client
            .query(
                "SELECT round(extract(epoch FROM at) * 1000)::int8 FROM trailer_health
                 WHERE fleet = $1 AND trailer = $2 ORDER BY at",
                &[&FLEET, &"ta"],
            )
            .await
            .ok()?;
        let got: Vec<i64> = rows.iter().map(|r| r.get(0)).collect();
        want.iter().all(|t| got.contains(t)).then_some(got)
    })
    .await;
    let distinct: std::collections::BTreeSet<_> = stored.iter().collect();
    assert_eq!(distinct.len(), stored.len(), "each once: {stored:?}");
    let _ = stop.send(true);
    let _ = worker.await;
}
