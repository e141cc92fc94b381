//! `driveby fleet status`: per bridge, its crossings and the trailers behind them (count, last
//! crossing), from the fleet's PostgreSQL. The fleet statistic and the bridges' states are not
//! computed here yet.

use serde::Serialize;
use tokio_postgres::Client;

use crate::error::{FleetError, Result};

/// One trailer's crossings of one bridge.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrailerOnBridge {
    pub fleet: String,
    pub trailer: String,
    pub crossings: i64,
    /// Entry time of its latest crossing (the trailer's clock), ns.
    pub last_t_enter_ns: i64,
    /// When the latest report reached the back office, UTC.
    pub last_received_utc: String,
}

/// One bridge.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BridgeStatus {
    pub bridge_id: String,
    pub crossings: i64,
    pub last_t_enter_ns: i64,
    pub trailers: Vec<TrailerOnBridge>,
}

/// The whole fleet.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FleetStatus {
    pub crossings: i64,
    pub trailers: i64,
    /// Messages kept in `rejected_messages`.
    pub rejected_messages: i64,
    pub bridges: Vec<BridgeStatus>,
}

/// Reads the status.
pub async fn query(pg: &Client) -> Result<FleetStatus> {
    let rows = pg
        .query(
            "SELECT bridge_id, fleet, trailer, count(*), max(t_enter_ns),
                    to_char(max(received_at) AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS\"Z\"')
             FROM crossings GROUP BY bridge_id, fleet, trailer
             ORDER BY bridge_id, fleet, trailer",
            &[],
        )
        .await
        .map_err(FleetError::pg("reading crossings per bridge and trailer"))?;
    let mut bridges: Vec<BridgeStatus> = Vec::new();
    for r in rows {
        let bridge_id: String = r.get(0);
        let t = TrailerOnBridge {
            fleet: r.get(1),
            trailer: r.get(2),
            crossings: r.get(3),
            last_t_enter_ns: r.get(4),
            last_received_utc: r.get(5),
        };
        match bridges.last_mut() {
            Some(b) if b.bridge_id == bridge_id => {
                b.crossings += t.crossings;
                b.last_t_enter_ns = b.last_t_enter_ns.max(t.last_t_enter_ns);
                b.trailers.push(t);
            }
            _ => bridges.push(BridgeStatus {
                bridge_id,
                crossings: t.crossings,
                last_t_enter_ns: t.last_t_enter_ns,
                trailers: vec![t],
            }),
        }
    }
    let totals = pg
        .query_one(
            "SELECT (SELECT count(*) FROM crossings),
                    (SELECT count(*) FROM (SELECT DISTINCT fleet, trailer FROM crossings) t),
                    (SELECT count(*) FROM rejected_messages)",
            &[],
        )
        .await
        .map_err(FleetError::pg("reading fleet totals"))?;
    Ok(FleetStatus {
        crossings: totals.get(0),
        trailers: totals.get(1),
        rejected_messages: totals.get(2),
        bridges,
    })
}

/// A plain table: one line per bridge, then one indented line per trailer behind it.
pub fn render(s: &FleetStatus) -> String {
    let mut out = format!(
        "{} crossings of {} bridges by {} trailers ({} rejected messages)\n",
        s.crossings,
        s.bridges.len(),
        s.trailers,
        s.rejected_messages
    );
    out.push_str(&format!(
        "{:<24} {:>9} {:>21}  trailers\n",
        "bridge", "crossings", "last t_enter_ns"
    ));
    for b in &s.bridges {
        out.push_str(&format!(
            "{:<24} {:>9} {:>21}  {}\n",
            b.bridge_id,
            b.crossings,
            b.last_t_enter_ns,
            b.trailers.len()
        ));
        for t in &b.trailers {
            out.push_str(&format!(
                "  {:<22} {:>9} {:>21}  last received {}\n",
                format!("{}/{}", t.fleet, t.trailer),
                t.crossings,
                t.last_t_enter_ns,
                t.last_received_utc
            ));
        }
    }
    out
}

/// Reads the status on a small runtime of its own.
pub fn query_blocking(postgres: &str) -> Result<FleetStatus> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(FleetError::Runtime)?;
    rt.block_on(async {
        let mut pg = crate::pg::connect(postgres).await?;
        crate::pg::migrate(&mut pg).await?;
        query(&pg).await
    })
}
