//! The module's one Tokio runtime, shared by every agent and backend.
//!
//! It is built on first use, so that importing `rememnav` starts no threads. A process forked
//! after that (multiprocessing, Ray) has the runtime's memory but not its threads: the first
//! call in the child builds a fresh runtime (the parent's is leaked there, never dropped, since
//! dropping would wait for threads that do not exist in the child).

use std::sync::{Arc, Mutex, PoisonError};

use pyo3::PyResult;
use tokio::runtime::Runtime;

use crate::errors::SetupError;

/// The runtime and the process that built it.
static RUNTIME: Mutex<Option<(u32, Arc<Runtime>)>> = Mutex::new(None);

/// Worker threads of the runtime: they only drive HTTP connections and timers (the decision
/// step itself runs on the calling thread), so a few suffice.
const MAX_WORKER_THREADS: usize = 4;

/// The shared multi-threaded runtime of this process.
pub(crate) fn runtime() -> PyResult<Arc<Runtime>> {
    let pid = std::process::id();
    let mut slot = RUNTIME.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((owner, runtime)) = slot.as_ref()
        && *owner == pid
    {
        return Ok(Arc::clone(runtime));
    }
    if let Some((_, inherited)) = slot.take() {
        // Forked: its threads stayed in the parent.
        std::mem::forget(inherited);
    }
    let threads = std::thread::available_parallelism()
        .map_or(1, std::num::NonZero::get)
        .min(MAX_WORKER_THREADS);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(threads)
        .thread_name("rememnav-py")
        .enable_all()
        .build()
        .map(Arc::new)
        .map_err(|e| SetupError::new_err(format!("starting the Tokio runtime: {e}")))?;
    *slot = Some((pid, Arc::clone(&runtime)));
    Ok(runtime)
}
