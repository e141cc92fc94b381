//! The Trailers page: each of the fleet's trailers with its last contact (the latest report
//! received), its crossings and bridges, its latest health summary when its uplink sends
//! them, and its trailer-problem flag from the fleet statistic (a trailer whose statistics
//! move on many bridges at once is left out of every bridge's statistic while flagged).

use std::sync::Arc;

use axum::extract::State;
use axum::response::Html;

use super::ts_utc;
use crate::auth::Session;
use crate::error::{Result, WebError};
use crate::html::{esc, frame};
use crate::server::App;

/// GET /trailers.
pub async fn page(State(app): State<Arc<App>>, s: Session) -> Result<Html<String>> {
    let pg = app.db.client().await?;
    let sql = format!(
        "WITH c AS (
            SELECT trailer, count(*) AS n, count(DISTINCT bridge_id) AS b,
                   max(received_at) AS last_rx
            FROM crossings WHERE fleet = $1 GROUP BY trailer),
         f AS (
            SELECT trailer, reason, {} AS since FROM trailer_flags
            WHERE fleet = $1 AND cleared_at IS NULL),
         h AS (
            SELECT DISTINCT ON (trailer) trailer, {} AS at, payload::text AS payload
            FROM trailer_health WHERE fleet = $1 ORDER BY trailer, at DESC)
         SELECT c.trailer, c.n, c.b, {}, f.reason, f.since, h.at, h.payload
         FROM c LEFT JOIN f USING (trailer) LEFT JOIN h USING (trailer)
         ORDER BY (f.reason IS NULL), c.trailer",
        ts_utc("flagged_at"),
        ts_utc("at"),
        ts_utc("c.last_rx")
    );
    let rows = pg
        .query(&sql, &[&s.fleet])
        .await
        .map_err(WebError::pg("reading the trailers"))?;
    let mut body = String::from(
        r#"<table id="trailers"><thead><tr><th>trailer</th><th>last contact (UTC)</th><th>crossings</th><th>bridges</th><th>trailer-problem flag</th><th>health</th></tr></thead><tbody>"#,
    );
    for r in &rows {
        let flag = match (r.get::<_, Option<&str>>(4), r.get::<_, Option<&str>>(5)) {
            (Some(reason), Some(since)) => format!(
                r#"<span class="flag">since {} UTC: {}</span>"#,
                esc(since),
                esc(reason)
            ),
            _ => "none".to_owned(),
        };
        let health = match (r.get::<_, Option<&str>>(6), r.get::<_, Option<&str>>(7)) {
            (Some(at), Some(payload)) => format!("{} UTC: <code>{}</code>", esc(at), esc(payload)),
            _ => r#"<span class="note">no health summary received</span>"#.to_owned(),
        };
        body.push_str(&format!(
            r#"<tr data-trailer="{0}"><td>{0}</td><td>{1}</td><td class="n">{2}</td><td class="n">{3}</td><td>{flag}</td><td>{health}</td></tr>"#,
            esc(r.get(0)),
            esc(r.get(3)),
            r.get::<_, i64>(1),
            r.get::<_, i64>(2),
        ));
    }
    body.push_str("</tbody></table>");
    Ok(frame("Trailers", &s, &body))
}
