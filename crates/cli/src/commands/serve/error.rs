//! The service's errors: a status and a JSON body that names the code, the field and what was
//! expected. No handler panics on a request, and none answers 500 for a bad one.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use rememnav_agent::{AgentError, BackendError};
use serde::Serialize;

/// An error answer: `{"error": {"code", "message", "field"?, "kind"?, "query"?}}`.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
#[schema(as = ErrorDetail)]
pub(super) struct ApiError {
    /// HTTP status.
    #[serde(skip)]
    pub status: StatusCode,
    /// Stable machine-readable code: `invalid_json`, `invalid_field`, `invalid_multipart`,
    /// `invalid_observation`, `unreadable_body`, `body_too_large`, `body_timeout`,
    /// `image_too_large`, `step_too_large`, `unauthorized`,
    /// `unknown_episode`, `no_route`, `method_not_allowed`, `step_in_progress`, `step_mismatch`,
    /// `episode_over`, `too_many_episodes`, `decode_budget_exhausted`, `body_budget_exhausted`,
    /// `backend_failed`, `agent_error`, `recording_failed`, `internal`; each response says which
    /// it may carry.
    pub code: &'static str,
    /// What was wrong and what was expected, for a person.
    pub message: String,
    /// The JSON path of the offending field (`views[2].depth.data`), when one is to blame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// For a backend failure: `backend_transient` or `backend` (as `rememnav eval`'s
    /// `error_kind`), and the query that failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = super::openapi::error_kind)]
    pub kind: Option<&'static str>,
    /// The query that failed (`navigate`, `tag`, …), for a backend failure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub query: Option<String>,
    /// Seconds after which the same request may succeed (the `Retry-After` header).
    #[serde(skip)]
    pub retry_after_s: Option<u32>,
}

impl ApiError {
    /// An error without a field.
    pub(super) fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            code,
            message: message.into(),
            field: None,
            kind: None,
            query: None,
            retry_after_s: None,
        }
    }

    /// A 400 `invalid_field` naming `field`.
    pub(super) fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: Some(field.into()),
            ..Self::new(StatusCode::BAD_REQUEST, "invalid_field", message)
        }
    }

    /// The same error with another status and code (e.g. a size limit).
    pub(super) fn with(mut self, status: StatusCode, code: &'static str) -> Self {
        self.status = status;
        self.code = code;
        self
    }

    /// The same error with a `Retry-After` of `seconds`.
    pub(super) fn retry_after(mut self, seconds: u32) -> Self {
        self.retry_after_s = Some(seconds);
        self
    }

    /// A body that is not the JSON the route expects; names the path serde got to.
    pub(super) fn json(error: &serde_path_to_error::Error<serde_json::Error>) -> Self {
        let path = error.path().to_string();
        let inner = error.inner();
        let code =
            if inner.is_syntax() || inner.is_eof() { "invalid_json" } else { "invalid_field" };
        Self {
            field: (path != ".").then_some(path),
            ..Self::new(StatusCode::BAD_REQUEST, code, inner.to_string())
        }
    }

    /// An agent error of a step. A backend failure is 504 when trying again may help (timeouts,
    /// 5xx and 429 after the retries) and 502 when the server refused or broke the contract; a
    /// bad observation is 400; anything else is the agent's own failure, 500.
    pub(super) fn agent(error: &AgentError) -> Self {
        match error {
            AgentError::Backend(backend) => Self::backend(backend),
            AgentError::Observation { message, .. } => Self::new(
                StatusCode::BAD_REQUEST,
                "invalid_observation",
                format!("the observation does not fit the episode: {message}"),
            ),
            other => Self::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                "agent_error",
                format!("the decision step failed: {other}"),
            ),
        }
    }

    fn backend(error: &BackendError) -> Self {
        let (status, kind) = if error.is_transient() {
            (StatusCode::GATEWAY_TIMEOUT, "backend_transient")
        } else {
            (StatusCode::BAD_GATEWAY, "backend")
        };
        Self {
            kind: Some(kind),
            query: Some(error.query().to_string()),
            ..Self::new(status, "backend_failed", error.to_string())
        }
    }
}

/// The wire shape of every error answer.
#[derive(Serialize, utoipa::ToSchema)]
#[schema(as = Error)]
pub(super) struct Body<'a> {
    /// What went wrong.
    error: &'a ApiError,
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&Body { error: &self }).unwrap_or_else(|_| {
            br#"{"error":{"code":"internal","message":"unserialisable error"}}"#.to_vec()
        });
        let mut response = (self.status, body).into_response();
        response
            .headers_mut()
            .insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
        if self.status == StatusCode::UNAUTHORIZED {
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        if let Some(seconds) = self.retry_after_s {
            response.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(seconds));
        }
        // A body refused before it was read whole (too large, too slow) leaves the rest of it on
        // the connection: it cannot carry another request.
        if matches!(self.status, StatusCode::PAYLOAD_TOO_LARGE | StatusCode::REQUEST_TIMEOUT) {
            response.headers_mut().insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
        response
    }
}
