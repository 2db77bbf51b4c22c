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
}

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
        }
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), AgentError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(AgentError::Config { field, expected: "a positive number", value: format!("{value}") })
    }
}

fn non_negative(field: &'static str, value: f64) -> Result<(), AgentError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(AgentError::Config { field, expected: "a number ≥ 0", value: format!("{value}") })
    }
}

impl HttpPolicy {
    /// Checks every field; the error names it (`http.<field>`).
    ///
    /// # Errors
    /// [`AgentError::Config`] for a non-positive timeout or concurrency, a negative backoff or
    /// a jitter fraction outside [0, 1].
    pub fn validate(&self) -> Result<(), AgentError> {
        positive("http.connect_timeout_secs", self.connect_timeout_secs)?;
        positive("http.request_timeout_secs", self.request_timeout_secs)?;
        non_negative("http.initial_backoff_secs", self.initial_backoff_secs)?;
        non_negative("http.max_backoff_secs", self.max_backoff_secs)?;
        non_negative("http.max_retry_after_secs", self.max_retry_after_secs)?;
        if !(0.0..=1.0).contains(&self.jitter_fraction) {
            return Err(AgentError::Config {
                field: "http.jitter_fraction",
                expected: "a fraction in [0, 1]",
                value: format!("{}", self.jitter_fraction),
            });
        }
        if self.max_concurrency == 0 {
            return Err(AgentError::Config {
                field: "http.max_concurrency",
                expected: "at least 1",
                value: "0".into(),
            });
        }
        Ok(())
    }

    /// The backoff before retry `retry` (0-based) for a uniform draw `u` in [0, 1).
    pub fn backoff(&self, retry: u32, u: f64) -> Duration {
        let base = (self.initial_backoff_secs * 2f64.powi(retry.min(60) as i32))
            .min(self.max_backoff_secs);
        Duration::from_secs_f64((base * (1.0 - self.jitter_fraction * u.clamp(0.0, 1.0))).max(0.0))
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
}
