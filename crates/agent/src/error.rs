//! Errors of the agent crate.

use std::time::Duration;

use crate::usage::QueryUsage;

/// Which of the four reasoner queries (or the tagger) an error or record is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QueryKind {
    /// Initial decision over the panorama (Eq. 1).
    Navigate,
    /// History-conditioned revision (Eq. 7).
    Correct,
    /// Single-view target verification (Eq. 8).
    Verify,
    /// Choice among the numbered arrows (Eq. 12).
    SelectAction,
    /// Per-view tagging (RAM).
    Tag,
}

impl QueryKind {
    /// The snake-case name used in records and logs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Navigate => "navigate",
            Self::Correct => "correct",
            Self::Verify => "verify",
            Self::SelectAction => "select_action",
            Self::Tag => "tag",
        }
    }
}

impl std::fmt::Display for QueryKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A reasoner or tagger call that failed.
///
/// The loop treats [`BackendError::Unusable`] as a model answer it cannot use and applies the
/// documented fallback (counted in the step record); every other variant ends the episode with
/// the error.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// The backend answered, but the answer cannot be used (unparsable, out of range).
    #[error("{query} answer is unusable: {reason}")]
    Unusable {
        /// The query.
        query: QueryKind,
        /// What was wrong, e.g. `"direction \"45\" is not one of 30, 90, 150, 210, 270, 330"`.
        reason: String,
        /// The raw answer text, when there was one.
        raw: Option<String>,
        /// What the call cost (requests, re-asks, tokens), when the backend counts it.
        usage: Option<QueryUsage>,
    },
    /// The backend could not be reached or answered with an error, after the retries its
    /// policy allows. `transient` says whether trying again later may help.
    #[error("{query} request failed{}: {message}", if *transient { " (transient)" } else { "" })]
    Transport {
        /// The query.
        query: QueryKind,
        /// Whether a later retry may succeed (timeouts, 429, 5xx).
        transient: bool,
        /// What happened (never contains credentials).
        message: String,
        /// How long the backend asked us to wait, when it said (Retry-After).
        retry_after: Option<Duration>,
        /// What the call cost before it failed (requests, retries), when the backend counts it.
        usage: Option<QueryUsage>,
    },
    /// A run's budget ([`RequestGate`](crate::http::RequestGate) of the `http` feature:
    /// `--max-requests`, `--max-usd`) refused the request before it was sent. Not a model
    /// failure: the episode is cut short, not scored.
    #[error("{query} request refused: {message}")]
    Budget {
        /// The query.
        query: QueryKind,
        /// Which cap is reached.
        message: String,
        /// What the call cost before the refusal.
        usage: Option<QueryUsage>,
    },
    /// The request cannot be served by this backend (e.g. an oracle without a privileged
    /// channel).
    #[error("{query} request cannot be served: {message}")]
    Unsupported {
        /// The query.
        query: QueryKind,
        /// Why.
        message: String,
    },
}

impl BackendError {
    /// The query the error is about.
    pub fn query(&self) -> QueryKind {
        match self {
            Self::Unusable { query, .. }
            | Self::Transport { query, .. }
            | Self::Budget { query, .. }
            | Self::Unsupported { query, .. } => *query,
        }
    }

    /// What the call cost before it failed, when the backend counts it.
    pub fn usage(&self) -> Option<QueryUsage> {
        match self {
            Self::Unusable { usage, .. }
            | Self::Transport { usage, .. }
            | Self::Budget { usage, .. } => *usage,
            Self::Unsupported { .. } => None,
        }
    }

    /// Whether trying again later may help (a transient transport failure).
    pub fn is_transient(&self) -> bool {
        matches!(self, Self::Transport { transient: true, .. })
    }
}

/// Errors of the decision loop.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// An [`crate::AgentConfig`] field is invalid.
    #[error("agent config field `{field}` must be {expected}, got {value}")]
    Config {
        /// Dotted field path, e.g. `"sampling.clip_fraction"`.
        field: &'static str,
        /// What is expected.
        expected: &'static str,
        /// The value given.
        value: String,
    },
    /// The observation is not usable (sizes disagree with the intrinsics, bad pose, …).
    #[error("observation at step {step}: {message}")]
    Observation {
        /// The observation's step.
        step: u32,
        /// What is wrong.
        message: String,
    },
    /// The target category is empty or not printable.
    #[error("target category must be a non-empty name, got {0:?}")]
    Target(String),
    /// A backend call failed for a reason the loop cannot fall back from.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// The memory or goal buffer refused an input.
    #[error(transparent)]
    Memory(#[from] rememnav_memory::MemoryError),
    /// Geometry (images, actions) refused an input.
    #[error(transparent)]
    Geometry(#[from] rememnav_geometry::GeometryError),
    /// The environment failed.
    #[error("environment: {0}")]
    Environment(#[source] Box<dyn std::error::Error + Send + Sync>),
}
