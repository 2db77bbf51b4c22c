//! Reasoner and tagger backends: the seeded oracles and the HTTP clients (OpenAI-compatible VLM,
//! RAM tagging service), configured as `rememnav eval` configures them.
//!
//! Settings are the fields of the Rust configs (`OracleConfig`, `OpenAiConfig`, `RamConfig`:
//! `docs/backends.md` lists them); the API key is only ever named by its environment variable,
//! and reprs show the backend's `info` (URL without credentials, model, settings).

use std::sync::Arc;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rememnav_agent::oracle::{OracleConfig, OracleNoise, OracleReasoner, OracleTagger};
use rememnav_agent::{OpenAiConfig, OpenAiReasoner, RamConfig, RamTagger, Reasoner, Tagger};

use crate::errors::{SetupError, agent_error};
use crate::pyjson::{merged, to_json, to_py};
use crate::runtime::runtime;

/// The oracle configuration of `seed`, `noise` ("default", "none" or "hard") and `settings`.
fn oracle_config(
    seed: u64,
    noise: &str,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<OracleConfig> {
    let noise = match noise {
        "default" => OracleNoise::default(),
        "none" => OracleNoise::none(),
        "hard" => OracleNoise::hard(),
        other => {
            return Err(PyValueError::new_err(format!(
                "noise must be \"default\", \"none\" or \"hard\", got {other:?}"
            )));
        }
    };
    let settings = settings.map(|s| to_json(s.as_any(), "settings")).transpose()?;
    let config =
        merged(&OracleConfig { seed, noise, ..OracleConfig::default() }, settings, "settings")?;
    config.validate().map_err(|e| agent_error(&e))?;
    Ok(config)
}

/// The `info` of a backend as a repr: `Name(kind=…, model=…, settings=…)`.
fn info_repr(name: &str, info: &rememnav_agent::BackendInfo) -> String {
    format!("{name}(kind={:?}, model={:?}, settings={})", info.kind, info.model, info.settings)
}

/// A Rust config from its defaults and the `**settings` of a constructor.
fn config_from<T: serde::Serialize + serde::de::DeserializeOwned>(
    defaults: &T,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<T> {
    merged(defaults, settings.map(|s| to_json(s.as_any(), "settings")).transpose()?, "settings")
}

/// Builds an HTTP backend inside the module's runtime (reqwest's client is made there); a
/// config error is a `ValueError`, anything else a `SetupError` naming `what`.
fn http_backend<T>(
    what: &str,
    build: impl FnOnce() -> Result<T, rememnav_agent::AgentError>,
) -> PyResult<Arc<T>> {
    let runtime = runtime()?;
    let _guard = runtime.enter();
    build().map(Arc::new).map_err(|e| match e {
        rememnav_agent::AgentError::Config { .. } => agent_error(&e),
        other => SetupError::new_err(format!("setting up the {what}: {other}")),
    })
}

/// A backend class: the Rust backend in an `Arc`, its constructor (whose body gives the
/// backend), and the `info` getter and repr that every backend shares.
macro_rules! backend_class {
    (
        $(#[$doc:meta])*
        $name:ident($py_name:literal) holds $field:ident: $ty:ty;
        #[pyo3(signature = $sig:tt)]
        fn new($($args:tt)*) $body:block
    ) => {
        $(#[$doc])*
        #[pyclass(module = "rememnav._native", name = $py_name, frozen)]
        pub(crate) struct $name {
            $field: Arc<$ty>,
        }

        #[pymethods]
        impl $name {
            #[new]
            #[pyo3(signature = $sig)]
            fn new($($args)*) -> PyResult<Self> {
                let $field: PyResult<Arc<$ty>> = $body;
                Ok(Self { $field: $field? })
            }

            /// What this backend is (kind, model, settings that change answers; URLs without
            /// credentials, never a key), as result files record it.
            #[getter]
            fn info(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
                to_py(py, &self.$field.info())
            }

            fn __repr__(&self) -> String {
                info_repr($py_name, &self.$field.info())
            }
        }
    };
}

backend_class! {
    /// The reasoner that answers from the simulator's semantic channel with a seeded look-alike
    /// noise model (`noise="none"`: a perfect oracle, `"hard"`: a harsher model; see
    /// `docs/oracle.md`). Needs observations with the privileged
    /// channel (`Simulator(..., privileged=True)`). Its numbers are not VLM results.
    PyOracleReasoner("OracleReasoner") holds reasoner: OracleReasoner;
    #[pyo3(signature = (seed = 0, noise = "default", **settings))]
    fn new(seed: u64, noise: &str, settings: Option<&Bound<'_, PyDict>>) {
        let config = oracle_config(seed, noise, settings)?;
        OracleReasoner::new(config).map(Arc::new).map_err(|e| agent_error(&e))
    }
}

backend_class! {
    /// The tagger that reads each view's categories from the semantic channel.
    PyOracleTagger("OracleTagger") holds tagger: OracleTagger;
    #[pyo3(signature = (seed = 0, noise = "default", **settings))]
    fn new(seed: u64, noise: &str, settings: Option<&Bound<'_, PyDict>>) {
        let config = oracle_config(seed, noise, settings)?;
        OracleTagger::new(config).map(Arc::new).map_err(|e| agent_error(&e))
    }
}

backend_class! {
    /// A client of an OpenAI-compatible chat-completions server (vLLM, SGLang, Ollama, Gemini,
    /// OpenAI) for the four VLM queries. `base_url` goes up to `/v1`; the API key is read from the
    /// environment variable named by `api_key_env` (unset or empty: no key). Further settings
    /// (`temperature`, `structured_output`, `max_tokens`, `image_format`, `http={...}`, …) are the
    /// fields of `[openai]` in a `rememnav eval --config` file.
    PyOpenAiReasoner("OpenAiReasoner") holds reasoner: OpenAiReasoner;
    #[pyo3(signature = (base_url = None, model = None, api_key_env = None, **settings))]
    fn new(
        base_url: Option<String>,
        model: Option<String>,
        api_key_env: Option<String>,
        settings: Option<&Bound<'_, PyDict>>,
    ) {
        let mut config = config_from(&OpenAiConfig::default(), settings)?;
        config.base_url = base_url.unwrap_or(config.base_url);
        config.model = model.unwrap_or(config.model);
        config.api_key_env = api_key_env.unwrap_or(config.api_key_env);
        http_backend("OpenAI-compatible client", || OpenAiReasoner::new(config))
    }
}

backend_class! {
    /// A client of a RAM tagging service (`POST {url}/tag`, README § The RAM contract). Further
    /// settings (`threshold`, `max_tags_per_view`, `api_key_env`, `http={...}`, …) are the fields
    /// of `[ram]` in a `rememnav eval --config` file.
    PyRamTagger("RamTagger") holds tagger: RamTagger;
    #[pyo3(signature = (url = None, **settings))]
    fn new(url: Option<String>, settings: Option<&Bound<'_, PyDict>>) {
        let mut config = config_from(&RamConfig::default(), settings)?;
        config.url = url.unwrap_or(config.url);
        http_backend("RAM client", || RamTagger::new(config))
    }
}

/// The reasoner named or given by `value` (None or "oracle": the default oracle).
pub(crate) fn reasoner_from_py(value: Option<&Bound<'_, PyAny>>) -> PyResult<Arc<dyn Reasoner>> {
    let Some(value) = value else {
        return oracle_reasoner();
    };
    if let Ok(name) = value.extract::<String>() {
        return match name.as_str() {
            "oracle" => oracle_reasoner(),
            other => Err(PyValueError::new_err(format!(
                "reasoner must be \"oracle\", an OracleReasoner or an OpenAiReasoner, got {other:?}"
            ))),
        };
    }
    if let Ok(r) = value.cast::<PyOracleReasoner>() {
        return Ok(Arc::clone(&r.get().reasoner) as Arc<dyn Reasoner>);
    }
    if let Ok(r) = value.cast::<PyOpenAiReasoner>() {
        return Ok(Arc::clone(&r.get().reasoner) as Arc<dyn Reasoner>);
    }
    Err(PyTypeError::new_err(format!(
        "reasoner must be \"oracle\", an OracleReasoner or an OpenAiReasoner, got {}",
        type_name(value)
    )))
}

fn oracle_reasoner() -> PyResult<Arc<dyn Reasoner>> {
    Ok(Arc::new(OracleReasoner::new(OracleConfig::default()).map_err(|e| agent_error(&e))?))
}

/// The tagger named or given by `value` ("oracle", the default when left out, or None: no
/// tagger).
pub(crate) fn tagger_from_py(
    value: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<Arc<dyn Tagger>>> {
    let Some(value) = value else {
        return oracle_tagger().map(Some);
    };
    if value.is_none() {
        return Ok(None);
    }
    if let Ok(name) = value.extract::<String>() {
        return match name.as_str() {
            "oracle" => oracle_tagger().map(Some),
            "none" => Ok(None),
            other => Err(PyValueError::new_err(format!(
                "tagger must be \"oracle\", \"none\", None, an OracleTagger or a RamTagger, got {other:?}"
            ))),
        };
    }
    if let Ok(t) = value.cast::<PyOracleTagger>() {
        return Ok(Some(Arc::clone(&t.get().tagger) as Arc<dyn Tagger>));
    }
    if let Ok(t) = value.cast::<PyRamTagger>() {
        return Ok(Some(Arc::clone(&t.get().tagger) as Arc<dyn Tagger>));
    }
    Err(PyTypeError::new_err(format!(
        "tagger must be \"oracle\", \"none\", None, an OracleTagger or a RamTagger, got {}",
        type_name(value)
    )))
}

fn oracle_tagger() -> PyResult<Arc<dyn Tagger>> {
    Ok(Arc::new(OracleTagger::new(OracleConfig::default()).map_err(|e| agent_error(&e))?))
}

/// The Python type name of `value`, for messages.
pub(crate) fn type_name(value: &Bound<'_, PyAny>) -> String {
    value.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string())
}

// What `rememnav.evaluate` takes from a backend object: the configuration it was made with.

impl PyOracleReasoner {
    /// The noise model it was made with.
    pub(crate) fn noise(&self) -> &rememnav_agent::oracle::OracleNoise {
        &self.reasoner.config().noise
    }
}

impl PyOracleTagger {
    /// The noise model it was made with.
    pub(crate) fn noise(&self) -> &rememnav_agent::oracle::OracleNoise {
        &self.tagger.config().noise
    }
}

impl PyOpenAiReasoner {
    /// The client's configuration.
    pub(crate) fn config(&self) -> &OpenAiConfig {
        self.reasoner.config()
    }
}

impl PyRamTagger {
    /// The client's configuration.
    pub(crate) fn config(&self) -> &RamConfig {
        self.tagger.config()
    }
}
