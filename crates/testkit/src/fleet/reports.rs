//! Real crossing reports for the fleet's tests: one simulated crossing of the demo bridge
//! through the processor, trailer results stores filled with copies of it, and what the fleet's
//! PostgreSQL table holds.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::OnceLock;

use driveby_process::processor::{Output, Processor};
use driveby_process::recording::feed_message;
use driveby_process::report::CrossingReport;
use driveby_process::store::Store;
use driveby_wire::config::{ProcessConfig, TrailerConfig};

use crate::{Run, T0_NS, demo_bridge, simulate, streams};

/// One real crossing report: a simulated crossing of the demo bridge through the processor.
pub fn real_report() -> &'static CrossingReport {
    static R: OnceLock<CrossingReport> = OnceLock::new();
    R.get_or_init(|| {
        let bridge = demo_bridge();
        let trailer = TrailerConfig::default();
        let run = Run::default();
        let c = simulate(&run);
        let mut p = Processor::new(
            std::slice::from_ref(&bridge),
            &trailer,
            &ProcessConfig::default(),
        );
        for m in streams(&c, &run, &bridge, &trailer, T0_NS) {
            feed_message(m.topic().name, &m.json(), &mut p);
        }
        p.finish();
        p.take_outputs()
            .into_iter()
            .find_map(|o| match o {
                Output::Report(r) => Some(*r),
                _ => None,
            })
            .expect("the simulated crossing gives a report")
    })
}

/// Stores `n` crossings (the real report, at other bridges and times) into the trailer's
/// results store through the store's own API; returns their identities.
pub fn fill_store(
    path: &Path,
    trailer_index: usize,
    first: usize,
    n: usize,
) -> BTreeSet<(String, u64)> {
    let mut store = Store::open(path).expect("results store");
    let mut ids = BTreeSet::new();
    for k in first..first + n {
        let mut r = real_report().clone();
        r.bridge_id = format!("bridge-{}", k % 7);
        r.t_enter_ns = 1_700_000_000_000_000_000
            + (trailer_index as u64) * 1_000_000_000_000
            + k as u64 * 60_000_000_000;
        r.t_exit_ns = r.t_enter_ns + 2_000_000_000;
        r.speed_mps = 18.0 + (k % 5) as f64;
        assert!(store.insert_if_new(&r).expect("insert").is_some());
        ids.insert((r.bridge_id, r.t_enter_ns));
    }
    ids
}

/// Every (trailer, bridge, entry time) in the fleet's table, and the row count.
pub async fn fleet_rows(pg: &tokio_postgres::Client) -> (i64, BTreeSet<(String, String, u64)>) {
    let rows = pg
        .query("SELECT trailer, bridge_id, t_enter_ns FROM crossings", &[])
        .await
        .expect("query crossings");
    let n = rows.len() as i64;
    let set = rows
        .iter()
        .map(|r| {
            (
                r.get::<_, String>(0),
                r.get::<_, String>(1),
                r.get::<_, i64>(2) as u64,
            )
        })
        .collect();
    (n, set)
}

/// Rows in the fleet's table (0 before the first worker has migrated).
pub async fn fleet_count(pg: &tokio_postgres::Client) -> i64 {
    pg.query_one("SELECT count(*) FROM crossings", &[])
        .await
        .map(|r| r.get(0))
        .unwrap_or(0)
}
