//! Who may say what: a trailer's credentials publish only under its own subjects (the NATS
//! server refuses the rest), and plaintext to a server off this machine is refused by
//! configuration unless explicitly allowed.

mod common;

use std::time::{Duration, Instant};

use common::{FLEET, NatsCluster, TempDir, User, fill_store, wait_for};
use driveby_fleet::FleetError;
use driveby_fleet::config::{FleetConfig, UplinkConfig};
use driveby_fleet::ingest::ensure_stream;
use driveby_fleet::subjects::STREAM;
use driveby_fleet::uplink::Uplink;

const LIMIT: Duration = Duration::from_secs(25);

#[tokio::test]
async fn trailer_a_cannot_publish_as_trailer_b() {
    // Trailer C signs in with an nkey instead of a password.
    let users = [
        User::trailer("ta"),
        User::trailer("tb"),
        User::trailer_nkey("tc"),
        User::ingest(),
    ];
    let cluster = NatsCluster::start("perm", &users);
    let dir = TempDir::new("perm");
    let store = dir.path().join("results.sqlite");
    fill_store(&store, 0, 0, 5);
    // The back office makes the stream.
    let fleet = FleetConfig::new(cluster.urls(), User::ingest().credentials(), "unused")
        .expect("fleet config");
    let (client, _) = driveby_fleet::connect::connect(&fleet.nats, "admin")
        .await
        .expect("connect");
    let js = async_nats::jetstream::new(client);
    let mut stream = wait_for("the stream", LIMIT, || async {
        ensure_stream(&js, 3).await.ok()
    })
    .await;

    let config = |trailer: &str, user: &User| {
        let mut c = UplinkConfig::new(
            FLEET,
            trailer,
            store.clone(),
            dir.path()
                .join(format!("{trailer}-as-{}.uplink.sqlite", user.name)),
            cluster.urls(),
            user.credentials(),
        )
        .expect("uplink config");
        c.ack_timeout = Duration::from_millis(500);
        c
    };

    // Trailer A's credentials, trailer B's subject: refused by the server.
    let mut forger = Uplink::connect(config("tb", &User::trailer("ta")))
        .await
        .expect("connect");
    let r = forger.round().await.expect("round");
    assert_eq!((r.acked, r.failed, r.backlog), (0, 5, 5));
    let refusal = wait_for("the server's refusal", LIMIT, || async {
        forger
            .events()
            .server_errors
            .into_iter()
            .find(|e| e.contains("Permissions Violation for Publish"))
    })
    .await;
    assert!(
        refusal.contains("driveby.v1.acme.tb.report"),
        "the refusal names the subject: {refusal}"
    );
    assert_eq!(forger.sent().expect("sent"), 0);

    // The same credentials under their own subject: stored.
    let mut honest = Uplink::connect(config("ta", &User::trailer("ta")))
        .await
        .expect("connect");
    let end = Instant::now() + LIMIT;
    loop {
        let r = honest.round().await.expect("round");
        if r.backlog == 0 {
            break;
        }
        assert!(
            Instant::now() < end,
            "trailer A's own reports were not taken"
        );
    }
    assert_eq!(honest.sent().expect("sent"), 5);

    // An nkey-authenticated trailer publishes under its own subject as well.
    let mut by_nkey = Uplink::connect(config("tc", &users[2]))
        .await
        .expect("connect");
    let end = Instant::now() + LIMIT;
    while by_nkey.round().await.expect("round").backlog > 0 {
        assert!(Instant::now() < end, "trailer C's reports were not taken");
    }
    assert_eq!(by_nkey.sent().expect("sent"), 5);
    let info = stream.info().await.expect("stream info");
    assert_eq!(info.config.name, STREAM);
    assert_eq!(
        info.state.messages, 10,
        "A's and C's reports, nothing of the forger's"
    );
}

fn write(dir: &TempDir, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).expect("write");
    p
}

fn uplink_toml(servers: &str, extra: &str) -> String {
    format!(
        "fleet = \"acme\"\ntrailer = \"t1\"\nstore = \"/x/results.sqlite\"\nstate = \"/x/uplink.sqlite\"\nservers = [{servers}]\n{extra}\n"
    )
}

#[test]
fn plaintext_to_a_remote_server_is_refused_unless_allowed() {
    let dir = TempDir::new("tls");
    let remote = "\"nats://hub.example.invalid:4222\"";
    // TLS off to a remote host: refused, naming the file and the key.
    let p = write(&dir, "a.toml", &uplink_toml(remote, "tls = false"));
    let err = UplinkConfig::load(&p).expect_err("plaintext refused");
    let msg = err.to_string();
    assert!(matches!(err, FleetError::Config(_)), "{msg}");
    assert!(
        msg.contains("a.toml") && msg.contains("tls") && msg.contains("allow_plaintext"),
        "{msg}"
    );
    // Unset: TLS on for a remote host, off on loopback.
    let p = write(&dir, "b.toml", &uplink_toml(remote, ""));
    assert!(UplinkConfig::load(&p).expect("loads").nats.tls);
    let p = write(
        &dir,
        "c.toml",
        &uplink_toml(
            "\"nats://127.0.0.1:4222\", \"localhost:4223\", \"[::1]:4224\"",
            "",
        ),
    );
    assert!(!UplinkConfig::load(&p).expect("loads").nats.tls);
    // One remote server among loopback ones is enough to need TLS.
    let p = write(
        &dir,
        "d.toml",
        &uplink_toml(
            "\"nats://127.0.0.1:4222\", \"nats://10.0.0.9:4222\"",
            "tls = false",
        ),
    );
    assert!(UplinkConfig::load(&p).is_err());
    // Explicitly allowed.
    let p = write(
        &dir,
        "e.toml",
        &uplink_toml(remote, "tls = false\nallow_plaintext = true"),
    );
    assert!(!UplinkConfig::load(&p).expect("allowed").nats.tls);
    // The back office follows the same rule.
    let p = write(
        &dir,
        "fleet.toml",
        &format!("servers = [{remote}]\ntls = false\npostgres = \"host=127.0.0.1\"\n"),
    );
    let msg = FleetConfig::load(&p).expect_err("refused").to_string();
    assert!(
        msg.contains("fleet.toml") && msg.contains("allow_plaintext"),
        "{msg}"
    );
}

#[test]
fn bad_names_and_credentials_are_config_errors_naming_the_key() {
    let dir = TempDir::new("names");
    let p = write(
        &dir,
        "a.toml",
        &uplink_toml("\"127.0.0.1:4222\"", "").replace("\"t1\"", "\"t1.>\""),
    );
    let msg = UplinkConfig::load(&p)
        .expect_err("a dot in a subject token")
        .to_string();
    assert!(msg.contains("trailer") && msg.contains("t1.>"), "{msg}");
    let p = write(
        &dir,
        "b.toml",
        &uplink_toml(
            "\"127.0.0.1:4222\"",
            "[auth]\nuser = \"t1\"\npassword_file = \"/nonexistent/pw\"",
        ),
    );
    let msg = UplinkConfig::load(&p)
        .expect_err("missing password file")
        .to_string();
    assert!(msg.contains("/nonexistent/pw"), "{msg}");
    let pw = write(&dir, "pw", "s3cret\n");
    let p = write(
        &dir,
        "c.toml",
        &uplink_toml(
            "\"127.0.0.1:4222\"",
            &format!(
                "[auth]\nuser = \"t1\"\npassword_file = \"{}\"",
                pw.display()
            ),
        ),
    );
    let cfg = UplinkConfig::load(&p).expect("loads");
    assert!(
        !format!("{cfg:?}").contains("s3cret"),
        "secrets stay out of debug output"
    );
    let p = write(
        &dir,
        "d.toml",
        &uplink_toml("\"127.0.0.1:4222\"", "batch = 0"),
    );
    let msg = UplinkConfig::load(&p).expect_err("batch 0").to_string();
    assert!(msg.contains("batch"), "{msg}");
}

#[test]
fn the_shipped_configs_load() {
    let dir = TempDir::new("shipped");
    let cfg_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware-config");
    let secret = write(&dir, "secret", "not-a-real-password\n");
    let load = |name: &str, from: &str| {
        let text = std::fs::read_to_string(cfg_dir.join(name)).expect("shipped config");
        assert!(text.contains(from), "{name} names {from}");
        write(
            &dir,
            name,
            &text.replace(from, &secret.display().to_string()),
        )
    };
    let up = UplinkConfig::load(&load("uplink.toml", "/etc/driveby/uplink.password"))
        .expect("uplink.toml loads");
    assert!(up.nats.tls, "a remote hub gets TLS");
    assert_eq!(
        up.store,
        std::path::Path::new("/var/lib/driveby/process.sqlite")
    );
    let fleet = FleetConfig::load(&load("fleet.toml", "/etc/driveby/fleet-ingest.password"))
        .expect("fleet.toml loads");
    assert_eq!((fleet.replicas, fleet.durable.as_str()), (3, "ingest"));
}

#[test]
fn the_statistic_section_is_read_and_out_of_range_keys_are_named() {
    let dir = TempDir::new("statistic");
    let base = "servers = [\"nats://127.0.0.1:4222\"]\npostgres = \"host=127.0.0.1\"\n";
    let p = write(&dir, "none.toml", base);
    assert_eq!(
        FleetConfig::load(&p).expect("defaults").statistic,
        driveby_fleet::statistic::StatConfig::default()
    );
    let p = write(
        &dir,
        "set.toml",
        &format!("{base}[statistic]\nbaseline = 30\nsliding = 10\ndraws = 999\n"),
    );
    let s = FleetConfig::load(&p).expect("set").statistic;
    assert_eq!((s.baseline, s.sliding, s.draws), (30, 10, 999));
    for (bad, key) in [
        ("sliding = 60", "statistic.sliding"),
        ("alarm_rate = 0.1", "statistic.alarm_rate"),
        ("draws = 5", "statistic.draws"),
        ("nonsense = 1", "nonsense"),
    ] {
        let p = write(&dir, "bad.toml", &format!("{base}[statistic]\n{bad}\n"));
        let msg = FleetConfig::load(&p).expect_err(bad).to_string();
        assert!(
            msg.contains("bad.toml") && msg.contains(key),
            "{bad}: {msg}"
        );
    }
}
