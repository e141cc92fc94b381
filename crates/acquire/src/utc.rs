//! UTC wall-clock stamps for file names, metadata and printed tables, without a calendar
//! dependency.

use std::time::{SystemTime, UNIX_EPOCH};

/// `YYYYMMDDTHHMMSSZ` for `t` (UTC; the epoch for times before it).
pub fn utc_stamp(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// RFC 3339 UTC with milliseconds, `2026-12-15T18:35:03.758Z`, of `unix_ns` nanoseconds since
/// the Unix epoch (truncated to the millisecond, as a clock reads).
pub fn utc_rfc3339_ms(unix_ns: u64) -> String {
    let secs = unix_ns / 1_000_000_000;
    let ms = unix_ns % 1_000_000_000 / 1_000_000;
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{ms:03}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Gregorian (year, month, day) of `days` since 1970-01-01 (H. Hinnant's algorithm).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn known_dates() {
        assert_eq!(utc_stamp(UNIX_EPOCH), "19700101T000000Z");
        let t = UNIX_EPOCH + Duration::from_secs(951_782_400 + 3661);
        assert_eq!(utc_stamp(t), "20000229T010101Z");
        let t = UNIX_EPOCH + Duration::from_secs(1_735_689_599);
        assert_eq!(utc_stamp(t), "20241231T235959Z");
    }

    /// Against Python's `datetime.fromtimestamp(s, timezone.utc)` with the milliseconds cut.
    #[test]
    fn rfc3339_with_milliseconds() {
        assert_eq!(utc_rfc3339_ms(0), "1970-01-01T00:00:00.000Z");
        assert_eq!(
            utc_rfc3339_ms(1_797_359_703_758_342_512),
            "2026-12-15T18:35:03.758Z"
        );
        assert_eq!(
            utc_rfc3339_ms(951_786_061_999_999_999),
            "2000-02-29T01:01:01.999Z"
        );
        assert_eq!(
            utc_rfc3339_ms(1_735_689_599_001_000_000),
            "2024-12-31T23:59:59.001Z"
        );
    }
}
