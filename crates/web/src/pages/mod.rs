//! The pages, one module each, and what they share: time formatting and the state badge.
//! Every query takes the signed-in account's fleet as its first parameter.

pub mod admin;
pub mod alarms;
pub mod bridge;
pub mod bridges;
pub mod crossing;
pub mod trailers;

use crate::html::esc;

/// SQL: a trailer-clock time in ns as `YYYY-MM-DD HH:MM` UTC.
pub const NS_TO_UTC: &str =
    "to_char(to_timestamp({} / 1e9) AT TIME ZONE 'UTC', 'YYYY-MM-DD HH24:MI')";

/// [`NS_TO_UTC`] of a column.
pub fn ns_utc(col: &str) -> String {
    NS_TO_UTC.replace("{}", col)
}

/// SQL: a timestamptz as `YYYY-MM-DD HH:MM` UTC.
pub fn ts_utc(col: &str) -> String {
    format!("to_char({col} AT TIME ZONE 'UTC', 'YYYY-MM-DD HH24:MI')")
}

/// Seconds since 1970 as a `YYYY-MM-DD` date (proleptic Gregorian, UTC).
pub fn date(unix_s: f64) -> String {
    let days = (unix_s / 86_400.0).floor() as i64;
    // Days since 1970-01-01 to a civil date, by 400-year eras of 146 097 days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// A bridge state as a coloured badge.
pub fn badge(state: &str) -> String {
    format!(r#"<span class="state-{0}">{0}</span>"#, esc(state))
}

#[cfg(test)]
mod tests {
    use super::date;

    #[test]
    fn dates_match_known_calendar_days() {
        assert_eq!(date(0.0), "1970-01-01");
        // 2000-02-29 and 2024-12-31 in seconds since 1970 (GNU date -u -d ... +%s).
        assert_eq!(date(951_782_400.0), "2000-02-29");
        assert_eq!(date(1_735_603_200.0), "2024-12-31");
        assert_eq!(date(1_735_689_599.0), "2024-12-31");
        assert_eq!(date(-86_400.0), "1969-12-31");
    }
}
