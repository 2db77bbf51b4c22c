//! Worker threads: each owns an [`Agent`], takes the next episode, runs it and sends its line to
//! the writer. Backends, scene runtimes and one Tokio runtime are shared.
//!
//! Each worker drives its episode with `block_on` on the shared multi-threaded runtime: the
//! episode's own work (rendering, the decision) runs on the worker thread, while the runtime's
//! threads drive the HTTP connections and timers of every episode. A worker busy rendering
//! therefore never stalls another episode's request.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::Sender;
use std::time::Instant;

use rememnav_agent::http::RequestGate;
use rememnav_agent::{
    Agent, AgentConfig, EpisodeEnd, EpisodeRun, EpisodeStats, Reasoner, Tagger, run_episode,
};
use rememnav_geometry::Point3;
use rememnav_sim::{SimConfig, SimEnvironment};

use super::hook::EpisodeHook;
use super::maps::write_map;
use super::results::{EpisodeLine, ErrorKind, StopReason};
use super::source::{EvalEpisode, SceneTable};
use rememnav_agent::recording::{RecordingMeta, RecordingOptions};

/// An episode that timed out is `stuck` when its last this-many steps…
pub const STUCK_WINDOW_STEPS: usize = 5;
/// …moved less than this in all (planar metres).
pub const STUCK_DISTANCE_M: f64 = 0.1;

/// What every worker shares.
pub(crate) struct Shared<'a> {
    pub agent: AgentConfig,
    pub sim: SimConfig,
    pub seed: u64,
    pub reasoner: Arc<dyn Reasoner>,
    pub tagger: Option<Arc<dyn Tagger>>,
    pub scenes: &'a SceneTable,
    pub maps_dir: Option<PathBuf>,
    pub recordings_dir: Option<PathBuf>,
    /// What recordings hold.
    pub recording: RecordingOptions,
    /// The live view (`--live`), which streams one episode at a time.
    pub live: Option<super::hook::LiveView>,
    /// The resolved run configuration (`config.json`), stored in each recording.
    pub run_config: &'a serde_json::Value,
    pub stop: &'a AtomicBool,
    /// The VLM's price, for each line's `cost_usd`.
    pub price: Option<super::prices::Price>,
    /// The budget (`--max-requests`, `--max-usd`) every HTTP attempt of the backends passes;
    /// no episode starts once it is spent.
    pub gate: Option<Arc<RequestGate>>,
}

impl Shared<'_> {
    /// Whether a budget (`--max-requests`, `--max-usd`) is spent.
    pub(crate) fn budget_spent(&self) -> bool {
        self.gate.as_ref().is_some_and(|g| g.exhausted())
    }
}

/// The seed of an episode: a function of the run seed and the episode id only, so that results
/// do not depend on which worker ran it or when.
pub(crate) fn episode_seed(run_seed: u64, episode_id: &str) -> u64 {
    // FNV-1a over the id, then the SplitMix64 finaliser over (run seed, hash).
    let h = rememnav_geometry::fnv1a(episode_id.as_bytes());
    rememnav_geometry::mix64(
        run_seed
            .wrapping_add(rememnav_geometry::SPLITMIX64_GAMMA)
            .wrapping_mul(0xbf58_476d_1ce4_e5b9)
            ^ h,
    )
}

/// Runs `todo` on `threads` workers, sending each finished line on `tx`. Workers stop taking
/// episodes once `shared.stop` is set.
pub(crate) fn run_workers(
    shared: &Shared<'_>,
    todo: &[&EvalEpisode],
    threads: usize,
    tx: &Sender<EpisodeLine>,
) {
    run_workers_on(shared, &io_runtime(), todo, threads, tx);
}

/// The multi-threaded Tokio runtime that drives the episodes' HTTP connections and timers.
/// A client's pooled connections belong to the runtime they were made on: whoever runs
/// episodes again with the same backends (the chunks of a distributed run's worker) keeps one
/// runtime for all of them.
pub(crate) fn io_runtime() -> Result<tokio::runtime::Runtime, String> {
    let io_threads = std::thread::available_parallelism().map_or(1, std::num::NonZero::get).min(4);
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(io_threads)
        .thread_name("rememnav-io")
        .enable_all()
        .build()
        .map_err(|e| format!("starting the Tokio runtime: {e}"))
}

/// [`run_workers`] on `runtime`.
pub(crate) fn run_workers_on(
    shared: &Shared<'_>,
    runtime: &Result<tokio::runtime::Runtime, String>,
    todo: &[&EvalEpisode],
    threads: usize,
    tx: &Sender<EpisodeLine>,
) {
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads.min(todo.len()).max(1) {
            let tx = tx.clone();
            let next = &next;
            scope.spawn(move || worker(shared, runtime, todo, next, &tx));
        }
    });
}

fn worker(
    shared: &Shared<'_>,
    runtime: &Result<tokio::runtime::Runtime, String>,
    todo: &[&EvalEpisode],
    next: &AtomicUsize,
    tx: &Sender<EpisodeLine>,
) {
    let mut setup = runtime.as_ref().map_err(Clone::clone).and_then(|rt| {
        Agent::new(shared.agent, Arc::clone(&shared.reasoner), shared.tagger.clone())
            .map(|agent| (rt, agent))
            .map_err(|e| format!("creating the agent: {e}"))
    });
    loop {
        if shared.stop.load(Ordering::SeqCst) || shared.budget_spent() {
            break;
        }
        let i = next.fetch_add(1, Ordering::SeqCst);
        let Some(item) = todo.get(i) else { break };
        let line = match &mut setup {
            Ok((rt, agent)) => {
                let (line, healthy) = run_guarded(shared, rt, agent, item);
                if let Err(e) = healthy {
                    setup = Err(e);
                }
                line
            }
            Err(e) => error_line(shared, item, e.clone(), ErrorKind::Setup, 0.0),
        };
        if tx.send(line).is_err() {
            break;
        }
    }
}

/// Runs one episode; a panic in it becomes the episode's `internal` error line, and the agent,
/// whose state the panic may have left half-updated, is replaced by a fresh one (`Err` when
/// that fails: the worker cannot go on).
fn run_guarded(
    shared: &Shared<'_>,
    rt: &tokio::runtime::Runtime,
    agent: &mut Agent,
    item: &EvalEpisode,
) -> (EpisodeLine, Result<(), String>) {
    let began = Instant::now();
    let payload = match catch_unwind(AssertUnwindSafe(|| run_one(shared, rt, agent, item))) {
        Ok(line) => return (line, Ok(())),
        Err(payload) => payload,
    };
    let message = panic_message(payload.as_ref());
    tracing::error!("{}: the episode panicked: {message}", item.episode.episode_id);
    let healthy = Agent::new(shared.agent, Arc::clone(&shared.reasoner), shared.tagger.clone())
        .map(|fresh| *agent = fresh)
        .map_err(|e| format!("creating the agent: {e}"));
    let wall_s = began.elapsed().as_secs_f64();
    let line = error_line(shared, item, format!("panic: {message}"), ErrorKind::Internal, wall_s);
    (line, healthy)
}

/// The message a panic was raised with (`panic!("…")` gives a `&str` or a `String`).
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_owned())
}

fn error_line(
    shared: &Shared<'_>,
    item: &EvalEpisode,
    error: String,
    kind: ErrorKind,
    wall_s: f64,
) -> EpisodeLine {
    error_line_of(shared.seed, item, error, kind, wall_s)
}

/// The line of an episode that ended in `error`, in a run seeded with `run_seed`.
pub(crate) fn error_line_of(
    run_seed: u64,
    item: &EvalEpisode,
    error: String,
    kind: ErrorKind,
    wall_s: f64,
) -> EpisodeLine {
    let e = &item.episode;
    EpisodeLine {
        episode_id: e.episode_id.clone(),
        scene_id: e.scene_id.clone(),
        object_category: e.object_category.as_str().to_owned(),
        success: false,
        spl: 0.0,
        soft_spl: 0.0,
        distance_to_goal: None,
        path_length: 0.0,
        geodesic_distance: e.info.geodesic_distance,
        steps: 0,
        stop_reason: StopReason::Error,
        error: Some(error),
        error_kind: Some(kind),
        index: item.index,
        episode_seed: episode_seed(run_seed, &e.episode_id),
        stop_called: false,
        end: None,
        collisions: 0,
        start_distance: None,
        stats: EpisodeStats::default(),
        cost_usd: Some(0.0),
        reasoner_queries: 0,
        tagger_calls: 0,
        goal_estimates: 0,
        wall_s,
        timings_s: BTreeMap::new(),
        step_timings_ms: BTreeMap::new(),
    }
}

/// Whether the true path's last steps barely moved (`path`: the true position at each
/// observation, the final one's included).
fn stuck(positions: &[Point3]) -> bool {
    if positions.len() <= STUCK_WINDOW_STEPS {
        return false;
    }
    let tail = &positions[positions.len() - STUCK_WINDOW_STEPS - 1..];
    let moved: f64 = tail.windows(2).map(|w| (w[1] - w[0]).xy().norm()).sum();
    moved < STUCK_DISTANCE_M
}

fn run_one(
    shared: &Shared<'_>,
    rt: &tokio::runtime::Runtime,
    agent: &mut Agent,
    item: &EvalEpisode,
) -> EpisodeLine {
    let (line, hook) = run_recorded(shared, rt, agent, item);
    if let Some(hook) = hook {
        let outcome = serde_json::to_value(&line).unwrap_or(serde_json::Value::Null);
        if let Err(err) = hook.finish(outcome) {
            tracing::warn!("{}: the recording failed: {err:#}", line.episode_id);
        }
    }
    line
}

/// Runs one episode; returns its line and the hook, to be finished with that line.
#[allow(clippy::too_many_lines, reason = "one episode, from environment to result line")]
fn run_recorded(
    shared: &Shared<'_>,
    rt: &tokio::runtime::Runtime,
    agent: &mut Agent,
    item: &EvalEpisode,
) -> (EpisodeLine, Option<EpisodeHook>) {
    let began = Instant::now();
    let e = &item.episode;
    let seed = episode_seed(shared.seed, &e.episode_id);
    let runtime = match shared.scenes.runtime(&e.scene_id) {
        Ok(r) => r,
        Err(err) => {
            return (error_line(shared, item, format!("{err:#}"), ErrorKind::Setup, 0.0), None);
        }
    };
    let mut env =
        match SimEnvironment::new(Arc::clone(&runtime), shared.sim.clone(), e.clone(), &item.goals)
        {
            Ok(env) => env,
            Err(err) => {
                let line = error_line(shared, item, err.to_string(), ErrorKind::Setup, 0.0);
                return (line, None);
            }
        };
    let meta = || RecordingMeta {
        episode_id: e.episode_id.clone(),
        scene_id: e.scene_id.clone(),
        target: e.object_category.as_str().to_owned(),
        reasoner: shared.reasoner.info(),
        tagger: shared.tagger.as_ref().map(|t| t.info()),
        config: shared.run_config.clone(),
    };
    let mut hook = EpisodeHook::start(
        shared.recordings_dir.as_deref(),
        shared.live.as_ref(),
        e,
        meta,
        shared.recording,
    );
    let result = rt.block_on(run_episode(
        agent,
        &mut env,
        e.object_category.as_str(),
        seed,
        |observation, record| hook.on_step(observation, record),
    ));
    let run: EpisodeRun = match result {
        Ok(run) => run,
        Err(err) => {
            let kind = ErrorKind::of(&err);
            let wall_s = began.elapsed().as_secs_f64();
            let mut line = error_line(shared, item, err.to_string(), kind, wall_s);
            if kind == ErrorKind::Budget {
                line.stop_reason = StopReason::Budget;
            }
            return (line, Some(hook));
        }
    };
    let Some(metrics) = env.metrics() else {
        let reason = "the environment was never reset".to_owned();
        let line = error_line(shared, item, reason, ErrorKind::Environment, 0.0);
        return (line, Some(hook));
    };
    // Where the body went, whatever the observations' poses say (they drift under odometry
    // noise): the scored path.
    let true_path = env.true_path();
    if shared.sim.noise.odometry_active() {
        hook.set_true_path(true_path);
    }
    let stop_reason = if metrics.success {
        StopReason::Success
    } else if run.end == EpisodeEnd::Stopped {
        StopReason::FalsePositiveStop
    } else if stuck(true_path) {
        StopReason::Stuck
    } else {
        StopReason::Timeout
    };
    if let Some(dir) = &shared.maps_dir {
        let path = dir.join(crate::paths::file_name_for_id(&e.episode_id, "png"));
        let believed_final = run.final_observation.pose.position;
        if let Err(err) =
            write_map(&path, &runtime, &item.goals, &run.records, true_path, believed_final)
        {
            tracing::warn!("{}: drawing the map failed: {err:#}", e.episode_id);
        }
    }
    let mut timings_s: BTreeMap<String, f64> = BTreeMap::new();
    let mut step_timings_ms: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let (mut queries, mut tagger_calls) = (0u32, 0u32);
    for r in &run.records {
        for (module, s) in r.timings.entries() {
            *timings_s.entry(module.to_owned()).or_default() += s;
            step_timings_ms.entry(module.to_owned()).or_default().push((s * 1e6).round() / 1e3);
        }
        queries += u32::from(r.navigate.is_some())
            + u32::from(r.verification.is_some())
            + u32::from(r.correction.is_some())
            + u32::from(r.selection.is_some())
            + u32::from(r.approach.is_some());
        tagger_calls += u32::from(r.tags.is_some());
    }
    let stats = EpisodeStats::of(&run.records);
    let cost_usd = super::prices::episode_cost(shared.price, &stats);
    let line = EpisodeLine {
        episode_id: e.episode_id.clone(),
        scene_id: e.scene_id.clone(),
        object_category: e.object_category.as_str().to_owned(),
        success: metrics.success,
        spl: metrics.spl,
        soft_spl: metrics.soft_spl,
        distance_to_goal: metrics.distance_to_goal,
        path_length: metrics.path_length,
        geodesic_distance: e.info.geodesic_distance,
        steps: stats.steps,
        stop_reason,
        error: None,
        error_kind: None,
        index: item.index,
        episode_seed: seed,
        stop_called: metrics.stop_called,
        end: Some(run.end),
        collisions: env.collisions(),
        start_distance: metrics.start_distance,
        stats,
        cost_usd,
        reasoner_queries: queries,
        tagger_calls,
        goal_estimates: run.records.iter().filter(|r| r.goal_estimate.is_some()).count() as u32,
        wall_s: began.elapsed().as_secs_f64(),
        timings_s,
        step_timings_ms,
    };
    (line, Some(hook))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rememnav_agent::{
        BackendInfo, BackendResult, BoxFuture, CorrectAnswer, CorrectRequest, NavigateAnswer,
        NavigateRequest, SelectActionAnswer, SelectActionRequest, VerifyAnswer, VerifyRequest,
    };

    /// The oracle, except that its first navigate query panics.
    struct PanicsOnce {
        inner: Arc<dyn Reasoner>,
        navigates: AtomicUsize,
    }

    impl Reasoner for PanicsOnce {
        fn info(&self) -> BackendInfo {
            self.inner.info()
        }
        fn navigate<'a>(
            &'a self,
            request: &'a NavigateRequest<'a>,
        ) -> BoxFuture<'a, BackendResult<NavigateAnswer>> {
            Box::pin(async move {
                assert!(
                    self.navigates.fetch_add(1, Ordering::SeqCst) > 0,
                    "a deliberate test panic"
                );
                self.inner.navigate(request).await
            })
        }
        fn correct<'a>(
            &'a self,
            request: &'a CorrectRequest<'a>,
        ) -> BoxFuture<'a, BackendResult<CorrectAnswer>> {
            self.inner.correct(request)
        }
        fn verify<'a>(
            &'a self,
            request: &'a VerifyRequest<'a>,
        ) -> BoxFuture<'a, BackendResult<VerifyAnswer>> {
            self.inner.verify(request)
        }
        fn select_action<'a>(
            &'a self,
            request: &'a SelectActionRequest<'a>,
        ) -> BoxFuture<'a, BackendResult<SelectActionAnswer>> {
            self.inner.select_action(request)
        }
    }

    #[test]
    fn a_panicking_episode_becomes_an_internal_error_and_the_run_goes_on() {
        let agent = rememnav_agent::AgentConfig { max_steps: 3, ..Default::default() };
        let options = crate::eval::EvalOptions {
            limit: Some(3),
            agent,
            width: 96,
            height: 72,
            record: Some(false),
            maps: Some(false),
            ..crate::eval::EvalOptions::default()
        };
        let settings = options.settings().unwrap();
        let (oracle, tagger) = settings.backends.build(true).unwrap();
        let selection = super::super::source::select(&settings).unwrap();
        let stop = AtomicBool::new(false);
        let config = serde_json::Value::Null;
        let shared = Shared {
            agent: settings.agent,
            sim: settings.sim.clone(),
            seed: settings.seed,
            reasoner: Arc::new(PanicsOnce { inner: oracle, navigates: AtomicUsize::new(0) }),
            tagger,
            scenes: &selection.scenes,
            maps_dir: None,
            recordings_dir: None,
            recording: RecordingOptions::default(),
            live: None,
            run_config: &config,
            stop: &stop,
            price: None,
            gate: None,
        };
        let todo: Vec<&EvalEpisode> = selection.episodes.iter().collect();
        let (tx, rx) = std::sync::mpsc::channel();
        // One worker: the episode that panics and the two after it share the worker thread.
        run_workers(&shared, &todo, 1, &tx);
        drop(tx);
        let lines: Vec<EpisodeLine> = rx.into_iter().collect();
        assert_eq!(lines.len(), 3, "the run went on after the panic");
        let first = &lines[0];
        assert_eq!(first.error_kind, Some(ErrorKind::Internal));
        assert_eq!(first.stop_reason, StopReason::Error);
        let error = first.error.as_deref().unwrap_or_default();
        assert!(
            error.starts_with("panic: ") && error.contains("a deliberate test panic"),
            "{error}"
        );
        for line in &lines[1..] {
            assert_eq!(line.error, None, "{:?}", line.error);
            assert!(line.steps > 0);
        }
    }

    #[test]
    fn episode_seeds_depend_on_the_run_seed_and_the_id_only() {
        assert_eq!(episode_seed(0, "a"), episode_seed(0, "a"));
        assert_ne!(episode_seed(0, "a"), episode_seed(0, "b"));
        assert_ne!(episode_seed(0, "a"), episode_seed(1, "a"));
        // Pinned: every run directory's `episode_seed`s (and the oracle draws seeded by them)
        // depend on these bits; computed independently of the shared hash and mixer.
        assert_eq!(episode_seed(0, "builtin-01-e0000"), 12_324_092_382_419_812_239);
        assert_eq!(episode_seed(7, "x"), 15_953_333_767_813_516_358);
    }
}
