//! `GET /metrics`: Prometheus text exposition (version 0.0.4) of requests, latencies, model
//! calls, errors and episodes.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Mutex;

use rememnav_agent::StepRecord;

/// Upper bounds (seconds) of the latency histograms' buckets.
const BUCKETS_S: [f64; 12] = [0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0];

/// A cumulative histogram.
#[derive(Debug, Default, Clone)]
struct Histogram {
    counts: [u64; BUCKETS_S.len()],
    count: u64,
    sum_s: f64,
}

impl Histogram {
    fn observe(&mut self, seconds: f64) {
        for (count, bound) in self.counts.iter_mut().zip(BUCKETS_S) {
            if seconds <= bound {
                *count += 1;
            }
        }
        self.count += 1;
        self.sum_s += seconds;
    }

    fn write(&self, out: &mut String, name: &str, labels: &str) {
        let sep = if labels.is_empty() { "" } else { "," };
        for (count, bound) in self.counts.iter().zip(BUCKETS_S) {
            let _ = writeln!(out, "{name}_bucket{{{labels}{sep}le=\"{bound}\"}} {count}");
        }
        let _ = writeln!(out, "{name}_bucket{{{labels}{sep}le=\"+Inf\"}} {}", self.count);
        let braces = if labels.is_empty() { String::new() } else { format!("{{{labels}}}") };
        let _ = writeln!(out, "{name}_sum{braces} {}", self.sum_s);
        let _ = writeln!(out, "{name}_count{braces} {}", self.count);
    }
}

#[derive(Debug, Default)]
struct Inner {
    /// (route, method, status) → count.
    requests: BTreeMap<(String, String, u16), u64>,
    /// route → latency.
    latency: BTreeMap<String, Histogram>,
    /// Decision step time (model time included).
    step: Histogram,
    /// Request decoding time of steps.
    decode: Histogram,
    /// error code → count.
    errors: BTreeMap<String, u64>,
    vlm_requests: u64,
    tag_requests: u64,
    retries: u64,
    reasks: u64,
    prompt_tokens: u64,
    completion_tokens: u64,
    steps: u64,
    episodes_created: u64,
    episodes_expired: u64,
}

/// The service's counters, behind one lock (updates are a few additions per request).
#[derive(Debug, Default)]
pub(super) struct Metrics {
    inner: Mutex<Inner>,
}

impl Metrics {
    fn with(&self, f: impl FnOnce(&mut Inner)) {
        let mut guard = self.inner.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        f(&mut guard);
    }

    /// A finished request.
    pub(super) fn request(&self, route: &str, method: &str, status: u16, seconds: f64) {
        self.with(|m| {
            *m.requests.entry((route.to_owned(), method.to_owned(), status)).or_default() += 1;
            m.latency.entry(route.to_owned()).or_default().observe(seconds);
        });
    }

    /// An error answer with `code`.
    pub(super) fn error(&self, code: &str) {
        self.with(|m| *m.errors.entry(code.to_owned()).or_default() += 1);
    }

    /// A step that ran: its times and what its queries cost.
    pub(super) fn step(&self, record: &StepRecord, decode_s: f64) {
        self.with(|m| {
            m.steps += 1;
            m.step.observe(record.timings.decision_s);
            m.decode.observe(decode_s);
            for (_, usage) in record.query_usages() {
                m.vlm_requests += u64::from(usage.requests);
                m.retries += u64::from(usage.retries);
                m.reasks += u64::from(usage.reasks);
                m.prompt_tokens += usage.prompt_tokens;
                m.completion_tokens += usage.completion_tokens;
            }
            if let Some(usage) = &record.tag_usage {
                m.tag_requests += u64::from(usage.requests);
                m.retries += u64::from(usage.retries);
            }
        });
    }

    /// An episode created.
    pub(super) fn created(&self) {
        self.with(|m| m.episodes_created += 1);
    }

    /// Episodes dropped for idleness.
    pub(super) fn expired(&self, n: u64) {
        self.with(|m| m.episodes_expired += n);
    }

    /// The exposition text, with the live-episode and buffer-pool gauges.
    pub(super) fn render(&self, live_episodes: usize, pooled_bytes: usize) -> String {
        let mut out = String::with_capacity(4096);
        self.with(|m| {
            out.push_str("# HELP rememnav_http_requests_total HTTP requests by route, method and status.\n");
            out.push_str("# TYPE rememnav_http_requests_total counter\n");
            for ((route, method, status), n) in &m.requests {
                let _ = writeln!(
                    out,
                    "rememnav_http_requests_total{{route=\"{route}\",method=\"{method}\",status=\"{status}\"}} {n}"
                );
            }
            out.push_str("# HELP rememnav_http_request_duration_seconds Request latency by route.\n");
            out.push_str("# TYPE rememnav_http_request_duration_seconds histogram\n");
            for (route, h) in &m.latency {
                h.write(&mut out, "rememnav_http_request_duration_seconds", &format!("route=\"{route}\""));
            }
            out.push_str("# HELP rememnav_step_duration_seconds The agent's decision step, model time included.\n");
            out.push_str("# TYPE rememnav_step_duration_seconds histogram\n");
            m.step.write(&mut out, "rememnav_step_duration_seconds", "");
            out.push_str("# HELP rememnav_step_decode_seconds Parsing and decoding a step request's images.\n");
            out.push_str("# TYPE rememnav_step_decode_seconds histogram\n");
            m.decode.write(&mut out, "rememnav_step_decode_seconds", "");
            out.push_str("# HELP rememnav_errors_total Error answers by code.\n");
            out.push_str("# TYPE rememnav_errors_total counter\n");
            for (code, n) in &m.errors {
                let _ = writeln!(out, "rememnav_errors_total{{code=\"{code}\"}} {n}");
            }
            let counters = [
                ("rememnav_steps_total", "Decision steps answered.", m.steps),
                ("rememnav_vlm_requests_total", "HTTP requests to the VLM server (retries and re-asks included).", m.vlm_requests),
                ("rememnav_tag_requests_total", "HTTP requests to the tagging server.", m.tag_requests),
                ("rememnav_model_retries_total", "Retried model-server requests.", m.retries),
                ("rememnav_vlm_reasks_total", "Re-asks after an invalid VLM answer.", m.reasks),
                ("rememnav_vlm_prompt_tokens_total", "Prompt tokens the VLM server reported.", m.prompt_tokens),
                ("rememnav_vlm_completion_tokens_total", "Completion tokens the VLM server reported.", m.completion_tokens),
                ("rememnav_episodes_created_total", "Episodes created.", m.episodes_created),
                ("rememnav_episodes_expired_total", "Episodes dropped after the idle timeout.", m.episodes_expired),
            ];
            for (name, help, value) in counters {
                let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} counter\n{name} {value}");
            }
        });
        let _ = writeln!(
            out,
            "# HELP rememnav_live_episodes Episodes alive now.\n# TYPE rememnav_live_episodes gauge\nrememnav_live_episodes {live_episodes}"
        );
        let _ = writeln!(
            out,
            "# HELP rememnav_buffer_pool_bytes Free buffers kept for the next steps (--buffer-pool-mib).\n# TYPE rememnav_buffer_pool_bytes gauge\nrememnav_buffer_pool_bytes {pooled_bytes}"
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_buckets_are_cumulative() {
        let mut h = Histogram::default();
        for s in [0.001, 0.02, 0.02, 7.0, 100.0] {
            h.observe(s);
        }
        let mut out = String::new();
        h.write(&mut out, "x", "route=\"/a\"");
        assert!(out.contains("x_bucket{route=\"/a\",le=\"0.005\"} 1\n"), "{out}");
        assert!(out.contains("x_bucket{route=\"/a\",le=\"0.025\"} 3\n"), "{out}");
        assert!(out.contains("x_bucket{route=\"/a\",le=\"10\"} 4\n"), "{out}");
        assert!(out.contains("x_bucket{route=\"/a\",le=\"+Inf\"} 5\n"), "{out}");
        assert!(out.contains("x_count{route=\"/a\"} 5\n"), "{out}");
        assert!(out.contains("x_sum{route=\"/a\"} 107.041\n"), "{out}");
    }

    #[test]
    fn requests_and_the_gauge_are_exposed() {
        let m = Metrics::default();
        m.request("/v1/episodes", "POST", 201, 0.002);
        m.request("/v1/episodes", "POST", 201, 0.004);
        m.error("unknown_episode");
        let text = m.render(3, 4096);
        assert!(
            text.contains("rememnav_http_requests_total{route=\"/v1/episodes\",method=\"POST\",status=\"201\"} 2\n"),
            "{text}"
        );
        assert!(text.contains("rememnav_errors_total{code=\"unknown_episode\"} 1\n"), "{text}");
        assert!(text.contains("rememnav_live_episodes 3\n"), "{text}");
        assert!(text.contains("rememnav_buffer_pool_bytes 4096\n"), "{text}");
    }
}
