//! Habitat's ObjectNav metrics on plain numbers, computed by `rememnav-sim`'s
//! `EpisodeMetricsTracker` (the code that scores every simulated episode), so that they agree
//! with `rememnav eval` to the bit, undefined cases included.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rememnav_geometry::Point3;
use rememnav_sim::{EpisodeMetrics, EpisodeMetricsTracker};

use crate::agent::finite;
use crate::pyjson::to_py;

/// Scores an episode: STOP called or not, final DTG and d* (None: unreachable), path length p.
fn score(
    stop_called: bool,
    distance_to_goal_m: Option<f64>,
    shortest_path_m: Option<f64>,
    path_length_m: f64,
    success_distance_m: f64,
) -> PyResult<EpisodeMetrics> {
    let non_negative = |value: f64, what: &str| {
        if finite(value, what)? < 0.0 {
            return Err(PyValueError::new_err(format!("{what} must be ≥ 0, got {value:?}")));
        }
        Ok(value)
    };
    for (value, what) in
        [(distance_to_goal_m, "distance_to_goal_m"), (shortest_path_m, "shortest_path_m")]
    {
        if let Some(v) = value {
            non_negative(v, what)?;
        }
    }
    non_negative(path_length_m, "path_length_m")?;
    if non_negative(success_distance_m, "success_distance_m")? == 0.0 {
        return Err(PyValueError::new_err("success_distance_m must be > 0, got 0.0"));
    }
    // A straight path of length p from the origin gives the tracker p exactly.
    let mut tracker =
        EpisodeMetricsTracker::new(success_distance_m, Point3::origin(), shortest_path_m);
    tracker.moved_to(Point3::new(path_length_m, 0.0, 0.0));
    Ok(tracker.finish(stop_called, distance_to_goal_m))
}

/// Habitat's Success: STOP was called and the final geodesic distance to goal is below
/// `success_distance_m` (strictly; 1.0 m in the paper's protocol, 0.1 m in Habitat's strict
/// one). An unreachable position (None) fails.
#[pyfunction]
#[pyo3(signature = (stop_called, distance_to_goal_m, success_distance_m = 1.0))]
pub(crate) fn success(
    stop_called: bool,
    distance_to_goal_m: Option<f64>,
    success_distance_m: f64,
) -> PyResult<bool> {
    Ok(score(stop_called, distance_to_goal_m, distance_to_goal_m, 0.0, success_distance_m)?.success)
}

/// SPL of one episode: `success · d* / max(d*, p)` with d* the shortest-path (geodesic)
/// distance at the start and p the length of the path taken, both in metres. d* = p = 0 gives 1
/// on success; an unreachable start (d* None) gives 0.
#[pyfunction]
pub(crate) fn spl(
    success: bool,
    shortest_path_m: Option<f64>,
    path_length_m: f64,
) -> PyResult<f64> {
    // A successful episode ends at DTG 0 < any success distance, a failed one is not stopped.
    Ok(score(success, Some(0.0), shortest_path_m, path_length_m, 1.0)?.spl)
}

/// SoftSPL of one episode: `max(0, 1 − DTG / d*) · d* / max(d*, p)`.
#[pyfunction]
pub(crate) fn soft_spl(
    distance_to_goal_m: Option<f64>,
    shortest_path_m: Option<f64>,
    path_length_m: f64,
) -> PyResult<f64> {
    Ok(score(false, distance_to_goal_m, shortest_path_m, path_length_m, 1.0)?.soft_spl)
}

/// Every metric of one episode as a dict (`success`, `spl`, `soft_spl`, `distance_to_goal`,
/// `start_distance`, `path_length`, `stop_called`), as `Simulator.metrics()` and each line of
/// `rememnav eval`'s episodes.jsonl report them.
#[pyfunction]
#[pyo3(signature = (stop_called, distance_to_goal_m, shortest_path_m, path_length_m, success_distance_m = 1.0))]
pub(crate) fn episode_metrics(
    py: Python<'_>,
    stop_called: bool,
    distance_to_goal_m: Option<f64>,
    shortest_path_m: Option<f64>,
    path_length_m: f64,
    success_distance_m: f64,
) -> PyResult<Py<PyAny>> {
    let m =
        score(stop_called, distance_to_goal_m, shortest_path_m, path_length_m, success_distance_m)?;
    to_py(py, &m)
}
