//! A simulated fleet through the whole chain: 20 trailers of two vehicle types with their own
//! payloads over 5 bridges, one with a damping step, every crossing simulated and read by the
//! processor's analysis into the trailer's results store (driveby_study::fleet, what `driveby
//! fleet simulate` runs), then real uplinks, the 3-node NATS JetStream cluster and an ingest
//! worker into PostgreSQL, where the fleet statistic judges the bridges. Every report arrives
//! once, the damaged bridge alarms, the others do not.

mod common;

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::Duration;

use common::{FLEET, NatsCluster, Postgres, TempDir, User, fleet_rows, uplink_config, wait_for};
use driveby_fleet::config::FleetConfig;
use driveby_fleet::ingest::{IngestStats, run_worker};
use driveby_fleet::statistic::StatConfig;
use driveby_fleet::uplink::Uplink;
use driveby_process::store::Store;
use driveby_study::fleet::{FleetPlan, FleetRun, simulate_on};
use tokio::sync::watch;

const LIMIT: Duration = Duration::from_secs(60);

/// 20 trailers (truck-trailers and quarter-pairs in turn), each crossing 2 of the 5 bridges a
/// day for 12 days; bridge 0 goes from 2 % to 8 % damping on day 7. So large a step because
/// the shipped indicator moves little with damping and 12 days give each trailer few crossings
/// to average: at 2 % -> 3 % this fleet does not alarm (final Z below the threshold of 3.72),
/// at 2 % -> 5 % and 8 % its final Z was 4.5 and 4.4.
fn plan() -> FleetPlan {
    let mut p = FleetPlan::new(20, 5, 12);
    // The spans on which both vehicle types get a damping indicator from most crossings.
    p.spans_m = vec![25.0, 20.0, 19.0];
    p.route = 2;
    p.damaged = 1;
    p.from_day = 7;
    p.damaged_percent = 8.0;
    p.seed = 7;
    p
}

/// Each trailer's baseline is its first 6 usable crossings of a bridge, its current set the
/// last 4; an alarm at 1e-4 per evaluation, and every change evaluated.
fn statistic() -> StatConfig {
    StatConfig {
        baseline: 6,
        sliding: 4,
        draws: 9999,
        alarm_rate: 1e-4,
        evaluate_every: Duration::ZERO,
        ..StatConfig::default()
    }
}

/// Every stored crossing's (trailer, bridge, entry time), read back from the trailers' stores.
fn stored(run: &FleetRun) -> BTreeSet<(String, String, u64)> {
    let mut out = BTreeSet::new();
    for t in &run.trailers {
        let store = Store::open(&t.store).expect("a trailer's results store");
        for (b, at) in store.crossing_identities().expect("identities") {
            out.insert((t.id.clone(), b, at));
        }
    }
    out
}

#[tokio::test]
async fn a_simulated_fleet_arrives_once_and_only_the_damaged_bridge_alarms() {
    let dir = TempDir::new("sim-fleet");
    let plan = plan();
    let out = dir.path().join("fleet");
    // Before anything runs on this runtime: the simulation takes its threads (rayon).
    let run = simulate_on(&plan, &out, 0).expect("simulate");
    let want = stored(&run);
    assert_eq!(run.crossings, 20 * 2 * 12);
    assert_eq!(want.len(), run.stored);
    assert_eq!(run.stored, run.crossings, "every crossing stored once");
    let types: BTreeSet<&str> = run.trailers.iter().map(|t| t.vehicle.as_str()).collect();
    assert_eq!(types.len(), 2, "{types:?}");

    let mut users: Vec<User> = run.trailers.iter().map(|t| User::trailer(&t.id)).collect();
    users.push(User::ingest());
    let mut cluster = NatsCluster::start("sim-fleet", &users);
    let pg = Postgres::start("sim-fleet");
    let mut cfg = FleetConfig::new(cluster.urls(), User::ingest().credentials(), &pg.conn_str())
        .expect("fleet config");
    cfg.batch = 50;
    cfg.statistic = statistic();
    let stats = Arc::new(IngestStats::default());
    let (stop_tx, stop_rx) = watch::channel(false);
    let worker = {
        let (cfg, s, rx) = (cfg.clone(), Arc::clone(&stats), stop_rx.clone());
        tokio::spawn(async move {
            run_worker(&cfg, "sim", s, rx).await.expect("ingest worker");
        })
    };
    wait_for("the worker consuming", LIMIT, || async {
        (stats.consuming() == 1).then_some(())
    })
    .await;
    let uplinks: Vec<_> = run
        .trailers
        .iter()
        .map(|t| {
            let up = uplink_config(&cluster, dir.path(), &t.id, &t.store);
            let rx = stop_rx.clone();
            tokio::spawn(async move {
                let u = Uplink::connect(up).await.expect("uplink connects");
                u.run(rx).await.expect("uplink runs");
            })
        })
        .collect();

    let pgc = driveby_fleet::pg::connect(&pg.conn_str())
        .await
        .expect("postgres");
    let n = want.len() as i64;
    // Stored, and every bridge's latest evaluation counting all of its crossings.
    wait_for("every report stored and evaluated", LIMIT, || async {
        let r = pgc
            .query_one(
                "SELECT (SELECT count(*) FROM crossings),
                        (SELECT coalesce(sum(n_crossings), 0)::int8 FROM bridge_states),
                        (SELECT count(*) FROM evaluation_queue)",
                &[],
            )
            .await
            .ok()?;
        let (rows, evaluated, queued): (i64, i64, i64) = (r.get(0), r.get(1), r.get(2));
        assert!(rows <= n, "{rows} rows, more than the {n} reports stored");
        (rows == n && evaluated == n && queued == 0).then_some(())
    })
    .await;
    let (rows, got) = fleet_rows(&pgc).await;
    assert_eq!(rows, n);
    assert_eq!(got, want, "the same identities end to end");
    assert_eq!(stats.duplicates(), 0);

    let alarmed: BTreeSet<String> = pgc
        .query(
            "SELECT DISTINCT bridge_id FROM alarms WHERE fleet = $1",
            &[&FLEET],
        )
        .await
        .expect("alarms")
        .iter()
        .map(|r| r.get(0))
        .collect();
    let damaged: BTreeSet<String> = run
        .bridges
        .iter()
        .filter(|b| b.damaged_from_day.is_some())
        .map(|b| b.id.clone())
        .collect();
    assert_eq!(damaged.len(), 1);
    assert_eq!(alarmed, damaged, "only the damaged bridge alarms");
    // Every bridge was judged by several trailers' statistics, not learning.
    let judged: Vec<(String, i32, Option<f64>, String)> = pgc
        .query(
            "SELECT bridge_id, n_trailers, statistic, state FROM bridge_states
             WHERE fleet = $1 ORDER BY bridge_id",
            &[&FLEET],
        )
        .await
        .expect("states")
        .iter()
        .map(|r| (r.get(0), r.get(1), r.get(2), r.get(3)))
        .collect();
    eprintln!("bridges (id, trailers compared, Z, state): {judged:?}");
    assert_eq!(judged.len(), 5, "{judged:?}");
    for (b, k, _, _) in &judged {
        assert!(*k >= 4, "{b} judged by {k} trailers");
    }

    let _ = stop_tx.send(true);
    for u in uplinks {
        u.await.expect("uplink ends");
    }
    worker.await.expect("worker ends");
    cluster.kill_all();
}
