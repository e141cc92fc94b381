//! `driveby fleet status`: per bridge, its state (learning, normal, warning, alarm) and fleet
//! statistic, its crossings and the trailers behind them (count, last crossing, each one's own
//! statistic, flagged or not), the latest alarms and the flagged trailers, from the fleet's
//! PostgreSQL (migration 0002's tables, filled by crate::evaluate).

use serde::Serialize;
use tokio_postgres::Client;

use crate::error::{FleetError, Result};

/// One trailer's crossings of one bridge, and its own statistic there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrailerOnBridge {
    pub fleet: String,
    pub trailer: String,
    pub crossings: i64,
    /// Entry time of its latest crossing (the trailer's clock), ns.
    pub last_t_enter_ns: i64,
    /// When the latest report reached the back office, UTC.
    pub last_received_utc: String,
    /// 'learning' or 'compared' (none before the bridge's first evaluation).
    pub state: Option<String>,
    /// Its baseline size reached so far.
    pub baseline_n: Option<i32>,
    /// Its own change statistic and permutation p-value (compared only).
    pub statistic: Option<f64>,
    pub p_value: Option<f64>,
    /// Flagged as a trailer problem, so left out of the bridge's fleet statistic.
    pub flagged: bool,
}

/// One bridge of one fleet.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BridgeStatus {
    pub fleet: String,
    pub bridge_id: String,
    /// learning, normal, warning or alarm (learning before the first evaluation).
    pub state: String,
    /// The fleet statistic (Stouffer's Z) and its alarm threshold, once evaluated.
    pub statistic: Option<f64>,
    pub threshold: Option<f64>,
    /// Trailers whose statistic entered the latest evaluation.
    pub trailers_in_statistic: i32,
    pub crossings: i64,
    pub last_t_enter_ns: i64,
    pub trailers: Vec<TrailerOnBridge>,
}

/// One alarm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlarmStatus {
    pub id: i64,
    pub fleet: String,
    pub bridge_id: String,
    pub opened_utc: String,
    pub statistic: f64,
    pub threshold: f64,
    /// `None` while open.
    pub closed_utc: Option<String>,
}

/// One open trailer flag.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlagStatus {
    pub fleet: String,
    pub trailer: String,
    pub flagged_utc: String,
    pub reason: String,
}

/// The whole fleet (or one bridge).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FleetStatus {
    pub crossings: i64,
    pub trailers: i64,
    /// Messages kept in `rejected_messages`.
    pub rejected_messages: i64,
    pub bridges: Vec<BridgeStatus>,
    /// The latest alarms, open ones first, at most [`LATEST_ALARMS`].
    pub alarms: Vec<AlarmStatus>,
    /// Trailers flagged now.
    pub flagged_trailers: Vec<FlagStatus>,
}

/// Alarms listed.
pub const LATEST_ALARMS: i64 = 20;

const UTC: &str = "'YYYY-MM-DD\"T\"HH24:MI:SS\"Z\"'";

/// Reads the status; `bridge` limits it to one bridge id.
pub async fn query(pg: &Client, bridge: Option<&str>) -> Result<FleetStatus> {
    let rows = pg
        .query(
            &format!(
                "SELECT c.bridge_id, c.fleet, c.trailer, count(*), max(c.t_enter_ns),
                    to_char(max(c.received_at) AT TIME ZONE 'UTC', {UTC}),
                    s.state, s.baseline_n, s.statistic, s.p_value,
                    EXISTS (SELECT 1 FROM trailer_flags f WHERE f.fleet = c.fleet
                            AND f.trailer = c.trailer AND f.cleared_at IS NULL)
                 FROM crossings c LEFT JOIN trailer_bridge_stats s
                   ON s.fleet = c.fleet AND s.trailer = c.trailer AND s.bridge_id = c.bridge_id
                 WHERE $1::text IS NULL OR c.bridge_id = $1
                 GROUP BY c.bridge_id, c.fleet, c.trailer, s.state, s.baseline_n, s.statistic,
                          s.p_value
                 ORDER BY c.bridge_id, c.fleet, c.trailer"
            ),
            &[&bridge],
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
            state: r.get(6),
            baseline_n: r.get(7),
            statistic: r.get(8),
            p_value: r.get(9),
            flagged: r.get(10),
        };
        match bridges.last_mut() {
            Some(b) if b.bridge_id == bridge_id && b.fleet == t.fleet => {
                b.crossings += t.crossings;
                b.last_t_enter_ns = b.last_t_enter_ns.max(t.last_t_enter_ns);
                b.trailers.push(t);
            }
            _ => bridges.push(BridgeStatus {
                fleet: t.fleet.clone(),
                bridge_id,
                state: "learning".into(),
                statistic: None,
                threshold: None,
                trailers_in_statistic: 0,
                crossings: t.crossings,
                last_t_enter_ns: t.last_t_enter_ns,
                trailers: vec![t],
            }),
        }
    }
    let states = pg
        .query(
            "SELECT fleet, bridge_id, state, statistic, threshold, n_trailers FROM bridge_states
             WHERE $1::text IS NULL OR bridge_id = $1",
            &[&bridge],
        )
        .await
        .map_err(FleetError::pg("reading bridge_states"))?;
    for r in states {
        let (fleet, id): (String, String) = (r.get(0), r.get(1));
        if let Some(b) = bridges
            .iter_mut()
            .find(|b| b.fleet == fleet && b.bridge_id == id)
        {
            b.state = r.get(2);
            b.statistic = r.get(3);
            b.threshold = Some(r.get(4));
            b.trailers_in_statistic = r.get(5);
        }
    }
    let alarms = pg
        .query(
            &format!(
                "SELECT id, fleet, bridge_id, to_char(opened_at AT TIME ZONE 'UTC', {UTC}),
                    statistic, threshold, to_char(closed_at AT TIME ZONE 'UTC', {UTC})
                 FROM alarms WHERE $1::text IS NULL OR bridge_id = $1
                 ORDER BY closed_at IS NULL DESC, id DESC LIMIT $2"
            ),
            &[&bridge, &LATEST_ALARMS],
        )
        .await
        .map_err(FleetError::pg("reading alarms"))?
        .iter()
        .map(|r| AlarmStatus {
            id: r.get(0),
            fleet: r.get(1),
            bridge_id: r.get(2),
            opened_utc: r.get(3),
            statistic: r.get(4),
            threshold: r.get(5),
            closed_utc: r.get(6),
        })
        .collect();
    let flagged_trailers = pg
        .query(
            &format!(
                "SELECT fleet, trailer, to_char(flagged_at AT TIME ZONE 'UTC', {UTC}), reason
                 FROM trailer_flags WHERE cleared_at IS NULL ORDER BY fleet, trailer"
            ),
            &[],
        )
        .await
        .map_err(FleetError::pg("reading trailer_flags"))?
        .iter()
        .map(|r| FlagStatus {
            fleet: r.get(0),
            trailer: r.get(1),
            flagged_utc: r.get(2),
            reason: r.get(3),
        })
        .collect();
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
        alarms,
        flagged_trailers,
    })
}

fn num(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}

/// A plain table: one line per bridge, then one indented line per trailer behind it, then the
/// latest alarms and the flagged trailers.
pub fn render(s: &FleetStatus) -> String {
    let mut out = format!(
        "{} crossings of {} bridges by {} trailers ({} rejected messages)\n",
        s.crossings,
        s.bridges.len(),
        s.trailers,
        s.rejected_messages
    );
    out.push_str(&format!(
        "{:<24} {:<8} {:>7} {:>7} {:>9} {:>21}  trailers (in statistic)\n",
        "bridge", "state", "Z", "alarm>", "crossings", "last t_enter_ns"
    ));
    for b in &s.bridges {
        out.push_str(&format!(
            "{:<24} {:<8} {:>7} {:>7} {:>9} {:>21}  {} ({})\n",
            format!("{}/{}", b.fleet, b.bridge_id),
            b.state,
            num(b.statistic, 2),
            num(b.threshold, 2),
            b.crossings,
            b.last_t_enter_ns,
            b.trailers.len(),
            b.trailers_in_statistic
        ));
        for t in &b.trailers {
            out.push_str(&format!(
                "  {:<22} {:<8} {:>7} {:>7} {:>9} {:>21}  last received {}{}\n",
                t.trailer,
                t.state.as_deref().unwrap_or("-"),
                num(t.statistic, 2),
                num(t.p_value, 4),
                t.crossings,
                t.last_t_enter_ns,
                t.last_received_utc,
                if t.flagged { "  FLAGGED" } else { "" }
            ));
        }
    }
    if !s.alarms.is_empty() {
        out.push_str("alarms\n");
        for a in &s.alarms {
            out.push_str(&format!(
                "  #{} {}/{} opened {} Z {:.2} > {:.2}, {}\n",
                a.id,
                a.fleet,
                a.bridge_id,
                a.opened_utc,
                a.statistic,
                a.threshold,
                a.closed_utc
                    .as_ref()
                    .map_or_else(|| "open".to_owned(), |c| format!("closed {c}"))
            ));
        }
    }
    if !s.flagged_trailers.is_empty() {
        out.push_str("flagged trailers (left out of the fleet statistic)\n");
        for f in &s.flagged_trailers {
            out.push_str(&format!(
                "  {}/{} since {}: {}\n",
                f.fleet, f.trailer, f.flagged_utc, f.reason
            ));
        }
    }
    out
}

/// Reads the status on a small runtime of its own.
pub fn query_blocking(postgres: &str, bridge: Option<&str>) -> Result<FleetStatus> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(FleetError::Runtime)?;
    rt.block_on(async {
        let mut pg = crate::pg::connect(postgres).await?;
        crate::pg::migrate(&mut pg).await?;
        query(&pg, bridge).await
    })
}
