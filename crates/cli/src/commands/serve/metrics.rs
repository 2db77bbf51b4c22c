//! `GET /metrics`: Prometheus text exposition (version 0.0.4) of requests, latencies, model
//! calls, errors, connections and episodes, encoded by `prometheus-client`.
//!
//! Every label takes its values from a fixed set: routes are the API's routes or `other`,
//! methods the API's methods or `other`, statuses and error codes the ones this service writes.
//! A client sending random paths or methods therefore cannot grow the exposition, and requests
//! refused by authentication are counted by one unlabelled counter, never as series.

use prometheus_client::encoding::{EncodeLabelSet, EncodeLabelValue, LabelValueEncoder};
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::Histogram;
use prometheus_client::registry::Registry;
use rememnav_agent::StepRecord;

/// Upper bounds (seconds) of the latency histograms' buckets.
const BUCKETS_S: [f64; 12] = [0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0];

/// A route of the API, or `other` for every path that matches none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum Route {
    /// `/v1/episodes`.
    Episodes,
    /// `/v1/episodes/{id}`.
    Episode,
    /// `/v1/episodes/{id}/step`.
    Step,
    /// `/healthz`.
    Healthz,
    /// `/metrics`.
    Metrics,
    /// `/openapi.json`.
    Openapi,
    /// Any other path.
    Other,
}

impl Route {
    /// Every route, in exposition order.
    pub(super) const ALL: [Route; 7] = [
        Route::Episodes,
        Route::Episode,
        Route::Step,
        Route::Healthz,
        Route::Metrics,
        Route::Openapi,
        Route::Other,
    ];

    /// The route of an axum matched path (`None`: no route matched).
    pub(super) fn of(matched: Option<&str>) -> Self {
        Route::ALL.into_iter().find(|r| matched == Some(r.as_str())).unwrap_or(Route::Other)
    }

    /// The label value: the route's pattern, or `other`.
    pub(super) fn as_str(self) -> &'static str {
        match self {
            Route::Episodes => "/v1/episodes",
            Route::Episode => "/v1/episodes/{id}",
            Route::Step => "/v1/episodes/{id}/step",
            Route::Healthz => "/healthz",
            Route::Metrics => "/metrics",
            Route::Openapi => "/openapi.json",
            Route::Other => "other",
        }
    }
}

impl EncodeLabelValue for Route {
    fn encode(&self, encoder: &mut LabelValueEncoder<'_>) -> Result<(), std::fmt::Error> {
        std::fmt::Write::write_str(encoder, self.as_str())
    }
}

/// A request method the API uses, or `other`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum MethodLabel {
    /// `GET`.
    Get,
    /// `HEAD` (axum answers it with the `GET` handler).
    Head,
    /// `POST`.
    Post,
    /// `DELETE`.
    Delete,
    /// Any other method.
    Other,
}

impl MethodLabel {
    /// The label of `method`.
    pub(super) fn of(method: &axum::http::Method) -> Self {
        match *method {
            axum::http::Method::GET => MethodLabel::Get,
            axum::http::Method::HEAD => MethodLabel::Head,
            axum::http::Method::POST => MethodLabel::Post,
            axum::http::Method::DELETE => MethodLabel::Delete,
            _ => MethodLabel::Other,
        }
    }

    fn as_str(self) -> &'static str {
        match self {
            MethodLabel::Get => "GET",
            MethodLabel::Head => "HEAD",
            MethodLabel::Post => "POST",
            MethodLabel::Delete => "DELETE",
            MethodLabel::Other => "other",
        }
    }
}

impl EncodeLabelValue for MethodLabel {
    fn encode(&self, encoder: &mut LabelValueEncoder<'_>) -> Result<(), std::fmt::Error> {
        std::fmt::Write::write_str(encoder, self.as_str())
    }
}

/// Why the service closed a connection itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum CloseReason {
    /// A request's headers did not arrive within `--header-timeout-s`.
    HeaderTimeout,
    /// No request for `--connection-idle-timeout-s`.
    IdleTimeout,
    /// The process is stopping.
    Shutdown,
}

impl EncodeLabelValue for CloseReason {
    fn encode(&self, encoder: &mut LabelValueEncoder<'_>) -> Result<(), std::fmt::Error> {
        std::fmt::Write::write_str(
            encoder,
            match self {
                CloseReason::HeaderTimeout => "header_timeout",
                CloseReason::IdleTimeout => "idle_timeout",
                CloseReason::Shutdown => "shutdown",
            },
        )
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct RequestLabels {
    route: Route,
    method: MethodLabel,
    status: u16,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct RouteLabels {
    route: Route,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct CodeLabels {
    code: &'static str,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
struct CloseLabels {
    reason: CloseReason,
}

type HistogramFamily<L> = Family<L, Histogram, fn() -> Histogram>;

fn histogram() -> Histogram {
    Histogram::new(BUCKETS_S)
}

/// The gauges read at each scrape.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Gauges {
    /// Episodes alive.
    pub live_episodes: usize,
    /// Bytes of free buffers in the pools.
    pub pooled_bytes: usize,
    /// Connections open.
    pub open_connections: usize,
    /// Bytes of the decoding budget reserved by steps in flight.
    pub decode_reserved_bytes: usize,
    /// Bytes of the body budget held by request bodies in memory.
    pub body_held_bytes: usize,
}

/// The service's metrics.
#[derive(Debug)]
pub(super) struct Metrics {
    registry: Registry,
    requests: Family<RequestLabels, Counter>,
    latency: HistogramFamily<RouteLabels>,
    unauthorized: Counter,
    step: Histogram,
    decode: Histogram,
    errors: Family<CodeLabels, Counter>,
    vlm_requests: Counter,
    tag_requests: Counter,
    retries: Counter,
    reasks: Counter,
    prompt_tokens: Counter,
    completion_tokens: Counter,
    steps: Counter,
    episodes_created: Counter,
    episodes_expired: Counter,
    connections_refused: Counter,
    connections_closed: Family<CloseLabels, Counter>,
    accept_errors: Counter,
    live_episodes: Gauge,
    pooled_bytes: Gauge,
    open_connections: Gauge,
    decode_reserved: Gauge,
    body_held: Gauge,
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

/// A gauge value from a count (saturating: a gauge is an `i64`).
fn gauge_value(n: usize) -> i64 {
    i64::try_from(n).unwrap_or(i64::MAX)
}

impl Metrics {
    /// Every metric registered, none observed yet.
    #[allow(clippy::too_many_lines, reason = "one registration per metric, in exposition order")]
    pub(super) fn new() -> Self {
        let mut registry = Registry::default();
        let requests = Family::default();
        let latency: HistogramFamily<RouteLabels> = Family::new_with_constructor(histogram);
        let (step, decode) = (histogram(), histogram());
        let errors = Family::default();
        let connections_closed = Family::default();
        let [
            unauthorized,
            vlm_requests,
            tag_requests,
            retries,
            reasks,
            prompt_tokens,
            completion_tokens,
            steps,
            episodes_created,
            episodes_expired,
            connections_refused,
            accept_errors,
        ]: [Counter; 12] = Default::default();
        let (live_episodes, pooled_bytes, open_connections, decode_reserved, body_held) = (
            Gauge::default(),
            Gauge::default(),
            Gauge::default(),
            Gauge::default(),
            Gauge::default(),
        );
        registry.register(
            "rememnav_http_requests",
            "HTTP requests by route, method and status",
            requests.clone(),
        );
        registry.register(
            "rememnav_http_request_duration_seconds",
            "Request latency by route",
            latency.clone(),
        );
        registry.register(
            "rememnav_http_unauthorized_requests",
            "Requests refused for a missing or wrong bearer token",
            unauthorized.clone(),
        );
        registry.register(
            "rememnav_step_duration_seconds",
            "The agent's decision step, model time included",
            step.clone(),
        );
        registry.register(
            "rememnav_step_decode_seconds",
            "Parsing and decoding a step request's images",
            decode.clone(),
        );
        registry.register("rememnav_errors", "Error answers by code", errors.clone());
        for (name, help, counter) in [
            ("rememnav_steps", "Decision steps answered", &steps),
            (
                "rememnav_vlm_requests",
                "HTTP requests to the VLM server (retries and re-asks included)",
                &vlm_requests,
            ),
            ("rememnav_tag_requests", "HTTP requests to the tagging server", &tag_requests),
            ("rememnav_model_retries", "Retried model-server requests", &retries),
            ("rememnav_vlm_reasks", "Re-asks after an invalid VLM answer", &reasks),
            ("rememnav_vlm_prompt_tokens", "Prompt tokens the VLM server reported", &prompt_tokens),
            (
                "rememnav_vlm_completion_tokens",
                "Completion tokens the VLM server reported",
                &completion_tokens,
            ),
            ("rememnav_episodes_created", "Episodes created", &episodes_created),
            (
                "rememnav_episodes_expired",
                "Episodes dropped after the idle timeout",
                &episodes_expired,
            ),
            (
                "rememnav_connections_refused",
                "Connections closed at once because --max-connections were open",
                &connections_refused,
            ),
            (
                "rememnav_accept_errors",
                "Failed accepts (out of file descriptors, say), each followed by a back-off",
                &accept_errors,
            ),
        ] {
            registry.register(name, help, counter.clone());
        }
        registry.register(
            "rememnav_connections_closed",
            "Connections the service closed itself, by reason",
            connections_closed.clone(),
        );
        for (name, help, gauge) in [
            ("rememnav_live_episodes", "Episodes alive now", &live_episodes),
            (
                "rememnav_buffer_pool_bytes",
                "Free buffers kept for the next steps (--buffer-pool-mib)",
                &pooled_bytes,
            ),
            ("rememnav_open_connections", "Connections open now", &open_connections),
            (
                "rememnav_decode_reserved_bytes",
                "Decoding memory reserved by steps in flight (--decode-budget-mib)",
                &decode_reserved,
            ),
            (
                "rememnav_body_held_bytes",
                "Request bodies in memory (--body-budget-mib)",
                &body_held,
            ),
        ] {
            registry.register(name, help, gauge.clone());
        }
        Self {
            registry,
            requests,
            latency,
            unauthorized,
            step,
            decode,
            errors,
            vlm_requests,
            tag_requests,
            retries,
            reasks,
            prompt_tokens,
            completion_tokens,
            steps,
            episodes_created,
            episodes_expired,
            connections_refused,
            connections_closed,
            accept_errors,
            live_episodes,
            pooled_bytes,
            open_connections,
            decode_reserved,
            body_held,
        }
    }

    /// A finished request.
    pub(super) fn request(&self, route: Route, method: MethodLabel, status: u16, seconds: f64) {
        self.requests.get_or_create(&RequestLabels { route, method, status }).inc();
        self.latency.get_or_create(&RouteLabels { route }).observe(seconds);
    }

    /// A request refused by authentication (no series: one counter).
    pub(super) fn unauthorized(&self) {
        self.unauthorized.inc();
    }

    /// An error answer with `code` (one of the service's own codes).
    pub(super) fn error(&self, code: &'static str) {
        self.errors.get_or_create(&CodeLabels { code }).inc();
    }

    /// A step that ran: its times and what its queries cost.
    pub(super) fn step(&self, record: &StepRecord, decode_s: f64) {
        self.steps.inc();
        self.step.observe(record.timings.decision_s);
        self.decode.observe(decode_s);
        for (_, usage) in record.query_usages() {
            self.vlm_requests.inc_by(u64::from(usage.requests));
            self.retries.inc_by(u64::from(usage.retries));
            self.reasks.inc_by(u64::from(usage.reasks));
            self.prompt_tokens.inc_by(usage.prompt_tokens);
            self.completion_tokens.inc_by(usage.completion_tokens);
        }
        if let Some(usage) = &record.tag_usage {
            self.tag_requests.inc_by(u64::from(usage.requests));
            self.retries.inc_by(u64::from(usage.retries));
        }
    }

    /// An episode created.
    pub(super) fn created(&self) {
        self.episodes_created.inc();
    }

    /// Episodes dropped for idleness.
    pub(super) fn expired(&self, n: u64) {
        self.episodes_expired.inc_by(n);
    }

    /// A connection refused at the connection cap.
    pub(super) fn connection_refused(&self) {
        self.connections_refused.inc();
    }

    /// A connection the service closed itself.
    pub(super) fn connection_closed(&self, reason: CloseReason) {
        self.connections_closed.get_or_create(&CloseLabels { reason }).inc();
    }

    /// A failed accept.
    pub(super) fn accept_error(&self) {
        self.accept_errors.inc();
    }

    /// The exposition text, with the gauges as of now.
    pub(super) fn render(&self, gauges: Gauges) -> String {
        self.live_episodes.set(gauge_value(gauges.live_episodes));
        self.pooled_bytes.set(gauge_value(gauges.pooled_bytes));
        self.open_connections.set(gauge_value(gauges.open_connections));
        self.decode_reserved.set(gauge_value(gauges.decode_reserved_bytes));
        self.body_held.set(gauge_value(gauges.body_held_bytes));
        let mut out = String::with_capacity(8192);
        if let Err(e) =
            prometheus_client::encoding::prometheus_text::encode(&mut out, &self.registry)
        {
            // Writing to a String does not fail; should the encoder, the scrape says so.
            out = format!("# encoding the metrics failed: {e}\n");
        }
        out
    }
}

/// The exposition's content type.
pub(super) const CONTENT_TYPE: &str = prometheus_client::encoding::prometheus_text::CONTENT_TYPE;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_buckets_are_cumulative() {
        let m = Metrics::new();
        for s in [0.001, 0.02, 0.02, 7.0, 100.0] {
            m.request(Route::Episodes, MethodLabel::Post, 201, s);
        }
        let out = m.render(Gauges::default());
        let name = "rememnav_http_request_duration_seconds";
        assert!(
            out.contains(&format!("{name}_bucket{{route=\"/v1/episodes\",le=\"0.005\"}} 1\n")),
            "{out}"
        );
        assert!(
            out.contains(&format!("{name}_bucket{{route=\"/v1/episodes\",le=\"0.025\"}} 3\n")),
            "{out}"
        );
        assert!(
            out.contains(&format!("{name}_bucket{{route=\"/v1/episodes\",le=\"10\"}} 4\n")),
            "{out}"
        );
        assert!(
            out.contains(&format!("{name}_bucket{{route=\"/v1/episodes\",le=\"+Inf\"}} 5\n")),
            "{out}"
        );
        assert!(out.contains(&format!("{name}_count{{route=\"/v1/episodes\"}} 5\n")), "{out}");
        assert!(out.contains(&format!("{name}_sum{{route=\"/v1/episodes\"}} 107.041\n")), "{out}");
    }

    #[test]
    fn requests_errors_and_gauges_are_exposed_under_the_existing_names() {
        let m = Metrics::new();
        m.request(Route::Episodes, MethodLabel::Post, 201, 0.002);
        m.request(Route::Episodes, MethodLabel::Post, 201, 0.004);
        m.request(Route::of(Some("/nope")), MethodLabel::of(&axum::http::Method::PATCH), 404, 0.0);
        m.error("unknown_episode");
        m.unauthorized();
        m.connection_closed(CloseReason::HeaderTimeout);
        let text = m.render(Gauges {
            live_episodes: 3,
            pooled_bytes: 4096,
            open_connections: 2,
            decode_reserved_bytes: 7,
            body_held_bytes: 9,
        });
        for line in [
            "rememnav_http_requests_total{route=\"/v1/episodes\",method=\"POST\",status=\"201\"} 2\n",
            "rememnav_http_requests_total{route=\"other\",method=\"other\",status=\"404\"} 1\n",
            "rememnav_errors_total{code=\"unknown_episode\"} 1\n",
            "rememnav_http_unauthorized_requests_total 1\n",
            "rememnav_connections_closed_total{reason=\"header_timeout\"} 1\n",
            "rememnav_steps_total 0\n",
            "rememnav_live_episodes 3\n",
            "rememnav_buffer_pool_bytes 4096\n",
            "rememnav_open_connections 2\n",
            "rememnav_decode_reserved_bytes 7\n",
            "rememnav_body_held_bytes 9\n",
        ] {
            assert!(text.contains(line), "{line:?} missing from:\n{text}");
        }
    }

    #[test]
    fn routes_come_from_the_fixed_set() {
        assert_eq!(Route::of(Some("/v1/episodes/{id}/step")), Route::Step);
        assert_eq!(Route::of(Some("/v1/episodes/x/step")), Route::Other);
        assert_eq!(Route::of(None), Route::Other);
        assert_eq!(MethodLabel::of(&axum::http::Method::OPTIONS), MethodLabel::Other);
    }
}
