//! The bridges' evaluations in PostgreSQL (migration 0002). A stored report queues its bridge
//! (in the ingest transaction); [`drain`] evaluates queued bridges that are due (evaluated
//! last at least `evaluate_every` ago, migration 0015), each in one transaction under the
//! bridge's advisory lock: dequeue, refresh each trailer's statistic on the bridge
//! (crate::statistic), update those trailers' flags, combine the unflagged trailers' p-values,
//! append the evaluation when anything changed, open or close the bridge's alarm, record when
//! it was evaluated. A worker killed before its commit leaves the bridge queued and its work
//! undone, so any worker's next drain does it: every evaluation, alarm and flag is written
//! once.

use std::collections::{BTreeMap, BTreeSet};

use tokio_postgres::{Client, GenericClient};

use crate::error::{FleetError, Result};
use crate::statistic::{self, StatConfig, TrailerStat, Usable};

/// Queues a bridge for evaluation (called in the transaction that stores its report). An
/// existing row is updated, not left alone: the update locks it, so an evaluation that
/// dequeues it meanwhile either waits for this commit (and then counts these crossings) or,
/// having dequeued first, makes this insert wait and then queue the bridge anew. With DO
/// NOTHING an evaluation could dequeue the bridge without seeing the crossings of a
/// transaction still open, and leave them unevaluated.
pub const ENQUEUE: &str = "INSERT INTO evaluation_queue AS q (fleet, bridge_id) VALUES ($1, $2)
    ON CONFLICT (fleet, bridge_id) DO UPDATE SET queued_at = q.queued_at";

/// What one evaluation found.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub fleet: String,
    pub bridge_id: String,
    pub state: &'static str,
    pub statistic: Option<f64>,
    pub n_trailers: usize,
    /// Whether a new bridge_evaluations row was written (false: nothing had changed).
    pub written: bool,
}

fn lock_key(kind: &str, fleet: &str, id: &str) -> i64 {
    let bytes = format!("{kind}\u{0}{fleet}\u{0}{id}");
    let h = bytes.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    h as i64
}

/// Evaluates queued bridges until the queue holds none that is due, or only bridges another
/// worker is evaluating right now (those stay queued for the next drain); returns the
/// evaluations done. A bridge evaluated less than `evaluate_every` ago stays queued.
pub async fn drain(pg: &mut Client, cfg: &StatConfig) -> Result<Vec<Evaluation>> {
    let mut done = Vec::new();
    let mut busy = BTreeSet::new();
    loop {
        let rows = pg
            .query(
                "SELECT q.fleet, q.bridge_id FROM evaluation_queue q
                 LEFT JOIN bridge_schedule s USING (fleet, bridge_id)
                 WHERE s.last_evaluated_at IS NULL
                    OR s.last_evaluated_at <= now() - make_interval(secs => $1)
                 ORDER BY q.queued_at LIMIT 64",
                &[&cfg.evaluate_every.as_secs_f64()],
            )
            .await
            .map_err(FleetError::pg("reading the evaluation queue"))?;
        let queued: Vec<(String, String)> = rows
            .iter()
            .map(|r| (r.get(0), r.get(1)))
            .filter(|k| !busy.contains(k))
            .collect();
        if queued.is_empty() {
            return Ok(done);
        }
        for (fleet, bridge) in queued {
            match evaluate_bridge(pg, &fleet, &bridge, cfg).await? {
                Some(e) => done.push(e),
                None => {
                    busy.insert((fleet, bridge));
                }
            }
        }
    }
}

/// Evaluates one bridge if it is queued, due, and no other worker holds it (`None`
/// otherwise).
pub async fn evaluate_bridge(
    pg: &mut Client,
    fleet: &str,
    bridge: &str,
    cfg: &StatConfig,
) -> Result<Option<Evaluation>> {
    let what = format!("evaluating bridge {fleet}/{bridge}");
    let tx = pg.transaction().await.map_err(FleetError::pg(&what))?;
    // Dequeued only under the bridge's lock and when due, in one round trip: nothing
    // dequeued means another worker holds the bridge, or evaluated it since it was listed.
    let dequeued = tx
        .execute(
            "DELETE FROM evaluation_queue
             WHERE fleet = $1 AND bridge_id = $2 AND pg_try_advisory_xact_lock($3)
               AND NOT EXISTS (SELECT 1 FROM bridge_schedule
                    WHERE fleet = $1 AND bridge_id = $2
                      AND last_evaluated_at > now() - make_interval(secs => $4))",
            &[
                &fleet,
                &bridge,
                &lock_key("bridge", fleet, bridge),
                &cfg.evaluate_every.as_secs_f64(),
            ],
        )
        .await
        .map_err(FleetError::pg(&what))?;
    if dequeued == 0 {
        return Ok(None);
    }
    tx.execute(
        "INSERT INTO bridge_schedule (fleet, bridge_id, last_evaluated_at)
         VALUES ($1, $2, now())
         ON CONFLICT (fleet, bridge_id) DO UPDATE SET last_evaluated_at = now()",
        &[&fleet, &bridge],
    )
    .await
    .map_err(FleetError::pg(&what))?;
    let trailers = refresh_trailer_stats(&tx, fleet, bridge, cfg)
        .await
        .map_err(FleetError::pg(&what))?;
    // A trailer learning on this bridge, before and now, has it in none of its compared
    // bridges: its flag cannot change here.
    for (t, _) in trailers.iter().filter(|(_, s)| s.touches_flag()) {
        update_flag(&tx, fleet, t, bridge, cfg)
            .await
            .map_err(FleetError::pg(&what))?;
    }
    let e = write_evaluation(&tx, fleet, bridge, &trailers, cfg)
        .await
        .map_err(FleetError::pg(&what))?;
    tx.commit().await.map_err(FleetError::pg(&what))?;
    Ok(Some(e))
}

/// Per trailer on the bridge: its crossings stored, and its statistic.
struct OnBridge {
    n_crossings: i64,
    t_ns: i64,
    stat: TrailerStat,
    /// Whether its previous statistic on the bridge was compared (had a p-value).
    was_compared: bool,
}

impl OnBridge {
    /// Whether this bridge is among the trailer's compared bridges now or was before: only
    /// then can its evaluation change the trailer's flag (crate::evaluate::update_flag).
    fn touches_flag(&self) -> bool {
        self.was_compared || self.stat.p_value.is_some()
    }
}

/// Recomputes the statistic of each trailer whose crossings of the bridge changed since its
/// stored one, and returns every trailer's.
async fn refresh_trailer_stats<C: GenericClient>(
    tx: &C,
    fleet: &str,
    bridge: &str,
    cfg: &StatConfig,
) -> std::result::Result<BTreeMap<String, OnBridge>, tokio_postgres::Error> {
    // Both reads in one round trip (tokio-postgres pipelines concurrent queries).
    let key: [&(dyn tokio_postgres::types::ToSql + Sync); 2] = [&fleet, &bridge];
    let (cached, counts) = tokio::try_join!(
        tx.query(
            "SELECT trailer, t_ns, n_crossings, baseline_n, sliding_n, statistic, p_value
             FROM trailer_bridge_stats WHERE fleet = $1 AND bridge_id = $2",
            &key,
        ),
        // Kept by a trigger in the transactions that store the crossings (migration 0014):
        // count(*) and max(t_enter_ns) per trailer, one row each.
        tx.query(
            "SELECT trailer, n_crossings, last_t_ns FROM bridge_trailer_counts
             WHERE fleet = $1 AND bridge_id = $2",
            &key,
        )
    )?;
    let mut cache: BTreeMap<String, OnBridge> = BTreeMap::new();
    for r in cached {
        cache.insert(
            r.get(0),
            OnBridge {
                t_ns: r.get(1),
                n_crossings: r.get(2),
                stat: TrailerStat {
                    baseline_n: r.get::<_, i32>(3) as usize,
                    sliding_n: r.get::<_, i32>(4) as usize,
                    statistic: r.get(5),
                    p_value: r.get(6),
                },
                was_compared: r.get::<_, Option<f64>>(6).is_some(),
            },
        );
    }
    let mut out = BTreeMap::new();
    let mut changed: Vec<(String, i64, i64, bool)> = Vec::new();
    for r in counts {
        let trailer: String = r.get(0);
        let (n, t_ns): (i64, i64) = (r.get(1), r.get(2));
        let cached = cache.remove(&trailer);
        let was_compared = cached.as_ref().is_some_and(|c| c.was_compared);
        if let Some(c) = cached
            && c.n_crossings == n
            && c.t_ns == t_ns
        {
            out.insert(trailer, c);
            continue;
        }
        changed.push((trailer, n, t_ns, was_compared));
    }
    if changed.is_empty() {
        return Ok(out);
    }
    // The changed trailers' crossings in one query: the statistic's columns, filled when the
    // row was stored (migration 0016), or for a row stored before them its report cut to the
    // fields statistic::usable reads (a missing one reads as null, which it refuses alike).
    let names: Vec<&str> = changed.iter().map(|c| c.0.as_str()).collect();
    let reports = tx
        .query(
            "SELECT trailer, stat_read, stat_kind, stat_value, speed_mps, stat_expected_fall,
                CASE WHEN stat_read THEN NULL ELSE jsonb_build_object(
                    'complete', report->'complete', 'speed_mps', report->'speed_mps',
                    'quality', jsonb_build_object('flags', report->'quality'->'flags'),
                    'damping', report->'damping')::text END
             FROM crossings
             WHERE fleet = $1 AND bridge_id = $2 AND trailer = ANY($3)
             ORDER BY trailer, t_enter_ns",
            &[&fleet, &bridge, &names],
        )
        .await?;
    let mut per: BTreeMap<String, (Option<String>, Vec<Usable>)> = BTreeMap::new();
    for row in &reports {
        let trailer: String = row.get(0);
        let (kind, usable) = per.entry(trailer).or_default();
        if let Some((k, u)) = stored_usable(row) {
            // The trailer's first usable crossing fixes the indicator kind.
            if kind.get_or_insert_with(|| k.clone()) == &k {
                usable.push(u);
            }
        }
    }
    let n_changed = changed.len();
    let mut cols = StatRows::with_capacity(n_changed);
    for (trailer, n, t_ns, was_compared) in changed {
        let usable = per.remove(&trailer).map(|p| p.1).unwrap_or_default();
        let key = format!("{fleet}/{bridge}/{trailer}");
        let stat = statistic::trailer_stat(&key, &usable, cfg);
        cols.push(&trailer, t_ns, n, usable.len() as i64, &stat);
        out.insert(
            trailer,
            OnBridge {
                n_crossings: n,
                t_ns,
                stat,
                was_compared,
            },
        );
    }
    tx.execute(
        "INSERT INTO trailer_bridge_stats (fleet, trailer, bridge_id, t_ns, n_crossings,
            n_usable, baseline_n, sliding_n, statistic, p_value, state)
         SELECT $1, t, $2, tn, n, nu, bn, sn, st, p, s
         FROM unnest($3::text[], $4::int8[], $5::int8[], $6::int8[], $7::int4[], $8::int4[],
                     $9::float8[], $10::float8[], $11::text[])
             AS u(t, tn, n, nu, bn, sn, st, p, s)
         ORDER BY t
         ON CONFLICT (fleet, trailer, bridge_id) DO UPDATE SET
            t_ns = EXCLUDED.t_ns, n_crossings = EXCLUDED.n_crossings,
            n_usable = EXCLUDED.n_usable, baseline_n = EXCLUDED.baseline_n,
            sliding_n = EXCLUDED.sliding_n, statistic = EXCLUDED.statistic,
            p_value = EXCLUDED.p_value, state = EXCLUDED.state, updated_at = now()",
        &[
            &fleet,
            &bridge,
            &cols.trailer,
            &cols.t_ns,
            &cols.n,
            &cols.n_usable,
            &cols.baseline_n,
            &cols.sliding_n,
            &cols.statistic,
            &cols.p_value,
            &cols.state,
        ],
    )
    .await?;
    Ok(out)
}

/// A crossing row's usable reading: from its `stat_*` columns when the worker filled them,
/// else from its report's fields (column 6).
fn stored_usable(row: &tokio_postgres::Row) -> Option<(String, Usable)> {
    if row.get::<_, bool>(1) {
        let kind: String = row.get::<_, Option<String>>(2)?;
        let u = Usable {
            value: row.get::<_, Option<f64>>(3)?,
            speed_mps: row.get::<_, Option<f64>>(4)?,
            expected_fall: row.get::<_, Option<f64>>(5)?,
        };
        return Some((kind, u));
    }
    statistic::usable(row.get::<_, Option<&str>>(6)?)
}

/// The changed trailers' rows of trailer_bridge_stats, one array per column.
#[derive(Default)]
struct StatRows {
    trailer: Vec<String>,
    t_ns: Vec<i64>,
    n: Vec<i64>,
    n_usable: Vec<i64>,
    baseline_n: Vec<i32>,
    sliding_n: Vec<i32>,
    statistic: Vec<Option<f64>>,
    p_value: Vec<Option<f64>>,
    state: Vec<&'static str>,
}

impl StatRows {
    fn with_capacity(n: usize) -> Self {
        Self {
            trailer: Vec::with_capacity(n),
            ..Self::default()
        }
    }

    fn push(&mut self, trailer: &str, t_ns: i64, n: i64, n_usable: i64, stat: &TrailerStat) {
        self.trailer.push(trailer.to_owned());
        self.t_ns.push(t_ns);
        self.n.push(n);
        self.n_usable.push(n_usable);
        self.baseline_n.push(stat.baseline_n as i32);
        self.sliding_n.push(stat.sliding_n as i32);
        self.statistic.push(stat.statistic);
        self.p_value.push(stat.p_value);
        self.state.push(if stat.p_value.is_some() {
            "compared"
        } else {
            "learning"
        });
    }
}

/// Opens or clears the trailer's flag from its statistics on all its compared bridges against
/// the other trailers' on the same bridges. A change queues the trailer's other bridges, whose
/// fleet statistic it changes.
async fn update_flag<C: GenericClient>(
    tx: &C,
    fleet: &str,
    trailer: &str,
    this_bridge: &str,
    cfg: &StatConfig,
) -> std::result::Result<(), tokio_postgres::Error> {
    let rows = tx
        .query(
            "SELECT s.bridge_id, s.trailer, s.p_value FROM trailer_bridge_stats s
             WHERE s.fleet = $1 AND s.state = 'compared' AND s.bridge_id IN (
                SELECT bridge_id FROM trailer_bridge_stats
                WHERE fleet = $1 AND trailer = $2 AND state = 'compared')",
            &[&fleet, &trailer],
        )
        .await?;
    // Per bridge: whether this trailer moved, and how many of the others did.
    let mut per_bridge: BTreeMap<String, (bool, usize, usize)> = BTreeMap::new();
    for r in &rows {
        let (b, t, p): (String, String, f64) = (r.get(0), r.get(1), r.get(2));
        let m = statistic::moved(p, cfg);
        let e = per_bridge.entry(b).or_default();
        if t == trailer {
            e.0 = m;
        } else {
            e.1 += 1;
            e.2 += usize::from(m);
        }
    }
    let bridges = per_bridge.len();
    let moved = per_bridge.values().filter(|e| e.0).count();
    let alone: Vec<&String> = per_bridge
        .iter()
        .filter(|(_, e)| statistic::moved_alone(e.0, e.1, e.2, cfg))
        .map(|(b, _)| b)
        .collect();
    let problem = statistic::trailer_problem(bridges, alone.len(), cfg);
    let changed = if problem {
        let reason = format!(
            "its statistic moved alone on {} of its {bridges} compared bridges (moved on {moved})",
            alone.len()
        );
        let (others, others_moved) = per_bridge
            .values()
            .fold((0, 0), |(n, m), e| (n + e.1, m + e.2));
        let moved_bridges: Vec<&String> = per_bridge
            .iter()
            .filter(|(_, e)| e.0)
            .map(|(b, _)| b)
            .collect();
        let detail = serde_json::json!({
            "bridges": bridges,
            "moved": moved,
            "share": moved as f64 / bridges as f64,
            "fleet_share": if others == 0 { 0.0 } else { others_moved as f64 / others as f64 },
            "moved_bridges": moved_bridges,
            "moved_alone": alone.len(),
            "alone_bridges": alone,
        })
        .to_string();
        tx.execute(
            "INSERT INTO trailer_flags (fleet, trailer, reason, detail)
             VALUES ($1, $2, $3, $4::text::jsonb)
             ON CONFLICT (fleet, trailer) WHERE cleared_at IS NULL DO NOTHING",
            &[&fleet, &trailer, &reason, &detail],
        )
        .await?
    } else {
        tx.execute(
            "UPDATE trailer_flags SET cleared_at = now()
             WHERE fleet = $1 AND trailer = $2 AND cleared_at IS NULL",
            &[&fleet, &trailer],
        )
        .await?
    };
    if changed > 0 {
        tracing::warn!(fleet, trailer, flagged = problem, "trailer flag changed");
        tx.execute(
            "INSERT INTO evaluation_queue (fleet, bridge_id)
             SELECT DISTINCT fleet, bridge_id FROM trailer_bridge_stats
             WHERE fleet = $1 AND trailer = $2 AND bridge_id <> $3
             ON CONFLICT (fleet, bridge_id) DO NOTHING",
            &[&fleet, &trailer, &this_bridge],
        )
        .await?;
    }
    Ok(())
}

/// Combines the unflagged trailers' p-values and appends the evaluation if it differs from the
/// bridge's latest; opens or closes the alarm.
async fn write_evaluation<C: GenericClient>(
    tx: &C,
    fleet: &str,
    bridge: &str,
    trailers: &BTreeMap<String, OnBridge>,
    cfg: &StatConfig,
) -> std::result::Result<Evaluation, tokio_postgres::Error> {
    // Both reads in one round trip.
    let key: [&(dyn tokio_postgres::types::ToSql + Sync); 2] = [&fleet, &bridge];
    let (flagged, latest) = tokio::try_join!(
        tx.query(
            "SELECT trailer FROM trailer_flags WHERE fleet = $1 AND cleared_at IS NULL",
            &key[..1],
        ),
        tx.query_opt(
            "SELECT id, t_ns, n_crossings, n_trailers, n_trailers_flagged, statistic, state
             FROM bridge_evaluations WHERE fleet = $1 AND bridge_id = $2
             ORDER BY id DESC LIMIT 1",
            &key,
        )
    )?;
    let flagged: BTreeSet<String> = flagged.iter().map(|r| r.get(0)).collect();
    let mut p_values = Vec::new();
    let mut n_flagged = 0_i32;
    for (t, s) in trailers {
        if flagged.contains(t) {
            n_flagged += 1;
        } else if let Some(p) = s.stat.p_value {
            p_values.push(p);
        }
    }
    let combined = statistic::stouffer(&p_values);
    let z = combined.map(|c| c.0);
    let state = statistic::state(z, cfg);
    let n_crossings: i64 = trailers.values().map(|s| s.n_crossings).sum();
    let t_ns = trailers.values().map(|s| s.t_ns).max().unwrap_or(0);
    let n_trailers = p_values.len() as i32;
    let seen = trailers.len() as i32;
    let same = latest.as_ref().is_some_and(|r| {
        r.get::<_, i64>(1) == t_ns
            && r.get::<_, i64>(2) == n_crossings
            && r.get::<_, i32>(3) == n_trailers
            && r.get::<_, i32>(4) == n_flagged
            && r.get::<_, Option<f64>>(5) == z
    });
    let eval = Evaluation {
        fleet: fleet.to_owned(),
        bridge_id: bridge.to_owned(),
        state,
        statistic: z,
        n_trailers: p_values.len(),
        written: !same,
    };
    if same {
        return Ok(eval);
    }
    let threshold = statistic::alarm_threshold(cfg);
    let id: i64 = tx
        .query_one(
            "INSERT INTO bridge_evaluations (fleet, bridge_id, t_ns, statistic, p_value,
                threshold, warning_threshold, state, n_trailers, n_trailers_seen,
                n_trailers_flagged, n_crossings)
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) RETURNING id",
            &[
                &fleet,
                &bridge,
                &t_ns,
                &z,
                &combined.map(|c| c.1),
                &threshold,
                &statistic::warning_threshold(cfg),
                &state,
                &n_trailers,
                &seen,
                &n_flagged,
                &n_crossings,
            ],
        )
        .await?
        .get(0);
    match (state, z) {
        ("alarm", Some(z)) => {
            let opened = tx
                .execute(
                    "INSERT INTO alarms (fleet, bridge_id, evaluation_id, statistic, threshold, t_ns)
                     VALUES ($1, $2, $3, $4, $5, $6)
                     ON CONFLICT (fleet, bridge_id) WHERE closed_at IS NULL DO NOTHING",
                    &[&fleet, &bridge, &id, &z, &threshold, &t_ns],
                )
                .await?;
            if opened > 0 {
                tracing::warn!(
                    fleet,
                    bridge,
                    statistic = z,
                    threshold,
                    "bridge alarm opened"
                );
            }
        }
        ("normal", _) => {
            tx.execute(
                "UPDATE alarms SET closed_at = now(), closed_evaluation_id = $3
                 WHERE fleet = $1 AND bridge_id = $2 AND closed_at IS NULL",
                &[&fleet, &bridge, &id],
            )
            .await?;
        }
        _ => {}
    }
    Ok(eval)
}
