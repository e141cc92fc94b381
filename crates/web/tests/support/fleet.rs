//! A fleet fed as a user's is: each trailer's results store filled day by day with processor
//! reports, its uplink sending them to a 3-node NATS JetStream cluster, an ingest worker storing
//! them in PostgreSQL and evaluating the bridges with the fleet statistic (alarms included).
//! Nothing is written to the fleet's tables by the test itself.

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::Duration;

use driveby_fleet::config::FleetConfig;
use driveby_fleet::ingest::{IngestStats, run_worker};
use driveby_fleet::statistic::StatConfig;
use driveby_fleet::uplink::Uplink;
use driveby_process::store::Store;
use tokio::sync::watch;

use super::common::{NatsCluster, Postgres, TempDir, User, real_report, uplink_config, wait_for};
use super::now_ns;

const DAY_NS: i64 = 86_400_000_000_000;
/// Each wait (one day's reports through the chain) ends well within this.
const LIMIT: Duration = Duration::from_secs(60);

/// One bridge of the fleet: crossed once a day by each of `trailers`; from day `damaged_from`
/// on its damping indicator falls by `step` (a damaged bridge) or not.
pub struct FleetBridge<'a> {
    pub bridge: &'a str,
    pub trailers: &'a [&'a str],
    pub damaged_from: i64,
    pub step: f64,
}

/// The fleet statistic of the seeded fleet: small baselines so that a few weeks decide, and an
/// alarm level (3.09) a two-trailer fleet reaches only with a change in every current crossing.
pub fn statistic() -> StatConfig {
    StatConfig {
        baseline: 8,
        sliding: 4,
        draws: 999,
        alarm_rate: 0.001,
        // Every change evaluated: the harness sends a day in well under a second.
        evaluate_every: std::time::Duration::ZERO,
        ..StatConfig::default()
    }
}

/// Sends `days` days of crossings of `bridges` (fleet "acme", the harness's) through the real
/// uplink, NATS and ingest, waiting after each day until the ingest worker has evaluated every
/// bridge on that day's crossings; then stops the chain. Crossings end about now.
pub fn ingest_fleet(pg: &Postgres, bridges: &[FleetBridge], days: i64) {
    let trailers: BTreeSet<&str> = bridges
        .iter()
        .flat_map(|b| b.trailers.iter().copied())
        .collect();
    let mut users: Vec<User> = trailers.iter().map(|t| User::trailer(t)).collect();
    users.push(User::ingest());
    let cluster = NatsCluster::start("web-fleet", &users);
    let dir = TempDir::new("web-fleet");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    rt.block_on(async {
        let mut cfg =
            FleetConfig::new(cluster.urls(), User::ingest().credentials(), &pg.conn_str())
                .expect("fleet config");
        cfg.batch = 20;
        cfg.statistic = statistic();
        let stats = Arc::new(IngestStats::default());
        let (stop_tx, stop_rx) = watch::channel(false);
        let worker = {
            let (cfg, s, rx) = (cfg.clone(), Arc::clone(&stats), stop_rx.clone());
            tokio::spawn(async move {
                run_worker(&cfg, "web-test", s, rx)
                    .await
                    .expect("ingest worker");
            })
        };
        wait_for("the ingest worker consuming", LIMIT, || async {
            (stats.consuming() == 1).then_some(())
        })
        .await;
        let mut stores = Vec::new();
        let mut uplinks = Vec::new();
        for t in &trailers {
            let store_path = dir.path().join(format!("{t}.results.sqlite"));
            stores.push((*t, Store::open(&store_path).expect("results store")));
            let up = uplink_config(&cluster, dir.path(), t, &store_path);
            let rx = stop_rx.clone();
            uplinks.push(tokio::spawn(async move {
                let u = Uplink::connect(up).await.expect("uplink connects");
                u.run(rx).await.expect("uplink runs");
            }));
        }
        let pgc = driveby_fleet::pg::connect(&pg.conn_str())
            .await
            .expect("postgres");
        let t0 = now_ns() - days * DAY_NS;
        let base = real_report().clone();
        for day in 0..days {
            let mut latest = Vec::new();
            for b in bridges {
                let mut last = 0;
                for (k, trailer) in b.trailers.iter().enumerate() {
                    let mut r = base.clone();
                    r.bridge_id = b.bridge.to_owned();
                    r.t_enter_ns = (t0 + day * DAY_NS + k as i64 * 600_000_000_000) as u64;
                    r.t_exit_ns = r.t_enter_ns + 2_000_000_000;
                    r.speed_mps = 18.0 + ((day + k as i64) % 5) as f64;
                    if let Some(d) = r.damping.as_mut() {
                        // Each trailer its own level, a little spread from day to day.
                        d.value += 0.05 * k as f64 + 0.01 * ((day * 7 + k as i64 * 3) % 5) as f64
                            - if day >= b.damaged_from { b.step } else { 0.0 };
                    }
                    let store = stores
                        .iter_mut()
                        .find(|(t, _)| t == trailer)
                        .map(|(_, s)| s)
                        .expect("the trailer's store");
                    assert!(store.insert_if_new(&r).expect("store a report").is_some());
                    last = last.max(r.t_enter_ns as i64);
                }
                latest.push((b.bridge, last));
            }
            wait_for(&format!("day {day} evaluated"), LIMIT, || async {
                for (bridge, last) in &latest {
                    let t: Option<i64> = pgc
                        .query_one(
                            "SELECT max(t_ns) FROM bridge_evaluations
                             WHERE fleet = 'acme' AND bridge_id = $1",
                            &[bridge],
                        )
                        .await
                        .expect("evaluations")
                        .get(0);
                    if t != Some(*last) {
                        return None;
                    }
                }
                Some(())
            })
            .await;
        }
        let _ = stop_tx.send(true);
        for u in uplinks {
            u.await.expect("uplink ends");
        }
        worker.await.expect("worker ends");
    });
}
