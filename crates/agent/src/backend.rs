//! The [`Reasoner`] (the paper's four VLM queries) and [`Tagger`] (RAM) traits, with their typed
//! requests and answers.
//!
//! Both traits are object safe and `Send + Sync`, so that a runner can hold an
//! `Arc<dyn Reasoner>` and issue queries of many episodes concurrently from one runtime. Every
//! method returns a boxed `Send` future ([`BoxFuture`]) borrowing the request; backends that do
//! I/O (the OpenAI-compatible client, the RAM client) await inside it, the oracles answer at
//! once. The loop measures each call's wall time itself, so a backend need not time itself.
//!
//! Requests carry the whole [`Observation`] so that the oracle backends can read its privileged
//! semantic channel; HTTP backends must use only the images and text fields.

use std::future::Future;
use std::pin::Pin;

use rememnav_geometry::{LazyRgbImage, Observation, Point3, PolarAction, ViewLabel};
use serde::{Deserialize, Serialize};

use crate::error::BackendError;
use crate::sampling::Candidate;
use crate::usage::QueryUsage;

/// A boxed, `Send` future: what every backend method returns.
pub type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = T> + Send + 'a>>;

/// The result of one backend call.
pub type BackendResult<T> = Result<T, BackendError>;

/// What a backend is, for result files and recordings: results always name the reasoner and
/// its settings (an oracle's numbers are not VLM results).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BackendInfo {
    /// Kind, e.g. `"oracle"` or `"openai"`.
    pub kind: String,
    /// Model or variant, e.g. `"qwen3-vl-8b"` or `"oracle/noisy"`.
    pub model: String,
    /// Settings that change answers (noise model, temperature, endpoint without credentials).
    pub settings: serde_json::Value,
}

/// Identifies a query for seeding and logging: the same context gives an oracle the same
/// random draws, whatever else ran before.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct QueryContext {
    /// The episode's seed (set by [`crate::Agent::reset`]).
    pub episode_seed: u64,
    /// The decision step.
    pub step: u32,
}

/// The tags of one view, in the order the tagger gave them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ViewTags {
    /// The view.
    pub view: ViewLabel,
    /// Tags, e.g. `["armchair", "lamp"]`.
    pub tags: Vec<String>,
    /// What tagging this view cost, when the backend counts it (summed into
    /// [`crate::StepRecord::tag_usage`] by the loop; not serialised here).
    #[serde(skip)]
    pub usage: Option<QueryUsage>,
}

impl ViewTags {
    /// The paper's prior line for this view: `"Angle 30: armchair, lamp"` (`"Angle 30: none"`
    /// when the view has no tag).
    pub fn line(&self) -> String {
        if self.tags.is_empty() {
            format!("Angle {}: none", self.view.degrees())
        } else {
            format!("Angle {}: {}", self.view.degrees(), self.tags.join(", "))
        }
    }
}

/// Request to tag the six views.
#[derive(Debug, Clone, Copy)]
pub struct TagRequest<'a> {
    /// Seeding and logging context.
    pub context: QueryContext,
    /// The observation (its six RGB views are what a real tagger sees).
    pub observation: &'a Observation,
}

/// The initial decision over the panorama (Eq. 1).
#[derive(Debug, Clone, Copy)]
pub struct NavigateRequest<'a> {
    /// Seeding and logging context.
    pub context: QueryContext,
    /// The observation.
    pub observation: &'a Observation,
    /// The six views tiled 2×3 with "Angle α" labels: `V_t^pan`. Tiled on first
    /// [`get`](LazyRgbImage::get): a backend that does not look at images never pays for it.
    pub panorama: &'a LazyRgbImage,
    /// The directional semantic prior 𝒮ₜ, `None` when semantic grounding is off.
    pub tags: Option<&'a [ViewTags]>,
    /// The target category c, e.g. `"bed"`.
    pub target: &'a str,
}

/// The structured answer 𝓡ₜ = ⟨`a_dir`, `f_goal`, e, d⟩ (Eq. 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NavigateAnswer {
    /// `a_dir` ∈ 𝒜.
    pub direction: ViewLabel,
    /// `f_goal`: the target is predicted to be visible in `direction`.
    pub target_visible: bool,
    /// e: the decision rationale.
    pub rationale: String,
    /// d: the panoramic scene description stored in memory.
    pub description: String,
    /// The model's raw text, when the backend has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<String>,
    /// What the call cost, when the backend counts it (moved into
    /// [`crate::QueryRecord::usage`] by the loop; not serialised here).
    #[serde(skip)]
    pub usage: Option<QueryUsage>,
}

/// The history-conditioned revision (Eq. 7): the navigate inputs (panorama, 𝒮ₜ, target), the
/// direction being revised and the retrieved node `i*`.
///
/// Eq. 7's inputs are the panorama, 𝒮ₜ, c and `d_{i*}`; the initial direction is what the
/// correction revises (the trigger fired for it). Everything else the agent knows (the initial
/// rationale, how long ago and how far the node is) travels only in
/// [`context`](Self::context), which is `None` unless
/// [`crate::AgentConfig::correction_context`] is on.
#[derive(Debug, Clone, Copy)]
pub struct CorrectRequest<'a> {
    /// What was asked at the initial decision.
    pub navigate: NavigateRequest<'a>,
    /// `a_dir`: the initial direction, in which the trigger found the retrieved node.
    pub initial_direction: ViewLabel,
    /// `d_{i*}`: the retrieved node's description.
    pub historical_description: &'a str,
    /// `p_{i*}`: the retrieved node's world position, as the agent stored it in 𝓜.
    pub historical_position: Point3,
    /// Context beyond Eq. 7, only with [`crate::AgentConfig::correction_context`].
    pub context: Option<CorrectionContext<'a>>,
}

/// What a correction prompt may add to Eq. 7's inputs when
/// [`crate::AgentConfig::correction_context`] is on (off by default: the paper's query has
/// none of it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectionContext<'a> {
    /// The initial decision's rationale `e_t`; `None` after a rejected claim, whose rationale
    /// says that the target is visible.
    pub initial_rationale: Option<&'a str>,
    /// How many steps ago the retrieved node was stored.
    pub steps_ago: u32,
    /// Planar distance from the agent to the retrieved node (metres).
    pub distance_m: f64,
}

/// The revised direction `ã_dir` (Eq. 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrectAnswer {
    /// `ã_dir` ∈ 𝒜 (may equal the initial direction).
    pub direction: ViewLabel,
    /// Why.
    pub rationale: String,
    /// The model's raw text, when the backend has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<String>,
    /// What the call cost, when the backend counts it (moved into
    /// [`crate::QueryRecord::usage`] by the loop; not serialised here).
    #[serde(skip)]
    pub usage: Option<QueryUsage>,
}

/// Target verification on one view (Eq. 8).
#[derive(Debug, Clone, Copy)]
pub struct VerifyRequest<'a> {
    /// Seeding and logging context.
    pub context: QueryContext,
    /// The observation.
    pub observation: &'a Observation,
    /// The view `j(a_dir)` to verify.
    pub view: ViewLabel,
    /// That view's RGB image (shaded on first [`get`](LazyRgbImage::get)).
    pub image: &'a LazyRgbImage,
    /// The target category c.
    pub target: &'a str,
}

/// `v_t` (Eq. 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerifyAnswer {
    /// `v_t` = 1: the target is really in the view.
    pub verified: bool,
    /// Why.
    pub rationale: String,
    /// The model's raw text, when the backend has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<String>,
    /// What the call cost, when the backend counts it (moved into
    /// [`crate::QueryRecord::usage`] by the loop; not serialised here).
    #[serde(skip)]
    pub usage: Option<QueryUsage>,
}

/// Whether the arrows lead to a verified target or explore.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// Exploration arrows (clipped, capped); pick the one that best follows the direction.
    Explore,
    /// Approach arrows (unclipped, finer spacing); pick the one that reaches the target.
    Approach,
}

/// The choice among numbered arrows (Eq. 12).
#[derive(Debug, Clone, Copy)]
pub struct SelectActionRequest<'a> {
    /// Seeding and logging context.
    pub context: QueryContext,
    /// The observation.
    pub observation: &'a Observation,
    /// The final view `j(ā_dir)`.
    pub view: ViewLabel,
    /// Its RGB with the numbered arrows drawn (drawn on first [`get`](LazyRgbImage::get)).
    pub annotated: &'a LazyRgbImage,
    /// The candidates, numbered 1..=N left to right (`candidates[k].number == k + 1`).
    pub candidates: &'a [Candidate],
    /// The target category c.
    pub target: &'a str,
    /// Explore or approach.
    pub mode: ActionMode,
}

/// m* (Eq. 12).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SelectActionAnswer {
    /// The chosen arrow's number, 1..=N. In [`ActionMode::Approach`], 0 means that no arrow
    /// ends at the target (WMNav's `GoalVLM` answer 0): the agent then explores in the same view
    /// and adds no goal estimate. In [`ActionMode::Explore`], 0 is not a valid answer.
    pub number: u32,
    /// Why.
    pub rationale: String,
    /// The model's raw text, when the backend has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<String>,
    /// What the call cost, when the backend counts it (moved into
    /// [`crate::QueryRecord::usage`] by the loop; not serialised here).
    #[serde(skip)]
    pub usage: Option<QueryUsage>,
}

/// Answers that carry a [`QueryUsage`], so that the loop can move it into the record.
pub(crate) trait WithUsage {
    /// Takes the usage out of the answer.
    fn take_usage(&mut self) -> Option<QueryUsage>;
    /// The usage, left in place (the answer log records it).
    #[cfg(feature = "http")]
    fn usage(&self) -> Option<QueryUsage>;
    /// Sets the usage (a replayed answer costs what the recorded one did).
    #[cfg(feature = "http")]
    fn set_usage(&mut self, usage: Option<QueryUsage>);
}

macro_rules! with_usage {
    ($($t:ty),*) => {$(
        impl WithUsage for $t {
            fn take_usage(&mut self) -> Option<QueryUsage> {
                self.usage.take()
            }
            #[cfg(feature = "http")]
            fn usage(&self) -> Option<QueryUsage> {
                self.usage
            }
            #[cfg(feature = "http")]
            fn set_usage(&mut self, usage: Option<QueryUsage>) {
                self.usage = usage;
            }
        }
    )*};
}
with_usage!(NavigateAnswer, CorrectAnswer, VerifyAnswer, SelectActionAnswer);

impl SelectActionAnswer {
    /// The chosen candidate's move, if `number` names one of `candidates`.
    pub fn action_in(&self, candidates: &[Candidate]) -> Option<PolarAction> {
        candidates.iter().find(|c| c.number == self.number).map(|c| c.action)
    }
}

/// The paper's four VLM queries.
///
/// An answer the backend cannot turn into the typed response (unparsable, out of range) is
/// reported as [`BackendError::Unusable`]; the loop then applies its documented fallback.
pub trait Reasoner: Send + Sync {
    /// What this backend is, for result files.
    fn info(&self) -> BackendInfo;

    /// The initial decision (Eq. 1).
    fn navigate<'a>(
        &'a self,
        request: &'a NavigateRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<NavigateAnswer>>;

    /// The correction query (Eq. 7).
    fn correct<'a>(
        &'a self,
        request: &'a CorrectRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<CorrectAnswer>>;

    /// Target verification (Eq. 8).
    fn verify<'a>(
        &'a self,
        request: &'a VerifyRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<VerifyAnswer>>;

    /// Arrow selection (Eq. 12).
    fn select_action<'a>(
        &'a self,
        request: &'a SelectActionRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<SelectActionAnswer>>;
}

/// Tags each of the six views (the paper uses RAM).
pub trait Tagger: Send + Sync {
    /// What this backend is, for result files.
    fn info(&self) -> BackendInfo;

    /// Tags for the six views, in [`ViewLabel::ALL`] order.
    fn tag<'a>(
        &'a self,
        request: &'a TagRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<Vec<ViewTags>>>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tag_lines_follow_the_paper() {
        let tags = ViewTags {
            view: ViewLabel::Deg30,
            tags: vec!["armchair".into(), "lamp".into(), "carpet".into(), "couch".into()],
            usage: None,
        };
        assert_eq!(tags.line(), "Angle 30: armchair, lamp, carpet, couch");
        assert_eq!(
            ViewTags { view: ViewLabel::Deg270, tags: vec![], usage: None }.line(),
            "Angle 270: none"
        );
    }

    #[test]
    fn traits_are_object_safe() {
        fn takes(_: Option<&dyn Reasoner>, _: Option<&dyn Tagger>) {}
        takes(None, None);
    }
}
