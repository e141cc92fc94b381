//! The hub's account from the fleet's roster (`driveby fleet hub-config`): a roster holding a
//! password, a seed or a malformed key, a repeated trailer or a name that is no subject token is
//! refused naming the file and the key (and never echoing the secret); on the real 3-node
//! cluster built from a roster, each role may do its job and nothing of another's: an ingest
//! worker stores the trailers' reports (password and nkey trailers) but cannot forge one, the
//! dashboard reads a trailer's window but cannot write, purge or delete it.

mod common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{FLEET, NatsCluster, Postgres, TempDir, User, fill_store, fleet_count, wait_for};
use driveby_fleet::FleetError;
use driveby_fleet::config::{FleetConfig, UplinkConfig};
use driveby_fleet::hub::{Login, Role, Roster};
use driveby_fleet::ingest::{IngestStats, run_worker};
use driveby_fleet::subjects::{STREAM, report_subject, window_bucket};
use driveby_fleet::uplink::Uplink;
use tokio::io::AsyncReadExt;

const LIMIT: Duration = Duration::from_secs(25);

/// bcrypt of "secret" at cost 4, from the C library's crypt(3) (libxcrypt), not from the crate
/// the tests hash with.
const HASH: &str = "$2b$04$PbH/VU1epAxotlR3poHb4umlDNrSfExDCp1Cy1hFIigUczs5U9H6a";

fn user_key() -> String {
    nkeys::KeyPair::new_user().public_key()
}

fn refused(dir: &TempDir, text: &str) -> String {
    let p = dir.path().join("roster.toml");
    std::fs::write(&p, text).expect("write roster");
    let err = Roster::load(&p).expect_err("refused");
    let msg = err.to_string();
    assert!(matches!(err, FleetError::Config(_)), "{msg}");
    assert!(
        msg.contains(&p.display().to_string()),
        "names the file: {msg}"
    );
    msg
}

#[test]
fn a_roster_is_read_into_its_members_with_the_trailers_user_defaulting_to_its_name() {
    let (k1, k2) = (user_key(), user_key());
    let text = format!(
        "fleet = \"acme\"\n\
         [[trailer]]\nname = \"t1\"\nnkey = \"{k1}\"\n\
         [[trailer]]\nname = \"t2\"\npassword_hash = \"{HASH}\"\n\
         [[trailer]]\nname = \"t3\"\nuser = \"trailer-3\"\npassword_hash = \"{HASH}\"\n\
         [[ingest]]\nuser = \"ingest\"\npassword_hash = \"{HASH}\"\n\
         [[dashboard]]\nnkey = \"{k2}\"\n"
    );
    let r = Roster::parse("roster.toml", &text).expect("valid");
    assert_eq!((r.fleet.as_str(), r.account.as_str()), ("acme", "acme"));
    let got: Vec<(Role, Login)> = r.members.into_iter().map(|m| (m.role, m.login)).collect();
    let pw = |u: &str| Login::Password {
        user: u.into(),
        hash: HASH.into(),
    };
    assert_eq!(
        got,
        [
            (Role::Trailer("t1".into()), Login::Nkey(k1)),
            (Role::Trailer("t2".into()), pw("t2")),
            (Role::Trailer("t3".into()), pw("trailer-3")),
            (Role::Ingest, pw("ingest")),
            (Role::Dashboard, Login::Nkey(k2)),
        ]
    );
}

#[test]
fn a_roster_with_a_secret_a_bad_key_a_repeat_or_a_bad_token_is_refused_naming_the_file_and_key() {
    let dir = TempDir::new("roster");
    let key = user_key();
    let trailer = |body: &str| format!("fleet = \"acme\"\n[[trailer]]\nname = \"t1\"\n{body}\n");

    // A plaintext password, under its own key or posing as a hash: refused, not echoed.
    let msg = refused(&dir, &trailer("password = \"hunter2-secret\""));
    assert!(msg.contains("trailer[0].password"), "{msg}");
    assert!(
        !msg.contains("hunter2"),
        "the password is not echoed: {msg}"
    );
    let msg = refused(&dir, &trailer("password_hash = \"hunter2-secret\""));
    assert!(msg.contains("trailer[0].password_hash"), "{msg}");
    assert!(msg.contains("bcrypt"), "{msg}");
    assert!(
        !msg.contains("hunter2"),
        "the password is not echoed: {msg}"
    );
    // A hash one character short is no hash.
    let msg = refused(
        &dir,
        &trailer(&format!("password_hash = \"{}\"", &HASH[..59])),
    );
    assert!(msg.contains("trailer[0].password_hash"), "{msg}");

    // A user key with one character changed fails its checksum.
    let mut bad: Vec<u8> = key.clone().into_bytes();
    bad[10] = if bad[10] == b'A' { b'B' } else { b'A' };
    let bad = String::from_utf8(bad).expect("ascii");
    let msg = refused(&dir, &trailer(&format!("nkey = \"{bad}\"")));
    assert!(
        msg.contains("trailer[0].nkey") && msg.contains(&bad),
        "{msg}"
    );
    // An account's key is no user's.
    let account = nkeys::KeyPair::new_account().public_key();
    let msg = refused(&dir, &trailer(&format!("nkey = \"{account}\"")));
    assert!(msg.contains("trailer[0].nkey"), "{msg}");
    // A seed is a secret: refused without showing it.
    let seed = nkeys::KeyPair::new_user().seed().expect("seed");
    let msg = refused(&dir, &trailer(&format!("nkey = \"{seed}\"")));
    assert!(msg.contains("trailer[0].nkey"), "{msg}");
    assert!(!msg.contains(&seed[4..]), "the seed is not echoed: {msg}");
    // Both logins, or neither.
    let msg = refused(
        &dir,
        &trailer(&format!("nkey = \"{key}\"\npassword_hash = \"{HASH}\"")),
    );
    assert!(msg.contains("trailer[0]"), "{msg}");
    let msg = refused(&dir, &trailer(""));
    assert!(msg.contains("trailer[0]"), "{msg}");

    // The same trailer twice, and the same key for two users.
    let msg = refused(
        &dir,
        &format!(
            "fleet = \"acme\"\n[[trailer]]\nname = \"t1\"\nnkey = \"{key}\"\n\
             [[trailer]]\nname = \"t1\"\npassword_hash = \"{HASH}\"\n"
        ),
    );
    assert!(
        msg.contains("trailer[1].name") && msg.contains("trailer[0].name"),
        "{msg}"
    );
    let msg = refused(
        &dir,
        &format!(
            "fleet = \"acme\"\n[[trailer]]\nname = \"t1\"\nnkey = \"{key}\"\n\
             [[dashboard]]\nnkey = \"{key}\"\n"
        ),
    );
    assert!(msg.contains("dashboard[0].nkey"), "{msg}");
    let msg = refused(
        &dir,
        &format!(
            "fleet = \"acme\"\n[[trailer]]\nname = \"ingest\"\npassword_hash = \"{HASH}\"\n\
             [[ingest]]\nuser = \"ingest\"\npassword_hash = \"{HASH}\"\n"
        ),
    );
    assert!(msg.contains("ingest[0].user"), "{msg}");

    // Names that are no subject token would widen the trailer's permission.
    let msg = refused(
        &dir,
        &format!("fleet = \"acme\"\n[[trailer]]\nname = \"t1.>\"\nnkey = \"{key}\"\n"),
    );
    assert!(
        msg.contains("trailer[0].name") && msg.contains("t1.>"),
        "{msg}"
    );
    let msg = refused(&dir, "fleet = \"ac me\"\n");
    assert!(msg.contains("fleet"), "{msg}");
    let msg = refused(&dir, "fleet = \"acme\"\naccount = \"*\"\n");
    assert!(msg.contains("account"), "{msg}");
    // An unknown key (a typo) is named.
    let msg = refused(&dir, &trailer(&format!("nkeys = \"{key}\"")));
    assert!(msg.contains("nkeys"), "{msg}");
}

fn uplink_config(cluster: &NatsCluster, dir: &TempDir, trailer: &str, user: &User) -> UplinkConfig {
    let mut c = UplinkConfig::new(
        FLEET,
        trailer,
        dir.path().join(format!("{trailer}.results.sqlite")),
        dir.path().join(format!("{trailer}.uplink.sqlite")),
        cluster.urls(),
        user.credentials(),
    )
    .expect("uplink config");
    c.ack_timeout = Duration::from_secs(1);
    c
}

/// A JetStream context signed in as `user`, its requests given up after 2 s, and what the
/// servers told that connection. A trailer (`inbox` its name) asks for replies in its own
/// inbox, as its uplink does.
async fn js_as(
    cluster: &NatsCluster,
    user: &User,
    inbox: Option<&str>,
) -> (
    async_nats::jetstream::Context,
    Arc<driveby_fleet::connect::ConnectionEvents>,
) {
    let mut cfg = FleetConfig::new(cluster.urls(), user.credentials(), "unused").expect("config");
    cfg.nats.inbox_prefix = inbox.map(|t| driveby_fleet::subjects::trailer_inbox(FLEET, t));
    let (client, events) = driveby_fleet::connect::connect(&cfg.nats, &user.name)
        .await
        .expect("connect");
    let mut js = async_nats::jetstream::new(client);
    js.set_timeout(Duration::from_secs(2));
    (js, events)
}

/// Waits for the server's refusal of a subscription to `subject` on the connection of
/// `events`.
async fn subscribe_refusal(
    events: &driveby_fleet::connect::ConnectionEvents,
    subject: &str,
) -> String {
    wait_for("the server's refusal", LIMIT, || async {
        events.snapshot().server_errors.into_iter().find(|e| {
            e.contains("Permissions Violation for Subscription")
                && e.contains(&format!("\"{subject}\""))
        })
    })
    .await
}

/// Waits for the server's refusal of a publish to `subject` on the connection of `events`.
async fn refusal(events: &driveby_fleet::connect::ConnectionEvents, subject: &str) -> String {
    wait_for("the server's refusal", LIMIT, || async {
        events.snapshot().server_errors.into_iter().find(|e| {
            e.contains("Permissions Violation for Publish") && e.contains(&format!("\"{subject}\""))
        })
    })
    .await
}

#[tokio::test]
async fn each_role_of_the_roster_does_its_job_on_the_real_cluster_and_nothing_of_anothers() {
    let users = [
        User::trailer("ta"),
        User::trailer_nkey("tc"),
        User::worker("worker"),
        User::dashboard("web").with_nkey(),
    ];
    let [ta, tc, worker, web] = &users;
    let cluster = NatsCluster::start("roles", &users);
    let pg = Postgres::start("roles");
    let dir = TempDir::new("roles");

    // The worker's own list makes the stream and its consumers and stores what comes.
    let mut fleet = FleetConfig::new(cluster.urls(), worker.credentials(), &pg.conn_str())
        .expect("fleet config");
    fleet.batch = 10;
    let stats = Arc::new(IngestStats::default());
    let (stop, rx) = tokio::sync::watch::channel(false);
    let worker_task = {
        let (cfg, s) = (fleet.clone(), Arc::clone(&stats));
        tokio::spawn(async move { run_worker(&cfg, "w", s, rx).await.expect("worker") })
    };

    // A password trailer and an nkey trailer each send their own reports.
    for (i, (name, user)) in [("ta", ta), ("tc", tc)].into_iter().enumerate() {
        fill_store(&dir.path().join(format!("{name}.results.sqlite")), i, 0, 3);
        let mut up = Uplink::connect(uplink_config(&cluster, &dir, name, user))
            .await
            .expect("connect");
        let end = Instant::now() + LIMIT;
        while up.round().await.expect("round").backlog > 0 {
            assert!(Instant::now() < end, "{name}'s reports were not taken");
        }
        assert_eq!(up.sent().expect("sent"), 3, "{name}");
    }
    let client = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres");
    wait_for("6 rows in PostgreSQL", LIMIT, || async {
        (fleet_count(&client).await == 6).then_some(())
    })
    .await;

    // ...and acknowledged every one of them (a refused ack would leave them pending).
    let (js_w, events_w) = js_as(&cluster, worker, None).await;
    wait_for("every report acknowledged", LIMIT, || async {
        let mut c: async_nats::jetstream::consumer::PullConsumer = js_w
            .get_consumer_from_stream(&fleet.durable, STREAM)
            .await
            .ok()?;
        let i = c.info().await.ok()?;
        (i.num_ack_pending == 0 && i.num_pending == 0 && i.ack_floor.stream_sequence >= 6)
            .then_some(())
    })
    .await;

    // The worker cannot publish a report as a trailer.
    let subject = report_subject(FLEET, "ta");
    let forged = async { js_w.publish(subject.clone(), "{}".into()).await?.await }.await;
    assert!(forged.is_err(), "the worker published a report");
    refusal(&events_w, &subject).await;

    // Trailer A keeps a window in its own bucket.
    // (Allowed, so given the time a 3-replica bucket and its 4 MiB take on a loaded machine.)
    let (mut js_a, _) = js_as(&cluster, ta, Some("ta")).await;
    js_a.set_timeout(Duration::from_secs(10));
    let bucket = window_bucket(FLEET, "ta");
    // A try that timed out may have made it: the next finds it.
    let store = wait_for("ta makes its bucket", LIMIT, || async {
        let made = js_a
            .create_object_store(async_nats::jetstream::object_store::Config {
                bucket: bucket.clone(),
                num_replicas: 3,
                ..Default::default()
            })
            .await;
        match made {
            Ok(s) => Some(s),
            Err(_) => js_a.get_object_store(&bucket).await.ok(),
        }
    })
    .await;
    // 4 MiB: big enough that its ordered consumer asks for flow control.
    let window: Vec<u8> = (0..4u32 << 20)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8)
        .collect();
    store
        .put("bridge-1/17.mcap", &mut window.as_slice())
        .await
        .expect("ta writes its window");

    // Trailer A hears only its own replies: another trailer's inbox, and the default one that
    // every back-office reply goes to, are refused to it.
    let mut a_cfg = FleetConfig::new(cluster.urls(), ta.credentials(), "unused").expect("config");
    a_cfg.nats.inbox_prefix = Some(driveby_fleet::subjects::trailer_inbox(FLEET, "ta"));
    let (a_client, a_events) = driveby_fleet::connect::connect(&a_cfg.nats, "ta listening")
        .await
        .expect("connect");
    let others = [
        format!("{}.>", driveby_fleet::subjects::trailer_inbox(FLEET, "tc")),
        "_INBOX.>".to_owned(),
    ];
    let mut subs = Vec::new();
    for subject in &others {
        subs.push(
            a_client
                .subscribe(subject.clone())
                .await
                .expect("subscribe sent"),
        );
        subscribe_refusal(&a_events, subject).await;
    }
    let own = driveby_fleet::subjects::trailer_reply_subscribe(FLEET, "ta");
    let _own_sub = a_client
        .subscribe(own.clone())
        .await
        .expect("subscribe sent");
    a_client.flush().await.expect("flush");
    assert!(
        !a_events
            .snapshot()
            .server_errors
            .iter()
            .any(|e| e.contains(&format!("\"{own}\""))),
        "its own inbox is refused: {:?}",
        a_events.snapshot().server_errors
    );

    // The dashboard and the worker read it, object and bytes.
    let (js_d, events_d) = js_as(&cluster, web, None).await;
    for (who, js) in [("dashboard", &js_d), ("worker", &js_w)] {
        let b = js.get_object_store(&bucket).await.expect(who);
        let mut object = b.get("bridge-1/17.mcap").await.expect(who);
        let mut bytes = Vec::new();
        // A reader that may not answer the consumer's flow control stalls: fail, not hang.
        tokio::time::timeout(LIMIT, object.read_to_end(&mut bytes))
            .await
            .unwrap_or_else(|_| panic!("{who}'s read of the window stalled"))
            .expect(who);
        assert_eq!(bytes.len(), window.len(), "{who}");
        assert!(bytes == window, "{who} read the window as written");
    }

    // The dashboard cannot write or delete it, nor publish a report.
    let chunk = format!("$O.{bucket}.C.forged");
    let w = async { js_d.publish(chunk.clone(), "forged".into()).await?.await }.await;
    assert!(w.is_err(), "the dashboard wrote a chunk");
    refusal(&events_d, &chunk).await;
    let b = js_d.get_object_store(&bucket).await.expect("bucket");
    assert!(
        b.delete("bridge-1/17.mcap").await.is_err(),
        "the dashboard deleted the window"
    );
    assert!(
        js_d.delete_object_store(&bucket).await.is_err(),
        "the dashboard deleted the bucket"
    );
    let subject = report_subject(FLEET, "tc");
    let r = async { js_d.publish(subject.clone(), "{}".into()).await?.await }.await;
    assert!(r.is_err(), "the dashboard published a report");
    refusal(&events_d, &subject).await;
    // ...and the worker cannot delete the trailer's bucket either.
    assert!(
        js_w.delete_object_store(&bucket).await.is_err(),
        "the worker deleted the bucket"
    );
    // Everything is still there.
    let mut object = js_d
        .get_object_store(&bucket)
        .await
        .expect("bucket")
        .get("bridge-1/17.mcap")
        .await
        .expect("the window is still there");
    let mut bytes = Vec::new();
    object.read_to_end(&mut bytes).await.expect("read");
    assert!(bytes == window, "the window is unchanged");

    stop.send(true).expect("stop");
    worker_task.await.expect("worker joins");
    assert_eq!(stats.stored(), 6);
}
