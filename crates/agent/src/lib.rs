//! The ReMemNav decision loop (paper Eq. 1–15), its backends and its records.
//!
//! * [`AgentConfig`]: K, τθ, `d_stop`, the step limit, the sampling constants and the three
//!   ablation switches, with the paper's defaults.
//! * [`Reasoner`] and [`Tagger`]: the four VLM queries and the per-view tagger, async and object
//!   safe; [`oracle`] answers them from the privileged semantic channel with a seeded noise
//!   model so that everything runs without a GPU.
//! * [`sampling`]: the navigability mask, ray tracing, the action proposer and the numbered
//!   arrows.
//!
//! The agent never reads simulator internals: it sees the [`rememnav_geometry::Observation`]
//! and acts through [`rememnav_geometry::Environment`].

mod backend;
mod config;
mod error;
pub mod oracle;
pub mod sampling;

pub use backend::{
    ActionMode, BackendInfo, BackendResult, BoxFuture, CorrectAnswer, CorrectRequest,
    NavigateAnswer, NavigateRequest, QueryContext, Reasoner, SelectActionAnswer,
    SelectActionRequest, TagRequest, Tagger, VerifyAnswer, VerifyRequest, ViewTags,
};
pub use config::{AgentConfig, ModuleSwitches, SamplingConfig};
pub use error::{AgentError, BackendError, QueryKind};
