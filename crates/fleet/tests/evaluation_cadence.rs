//! How often a bridge is evaluated (migration 0015, fleet.toml `[statistic] evaluate_every_s`):
//! at most once per interval however many stored crossings queue it meanwhile, so that the
//! alarm's false-alarm rate per evaluation bounds a yearly rate; a bridge that is due is
//! evaluated on all its crossings; the interval and `stop_after` are read from fleet.toml and
//! out-of-range values are refused by name. In a real PostgreSQL.

mod common;
mod synth;

use std::time::Duration;

use common::{Postgres, TempDir};
use driveby_fleet::config::FleetConfig;
use driveby_fleet::evaluate::{ENQUEUE, drain};
use driveby_fleet::statistic::{StatConfig, yearly_alarm_bound};
use synth::{Rng, history, report_json};
use tokio_postgres::Client;

const FLEET: &str = "acme";

fn cfg(evaluate_every: Duration) -> StatConfig {
    StatConfig {
        baseline: 10,
        sliding: 3,
        draws: 99,
        evaluate_every,
        ..StatConfig::default()
    }
}

/// Stores `n` crossings of trailer `t0` on `bridge` from index `from`, each queueing the
/// bridge as the ingest transaction does.
async fn store(pg: &Client, bridge: &str, rng: &mut Rng, from: usize, n: usize) {
    let h = history(rng, 0, from + n, 0, 0.0, 1.0);
    for (i, u) in h.iter().enumerate().skip(from) {
        let t_ns = (i as i64 + 1) * 1_000_000_000;
        pg.execute(
            "INSERT INTO crossings (fleet, trailer, bridge_id, t_enter_ns, report, source_row,
                stream_seq) VALUES ($1, 't0', $2, $3, $4::text::jsonb, 0, 0)",
            &[&FLEET, &bridge, &t_ns, &report_json(u, bridge, t_ns as u64)],
        )
        .await
        .expect("crossing");
        pg.execute(ENQUEUE, &[&FLEET, &bridge])
            .await
            .expect("queue");
    }
}

async fn one(pg: &Client, sql: &str) -> i64 {
    pg.query_one(sql, &[]).await.expect(sql).get(0)
}

/// The crossings the bridge's latest evaluation counts, and its evaluations written.
async fn evaluated(pg: &Client, bridge: &str) -> (i64, i64) {
    let r = pg
        .query_one(
            "SELECT coalesce((SELECT n_crossings FROM bridge_states WHERE bridge_id = $1), 0),
                    (SELECT count(*) FROM bridge_evaluations WHERE bridge_id = $1)",
            &[&bridge],
        )
        .await
        .expect("evaluations");
    (r.get(0), r.get(1))
}

#[tokio::test]
async fn a_bridge_is_evaluated_at_most_once_a_day_and_then_on_all_its_crossings() {
    let pg = Postgres::start("cadence");
    let mut a = driveby_fleet::pg::connect(&pg.conn_str()).await.expect("a");
    driveby_fleet::pg::migrate(&mut a).await.expect("migrate");
    let daily = cfg(Duration::from_secs(86_400));
    let mut rng = Rng::new(3);

    // The first crossing: the bridge was never evaluated, so it is due at once.
    store(&a, "daily", &mut rng, 0, 1).await;
    assert_eq!(drain(&mut a, &daily).await.expect("drain").len(), 1);
    assert_eq!(evaluated(&a, "daily").await, (1, 1));

    // Five more rounds of crossings within the day: each queues the bridge, no drain
    // evaluates it, and the queue keeps it.
    for round in 0..5 {
        store(&a, "daily", &mut rng, 1 + 3 * round, 3).await;
        let done = drain(&mut a, &daily).await.expect("drain");
        assert!(
            done.is_empty(),
            "round {round}: evaluated {done:?} within the day"
        );
    }
    assert_eq!(evaluated(&a, "daily").await, (1, 1));
    assert_eq!(one(&a, "SELECT count(*) FROM evaluation_queue").await, 1);

    // A day later (the last evaluation moved back a day): one evaluation, of all 16.
    a.execute(
        "UPDATE bridge_schedule SET last_evaluated_at = last_evaluated_at - interval '1 day'",
        &[],
    )
    .await
    .expect("a day passes");
    let done = drain(&mut a, &daily).await.expect("drain");
    assert_eq!(done.len(), 1, "{done:?}");
    assert_eq!(evaluated(&a, "daily").await, (16, 2));
    assert_eq!(one(&a, "SELECT count(*) FROM evaluation_queue").await, 0);
    // Just short of a day later it is not due yet.
    store(&a, "daily", &mut rng, 16, 1).await;
    a.execute(
        "UPDATE bridge_schedule
         SET last_evaluated_at = last_evaluated_at - interval '1 day' + interval '1 minute'",
        &[],
    )
    .await
    .expect("almost a day passes");
    assert!(drain(&mut a, &daily).await.expect("drain").is_empty());
    assert_eq!(evaluated(&a, "daily").await, (16, 2));

    // Evaluated on every change, the same rounds give one evaluation each (and the daily
    // bridge's waiting crossing is evaluated at once too).
    let every = cfg(Duration::ZERO);
    let mut rng = Rng::new(3);
    store(&a, "every", &mut rng, 0, 1).await;
    let done = drain(&mut a, &every).await.expect("drain");
    let mut names: Vec<&str> = done.iter().map(|e| e.bridge_id.as_str()).collect();
    names.sort_unstable();
    assert_eq!(names, ["daily", "every"]);
    assert_eq!(evaluated(&a, "daily").await, (17, 3));
    for round in 0..5 {
        store(&a, "every", &mut rng, 1 + 3 * round, 3).await;
        let done = drain(&mut a, &every).await.expect("drain");
        assert_eq!(done.len(), 1, "round {round}: {done:?}");
    }
    assert_eq!(evaluated(&a, "every").await, (16, 6));
}

#[test]
fn the_yearly_bound_is_the_rate_per_evaluation_times_the_evaluations_a_year_holds() {
    let d = StatConfig::default();
    assert_eq!(d.evaluate_every, Duration::from_secs(86_400));
    let bound = yearly_alarm_bound(&d).expect("daily bounds");
    assert!((bound - 0.05).abs() < 1e-12, "{bound}");
    let hourly = StatConfig {
        evaluate_every: Duration::from_secs(3600),
        ..d
    };
    let b = yearly_alarm_bound(&hourly).expect("hourly bounds");
    assert!((b - 1.0).abs() < 1e-12, "24 x 5 % caps at 1: {b}");
    let hourly_rare = StatConfig {
        alarm_rate: 0.05 / (365.0 * 24.0),
        ..hourly
    };
    let b = yearly_alarm_bound(&hourly_rare).expect("hourly bounds");
    assert!((b - 0.05).abs() < 1e-12, "{b}");
    assert_eq!(yearly_alarm_bound(&cfg(Duration::ZERO)), None);
}

#[test]
fn fleet_toml_sets_the_cadence_and_the_sequential_stop_and_names_bad_values() {
    let dir = TempDir::new("cadence-config");
    let base = "servers = [\"nats://127.0.0.1:4222\"]\npostgres = \"host=127.0.0.1\"\n";
    let write = |name: &str, body: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, body).expect("write");
        p
    };
    let s = FleetConfig::load(&write("none.toml", base))
        .expect("defaults")
        .statistic;
    assert_eq!(
        (s.evaluate_every, s.stop_after),
        (Duration::from_secs(86_400), 20)
    );
    let s = FleetConfig::load(&write(
        "set.toml",
        &format!("{base}[statistic]\nevaluate_every_s = 3600.5\nstop_after = 0\n"),
    ))
    .expect("set")
    .statistic;
    assert_eq!(
        (s.evaluate_every, s.stop_after),
        (Duration::from_millis(3_600_500), 0)
    );
    for (bad, key) in [
        ("evaluate_every_s = -1", "statistic.evaluate_every_s"),
        ("evaluate_every_s = nan", "statistic.evaluate_every_s"),
        ("evaluate_every_s = inf", "statistic.evaluate_every_s"),
        ("evaluate_every_s = 2592001", "statistic.evaluate_every_s"),
        ("stop_after = 10000", "statistic.stop_after"),
        ("draws = 999\nstop_after = 1000", "statistic.stop_after"),
        ("stop_after = -1", "stop_after"),
    ] {
        let p = write("bad.toml", &format!("{base}[statistic]\n{bad}\n"));
        let msg = FleetConfig::load(&p).expect_err(bad).to_string();
        assert!(
            msg.contains("bad.toml") && msg.contains(key),
            "{bad}: {msg}"
        );
    }
}
