//! The ReMemNav decision loop (paper Eq. 1–15), its backends and its records.
//!
//! * [`Agent`]: one decision per [`Agent::step`]; [`run_episode`] drives any
//!   [`rememnav_geometry::Environment`].
//! * [`AgentConfig`]: K, τθ, `d_stop`, the step limit, the sampling constants and the three
//!   ablation switches, with the paper's defaults.
//! * [`Reasoner`] and [`Tagger`]: the four VLM queries and the per-view tagger, async and object
//!   safe; [`oracle`] answers them from the privileged semantic channel with a seeded noise
//!   model so that everything runs without a GPU.
//! * [`sampling`]: the navigability mask, ray tracing, the action proposer and the numbered
//!   arrows.
//! * [`StepRecord`]: everything a step did (images, tags, queries and answers, trigger hits, the
//!   retrieved node, candidates, the action, the goal buffer, fallbacks, per-module timings);
//!   [`EpisodeStats`] counts over an episode's records.
//!
//! The agent never reads simulator internals: it sees the [`rememnav_geometry::Observation`]
//! and acts through [`rememnav_geometry::Environment`].
//!
//! # Features
//!
//! | feature | default | gives | pulls in |
//! |---|---|---|---|
//! | `http` | yes | [`http`] ([`HttpClient`], [`HttpPolicy`], [`ApiKey`], [`ImageFormat`], [`RequestGate`](http::RequestGate)), [`OpenAiReasoner`] and [`OpenAiConfig`], [`RamTagger`] and [`RamConfig`], answer record/replay ([`replay`]) | reqwest (hyper, rustls, tokio), url, httpdate, image, base64 |
//! | `recording` | yes | MCAP episode recordings: [`recording`], [`EpisodeRecorder`] | foxglove (the SDK, without TLS or WebSocket) |
//!
//! Either feature brings the crate's JPEG encoder (the images sent to a VLM and those in a
//! recording are JPEG). With `default-features = false` the crate is the decision loop alone:
//! [`Agent`], [`run_episode`], the [`Reasoner`] and [`Tagger`] traits, [`stages`], [`sampling`],
//! the [`oracle`] backends, [`StepRecord`], [`EpisodeStats`], [`BackendError`] — and what
//! needs no transport: the paper's prompts ([`openai::prompts`]), tolerant answer parsing
//! ([`openai::extract_json_object`]), the RAM answer format and synonyms ([`ram`]). It needs no
//! async runtime of its own: implement [`Reasoner`] (and, for semantic grounding, [`Tagger`])
//! and [`rememnav_geometry::Environment`]; `examples/embed_agent.rs` does both for a grid world
//! (`cargo run -p rememnav-agent --no-default-features --example embed_agent`).
//!
//! # One decision step
//!
//! [`Agent::step`] runs the [`stages`] in this order (`docs/paper-fidelity.md` maps each to
//! its equation and test):
//!
//! 1. **Stop check** (Eq. 15): when the goal buffer is non-empty and the planar distance to its
//!    mean is below `d_stop`, the step is STOP and nothing is asked.
//! 2. **Ground** (if `semantic_grounding`): 𝒮ₜ, "Angle α: tag, tag" lines as the tagger
//!    returned them ([`ViewTags::line`]).
//! 3. **Navigate** (Eq. 1) over the 2×3 panorama with 10 px gaps and "Angle α" labels.
//! 4. **Verify** (Eq. 8–9) the single view `a_dir` when the target is claimed visible (if
//!    `target_verification`; when off, f̃ = f). A step with f̃ = 0 empties the goal buffer
//!    ([`GoalBufferPolicy::clear_when_abandoned`]).
//! 5. **Recall and correct** (Eq. 4–7) when f̃ = 0 (if `memory_correction`): the nodes of
//!    𝓜ₜ₋₁ (stored at steps before t) are tested in view `a_dir` with that view's navigability
//!    mask; on a hit the furthest node's description goes to the correction query, whose
//!    direction is ā (Eq. 10).
//! 6. **Remember** (Eq. 3) (pₜ, dₜ) at every non-stop step, approach steps included.
//! 7. **Sample** (Eq. 11) in the final view ā: mask, rays, explored map, proposer (explore, or
//!    approach when f̃ = 1), numbered arrows; **select** (Eq. 12).
//! 8. **Estimate** (Eq. 13–14) when an approach arrow was chosen: its end point, whether or not
//!    the move will reach it (the motion stops at the obstacle, which is the point). When the
//!    reasoner answers 0 to the approach query (no arrow ends near the target: WMNav's approach
//!    rule), the step explores in the same view instead and adds no estimate
//!    ([`ApproachRecord`]).
//!
//! # Fallbacks (each recorded as a [`Fallback`] in the step record)
//!
//! * Navigate answer unusable: direction = the view with the longest free ray, target not
//!   visible, empty description (stored in memory as such).
//! * Verify answer unusable: the claim is treated as rejected
//!   ([`Fallback::TargetNotVerifiable`]), so the step explores.
//! * Correction answer unusable: the initial direction is kept.
//! * Tagging unusable: navigate without tag lines.
//! * The verified view has no approach arrow: its exploration arrows under the exploration
//!   prompt, no goal estimate ([`Fallback::NoApproachCandidate`]).
//! * No candidate in the final view: the other views by decreasing longest free ray, exploring;
//!   none anywhere: a [`SamplingConfig::fallback_move_m`] move along the longest free ray.
//! * Select-action answer unusable or naming no candidate: the candidate closest to the view's
//!   centre line (longest on ties), i.e. the arrow that best follows the chosen direction; when
//!   approaching, no goal estimate.
//!
//! Transport failures ([`BackendError::Transport`], [`BackendError::Unsupported`]) are not
//! fallen back from: the step fails with the error, and the runner decides (retry, skip the
//! episode, abort).

// Links to the items of a feature that is off render as plain text; the build with every
// feature on (the default) checks them all.
#![cfg_attr(
    not(all(feature = "http", feature = "recording")),
    allow(rustdoc::broken_intra_doc_links, reason = "links to items of features that are off")
)]

mod agent;
mod backend;
mod config;
mod episode;
mod error;
#[cfg(feature = "http")]
pub mod http;
// The images sent to a VLM and those in recordings are JPEG: either feature brings the encoder.
#[cfg(any(feature = "http", feature = "recording"))]
mod jpeg;
pub mod openai;
pub mod oracle;
pub mod ram;
mod record;
#[cfg(feature = "recording")]
pub mod recording;
#[cfg(feature = "http")]
pub mod replay;
pub mod sampling;
pub mod stages;
mod stats;
mod usage;

pub use agent::Agent;
pub use backend::{
    ActionMode, BackendInfo, BackendResult, BoxFuture, CorrectAnswer, CorrectRequest,
    CorrectionContext, NavigateAnswer, NavigateRequest, QueryContext, Reasoner, SelectActionAnswer,
    SelectActionRequest, TagRequest, Tagger, VerifyAnswer, VerifyRequest, ViewTags,
};
pub use config::{AgentConfig, GoalBufferPolicy, ModuleSwitches, SamplingConfig};
pub use episode::{EpisodeEnd, EpisodeRun, run_episode};
pub use error::{AgentError, BackendError, QueryKind};
#[cfg(feature = "http")]
pub use http::{ApiKey, HttpClient, HttpPolicy, ImageFormat};
#[cfg(feature = "http")]
pub use openai::{OpenAiConfig, OpenAiReasoner, StructuredOutput};
#[cfg(feature = "http")]
pub use ram::{RamConfig, RamTagger};
pub use record::{
    ApproachRecord, Fallback, GoalBufferRecord, ModuleTimings, QueryRecord, RetrievedNode,
    StepImages, StepRecord, TriggerRecord,
};
#[cfg(feature = "recording")]
pub use recording::{
    EpisodeRecorder, RecordingError, RecordingMeta, RecordingOptions, RecordingStats,
};
pub use stats::{EpisodeStats, REVISIT_MIN_GAP_STEPS, REVISIT_RADIUS_M};
pub use usage::QueryUsage;
