//! The evaluation library: [`EvalOptions`] → [`Evaluation`] (a prepared run, with progress
//! events and a [`CancelToken`]) → [`EvalReport`] (the typed summary and per-episode results).
//!
//! An evaluation writes a resumable run directory (`config.json`, the [`RunManifest`];
//! `episodes.jsonl`, one [`EpisodeLine`] per finished episode; `summary.json`, the
//! [`Summary`]; maps and recordings). It installs no signal handler, never exits the process and
//! prints nothing: the command line maps Ctrl-C to the token and prints the report, the Python
//! wheel raises `KeyboardInterrupt`, an embedding program does what it likes. Logs go through
//! `tracing`.
//!
//! ```no_run
//! use rememnav::{EvalOptions, Evaluation};
//!
//! let options = EvalOptions { limit: Some(5), out: Some("runs/five".into()), ..EvalOptions::default() };
//! let evaluation = Evaluation::prepare(&options)?;
//! let report = evaluation.run(|event| eprintln!("{event:?}"))?;
//! println!("SR {:.3} over {} episodes", report.summary.sr, report.summary.episodes);
//! # anyhow::Ok(())
//! ```

mod budget;
pub(crate) mod choices;
pub(crate) mod distributed;
pub(crate) mod fuzzing;
pub(crate) mod hook;
pub(crate) mod lock;
pub(crate) mod manifest;
mod maps;
pub(crate) mod noise;
pub(crate) mod options;
mod plot;
pub(crate) mod prices;
pub(crate) mod results;
mod runner;
pub(crate) mod settings;
mod shard;
mod source;
pub(crate) mod stats;
pub(crate) mod sweep;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, bail};
use rememnav_agent::{Agent, Reasoner, Tagger};

use manifest::Scope;
use results::{Durability, read_lines, resume_lines};
use settings::EvalSettings;

/// The run directory's files.
pub(crate) const CONFIG_FILE: &str = "config.json";
pub(crate) const EPISODES_FILE: &str = "episodes.jsonl";
pub(crate) const SUMMARY_FILE: &str = "summary.json";
pub(crate) const ANSWERS_FILE: &str = "answers.jsonl";

/// Episodes in a row failing on a backend server before the run stops.
pub const MAX_BACKEND_FAILURES_IN_A_ROW: usize = 5;

/// Asks a running evaluation to stop: no episode starts after [`CancelToken::cancel`], the
/// episodes in flight finish and are written, and the report says
/// [`StopCause::Cancelled`]. Cheap to clone; clones share the flag.
#[derive(Debug, Clone, Default)]
pub struct CancelToken(Arc<AtomicBool>);

impl CancelToken {
    /// A token not yet cancelled.
    pub fn new() -> Self {
        Self::default()
    }

    /// Cancels; returns whether it was cancelled already (a second Ctrl-C, say).
    pub fn cancel(&self) -> bool {
        self.0.swap(true, Ordering::SeqCst)
    }

    /// Whether [`CancelToken::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// What an evaluation reports while it runs.
#[derive(Debug, Clone)]
pub enum EvalEvent {
    /// The run starts: `done` episodes of `total` are already in the run directory (resumed).
    Started {
        /// The run directory.
        run_dir: PathBuf,
        /// Episodes selected.
        total: usize,
        /// Of which already finished (a resumed run).
        done: usize,
        /// Of which successful.
        successes: usize,
        /// Whether the run directory held a run that this one resumes.
        resumed: bool,
    },
    /// An episode ended and its line was written.
    Episode {
        /// Its result line.
        line: Box<EpisodeLine>,
        /// Episodes finished (scored) so far, the resumed ones included.
        done: usize,
        /// Of which successful.
        successes: usize,
        /// Episodes selected.
        total: usize,
    },
    /// No more episodes start; the ones in flight finish.
    Stopping {
        /// Why.
        cause: StopCause,
    },
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StopCause {
    /// Every selected episode has a result.
    Completed,
    /// [`CancelToken::cancel`] was called.
    Cancelled,
    /// The request or cost budget was spent.
    Budget,
    /// [`MAX_BACKEND_FAILURES_IN_A_ROW`] episodes in a row failed on a model server; the last
    /// error.
    BackendFailures(String),
}

/// A finished (or stopped) evaluation: its summary, as `summary.json`, and the latest result of
/// every episode that has one, in episode order.
#[derive(Debug, Clone)]
pub struct EvalReport {
    /// The run directory.
    pub run_dir: PathBuf,
    /// What produced the run.
    pub manifest: RunManifest,
    /// The summary (`summary.json`).
    pub summary: Summary,
    /// The result lines, in episode order.
    pub episodes: Vec<EpisodeLine>,
    /// Why it ended.
    pub stop: StopCause,
    /// Model-server requests sent and estimated cost, when a budget was set.
    pub budget: Option<BudgetUse>,
}

/// What a budget let through.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetUse {
    /// Requests sent.
    pub requests: u64,
    /// Estimated cost (US dollars).
    pub usd: f64,
    /// Requests refused by the budget.
    pub refusals: u64,
    /// Whether the budget is spent.
    pub exhausted: bool,
}

impl BudgetUse {
    /// What `gate` let through so far.
    pub(crate) fn of(gate: &rememnav_agent::http::RequestGate) -> Self {
        Self {
            requests: gate.requests(),
            usd: gate.spent_usd(),
            refusals: gate.refusals(),
            exhausted: gate.exhausted(),
        }
    }
}

impl EvalReport {
    /// `Ok` when every selected episode has a result; otherwise the error `rememnav eval`
    /// exits with, saying how to resume.
    ///
    /// # Errors
    /// When the run stopped early (cancelled, budget spent, a server down).
    pub fn ensure_complete(&self) -> anyhow::Result<()> {
        let out = self.run_dir.display();
        let total = self.manifest.episodes.selected;
        if let StopCause::BackendFailures(err) = &self.stop {
            bail!(
                "stopped after {MAX_BACKEND_FAILURES_IN_A_ROW} episodes in a row failed on a \
                 model server (last: {err}); results so far are in {out}; fix the server and \
                 resume with the same options and --out {out} (failed episodes run again)"
            );
        }
        if let Some(b) = self.budget.filter(|b| b.exhausted || b.refusals > 0)
            && !self.summary.complete
        {
            let run = &self.manifest.run;
            bail!(
                "stopped at the request budget: {} model-server requests sent, ${:.4} estimated \
                 (--max-requests {}, --max-usd {}) after {} of {total} episodes, {} more cut \
                 short (not scored); resume with the same options, a larger budget and --out \
                 {out}",
                b.requests,
                b.usd,
                run.max_requests.map_or_else(|| "-".to_owned(), |n| n.to_string()),
                run.max_usd.map_or_else(|| "-".to_owned(), |x| x.to_string()),
                self.summary.episodes,
                self.summary.budget_cut,
            );
        }
        if !self.summary.complete {
            bail!(
                "interrupted after {} of {total} episodes (results so far are in {out}); resume \
                 with the same options and --out {out}",
                self.summary.episodes,
            );
        }
        Ok(())
    }
}

pub use choices::{NoiseChoice, ReasonerChoice, ReplayMissingChoice, TaggerChoice};
pub use distributed::{
    BadChunk, ChunkOutcome, ChunkResult, ChunkRunner, Collector, EpisodeFile, FileKind, Lease,
    LeaseOffer, MAX_CHUNK_EPISODES, MAX_CHUNK_FILE_BYTES, PendingEpisode,
};
pub use manifest::{
    AnswersSection, Build, CameraProtocol, EpisodeSetId, EpisodesSection, ExecutionSection,
    OracleSection, PricesSection, Protocol, ReasonerSection, ReplaySection, RunManifest,
    RunSection, SimSection, SourceSection, TaggerSection, Versions,
};
pub use noise::NoiseModel;
pub use options::{
    BackendOptions, EpisodeChoice, EvalOptions, MAX_CONCURRENCY, MAX_OPTIONS_JSON_BYTES, OPTIONS,
    OptionError, OptionSpec, ReplayOptions,
};
pub use prices::Price;
pub use results::{CategoryRow, EpisodeLine, ErrorKind, Latency, Row, StopReason, Summary, Totals};
pub use runner::{STUCK_DISTANCE_M, STUCK_WINDOW_STEPS};
pub use shard::{MAX_SHARDS, Shard, ShardSource};
pub use stats::Interval;
pub use sweep::{
    CellValue, MAX_CELLS, MAX_PARAMS, MAX_VALUES, SWEEP_CSV, SWEEP_JSON, SWEEP_PNG, SWEEP_SVG,
    SWEEPABLE, Sweep, SweepCell, SweepParam, SweepReport, SweepRow,
};

/// A prepared evaluation: options checked, backends built, episodes selected, the run
/// directory locked and its manifest written (or a resumed run's checked). [`Evaluation::run`]
/// runs what is left.
pub struct Evaluation {
    setup: Setup,
    /// The run directory and what is written to it.
    collector: distributed::Collector,
    cancel: CancelToken,
    /// The live view the episodes stream to (`--live`).
    live: Option<hook::LiveView>,
}

impl std::fmt::Debug for Evaluation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluation")
            .field("run_dir", &self.collector.run_dir())
            .field("selected", &self.setup.selection.episodes.len())
            .field("pending", &self.collector.pending().len())
            .finish_non_exhaustive()
    }
}

/// The checked settings, the backends (behind the budget's gate, with replay) and the episodes
/// of a run.
struct Setup {
    settings: EvalSettings,
    gate: Option<Arc<rememnav_agent::http::RequestGate>>,
    reasoner: Arc<dyn Reasoner>,
    tagger: Option<Arc<dyn Tagger>>,
    replay: Option<Arc<rememnav_agent::replay::Replay>>,
    selection: source::Selection,
}

/// What [`prepare_backends`] gives.
struct Prepared {
    setup: Setup,
    /// The selection's identity (before the shard).
    set: EpisodeSetId,
    /// The manifest of the run replayed (`--replay`).
    recorded: Option<RunManifest>,
}

/// Checks the options, builds the backends (with replay) and selects the episodes.
fn prepare_backends(options: &EvalOptions) -> anyhow::Result<Prepared> {
    let settings = options.settings()?;
    let gate = budget::gate(&settings)?;
    let (reasoner, tagger) = budget::build_backends(
        &settings.backends,
        settings.agent.modules.semantic_grounding,
        gate.as_ref(),
    )?;
    // Replay: every query is answered from the recording; the backends above answer only what
    // is missing, with `ReplayMissingChoice::Live`.
    let mut replay = None;
    let mut recorded_manifest = None;
    let (reasoner, tagger) = match &settings.replay {
        None => (reasoner, tagger),
        Some((dir, missing)) => {
            let entries = rememnav_agent::replay::AnswerLog::read(&dir.join(ANSWERS_FILE))
                .map_err(|e| anyhow::anyhow!("--replay: {e}"))?;
            let recorded = RunManifest::read(&dir.join(CONFIG_FILE)).context("--replay")?;
            tracing::info!("replaying {} recorded exchanges from {}", entries.len(), dir.display());
            let policy = match missing {
                ReplayMissingChoice::Fail => rememnav_agent::replay::MissingPolicy::Fail,
                ReplayMissingChoice::Live => rememnav_agent::replay::MissingPolicy::Live,
            };
            let r = Arc::new(rememnav_agent::replay::Replay::new(
                entries,
                recorded.reasoner.info.clone(),
                policy,
                Some(reasoner),
                tagger.clone(),
            ));
            replay = Some(Arc::clone(&r));
            recorded_manifest = Some(recorded);
            let t: Option<Arc<dyn Tagger>> = tagger.map(|_| Arc::clone(&r) as Arc<dyn Tagger>);
            (r as Arc<dyn Reasoner>, t)
        }
    };
    // Every worker makes its own agent; one here checks the configuration before any work.
    Agent::new(settings.agent, Arc::clone(&reasoner), tagger.clone())?;
    let mut selection = source::select(&settings)?;
    let set = episode_set(&settings, &selection)?;
    if let Some(shard) = settings.shard {
        selection.episodes.retain(|e| shard.keeps(e.index));
        if selection.episodes.is_empty() {
            bail!(
                "shard {}/{} of this selection is empty (it has fewer episodes than shards)",
                shard.index,
                shard.count
            );
        }
    }
    Ok(Prepared {
        setup: Setup { settings, gate, reasoner, tagger, replay, selection },
        set,
        recorded: recorded_manifest,
    })
}

/// The expected requests, tokens and cost of the run `options` describe, from the per-step
/// averages of the run directory `from` (a pilot): `rememnav eval --estimate`.
///
/// # Errors
/// When the options are invalid or `from` cannot be read.
pub(crate) fn estimate(options: &EvalOptions, from: &Path) -> anyhow::Result<String> {
    let Prepared { setup, .. } = prepare_backends(options)?;
    let total = setup.selection.episodes.len();
    prices::estimate(&read_lines(&from.join(EPISODES_FILE))?, from, &setup.settings, total)
}

impl Evaluation {
    /// Checks `options`, builds the backends, selects the episodes, then locks the run
    /// directory and writes its manifest, or checks that the run it holds has the same one
    /// (then this run resumes it: episodes with a result are kept, those that ended in an error
    /// run again).
    ///
    /// # Errors
    /// An invalid option (an [`OptionError`] for a value out of bounds), an episode file or
    /// scene that cannot be read, a backend that cannot be set up, a run directory that is
    /// locked by another run or holds a run with another manifest (naming the fields).
    pub fn prepare(options: &EvalOptions) -> anyhow::Result<Self> {
        let Prepared { mut setup, set, recorded } = prepare_backends(options)?;
        let settings = &setup.settings;
        let total = setup.selection.episodes.len();
        let tagger_info = setup.tagger.as_ref().map(|t| t.info());
        let manifest = settings.manifest(total, set, &setup.reasoner.info(), tagger_info.as_ref());
        if let Some(recorded) = &recorded {
            warn_replay_differences(recorded, &manifest);
        }
        let collector = distributed::Collector::create(
            settings,
            &setup.selection,
            manifest,
            &setup.reasoner.info(),
        )?;

        // Record: every exchange, appended to answers.jsonl as it happens.
        if settings.record_answers {
            let path = collector.run_dir().join(ANSWERS_FILE);
            let log = Arc::new(
                rememnav_agent::replay::AnswerLog::open(&path)
                    .with_context(|| format!("opening {}", path.display()))?,
            );
            let r = rememnav_agent::replay::Recorder::reasoner(
                Arc::clone(&setup.reasoner),
                Arc::clone(&log),
            );
            setup.reasoner = Arc::new(r);
            setup.tagger = setup.tagger.take().map(|t| {
                Arc::new(rememnav_agent::replay::Recorder::tagger(t, Arc::clone(&log)))
                    as Arc<dyn Tagger>
            });
        }
        Ok(Self { setup, collector, cancel: CancelToken::new(), live: None })
    }

    /// Streams the run's episodes to `live`, one at a time (`rememnav eval --live`).
    #[cfg(feature = "cli")]
    pub(crate) fn with_live(mut self, live: hook::LiveView) -> Self {
        self.live = Some(live);
        self
    }

    /// The token that stops this evaluation (clone it before [`Evaluation::run`]).
    pub fn cancel_token(&self) -> CancelToken {
        self.cancel.clone()
    }

    /// The run's manifest, as written to `config.json`.
    pub fn manifest(&self) -> &RunManifest {
        self.collector.manifest()
    }

    /// The run directory.
    pub fn run_dir(&self) -> &Path {
        self.collector.run_dir()
    }

    /// Runs the episodes without a result, `on_event` seeing each as it is written, then writes
    /// `summary.json`. A run that stops early (cancelled, budget spent, a server down) still
    /// returns its report, with [`EvalReport::stop`] saying why; see
    /// [`EvalReport::ensure_complete`].
    ///
    /// # Errors
    /// When a result line or the summary cannot be written (the episodes in flight are then
    /// stopped as for a cancel).
    #[allow(clippy::too_many_lines, reason = "the run's steps in order; each is a call")]
    pub fn run(self, mut on_event: impl FnMut(&EvalEvent)) -> anyhow::Result<EvalReport> {
        let Self {
            setup: Setup { settings, gate, reasoner, tagger, replay, selection },
            mut collector,
            cancel,
            live,
        } = self;
        let todo: Vec<&source::EvalEpisode> = selection
            .episodes
            .iter()
            .filter(|e| collector.is_pending(&e.episode.episode_id))
            .collect();
        let out = collector.run_dir().to_path_buf();
        let total = selection.episodes.len();
        if collector.resumed() {
            tracing::info!(
                "resuming {}: {} of {total} episodes done, {} to run",
                out.display(),
                total - todo.len(),
                todo.len()
            );
        } else {
            tracing::info!("run directory: {}", out.display());
        }
        on_event(&collector.started());
        let run_config = serde_json::to_value(collector.manifest())?;
        let shared = runner::Shared {
            agent: settings.agent,
            sim: settings.sim.clone(),
            seed: settings.seed,
            reasoner: Arc::clone(&reasoner),
            tagger,
            scenes: &selection.scenes,
            maps_dir: collector.maps_dir.clone(),
            recordings_dir: collector.recordings_dir.clone(),
            recording: settings.recording_options(),
            live,
            run_config: &run_config,
            stop: &cancel.0,
            price: settings.price,
            gate: gate.clone(),
        };
        // The workers stop on the token; the run's own reasons to stop set it too, and the
        // collector remembers which came first.
        let mut write_error = None;
        if !todo.is_empty() {
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::scope(|scope| {
                let (shared, todo) = (&shared, &todo);
                scope.spawn(move || runner::run_workers(shared, todo, settings.concurrency, &tx));
                for line in rx {
                    if write_error.is_some() {
                        continue;
                    }
                    if cancel.is_cancelled() {
                        collector.stop(StopCause::Cancelled).iter().for_each(&mut on_event);
                    }
                    match collector.accept_line(line, Vec::new()) {
                        Ok(events) => events.iter().for_each(&mut on_event),
                        Err(e) => {
                            cancel.0.store(true, Ordering::SeqCst);
                            write_error = Some(e);
                        }
                    }
                    if collector.stop_cause().is_some() {
                        cancel.0.store(true, Ordering::SeqCst);
                    }
                }
            });
        }
        // Cancelled while the last episodes in flight ran: no line came after it.
        if cancel.is_cancelled() {
            collector.stop(StopCause::Cancelled).iter().for_each(&mut on_event);
        }
        if let Some(e) = write_error {
            return Err(e);
        }
        if let Some(replay) = &replay {
            let missing = replay.missing();
            if !missing.is_empty() {
                tracing::warn!(
                    "{} queries were not in the recording (first: {}); the code, prompts or \
                     options differ from the recorded run's",
                    missing.len(),
                    missing[0]
                );
            }
        }
        collector.note_served_models(&reasoner.info());
        collector.finish(gate.as_deref().map(BudgetUse::of), None)
    }
}

/// Warns, naming the fields, when the run replayed had other options than this one (the
/// replaying reasoner and the replay itself aside): its recording then lacks some queries.
fn warn_replay_differences(recorded: &RunManifest, now: &RunManifest) {
    let differing: Vec<String> = recorded
        .differences(now, Scope::Resume)
        .into_iter()
        .filter(|k| !k.starts_with("answers") && !k.starts_with("reasoner.info"))
        .collect();
    if !differing.is_empty() {
        tracing::warn!(
            "--replay: this run's options differ from the recorded run's ({}); queries they \
             change are not in the recording",
            differing.join(", ")
        );
    }
}

/// The latest line of each selected episode in `path` that has a result (an episode whose
/// latest line is an error runs again).
fn done_lines(path: &Path, selection: &source::Selection) -> anyhow::Result<Vec<EpisodeLine>> {
    let selected: BTreeSet<&str> =
        selection.episodes.iter().map(|e| e.episode.episode_id.as_str()).collect();
    let mut latest: BTreeMap<String, EpisodeLine> = BTreeMap::new();
    for line in resume_lines(path)? {
        if !selected.contains(line.episode_id.as_str()) {
            bail!(
                "{EPISODES_FILE} has episode {:?}, which this run does not select: {}",
                line.episode_id,
                path.display()
            );
        }
        latest.insert(line.episode_id.clone(), line);
    }
    let retried = latest.values().filter(|l| l.error.is_some()).count();
    if retried > 0 {
        tracing::info!("{retried} episodes that ended in an error run again");
    }
    Ok(latest.into_values().filter(|l| l.error.is_none()).collect())
}

/// `runs/eval-<UTC time>`, made unique with a suffix if it exists.
fn fresh_run_dir() -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let stamp = format!(
        "eval-{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    );
    let base = Path::new("runs").join(&stamp);
    let mut dir = base.clone();
    let mut n = 2;
    while dir.exists() {
        dir = Path::new("runs").join(format!("{stamp}-{n}"));
        n += 1;
    }
    dir
}

/// Writes `value` as pretty JSON to `path` by atomic rename: a reader (or a crash) sees the old
/// file or the new one, never a mix. With [`Durability::Synced`] the directory is synced too, so
/// that the rename itself survives a power loss.
pub(crate) fn write_json(
    path: &Path,
    value: &impl serde::Serialize,
    durability: Durability,
) -> anyhow::Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value)?;
    bytes.push(b'\n');
    rememnav_sim::format::write_atomically(path, &bytes)?;
    if durability == Durability::Synced {
        sync_parent(path)?;
    }
    Ok(())
}

/// Syncs the directory holding `path` (its entries: a rename or a new file).
fn sync_parent(path: &Path) -> anyhow::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    // Directories open read-only and sync on Unix; elsewhere renames are made durable by the
    // file system itself and opening a directory fails, which is not an error here.
    #[cfg(unix)]
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .with_context(|| format!("syncing the directory {}", dir.display()))?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// The model ids an HTTP reasoner's server reported (its info's `served_models`).
fn served_models(info: &rememnav_agent::BackendInfo) -> Vec<String> {
    info.settings
        .get("served_models")
        .and_then(serde_json::Value::as_array)
        .map(|a| a.iter().filter_map(|v| v.as_str().map(str::to_owned)).collect())
        .unwrap_or_default()
}

/// The episode set of the selection (before any shard): its name, a content hash and its count.
fn episode_set(
    settings: &EvalSettings,
    selection: &source::Selection,
) -> anyhow::Result<EpisodeSetId> {
    let name = match &settings.source {
        settings::EpisodeSource::Builtin => "builtin".to_owned(),
        settings::EpisodeSource::File { path, .. } => path
            .file_name()
            .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned()),
    };
    let mut text = String::new();
    for e in &selection.episodes {
        text.push_str(&serde_json::to_string(&e.episode)?);
        text.push('\n');
    }
    Ok(EpisodeSetId {
        name,
        hash: rememnav_agent::openai::prompts::text_hash(&text),
        count: selection.episodes.len(),
    })
}

/// Takes the run directory's lock, then writes `config.json` for a fresh run or checks that a
/// resumed run's matches; returns the lock (held for the run) and whether the run resumes.
fn prepare_run_dir(
    out: &Path,
    manifest: &RunManifest,
    durability: Durability,
) -> anyhow::Result<(lock::RunLock, bool)> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the run directory {}", out.display()))?;
    let held = lock::RunLock::acquire(out, "eval")?;
    let config_path = out.join(CONFIG_FILE);
    if config_path.exists() {
        let old = RunManifest::read(&config_path).with_context(|| {
            format!(
                "the run directory holds a run this version cannot resume; use another --out: {}",
                out.display()
            )
        })?;
        let differing = old.differences(manifest, Scope::Resume);
        if !differing.is_empty() {
            bail!(
                "the run directory holds a run with a different configuration (differing keys: \
                 {}); use another --out or the same options as that run: {}",
                differing.join(", "),
                config_path.display()
            );
        }
        if old.versions.build != manifest.versions.build {
            tracing::warn!(
                "resuming a run started by another build ({} now, {} then): its episodes mix \
                 results of both",
                manifest.versions.build.git_revision,
                old.versions.build.git_revision
            );
        }
        return Ok((held, true));
    }
    if out.join(EPISODES_FILE).exists() {
        bail!(
            "{EPISODES_FILE} has episode results but no {CONFIG_FILE}; refusing to mix runs: {}",
            out.display()
        );
    }
    write_json(&config_path, manifest, durability)?;
    Ok((held, false))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_files_are_replaced_whole_keeping_their_mode_and_leaving_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(SUMMARY_FILE);
        write_json(&path, &serde_json::json!({"episodes": 1}), Durability::Synced).unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        }
        write_json(&path, &serde_json::json!({"episodes": 2}), Durability::Flushed).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "{\n  \"episodes\": 2\n}\n");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o640);
        }
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, [SUMMARY_FILE]);
        // A directory that does not exist: an error naming the file, nothing written.
        let missing = dir.path().join("gone").join(CONFIG_FILE);
        let err = format!("{:#}", write_json(&missing, &1, Durability::Flushed).unwrap_err());
        assert!(err.contains("gone/config.json"), "{err}");
    }

    /// The library end to end: two episodes, events in order, the report equal to the files,
    /// then a cancelled run that resumes.
    #[test]
    fn an_evaluation_reports_events_and_resumes_after_a_cancel() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let options = EvalOptions {
            limit: Some(3),
            width: 96,
            height: 72,
            concurrency: Some(1),
            out: Some(out.clone()),
            record: Some(false),
            maps: Some(false),
            ..EvalOptions::default()
        };
        // Cancelled once the first episode is written: no episode starts after that, the one a
        // worker may have started already finishes and is written.
        let evaluation = Evaluation::prepare(&options).unwrap();
        let token = evaluation.cancel_token();
        let mut events = Vec::new();
        let report = evaluation
            .run(|e| {
                if matches!(e, EvalEvent::Episode { .. }) {
                    token.cancel();
                }
                events.push(e.clone());
            })
            .unwrap();
        assert_eq!(report.stop, StopCause::Cancelled);
        let written = report.episodes.len();
        assert!((1..3).contains(&written), "{written}");
        assert!(!report.summary.complete);
        let err = report.ensure_complete().unwrap_err().to_string();
        assert!(err.contains(&format!("interrupted after {written} of 3 episodes")), "{err}");
        assert!(matches!(events[0], EvalEvent::Started { total: 3, done: 0, resumed: false, .. }));
        let stopping = events.iter().filter(|e| matches!(e, EvalEvent::Stopping { .. })).count();
        assert_eq!(stopping, 1);
        // Resumed: the others run; the report holds all three, in order.
        let mut seen = 0;
        let evaluation = Evaluation::prepare(&options).unwrap();
        let report = evaluation
            .run(|e| {
                if let EvalEvent::Started { done, resumed, .. } = e {
                    assert_eq!((*done, *resumed), (written, true));
                }
                if let EvalEvent::Episode { done, total, .. } = e {
                    seen += 1;
                    assert_eq!((*done, *total), (written + seen, 3));
                }
            })
            .unwrap();
        assert_eq!(seen, 3 - written);
        assert_eq!(report.stop, StopCause::Completed);
        report.ensure_complete().unwrap();
        let indices: Vec<usize> = report.episodes.iter().map(|l| l.index).collect();
        assert_eq!(indices, [0, 1, 2]);
        let on_disk: Summary =
            serde_json::from_str(&std::fs::read_to_string(out.join(SUMMARY_FILE)).unwrap())
                .unwrap();
        assert_eq!(on_disk.sr, report.summary.sr);
        assert_eq!(RunManifest::read(&out.join(CONFIG_FILE)).unwrap(), report.manifest);
    }
}
