//! `rememnav eval` from Python: the command line's own evaluation (`rememnav::evaluate`), so
//! the summary is the one `rememnav eval` writes, computed by the same code.

use pyo3::prelude::*;

use crate::errors::eval_error;
use crate::pyjson::to_py;

/// Runs `rememnav eval` with `args` (the words after `eval`; they must include `--out DIR`) and
/// returns the run's `summary.json` as a dict. The GIL is released while it runs. The Python
/// wrapper `rememnav.evaluate` builds `args` from keyword arguments.
#[pyfunction]
pub(crate) fn evaluate_cli(py: Python<'_>, args: Vec<String>) -> PyResult<Py<PyAny>> {
    let summary = py.detach(|| rememnav::evaluate(&args)).map_err(|e| eval_error(&e))?;
    to_py(py, &summary)
}
