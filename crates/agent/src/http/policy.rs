//! [`HttpPolicy`]: timeouts, retries and the concurrency limit of an [`super::HttpClient`].

use std::hash::{BuildHasher, Hasher};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::AgentError;

/// Timeouts, retries and concurrency of one HTTP client.
///
/// A request is retried (at most [`max_retries`](Self::max_retries) times) on connection
/// errors, timeouts, HTTP 408, 429 and 5xx. Retry `n` (0-based) waits
/// `min(max_backoff, initial_backoff · 2ⁿ) · (1 − jitter_fraction · u)` with `u` uniform in
/// [0, 1), or the server's `Retry-After` when that is longer. A `Retry-After` longer than
/// [`max_retry_after_secs`](Self::max_retry_after_secs) is not waited for: the call fails at
/// once as transient, with the delay in [`crate::BackendError::Transport::retry_after`].
///
/// Every field has an upper bound as well as a lower one ([`HttpPolicy::validate`]), so that a
/// typo such as `request_timeout_secs = 1e300` is a configuration error naming the field, not
/// a panic when the client is built. An answer body longer than
/// [`max_response_bytes`](Self::max_response_bytes) is not read further: the request fails as
/// permanent (a server that sends an endless or huge body will do so again).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HttpPolicy {
    /// TCP (and TLS) connect timeout, seconds. Default 10.
    pub connect_timeout_secs: f64,
    /// Whole-request timeout (connect, send, wait, read), seconds. Default 120 (a VLM answer
    /// with images may take a while on a loaded server).
    pub request_timeout_secs: f64,
    /// Retries after the first attempt. Default 4.
    pub max_retries: u32,
    /// Backoff before the first retry, seconds. Default 0.5.
    pub initial_backoff_secs: f64,
    /// Backoff cap, seconds. Default 20.
    pub max_backoff_secs: f64,
    /// Fraction of the backoff removed at random (0: none, 1: "full jitter"). Default 0.5.
    pub jitter_fraction: f64,
    /// The longest `Retry-After` waited for, seconds. Default 60.
    pub max_retry_after_secs: f64,
    /// Requests in flight at once through this client, over all episodes. Default 64.
    pub max_concurrency: usize,
    /// The longest answer body read, bytes (a chat completion or a tag list is a few KB).
    /// Default 16 MiB.
    pub max_response_bytes: u64,
}

// The upper bounds [`HttpPolicy::validate`] enforces (its table lists them per field): wide
// enough for any real server, narrow enough that every conversion to a `Duration` and every
// buffer size derived from them is safe.
const CONNECT_TIMEOUT_MAX_SECS: f64 = 600.0;
const REQUEST_TIMEOUT_MAX_SECS: f64 = 86_400.0;
const BACKOFF_MAX_SECS: f64 = 3_600.0;
const RETRY_AFTER_MAX_SECS: f64 = 86_400.0;
const MAX_RETRIES: u32 = 100;
const MAX_CONCURRENCY: usize = 4_096;
const RESPONSE_BYTES_MIN: u64 = 1024;
const RESPONSE_BYTES_MAX: u64 = 1 << 30;

impl Default for HttpPolicy {
    fn default() -> Self {
        Self {
            connect_timeout_secs: 10.0,
            request_timeout_secs: 120.0,
            max_retries: 4,
            initial_backoff_secs: 0.5,
            max_backoff_secs: 20.0,
            jitter_fraction: 0.5,
            max_retry_after_secs: 60.0,
            max_concurrency: 64,
            max_response_bytes: 16 << 20,
        }
    }
}

/// `value` in (0, `high`] seconds.
fn timeout(
    field: &'static str,
    value: f64,
    high: f64,
    expected: &'static str,
) -> Result<(), AgentError> {
    if value.is_finite() && value > 0.0 && value <= high {
        Ok(())
    } else {
        Err(AgentError::Config { field, expected, value: format!("{value:?}") })
    }
}

/// `value` in [0, `high`] seconds.
fn delay(
    field: &'static str,
    value: f64,
    high: f64,
    expected: &'static str,
) -> Result<(), AgentError> {
    if value.is_finite() && (0.0..=high).contains(&value) {
        Ok(())
    } else {
        Err(AgentError::Config { field, expected, value: format!("{value:?}") })
    }
}

impl HttpPolicy {
    /// Checks every field against its bounds; the error names it (`http.<field>`).
    ///
    /// | field | range |
    /// |---|---|
    /// | `connect_timeout_secs` | (0, 600] |
    /// | `request_timeout_secs` | (0, 86400] |
    /// | `max_retries` | 0..=100 |
    /// | `initial_backoff_secs`, `max_backoff_secs` | [0, 3600] |
    /// | `jitter_fraction` | [0, 1] |
    /// | `max_retry_after_secs` | [0, 86400] |
    /// | `max_concurrency` | 1..=4096 |
    /// | `max_response_bytes` | 1024..=1073741824 |
    ///
    /// # Errors
    /// [`AgentError::Config`] naming the first field out of its range.
    pub fn validate(&self) -> Result<(), AgentError> {
        timeout(
            "http.connect_timeout_secs",
            self.connect_timeout_secs,
            CONNECT_TIMEOUT_MAX_SECS,
            "a number of seconds in (0, 600]",
        )?;
        timeout(
            "http.request_timeout_secs",
            self.request_timeout_secs,
            REQUEST_TIMEOUT_MAX_SECS,
            "a number of seconds in (0, 86400]",
        )?;
        if self.max_retries > MAX_RETRIES {
            return Err(AgentError::Config {
                field: "http.max_retries",
                expected: "0 to 100 retries",
                value: self.max_retries.to_string(),
            });
        }
        delay(
            "http.initial_backoff_secs",
            self.initial_backoff_secs,
            BACKOFF_MAX_SECS,
            "a number of seconds in [0, 3600]",
        )?;
        delay(
            "http.max_backoff_secs",
            self.max_backoff_secs,
            BACKOFF_MAX_SECS,
            "a number of seconds in [0, 3600]",
        )?;
        delay(
            "http.max_retry_after_secs",
            self.max_retry_after_secs,
            RETRY_AFTER_MAX_SECS,
            "a number of seconds in [0, 86400]",
        )?;
        if !(0.0..=1.0).contains(&self.jitter_fraction) {
            return Err(AgentError::Config {
                field: "http.jitter_fraction",
                expected: "a fraction in [0, 1]",
                value: format!("{}", self.jitter_fraction),
            });
        }
        if !(1..=MAX_CONCURRENCY).contains(&self.max_concurrency) {
            return Err(AgentError::Config {
                field: "http.max_concurrency",
                expected: "1 to 4096 requests in flight",
                value: self.max_concurrency.to_string(),
            });
        }
        if !(RESPONSE_BYTES_MIN..=RESPONSE_BYTES_MAX).contains(&self.max_response_bytes) {
            return Err(AgentError::Config {
                field: "http.max_response_bytes",
                expected: "1024 to 1073741824 bytes",
                value: self.max_response_bytes.to_string(),
            });
        }
        Ok(())
    }

    /// The backoff before retry `retry` (0-based) for a uniform draw `u` in [0, 1).
    pub fn backoff(&self, retry: u32, u: f64) -> Duration {
        let base = (self.initial_backoff_secs * 2f64.powi(retry.min(60) as i32))
            .min(self.max_backoff_secs);
        let secs = base * (1.0 - self.jitter_fraction * u.clamp(0.0, 1.0));
        // A policy that skipped `validate` must not panic here either: out of range is no wait
        // below zero and the backoff cap above.
        Duration::try_from_secs_f64(secs.max(0.0))
            .unwrap_or_else(|_| Duration::from_secs_f64(BACKOFF_MAX_SECS))
    }

    /// The wait before retry `retry`: the jittered backoff, or `retry_after` when longer.
    /// `None` when `retry_after` exceeds [`Self::max_retry_after_secs`] (not worth waiting).
    pub fn wait_before(&self, retry: u32, retry_after: Option<Duration>) -> Option<Duration> {
        let backoff = self.backoff(retry, jitter_draw());
        match retry_after {
            Some(d) if d.as_secs_f64() > self.max_retry_after_secs => None,
            Some(d) => Some(d.max(backoff)),
            None => Some(backoff),
        }
    }
}

/// A uniform draw in [0, 1) for jitter (not for anything that must be reproducible: jitter
/// only changes when a retry is sent, never what the agent decides).
fn jitter_draw() -> f64 {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut hasher = std::hash::RandomState::new().build_hasher();
    hasher.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    (hasher.finish() >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_up_to_the_cap_and_jitter_only_shortens() {
        let p = HttpPolicy::default();
        assert_eq!(p.backoff(0, 0.0), Duration::from_millis(500));
        assert_eq!(p.backoff(2, 0.0), Duration::from_secs(2));
        assert_eq!(p.backoff(10, 0.0), Duration::from_secs(20));
        assert_eq!(p.backoff(0, 0.999_999), Duration::from_secs_f64(0.5 * (1.0 - 0.5 * 0.999_999)));
        for retry in 0..8 {
            let w = p.wait_before(retry, None).unwrap_or_default();
            assert!(w <= p.backoff(retry, 0.0) && w >= p.backoff(retry, 1.0), "{w:?}");
        }
    }

    #[test]
    fn retry_after_is_honoured_up_to_the_cap() {
        let p = HttpPolicy { jitter_fraction: 0.0, ..HttpPolicy::default() };
        assert_eq!(p.wait_before(0, Some(Duration::from_secs(3))), Some(Duration::from_secs(3)));
        assert_eq!(p.wait_before(0, Some(Duration::ZERO)), Some(Duration::from_millis(500)));
        assert_eq!(p.wait_before(0, Some(Duration::from_secs(61))), None);
    }

    #[test]
    fn validation_names_the_field() {
        let bad = HttpPolicy { jitter_fraction: 2.0, ..HttpPolicy::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("http.jitter_fraction"));
        let bad = HttpPolicy { request_timeout_secs: 0.0, ..HttpPolicy::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("http.request_timeout_secs"));
        assert!(HttpPolicy::default().validate().is_ok());
    }

    /// Every key, just inside and just outside its range (the table of `validate`).
    #[test]
    fn every_key_has_an_upper_bound_too() {
        type Set = fn(&mut HttpPolicy);
        let inside: [(&str, Set); 8] = [
            ("connect_timeout_secs", |p| p.connect_timeout_secs = 600.0),
            ("request_timeout_secs", |p| p.request_timeout_secs = 86_400.0),
            ("max_retries", |p| p.max_retries = 100),
            ("initial_backoff_secs", |p| p.initial_backoff_secs = 3_600.0),
            ("max_backoff_secs", |p| p.max_backoff_secs = 0.0),
            ("max_retry_after_secs", |p| p.max_retry_after_secs = 86_400.0),
            ("max_concurrency", |p| p.max_concurrency = 4_096),
            ("max_response_bytes", |p| p.max_response_bytes = 1 << 30),
        ];
        for (key, set) in inside {
            let mut p = HttpPolicy::default();
            set(&mut p);
            assert!(p.validate().is_ok(), "{key}");
        }
        let outside: [(&str, Set); 14] = [
            ("connect_timeout_secs", |p| p.connect_timeout_secs = 600.5),
            ("connect_timeout_secs", |p| p.connect_timeout_secs = f64::NAN),
            ("request_timeout_secs", |p| p.request_timeout_secs = 1e300),
            ("request_timeout_secs", |p| p.request_timeout_secs = f64::INFINITY),
            ("max_retries", |p| p.max_retries = 101),
            ("initial_backoff_secs", |p| p.initial_backoff_secs = 3_600.1),
            ("initial_backoff_secs", |p| p.initial_backoff_secs = -1.0),
            ("max_backoff_secs", |p| p.max_backoff_secs = 1e19),
            ("max_retry_after_secs", |p| p.max_retry_after_secs = 86_401.0),
            ("jitter_fraction", |p| p.jitter_fraction = -0.1),
            ("max_concurrency", |p| p.max_concurrency = 4_097),
            ("max_concurrency", |p| p.max_concurrency = usize::MAX),
            ("max_response_bytes", |p| p.max_response_bytes = 1023),
            ("max_response_bytes", |p| p.max_response_bytes = (1 << 30) + 1),
        ];
        for (key, set) in outside {
            let mut p = HttpPolicy::default();
            set(&mut p);
            let err = p.validate().map_or_else(|e| e.to_string(), |()| String::new());
            assert!(err.contains(&format!("`http.{key}`")), "{key}: {err:?}");
        }
    }

    #[test]
    fn a_huge_retry_after_is_refused_not_a_panic() {
        let p = HttpPolicy::default();
        let ceiling = super::super::RETRY_AFTER_CEILING;
        assert_eq!(p.wait_before(0, Some(ceiling)), None);
        let unchecked = HttpPolicy { initial_backoff_secs: 1e300, max_backoff_secs: 1e300, ..p };
        assert_eq!(unchecked.backoff(3, 0.0), Duration::from_hours(1));
    }
}
