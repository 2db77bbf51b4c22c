//! What an agent sees and does: observations, step results and the [`Environment`] trait.
//!
//! The simulator implements [`Environment`]; so can a robot, habitat-lab (through Python or the
//! agent service) or any other simulator. The agent only ever sees these plain types.

use std::sync::Arc;

use crate::action::Action;
use crate::camera::{CameraIntrinsics, CameraMount};
use crate::image::{DepthImage, SemanticImage};
use crate::lazy::LazyRgbImage;
use crate::math::Vec3;
use crate::pose::AgentPose;
use crate::view::ViewLabel;

/// One view of a decision step: colour and depth from the camera of view α.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewObservation {
    /// Which view.
    pub view: ViewLabel,
    /// sRGB colour image. Renderers may defer it until it is first looked at
    /// ([`LazyImage::get`](crate::LazyImage::get)): consumers that never read colour (the
    /// oracle backends) then never pay for shading it.
    pub rgb: LazyRgbImage,
    /// z-depth in metres along the optical axis (0 = no hit within range).
    pub depth: DepthImage,
}

/// Ground truth that only oracle backends may read: per-view instance ids and what they are.
///
/// A real robot has no such channel; an agent that reads it outside the oracle backends is
/// cheating.
#[derive(Debug, Clone, PartialEq)]
pub struct PrivilegedObservation {
    /// Instance-id images, in [`ViewLabel::ALL`] order (0 = nothing).
    pub semantic: [SemanticImage; 6],
    /// Category name of each instance id (`instance_categories[id]`; index 0 is `""`).
    pub instance_categories: Arc<Vec<String>>,
}

impl PrivilegedObservation {
    /// The category name of an instance id, if known.
    pub fn category_of(&self, instance: u32) -> Option<&str> {
        self.instance_categories
            .get(instance as usize)
            .map(String::as_str)
            .filter(|name| !name.is_empty())
    }
}

/// Where an observation's pose comes from, so that a consumer knows whether it is the truth.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// The body's true pose (a simulator without odometry drift).
    #[default]
    GroundTruth,
    /// Dead reckoning that drifts away from the true pose (a simulator's odometry-drift model,
    /// a robot's wheel odometry): the truth is known only to the environment.
    Odometry,
    /// Reported by a client (the agent service): whatever its localisation gives.
    External,
}

impl PoseSource {
    /// Its name as serde writes it (`ground_truth`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::GroundTruth => "ground_truth",
            Self::Odometry => "odometry",
            Self::External => "external",
        }
    }
}

/// Everything the agent receives at a decision step.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Decision step, 0 at reset.
    pub step: u32,
    /// The agent's pose (world frame), as [`Observation::pose_source`] says it was obtained.
    pub pose: AgentPose,
    /// Where `pose` comes from: the truth, or odometry that may have drifted from it.
    pub pose_source: PoseSource,
    /// Intrinsics shared by the six views.
    pub intrinsics: CameraIntrinsics,
    /// Camera mount shared by the six views.
    pub mount: CameraMount,
    /// The six views, in [`ViewLabel::ALL`] order.
    pub views: [ViewObservation; 6],
    /// Privileged ground truth, when the environment offers it.
    pub privileged: Option<PrivilegedObservation>,
}

impl Observation {
    /// The observation of view α.
    pub fn view(&self, view: ViewLabel) -> &ViewObservation {
        &self.views[view.index()]
    }
}

/// What executing a move did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionSummary {
    /// Executed displacement in the world frame (metres), as the observation's pose source
    /// measured it: under odometry drift, the change of the believed pose, not the truth.
    pub displacement: Vec3,
    /// Sub-steps in which the body touched an obstacle.
    pub collisions: u32,
}

/// The result of [`Environment::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    /// The observation after the action.
    pub observation: Observation,
    /// Whether the episode is over (STOP called or the step limit reached).
    pub done: bool,
    /// What the move did (`None` for STOP).
    pub motion: Option<MotionSummary>,
}

/// An environment the agent acts in.
///
/// Implementations are synchronous: rendering and physics are CPU work that callers run off
/// their async threads.
pub trait Environment {
    /// Errors of this environment.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Starts (or restarts) the current episode and returns its first observation.
    ///
    /// # Errors
    /// When the episode cannot be started.
    fn reset(&mut self) -> Result<Observation, Self::Error>;

    /// Executes `action` and returns what follows.
    ///
    /// # Errors
    /// When the action cannot be executed (e.g. the episode is over or was never reset).
    fn step(&mut self, action: &Action) -> Result<StepResult, Self::Error>;
}
