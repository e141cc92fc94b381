//! The fleet statistic's columns (migration 0016): the worker's reading of a report
//! (`statistic::usable_report`) is the evaluation's reading of its JSON (`statistic::usable`)
//! for usable and unusable reports alike, and a bridge evaluated from rows whose `stat_*`
//! columns were filled gives the very statistics and p-values it gives from the reports'
//! JSON (rows stored before 0016), and reads the columns, not the JSON, when they are there.
//! In a real PostgreSQL.

mod common;
mod synth;

use std::time::Duration;

use common::{Postgres, real_report};
use driveby_fleet::evaluate::{ENQUEUE, drain};
use driveby_fleet::statistic::{StatConfig, Usable, usable, usable_report};
use driveby_wire::report::{CrossingReport, QualityFlag};
use synth::{Rng, history};
use tokio_postgres::Client;

const FLEET: &str = "acme";
const BRIDGE: &str = "b0";
const TRAILERS: usize = 3;

fn cfg() -> StatConfig {
    StatConfig {
        baseline: 10,
        sliding: 4,
        draws: 199,
        evaluate_every: Duration::ZERO,
        ..StatConfig::default()
    }
}

/// The real report carrying `u`'s figures; every fifth one flagged, so not usable.
fn report(u: &Usable, t_ns: u64, i: usize) -> CrossingReport {
    let mut r = real_report().clone();
    r.bridge_id = BRIDGE.into();
    r.t_enter_ns = t_ns;
    r.t_exit_ns = t_ns + 2_000_000_000;
    r.speed_mps = u.speed_mps;
    let d = r
        .damping
        .as_mut()
        .expect("the real report has a damping indicator");
    d.value = u.value;
    d.expected_fall = u.expected_fall;
    if i % 5 == 4 {
        r.quality.flags.push(QualityFlag::SpeedVariation);
    }
    r
}

#[test]
fn the_workers_reading_of_a_report_is_the_evaluations_reading_of_its_json() {
    let base = real_report();
    let mut cases: Vec<(&str, CrossingReport)> = vec![("as simulated", base.clone())];
    let mut r = base.clone();
    r.complete = false;
    cases.push(("incomplete", r));
    let mut r = base.clone();
    r.quality.flags.push(QualityFlag::GnssQuality);
    cases.push(("flagged", r));
    let mut r = base.clone();
    r.damping = None;
    cases.push(("no indicator", r));
    let mut r = base.clone();
    r.speed_mps = 0.0;
    cases.push(("standing", r));
    let mut r = base.clone();
    if let Some(d) = r.damping.as_mut() {
        d.expected_fall = 0.25;
        d.value = -1.5;
    }
    cases.push(("other figures", r));
    let mut n_usable = 0;
    for (what, r) in &cases {
        let json = r.to_json().expect("the report writes");
        let from_report = usable_report(r);
        assert_eq!(from_report, usable(&json), "{what}");
        n_usable += usize::from(from_report.is_some());
    }
    assert_eq!(
        n_usable, 2,
        "the simulated report and its other figures are usable"
    );
    let (kind, u) = usable_report(&cases[5].1).expect("usable");
    assert_eq!(
        (kind.as_str(), u.value, u.expected_fall, u.speed_mps),
        ("excitation_norm", -1.5, 0.25, base.speed_mps)
    );
}

/// Stores the fleet's crossings, with the statistic's columns filled as the worker fills them
/// or without (a row stored before 0016), and evaluates the bridge; returns each trailer's
/// (n_usable, statistic, p_value) and the bridge's Z.
async fn evaluate(
    pg: &mut Client,
    with_columns: bool,
) -> (Vec<(i64, Option<f64>, Option<f64>)>, Option<f64>) {
    let mut rng = Rng::new(11);
    let c = cfg();
    for t in 0..TRAILERS {
        let delta = if t == 0 { 3.0 } else { 0.0 };
        let h = history(&mut rng, 0, c.baseline + 3, c.sliding + 2, delta, 1.0);
        for (i, u) in h.iter().enumerate() {
            let t_ns = (i as u64 + 1) * 1_000_000_000 + t as u64;
            let r = report(u, t_ns, i);
            // With the columns, the JSON's indicator is wrong (negated), so the evaluation
            // agrees with the one from the JSON only if it reads the columns.
            let mut stored = r.clone();
            if with_columns && let Some(d) = stored.damping.as_mut() {
                d.value = -d.value;
            }
            let json = stored.to_json().expect("the report writes");
            let (kind, value, fall) = match usable_report(&r) {
                Some((k, u)) => (Some(k), Some(u.value), Some(u.expected_fall)),
                None => (None, None, None),
            };
            pg.execute(
                "INSERT INTO crossings (fleet, trailer, bridge_id, t_enter_ns, complete,
                    speed_mps, report, source_row, stream_seq, stat_read, stat_kind,
                    stat_value, stat_expected_fall)
                 VALUES ($1, $2, $3, $4, $5, $6, $7::text::jsonb, 0, 0, $8, $9, $10, $11)",
                &[
                    &FLEET,
                    &format!("t{t}"),
                    &BRIDGE,
                    &(t_ns as i64),
                    &r.complete,
                    &r.speed_mps,
                    &json,
                    &with_columns,
                    &kind.filter(|_| with_columns),
                    &value.filter(|_| with_columns),
                    &fall.filter(|_| with_columns),
                ],
            )
            .await
            .expect("crossing");
        }
    }
    pg.execute(ENQUEUE, &[&FLEET, &BRIDGE])
        .await
        .expect("queue");
    let done = drain(pg, &c).await.expect("drain");
    assert_eq!(done.len(), 1);
    let stats = pg
        .query(
            "SELECT n_usable, statistic, p_value FROM trailer_bridge_stats ORDER BY trailer",
            &[],
        )
        .await
        .expect("stats")
        .iter()
        .map(|r| (r.get(0), r.get(1), r.get(2)))
        .collect();
    (stats, done[0].statistic)
}

#[tokio::test]
async fn a_bridge_evaluated_from_the_columns_is_the_bridge_evaluated_from_the_reports() {
    let pg = Postgres::start("stat-columns");
    let admin = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("pg");
    let mut out = Vec::new();
    for (db, with_columns) in [("from_json", false), ("from_columns", true)] {
        admin
            .batch_execute(&format!("CREATE DATABASE {db}"))
            .await
            .expect("create database");
        let conn = format!(
            "{} dbname={db}",
            pg.conn_str().replace("dbname=postgres", "")
        );
        let mut c = driveby_fleet::pg::connect(&conn).await.expect(db);
        driveby_fleet::pg::migrate(&mut c).await.expect("migrate");
        out.push(evaluate(&mut c, with_columns).await);
    }
    let (json, cols) = (&out[0], &out[1]);
    eprintln!("from the reports: {json:?}\nfrom the columns: {cols:?}");
    assert_eq!(json, cols);
    // Every trailer compared (16 usable of 19: every fifth flagged) and the changed one moved
    // most.
    assert!(
        json.0.iter().all(|s| s.0 == 16 && s.2.is_some()),
        "{json:?}"
    );
    assert!(
        json.0[0].2 < json.0[1].2 && json.0[0].2 < json.0[2].2,
        "{json:?}"
    );
}
