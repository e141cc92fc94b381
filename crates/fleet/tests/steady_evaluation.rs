//! The daily evaluation in the steady state: every (trailer, bridge) pair that crossed today
//! has a full history (its 50-crossing baseline and more), so each is recomputed with its
//! permutation p-value, the cost the one-day ingest bench (ingest_day.rs, where every pair is
//! still learning) does not see. A sample of the fleet's pairs, stored straight into a real
//! PostgreSQL with the statistic's columns filled as the ingest worker fills them (migration
//! 0016), then every bridge evaluated once, as on a day; the time per pair gives the day's
//! evaluation for a fleet of any size. A measurement for BENCHMARKS.md (it checks that every
//! pair was compared):
//! `cargo test -p driveby-fleet --release --test steady_evaluation -- --ignored --nocapture`
//! (`DRIVEBY_STEADY_BRIDGES=N`, `DRIVEBY_STEADY_TRAILERS=N` per bridge, `DRIVEBY_STEADY_HISTORY=N`
//! crossings per pair).

mod common;

use std::time::{Duration, Instant};

use common::Postgres;
use driveby_fleet::evaluate::drain;
use driveby_fleet::statistic::StatConfig;

fn env(name: &str, default: i64) -> i64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[tokio::test]
#[ignore = "a measurement: run by hand with --release --nocapture"]
async fn a_day_of_evaluations_once_every_pair_has_its_history() {
    let bridges = env("DRIVEBY_STEADY_BRIDGES", 50);
    let trailers = env("DRIVEBY_STEADY_TRAILERS", 100);
    let history = env("DRIVEBY_STEADY_HISTORY", 71);
    let pg = Postgres::start("steady");
    let mut c = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("pg");
    driveby_fleet::pg::migrate(&mut c).await.expect("migrate");
    let t = Instant::now();
    // Each pair's history: an indicator with unit scatter around the trailer's own level and
    // a speed of 15-25 m/s, no change (so p-values are spread over (0, 1], as a fleet's are).
    c.execute(
        "INSERT INTO crossings (fleet, trailer, bridge_id, t_enter_ns, complete, speed_mps,
            report, source_row, stream_seq, stat_read, stat_kind, stat_value,
            stat_expected_fall)
         SELECT 'acme', 't' || tr, 'b' || br, k * 86400000000000 + tr * 1000000, true,
                15 + 10 * random(), '{}'::jsonb, k, 0, true, 'excitation_norm',
                0.01 * tr + sqrt(-2 * ln(1 - random())) * cos(2 * pi() * random()), 0.3
         FROM generate_series(1, $1::int8) br, generate_series(1, $2::int8) tr,
              generate_series(1, $3::int8) k",
        &[&bridges, &trailers, &history],
    )
    .await
    .expect("history");
    let rows = bridges * trailers * history;
    println!(
        "stored {rows} crossings ({bridges} bridges x {trailers} trailers x {history}) in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    c.batch_execute("VACUUM ANALYZE crossings")
        .await
        .expect("vacuum");
    c.batch_execute(
        "INSERT INTO evaluation_queue (fleet, bridge_id)
         SELECT DISTINCT fleet, bridge_id FROM crossings",
    )
    .await
    .expect("queue");
    let cfg = StatConfig {
        evaluate_every: Duration::ZERO,
        ..StatConfig::default()
    };
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let t = Instant::now();
    let done = drain(&mut c, &cfg).await.expect("drain");
    let s = t.elapsed().as_secs_f64();
    let load_after = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    // Every bridge at least once (a trailer flagged by chance queues its other bridges again,
    // and the drain evaluates them again: part of a day's cost too).
    let distinct: std::collections::BTreeSet<&str> =
        done.iter().map(|e| e.bridge_id.as_str()).collect();
    assert_eq!(distinct.len() as i64, bridges);
    let compared: i64 = c
        .query_one(
            "SELECT count(*) FROM trailer_bridge_stats WHERE state = 'compared'",
            &[],
        )
        .await
        .expect("stats")
        .get(0);
    assert_eq!(compared, bridges * trailers, "every pair compared");
    let pairs = (bridges * trailers) as f64;
    println!(
        "evaluated {bridges} bridges ({} evaluations), {} pairs, in {s:.1} s: {:.2} ms per pair; \
         a day of 200 000 pairs would take {:.0} s; load average {} at the start, {} at the end",
        done.len(),
        bridges * trailers,
        1e3 * s / pairs,
        200_000.0 * s / pairs,
        load.split_whitespace().next().unwrap_or("?"),
        load_after.split_whitespace().next().unwrap_or("?"),
    );
}
