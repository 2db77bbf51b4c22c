//! `Agent`, `AgentConfig`, `MoveAction` and `StopAction`.

use std::sync::Arc;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rememnav_agent::{Agent, AgentConfig, Reasoner, Tagger};
use rememnav_geometry::{Action, PolarAction};

use crate::backends::{reasoner_from_py, tagger_from_py};
use crate::errors::{agent_error, geometry_error};
use crate::observation::PyObservation;
use crate::pyjson::{merged, to_json, to_py};
use crate::runtime::runtime;

/// Turn by `theta_rad` (counter-clockwise positive, relative to the heading), then move `r_m`
/// metres forward with collision.
#[pyclass(module = "rememnav._native", name = "MoveAction", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PyMoveAction {
    /// Distance in metres (≥ 0).
    #[pyo3(get)]
    r_m: f64,
    /// Turn in radians, counter-clockwise positive.
    #[pyo3(get)]
    theta_rad: f64,
}

#[pymethods]
impl PyMoveAction {
    #[new]
    fn new(r_m: f64, theta_rad: f64) -> PyResult<Self> {
        PolarAction::new(r_m, theta_rad).map_err(|e| geometry_error(&e))?;
        Ok(Self { r_m, theta_rad })
    }

    fn __repr__(&self) -> String {
        format!("MoveAction(r_m={:?}, theta_rad={:?})", self.r_m, self.theta_rad)
    }
}

/// End the episode (Habitat's STOP): success is judged where the agent stands.
#[pyclass(module = "rememnav._native", name = "StopAction", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PyStopAction;

#[pymethods]
impl PyStopAction {
    #[new]
    fn new() -> Self {
        Self
    }

    fn __repr__(&self) -> &'static str {
        "StopAction()"
    }
}

/// `action` (a `MoveAction` or `StopAction`) as a Rust action.
pub(crate) fn action_from_py(action: &Bound<'_, PyAny>) -> PyResult<Action> {
    if let Ok(m) = action.extract::<PyMoveAction>() {
        let polar = PolarAction::new(m.r_m, m.theta_rad).map_err(|e| geometry_error(&e))?;
        return Ok(Action::Move(polar));
    }
    if action.extract::<PyStopAction>().is_ok() {
        return Ok(Action::Stop);
    }
    let type_name = action.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
    Err(PyTypeError::new_err(format!(
        "action must be a MoveAction or a StopAction, got {type_name}"
    )))
}

/// A Rust action as a Python `MoveAction` or `StopAction`.
fn action_to_py(py: Python<'_>, action: &Action) -> PyResult<Py<PyAny>> {
    Ok(match action {
        Action::Move(p) => {
            Py::new(py, PyMoveAction { r_m: p.r_m, theta_rad: p.theta_rad })?.into_any()
        }
        Action::Stop => Py::new(py, PyStopAction)?.into_any(),
    })
}

/// Every knob of the decision loop, with the paper's defaults: memory capacity K = 10,
/// τθ = 40°, `d_stop` = 0.8 m, 40 steps, all three modules on, the correction query as Eq. 7
/// (`correction_context = False`). `sampling` and `goal_buffer` override fields of the action
/// sampler and of the goal-buffer policy (`to_dict()` lists them; `docs/paper-fidelity.md`).
/// Invalid values raise `ValueError` naming the keyword; the bounds are the Rust configuration's
/// (`AgentConfig.MAX_MEMORY_CAPACITY`, `AgentConfig.MAX_STEPS`, `AgentConfig.MAX_TAU_THETA_DEG`),
/// the same as `rememnav eval`'s flags.
#[pyclass(module = "rememnav._native", name = "AgentConfig", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PyAgentConfig {
    pub(crate) config: AgentConfig,
}

#[pymethods]
impl PyAgentConfig {
    /// The largest `memory_capacity` (the smallest is 1).
    #[classattr]
    const MAX_MEMORY_CAPACITY: usize = AgentConfig::MAX_MEMORY_CAPACITY;

    /// The largest `max_steps` (the smallest is 1).
    #[classattr]
    const MAX_STEPS: u32 = AgentConfig::MAX_STEPS;

    /// The largest `tau_theta_deg` (180; it must be above 0).
    #[classattr]
    #[allow(non_snake_case, reason = "a Python class constant")]
    fn MAX_TAU_THETA_DEG() -> f64 {
        AgentConfig::MAX_TAU_THETA_RAD.to_degrees()
    }

    #[new]
    #[pyo3(signature = (*, memory_capacity = None, tau_theta_deg = None, stop_distance_m = None, max_steps = None, semantic_grounding = None, memory_correction = None, target_verification = None, sampling = None, correction_context = None, goal_buffer = None))]
    #[allow(clippy::too_many_arguments, reason = "keyword arguments of the Python constructor")]
    fn new(
        memory_capacity: Option<usize>,
        tau_theta_deg: Option<f64>,
        stop_distance_m: Option<f64>,
        max_steps: Option<u32>,
        semantic_grounding: Option<bool>,
        memory_correction: Option<bool>,
        target_verification: Option<bool>,
        sampling: Option<&Bound<'_, PyDict>>,
        correction_context: Option<bool>,
        goal_buffer: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let d = AgentConfig::default();
        let sampling = sampling.map(|s| to_json(s.as_any(), "sampling")).transpose()?;
        let goal_buffer = goal_buffer.map(|g| to_json(g.as_any(), "goal_buffer")).transpose()?;
        let config = AgentConfig {
            memory_capacity: memory_capacity.unwrap_or(d.memory_capacity),
            tau_theta_rad: tau_theta_deg.map_or(d.tau_theta_rad, f64::to_radians),
            stop_distance_m: stop_distance_m.unwrap_or(d.stop_distance_m),
            max_steps: max_steps.unwrap_or(d.max_steps),
            modules: rememnav_agent::ModuleSwitches {
                semantic_grounding: semantic_grounding.unwrap_or(d.modules.semantic_grounding),
                memory_correction: memory_correction.unwrap_or(d.modules.memory_correction),
                target_verification: target_verification.unwrap_or(d.modules.target_verification),
            },
            sampling: merged(&d.sampling, sampling, "sampling")?,
            correction_context: correction_context.unwrap_or(d.correction_context),
            goal_buffer: merged(&d.goal_buffer, goal_buffer, "goal_buffer")?,
        };
        config.validate().map_err(|e| config_error(&e, tau_theta_deg))?;
        Ok(Self { config })
    }

    /// Memory capacity K.
    #[getter]
    fn memory_capacity(&self) -> usize {
        self.config.memory_capacity
    }

    /// Trigger threshold τθ in degrees.
    #[getter]
    fn tau_theta_deg(&self) -> f64 {
        self.config.tau_theta_rad.to_degrees()
    }

    /// Trigger threshold τθ in radians.
    #[getter]
    fn tau_theta_rad(&self) -> f64 {
        self.config.tau_theta_rad
    }

    /// Internal stop distance `d_stop`, planar metres to the goal-buffer mean.
    #[getter]
    fn stop_distance_m(&self) -> f64 {
        self.config.stop_distance_m
    }

    /// Decision steps before the loop gives up.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.config.max_steps
    }

    /// Semantic grounding (tag lines with the panorama) on.
    #[getter]
    fn semantic_grounding(&self) -> bool {
        self.config.modules.semantic_grounding
    }

    /// Memory trigger and correction on.
    #[getter]
    fn memory_correction(&self) -> bool {
        self.config.modules.memory_correction
    }

    /// Target verification on.
    #[getter]
    fn target_verification(&self) -> bool {
        self.config.modules.target_verification
    }

    /// The whole configuration as a dict (as in a run's `config.json`).
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.config)
    }

    fn __repr__(&self) -> String {
        let c = &self.config;
        format!(
            "AgentConfig(memory_capacity={}, tau_theta_deg={:?}, stop_distance_m={:?}, max_steps={}, semantic_grounding={}, memory_correction={}, target_verification={})",
            c.memory_capacity,
            c.tau_theta_rad.to_degrees(),
            c.stop_distance_m,
            c.max_steps,
            py_bool(c.modules.semantic_grounding),
            py_bool(c.modules.memory_correction),
            py_bool(c.modules.target_verification)
        )
    }
}

/// An [`AgentConfig::validate`] error as a `ValueError` naming the constructor's keyword: the
/// bounds are the Rust configuration's, `tau_theta_rad` is the `tau_theta_deg` keyword (bound
/// and value in degrees), and `sampling.…` and `goal_buffer.…` are keys of those dicts.
fn config_error(error: &rememnav_agent::AgentError, tau_theta_deg: Option<f64>) -> PyErr {
    match error {
        rememnav_agent::AgentError::Config { field: "tau_theta_rad", value, .. } => {
            let given = tau_theta_deg.map_or_else(|| value.clone(), |d| format!("{d:?}"));
            PyValueError::new_err(format!(
                "AgentConfig: tau_theta_deg must be an angle in (0, {}] degrees, got {given}",
                AgentConfig::MAX_TAU_THETA_RAD.to_degrees()
            ))
        }
        rememnav_agent::AgentError::Config { field, expected, value } => {
            PyValueError::new_err(format!("AgentConfig: {field} must be {expected}, got {value}"))
        }
        other => agent_error(other),
    }
}

/// `True`/`False` for reprs.
fn py_bool(value: bool) -> &'static str {
    if value { "True" } else { "False" }
}

/// The ReMemNav agent for one target category: `act(observation)` makes one decision step
/// (tagging, navigate, verification, memory trigger and correction, action selection) and
/// returns `(action, record)`. `reasoner` is "oracle" (default; needs the privileged channel), or
/// an `OracleReasoner` / `OpenAiReasoner`; `tagger` is "oracle" (default), None (no semantic
/// grounding), or an `OracleTagger` / `RamTagger`. `seed` is the episode seed that the backends'
/// draws use. The GIL is released during the step (HTTP included).
#[pyclass(module = "rememnav._native", name = "Agent")]
pub(crate) struct PyAgent {
    agent: Agent,
}

#[pymethods]
impl PyAgent {
    #[new]
    // `tagger` comes through `**options` because left out (the oracle) and None (no tagger)
    // differ, which a pyo3 default cannot express.
    #[pyo3(signature = (target, *, config = None, reasoner = None, seed = 0, **options))]
    fn new(
        target: &str,
        config: Option<PyAgentConfig>,
        reasoner: Option<&Bound<'_, PyAny>>,
        seed: u64,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mut tagger_arg = None;
        if let Some(options) = options {
            for (key, value) in options.iter() {
                match key.extract::<String>()?.as_str() {
                    "tagger" => tagger_arg = Some(value),
                    other => {
                        return Err(PyTypeError::new_err(format!(
                            "Agent() got an unexpected keyword argument '{other}'"
                        )));
                    }
                }
            }
        }
        let mut config = config.map_or_else(AgentConfig::default, |c| c.config);
        let reasoner: Arc<dyn Reasoner> = reasoner_from_py(reasoner)?;
        let tagger: Option<Arc<dyn Tagger>> = tagger_from_py(tagger_arg.as_ref())?;
        if tagger.is_none() {
            // As `rememnav eval --tagger none`: no tagger, no grounding.
            config.modules.semantic_grounding = false;
        }
        let mut agent = Agent::new(config, reasoner, tagger).map_err(|e| agent_error(&e))?;
        agent.reset(target, seed).map_err(|e| agent_error(&e))?;
        Ok(Self { agent })
    }

    /// Starts a new episode: clears memory, goal buffer and explored map. `target` defaults to
    /// the current one, `seed` (the episode seed) to 0.
    #[pyo3(signature = (target = None, seed = None))]
    fn reset(&mut self, target: Option<&str>, seed: Option<u64>) -> PyResult<()> {
        let target = target.map_or_else(|| self.agent.target().to_owned(), str::to_owned);
        let seed = seed.unwrap_or(0);
        self.agent.reset(&target, seed).map_err(|e| agent_error(&e))
    }

    /// One decision step on `observation`: `(MoveAction | StopAction, record)`, the record a dict
    /// of everything the step did (queries and answers, trigger hits, candidates, goal buffer,
    /// fallbacks, per-module timings in seconds).
    fn act(
        &mut self,
        py: Python<'_>,
        observation: &PyObservation,
    ) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
        let obs = Arc::clone(&observation.obs);
        let runtime = runtime()?;
        let agent = &mut self.agent;
        let record =
            py.detach(|| runtime.block_on(agent.step(&obs))).map_err(|e| agent_error(&e))?;
        Ok((action_to_py(py, &record.action)?, to_py(py, &record)?))
    }

    /// The target category.
    #[getter]
    fn target(&self) -> &str {
        self.agent.target()
    }

    /// The configuration.
    #[getter]
    fn config(&self) -> PyAgentConfig {
        PyAgentConfig { config: *self.agent.config() }
    }

    /// The episodic memory 𝓜ₜ, oldest first: dicts with `position` (x, y, z), `description` and
    /// `step`.
    #[getter]
    fn memory(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let nodes: Vec<serde_json::Value> = self
            .agent
            .memory()
            .iter()
            .map(|n| {
                serde_json::json!({
                    "position": [n.position.x, n.position.y, n.position.z],
                    "description": n.description,
                    "step": n.step,
                })
            })
            .collect();
        to_py(py, &nodes)
    }

    /// The goal buffer 𝒢ₜ: a dict with `estimates` (list of (x, y, z)) and `mean` ((x, y, z) or
    /// None).
    #[getter]
    fn goal_buffer(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let goals = self.agent.goal_buffer();
        let estimates: Vec<[f64; 3]> = goals.estimates().iter().map(|p| [p.x, p.y, p.z]).collect();
        let mean = goals.mean().map(|p| [p.x, p.y, p.z]);
        to_py(py, &serde_json::json!({ "estimates": estimates, "mean": mean }))
    }

    /// The reasoner's description (kind, model, settings; never a key).
    #[getter]
    fn reasoner_info(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.agent.reasoner().info())
    }

    fn __repr__(&self) -> String {
        let info = self.agent.reasoner().info();
        format!(
            "Agent(target={:?}, reasoner={:?}, tagger={}, memory={})",
            self.agent.target(),
            info.kind,
            self.agent
                .tagger()
                .map_or_else(|| "None".to_owned(), |t| format!("{:?}", t.info().kind)),
            self.agent.memory().len()
        )
    }
}

/// Checks that `value` is not NaN or infinite (`what` names it).
pub(crate) fn finite(value: f64, what: &str) -> PyResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PyValueError::new_err(format!("{what} must be a finite number, got {value:?}")))
    }
}
