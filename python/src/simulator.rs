//! `Simulator`: one scene's renderer, motion model and navigation grid, running one episode at a
//! time.

use std::sync::Arc;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use rememnav_geometry::{CameraIntrinsics, CameraMount, Environment, ViewLabel};
use rememnav_sim::{NoiseConfig, SceneRuntime, SimConfig, SimEnvironment};

use crate::agent::action_from_py;
use crate::errors::{SimulatorError, geometry_error, sim_error};
use crate::observation::{PyObservation, PyPose, PyView};
use crate::pyjson::{merged, to_json, to_py};
use crate::scene::{PyEpisode, PyScene};

/// The simulator of one scene: `reset(episode)` places the agent at the episode's start and
/// renders the six views; `step(action)` turns and moves the body with collision (or stops) and
/// renders again. Deterministic: the same scene, episode and actions give the same observations,
/// bit for bit. The GIL is released while it renders and steps.
#[pyclass(module = "rememnav._native", name = "Simulator")]
pub(crate) struct PySimulator {
    runtime: Arc<SceneRuntime>,
    config: SimConfig,
    env: Option<SimEnvironment>,
}

impl PySimulator {
    fn running(&self) -> PyResult<&SimEnvironment> {
        self.env
            .as_ref()
            .ok_or_else(|| SimulatorError::new_err("no episode: call reset(episode) first"))
    }
}

#[pymethods]
impl PySimulator {
    /// A simulator of `scene` with the paper's camera (640×480, HFOV 79°, 0.88 m high, tilted
    /// −0.25 rad) and protocol (40 steps, success within 1.0 m). `privileged` adds the semantic
    /// channel that the oracle backends need. `noise` (a dict laid out as the `[noise]` table of
    /// `rememnav eval --config`: `seed`, `actuation`, `odometry`, `depth`) switches on the
    /// simulator's noise models; off by default.
    #[new]
    #[pyo3(signature = (scene, *, width = None, height = None, hfov_deg = None, camera_height_m = None, camera_tilt_rad = None, max_steps = None, success_distance_m = None, privileged = true, noise = None))]
    #[allow(clippy::too_many_arguments, reason = "keyword arguments of the Python constructor")]
    fn new(
        py: Python<'_>,
        scene: &PyScene,
        width: Option<u32>,
        height: Option<u32>,
        hfov_deg: Option<f64>,
        camera_height_m: Option<f64>,
        camera_tilt_rad: Option<f64>,
        max_steps: Option<u32>,
        success_distance_m: Option<f64>,
        privileged: bool,
        noise: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let defaults = SimConfig::default();
        let intrinsics = CameraIntrinsics::new(
            width.unwrap_or(defaults.intrinsics.width()),
            height.unwrap_or(defaults.intrinsics.height()),
            hfov_deg.map_or(defaults.intrinsics.hfov_rad(), f64::to_radians),
        )
        .map_err(|e| geometry_error(&e))?;
        let mount = CameraMount::new(
            camera_height_m.unwrap_or(defaults.mount.height_m),
            camera_tilt_rad.unwrap_or(defaults.mount.tilt_rad),
        )
        .map_err(|e| geometry_error(&e))?;
        let success_distance_m = success_distance_m.unwrap_or(defaults.success_distance_m);
        if !(success_distance_m.is_finite() && success_distance_m > 0.0) {
            return Err(PyValueError::new_err(format!(
                "success_distance_m must be a finite number > 0, got {success_distance_m:?}"
            )));
        }
        let max_steps = max_steps.unwrap_or(defaults.max_steps);
        if max_steps == 0 {
            return Err(PyValueError::new_err("max_steps must be at least 1, got 0"));
        }
        let noise: NoiseConfig = merged(
            &NoiseConfig::default(),
            noise.map(|n| to_json(n, "noise")).transpose()?,
            "noise",
        )?;
        let config = SimConfig {
            intrinsics,
            mount,
            max_steps,
            success_distance_m,
            privileged,
            noise,
            ..defaults
        };
        config.validate().map_err(|e| sim_error(&e))?;
        let scene = Arc::clone(&scene.scene);
        let runtime = py.detach(|| SceneRuntime::new(scene, &config)).map_err(|e| sim_error(&e))?;
        Ok(Self { runtime: Arc::new(runtime), config, env: None })
    }

    /// Starts `episode` (of this simulator's scene) and returns the first observation.
    fn reset(&mut self, py: Python<'_>, episode: &PyEpisode) -> PyResult<PyObservation> {
        let runtime = Arc::clone(&self.runtime);
        let config = self.config.clone();
        let (episode, goals) = (episode.episode.clone(), Arc::clone(&episode.goals));
        let (env, obs) = py
            .detach(|| {
                let mut env = SimEnvironment::new(runtime, config, episode, &goals)?;
                let obs = env.reset()?;
                Ok::<_, rememnav_sim::SimError>((env, obs))
            })
            .map_err(|e| sim_error(&e))?;
        self.env = Some(env);
        Ok(PyObservation::wrap(obs, false))
    }

    /// Executes `action` (a `MoveAction` or `StopAction`) and returns the next observation; its
    /// `done` is True once the episode is over (STOP, or the step limit).
    fn step(&mut self, py: Python<'_>, action: &Bound<'_, PyAny>) -> PyResult<PyObservation> {
        let action = action_from_py(action)?;
        let env = self
            .env
            .as_mut()
            .ok_or_else(|| SimulatorError::new_err("no episode: call reset(episode) first"))?;
        if env.is_done() {
            return Err(SimulatorError::new_err(
                "the episode is over: call reset(episode) to start another",
            ));
        }
        let result = py.detach(|| env.step(&action)).map_err(|e| sim_error(&e))?;
        Ok(PyObservation::wrap(result.observation, result.done))
    }

    /// Renders the views of an agent at `pose`: all six (a tuple of `View`, α order) when `view`
    /// is None, else the one with that angle in degrees (30, 90, …, 330). Does not touch the
    /// running episode.
    #[pyo3(signature = (pose, view = None))]
    fn render(&self, py: Python<'_>, pose: PyPose, view: Option<i64>) -> PyResult<Py<PyAny>> {
        let renderer = self.runtime.renderer();
        let (mount, intrinsics) = (self.config.mount, self.config.intrinsics);
        match view {
            Some(degrees) => {
                let label = ViewLabel::from_degrees(degrees).map_err(|e| geometry_error(&e))?;
                let camera =
                    rememnav_geometry::Camera::for_view(intrinsics, &pose.pose, &mount, label);
                let render = py.detach(|| renderer.render_lazy(&camera));
                Ok(Py::new(py, PyView::rendered(label, render))?.into_any())
            }
            None => {
                let renders =
                    py.detach(|| renderer.render_panorama_lazy(&pose.pose, &mount, intrinsics));
                let views = ViewLabel::ALL
                    .into_iter()
                    .zip(renders)
                    .map(|(label, render)| Py::new(py, PyView::rendered(label, render)))
                    .collect::<PyResult<Vec<_>>>()?;
                Ok(PyTuple::new(py, views)?.into_any().unbind())
            }
        }
    }

    /// Whether the running episode is over.
    #[getter]
    fn done(&self) -> bool {
        self.env.as_ref().is_some_and(SimEnvironment::is_done)
    }

    /// The agent's true pose in the running episode (None before reset): where the body is,
    /// what is rendered and scored. The same as `true_pose`.
    #[getter]
    fn pose(&self) -> Option<PyPose> {
        self.env.as_ref().and_then(SimEnvironment::pose).map(|pose| PyPose { pose })
    }

    /// The agent's true pose (None before reset).
    #[getter]
    fn true_pose(&self) -> Option<PyPose> {
        self.env.as_ref().and_then(SimEnvironment::true_pose).map(|pose| PyPose { pose })
    }

    /// The pose the observations carry (None before reset): the true pose, or under odometry
    /// drift the drifting estimate of it.
    #[getter]
    fn believed_pose(&self) -> Option<PyPose> {
        self.env.as_ref().and_then(SimEnvironment::believed_pose).map(|pose| PyPose { pose })
    }

    /// Geodesic distance to the nearest target view point, metres (None before reset, or when
    /// unreachable).
    #[getter]
    fn distance_to_goal_m(&self) -> Option<f64> {
        self.env.as_ref().and_then(SimEnvironment::distance_to_goal)
    }

    /// Collisions so far in the running episode.
    #[getter]
    fn collisions(&self) -> u32 {
        self.env.as_ref().map_or(0, SimEnvironment::collisions)
    }

    /// The Habitat metrics of the running episode so far (final once it is done): a dict with
    /// `success`, `spl`, `soft_spl`, `distance_to_goal`, `start_distance`, `path_length` and
    /// `stop_called`.
    fn metrics(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let metrics = self.running()?.metrics();
        to_py(py, &metrics)
    }

    fn __repr__(&self) -> String {
        let meta = self.runtime.scene().meta();
        let episode = self
            .env
            .as_ref()
            .map_or_else(|| "None".to_owned(), |e| format!("{:?}", e.episode().episode_id));
        format!(
            "Simulator(scene={:?}, size_px=({}, {}), episode={}, done={})",
            meta.name,
            self.config.intrinsics.width(),
            self.config.intrinsics.height(),
            episode,
            if self.done() { "True" } else { "False" }
        )
    }
}
