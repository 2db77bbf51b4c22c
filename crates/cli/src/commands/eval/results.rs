//! `episodes.jsonl` (one line per finished episode, appended and flushed) and `summary.json`
//! (computed from all lines in episode order, so that it does not depend on scheduling).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, bail};
use rememnav_agent::{EpisodeEnd, EpisodeStats};
use rememnav_sim::{AggregateMetrics, EpisodeMetrics, aggregate_by};
use serde::{Deserialize, Serialize};

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum StopReason {
    /// STOP within the success distance.
    Success,
    /// STOP elsewhere.
    FalsePositiveStop,
    /// The step limit without STOP.
    Timeout,
    /// The step limit without STOP, and the last [`super::runner::STUCK_WINDOW_STEPS`] steps
    /// moved less than [`super::runner::STUCK_DISTANCE_M`] in all.
    Stuck,
    /// The episode could not run (see `error`).
    Error,
}

impl StopReason {
    pub(super) const ALL: [StopReason; 5] = [
        StopReason::Success,
        StopReason::FalsePositiveStop,
        StopReason::Timeout,
        StopReason::Stuck,
        StopReason::Error,
    ];

    pub(super) fn as_str(self) -> &'static str {
        match self {
            StopReason::Success => "success",
            StopReason::FalsePositiveStop => "false_positive_stop",
            StopReason::Timeout => "timeout",
            StopReason::Stuck => "stuck",
            StopReason::Error => "error",
        }
    }
}

/// The category of an episode that could not run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum ErrorKind {
    /// A backend server failed after the retries its policy allows (timeouts, 5xx, 429,
    /// connection refused): an infrastructure failure, not a navigation result. Resuming the run
    /// runs the episode again.
    BackendTransient,
    /// A backend refused the request (unknown model, authentication, a reply off the contract).
    Backend,
    /// The decision loop failed (bad observation, memory input).
    Agent,
    /// The simulator failed.
    Environment,
    /// The episode could not be set up (scene, runtime).
    Setup,
}

impl ErrorKind {
    /// Whether a model server failed (transiently or not).
    pub(super) fn is_backend(self) -> bool {
        matches!(self, Self::BackendTransient | Self::Backend)
    }

    /// The kind of an agent error.
    pub(super) fn of(error: &rememnav_agent::AgentError) -> Self {
        use rememnav_agent::{AgentError, BackendError};
        match error {
            AgentError::Backend(e) if e.is_transient() => Self::BackendTransient,
            AgentError::Backend(
                BackendError::Transport { .. }
                | BackendError::Unsupported { .. }
                | BackendError::Unusable { .. },
            ) => Self::Backend,
            AgentError::Environment(_) => Self::Environment,
            _ => Self::Agent,
        }
    }
}

/// One line of `episodes.jsonl`. The first keys are stable (scripts depend on them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct EpisodeLine {
    pub episode_id: String,
    pub scene_id: String,
    pub object_category: String,
    pub success: bool,
    pub spl: f64,
    pub soft_spl: f64,
    /// Final geodesic distance to goal (metres); `null` when unreachable.
    pub distance_to_goal: Option<f64>,
    pub path_length: f64,
    /// Geodesic start distance from the episode file (metres).
    pub geodesic_distance: f64,
    pub steps: u32,
    pub stop_reason: StopReason,
    /// The error of an episode that could not run.
    pub error: Option<String>,
    /// Its category: `backend_transient` (a VLM/RAM server failed after its retries; resuming
    /// the run retries the episode), `backend` (the server refused: bad model, auth),
    /// `agent`, `environment` or `setup`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_kind: Option<ErrorKind>,
    /// Position in the run's episode order.
    pub index: usize,
    pub episode_seed: u64,
    pub stop_called: bool,
    /// How the agent's loop ended (`null` on error).
    pub end: Option<EpisodeEnd>,
    pub collisions: u32,
    /// The simulator's start distance (metres), which SPL uses.
    pub start_distance: Option<f64>,
    /// Counts from the step records: claims, rejections, trigger hits, corrections, fallbacks,
    /// revisits.
    pub stats: EpisodeStats,
    /// Estimated cost of the episode's VLM tokens (USD; 0 without requests; `null` when the
    /// model has no price).
    #[serde(default)]
    pub cost_usd: Option<f64>,
    /// Queries asked of the reasoner (navigate, verify, correct, select-action).
    pub reasoner_queries: u32,
    /// Tagger calls (one per step with tagging, six views each).
    pub tagger_calls: u32,
    pub goal_estimates: u32,
    /// Wall time of the episode (seconds).
    pub wall_s: f64,
    /// Per-module time summed over the steps (seconds).
    pub timings_s: BTreeMap<String, f64>,
    /// Per-module time of each decision step (milliseconds), for the latency percentiles.
    pub step_timings_ms: BTreeMap<String, Vec<f64>>,
}

impl EpisodeLine {
    fn metrics(&self) -> EpisodeMetrics {
        EpisodeMetrics {
            success: self.success,
            spl: self.spl,
            soft_spl: self.soft_spl,
            distance_to_goal: self.distance_to_goal,
            start_distance: self.start_distance,
            path_length: self.path_length,
            stop_called: self.stop_called,
        }
    }
}

/// Reads the finished lines of `path` (none if it does not exist). A last line cut short by a
/// crash is dropped and the file rewritten without it; a bad line elsewhere is an error.
pub(super) fn read_lines(path: &Path) -> anyhow::Result<Vec<EpisodeLine>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let mut lines = Vec::new();
    let mut kept = String::with_capacity(text.len());
    let mut rewrite = false;
    let parts: Vec<&str> = text.split_inclusive('\n').collect();
    for (i, part) in parts.iter().enumerate() {
        let trimmed = part.trim();
        if trimmed.is_empty() {
            continue;
        }
        match serde_json::from_str::<EpisodeLine>(trimmed) {
            Ok(line) => {
                lines.push(line);
                kept.push_str(trimmed);
                kept.push('\n');
                rewrite |= !part.ends_with('\n');
            }
            Err(_) if i + 1 == parts.len() => {
                tracing::warn!("dropping the truncated last line of {}", path.display());
                rewrite = true;
            }
            Err(e) => bail!("line {} of {} is not an episode result: {e}", i + 1, path.display()),
        }
    }
    if rewrite {
        rememnav_sim::format::write_atomically(path, kept.as_bytes())?;
    }
    Ok(lines)
}

/// Appends lines to `episodes.jsonl`, flushing each.
pub(super) struct LineWriter {
    file: std::fs::File,
}

impl LineWriter {
    pub(super) fn open(path: &Path) -> anyhow::Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        Ok(Self { file })
    }

    pub(super) fn append(&mut self, line: &EpisodeLine) -> anyhow::Result<()> {
        let mut text = serde_json::to_string(line)?;
        text.push('\n');
        self.file.write_all(text.as_bytes()).context("appending to episodes.jsonl")?;
        self.file.flush().context("flushing episodes.jsonl")?;
        Ok(())
    }
}

/// Success rate and friends over a group of episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Row {
    pub episodes: usize,
    pub sr: f64,
    pub spl: f64,
    pub soft_spl: f64,
    /// Mean final distance to goal over the episodes where it is defined (metres).
    pub dtg: Option<f64>,
    pub unreachable: usize,
}

impl From<AggregateMetrics> for Row {
    fn from(a: AggregateMetrics) -> Self {
        Self {
            episodes: a.episodes,
            sr: a.success_rate,
            spl: a.spl,
            soft_spl: a.soft_spl,
            dtg: a.distance_to_goal,
            unreachable: a.unreachable,
        }
    }
}

/// A per-category row of the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct CategoryRow {
    pub category: String,
    #[serde(flatten)]
    pub row: Row,
}

/// Mean, median and 95th percentile of one module's time per decision step (milliseconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(super) struct Latency {
    pub mean: f64,
    pub p50: f64,
    pub p95: f64,
}

/// Counts summed over the episodes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub(super) struct Totals {
    pub steps: u64,
    pub target_claims: u64,
    pub claims_rejected: u64,
    pub trigger_hits: u64,
    pub corrections: u64,
    pub corrections_changed: u64,
    pub fallbacks: u64,
    pub revisits: u64,
    pub collisions: u64,
    pub reasoner_queries: u64,
    pub tagger_calls: u64,
    /// HTTP requests to the VLM server (re-asks and retries included; 0 with the oracle).
    pub vlm_requests: u64,
    /// HTTP requests to the tagging service (one per view and attempt).
    pub tag_requests: u64,
    /// Transport retries (timeouts, connection errors, 429, 5xx).
    pub retries: u64,
    /// Re-asks after an invalid answer.
    pub reasks: u64,
    /// Queries still unusable after the re-ask (a documented fallback applied).
    pub parse_fallbacks: u64,
    /// Tokens the servers reported (`usage`).
    pub prompt_tokens: u64,
    pub completion_tokens: u64,
    /// Images sent and their pixels.
    pub images_sent: u64,
    pub image_pixels: u64,
    /// Estimated cost (USD) of the episodes' VLM tokens; `null` when an episode's is unknown.
    pub cost_usd: Option<f64>,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Summary {
    /// The protocol stamp (episode set and hash, success rule, steps, camera, backends, build).
    #[serde(default)]
    pub protocol: Option<String>,
    /// The model ids the VLM server reported answering with (empty for the oracle, or before
    /// any answer).
    #[serde(default)]
    pub served_models: Vec<String>,
    /// Episodes summarised (finished, errors included).
    pub episodes: usize,
    /// Episodes the run selected.
    pub selected: usize,
    /// Whether every selected episode has finished.
    pub complete: bool,
    pub sr: f64,
    pub spl: f64,
    pub soft_spl: f64,
    pub dtg: Option<f64>,
    pub unreachable: usize,
    pub per_category: Vec<CategoryRow>,
    /// Episodes per stop reason (every reason listed).
    pub failure_modes: BTreeMap<String, usize>,
    pub totals: Totals,
    /// Per module, per decision step (milliseconds). Wall-clock: differs between runs.
    pub latency_ms: BTreeMap<String, Latency>,
}

/// The order modules are printed in (the step's pipeline order).
pub(super) const MODULES: [&str; 11] = [
    "tagging",
    "panorama",
    "navigate",
    "verification",
    "trigger",
    "correction",
    "sampling",
    "drawing",
    "selection",
    "environment",
    "decision",
];

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    // Nearest rank.
    let rank = (p * sorted.len() as f64).ceil().max(1.0) as usize;
    sorted[rank.min(sorted.len()) - 1]
}

/// Sorts lines into episode order.
pub(super) fn sort_lines(lines: &mut [EpisodeLine]) {
    lines.sort_by(|a, b| a.index.cmp(&b.index).then_with(|| a.episode_id.cmp(&b.episode_id)));
}

/// The summary of `lines` (in any order) out of `selected` episodes.
pub(super) fn summarize(lines: &[EpisodeLine], selected: usize) -> Summary {
    let mut lines = lines.to_vec();
    sort_lines(&mut lines);
    let metrics: Vec<EpisodeMetrics> = lines.iter().map(EpisodeLine::metrics).collect();
    let all = Row::from(AggregateMetrics::of(&metrics));
    let per_category = aggregate_by(lines.iter().map(|l| &l.object_category).zip(&metrics))
        .into_iter()
        .map(|(category, a)| CategoryRow { category, row: a.into() })
        .collect();
    let mut failure_modes: BTreeMap<String, usize> =
        StopReason::ALL.iter().map(|r| (r.as_str().to_owned(), 0)).collect();
    let mut totals = Totals::default();
    let mut cost = Some(0.0);
    let mut per_module: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for l in &lines {
        *failure_modes.entry(l.stop_reason.as_str().to_owned()).or_default() += 1;
        let s = &l.stats;
        totals.steps += u64::from(s.steps);
        totals.target_claims += u64::from(s.target_claims);
        totals.claims_rejected += u64::from(s.claims_rejected);
        totals.trigger_hits += u64::from(s.trigger_hits);
        totals.corrections += u64::from(s.corrections);
        totals.corrections_changed += u64::from(s.corrections_changed);
        totals.fallbacks += u64::from(s.fallbacks);
        totals.revisits += u64::from(s.revisits);
        totals.collisions += u64::from(l.collisions);
        totals.reasoner_queries += u64::from(l.reasoner_queries);
        totals.tagger_calls += u64::from(l.tagger_calls);
        totals.vlm_requests += u64::from(s.vlm_requests);
        totals.tag_requests += u64::from(s.tag_requests);
        totals.retries += u64::from(s.retries);
        totals.reasks += u64::from(s.reasks);
        totals.parse_fallbacks += u64::from(s.parse_fallbacks);
        totals.prompt_tokens += s.prompt_tokens;
        totals.completion_tokens += s.completion_tokens;
        totals.images_sent += u64::from(s.images_sent);
        totals.image_pixels += s.image_pixels;
        cost = match (cost, l.cost_usd) {
            (Some(a), Some(b)) => Some(a + b),
            _ => None,
        };
        for (module, values) in &l.step_timings_ms {
            per_module.entry(module.clone()).or_default().extend(values);
        }
    }
    totals.cost_usd = cost;
    let latency_ms = per_module
        .into_iter()
        .map(|(module, mut v)| {
            v.sort_by(f64::total_cmp);
            let mean = if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 };
            (module, Latency { mean, p50: percentile(&v, 0.5), p95: percentile(&v, 0.95) })
        })
        .collect();
    Summary {
        protocol: None,
        served_models: Vec::new(),
        episodes: all.episodes,
        selected,
        complete: lines.len() >= selected,
        sr: all.sr,
        spl: all.spl,
        soft_spl: all.soft_spl,
        dtg: all.dtg,
        unreachable: all.unreachable,
        per_category,
        failure_modes,
        totals,
        latency_ms,
    }
}

fn dtg(d: Option<f64>) -> String {
    d.map_or_else(|| "-".to_owned(), |d| format!("{d:.2}"))
}

/// The printed table: totals, per-category rows, failure modes and latency.
pub(super) fn table(s: &Summary) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    if let Some(stamp) = &s.protocol {
        let _ = writeln!(out, "{stamp}");
    }
    if !s.served_models.is_empty() {
        let _ = writeln!(out, "served model: {}", s.served_models.join(", "));
    }
    let _ = writeln!(
        out,
        "episodes {}{}  SR {:.3}  SPL {:.3}  SoftSPL {:.3}  DTG {} m",
        s.episodes,
        if s.complete { String::new() } else { format!(" of {}", s.selected) },
        s.sr,
        s.spl,
        s.soft_spl,
        dtg(s.dtg)
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "{:<16} {:>8} {:>7} {:>7} {:>8} {:>7}",
        "category", "episodes", "SR", "SPL", "SoftSPL", "DTG m"
    );
    for c in &s.per_category {
        let _ = writeln!(
            out,
            "{:<16} {:>8} {:>7.3} {:>7.3} {:>8.3} {:>7}",
            c.category,
            c.row.episodes,
            c.row.sr,
            c.row.spl,
            c.row.soft_spl,
            dtg(c.row.dtg)
        );
    }
    let _ = writeln!(out);
    let modes: Vec<String> = StopReason::ALL
        .iter()
        .map(|r| format!("{} {}", r.as_str(), s.failure_modes.get(r.as_str()).unwrap_or(&0)))
        .collect();
    let _ = writeln!(out, "stop reasons: {}", modes.join(", "));
    let t = &s.totals;
    if t.vlm_requests + t.tag_requests > 0 {
        let _ = writeln!(
            out,
            "model calls: {} VLM requests ({} retries, {} re-asks, {} parse fallbacks), {} tagging \
             requests; tokens {} prompt + {} completion; {} images sent",
            t.vlm_requests,
            t.retries,
            t.reasks,
            t.parse_fallbacks,
            t.tag_requests,
            t.prompt_tokens,
            t.completion_tokens,
            t.images_sent
        );
        match t.cost_usd {
            Some(c) => {
                let _ = writeln!(out, "estimated cost: ${c:.4} (VLM tokens at list prices)");
            }
            None => {
                let _ = writeln!(out, "estimated cost: unknown (the model has no price; --prices)");
            }
        }
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "{:<14} {:>10} {:>10} {:>10}", "latency (ms)", "mean", "p50", "p95");
    for m in MODULES {
        if let Some(l) = s.latency_ms.get(m) {
            let _ = writeln!(out, "{:<14} {:>10.2} {:>10.2} {:>10.2}", m, l.mean, l.p50, l.p95);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 0.5), 2.0);
        assert_eq!(percentile(&v, 0.95), 4.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }
}
