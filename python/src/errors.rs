//! Rust errors as Python exceptions.
//!
//! Bad arguments (invalid parameters, unknown names, observations that do not fit their camera,
//! agent config fields) raise `ValueError`. Everything else raises a subclass of
//! `rememnav.RememnavError`, one per error category of `rememnav eval`'s `error_kind`:
//!
//! | exception | `kind` | raised for |
//! |---|---|---|
//! | `SimulatorError` | `environment` | the simulator failed (files, I/O, stepping a finished episode) |
//! | `SceneFileError(SimulatorError)` | `environment` | a scene file that is not a valid `.rvox` |
//! | `AgentError` | `agent` | the decision loop failed (memory, geometry) |
//! | `BackendError` | `backend` | a reasoner or tagger refused a request or cannot serve it |
//! | `BackendTransientError(BackendError)` | `backend_transient` | a server failed after its retries (timeouts, 5xx, 429, refused connections) |
//! | `SetupError` | `setup` | an evaluation or a backend could not be set up |

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use rememnav_sim::SimError;

create_exception!(rememnav, RememnavError, PyException, "Base class of every rememnav error.");
create_exception!(
    rememnav,
    SimulatorError,
    RememnavError,
    "The simulator failed: files, I/O, an episode that cannot run (kind \"environment\")."
);
create_exception!(
    rememnav,
    SceneFileError,
    SimulatorError,
    "A scene file that is not a valid .rvox scene; the message says where."
);
create_exception!(
    rememnav,
    AgentError,
    RememnavError,
    "The decision loop failed (kind \"agent\")."
);
create_exception!(
    rememnav,
    BackendError,
    RememnavError,
    "A reasoner or tagger refused a request or cannot serve it (kind \"backend\")."
);
create_exception!(
    rememnav,
    BackendTransientError,
    BackendError,
    "A model server failed after its retries; trying later may help (kind \"backend_transient\")."
);
create_exception!(
    rememnav,
    SetupError,
    RememnavError,
    "An evaluation or a backend could not be set up (kind \"setup\")."
);

/// Adds the exception types to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("RememnavError", py.get_type::<RememnavError>())?;
    m.add("SimulatorError", py.get_type::<SimulatorError>())?;
    m.add("SceneFileError", py.get_type::<SceneFileError>())?;
    m.add("AgentError", py.get_type::<AgentError>())?;
    m.add("BackendError", py.get_type::<BackendError>())?;
    m.add("BackendTransientError", py.get_type::<BackendTransientError>())?;
    m.add("SetupError", py.get_type::<SetupError>())?;
    Ok(())
}

/// A simulator error as a Python exception.
pub(crate) fn sim_error(error: &SimError) -> PyErr {
    let message = error.to_string();
    match error {
        SimError::UnknownName { .. }
        | SimError::InvalidParameter { .. }
        | SimError::Config { .. }
        | SimError::EpisodeFile { .. }
        | SimError::Episodes(_)
        | SimError::EpisodeStart { .. }
        | SimError::Geometry(_) => PyValueError::new_err(message),
        SimError::SceneFile { .. } => SceneFileError::new_err(message),
        SimError::Io { .. } | SimError::Write { .. } => SimulatorError::new_err(message),
    }
}

/// A backend error as a Python exception.
pub(crate) fn backend_error(error: &rememnav_agent::BackendError) -> PyErr {
    if error.is_transient() {
        BackendTransientError::new_err(error.to_string())
    } else {
        BackendError::new_err(error.to_string())
    }
}

/// An agent error as a Python exception.
pub(crate) fn agent_error(error: &rememnav_agent::AgentError) -> PyErr {
    use rememnav_agent::AgentError as E;
    match error {
        E::Config { .. } | E::Target(_) | E::Observation { .. } => {
            PyValueError::new_err(error.to_string())
        }
        E::Backend(e) => backend_error(e),
        E::Environment(e) => match e.downcast_ref::<SimError>() {
            Some(sim) => SimulatorError::new_err(sim.to_string()),
            None => SimulatorError::new_err(error.to_string()),
        },
        E::Memory(_) | E::Geometry(_) => AgentError::new_err(error.to_string()),
    }
}

/// A geometry error (always about an argument) as `ValueError`.
pub(crate) fn geometry_error(error: &rememnav_geometry::GeometryError) -> PyErr {
    PyValueError::new_err(error.to_string())
}

/// A failed evaluation as a Python exception: the category of the first rememnav error in the
/// chain, else [`SetupError`]. The message is the whole chain, as `rememnav eval` prints it.
pub(crate) fn eval_error(error: &anyhow::Error) -> PyErr {
    let message = format!("{error:#}");
    for cause in error.chain() {
        if let Some(e) = cause.downcast_ref::<rememnav_agent::AgentError>() {
            return match e {
                rememnav_agent::AgentError::Backend(b) if b.is_transient() => {
                    BackendTransientError::new_err(message)
                }
                rememnav_agent::AgentError::Backend(_) => BackendError::new_err(message),
                _ => SetupError::new_err(message),
            };
        }
        if cause.downcast_ref::<SimError>().is_some() {
            return SimulatorError::new_err(message);
        }
    }
    SetupError::new_err(message)
}
