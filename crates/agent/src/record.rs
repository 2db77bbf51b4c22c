//! [`StepRecord`]: everything one decision step did, for recordings, reports and replay.

use std::time::Duration;

use std::sync::Arc;

use rememnav_geometry::{
    Action, AgentPose, ImageMask, LazyRgbImage, Point3, PoseSource, Real, ViewLabel,
};
use rememnav_memory::TriggerHit;
use serde::{Deserialize, Serialize};

use crate::backend::{
    ActionMode, CorrectAnswer, NavigateAnswer, SelectActionAnswer, VerifyAnswer, ViewTags,
};
use crate::error::QueryKind;
use crate::sampling::Candidate;
use crate::usage::QueryUsage;

/// One backend call: its answer, or why the answer could not be used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QueryRecord<A> {
    /// The answer, when usable.
    pub answer: Option<A>,
    /// Why the answer was unusable (then `answer` is `None` and a fallback applied).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unusable: Option<String>,
    /// The raw text of an unusable answer, when the backend had one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<String>,
    /// What the call cost (HTTP requests, retries, re-asks, tokens, images), when the backend
    /// counts it (the HTTP backends do, the oracles do not).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub usage: Option<QueryUsage>,
}

impl<A> QueryRecord<A> {
    /// A usable answer.
    pub fn answered(answer: A) -> Self {
        Self { answer: Some(answer), unusable: None, raw: None, usage: None }
    }
}

/// The node retrieved by Eq. 6.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RetrievedNode {
    /// The hit that won.
    pub hit: TriggerHit,
    /// The node's position (world).
    pub position: Point3,
    /// Its description `d_{i*}`, sent to the correction query.
    pub description: String,
}

/// The geometric trigger on 𝓜ₜ₋₁ in the selected view (Eq. 4–6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TriggerRecord {
    /// The view tested (the initial direction).
    pub view: ViewLabel,
    /// Nodes in 𝓜ₜ₋₁ when tested.
    pub history_len: usize,
    /// Every hit, in history order.
    pub hits: Vec<TriggerHit>,
    /// The furthest hit, when any.
    pub retrieved: Option<RetrievedNode>,
}

/// A fallback the loop applied instead of a model answer or a sampled move.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Fallback {
    /// A query's answer was unusable; `applied` says what the loop did instead.
    UnusableAnswer {
        /// The query.
        query: QueryKind,
        /// What was done instead.
        applied: String,
    },
    /// The claimed target could not be verified (the verification answer was unusable); the
    /// claim is treated as rejected.
    TargetNotVerifiable {
        /// The view of the claim.
        view: ViewLabel,
    },
    /// The verified view had no approach arrow: the agent explored instead (the same view's
    /// exploration arrows, then the other views'), under the exploration prompt and without a
    /// goal estimate.
    NoApproachCandidate {
        /// The verified view.
        view: ViewLabel,
    },
    /// The chosen view offered no candidate arrow; the view with the longest free ray was used.
    NoCandidateInView {
        /// The view that had no candidate.
        view: ViewLabel,
        /// The view used instead (`None`: no view had a candidate).
        used: Option<ViewLabel>,
    },
    /// No view offered a candidate: a short move along the longest free ray.
    NoCandidateAnywhere {
        /// The move made.
        r_m: Real,
        /// Its heading relative to the agent (radians, CCW).
        theta_rad: Real,
    },
}

/// Per-module wall time of one step (seconds). Not part of the decision: the same inputs give
/// the same record except for these numbers (see [`StepRecord::without_timings`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ModuleTimings {
    /// Tagging the six views.
    pub tagging_s: f64,
    /// Tiling the panorama.
    pub panorama_s: f64,
    /// The navigate query.
    pub navigate_s: f64,
    /// The verify query.
    pub verification_s: f64,
    /// Navigability mask of the initial view, trigger and retrieval.
    pub trigger_s: f64,
    /// The correction query.
    pub correction_s: f64,
    /// Navigability mask, rays, explored map and proposer for the final view (and fallbacks).
    pub sampling_s: f64,
    /// Numbering and drawing the arrows.
    pub drawing_s: f64,
    /// The select-action query.
    pub selection_s: f64,
    /// Executing the action in the environment (filled in by the episode runner).
    pub environment_s: f64,
    /// The whole decision, excluding the environment.
    pub decision_s: f64,
}

impl ModuleTimings {
    /// The modules as (name, seconds) pairs in pipeline order.
    pub fn entries(&self) -> [(&'static str, f64); 11] {
        [
            ("tagging", self.tagging_s),
            ("panorama", self.panorama_s),
            ("navigate", self.navigate_s),
            ("verification", self.verification_s),
            ("trigger", self.trigger_s),
            ("correction", self.correction_s),
            ("sampling", self.sampling_s),
            ("drawing", self.drawing_s),
            ("selection", self.selection_s),
            ("environment", self.environment_s),
            ("decision", self.decision_s),
        ]
    }

    /// Adds `other` field by field (for totals over steps).
    pub fn accumulate(&mut self, other: &Self) {
        self.tagging_s += other.tagging_s;
        self.panorama_s += other.panorama_s;
        self.navigate_s += other.navigate_s;
        self.verification_s += other.verification_s;
        self.trigger_s += other.trigger_s;
        self.correction_s += other.correction_s;
        self.sampling_s += other.sampling_s;
        self.drawing_s += other.drawing_s;
        self.selection_s += other.selection_s;
        self.environment_s += other.environment_s;
        self.decision_s += other.decision_s;
    }
}

pub(crate) fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

/// An approach query that found no arrow reaching the target (answer 0); the step then
/// explored in the same view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ApproachRecord {
    /// The view.
    pub view: ViewLabel,
    /// The approach candidates offered.
    pub candidates: Vec<Candidate>,
    /// The select-action query and its answer (number 0).
    pub selection: QueryRecord<SelectActionAnswer>,
    /// The view with the approach arrows, as sent (not serialised; drawn when first read).
    #[serde(skip)]
    pub annotated: Option<LazyRgbImage>,
}

/// The goal buffer after the step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalBufferRecord {
    /// Estimates so far, oldest first.
    pub estimates: Vec<Point3>,
    /// Their mean ḡ (Eq. 14).
    pub mean: Option<Point3>,
    /// Planar distance from the agent (at the start of the step) to ḡ (Eq. 15).
    pub planar_distance_m: Option<Real>,
    /// Estimates dropped at this step and why ([`crate::GoalBufferPolicy`]); the other fields
    /// describe the buffer after the drop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub discarded: Option<crate::stages::GoalDiscard>,
}

/// The images of a step, shared (not serialised): recordings encode them. They are drawn when
/// first read (by a backend that looks at images, or by a recorder), so a run that neither sends
/// nor records images does not draw them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepImages {
    /// The panorama sent to navigate/correct.
    pub panorama: Option<LazyRgbImage>,
    /// The final view with the numbered arrows, as sent to select-action.
    pub annotated: Option<LazyRgbImage>,
    /// The navigability mask of the final view (`StepRecord::final_direction`), moved out of
    /// the step's sampler (not copied).
    pub navigability: Option<Arc<ImageMask>>,
}

/// Everything one decision step did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Decision step t.
    pub step: u32,
    /// The agent's pose at the start of the step (the observation's).
    pub pose: AgentPose,
    /// Where `pose` came from: the truth, or odometry that may have drifted from it.
    #[serde(default)]
    pub pose_source: PoseSource,
    /// The target category.
    pub target: String,
    /// The step ended in STOP because the goal-buffer mean was within `d_stop` (Eq. 15).
    pub stop_check: bool,
    /// Tags per view, when semantic grounding ran.
    pub tags: Option<Vec<ViewTags>>,
    /// What tagging cost (summed over the views), when the tagger counts it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tag_usage: Option<QueryUsage>,
    /// The navigate query (absent on a stop step).
    pub navigate: Option<QueryRecord<NavigateAnswer>>,
    /// The initial direction `a_dir` (the answer's, or the fallback's).
    pub initial_direction: Option<ViewLabel>,
    /// The verify query, when the target was claimed and verification is on.
    pub verification: Option<QueryRecord<VerifyAnswer>>,
    /// f̃ = f ∧ v (Eq. 9): the agent approaches a verified target.
    pub verified_target: bool,
    /// The trigger, when it ran.
    pub trigger: Option<TriggerRecord>,
    /// The correction query, when the trigger hit.
    pub correction: Option<QueryRecord<CorrectAnswer>>,
    /// ā: the direction whose view produced the move (after fallbacks).
    pub final_direction: Option<ViewLabel>,
    /// Explore or approach.
    pub mode: Option<ActionMode>,
    /// The numbered candidates offered.
    pub candidates: Vec<Candidate>,
    /// The select-action query whose answer was executed.
    pub selection: Option<QueryRecord<SelectActionAnswer>>,
    /// A declined approach (no arrow reached the target) before `selection`, when there was one.
    pub approach: Option<ApproachRecord>,
    /// The action executed.
    pub action: Action,
    /// The goal estimate added this step (Eq. 13), when approaching.
    pub goal_estimate: Option<Point3>,
    /// The goal buffer after the step.
    pub goal_buffer: GoalBufferRecord,
    /// Nodes in memory after the step.
    pub memory_len: usize,
    /// Fallbacks applied, in order.
    pub fallbacks: Vec<Fallback>,
    /// Per-module wall time.
    pub timings: ModuleTimings,
    /// Images sent to the reasoner (not serialised).
    #[serde(skip)]
    pub images: StepImages,
}

impl StepRecord {
    /// The usage of the step's reasoner queries that report one, in pipeline order: navigate,
    /// verification, correction, a declined approach, selection.
    pub fn query_usages(&self) -> impl Iterator<Item = (QueryKind, &QueryUsage)> {
        [
            (QueryKind::Navigate, self.navigate.as_ref().map(|q| q.usage.as_ref())),
            (QueryKind::Verify, self.verification.as_ref().map(|q| q.usage.as_ref())),
            (QueryKind::Correct, self.correction.as_ref().map(|q| q.usage.as_ref())),
            (QueryKind::SelectAction, self.approach.as_ref().map(|a| a.selection.usage.as_ref())),
            (QueryKind::SelectAction, self.selection.as_ref().map(|q| q.usage.as_ref())),
        ]
        .into_iter()
        .filter_map(|(kind, usage)| usage.flatten().map(|u| (kind, u)))
    }

    /// Whether each reasoner query of the step was unusable, in [`Self::query_usages`] order.
    fn unusable_queries(&self) -> [bool; 5] {
        [
            self.navigate.as_ref().is_some_and(|q| q.unusable.is_some()),
            self.verification.as_ref().is_some_and(|q| q.unusable.is_some()),
            self.correction.as_ref().is_some_and(|q| q.unusable.is_some()),
            self.approach.as_ref().is_some_and(|a| a.selection.unusable.is_some()),
            self.selection.as_ref().is_some_and(|q| q.unusable.is_some()),
        ]
    }

    /// Reasoner queries of the step whose answer was unusable (after any re-ask), so that a
    /// fallback decided instead.
    pub fn unusable_query_count(&self) -> u32 {
        self.unusable_queries().iter().map(|&u| u32::from(u)).sum()
    }

    /// The record with every timing set to zero: what must be identical across runs with the
    /// same seed.
    #[must_use]
    pub fn without_timings(&self) -> Self {
        Self { timings: ModuleTimings::default(), ..self.clone() }
    }

    /// Drops the step's images ([`StepRecord::images`] and the approach view's annotated image).
    /// A pending lazy image holds the views it is drawn from, render buffers included, so a
    /// record kept after its step should not keep them.
    pub fn drop_images(&mut self) {
        self.images = StepImages::default();
        if let Some(approach) = &mut self.approach {
            approach.annotated = None;
        }
    }
}
