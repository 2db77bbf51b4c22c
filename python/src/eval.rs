//! `rememnav.evaluate`: the evaluation library (`rememnav::Evaluation`) called directly with
//! typed options, the same code as `rememnav eval` (so the same summary), with progress events
//! for a Python callback and Ctrl-C as `KeyboardInterrupt` after the episodes in flight are
//! written (the run directory resumes like the command line's).

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rememnav::eval::{
    BackendOptions, EpisodeChoice, EvalEvent, EvalOptions, NoiseChoice, NoiseModel, OptionError,
    ReasonerChoice, ReplayMissingChoice, ReplayOptions, Shard, StopCause, Sweep, SweepParam,
    TaggerChoice,
};
use rememnav::{EvalReport, Evaluation};
use rememnav_sim::NoiseConfig;

use crate::agent::PyAgentConfig;
use crate::backends::{PyOpenAiReasoner, PyOracleReasoner, PyOracleTagger, PyRamTagger};
use crate::errors::{SetupError, eval_error};
use crate::pyjson::to_py;

/// How often the waiting thread looks at Python's signals (Ctrl-C) and the progress queue.
const POLL: Duration = Duration::from_millis(50);

fn choice<T: serde::de::DeserializeOwned>(what: &str, value: &str) -> PyResult<T> {
    serde_json::from_value(serde_json::Value::String(value.to_owned()))
        .map_err(|_| PyValueError::new_err(format!("{what}: unknown value {value:?}")))
}

/// The reasoner keyword: a name (`"oracle"`, `"openai"`) or a backend object.
fn reasoner(value: &Bound<'_, PyAny>, backends: &mut BackendOptions) -> PyResult<()> {
    if let Ok(name) = value.extract::<String>() {
        backends.reasoner = choice("reasoner", &name)?;
    } else if let Ok(r) = value.cast::<PyOpenAiReasoner>() {
        backends.reasoner = ReasonerChoice::OpenAi;
        backends.openai = r.get().config().clone();
    } else if let Ok(r) = value.cast::<PyOracleReasoner>() {
        backends.reasoner = ReasonerChoice::Oracle;
        backends.oracle_noise = preset("reasoner", r.get().noise())?;
    } else {
        return Err(PyTypeError::new_err(
            "reasoner: expected \"oracle\", \"openai\", an OracleReasoner or an OpenAiReasoner",
        ));
    }
    Ok(())
}

/// The tagger keyword: a name (`"oracle"`, `"ram"`, `"none"`) or a backend object.
fn tagger(value: &Bound<'_, PyAny>, backends: &mut BackendOptions) -> PyResult<()> {
    if let Ok(name) = value.extract::<String>() {
        backends.tagger = Some(choice("tagger", &name)?);
    } else if let Ok(t) = value.cast::<PyRamTagger>() {
        backends.tagger = Some(TaggerChoice::Ram);
        backends.ram = t.get().config().clone();
    } else if let Ok(t) = value.cast::<PyOracleTagger>() {
        backends.tagger = Some(TaggerChoice::Oracle);
        backends.oracle_noise = preset("tagger", t.get().noise())?;
    } else {
        return Err(PyTypeError::new_err(
            "tagger: expected \"oracle\", \"ram\", \"none\", an OracleTagger or a RamTagger",
        ));
    }
    Ok(())
}

/// The noise preset an oracle object was made with (the run seed seeds it in an evaluation).
fn preset(what: &str, noise: &rememnav_agent::oracle::OracleNoise) -> PyResult<NoiseChoice> {
    NoiseChoice::of(noise).ok_or_else(|| {
        PyValueError::new_err(format!(
            "{what}: evaluate takes an oracle with the noise preset \"default\", \"none\" or \
             \"hard\" (seeded by the run seed); this one has custom noise settings"
        ))
    })
}

/// An [`OptionError`] (a value out of bounds) is a `ValueError`; everything else as
/// `rememnav eval`'s errors map.
pub(crate) fn error(e: &anyhow::Error) -> PyErr {
    if let Some(o) = e.downcast_ref::<OptionError>() {
        return PyValueError::new_err(o.to_string());
    }
    eval_error(e)
}

/// The report of an evaluation, as Python gets it.
#[pyclass(module = "rememnav._native", name = "EvalReport", frozen)]
pub(crate) struct PyEvalReport {
    pub(crate) report: EvalReport,
}

#[pymethods]
impl PyEvalReport {
    /// The summary (`summary.json`) as a dict.
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.report.summary)
    }

    /// One dict per episode (its `episodes.jsonl` line), in episode order.
    #[getter]
    fn episodes(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.report.episodes)
    }

    /// The run manifest (`config.json`) as a dict.
    #[getter]
    fn manifest(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.report.manifest)
    }

    /// The protocol stamp that heads the summary.
    #[getter]
    fn protocol(&self) -> String {
        self.report.manifest.to_string()
    }

    /// The run directory.
    #[getter]
    fn run_dir(&self) -> PathBuf {
        self.report.run_dir.clone()
    }

    /// Whether every selected episode has a result.
    #[getter]
    fn complete(&self) -> bool {
        self.report.summary.complete
    }

    /// Raises the error `rememnav eval` exits with when the run did not finish (stopped at the
    /// budget, a server down, interrupted), saying how to resume; returns `None` otherwise.
    fn ensure_complete(&self) -> PyResult<()> {
        self.report.ensure_complete().map_err(|e| error(&e))
    }

    /// The summary as `rememnav eval` prints it.
    fn table(&self) -> String {
        self.report.summary.table()
    }

    fn __repr__(&self) -> String {
        let s = &self.report.summary;
        format!(
            "EvalReport(episodes={}, selected={}, sr={:.4}, spl={:.4}, run_dir={:?})",
            s.episodes,
            s.selected,
            s.sr,
            s.spl,
            self.report.run_dir.display().to_string()
        )
    }
}

/// What the waiting thread gets from the evaluation thread.
enum Message {
    Event(EvalEvent),
    Done(anyhow::Result<Box<EvalReport>>),
}

/// An event as the dict a progress callback gets.
pub(crate) fn event_dict<'py>(py: Python<'py>, event: &EvalEvent) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match event {
        EvalEvent::Started { run_dir, total, done, successes, resumed } => {
            d.set_item("event", "started")?;
            d.set_item("run_dir", run_dir.display().to_string())?;
            d.set_item("total", total)?;
            d.set_item("done", done)?;
            d.set_item("successes", successes)?;
            d.set_item("resumed", resumed)?;
        }
        EvalEvent::Episode { line, done, successes, total } => {
            d.set_item("event", "episode")?;
            d.set_item("episode", to_py(py, line)?)?;
            d.set_item("total", total)?;
            d.set_item("done", done)?;
            d.set_item("successes", successes)?;
        }
        EvalEvent::Stopping { cause } => {
            d.set_item("event", "stopping")?;
            d.set_item("cause", cause_name(cause))?;
        }
    }
    Ok(d)
}

fn cause_name(cause: &StopCause) -> &'static str {
    match cause {
        StopCause::Completed => "completed",
        StopCause::Cancelled => "cancelled",
        StopCause::Budget => "budget",
        StopCause::BackendFailures(_) => "backend_failures",
    }
}

/// The `shard` keyword: `(index, count)`, or `"auto"` (from a SLURM array task's or a Kubernetes
/// Indexed Job pod's environment, as `rememnav eval --shard auto`).
#[derive(FromPyObject)]
pub(crate) enum ShardArg {
    Pair((usize, usize)),
    Name(String),
}

impl ShardArg {
    fn shard(self) -> PyResult<Shard> {
        match self {
            Self::Pair((index, count)) => Ok(Shard { index, count }),
            Self::Name(name) if name == "auto" => {
                // The run's manifest records the shard taken (`episodes.shard`).
                Shard::from_env(|k| std::env::var(k).ok(), None)
                    .map(|(shard, _)| shard)
                    .map_err(|e| PyValueError::new_err(format!("shard=\"auto\": {e:#}")))
            }
            Self::Name(other) => Err(PyValueError::new_err(format!(
                "shard: (index, count) or \"auto\", got {other:?}"
            ))),
        }
    }
}

/// An evaluation's options (`rememnav::EvalOptions`), made from the keywords of
/// `rememnav.evaluate`: checked when the evaluation is prepared, sent as JSON to the workers of a
/// distributed run (`rememnav.ray`). Picklable; holds no secret (an API key is read from the
/// environment variable the options name, on each machine).
#[pyclass(module = "rememnav._native", name = "EvalOptions", frozen)]
#[derive(Clone)]
pub(crate) struct PyEvalOptions {
    pub(crate) options: EvalOptions,
}

#[pymethods]
impl PyEvalOptions {
    #[new]
    #[pyo3(signature = (*, out, episodes = None, scene_dir = None, config = None, reasoner = None, tagger = None, oracle_noise = None, concurrency = None, limit = None, categories = None, scenes = None, seed = None, success_distance_m = None, resolution = None, shard = None, max_requests = None, max_usd = None, prices = None, record_answers = false, replay = None, replay_missing = None, record = None, maps = None, fsync = false, record_depth = false, noise = None, actuation_noise = None, odometry_drift = None, depth_noise = None, noise_seed = None))]
    #[allow(clippy::too_many_arguments, reason = "one keyword per option of rememnav eval")]
    fn new(
        out: PathBuf,
        episodes: Option<PathBuf>,
        scene_dir: Option<PathBuf>,
        config: Option<PyRef<'_, PyAgentConfig>>,
        reasoner: Option<&Bound<'_, PyAny>>,
        tagger: Option<&Bound<'_, PyAny>>,
        oracle_noise: Option<String>,
        concurrency: Option<usize>,
        limit: Option<usize>,
        categories: Option<Vec<String>>,
        scenes: Option<Vec<String>>,
        seed: Option<u64>,
        success_distance_m: Option<f64>,
        resolution: Option<(u32, u32)>,
        shard: Option<ShardArg>,
        max_requests: Option<u64>,
        max_usd: Option<f64>,
        prices: Option<PathBuf>,
        record_answers: bool,
        replay: Option<PathBuf>,
        replay_missing: Option<String>,
        record: Option<bool>,
        maps: Option<bool>,
        fsync: bool,
        record_depth: bool,
        noise: Option<&Bound<'_, PyAny>>,
        actuation_noise: Option<&Bound<'_, PyAny>>,
        odometry_drift: Option<&Bound<'_, PyAny>>,
        depth_noise: Option<&Bound<'_, PyAny>>,
        noise_seed: Option<u64>,
    ) -> PyResult<Self> {
        let defaults = EvalOptions::default();
        // The `[noise]` table's layout, then each model's level or fields, as the command line.
        let mut noise: NoiseConfig = crate::pyjson::merged(
            &NoiseConfig::default(),
            noise.map(|n| crate::pyjson::to_json(n, "noise")).transpose()?,
            "noise",
        )?;
        for (model, spec) in [
            (NoiseModel::Actuation, actuation_noise),
            (NoiseModel::Odometry, odometry_drift),
            (NoiseModel::Depth, depth_noise),
        ] {
            if let Some(spec) = spec {
                if let Ok(level) = spec.extract::<f64>() {
                    model.set_level(&mut noise, level);
                    continue;
                }
                let text = spec.extract::<String>().map_err(|_| {
                    PyTypeError::new_err(format!(
                        "{} must be a number (a level) or a str of field=value pairs",
                        model.key().replace('-', "_")
                    ))
                })?;
                model.apply(&mut noise, &text).map_err(|e| {
                    PyValueError::new_err(
                        format!("{e:#}")
                            .replace(&format!("--{}", model.key()), &model.key().replace('-', "_")),
                    )
                })?;
            }
        }
        if let Some(seed) = noise_seed {
            noise.seed = seed;
        }
        let mut backends = BackendOptions::default();
        if let Some(noise) = &oracle_noise {
            backends.oracle_noise = choice("oracle_noise", noise)?;
        }
        if let Some(r) = reasoner {
            self::reasoner(r, &mut backends)?;
        }
        if let Some(t) = tagger {
            self::tagger(t, &mut backends)?;
        }
        let replay = match (replay, replay_missing) {
            (Some(dir), missing) => Some(ReplayOptions {
                dir,
                missing: match missing {
                    Some(m) => choice("replay_missing", &m)?,
                    None => ReplayMissingChoice::Fail,
                },
            }),
            (None, Some(_)) => {
                return Err(PyValueError::new_err("replay_missing only applies with replay"));
            }
            (None, None) => None,
        };
        let (width, height) = resolution.unwrap_or((defaults.width, defaults.height));
        let options = EvalOptions {
            episodes: match episodes {
                None => EpisodeChoice::Builtin,
                Some(path) => EpisodeChoice::File { path, scene_dir },
            },
            limit,
            categories: categories.unwrap_or_default(),
            scenes: scenes.unwrap_or_default(),
            shard: shard.map(ShardArg::shard).transpose()?,
            agent: config.map_or(defaults.agent, |c| c.config),
            success_distance_m: success_distance_m.unwrap_or(defaults.success_distance_m),
            width,
            height,
            noise,
            backends,
            seed: seed.unwrap_or(defaults.seed),
            concurrency,
            max_requests,
            max_usd,
            prices,
            record_answers,
            replay,
            out: Some(out),
            record,
            record_depth,
            maps,
            fsync,
        };
        Ok(Self { options })
    }

    /// The options as JSON.
    fn to_json(&self) -> PyResult<String> {
        self.options.to_json().map_err(|e| PyValueError::new_err(format!("{e:#}")))
    }

    /// Options from `to_json`'s JSON (at most 16 MiB); an unknown or mistyped field is a
    /// `ValueError` naming it.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let options =
            EvalOptions::from_json(text).map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
        Ok(Self { options })
    }

    fn __reduce__(&self, py: Python<'_>) -> PyResult<(Py<PyAny>, (String,))> {
        let from_json = py.get_type::<Self>().getattr("from_json")?.unbind();
        Ok((from_json, (self.to_json()?,)))
    }

    /// A copy pointing at other model servers: `vlm_url` for the VLM client, `ram_url` for the
    /// RAM client (`None`: unchanged).
    #[pyo3(signature = (*, vlm_url = None, ram_url = None))]
    fn with_servers(&self, vlm_url: Option<String>, ram_url: Option<String>) -> Self {
        let mut options = self.options.clone();
        if let Some(url) = vlm_url {
            options.backends.openai.base_url = url;
        }
        if let Some(url) = ram_url {
            options.backends.ram.url = url;
        }
        Self { options }
    }

    /// A copy with `concurrency` episodes in flight.
    fn with_concurrency(&self, concurrency: usize) -> Self {
        let mut options = self.options.clone();
        options.concurrency = Some(concurrency);
        Self { options }
    }

    /// A copy writing to the run directory `out`.
    fn with_out(&self, out: PathBuf) -> Self {
        let mut options = self.options.clone();
        options.out = Some(out);
        Self { options }
    }

    /// The reasoner (`"oracle"`, `"openai"`).
    #[getter]
    fn reasoner(&self) -> String {
        json_name(&self.options.backends.reasoner)
    }

    /// The tagger (`"oracle"`, `"ram"`, `"none"`; `None`: the reasoner's default).
    #[getter]
    fn tagger(&self) -> Option<String> {
        self.options.backends.tagger.as_ref().map(json_name)
    }

    /// The VLM server's URL.
    #[getter]
    fn vlm_url(&self) -> String {
        self.options.backends.openai.base_url.clone()
    }

    /// The RAM server's URL.
    #[getter]
    fn ram_url(&self) -> String {
        self.options.backends.ram.url.clone()
    }

    /// Episodes in flight (`None`: the default).
    #[getter]
    fn concurrency(&self) -> Option<usize> {
        self.options.concurrency
    }

    /// The run directory.
    #[getter]
    fn out(&self) -> Option<PathBuf> {
        self.options.out.clone()
    }

    fn __repr__(&self) -> String {
        format!("EvalOptions({})", self.to_json().unwrap_or_default())
    }
}

fn json_name(value: &impl serde::Serialize) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        _ => String::new(),
    }
}

/// Runs an evaluation (see `rememnav.evaluate`). The evaluation runs on a thread of its own;
/// this thread waits with the GIL released, calls `progress` with each event, and on Ctrl-C
/// (Python's `KeyboardInterrupt`, or any exception a signal handler or `progress` raises)
/// cancels the run, waits for the episodes in flight to be written, and raises it.
#[pyfunction]
#[pyo3(signature = (options, *, progress = None))]
pub(crate) fn evaluate(
    py: Python<'_>,
    options: PyRef<'_, PyEvalOptions>,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyEvalReport> {
    let report = run_waiting(py, &options.options, progress.as_ref())?;
    Ok(PyEvalReport { report })
}

/// Runs a parameter sweep (see `rememnav.sweep`): `params` are `(name, values)` pairs, the
/// values as text; `options` are the base of every cell, their `out` the sweep's directory.
/// `progress` gets `{"event": "cell", "cell", "index", "cells"}` before each cell that runs,
/// then that cell's evaluation events. Returns `sweep.json` as a dict.
#[pyfunction]
#[pyo3(signature = (options, params, *, progress = None))]
pub(crate) fn sweep(
    py: Python<'_>,
    options: PyRef<'_, PyEvalOptions>,
    params: Vec<(String, Vec<String>)>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    let Some(dir) = options.options.out.clone() else {
        return Err(SetupError::new_err("a sweep needs out, the directory of its cells"));
    };
    let params: Vec<SweepParam> =
        params.into_iter().map(|(name, values)| SweepParam { name, values }).collect();
    let base = options.options.clone();
    let plan = py.detach(|| Sweep::plan(&base, &params, &dir)).map_err(|e| sweep_error(&e))?;
    let cells = plan.cells.iter().filter(|c| c.same_as.is_none()).count();
    // A Python exception (Ctrl-C, one the callback raised) is raised as itself, not as the
    // sweep's error.
    let mut raised: Option<PyErr> = None;
    let mut index = 0usize;
    let result = plan.run(|_, cell| {
        index += 1;
        let outcome = progress
            .as_ref()
            .map_or(Ok(()), |callback| {
                let d = PyDict::new(py);
                d.set_item("event", "cell")?;
                d.set_item("cell", &cell.name)?;
                d.set_item("index", index)?;
                d.set_item("cells", cells)?;
                callback.call1(py, (d,)).map(|_| ())
            })
            .and_then(|()| run_waiting(py, &cell.options, progress.as_ref()));
        outcome.map_err(|e| {
            let message = e.to_string();
            raised = Some(e);
            anyhow::anyhow!(message)
        })
    });
    if let Some(e) = raised {
        return Err(e);
    }
    let report = result.map_err(|e| sweep_error(&e))?;
    to_py(py, &report)
}

/// A sweep's error: a bad value is a `ValueError` with the cell and option it names.
fn sweep_error(e: &anyhow::Error) -> PyErr {
    if e.downcast_ref::<OptionError>().is_some() || format!("{e}").starts_with("--param") {
        return PyValueError::new_err(format!("{e:#}"));
    }
    error(e)
}

/// Prepares and runs the evaluation on a thread of its own while this one waits (see
/// [`evaluate`]).
fn run_waiting(
    py: Python<'_>,
    options: &EvalOptions,
    progress: Option<&Py<PyAny>>,
) -> PyResult<EvalReport> {
    let (tx, rx) = mpsc::channel::<Message>();
    let (evaluation, token) = py
        .detach(|| {
            Evaluation::prepare(options).map(|e| {
                let token = e.cancel_token();
                (e, token)
            })
        })
        .map_err(|e| error(&e))?;
    let worker = std::thread::Builder::new()
        .name("rememnav-evaluate".into())
        .spawn(move || {
            let events = tx.clone();
            let result = evaluation.run(|event| {
                let _ = events.send(Message::Event(event.clone()));
            });
            let _ = tx.send(Message::Done(result.map(Box::new)));
        })
        .map_err(|e| SetupError::new_err(format!("starting the evaluation thread: {e}")))?;
    // Wait: events to the callback, signals checked between polls. The first exception
    // (KeyboardInterrupt, or one the callback raised) cancels the run; it is raised once the
    // episodes in flight are written. The receiver is behind a mutex: waiting with the GIL
    // released needs a `Sync` one.
    let rx = std::sync::Mutex::new(rx);
    let mut raised: Option<PyErr> = None;
    let result = loop {
        let next = py.detach(|| {
            rx.lock().unwrap_or_else(std::sync::PoisonError::into_inner).recv_timeout(POLL)
        });
        match next {
            Ok(Message::Event(event)) => {
                if let (Some(callback), None) = (progress, &raised) {
                    let call = event_dict(py, &event).and_then(|d| callback.call1(py, (d,)));
                    if let Err(e) = call {
                        token.cancel();
                        raised = Some(e);
                    }
                }
            }
            Ok(Message::Done(result)) => break result,
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                break Err(anyhow::anyhow!("the evaluation thread ended without a report"));
            }
        }
        if raised.is_none()
            && let Err(e) = py.check_signals()
        {
            token.cancel();
            raised = Some(e);
        }
    };
    let _ = worker.join();
    if let Some(e) = raised {
        return Err(e);
    }
    let report = result.map_err(|e| error(&e))?;
    if report.stop != StopCause::Cancelled || report.summary.complete {
        report.ensure_complete().map_err(|e| error(&e))?;
    }
    Ok(*report)
}

/// The evaluation's options as `rememnav eval` documents them: one dict per option with its
/// `key` (the flag without `--`, and the `--config` key), `python` (the keyword of `evaluate`),
/// `help` and `default` (shown; `None` when there is none). `rememnav.evaluate`'s docstring is
/// built from it, so the help and defaults exist once.
#[pyfunction]
pub(crate) fn eval_options(py: Python<'_>) -> PyResult<Vec<Py<PyDict>>> {
    let defaults = EvalOptions::default();
    rememnav::eval::OPTIONS
        .iter()
        .map(|o| {
            let d = PyDict::new(py);
            d.set_item("key", o.key)?;
            d.set_item("python", o.python)?;
            d.set_item("help", o.help)?;
            d.set_item("default", (o.default)(&defaults))?;
            Ok(d.unbind())
        })
        .collect()
}
