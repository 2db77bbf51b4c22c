//! The native module `rememnav._native` of the `rememnav` wheel: pyo3 classes and functions over
//! the simulator (`rememnav-sim`), the agent (`rememnav-agent`), its memory and the evaluation of
//! the `rememnav` command line.
//!
//! The pure-Python package `rememnav` (python/rememnav/) re-exports everything from here and adds
//! `evaluate`'s keyword arguments; `.pyi` stubs sit next to it. Nothing here panics on user input:
//! bad arguments raise `ValueError`/`TypeError`, failures raise a `RememnavError` subclass
//! (see `errors.rs`). The GIL is released while rendering, stepping, deciding and waiting on HTTP.

// pyo3 extracts Python arguments into owned values (`PathBuf`, `Vec`), and methods take `&self`
// whatever the type's size: these are the shapes of a Python API, not choices to lint.
#![allow(clippy::needless_pass_by_value, reason = "pyo3 extracts arguments by value")]
#![allow(clippy::wrong_self_convention, reason = "Python methods (`to_dict`) take `&self`")]
#![allow(clippy::unused_self, reason = "Python methods take `self` even when they ignore it")]

mod agent;
mod backends;
mod distributed;
mod errors;
mod eval;
mod metrics;
mod observation;
mod pyjson;
mod runtime;
mod scene;
mod simulator;

use pyo3::prelude::*;

/// The module: classes, functions and exception types.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<scene::PyScene>()?;
    m.add_class::<scene::PyEpisode>()?;
    m.add_class::<scene::PyEpisodeSet>()?;
    m.add_function(wrap_pyfunction!(scene::builtin_episodes, m)?)?;
    m.add_function(wrap_pyfunction!(scene::load_episodes, m)?)?;
    m.add_class::<observation::PyPose>()?;
    m.add_class::<observation::PyView>()?;
    m.add_class::<observation::PyObservation>()?;
    m.add_class::<simulator::PySimulator>()?;
    m.add_class::<agent::PyMoveAction>()?;
    m.add_class::<agent::PyStopAction>()?;
    m.add_class::<agent::PyAgentConfig>()?;
    m.add_class::<agent::PyAgent>()?;
    m.add_class::<backends::PyOracleReasoner>()?;
    m.add_class::<backends::PyOracleTagger>()?;
    m.add_class::<backends::PyOpenAiReasoner>()?;
    m.add_class::<backends::PyRamTagger>()?;
    m.add_function(wrap_pyfunction!(metrics::success, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::spl, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::soft_spl, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::episode_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(eval::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(eval::sweep, m)?)?;
    m.add_class::<eval::PyEvalOptions>()?;
    m.add_class::<distributed::PyCollector>()?;
    m.add_class::<distributed::PyChunkRunner>()?;
    m.add_class::<eval::PyEvalReport>()?;
    m.add_function(wrap_pyfunction!(eval::eval_options, m)?)?;
    Ok(())
}
