//! [`HttpClient`]: one connection pool, timeouts, retries and a concurrency limit, shared by
//! every episode that uses a backend.

use std::sync::Arc;
use std::time::{Duration, SystemTime};

use reqwest::StatusCode;
use reqwest::header::{AUTHORIZATION, CONTENT_TYPE, HeaderValue, RETRY_AFTER};
use tokio::sync::Semaphore;

use super::gate::RequestGate;
use super::policy::HttpPolicy;
use super::retry_after::parse_retry_after;
use super::secret::ApiKey;
use crate::error::{AgentError, BackendError, QueryKind};
use crate::usage::QueryUsage;

/// The longest excerpt of an error body quoted in a message (characters).
const EXCERPT_CHARS: usize = 300;

/// The most of an error answer's body (a non-2xx status) that is read: only an excerpt of it is
/// ever shown.
const ERROR_BODY_BYTES: u64 = 64 * 1024;

/// The most memory set aside for a body before its bytes arrive: a `Content-Length` is the
/// server's word, and is not trusted with an allocation.
const INITIAL_BODY_CAPACITY: u64 = 64 * 1024;

/// A reqwest client (rustls) with its [`HttpPolicy`] and a semaphore that bounds the requests
/// in flight over every clone: clones share the pool and the limit, so one client built at
/// start-up serves all episodes.
#[derive(Clone)]
pub struct HttpClient {
    client: reqwest::Client,
    policy: Arc<HttpPolicy>,
    permits: Arc<Semaphore>,
    /// Asked before every attempt when the client serves a run with a budget.
    gate: Option<Arc<RequestGate>>,
}

impl std::fmt::Debug for HttpClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HttpClient")
            .field("policy", &self.policy)
            .field("available_permits", &self.permits.available_permits())
            .finish_non_exhaustive()
    }
}

/// Image counts of one request body, added to the usage at every attempt.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ImageStats {
    pub images: u32,
    pub pixels: u64,
    pub bytes: u64,
}

/// One JSON POST.
pub(crate) struct PostJson<'a> {
    /// Where to.
    pub url: &'a str,
    /// The URL as shown in messages (no credentials).
    pub shown_url: &'a str,
    /// The serialised body (moved into the request once; retries share it, no copy).
    pub body: Vec<u8>,
    /// Sent as a bearer token when present.
    pub key: Option<&'a ApiKey>,
    /// For error messages.
    pub query: QueryKind,
    /// The images in the body.
    pub images: ImageStats,
}

/// Why one attempt failed.
struct Failure {
    transient: bool,
    message: String,
    retry_after: Option<Duration>,
}

impl HttpClient {
    /// A client with `policy`.
    ///
    /// # Errors
    /// [`AgentError::Config`] when the policy is invalid or the TLS backend cannot start.
    pub fn new(policy: &HttpPolicy) -> Result<Self, AgentError> {
        policy.validate()?;
        let seconds = |field: &'static str, secs: f64| {
            Duration::try_from_secs_f64(secs).map_err(|_| AgentError::Config {
                field,
                expected: "a number of seconds a duration can hold",
                value: format!("{secs}"),
            })
        };
        let client = reqwest::Client::builder()
            .connect_timeout(seconds("http.connect_timeout_secs", policy.connect_timeout_secs)?)
            .timeout(seconds("http.request_timeout_secs", policy.request_timeout_secs)?)
            .user_agent(concat!("rememnav/", env!("CARGO_PKG_VERSION")))
            .build()
            .map_err(|e| AgentError::Config {
                field: "http",
                expected: "settings the HTTP client accepts",
                value: e.to_string(),
            })?;
        Ok(Self {
            client,
            policy: Arc::new(policy.clone()),
            permits: Arc::new(Semaphore::new(policy.max_concurrency)),
            gate: None,
        })
    }

    /// The client with every attempt admitted by `gate` first (shared by the clients of a run).
    #[must_use]
    pub fn with_gate(mut self, gate: Arc<RequestGate>) -> Self {
        self.gate = Some(gate);
        self
    }

    /// The policy.
    pub fn policy(&self) -> &HttpPolicy {
        &self.policy
    }

    /// POSTs `request` until it succeeds or the policy gives up; returns the body of the 2xx
    /// answer. Every attempt is counted in `usage` (`requests`, `retries`, images).
    pub(crate) async fn post_json(
        &self,
        request: PostJson<'_>,
        usage: &mut QueryUsage,
    ) -> Result<Vec<u8>, BackendError> {
        let PostJson { url, shown_url, body, key, query, images } = request;
        let request = PostJson { url, shown_url, body: Vec::new(), key, query, images };
        // Built once: the body becomes reference-counted bytes that every attempt shares.
        let mut builder = self
            .client
            .post(url)
            .header(CONTENT_TYPE, HeaderValue::from_static("application/json"))
            .body(body);
        if let Some(value) = key.and_then(ApiKey::header_value) {
            builder = builder.header(AUTHORIZATION, value);
        }
        let mut retry = 0;
        loop {
            if let Some(gate) = &self.gate {
                gate.admit(request.query, usage)?;
            }
            usage.requests += 1;
            usage.images += request.images.images;
            usage.image_pixels += request.images.pixels;
            usage.image_bytes += request.images.bytes;
            // A bytes body always clones (`None` only for streams, which are never sent here).
            let attempt_builder = builder
                .try_clone()
                .unwrap_or_else(|| unreachable!("a request with an in-memory body can be cloned"));
            let failure = match self.attempt(&request, attempt_builder).await {
                Ok(body) => {
                    if let Some(gate) = &self.gate {
                        gate.settle(&body);
                    }
                    return Ok(body);
                }
                Err(failure) => failure,
            };
            let attempts = retry + 1;
            let give_up = |failure: Failure, note: &str| BackendError::Transport {
                query: request.query,
                transient: failure.transient,
                message: format!(
                    "{}{note} after {attempts} attempt{}: POST {}",
                    failure.message,
                    if attempts == 1 { "" } else { "s" },
                    request.shown_url
                ),
                retry_after: failure.retry_after,
                usage: Some(*usage),
            };
            if !failure.transient || retry >= self.policy.max_retries {
                return Err(give_up(failure, ""));
            }
            let Some(wait) = self.policy.wait_before(retry, failure.retry_after) else {
                let note = format!(
                    " (Retry-After {:.0} s exceeds http.max_retry_after_secs)",
                    failure.retry_after.unwrap_or_default().as_secs_f64()
                );
                return Err(give_up(failure, &note));
            };
            tracing::debug!(
                query = %request.query,
                url = request.shown_url,
                wait_s = wait.as_secs_f64(),
                "retrying: {}",
                failure.message
            );
            tokio::time::sleep(wait).await;
            retry += 1;
            usage.retries += 1;
        }
    }

    /// One attempt, holding a permit of the concurrency limit while it is in flight.
    async fn attempt(
        &self,
        request: &PostJson<'_>,
        builder: reqwest::RequestBuilder,
    ) -> Result<Vec<u8>, Failure> {
        let _permit = self.permits.acquire().await.map_err(|_| Failure {
            transient: false,
            message: "the HTTP client is shut down".into(),
            retry_after: None,
        })?;
        let redact = |text: String| match request.key {
            Some(key) => key.redact(&text),
            None => text,
        };
        let transport = |e: reqwest::Error, what: &str| Failure {
            transient: true,
            message: redact(if e.is_timeout() {
                format!(
                    "no answer within http.request_timeout_secs = {} s",
                    self.policy.request_timeout_secs
                )
            } else if e.is_connect() {
                format!("cannot connect ({})", error_chain(&e.without_url()))
            } else {
                format!("{what} ({})", error_chain(&e.without_url()))
            }),
            retry_after: None,
        };
        let response = builder.send().await.map_err(|e| transport(e, "request failed"))?;
        let status = response.status();
        let retry_after = response
            .headers()
            .get(RETRY_AFTER)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| parse_retry_after(v, SystemTime::now()));
        let cap = if status.is_success() {
            self.policy.max_response_bytes
        } else {
            ERROR_BODY_BYTES.min(self.policy.max_response_bytes)
        };
        let body = match read_capped(response, cap).await {
            Ok(Capped::Whole(body)) => body,
            // An error answer is only quoted: its first bytes are enough.
            Ok(Capped::Cut(body)) if !status.is_success() => body,
            Ok(Capped::Cut(_)) => {
                return Err(Failure {
                    transient: false,
                    message: format!(
                        "the answer is longer than http.max_response_bytes = {} bytes",
                        self.policy.max_response_bytes
                    ),
                    retry_after: None,
                });
            }
            Err(e) => return Err(transport(e, "reading the answer failed")),
        };
        if status.is_success() {
            return Ok(body);
        }
        let transient = status == StatusCode::REQUEST_TIMEOUT
            || status == StatusCode::TOO_MANY_REQUESTS
            || status.is_server_error();
        Err(Failure {
            transient,
            message: redact(format!("HTTP {status}: {:?}", excerpt(&body))),
            retry_after,
        })
    }
}

/// A body read up to a cap.
enum Capped {
    /// All of it.
    Whole(Vec<u8>),
    /// Its first `cap` bytes: there was more (or its `Content-Length` said there would be).
    Cut(Vec<u8>),
}

/// The body of `response`, read chunk by chunk and never beyond `cap` bytes: a body announced
/// or found to be longer is [`Capped::Cut`] at the cap without reading the rest.
async fn read_capped(mut response: reqwest::Response, cap: u64) -> Result<Capped, reqwest::Error> {
    let announced = response.content_length();
    if announced.is_some_and(|n| n > cap) {
        return Ok(Capped::Cut(Vec::new()));
    }
    let initial = announced.unwrap_or(0).min(cap).min(INITIAL_BODY_CAPACITY);
    let mut body = Vec::with_capacity(usize::try_from(initial).unwrap_or(0));
    let cap = usize::try_from(cap).unwrap_or(usize::MAX);
    while let Some(chunk) = response.chunk().await? {
        let room = cap - body.len();
        if chunk.len() > room {
            body.extend_from_slice(&chunk[..room]);
            return Ok(Capped::Cut(body));
        }
        body.extend_from_slice(&chunk);
    }
    Ok(Capped::Whole(body))
}

/// An error and its sources, `: `-separated.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let s_text = s.to_string();
        if !text.contains(&s_text) {
            text.push_str(": ");
            text.push_str(&s_text);
        }
        source = s.source();
    }
    text
}

/// What a server said in an error body: `error.message` of an OpenAI-style error, `detail` of
/// a FastAPI one, else the text, whitespace collapsed, at most [`EXCERPT_CHARS`].
pub(crate) fn excerpt(body: &[u8]) -> String {
    let text = String::from_utf8_lossy(body);
    let from_json = serde_json::from_str::<serde_json::Value>(&text).ok().and_then(|v| {
        let message =
            v.pointer("/error/message").or_else(|| v.get("detail")).or_else(|| v.get("error"))?;
        Some(match message {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        })
    });
    let text = from_json.unwrap_or_else(|| text.into_owned());
    let collapsed = text.split_whitespace().collect::<Vec<_>>().join(" ");
    if collapsed.chars().count() > EXCERPT_CHARS {
        let cut: String = collapsed.chars().take(EXCERPT_CHARS).collect();
        format!("{cut}…")
    } else {
        collapsed
    }
}

#[cfg(test)]
mod tests {
    use super::excerpt;

    #[test]
    fn excerpts_prefer_the_error_message() {
        let body = br#"{"error": {"message": "The model `x` does not exist", "type": "invalid"}}"#;
        assert_eq!(excerpt(body), "The model `x` does not exist");
        assert_eq!(excerpt(br#"{"detail": "Not Found"}"#), "Not Found");
        assert_eq!(excerpt(b"<html>\n  Bad   Gateway</html>"), "<html> Bad Gateway</html>");
        assert!(excerpt(&[b'a'; 1000]).chars().count() <= 301);
    }
}
