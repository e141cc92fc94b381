//! What the fleet's benches share beside their servers: the machine's load to state beside a
//! figure, the wall clock as Unix seconds, a quantile, and the progress of a day's ingest as
//! PostgreSQL counts it.

/// The 1-minute load average (Linux), to say what else ran beside a measurement.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| l.split_whitespace().next().map(str::to_owned))
        .unwrap_or_else(|| "unknown".into())
}

/// Now, in seconds since the Unix epoch (PostgreSQL's `received_at` compares with it).
pub fn unix_now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// The q-quantile (nearest rank) of the sorted `v`; NaN for none.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let i = ((v.len() as f64 * q).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}

/// Crossings stored, crossings the bridges' latest evaluations count, and bridges queued.
/// Counted by the crossings' own trigger (migration 0012), not by scanning them: a poll that
/// counted 200 000 rows four times a second would load the server it measures.
pub async fn progress(pg: &tokio_postgres::Client) -> (i64, i64, i64) {
    pg.query_one(
        "SELECT (SELECT coalesce(sum(n_crossings), 0)::int8 FROM bridge_summary),
                (SELECT coalesce(sum(n_crossings), 0)::int8 FROM bridge_states),
                (SELECT count(*) FROM evaluation_queue)",
        &[],
    )
    .await
    .map(|r| (r.get(0), r.get(1), r.get(2)))
    .unwrap_or((0, 0, 0))
}

#[cfg(test)]
mod tests {
    use super::quantile;

    #[test]
    fn the_nearest_rank_quantile() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0];
        assert_eq!(quantile(&v, 0.5), 5.0);
        assert_eq!(quantile(&v, 0.99), 10.0);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v[..1], 0.99), 1.0);
        assert!(quantile(&[], 0.5).is_nan());
    }
}
