//! The service's answers checked against its `OpenAPI` document (`crates/cli/openapi.json`,
//! which a unit test keeps equal to the one generated from the code): every answer the serve
//! suite's client gets is matched to its route and status, its content type must be one the
//! document names, and a JSON body must validate against the documented schema (JSON Schema
//! 2020-12, the dialect of `OpenAPI` 3.1). An undocumented status of a documented route fails the
//! test that got it.
//!
//! Declared by the serve suite alone (`#[path]`), which installs [`check`] as the client's
//! answer check; the other users of `common` do not link the validator.

use std::collections::HashMap;
use std::sync::{LazyLock, Mutex, PoisonError};

use serde_json::Value;

/// The document as checked in.
pub(crate) static DOCUMENT: LazyLock<Value> =
    LazyLock::new(|| serde_json::from_str(include_str!("../../crates/cli/openapi.json")).unwrap());

/// Validators by JSON pointer of the schema in the document, compiled once.
static VALIDATORS: LazyLock<Mutex<HashMap<String, std::sync::Arc<jsonschema::Validator>>>> =
    LazyLock::new(Mutex::default);

/// Answers validated so far, by `METHOD template status`.
static CHECKED: LazyLock<Mutex<HashMap<String, usize>>> = LazyLock::new(Mutex::default);

/// How many answers of `METHOD template status` (e.g. `POST /v1/episodes 201`) were validated
/// in this process.
pub(crate) fn checked(key: &str) -> usize {
    CHECKED.lock().unwrap_or_else(PoisonError::into_inner).get(key).copied().unwrap_or(0)
}

/// The document's path template `path` matches (`/v1/episodes/{id}` for `/v1/episodes/x`).
pub(crate) fn template(path: &str) -> Option<String> {
    let path = path.split('?').next().unwrap_or(path);
    let segments: Vec<&str> = path.split('/').collect();
    DOCUMENT["paths"].as_object()?.keys().find_map(|t| {
        let parts: Vec<&str> = t.split('/').collect();
        let matches = parts.len() == segments.len()
            && parts
                .iter()
                .zip(&segments)
                .all(|(p, s)| (p.starts_with('{') && p.ends_with('}') && !s.is_empty()) || p == s);
        matches.then(|| t.clone())
    })
}

/// The validator of the schema at `pointer` in the document, with the document's components
/// resolvable from it.
fn validator(pointer: &str) -> std::sync::Arc<jsonschema::Validator> {
    let mut cache = VALIDATORS.lock().unwrap_or_else(PoisonError::into_inner);
    let entry = cache.entry(pointer.to_owned()).or_insert_with(|| {
        let schema = DOCUMENT.pointer(pointer).unwrap_or_else(|| panic!("no schema at {pointer}"));
        let mut root = schema.clone();
        root.as_object_mut()
            .unwrap_or_else(|| panic!("the schema at {pointer} is not an object"))
            .insert("components".into(), DOCUMENT["components"].clone());
        std::sync::Arc::new(
            jsonschema::draft202012::new(&root)
                .unwrap_or_else(|e| panic!("the schema at {pointer} does not compile: {e}")),
        )
    });
    std::sync::Arc::clone(entry)
}

/// Checks one answer: `status` with `content_type` and `body`, to `method path`.
///
/// # Panics
/// When the answer breaks the document: an undocumented status of a documented operation, a
/// content type the response does not name, or a body that does not validate.
pub(crate) fn check(method: &str, path: &str, status: u16, content_type: &str, body: &[u8]) {
    let method = method.to_ascii_lowercase();
    // Refusals of the connection layer (before any route: the connection cap's 503, a header
    // that never arrives) and unknown routes are errors of the common shape.
    let Some(template) = template(path) else {
        return check_error(status, content_type, body, &format!("{method} {path}"));
    };
    let escaped = template.replace('~', "~0").replace('/', "~1");
    let Some(operation) = DOCUMENT["paths"][&template].get(&method) else {
        // A method the route does not have: 405, the common error shape.
        assert_eq!(status, 405, "{method} {path}: not an operation of the document");
        return check_error(status, content_type, body, &format!("{method} {path}"));
    };
    let Some(response) = operation["responses"].get(status.to_string()) else {
        if status == 503 {
            // The connection cap refuses before routing.
            return check_error(status, content_type, body, &format!("{method} {path}"));
        }
        panic!(
            "{method} {template} answered {status}, which the document does not list (it lists \
             {:?}); body: {}",
            operation["responses"].as_object().map(|r| r.keys().collect::<Vec<_>>()),
            String::from_utf8_lossy(&body[..body.len().min(400)])
        );
    };
    let media = content_type.split(';').next().unwrap_or("").trim();
    let Some(content) = response.get("content") else {
        assert!(body.is_empty(), "{method} {template} {status}: a body the document does not have");
        return;
    };
    assert!(
        content.get(media).is_some(),
        "{method} {template} {status}: content type {content_type:?}, the document names {:?}",
        content.as_object().map(|c| c.keys().collect::<Vec<_>>())
    );
    if media == "application/json" {
        let pointer = format!(
            "/paths/{escaped}/{method}/responses/{status}/content/application~1json/schema"
        );
        validate(&pointer, body, &format!("{method} {template} {status}"));
    }
    *CHECKED
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .entry(format!("{} {template} {status}", method.to_ascii_uppercase()))
        .or_default() += 1;
}

/// An error answer outside the document's operations must still be the common error shape.
fn check_error(status: u16, content_type: &str, body: &[u8], what: &str) {
    assert!(status >= 400, "{what}: {status} outside the document's operations");
    if content_type.starts_with("application/json") {
        validate("/components/schemas/Error", body, &format!("{what} {status}"));
    }
}

fn validate(pointer: &str, body: &[u8], what: &str) {
    let instance: Value = serde_json::from_slice(body).unwrap_or_else(|e| {
        panic!("{what}: the body is not JSON ({e}): {}", String::from_utf8_lossy(body))
    });
    let validator = validator(pointer);
    let errors: Vec<String> = validator
        .iter_errors(&instance)
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect();
    assert!(
        errors.is_empty(),
        "{what}: the answer breaks the document's schema:\n  {}\nanswer: {}",
        errors.join("\n  "),
        serde_json::to_string(&instance).unwrap_or_default().chars().take(2000).collect::<String>()
    );
}
