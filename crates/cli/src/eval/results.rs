//! `episodes.jsonl` (one line per finished episode, appended and flushed) and `summary.json`
//! (computed from all lines in episode order, so that it does not depend on scheduling).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, bail};
use rememnav_agent::{EpisodeEnd, EpisodeStats};
use rememnav_sim::{AggregateMetrics, EpisodeMetrics};
use serde::{Deserialize, Serialize};

use rememnav_geometry::percentile_sorted;

use super::stats::{self, Interval};

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// STOP within the success distance.
    Success,
    /// STOP elsewhere.
    FalsePositiveStop,
    /// The step limit without STOP.
    Timeout,
    /// The step limit without STOP, and the last [`super::STUCK_WINDOW_STEPS`] steps moved
    /// less than [`super::STUCK_DISTANCE_M`] in all.
    Stuck,
    /// The episode could not run (see `error`).
    Error,
    /// A budget (`--max-requests`, `--max-usd`) refused one of its requests: the episode was
    /// cut short, is not scored, and runs again on resume.
    Budget,
}

impl StopReason {
    /// The reasons of scored episodes (a budget's cut is not scored).
    pub(crate) const ALL: [StopReason; 5] = [
        StopReason::Success,
        StopReason::FalsePositiveStop,
        StopReason::Timeout,
        StopReason::Stuck,
        StopReason::Error,
    ];

    pub(crate) fn as_str(self) -> &'static str {
        match self {
            StopReason::Success => "success",
            StopReason::FalsePositiveStop => "false_positive_stop",
            StopReason::Timeout => "timeout",
            StopReason::Stuck => "stuck",
            StopReason::Error => "error",
            StopReason::Budget => "budget",
        }
    }
}

/// The category of an episode that could not run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorKind {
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
    /// A budget refused a request (not a failure of the episode: it runs again on resume).
    Budget,
    /// A bug: the episode panicked (the message is in `error`); the run went on without it.
    Internal,
}

impl ErrorKind {
    /// Whether a model server failed (transiently or not).
    pub(crate) fn is_backend(self) -> bool {
        matches!(self, Self::BackendTransient | Self::Backend)
    }

    /// The kind of an agent error.
    pub(crate) fn of(error: &rememnav_agent::AgentError) -> Self {
        use rememnav_agent::{AgentError, BackendError};
        match error {
            AgentError::Backend(BackendError::Budget { .. }) => Self::Budget,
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
pub struct EpisodeLine {
    /// The episode's id in the episode set.
    pub episode_id: String,
    /// The scene it runs in.
    pub scene_id: String,
    /// The target category.
    pub object_category: String,
    /// Whether the agent called STOP within the success distance (geodesic) of a view point of a target.
    pub success: bool,
    /// Success weighted by path length.
    pub spl: f64,
    /// Soft SPL (progress towards the goal weighted by path length).
    pub soft_spl: f64,
    /// Final geodesic distance to goal (metres); `null` when unreachable.
    pub distance_to_goal: Option<f64>,
    /// Length of the path the agent moved (metres).
    pub path_length: f64,
    /// Geodesic start distance from the episode file (metres).
    pub geodesic_distance: f64,
    /// Decision steps taken.
    pub steps: u32,
    /// Why the episode ended.
    pub stop_reason: StopReason,
    /// The error of an episode that could not run.
    pub error: Option<String>,
    /// Its category: `backend_transient` (a VLM/RAM server failed after its retries; resuming
    /// the run retries the episode), `backend` (the server refused: bad model, auth),
    /// `agent`, `environment`, `setup`, `budget` (cut short by `--max-requests`/`--max-usd`)
    /// or `internal` (a panic). Every episode whose latest line is an error runs again on resume.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_kind: Option<ErrorKind>,
    /// Position in the run's episode order.
    pub index: usize,
    /// The episode's seed (a function of the run seed and the episode id).
    pub episode_seed: u64,
    /// Whether the agent called STOP.
    pub stop_called: bool,
    /// How the agent's loop ended (`null` on error).
    pub end: Option<EpisodeEnd>,
    /// Moves that ended at an obstacle.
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
    /// Goal estimates pushed to the goal buffer.
    pub goal_estimates: u32,
    /// Wall time of the episode (seconds).
    pub wall_s: f64,
    /// Per-module time summed over the steps (seconds).
    pub timings_s: BTreeMap<String, f64>,
    /// Per-module time of each decision step (milliseconds), for the latency percentiles.
    pub step_timings_ms: BTreeMap<String, Vec<f64>>,
}

impl EpisodeLine {
    /// The line's metrics, as the simulator's aggregates take them.
    pub(crate) fn metrics(&self) -> EpisodeMetrics {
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

/// The longest line `episodes.jsonl` may hold (bytes): far above any episode's line (its
/// per-step timings at the step limit), and a bound on what one hostile line can allocate.
pub(crate) const MAX_LINE_BYTES: usize = 64 << 20;

/// A line of `episodes.jsonl` that is complete (newline-terminated and followed by more lines)
/// but not an episode result.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct BadLine {
    /// 1-based.
    pub line: usize,
    /// What is wrong with it.
    pub problem: String,
}

impl std::fmt::Display for BadLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {} is not an episode result: {}", self.line, self.problem)
    }
}

/// The episode results in the bytes of an `episodes.jsonl`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ParsedLines {
    /// The results, in file order.
    pub lines: Vec<EpisodeLine>,
    /// Bytes of the file up to and including the last kept line: what remains once a cut last
    /// line is dropped.
    pub kept_bytes: u64,
    /// The 1-based number of the last line when it was dropped: cut short by a crash (no
    /// newline, e.g. inside a multi-byte character) or not a result.
    pub dropped_line: Option<usize>,
}

fn parse_line(bytes: &[u8]) -> Result<EpisodeLine, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 ({e})"))?;
    serde_json::from_str(text).map_err(|e| e.to_string())
}

/// Reads `episodes.jsonl` from `reader` as a resume does. Lines are appended whole, so only the
/// last line can be damaged by a crash: a last line without its newline, or one that is not a
/// result, is dropped (and counted in [`ParsedLines::dropped_line`]); a bad line followed by
/// another line is the [`BadLine`] error, never skipped. Blank lines are ignored.
///
/// # Errors
/// [`BadLine`] for a bad line before the last one, or a line longer than [`MAX_LINE_BYTES`].
pub(crate) fn parse_lines(
    mut reader: impl std::io::BufRead,
) -> std::io::Result<Result<ParsedLines, BadLine>> {
    use std::io::{BufRead as _, Read as _};
    let mut parsed = ParsedLines { lines: Vec::new(), kept_bytes: 0, dropped_line: None };
    // A bad line is an error only once another line follows it: (number, start, problem).
    let mut pending: Option<(usize, u64, String)> = None;
    let mut offset = 0u64;
    let mut buf = Vec::new();
    for number in 1usize.. {
        buf.clear();
        let limit = MAX_LINE_BYTES as u64 + 1;
        let read = (&mut reader).take(limit).read_until(b'\n', &mut buf)?;
        if read == 0 {
            break;
        }
        let start = offset;
        offset = offset.saturating_add(read as u64);
        let terminated = buf.last() == Some(&b'\n');
        if !terminated && buf.len() > MAX_LINE_BYTES {
            return Ok(Err(BadLine {
                line: number,
                problem: format!("longer than {MAX_LINE_BYTES} bytes"),
            }));
        }
        if buf.iter().all(u8::is_ascii_whitespace) {
            if terminated && pending.is_none() {
                parsed.kept_bytes = offset;
            }
            continue;
        }
        if let Some((line, _, problem)) = pending.take() {
            return Ok(Err(BadLine { line, problem }));
        }
        if !terminated {
            parsed.dropped_line = Some(number);
            return Ok(Ok(parsed));
        }
        match parse_line(&buf[..buf.len() - 1]) {
            Ok(line) => {
                parsed.lines.push(line);
                parsed.kept_bytes = offset;
            }
            Err(problem) => pending = Some((number, start, problem)),
        }
    }
    if let Some((line, start, _)) = pending {
        parsed.dropped_line = Some(line);
        parsed.kept_bytes = start;
    }
    Ok(Ok(parsed))
}

fn open_lines(path: &Path, write: bool) -> anyhow::Result<Option<std::fs::File>> {
    match std::fs::OpenOptions::new().read(true).write(write).open(path) {
        Ok(f) => Ok(Some(f)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
    }
}

fn parse_file(path: &Path, file: &std::fs::File) -> anyhow::Result<ParsedLines> {
    let parsed = parse_lines(std::io::BufReader::new(file))
        .with_context(|| format!("reading {}", path.display()))?;
    parsed.map_err(|bad| anyhow::anyhow!("{bad}: {}", path.display()))
}

/// Reads the finished lines of `path` (none if it does not exist) without changing the file: a
/// damaged last line is left out (see [`parse_lines`]). For directories another run may own
/// (`--estimate-from`, the shards of a merge).
pub(crate) fn read_lines(path: &Path) -> anyhow::Result<Vec<EpisodeLine>> {
    let Some(file) = open_lines(path, false)? else { return Ok(Vec::new()) };
    Ok(parse_file(path, &file)?.lines)
}

/// Reads the finished lines of the run's own `path` (none if it does not exist) for a resume: a
/// damaged last line is cut off the file (truncated back to the last complete line), so that
/// its episode runs again and new lines start on a line of their own. The caller holds the run
/// directory's lock.
pub(crate) fn resume_lines(path: &Path) -> anyhow::Result<Vec<EpisodeLine>> {
    let Some(file) = open_lines(path, true)? else { return Ok(Vec::new()) };
    let parsed = parse_file(path, &file)?;
    if let Some(line) = parsed.dropped_line {
        tracing::warn!(
            "dropping line {line} of {}, cut short by a crash or not a result; its episode runs \
             again",
            path.display()
        );
        file.set_len(parsed.kept_bytes)
            .and_then(|()| file.sync_all())
            .with_context(|| format!("truncating {}", path.display()))?;
    }
    Ok(parsed.lines)
}

/// How durable each appended line is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Durability {
    /// Handed to the operating system in one write (survives the process crashing).
    Flushed,
    /// On disk before the next line (`fsync`; survives a power loss or kernel crash).
    Synced,
}

/// Appends lines to `episodes.jsonl`, each in one write. A failed append truncates the file
/// back to its last complete line and refuses every later one, so that no line is ever glued to
/// a partial one.
pub(crate) struct LineWriter {
    file: std::fs::File,
    durability: Durability,
    /// The file's length after the last complete line; `None` once an append failed.
    len: Option<u64>,
}

impl LineWriter {
    pub(crate) fn open(path: &Path, durability: Durability) -> anyhow::Result<Self> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        let len = file.metadata().with_context(|| format!("reading {}", path.display()))?.len();
        Ok(Self { file, durability, len: Some(len) })
    }

    pub(crate) fn append(&mut self, line: &EpisodeLine) -> anyhow::Result<()> {
        let Some(len) = self.len else {
            bail!("episodes.jsonl is not appended to after a failed write");
        };
        let mut text = serde_json::to_string(line)?;
        text.push('\n');
        let written = self.file.write_all(text.as_bytes()).and_then(|()| match self.durability {
            Durability::Flushed => self.file.flush(),
            Durability::Synced => self.file.sync_data(),
        });
        if let Err(e) = written {
            self.len = None;
            // Best effort: a partial line left behind is dropped by the next resume anyway.
            let _ = self.file.set_len(len);
            return Err(e).context("appending to episodes.jsonl");
        }
        self.len = Some(len + text.len() as u64);
        Ok(())
    }
}

/// Success rate and friends over a group of episodes, with 95% intervals (`null` for an empty
/// group; see `docs/evaluation.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Episodes in the group.
    pub episodes: usize,
    /// Success rate.
    pub sr: f64,
    /// Wilson score interval of `sr`.
    #[serde(default)]
    pub sr_ci95: Option<Interval>,
    /// Mean SPL.
    pub spl: f64,
    /// Seeded percentile-bootstrap interval of `spl`.
    #[serde(default)]
    pub spl_ci95: Option<Interval>,
    /// Mean Soft SPL.
    pub soft_spl: f64,
    /// Seeded percentile-bootstrap interval of `soft_spl`.
    #[serde(default)]
    pub soft_spl_ci95: Option<Interval>,
    /// Mean final distance to goal over the episodes where it is defined (metres).
    pub dtg: Option<f64>,
    /// Episodes whose final distance to goal is undefined (no path).
    pub unreachable: usize,
}

impl Row {
    /// The row of `episodes` (scored episodes, in episode order).
    pub(crate) fn of(episodes: &[&EpisodeMetrics]) -> Self {
        let a = AggregateMetrics::of(episodes.iter().copied());
        let successes = episodes.iter().filter(|m| m.success).count();
        let spl: Vec<f64> = episodes.iter().map(|m| m.spl).collect();
        let soft_spl: Vec<f64> = episodes.iter().map(|m| m.soft_spl).collect();
        let ci = stats::bootstrap_means(&[&spl, &soft_spl], stats::BOOTSTRAP_SEED);
        Self {
            episodes: a.episodes,
            sr: a.success_rate,
            sr_ci95: stats::wilson(successes, a.episodes),
            spl: a.spl,
            spl_ci95: ci[0],
            soft_spl: a.soft_spl,
            soft_spl_ci95: ci[1],
            dtg: a.distance_to_goal,
            unreachable: a.unreachable,
        }
    }
}

/// A per-category row of the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CategoryRow {
    /// The target category.
    pub category: String,
    /// Its figures.
    #[serde(flatten)]
    pub row: Row,
}

/// Mean, median and 95th percentile of one module's time per decision step (milliseconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Latency {
    /// Mean.
    pub mean: f64,
    /// Median (nearest rank).
    pub p50: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
}

/// Counts summed over the episodes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    /// Decision steps.
    pub steps: u64,
    /// Steps whose navigate answer claimed the target visible.
    pub target_claims: u64,
    /// Claims the verification rejected.
    pub claims_rejected: u64,
    /// Steps whose memory trigger fired.
    pub trigger_hits: u64,
    /// Correction queries asked.
    pub corrections: u64,
    /// Corrections that changed the direction.
    pub corrections_changed: u64,
    /// Documented fallbacks applied.
    pub fallbacks: u64,
    /// Returns to a place visited earlier.
    pub revisits: u64,
    /// Moves that ended at an obstacle.
    pub collisions: u64,
    /// Queries asked of the reasoner.
    pub reasoner_queries: u64,
    /// Tagger calls.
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
    /// Completion tokens the servers reported.
    pub completion_tokens: u64,
    /// Images sent and their pixels.
    pub images_sent: u64,
    /// Pixels of the images sent.
    pub image_pixels: u64,
    /// Estimated cost (USD) of the episodes' VLM tokens; `null` when an episode's is unknown.
    pub cost_usd: Option<f64>,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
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
    /// Episodes a budget cut short (their lines say `"stop_reason": "budget"`): left out of
    /// every figure here, and run again on resume.
    #[serde(default)]
    pub budget_cut: usize,
    /// Success rate over the scored episodes.
    pub sr: f64,
    /// Wilson score interval of `sr` (`null` without scored episodes).
    #[serde(default)]
    pub sr_ci95: Option<Interval>,
    /// Mean SPL.
    pub spl: f64,
    /// Seeded percentile-bootstrap interval of `spl` (`null` without scored episodes).
    #[serde(default)]
    pub spl_ci95: Option<Interval>,
    /// Mean Soft SPL.
    pub soft_spl: f64,
    /// Seeded percentile-bootstrap interval of `soft_spl` (`null` without scored episodes).
    #[serde(default)]
    pub soft_spl_ci95: Option<Interval>,
    /// Mean final distance to goal where it is defined (metres).
    pub dtg: Option<f64>,
    /// Episodes whose final distance to goal is undefined.
    pub unreachable: usize,
    /// The figures per target category.
    pub per_category: Vec<CategoryRow>,
    /// Episodes per stop reason (every reason listed).
    pub failure_modes: BTreeMap<String, usize>,
    /// Counts summed over the episodes.
    pub totals: Totals,
    /// Per module, per decision step (milliseconds). Wall-clock: differs between runs.
    pub latency_ms: BTreeMap<String, Latency>,
}

/// The order modules are printed in (the step's pipeline order).
pub(crate) const MODULES: [&str; 11] = [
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

/// Sorts lines into episode order.
pub(crate) fn sort_lines(lines: &mut [EpisodeLine]) {
    lines.sort_by(|a, b| a.index.cmp(&b.index).then_with(|| a.episode_id.cmp(&b.episode_id)));
}

/// The summary of `lines` (in any order) out of `selected` episodes; lines of episodes a budget
/// cut short are counted, not scored.
pub(crate) fn summarize(lines: &[EpisodeLine], selected: usize) -> Summary {
    let (cut, mut lines): (Vec<&EpisodeLine>, Vec<&EpisodeLine>) =
        lines.iter().partition(|l| l.stop_reason == StopReason::Budget);
    lines.sort_by(|a, b| a.index.cmp(&b.index).then_with(|| a.episode_id.cmp(&b.episode_id)));
    let metrics: Vec<EpisodeMetrics> = lines.iter().map(|l| l.metrics()).collect();
    let all = Row::of(&metrics.iter().collect::<Vec<_>>());
    let mut by_category: BTreeMap<&str, Vec<&EpisodeMetrics>> = BTreeMap::new();
    for (l, m) in lines.iter().zip(&metrics) {
        by_category.entry(l.object_category.as_str()).or_default().push(m);
    }
    let per_category = by_category
        .into_iter()
        .map(|(category, group)| CategoryRow {
            category: category.to_owned(),
            row: Row::of(&group),
        })
        .collect();
    let mut failure_modes: BTreeMap<String, usize> =
        StopReason::ALL.iter().map(|r| (r.as_str().to_owned(), 0)).collect();
    let mut totals = Totals::default();
    let mut cost = Some(0.0);
    let mut per_module: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for &l in &lines {
        *failure_modes.entry(l.stop_reason.as_str().to_owned()).or_default() += 1;
        let s = &l.stats;
        totals.steps = totals.steps.saturating_add(u64::from(s.steps));
        totals.target_claims = totals.target_claims.saturating_add(u64::from(s.target_claims));
        totals.claims_rejected =
            totals.claims_rejected.saturating_add(u64::from(s.claims_rejected));
        totals.trigger_hits = totals.trigger_hits.saturating_add(u64::from(s.trigger_hits));
        totals.corrections = totals.corrections.saturating_add(u64::from(s.corrections));
        totals.corrections_changed =
            totals.corrections_changed.saturating_add(u64::from(s.corrections_changed));
        totals.fallbacks = totals.fallbacks.saturating_add(u64::from(s.fallbacks));
        totals.revisits = totals.revisits.saturating_add(u64::from(s.revisits));
        totals.collisions = totals.collisions.saturating_add(u64::from(l.collisions));
        totals.reasoner_queries =
            totals.reasoner_queries.saturating_add(u64::from(l.reasoner_queries));
        totals.tagger_calls = totals.tagger_calls.saturating_add(u64::from(l.tagger_calls));
        totals.vlm_requests = totals.vlm_requests.saturating_add(u64::from(s.vlm_requests));
        totals.tag_requests = totals.tag_requests.saturating_add(u64::from(s.tag_requests));
        totals.retries = totals.retries.saturating_add(u64::from(s.retries));
        totals.reasks = totals.reasks.saturating_add(u64::from(s.reasks));
        totals.parse_fallbacks =
            totals.parse_fallbacks.saturating_add(u64::from(s.parse_fallbacks));
        totals.prompt_tokens = totals.prompt_tokens.saturating_add(s.prompt_tokens);
        totals.completion_tokens = totals.completion_tokens.saturating_add(s.completion_tokens);
        totals.images_sent = totals.images_sent.saturating_add(u64::from(s.images_sent));
        totals.image_pixels = totals.image_pixels.saturating_add(s.image_pixels);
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
            (
                module,
                Latency { mean, p50: percentile_sorted(&v, 0.5), p95: percentile_sorted(&v, 0.95) },
            )
        })
        .collect();
    Summary {
        protocol: None,
        served_models: Vec::new(),
        episodes: all.episodes,
        selected,
        complete: lines.len() >= selected,
        budget_cut: cut.len(),
        sr: all.sr,
        sr_ci95: all.sr_ci95,
        spl: all.spl,
        spl_ci95: all.spl_ci95,
        soft_spl: all.soft_spl,
        soft_spl_ci95: all.soft_spl_ci95,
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

/// `0.853 [0.830, 0.874]`; the value alone without an interval.
pub(crate) fn with_ci(value: f64, ci: Option<Interval>) -> String {
    match ci {
        Some([low, high]) => format!("{value:.3} [{low:.3}, {high:.3}]"),
        None => format!("{value:.3}"),
    }
}

/// The printed table: totals, per-category rows, failure modes and latency.
impl Summary {
    /// The summary as `rememnav eval` prints it: the protocol stamp, SR, SPL and SoftSPL with
    /// their intervals, per category, failure modes, totals and latencies.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let s = self;
        let mut out = String::new();
        if let Some(stamp) = &s.protocol {
            let _ = writeln!(out, "{stamp}");
        }
        if !s.served_models.is_empty() {
            let _ = writeln!(out, "served model: {}", s.served_models.join(", "));
        }
        let _ = writeln!(
            out,
            "episodes {}{}  SR {}  SPL {}  SoftSPL {}  DTG {} m",
            s.episodes,
            if s.complete { String::new() } else { format!(" of {}", s.selected) },
            with_ci(s.sr, s.sr_ci95),
            with_ci(s.spl, s.spl_ci95),
            with_ci(s.soft_spl, s.soft_spl_ci95),
            dtg(s.dtg)
        );
        if s.budget_cut > 0 {
            let _ = writeln!(
                out,
                "cut short by the budget: {} episodes (not scored; they run again on resume)",
                s.budget_cut
            );
        }
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "{:<16} {:>8} {:>20} {:>20} {:>20} {:>7}",
            "category", "episodes", "SR [95% CI]", "SPL [95% CI]", "SoftSPL [95% CI]", "DTG m"
        );
        for c in &s.per_category {
            let _ = writeln!(
                out,
                "{:<16} {:>8} {:>20} {:>20} {:>20} {:>7}",
                c.category,
                c.row.episodes,
                with_ci(c.row.sr, c.row.sr_ci95),
                with_ci(c.row.spl, c.row.spl_ci95),
                with_ci(c.row.soft_spl, c.row.soft_spl_ci95),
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
                    let _ = writeln!(
                        out,
                        "estimated cost: unknown (the model has no price, see --prices, or an answer's token counts were unusable)"
                    );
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A result line as the writer writes it (without its newline).
    fn line(id: &str) -> String {
        let text = include_str!("../../../fuzz/src/targets/eval_seeds/success.json");
        let mut l: EpisodeLine = serde_json::from_str(text).unwrap();
        l.episode_id = id.to_owned();
        serde_json::to_string(&l).unwrap()
    }

    fn parse(bytes: &[u8]) -> Result<ParsedLines, BadLine> {
        parse_lines(bytes).unwrap()
    }

    #[test]
    fn complete_lines_are_read_and_a_cut_last_line_is_dropped_at_its_start() {
        let (a, b) = (line("a"), line("b"));
        let whole = format!("{a}\n{b}\n");
        let p = parse(whole.as_bytes()).unwrap();
        assert_eq!(p.lines.iter().map(|l| l.episode_id.as_str()).collect::<Vec<_>>(), ["a", "b"]);
        assert_eq!((p.kept_bytes, p.dropped_line), (whole.len() as u64, None));
        // Cut anywhere in the second line, inside "é" too: the first line's bytes are kept.
        let b2 = b.replace("\"builtin-01\"", "\"maison-\u{e9}\"");
        let text = format!("{a}\n{b2}\n");
        let lead = text.find('\u{e9}').unwrap();
        for cut in [a.len() + 2, lead + 1, text.len() - 1] {
            let p = parse(&text.as_bytes()[..cut]).unwrap();
            assert_eq!(p.lines.len(), 1, "cut at {cut}");
            assert_eq!((p.kept_bytes, p.dropped_line), (a.len() as u64 + 1, Some(2)));
        }
        // A complete last line that is not a result (zeros a power loss left) is dropped too.
        let p = parse(format!("{a}\n\0\0\0\n").as_bytes()).unwrap();
        assert_eq!((p.lines.len(), p.kept_bytes, p.dropped_line), (1, a.len() as u64 + 1, Some(2)));
        // Blank lines are no results and no damage.
        let p = parse(format!("\n{a}\n \n").as_bytes()).unwrap();
        assert_eq!((p.lines.len(), p.kept_bytes, p.dropped_line), (1, a.len() as u64 + 4, None));
        assert_eq!(parse(b"").unwrap().kept_bytes, 0);
    }

    proptest::proptest! {
        #[test]
        fn a_file_cut_anywhere_keeps_exactly_its_complete_lines(
            count in 1usize..5,
            cut_permille in 0u32..=1000,
        ) {
            let lines: Vec<String> = (0..count).map(|i| line(&format!("caf\u{e9}-{i}"))).collect();
            let text: String = lines.iter().flat_map(|l| [l.as_str(), "\n"]).collect();
            let cut = (text.len() as u64 * u64::from(cut_permille) / 1000) as usize;
            let bytes = &text.as_bytes()[..cut];
            let p = parse(bytes).unwrap();
            let complete = bytes.iter().fold(0, |n, &b| n + usize::from(b == b'\n'));
            let boundary = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            proptest::prop_assert_eq!(p.lines.len(), complete);
            proptest::prop_assert_eq!(p.kept_bytes, boundary as u64);
            let dropped = (boundary < cut).then_some(complete + 1);
            proptest::prop_assert_eq!(p.dropped_line, dropped);
        }
    }

    #[test]
    fn a_bad_line_with_a_line_after_it_is_an_error_naming_it() {
        let a = line("a");
        let err = parse(format!("{a}\n{{\"episode_id\": 1}}\n{a}\n").as_bytes()).unwrap_err();
        assert_eq!(err.line, 2);
        assert!(err.to_string().starts_with("line 2 is not an episode result: "), "{err}");
        let mut bytes = format!("{a}\n").into_bytes();
        bytes.extend_from_slice(b"\xff\xfe\n\n");
        bytes.extend_from_slice(a.as_bytes());
        let err = parse(&bytes).unwrap_err();
        assert_eq!(err.line, 2);
        assert!(err.problem.contains("not UTF-8"), "{err}");
    }

    #[test]
    fn a_line_longer_than_the_bound_is_refused_before_it_is_read_whole() {
        let long = vec![b'x'; MAX_LINE_BYTES + 10];
        let err = parse(&long).unwrap_err();
        assert_eq!(err.line, 1);
        assert!(err.problem.contains("longer than 67108864 bytes"), "{err}");
    }

    #[test]
    fn resuming_truncates_a_cut_line_and_reading_leaves_the_file_alone() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.jsonl");
        let a = line("a");
        let text = format!("{a}\n{}", &a[..40]);
        std::fs::write(&path, &text).unwrap();
        assert_eq!(read_lines(&path).unwrap().len(), 1);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
        assert_eq!(resume_lines(&path).unwrap().len(), 1);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{a}\n"));
        let mut writer = LineWriter::open(&path, Durability::Synced).unwrap();
        writer.append(&serde_json::from_str(&line("b")).unwrap()).unwrap();
        let ids: Vec<String> =
            resume_lines(&path).unwrap().into_iter().map(|l| l.episode_id).collect();
        assert_eq!(ids, ["a", "b"]);
        assert!(resume_lines(&dir.path().join("none.jsonl")).unwrap().is_empty());
    }

    #[test]
    fn budget_cut_episodes_are_counted_not_scored() {
        let mut lines: Vec<EpisodeLine> =
            ["a", "b", "c"].iter().map(|id| serde_json::from_str(&line(id)).unwrap()).collect();
        lines[1].stop_reason = StopReason::Budget;
        lines[1].error = Some("refused".into());
        lines[1].error_kind = Some(ErrorKind::Budget);
        for (i, l) in lines.iter_mut().enumerate() {
            l.index = i;
        }
        let s = summarize(&lines, 3);
        assert_eq!((s.episodes, s.budget_cut, s.complete), (2, 1, false));
        assert_eq!(s.failure_modes.values().sum::<usize>(), 2);
        assert!(!s.failure_modes.contains_key("budget"));
        assert!(s.table().contains("cut short by the budget: 1 episodes"), "{}", s.table());
    }

    #[test]
    fn the_summary_and_each_category_carry_intervals_and_the_table_shows_them() {
        let mut lines: Vec<EpisodeLine> =
            (0..10).map(|i| serde_json::from_str(&line(&format!("e{i}"))).unwrap()).collect();
        for (i, l) in lines.iter_mut().enumerate() {
            l.index = i;
            l.success = i < 8;
            l.object_category = if i % 2 == 0 { "bed" } else { "chair" }.to_owned();
        }
        let s = summarize(&lines, 10);
        let [lo, hi] = s.sr_ci95.unwrap();
        assert!(
            (lo - 0.490_162_471_536_641_8).abs() < 1e-12
                && (hi - 0.943_317_848_545_624_7).abs() < 1e-12
        );
        assert!(s.spl_ci95.is_some() && s.soft_spl_ci95.is_some());
        assert_eq!(s.per_category.len(), 2);
        // bed: episodes 0, 2, 4, 6 of 0, 2, 4, 6, 8 succeed; chair: 1, 3, 5, 7 of 1, 3, 5, 7, 9.
        assert_eq!(s.per_category[0].row.sr_ci95, stats::wilson(4, 5));
        assert_eq!(s.per_category[1].row.sr_ci95, stats::wilson(4, 5));
        let text = s.table();
        assert!(text.contains("SR 0.800 [0.490, 0.943]"), "{text}");
        let json = serde_json::to_value(&s).unwrap();
        assert_eq!(json["per_category"][0]["sr_ci95"][1], stats::wilson(4, 5).unwrap()[1]);
        // No scored episodes: no intervals (`null`), and the table shows the value alone.
        let empty = summarize(&[], 3);
        assert_eq!((empty.sr_ci95, empty.spl_ci95, empty.soft_spl_ci95), (None, None, None));
        assert!(serde_json::to_value(&empty).unwrap()["sr_ci95"].is_null());
        assert!(empty.table().contains("SR 0.000  SPL"), "{}", empty.table());
    }

    #[test]
    fn totals_of_absurd_counts_in_a_results_file_saturate() {
        let mut lines: Vec<EpisodeLine> =
            ["a", "b"].iter().map(|id| serde_json::from_str(&line(id)).unwrap()).collect();
        for (i, l) in lines.iter_mut().enumerate() {
            l.index = i;
            l.stats.prompt_tokens = u64::MAX - 1;
            l.stats.image_pixels = u64::MAX;
        }
        let s = summarize(&lines, 2);
        assert_eq!((s.totals.prompt_tokens, s.totals.image_pixels), (u64::MAX, u64::MAX));
    }
}
