//! The bridges' evaluations in a real PostgreSQL, on a simulated fleet (tests/synth) of six
//! trailers over four bridges: one bridge's damping rises for every trailer, and one trailer's
//! sensor gain drops (to 0.4) on every bridge. The bridge raises one alarm; the trailer is flagged and
//! left out, so the other bridges stay quiet; two workers draining the queue at once write each
//! evaluation once, and a drain with nothing new writes nothing.

mod common;
mod synth;

use common::Postgres;
use driveby_fleet::evaluate::{ENQUEUE, drain};
use driveby_fleet::statistic::StatConfig;
use synth::{Rng, history, report_json};
use tokio_postgres::Client;

const FLEET: &str = "acme";
const TRAILERS: usize = 6;
const BRIDGES: usize = 4;
/// The bridge whose damping rises (2 % -> 8 %: six times the reference rise: with 5 current
/// crossings and 99 splits a step of 1 moves one trailer's p-value only a little).
const DAMPED: usize = 3;
/// The trailer whose gain drops to 0.4 on every bridge.
const DRIFTING: usize = 5;

fn cfg() -> StatConfig {
    StatConfig {
        baseline: 20,
        sliding: 5,
        draws: 99,
        // Z above 2.33 * sqrt(5) = 5.2 is out of reach of 99 draws: a lower alarm level.
        alarm_rate: 0.001,
        // and "moved" at two-sided 5 % (one-sided p of 0.01 or 0.02 out of 100).
        move_p: 0.05,
        // Every change evaluated: the drains below stand for days.
        evaluate_every: std::time::Duration::ZERO,
        ..StatConfig::default()
    }
}

async fn store(pg: &Client, trailer: &str, bridge: &str, t_ns: i64, json: &str) {
    pg.execute(
        "INSERT INTO crossings (fleet, trailer, bridge_id, t_enter_ns, report, source_row,
            stream_seq) VALUES ($1, $2, $3, $4, $5::text::jsonb, 0, 0)",
        &[&FLEET, &trailer, &bridge, &t_ns, &json],
    )
    .await
    .expect("crossing");
    pg.execute(ENQUEUE, &[&FLEET, &bridge])
        .await
        .expect("queue");
}

async fn count(pg: &Client, sql: &str) -> i64 {
    pg.query_one(sql, &[]).await.expect(sql).get(0)
}

#[tokio::test]
async fn a_damped_bridge_alarms_once_and_a_drifting_trailer_is_flagged_and_left_out() {
    let pg = Postgres::start("evaluate");
    let mut a = driveby_fleet::pg::connect(&pg.conn_str()).await.expect("a");
    let mut b = driveby_fleet::pg::connect(&pg.conn_str()).await.expect("b");
    driveby_fleet::pg::migrate(&mut a).await.expect("migrate");
    let c = cfg();
    let mut rng = Rng::new(7);
    let mut histories = Vec::new();
    for t in 0..TRAILERS {
        for br in 0..BRIDGES {
            let delta = if br == DAMPED { 6.0 } else { 0.0 };
            let gain = if t == DRIFTING { 0.4 } else { 1.0 };
            histories.push((
                t,
                br,
                history(&mut rng, br, c.baseline, c.sliding, delta, gain),
            ));
        }
    }
    // The baselines first: every bridge learning.
    for (t, br, h) in &histories {
        for (i, u) in h[..c.baseline].iter().enumerate() {
            let bridge = format!("b{br}");
            let t_ns = (i as i64 + 1) * 1_000_000_000;
            store(
                &a,
                &format!("t{t}"),
                &bridge,
                t_ns,
                &report_json(u, &bridge, t_ns as u64),
            )
            .await;
        }
    }
    let done = drain(&mut a, &c).await.expect("drain");
    assert_eq!(done.len(), BRIDGES);
    assert!(done.iter().all(|e| e.state == "learning" && e.written));

    // The current sets, drained by two workers at once.
    for (t, br, h) in &histories {
        for (i, u) in h.iter().enumerate().skip(c.baseline) {
            let bridge = format!("b{br}");
            let t_ns = (i as i64 + 1) * 1_000_000_000;
            store(
                &a,
                &format!("t{t}"),
                &bridge,
                t_ns,
                &report_json(u, &bridge, t_ns as u64),
            )
            .await;
        }
    }
    let (ra, rb) = tokio::join!(drain(&mut a, &c), drain(&mut b, &c));
    let (ra, rb) = (ra.expect("drain a"), rb.expect("drain b"));
    eprintln!("worker a: {ra:?}\nworker b: {rb:?}");
    // A bridge queued again (by the flag) while the other worker held it waits for the next
    // drain, as a worker's next round would.
    for round in 0.. {
        if count(&a, "SELECT count(*) FROM evaluation_queue").await == 0 {
            break;
        }
        assert!(round < 3, "the queue empties");
        drain(&mut a, &c).await.expect("next round");
    }
    // Then a drain with nothing new writes nothing.
    let before = count(&a, "SELECT count(*) FROM bridge_evaluations").await;
    for br in 0..BRIDGES {
        a.execute(ENQUEUE, &[&FLEET, &format!("b{br}")])
            .await
            .expect("queue");
    }
    let again = drain(&mut a, &c).await.expect("drain again");
    assert_eq!(again.len(), BRIDGES);
    assert!(again.iter().all(|e| !e.written), "{again:?}");
    assert_eq!(
        count(&a, "SELECT count(*) FROM bridge_evaluations").await,
        before
    );

    // The drifting trailer alone is flagged, once it had moved alone on half its compared
    // bridges (the detail is as it was when flagged).
    let flags = a
        .query(
            "SELECT trailer, (detail->>'moved_alone')::int FROM trailer_flags
             WHERE cleared_at IS NULL",
            &[],
        )
        .await
        .expect("flags");
    let flagged: Vec<(String, i32)> = flags.iter().map(|r| (r.get(0), r.get(1))).collect();
    assert_eq!(flagged.len(), 1, "{flagged:?}");
    assert_eq!(flagged[0].0, format!("t{DRIFTING}"));
    assert!(flagged[0].1 >= 2, "{flagged:?}");
    // Its own statistic moved alone on at least half its bridges: no other trailer's did.
    let moved = count(
        &a,
        "SELECT count(*) FROM trailer_bridge_stats WHERE trailer = 't5' AND p_value <= 0.02",
    )
    .await;
    assert!(moved >= 2, "{moved}");

    // States: the damped bridge in alarm, the others not, each without the flagged trailer.
    let states = a
        .query(
            "SELECT bridge_id, state, n_trailers, n_trailers_flagged, statistic FROM bridge_states
             ORDER BY bridge_id",
            &[],
        )
        .await
        .expect("states");
    for r in &states {
        let (id, state, k, f, z): (String, String, i32, i32, Option<f64>) =
            (r.get(0), r.get(1), r.get(2), r.get(3), r.get(4));
        eprintln!("{id}: {state} Z = {z:?} K = {k} flagged {f}");
        assert_eq!((k, f), (TRAILERS as i32 - 1, 1), "{id}");
        if id == format!("b{DAMPED}") {
            assert_eq!(state, "alarm");
        } else {
            assert_ne!(state, "alarm", "{id}");
        }
    }
    let alarms = a
        .query("SELECT bridge_id, closed_at IS NULL FROM alarms", &[])
        .await
        .expect("alarms");
    let alarms: Vec<(String, bool)> = alarms.iter().map(|r| (r.get(0), r.get(1))).collect();
    assert_eq!(alarms, vec![(format!("b{DAMPED}"), true)]);

    // And the status lists it.
    let status = driveby_fleet::status::query(&a, None)
        .await
        .expect("status");
    assert_eq!(status.alarms.len(), 1);
    assert_eq!(status.flagged_trailers.len(), 1);
    let one = driveby_fleet::status::query(&a, Some("b3"))
        .await
        .expect("one");
    assert_eq!(one.bridges.len(), 1);
    assert_eq!(one.bridges[0].state, "alarm");
    assert!(one.bridges[0].trailers.iter().any(|t| t.flagged));
    eprintln!("{}", driveby_fleet::status::render(&status));
}
