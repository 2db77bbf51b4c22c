//! Plain data between serde and Python (dicts, lists, numbers, strings) through JSON text, so
//! that records and configs have exactly the shape of their JSON files.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// `value` as Python data (`json.loads` of its JSON).
pub(crate) fn to_py<T: Serialize>(py: Python<'_>, value: &T) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| PyValueError::new_err(format!("encoding as JSON: {e}")))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// Python data (`json.dumps`-able) as a JSON value; `what` names the argument in errors.
pub(crate) fn to_json(value: &Bound<'_, PyAny>, what: &str) -> PyResult<serde_json::Value> {
    let text: String = value
        .py()
        .import("json")?
        .call_method1("dumps", (value,))
        .map_err(|e| {
            PyTypeError::new_err(format!(
                "{what} must be plain data (dict, list, str, number, bool, None): {e}"
            ))
        })?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

/// `defaults` with the keys of `overrides` replaced (recursively for objects), decoded as `T`;
/// unknown keys and wrong types raise `ValueError` naming `what`.
pub(crate) fn merged<T: Serialize + DeserializeOwned>(
    defaults: &T,
    overrides: Option<serde_json::Value>,
    what: &str,
) -> PyResult<T> {
    let mut value = serde_json::to_value(defaults)
        .map_err(|e| PyValueError::new_err(format!("{what}: {e}")))?;
    if let Some(overrides) = overrides {
        merge(&mut value, overrides);
    }
    serde_json::from_value(value).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

fn merge(into: &mut serde_json::Value, from: serde_json::Value) {
    match (into, from) {
        (serde_json::Value::Object(into), serde_json::Value::Object(from)) => {
            for (key, value) in from {
                match into.get_mut(&key) {
                    Some(slot) => merge(slot, value),
                    None => {
                        into.insert(key, value);
                    }
                }
            }
        }
        (slot, value) => *slot = value,
    }
}
