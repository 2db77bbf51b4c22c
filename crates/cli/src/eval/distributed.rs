//! One evaluation run by many processes, on many machines, as one run.
//!
//! The **driver** holds a [`Collector`]: it prepares the run as [`super::Evaluation::prepare`]
//! does (options checked, episodes selected, the run directory locked, its manifest written or a
//! resumed run's checked), hands out the [`Collector::pending`] episodes in chunks, and alone
//! writes the run directory from the chunks' results: each episode's maps and recording first,
//! then its line, then `summary.json`. An episode is written once: a result for an episode that
//! has one already is dropped.
//!
//! Each **worker** holds a [`ChunkRunner`] made from the same [`super::EvalOptions`] (sent as
//! JSON; a worker may point at its own model server). [`ChunkRunner::run`] runs a chunk of
//! episodes on the worker's threads and returns a [`ChunkResult`] (lines, files, the budget
//! spent) as bytes ([`ChunkResult::encode`]), the form in which it travels back.
//!
//! A budget (`max_requests`, `max_usd`) holds across the workers by leases: the driver gives
//! each chunk a [`Lease`] of what is left ([`Collector::lease`]), the worker's requests pass a
//! gate of that size, and the chunk's result settles the lease. What was leased but not spent
//! comes back; a chunk that failed counts its whole lease as spent.
//!
//! The Ray integration of the Python wheel (`rememnav.ray.evaluate`) is built on these; any
//! other engine can be.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::Ordering;

use anyhow::{Context as _, bail};
use rememnav_agent::http::RequestGate;
use rememnav_agent::{Reasoner, Tagger};
use serde::{Deserialize, Serialize};

use super::manifest::{ExecutionSection, Scope};
use super::results::{EpisodeLine, ErrorKind, LineWriter, StopReason, summarize};
use super::settings::EvalSettings;
use super::source::{EvalEpisode, Selection};
use super::{
    BudgetUse, CancelToken, EPISODES_FILE, EvalEvent, EvalOptions, EvalReport, RunManifest,
    StopCause,
};

/// The most episodes in one chunk.
pub const MAX_CHUNK_EPISODES: usize = 10_000;
/// The largest header (the lines and the file table) of an encoded [`ChunkResult`].
const MAX_CHUNK_HEADER_BYTES: u64 = 64 << 20;
/// The largest file (a map or a recording) a chunk sends back.
pub const MAX_CHUNK_FILE_BYTES: u64 = 2 << 30;
/// The first bytes of an encoded [`ChunkResult`] (its format's version is the last digit).
const CHUNK_MAGIC: &[u8; 8] = b"RMNCHK1\n";

/// The error of bytes that are not a chunk result ([`Collector::accept_chunk`]): the chunk can
/// run again, unlike a run directory that cannot be written.
#[derive(Debug)]
pub struct BadChunk(pub anyhow::Error);

impl std::fmt::Display for BadChunk {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.0)
    }
}

impl std::error::Error for BadChunk {}

/// An episode without a result, as the driver hands it out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PendingEpisode {
    /// Its position in the selection.
    pub index: usize,
    /// Its id.
    pub episode_id: String,
}

/// The part of the run's budget one chunk may spend; `None` fields are not capped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lease {
    /// Model-server requests.
    pub requests: Option<u64>,
    /// Estimated cost (US dollars).
    pub usd: Option<f64>,
}

/// What an episode's file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FileKind {
    /// Its map (`maps/<id>.png`).
    Map,
    /// Its MCAP recording (`recordings/<id>.mcap`).
    Recording,
}

impl FileKind {
    fn dir(self) -> &'static str {
        match self {
            Self::Map => "maps",
            Self::Recording => "recordings",
        }
    }

    fn extension(self) -> &'static str {
        match self {
            Self::Map => "png",
            Self::Recording => "mcap",
        }
    }

    /// The file's path under a run (or scratch) directory; the name comes from the id alone.
    fn path(self, root: &Path, episode_id: &str) -> PathBuf {
        root.join(self.dir()).join(crate::paths::file_name_for_id(episode_id, self.extension()))
    }
}

/// A file an episode produced on a worker.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EpisodeFile {
    /// The episode.
    pub episode_id: String,
    /// What it is (the driver names it).
    pub kind: FileKind,
    /// Its contents.
    pub bytes: Vec<u8>,
}

/// What a worker sends back for a chunk.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkResult {
    /// The lines of the chunk's episodes that ran (an episode that did not start, the budget or
    /// a cancel stopping it first, has none).
    pub lines: Vec<EpisodeLine>,
    /// Their maps and recordings.
    pub files: Vec<EpisodeFile>,
    /// What the chunk's lease let through (`None`: no budget).
    pub budget: Option<BudgetUse>,
    /// The model ids the worker's VLM server reported.
    pub served_models: Vec<String>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ChunkHeader {
    lines: Vec<EpisodeLine>,
    files: Vec<FileEntry>,
    budget: Option<BudgetUse>,
    served_models: Vec<String>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileEntry {
    episode_id: String,
    kind: FileKind,
    len: u64,
}

impl ChunkResult {
    /// The result as bytes: a magic, the header's length (8 bytes, little endian), the header
    /// (JSON: the lines, the file table, the budget) and the files' bytes in the table's order.
    ///
    /// # Errors
    /// When a line does not serialize (a non-finite number).
    pub fn encode(&self) -> anyhow::Result<Vec<u8>> {
        let header = ChunkHeader {
            lines: self.lines.clone(),
            files: self
                .files
                .iter()
                .map(|f| FileEntry {
                    episode_id: f.episode_id.clone(),
                    kind: f.kind,
                    len: f.bytes.len() as u64,
                })
                .collect(),
            budget: self.budget,
            served_models: self.served_models.clone(),
        };
        let json = serde_json::to_vec(&header)?;
        let body: usize = self.files.iter().map(|f| f.bytes.len()).sum();
        let mut out = Vec::with_capacity(CHUNK_MAGIC.len() + 8 + json.len() + body);
        out.extend_from_slice(CHUNK_MAGIC);
        out.extend_from_slice(&(json.len() as u64).to_le_bytes());
        out.extend_from_slice(&json);
        for f in &self.files {
            out.extend_from_slice(&f.bytes);
        }
        Ok(out)
    }

    /// Reads what [`ChunkResult::encode`] wrote, checking every length before it is used.
    ///
    /// # Errors
    /// When the bytes are not a chunk result of this version: a wrong magic, a header longer
    /// than the bytes or than its bound, a header that is not the format's JSON, more lines than
    /// [`MAX_CHUNK_EPISODES`], a file longer than [`MAX_CHUNK_FILE_BYTES`], or file lengths that
    /// do not add up to the bytes after the header.
    pub fn decode(bytes: &[u8]) -> anyhow::Result<Self> {
        let Some(rest) = bytes.strip_prefix(CHUNK_MAGIC.as_slice()) else {
            bail!("a chunk result starts with {CHUNK_MAGIC:?}; these bytes do not");
        };
        let Some((len, rest)) = rest.split_first_chunk::<8>() else {
            bail!("a chunk result's header length is cut off ({} bytes)", bytes.len());
        };
        let len = u64::from_le_bytes(*len);
        if len > MAX_CHUNK_HEADER_BYTES || len > rest.len() as u64 {
            bail!(
                "a chunk result's header is {len} bytes, more than the {} after it or the bound \
                 of {MAX_CHUNK_HEADER_BYTES}",
                rest.len()
            );
        }
        let (json, mut body) = rest.split_at(len as usize);
        let header: ChunkHeader =
            serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_slice(json))
                .map_err(|e| {
                    anyhow::anyhow!("a chunk result's header, at `{}`: {}", e.path(), e.inner())
                })?;
        if header.lines.len() > MAX_CHUNK_EPISODES || header.files.len() > 2 * MAX_CHUNK_EPISODES {
            bail!(
                "a chunk result holds {} lines and {} files, more than a chunk of at most \
                 {MAX_CHUNK_EPISODES} episodes has",
                header.lines.len(),
                header.files.len()
            );
        }
        let mut total = 0u64;
        for f in &header.files {
            if f.len > MAX_CHUNK_FILE_BYTES {
                bail!(
                    "a chunk result's {:?} file of episode {:?} is {} bytes, more than \
                     {MAX_CHUNK_FILE_BYTES}",
                    f.kind,
                    f.episode_id,
                    f.len
                );
            }
            total = total.saturating_add(f.len);
        }
        if total != body.len() as u64 {
            bail!(
                "a chunk result's files add up to {total} bytes but {} follow its header",
                body.len()
            );
        }
        let mut files = Vec::with_capacity(header.files.len());
        for f in header.files {
            let (bytes, rest) = body.split_at(f.len as usize);
            body = rest;
            files.push(EpisodeFile {
                episode_id: f.episode_id,
                kind: f.kind,
                bytes: bytes.to_vec(),
            });
        }
        Ok(Self {
            lines: header.lines,
            files,
            budget: header.budget,
            served_models: header.served_models,
        })
    }
}

/// The run's budget shared out as leases.
#[derive(Debug, Clone)]
pub(crate) struct LeasePool {
    max_requests: Option<u64>,
    /// The cost cap; only with a price (without one nothing is billed, as for the CLI's gate).
    max_usd: Option<f64>,
    used_requests: u64,
    used_usd: f64,
    refusals: u64,
    out_requests: u64,
    out_usd: f64,
    /// The most requests (and cost) one finished episode took so far; before any finished,
    /// `prior_requests` (and no cost bound).
    episode_requests: Option<u64>,
    episode_usd: Option<f64>,
    prior_requests: u64,
}

/// Requests per step assumed of an episode before one has finished: the navigate query and the
/// arrow choice of every step, and a verification or a correction on every other one.
const PRIOR_REQUESTS_PER_STEP: u64 = 3;

impl LeasePool {
    /// The pool of `settings`' budget; `None` without one.
    pub(crate) fn of(settings: &EvalSettings) -> Option<Self> {
        let max_usd = settings.max_usd.filter(|_| settings.price.is_some());
        let prior = u64::from(settings.agent.max_steps) * PRIOR_REQUESTS_PER_STEP;
        (settings.max_requests.is_some() || max_usd.is_some())
            .then(|| Self::new(settings.max_requests, max_usd, prior))
    }

    /// A pool of `max_requests` and `max_usd`, nothing spent, `prior_requests` an episode
    /// until one has finished.
    fn new(max_requests: Option<u64>, max_usd: Option<f64>, prior_requests: u64) -> Self {
        Self {
            max_requests,
            max_usd,
            used_requests: 0,
            used_usd: 0.0,
            refusals: 0,
            out_requests: 0,
            out_usd: 0.0,
            episode_requests: None,
            episode_usd: None,
            prior_requests,
        }
    }

    fn left_requests(&self) -> Option<u64> {
        self.max_requests.map(|m| m.saturating_sub(self.used_requests + self.out_requests))
    }

    fn left_usd(&self) -> Option<f64> {
        self.max_usd.map(|m| (m - self.used_usd - self.out_usd).max(0.0))
    }

    /// A lease for a chunk of `episodes` episodes, one of `free_slots` chunks that may start
    /// now: what is neither spent nor leased, shared fairly among the free slots, but at least
    /// what the chunk's episodes need (the most one finished episode took, times `episodes`), so
    /// that near the budget's end fewer chunks start, each able to finish, instead of every
    /// chunk starting and being cut short; never more than is left. `None` when nothing is
    /// left.
    pub(crate) fn lease(&mut self, free_slots: usize, episodes: usize) -> Option<Lease> {
        if !self.can_lease() {
            return None;
        }
        let slots = free_slots.max(1) as u64;
        let episodes = episodes.max(1) as u64;
        let requests = self.left_requests().map(|left| {
            let need =
                self.episode_requests.unwrap_or(self.prior_requests).saturating_mul(episodes);
            (left / slots).max(need).max(1).min(left)
        });
        let usd = self.left_usd().map(|left| {
            let share = left / slots as f64;
            let need = self.episode_usd.map_or(share, |u| u * episodes as f64);
            share.max(need).min(left)
        });
        self.out_requests += requests.unwrap_or(0);
        self.out_usd += usd.unwrap_or(0.0);
        Some(Lease { requests, usd })
    }

    /// Learns what a finished episode took (its requests, retries included, and cost).
    pub(crate) fn observe(&mut self, line: &EpisodeLine) {
        if line.error.is_some() || line.stop_reason == StopReason::Budget {
            return;
        }
        let requests = u64::from(line.stats.vlm_requests) + u64::from(line.stats.tag_requests);
        self.episode_requests = Some(self.episode_requests.map_or(requests, |r| r.max(requests)));
        if let Some(usd) = line.cost_usd.filter(|u| u.is_finite() && *u >= 0.0) {
            self.episode_usd = Some(self.episode_usd.map_or(usd, |u| u.max(usd)));
        }
    }

    /// Whether a lease can be given (something is neither spent nor leased).
    pub(crate) fn can_lease(&self) -> bool {
        self.left_requests().is_none_or(|r| r >= 1) && self.left_usd().is_none_or(|u| u > 0.0)
    }

    /// Returns `lease`, counting what its chunk spent (`None`: the chunk failed, and all of it
    /// counts as spent).
    pub(crate) fn settle(&mut self, lease: Lease, used: Option<BudgetUse>) {
        let leased_requests = lease.requests.unwrap_or(0);
        let leased_usd = lease.usd.unwrap_or(0.0);
        self.out_requests = self.out_requests.saturating_sub(leased_requests);
        self.out_usd = (self.out_usd - leased_usd).max(0.0);
        match used {
            // A worker's gate admits no more than its lease; the bound keeps a wrong report from
            // spending more than was leased.
            Some(u) => {
                let requests = lease.requests.map_or(u.requests, |l| u.requests.min(l));
                let usd = if u.usd.is_finite() { u.usd.max(0.0) } else { leased_usd };
                self.used_requests = self.used_requests.saturating_add(requests);
                self.used_usd += lease.usd.map_or(usd, |l| usd.min(l));
                self.refusals = self.refusals.saturating_add(u.refusals);
            }
            None => {
                self.used_requests = self.used_requests.saturating_add(leased_requests);
                self.used_usd += leased_usd;
            }
        }
    }

    /// What the run spent so far.
    pub(crate) fn usage(&self) -> BudgetUse {
        let spent_requests = self.max_requests.is_some_and(|m| self.used_requests >= m);
        let spent_usd = self.max_usd.is_some_and(|m| self.used_usd >= m);
        BudgetUse {
            requests: self.used_requests,
            usd: self.used_usd,
            refusals: self.refusals,
            exhausted: spent_requests || spent_usd,
        }
    }
}

/// What [`Collector::lease`] offers a chunk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LeaseOffer {
    /// The run has no budget: the chunk runs without a lease.
    Unlimited,
    /// The chunk may spend this.
    Lease(Lease),
    /// Nothing is left to lease: no chunk starts until a lease in flight is settled.
    Spent,
}

/// What [`Collector::accept_chunk`] did with a chunk's result.
#[derive(Debug, Clone)]
pub struct ChunkOutcome {
    /// The events of the lines written, in order.
    pub events: Vec<EvalEvent>,
    /// The chunk's episodes to hand out again: those that did not run, and those the lease's
    /// end cut short while the run's budget has more.
    pub retry: Vec<String>,
}

/// The driver's side of a distributed run: the run directory and everything written to it.
pub struct Collector {
    manifest: RunManifest,
    out: PathBuf,
    _lock: super::lock::RunLock,
    resumed: bool,
    durability: super::results::Durability,
    seed: u64,
    total: usize,
    /// Selected episodes without a line in the run directory, by id.
    pending: BTreeMap<String, EvalEpisode>,
    /// Episodes with a line (resumed ones included).
    written: BTreeSet<String>,
    /// The latest line of every episode with a result.
    lines: Vec<EpisodeLine>,
    writer: LineWriter,
    scored: usize,
    successes: usize,
    backend_failures: usize,
    cause: Option<StopCause>,
    pub(crate) maps_dir: Option<PathBuf>,
    pub(crate) recordings_dir: Option<PathBuf>,
    pool: Option<LeasePool>,
    served_models: BTreeSet<String>,
}

impl std::fmt::Debug for Collector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Collector")
            .field("run_dir", &self.out)
            .field("total", &self.total)
            .field("pending", &self.pending.len())
            .finish_non_exhaustive()
    }
}

impl Collector {
    /// Prepares the run of `options` for workers elsewhere, as [`super::Evaluation::prepare`]
    /// does, with `execution` in the manifest.
    ///
    /// # Errors
    /// As [`super::Evaluation::prepare`]; and `record_answers` or `replay`, which a distributed
    /// run does not take (their log lives in the run directory, on the driver).
    pub fn prepare(options: &EvalOptions, execution: ExecutionSection) -> anyhow::Result<Self> {
        if options.record_answers || options.replay.is_some() {
            bail!(
                "record_answers and replay run in one process (rememnav eval or \
                 rememnav.evaluate), not distributed: their log is the run directory's"
            );
        }
        let super::Prepared { setup, set, .. } = super::prepare_backends(options)?;
        let settings = &setup.settings;
        let total = setup.selection.episodes.len();
        let tagger_info = setup.tagger.as_ref().map(|t| t.info());
        let mut manifest =
            settings.manifest(total, set, &setup.reasoner.info(), tagger_info.as_ref());
        manifest.run.execution = execution;
        Self::create(settings, &setup.selection, manifest, &setup.reasoner.info())
    }

    /// Locks the run directory, writes `manifest` (or checks a resumed run's) and reads the
    /// lines it holds.
    pub(crate) fn create(
        settings: &EvalSettings,
        selection: &Selection,
        manifest: RunManifest,
        reasoner: &rememnav_agent::BackendInfo,
    ) -> anyhow::Result<Self> {
        let out = settings.out.clone().unwrap_or_else(super::fresh_run_dir);
        let (lock, resumed) = super::prepare_run_dir(&out, &manifest, settings.durability)?;
        let done = super::done_lines(&out.join(EPISODES_FILE), selection)?;
        let written: BTreeSet<String> = done.iter().map(|l| l.episode_id.clone()).collect();
        let pending = selection
            .episodes
            .iter()
            .filter(|e| !written.contains(&e.episode.episode_id))
            .map(|e| (e.episode.episode_id.clone(), e.clone()))
            .collect();
        let total = selection.episodes.len();
        let maps_dir = settings.maps_on(total).then(|| out.join(FileKind::Map.dir()));
        if let Some(dir) = &maps_dir {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let recordings_dir = settings.record_on(total).then(|| out.join(FileKind::Recording.dir()));
        let writer = LineWriter::open(&out.join(EPISODES_FILE), settings.durability)?;
        Ok(Self {
            manifest,
            _lock: lock,
            resumed,
            durability: settings.durability,
            seed: settings.seed,
            total,
            pending,
            scored: done.len(),
            successes: done.iter().filter(|l| l.success).count(),
            written,
            lines: done,
            writer,
            backend_failures: 0,
            cause: None,
            maps_dir,
            recordings_dir,
            pool: LeasePool::of(settings),
            served_models: super::served_models(reasoner).into_iter().collect(),
            out,
        })
    }

    /// The run's manifest, as written to `config.json`.
    pub fn manifest(&self) -> &RunManifest {
        &self.manifest
    }

    /// The run directory.
    pub fn run_dir(&self) -> &Path {
        &self.out
    }

    /// Whether the run directory held a run that this one resumes.
    pub fn resumed(&self) -> bool {
        self.resumed
    }

    /// Whether the episode `id` is selected and has no line yet.
    pub fn is_pending(&self, id: &str) -> bool {
        self.pending.contains_key(id)
    }

    /// The episodes without a line, in selection order.
    pub fn pending(&self) -> Vec<PendingEpisode> {
        let mut out: Vec<PendingEpisode> = self
            .pending
            .values()
            .map(|e| PendingEpisode { index: e.index, episode_id: e.episode.episode_id.clone() })
            .collect();
        out.sort_by_key(|p| p.index);
        out
    }

    /// The event that starts the run.
    pub fn started(&self) -> EvalEvent {
        EvalEvent::Started {
            run_dir: self.out.clone(),
            total: self.total,
            done: self.scored,
            successes: self.successes,
            resumed: self.resumed,
        }
    }

    /// Why the run stops, once it does.
    pub fn stop_cause(&self) -> Option<&StopCause> {
        self.cause.as_ref()
    }

    /// Stops the run for `cause` unless it stops already; the event to report, if it is new.
    pub fn stop(&mut self, cause: StopCause) -> Option<EvalEvent> {
        if self.cause.is_some() {
            return None;
        }
        self.cause = Some(cause.clone());
        Some(EvalEvent::Stopping { cause })
    }

    /// Whether the run has a budget to lease from (`max_requests`, or `max_usd` with a priced
    /// model).
    pub fn budgeted(&self) -> bool {
        self.pool.is_some()
    }

    /// A lease of the budget for a chunk of `episodes` episodes, one of `free_slots` chunks
    /// that may start now (see the module's help).
    pub fn lease(&mut self, free_slots: usize, episodes: usize) -> LeaseOffer {
        match &mut self.pool {
            None => LeaseOffer::Unlimited,
            Some(pool) => {
                pool.lease(free_slots, episodes).map_or(LeaseOffer::Spent, LeaseOffer::Lease)
            }
        }
    }

    /// Writes one line (its episode's files first) and gives the events it makes: `Stopping`
    /// when it is the last of [`super::MAX_BACKEND_FAILURES_IN_A_ROW`] backend failures in a row,
    /// then `Episode`. A line of an episode written already is dropped (no events).
    ///
    /// # Errors
    /// A line of an episode the run does not select or at another position than the run's
    /// (a worker with other options), a file or the line that cannot be written.
    pub fn accept_line(
        &mut self,
        line: EpisodeLine,
        files: Vec<EpisodeFile>,
    ) -> anyhow::Result<Vec<EvalEvent>> {
        let Some(item) = self.pending.get(&line.episode_id) else {
            if self.written.contains(&line.episode_id) {
                tracing::warn!("{}: a second result dropped (it has one)", line.episode_id);
                return Ok(Vec::new());
            }
            bail!("a result for episode {:?}, which this run does not select", line.episode_id);
        };
        if item.index != line.index {
            bail!(
                "a result for episode {:?} at position {}, which this run's selection has at {}: \
                 the worker selected other episodes",
                line.episode_id,
                line.index,
                item.index
            );
        }
        for file in files {
            self.write_file(&line.episode_id, &file)?;
        }
        let mut events = Vec::new();
        if let Some(err) = &line.error {
            tracing::warn!("{}: {err}", line.episode_id);
        }
        // A server that is down fails every episode: stop after a few in a row instead of
        // burning through the episode set.
        if line.error_kind.is_some_and(ErrorKind::is_backend) {
            self.backend_failures += 1;
            if self.backend_failures >= super::MAX_BACKEND_FAILURES_IN_A_ROW {
                let cause = StopCause::BackendFailures(line.error.clone().unwrap_or_default());
                events.extend(self.stop(cause));
            }
        } else {
            self.backend_failures = 0;
        }
        self.writer.append(&line)?;
        if let Some(pool) = &mut self.pool {
            pool.observe(&line);
        }
        self.pending.remove(&line.episode_id);
        self.written.insert(line.episode_id.clone());
        // An episode the budget cut short has not finished: it is kept for the summary's count,
        // not scored, and runs again on resume.
        if line.stop_reason != StopReason::Budget {
            self.scored += 1;
            self.successes += usize::from(line.success);
        }
        events.push(EvalEvent::Episode {
            line: Box::new(line.clone()),
            done: self.scored,
            successes: self.successes,
            total: self.total,
        });
        self.lines.push(line);
        Ok(events)
    }

    /// Writes a file of episode `id` from a worker where the run keeps it (nothing when the run
    /// keeps no such files).
    fn write_file(&self, id: &str, file: &EpisodeFile) -> anyhow::Result<()> {
        if file.episode_id != id {
            bail!("a file of episode {:?} sent with the line of {id:?}", file.episode_id);
        }
        let on = match file.kind {
            FileKind::Map => self.maps_dir.is_some(),
            FileKind::Recording => self.recordings_dir.is_some(),
        };
        if !on {
            tracing::warn!("{id}: a {:?} file dropped (this run keeps none)", file.kind);
            return Ok(());
        }
        let path = file.kind.path(&self.out, id);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        rememnav_sim::format::write_atomically(&path, &file.bytes)?;
        Ok(())
    }

    /// Writes the result of the chunk `ids`, run under `lease` (encoded, as
    /// [`ChunkResult::encode`] makes it), and settles the lease.
    ///
    /// # Errors
    /// [`BadChunk`] for bytes that are not a chunk result (the lease then counts as spent: the
    /// caller may run the chunk again), or as [`Collector::accept_line`].
    pub fn accept_chunk(
        &mut self,
        ids: &[String],
        bytes: &[u8],
        lease: Option<Lease>,
    ) -> anyhow::Result<ChunkOutcome> {
        let result = match ChunkResult::decode(bytes) {
            Ok(r) => r,
            Err(e) => {
                self.settle(lease, None);
                return Err(BadChunk(e).into());
            }
        };
        self.settle(lease, result.budget);
        self.served_models.extend(result.served_models);
        let chunk: BTreeSet<&str> = ids.iter().map(String::as_str).collect();
        let mut files: HashMap<String, Vec<EpisodeFile>> = HashMap::new();
        for f in result.files {
            files.entry(f.episode_id.clone()).or_default().push(f);
        }
        let can_lease = self.pool.as_ref().is_some_and(LeasePool::can_lease);
        let (mut events, mut retry, mut seen) = (Vec::new(), Vec::new(), BTreeSet::new());
        for line in result.lines {
            if !chunk.contains(line.episode_id.as_str()) || !seen.insert(line.episode_id.clone()) {
                tracing::warn!(
                    "{}: a result dropped (not in the chunk, or twice in it)",
                    line.episode_id
                );
                continue;
            }
            // The lease's end cut the episode short while the run's budget has more: it runs
            // again under a new lease instead of being written as cut short.
            if line.stop_reason == StopReason::Budget && can_lease && self.cause.is_none() {
                retry.push(line.episode_id);
                continue;
            }
            let episode_files = files.remove(&line.episode_id).unwrap_or_default();
            events.extend(self.accept_line(line, episode_files)?);
        }
        retry.extend(ids.iter().filter(|id| !seen.contains(*id) && self.is_pending(id)).cloned());
        Ok(ChunkOutcome { events, retry })
    }

    /// Writes the chunk `ids` as failed with `message` (each pending episode an `internal`
    /// error line, which runs again on resume); its lease counts as spent.
    ///
    /// # Errors
    /// As [`Collector::accept_line`].
    pub fn fail_chunk(
        &mut self,
        ids: &[String],
        lease: Option<Lease>,
        message: &str,
    ) -> anyhow::Result<Vec<EvalEvent>> {
        self.settle(lease, None);
        let mut events = Vec::new();
        for id in ids {
            let Some(item) = self.pending.get(id) else { continue };
            let line = super::runner::error_line_of(
                self.seed,
                item,
                message.to_owned(),
                ErrorKind::Internal,
                0.0,
            );
            events.extend(self.accept_line(line, Vec::new())?);
        }
        Ok(events)
    }

    fn settle(&mut self, lease: Option<Lease>, used: Option<BudgetUse>) {
        if let (Some(pool), Some(lease)) = (&mut self.pool, lease) {
            pool.settle(lease, used);
        }
    }

    /// Adds the model ids a VLM server reported (the summary's `served_models`).
    pub(crate) fn note_served_models(&mut self, info: &rememnav_agent::BackendInfo) {
        self.served_models.extend(super::served_models(info));
    }

    /// Writes `summary.json` and gives the report. `budget`: what the run's one gate let
    /// through (a run in one process); otherwise the leases' sum. `execution`: replaces the
    /// manifest's (the hosts that ran the chunks, known at the end), rewriting `config.json`.
    ///
    /// # Errors
    /// When `config.json` or `summary.json` cannot be written.
    pub fn finish(
        mut self,
        budget: Option<BudgetUse>,
        execution: Option<ExecutionSection>,
    ) -> anyhow::Result<EvalReport> {
        if let Some(execution) = execution
            && execution != self.manifest.run.execution
        {
            self.manifest.run.execution = execution;
            super::write_json(&self.out.join(super::CONFIG_FILE), &self.manifest, self.durability)?;
        }
        let mut summary = summarize(&self.lines, self.total);
        summary.protocol = Some(self.manifest.to_string());
        summary.served_models = self.served_models.iter().cloned().collect();
        super::write_json(&self.out.join(super::SUMMARY_FILE), &summary, self.durability)?;
        let budget = budget.or_else(|| self.pool.as_ref().map(LeasePool::usage));
        let stop = match self.cause.take() {
            Some(c) => c,
            None if summary.complete => StopCause::Completed,
            None if budget.is_some_and(|b| b.exhausted || b.refusals > 0) => StopCause::Budget,
            None => StopCause::Cancelled,
        };
        let mut lines = std::mem::take(&mut self.lines);
        super::results::sort_lines(&mut lines);
        tracing::info!("wrote {}", self.out.join(super::SUMMARY_FILE).display());
        Ok(EvalReport {
            run_dir: self.out.clone(),
            manifest: self.manifest.clone(),
            summary,
            episodes: lines,
            stop,
            budget,
        })
    }
}

/// A worker's side of a distributed run: the options' backends and episodes, ready to run
/// chunks of them. One runner runs several chunks at once (from several threads).
pub struct ChunkRunner {
    settings: EvalSettings,
    reasoner: Arc<dyn Reasoner>,
    tagger: Option<Arc<dyn Tagger>>,
    selection: Selection,
    by_id: HashMap<String, usize>,
    /// This worker's own manifest (its code and options), compared with the driver's.
    own: RunManifest,
    cancel: CancelToken,
    /// One runtime for every chunk: the backends' pooled connections live on it.
    runtime: Result<tokio::runtime::Runtime, String>,
}

impl std::fmt::Debug for ChunkRunner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ChunkRunner")
            .field("selected", &self.selection.episodes.len())
            .finish_non_exhaustive()
    }
}

/// Manifest fields a worker may have of its own: the model servers it was given.
const WORKER_OWN_FIELDS: [&str; 2] =
    ["reasoner.info.settings.base_url", "tagger.info.settings.url"];

impl ChunkRunner {
    /// Checks `options`, builds the backends and selects the episodes, as the driver does.
    ///
    /// # Errors
    /// As [`super::Evaluation::prepare`] before it touches a run directory.
    pub fn new(options: &EvalOptions) -> anyhow::Result<Self> {
        let super::Prepared { setup, set, .. } = super::prepare_backends(options)?;
        let super::Setup { settings, reasoner, tagger, selection, .. } = setup;
        let total = selection.episodes.len();
        let tagger_info = tagger.as_ref().map(|t| t.info());
        let own = settings.manifest(total, set, &reasoner.info(), tagger_info.as_ref());
        let by_id = selection
            .episodes
            .iter()
            .enumerate()
            .map(|(i, e)| (e.episode.episode_id.clone(), i))
            .collect();
        Ok(Self {
            settings,
            reasoner,
            tagger,
            selection,
            by_id,
            own,
            cancel: CancelToken::new(),
            runtime: super::runner::io_runtime(),
        })
    }

    /// Episodes selected.
    pub fn selected(&self) -> usize {
        self.selection.episodes.len()
    }

    /// The token that stops every chunk of this runner: no episode starts after it, the ones
    /// running finish and are returned.
    pub fn cancel_token(&self) -> CancelToken {
        self.cancel.clone()
    }

    /// Runs the episodes `ids` of the run `manifest` (the driver's) under `lease`, on up to the
    /// options' concurrency threads, writing maps and recordings under `scratch` (the caller's;
    /// they are read back into the result and removed).
    ///
    /// # Errors
    /// The driver's manifest differs from this worker's in a field other than its model servers
    /// (another version, other options), an id that the options do not select, more than
    /// [`MAX_CHUNK_EPISODES`] ids, or a lease or scratch directory that cannot be used.
    pub fn run(
        &self,
        manifest: &RunManifest,
        ids: &[String],
        lease: Option<Lease>,
        scratch: &Path,
    ) -> anyhow::Result<ChunkResult> {
        let differing: Vec<String> = self
            .own
            .differences(manifest, Scope::Resume)
            .into_iter()
            .filter(|k| !WORKER_OWN_FIELDS.contains(&k.as_str()))
            .collect();
        if !differing.is_empty() {
            bail!(
                "this worker's code or options differ from the driver's ({}); install the same \
                 rememnav version on every node",
                differing.join(", ")
            );
        }
        if ids.len() > MAX_CHUNK_EPISODES {
            bail!("a chunk of {} episodes; at most {MAX_CHUNK_EPISODES}", ids.len());
        }
        let mut todo = Vec::with_capacity(ids.len());
        for id in ids {
            let Some(&i) = self.by_id.get(id) else {
                bail!("episode {id:?} is not selected by this run's options");
            };
            todo.push(&self.selection.episodes[i]);
        }
        let settings = &self.settings;
        let (gate, reasoner, tagger) = self.backends(lease)?;
        let total = self.selection.episodes.len();
        let maps_dir = settings.maps_on(total).then(|| scratch.join(FileKind::Map.dir()));
        if let Some(dir) = &maps_dir {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let recordings_dir =
            settings.record_on(total).then(|| scratch.join(FileKind::Recording.dir()));
        let run_config = serde_json::to_value(manifest)?;
        let shared = super::runner::Shared {
            agent: settings.agent,
            sim: settings.sim.clone(),
            seed: settings.seed,
            reasoner: Arc::clone(&reasoner),
            tagger,
            scenes: &self.selection.scenes,
            maps_dir,
            recordings_dir,
            recording: settings.recording_options(),
            live: None,
            run_config: &run_config,
            stop: &self.cancel.0,
            price: settings.price,
            gate: gate.clone(),
        };
        let (tx, rx) = std::sync::mpsc::channel();
        let threads = settings.concurrency.min(todo.len());
        super::runner::run_workers_on(&shared, &self.runtime, &todo, threads, &tx);
        drop(tx);
        let lines: Vec<EpisodeLine> = rx.into_iter().collect();
        let files = take_files(scratch, &lines)?;
        let budget = gate.as_deref().map(BudgetUse::of);
        Ok(ChunkResult {
            lines,
            files,
            budget,
            served_models: super::served_models(&reasoner.info()),
        })
    }

    /// The backends of a chunk: those built once without a lease, gated ones with.
    #[allow(clippy::type_complexity, reason = "a gate and the backends behind it")]
    fn backends(
        &self,
        lease: Option<Lease>,
    ) -> anyhow::Result<(Option<Arc<RequestGate>>, Arc<dyn Reasoner>, Option<Arc<dyn Tagger>>)>
    {
        let settings = &self.settings;
        let gate = match lease {
            None => None,
            Some(l) => super::budget::gate_of(settings, l.requests, l.usd.filter(|u| *u > 0.0))
                .context("the chunk's budget lease")?,
        };
        let Some(gate) = gate else {
            return Ok((None, Arc::clone(&self.reasoner), self.tagger.clone()));
        };
        let (reasoner, tagger) = super::budget::build_backends(
            &settings.backends,
            settings.agent.modules.semantic_grounding,
            Some(&gate),
        )?;
        Ok((Some(gate), reasoner, tagger))
    }

    /// Whether [`ChunkRunner::cancel_token`] was cancelled.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.0.load(Ordering::SeqCst)
    }
}

/// Reads the maps and recordings of `lines`' episodes from `scratch` and removes them there.
fn take_files(scratch: &Path, lines: &[EpisodeLine]) -> anyhow::Result<Vec<EpisodeFile>> {
    let mut files = Vec::new();
    for line in lines {
        for kind in [FileKind::Map, FileKind::Recording] {
            let path = kind.path(scratch, &line.episode_id);
            match std::fs::read(&path) {
                Ok(bytes) => {
                    let _ = std::fs::remove_file(&path);
                    files.push(EpisodeFile { episode_id: line.episode_id.clone(), kind, bytes });
                }
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
            }
        }
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(out: Option<PathBuf>, limit: usize) -> EvalOptions {
        let agent = rememnav_agent::AgentConfig { max_steps: 4, ..Default::default() };
        EvalOptions {
            limit: Some(limit),
            agent,
            width: 96,
            height: 72,
            concurrency: Some(2),
            out,
            record: Some(true),
            maps: Some(true),
            ..EvalOptions::default()
        }
    }

    fn stripped(mut line: EpisodeLine) -> EpisodeLine {
        line.wall_s = 0.0;
        line.timings_s.clear();
        line.step_timings_ms.clear();
        line
    }

    /// Three chunks run by a worker and written by a driver give the lines, maps and recordings
    /// of the run in one process; a second result of an episode is dropped.
    #[test]
    fn chunks_run_elsewhere_make_the_run_of_one_process() {
        let dir = tempfile::tempdir().unwrap();
        let local = super::super::Evaluation::prepare(&options(Some(dir.path().join("local")), 5))
            .unwrap()
            .run(|_| {})
            .unwrap();

        let execution = ExecutionSection {
            engine: "test".into(),
            workers: 1,
            hosts: vec!["here".into()],
            chunk_episodes: Some(2),
            ..ExecutionSection::default()
        };
        let out = dir.path().join("distributed");
        let mut collector = Collector::prepare(&options(Some(out.clone()), 5), execution).unwrap();
        let runner = ChunkRunner::new(&options(None, 5)).unwrap();
        let ids: Vec<String> = collector.pending().into_iter().map(|p| p.episode_id).collect();
        assert_eq!(ids.len(), 5);
        let scratch = tempfile::tempdir().unwrap();
        let mut events = 0;
        for chunk in ids.chunks(2) {
            let result = runner.run(collector.manifest(), chunk, None, scratch.path()).unwrap();
            assert_eq!(result.files.len(), 2 * chunk.len(), "a map and a recording each");
            let bytes = result.encode().unwrap();
            assert_eq!(ChunkResult::decode(&bytes).unwrap(), result);
            let outcome = collector.accept_chunk(chunk, &bytes, None).unwrap();
            assert!(outcome.retry.is_empty());
            events += outcome.events.len();
            // The same result again: nothing written twice.
            let again = collector.accept_chunk(chunk, &bytes, None).unwrap();
            assert!(again.events.is_empty() && again.retry.is_empty());
        }
        assert_eq!(events, 5);
        // The scratch directory is left empty of files.
        let left: Vec<_> = walk(scratch.path());
        assert!(left.is_empty(), "{left:?}");
        let report = collector.finish(None, None).unwrap();
        assert_eq!(report.stop, StopCause::Completed);
        let a: Vec<EpisodeLine> = local.episodes.into_iter().map(stripped).collect();
        let b: Vec<EpisodeLine> = report.episodes.into_iter().map(stripped).collect();
        assert_eq!(a, b);
        assert_eq!(local.summary.sr, report.summary.sr);
        assert_eq!(local.summary.spl, report.summary.spl);
        let lines = std::fs::read_to_string(out.join(EPISODES_FILE)).unwrap();
        assert_eq!(lines.lines().count(), 5);
        // The same files, by name; the maps byte for byte (the recordings hold timings).
        let names = |root: &Path| -> Vec<String> {
            walk(root)
                .into_iter()
                .filter(|p| p.contains("maps/") || p.contains("recordings/"))
                .collect()
        };
        let local_dir = dir.path().join("local");
        assert_eq!(names(&local_dir), names(&out));
        let maps = names(&out);
        for name in maps.iter().filter(|n| Path::new(n).extension().is_some_and(|e| e == "png")) {
            assert_eq!(
                std::fs::read(local_dir.join(name)).unwrap(),
                std::fs::read(out.join(name)).unwrap(),
                "{name}"
            );
        }
        let manifest = RunManifest::read(&out.join(super::super::CONFIG_FILE)).unwrap();
        assert_eq!(manifest.run.execution.engine, "test");
        assert!(manifest.differences(&report.manifest, Scope::Resume).is_empty());
    }

    fn walk(root: &Path) -> Vec<String> {
        let mut out = Vec::new();
        let mut stack = vec![root.to_path_buf()];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    stack.push(path);
                } else {
                    out.push(path.strip_prefix(root).unwrap().display().to_string());
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn a_worker_with_other_options_or_unknown_episodes_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let collector = Collector::prepare(
            &options(Some(dir.path().join("run")), 3),
            ExecutionSection::default(),
        )
        .unwrap();
        let mut other = options(None, 3);
        other.agent.max_steps = 5;
        let runner = ChunkRunner::new(&other).unwrap();
        let ids = vec![collector.pending()[0].episode_id.clone()];
        let err = runner.run(collector.manifest(), &ids, None, dir.path()).unwrap_err();
        assert!(err.to_string().contains("agent.max_steps"), "{err}");
        let runner = ChunkRunner::new(&options(None, 3)).unwrap();
        let err = runner
            .run(collector.manifest(), &["no-such-episode".to_owned()], None, dir.path())
            .unwrap_err();
        assert!(err.to_string().contains("\"no-such-episode\" is not selected"), "{err}");
    }

    #[test]
    fn a_failed_chunk_writes_error_lines_that_resume_runs_again() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let mut collector =
            Collector::prepare(&options(Some(out.clone()), 3), ExecutionSection::default())
                .unwrap();
        let ids: Vec<String> = collector.pending().into_iter().map(|p| p.episode_id).collect();
        let events = collector.fail_chunk(&ids[..2], None, "the task failed 4 times").unwrap();
        assert_eq!(events.len(), 2);
        assert_eq!(collector.pending().len(), 1);
        let report = collector.finish(None, None).unwrap();
        assert_eq!((report.summary.episodes, report.summary.selected), (2, 3));
        assert!(!report.summary.complete);
        let kinds: Vec<_> = report.episodes.iter().map(|l| l.error_kind).collect();
        assert_eq!(kinds, [Some(ErrorKind::Internal); 2]);
        // Resumed: the failed ones are pending again.
        let collector =
            Collector::prepare(&options(Some(out), 3), ExecutionSection::default()).unwrap();
        assert!(collector.resumed());
        assert_eq!(collector.pending().len(), 3);
    }

    #[test]
    fn distributed_runs_do_not_take_answer_logs() {
        let mut o = options(None, 2);
        o.record_answers = true;
        let err = Collector::prepare(&o, ExecutionSection::default()).unwrap_err();
        assert!(err.to_string().contains("record_answers and replay"), "{err}");
    }

    #[test]
    fn chunk_results_refuse_bad_lengths_and_magic() {
        let result = ChunkResult {
            lines: Vec::new(),
            files: vec![EpisodeFile {
                episode_id: "e".into(),
                kind: FileKind::Map,
                bytes: vec![1, 2, 3],
            }],
            budget: None,
            served_models: vec!["m".into()],
        };
        let bytes = result.encode().unwrap();
        assert_eq!(ChunkResult::decode(&bytes).unwrap(), result);
        let err = |b: &[u8]| ChunkResult::decode(b).unwrap_err().to_string();
        assert!(err(b"nonsense").contains("starts with"));
        assert!(err(&bytes[..10]).contains("cut off"));
        assert!(err(&bytes[..bytes.len() - 1]).contains("add up to 3 bytes but 2"));
        let mut long = bytes.clone();
        long[8..16].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(err(&long).contains("header is 18446744073709551615 bytes"));
        let mut header = bytes[..16].to_vec();
        let json = br#"{"lines":[],"files":[],"budget":null,"served_models":[],"extra":1}"#;
        header[8..16].copy_from_slice(&(json.len() as u64).to_le_bytes());
        header.extend_from_slice(json);
        assert!(err(&header).contains("unknown field `extra`"), "{}", err(&header));
    }

    fn pool(max_requests: Option<u64>, max_usd: Option<f64>) -> LeasePool {
        LeasePool::new(max_requests, max_usd, 1)
    }

    #[allow(clippy::unnecessary_wraps, reason = "the shape `settle` takes")]
    fn used(requests: u64, usd: f64) -> Option<BudgetUse> {
        Some(BudgetUse { requests, usd, refusals: 0, exhausted: false })
    }

    #[test]
    fn leases_share_out_what_is_left_and_never_exceed_the_budget() {
        // 10 requests over 4 free slots, one-request episodes: 10/4 → 2, then 8/3 → 2, 6/2 → 3,
        // 3/1 → 3.
        let mut p = pool(Some(10), None);
        let leases: Vec<u64> =
            (1..=4).rev().map(|s| p.lease(s, 1).unwrap().requests.unwrap()).collect();
        assert_eq!(leases, [2, 2, 3, 3]);
        assert!(!p.can_lease(), "all 10 are out");
        assert!(p.lease(1, 1).is_none());
        // The first chunk spent 1 of its 2: 1 comes back.
        p.settle(Lease { requests: Some(2), usd: None }, used(1, 0.0));
        assert_eq!(p.lease(1, 1).unwrap().requests, Some(1));
        // A failed chunk spends its whole lease; a report above the lease is bounded by it.
        p.settle(Lease { requests: Some(2), usd: None }, None);
        p.settle(Lease { requests: Some(3), usd: None }, used(99, 0.0));
        p.settle(Lease { requests: Some(3), usd: None }, used(0, 0.0));
        p.settle(Lease { requests: Some(1), usd: None }, used(1, 0.0));
        // Spent: 1 + 2 + 3 + 0 + 1 = 7 of 10.
        assert_eq!(p.usage().requests, 7);
        assert!(!p.usage().exhausted);
        assert_eq!(p.lease(2, 1).unwrap().requests, Some(1), "3 left over 2 slots: at least one");
        // The cost cap alike: $1 over 4 slots → $0.25.
        let mut p = pool(None, Some(1.0));
        let l = p.lease(4, 1).unwrap();
        assert_eq!(l, Lease { requests: None, usd: Some(0.25) });
        p.settle(l, used(0, 0.25));
        assert!((p.lease(3, 1).unwrap().usd.unwrap() - 0.25).abs() < 1e-12, "$0.75 over 3");
        let mut p = pool(None, Some(1.0));
        let l = p.lease(1, 1).unwrap();
        p.settle(l, used(3, 1.0));
        assert!(p.usage().exhausted && !p.can_lease());
    }

    fn finished(requests: u32, usd: f64) -> EpisodeLine {
        let options = options(None, 1);
        let selection = super::super::source::select(&options.settings().unwrap()).unwrap();
        let mut line = super::super::runner::error_line_of(
            0,
            &selection.episodes[0],
            String::new(),
            ErrorKind::Internal,
            0.0,
        );
        line.error = None;
        line.error_kind = None;
        line.stop_reason = StopReason::Timeout;
        line.stats.vlm_requests = requests;
        line.cost_usd = Some(usd);
        line
    }

    #[test]
    fn near_the_end_leases_cover_whole_episodes_instead_of_splitting_thin() {
        // 30 requests over 16 slots, episodes of 8 requests before any finished (prior 8): a
        // 2-episode chunk gets 16, the next 14 (all that is left), then none.
        let mut p = pool(Some(30), None);
        p.prior_requests = 8;
        assert_eq!(p.lease(16, 2).unwrap().requests, Some(16));
        assert_eq!(p.lease(15, 2).unwrap().requests, Some(14));
        assert!(p.lease(14, 2).is_none());
        // Learned: the most a finished episode took (12), not the prior; cut-short and failed
        // episodes teach nothing.
        let mut p = pool(Some(1000), Some(10.0));
        p.prior_requests = 8;
        p.observe(&finished(12, 0.5));
        p.observe(&finished(6, 0.2));
        let mut cut = finished(99, 9.0);
        cut.stop_reason = StopReason::Budget;
        p.observe(&cut);
        assert_eq!((p.episode_requests, p.episode_usd), (Some(12), Some(0.5)));
        // Plenty left: the fair share (1000/10 = 100, $1) beats the need (2 × 12, 2 × $0.5).
        let l = p.lease(10, 2).unwrap();
        assert_eq!(l.requests, Some(100));
        assert!((l.usd.unwrap() - 1.0).abs() < 1e-12);
        // Little left: the need (24 requests, $1) over the share, as far as what is left goes.
        let mut p = pool(Some(40), Some(1.5));
        p.episode_requests = Some(12);
        p.episode_usd = Some(0.5);
        let l = p.lease(10, 2).unwrap();
        assert_eq!(l.requests, Some(24));
        assert!((l.usd.unwrap() - 1.0).abs() < 1e-12);
        let l = p.lease(9, 2).unwrap();
        assert_eq!(l.requests, Some(16), "40 − 24 left");
        assert!((l.usd.unwrap() - 0.5).abs() < 1e-12, "$1.5 − $1 left");
        assert!(p.lease(8, 2).is_none());
    }
}
