//! `Retry-After` (RFC 9110 § 10.2.3): delay-seconds or an HTTP-date.

use std::time::{Duration, SystemTime};

/// The longest delay [`parse_retry_after`] returns: a longer one (`"1e300"`, a date in the year
/// 9999) is clamped to it. Far above any `http.max_retry_after_secs` a policy accepts, so a
/// clamped value is still refused as "too long to wait for", never waited for.
pub const RETRY_AFTER_CEILING: Duration = Duration::from_hours(365 * 24);

/// The delay a `Retry-After` value asks for, measured from `now`: `"120"` → 120 s,
/// `"Fri, 31 Dec 1999 23:59:59 GMT"` → the time until then (zero if past). Fractional seconds
/// (`"1.5"`, sent by some proxies) are accepted; a delay above [`RETRY_AFTER_CEILING`] is
/// clamped to it; anything else (negative, not finite, not a number or a date) gives `None`.
pub fn parse_retry_after(value: &str, now: SystemTime) -> Option<Duration> {
    let value = value.trim();
    if let Ok(secs) = value.parse::<u64>() {
        return Some(Duration::from_secs(secs).min(RETRY_AFTER_CEILING));
    }
    if let Ok(secs) = value.parse::<f64>() {
        if !(secs.is_finite() && secs >= 0.0) {
            return None;
        }
        // Compared before converting: `Duration::from_secs_f64` panics above its range.
        return Some(if secs >= RETRY_AFTER_CEILING.as_secs_f64() {
            RETRY_AFTER_CEILING
        } else {
            Duration::from_secs_f64(secs)
        });
    }
    let when = httpdate::parse_http_date(value).ok()?;
    Some(when.duration_since(now).unwrap_or(Duration::ZERO).min(RETRY_AFTER_CEILING))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_and_dates() {
        let now = SystemTime::UNIX_EPOCH + Duration::from_secs(784_111_777);
        assert_eq!(parse_retry_after("120", now), Some(Duration::from_mins(2)));
        assert_eq!(parse_retry_after(" 0 ", now), Some(Duration::ZERO));
        assert_eq!(parse_retry_after("1.5", now), Some(Duration::from_millis(1500)));
        // 784111777 is Sun, 06 Nov 1994 08:49:37 GMT.
        assert_eq!(
            parse_retry_after("Sun, 06 Nov 1994 08:49:47 GMT", now),
            Some(Duration::from_secs(10))
        );
        assert_eq!(parse_retry_after("Sun, 06 Nov 1994 08:49:00 GMT", now), Some(Duration::ZERO));
        assert_eq!(parse_retry_after("soon", now), None);
        assert_eq!(parse_retry_after("-3", now), None);
    }

    #[test]
    fn huge_values_are_clamped_not_a_panic() {
        let now = SystemTime::UNIX_EPOCH;
        for huge in ["1e300", "18446744073709551615", "99999999999999999999999", "31536001"] {
            assert_eq!(parse_retry_after(huge, now), Some(RETRY_AFTER_CEILING), "{huge}");
        }
        assert_eq!(
            parse_retry_after("Fri, 31 Dec 9999 23:59:59 GMT", now),
            Some(RETRY_AFTER_CEILING)
        );
        assert_eq!(parse_retry_after("31536000", now), Some(RETRY_AFTER_CEILING));
        assert_eq!(
            parse_retry_after("31535999.5", now),
            Some(Duration::from_millis(31_535_999_500))
        );
        for bad in ["inf", "NaN", "-1e300", "-0.5"] {
            assert_eq!(parse_retry_after(bad, now), None, "{bad}");
        }
    }
}
