//! The two sides of a distributed evaluation (`rememnav::eval::{Collector, ChunkRunner}`) for an
//! engine written in Python (`rememnav.ray`): the driver's `Collector` writes the one run
//! directory from chunk results; each worker's `ChunkRunner` runs chunks and returns their
//! results as bytes. The GIL is released while either works.

use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rememnav::eval::{
    BadChunk, ChunkRunner, Collector, EvalEvent, ExecutionSection, Lease, LeaseOffer, RunManifest,
    StopCause,
};

use crate::eval::{PyEvalOptions, PyEvalReport, error, event_dict};

/// A lease as Python holds it: `(requests, usd)`, either `None` when not capped.
type PyLease = (Option<u64>, Option<f64>);

fn lease_of(lease: Option<PyLease>) -> Option<Lease> {
    lease.map(|(requests, usd)| Lease { requests, usd })
}

fn execution(text: &str) -> PyResult<ExecutionSection> {
    ExecutionSection::from_json(text).map_err(|e| PyValueError::new_err(format!("{e:#}")))
}

fn events(py: Python<'_>, events: &[EvalEvent]) -> PyResult<Vec<Py<PyDict>>> {
    events.iter().map(|e| event_dict(py, e).map(Bound::unbind)).collect()
}

/// The driver's side: prepares the run (the run directory locked, its manifest written or a
/// resumed run's checked) and writes it from the chunks' results.
#[pyclass(module = "rememnav._native", name = "Collector")]
pub(crate) struct PyCollector {
    /// `None` once finished.
    inner: Option<Collector>,
}

impl PyCollector {
    fn get(&mut self) -> PyResult<&mut Collector> {
        self.inner.as_mut().ok_or_else(|| PyValueError::new_err("the collector has finished"))
    }
}

#[pymethods]
impl PyCollector {
    /// Prepares the run of `options`, with `execution` (JSON of the manifest's
    /// `run.execution`).
    #[new]
    fn new(py: Python<'_>, options: PyRef<'_, PyEvalOptions>, execution: &str) -> PyResult<Self> {
        let execution = self::execution(execution)?;
        let options = options.options.clone();
        let inner = py.detach(|| Collector::prepare(&options, execution)).map_err(|e| error(&e))?;
        Ok(Self { inner: Some(inner) })
    }

    /// The ids of the episodes without a result, in selection order.
    fn pending(&mut self) -> PyResult<Vec<String>> {
        Ok(self.get()?.pending().into_iter().map(|p| p.episode_id).collect())
    }

    /// The manifest (`config.json`) as JSON, for the workers.
    fn manifest_json(&mut self) -> PyResult<String> {
        serde_json::to_string(self.get()?.manifest())
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The run directory.
    #[getter]
    fn run_dir(&mut self) -> PyResult<PathBuf> {
        Ok(self.get()?.run_dir().to_path_buf())
    }

    /// The event that starts the run (a progress dict).
    fn started(&mut self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        let event = self.get()?.started();
        Ok(event_dict(py, &event)?.unbind())
    }

    /// Whether the run has a budget (`max_requests`, `max_usd` with a priced model).
    #[getter]
    fn budgeted(&mut self) -> PyResult<bool> {
        Ok(self.get()?.budgeted())
    }

    /// A lease `(requests, usd)` for a chunk of `episodes` episodes, one of `free_slots`
    /// chunks that may start now, or `None`: no budget (see `budgeted`) or nothing left of it.
    fn lease(&mut self, free_slots: usize, episodes: usize) -> PyResult<Option<PyLease>> {
        Ok(match self.get()?.lease(free_slots, episodes) {
            LeaseOffer::Lease(l) => Some((l.requests, l.usd)),
            LeaseOffer::Unlimited | LeaseOffer::Spent => None,
        })
    }

    /// Whether the run is stopping (cancelled, budget spent, a server down).
    #[getter]
    fn stopping(&mut self) -> PyResult<bool> {
        Ok(self.get()?.stop_cause().is_some())
    }

    /// Writes the result (bytes from `ChunkRunner.run`) of the chunk `ids` run under `lease`;
    /// returns the progress events of its lines and the ids to hand out again. Bytes that are
    /// not a chunk result raise `ValueError` (the chunk may run again); a run directory that
    /// cannot be written raises `RememnavError`.
    fn accept_chunk(
        &mut self,
        py: Python<'_>,
        ids: Vec<String>,
        data: &[u8],
        lease: Option<PyLease>,
    ) -> PyResult<(Vec<Py<PyDict>>, Vec<String>)> {
        let collector = self.get()?;
        let outcome = py.detach(|| collector.accept_chunk(&ids, data, lease_of(lease)));
        match outcome {
            Ok(o) => Ok((events(py, &o.events)?, o.retry)),
            Err(e) if e.downcast_ref::<BadChunk>().is_some() => {
                Err(PyValueError::new_err(format!("{e:#}")))
            }
            Err(e) => Err(error(&e)),
        }
    }

    /// Writes the chunk `ids` as failed with `message` (an `internal` error line each; they run
    /// again on resume); its lease counts as spent. Returns the progress events.
    fn fail_chunk(
        &mut self,
        py: Python<'_>,
        ids: Vec<String>,
        lease: Option<PyLease>,
        message: &str,
    ) -> PyResult<Vec<Py<PyDict>>> {
        let collector = self.get()?;
        let written =
            collector.fail_chunk(&ids, lease_of(lease), message).map_err(|e| error(&e))?;
        events(py, &written)
    }

    /// Stops the run: `cause` is `"cancelled"` or `"budget"`. Returns the `stopping` event, or
    /// `None` when the run stops already.
    fn stop(&mut self, py: Python<'_>, cause: &str) -> PyResult<Option<Py<PyDict>>> {
        let cause = match cause {
            "cancelled" => StopCause::Cancelled,
            "budget" => StopCause::Budget,
            other => {
                return Err(PyValueError::new_err(format!(
                    "cause: \"cancelled\" or \"budget\", got {other:?}"
                )));
            }
        };
        match self.get()?.stop(cause) {
            Some(e) => Ok(Some(event_dict(py, &e)?.unbind())),
            None => Ok(None),
        }
    }

    /// Writes `summary.json` and returns the report; `execution` (JSON) replaces the manifest's
    /// (the hosts that ran chunks). The collector is finished afterwards.
    #[pyo3(signature = (execution = None))]
    fn finish(&mut self, py: Python<'_>, execution: Option<&str>) -> PyResult<PyEvalReport> {
        let execution = execution.map(self::execution).transpose()?;
        let collector =
            self.inner.take().ok_or_else(|| PyValueError::new_err("the collector has finished"))?;
        let report = py.detach(|| collector.finish(None, execution)).map_err(|e| error(&e))?;
        Ok(PyEvalReport { report })
    }
}

/// A worker's side: the options' backends and episodes, ready to run chunks (from several
/// threads at once).
#[pyclass(module = "rememnav._native", name = "ChunkRunner", frozen)]
pub(crate) struct PyChunkRunner {
    runner: ChunkRunner,
}

#[pymethods]
impl PyChunkRunner {
    /// Checks `options`, builds the backends and selects the episodes.
    #[new]
    fn new(py: Python<'_>, options: PyRef<'_, PyEvalOptions>) -> PyResult<Self> {
        let options = options.options.clone();
        let runner = py.detach(|| ChunkRunner::new(&options)).map_err(|e| error(&e))?;
        Ok(Self { runner })
    }

    /// Episodes the options select.
    #[getter]
    fn selected(&self) -> usize {
        self.runner.selected()
    }

    /// Runs the episodes `ids` of the run whose manifest is `manifest_json` (the driver's)
    /// under `lease`, maps and recordings going through `scratch` (a directory of the caller's);
    /// returns the chunk's result as bytes for `Collector.accept_chunk`.
    fn run<'py>(
        &self,
        py: Python<'py>,
        manifest_json: &str,
        ids: Vec<String>,
        lease: Option<PyLease>,
        scratch: PathBuf,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let manifest = RunManifest::parse(manifest_json).map_err(|e| error(&e))?;
        let bytes = py
            .detach(|| {
                self.runner
                    .run(&manifest, &ids, lease_of(lease), &scratch)
                    .and_then(|result| result.encode())
            })
            .map_err(|e| error(&e))?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// Stops every chunk of this runner: no episode starts after it; the ones running finish
    /// and are returned.
    fn cancel(&self) {
        self.runner.cancel_token().cancel();
    }
}
