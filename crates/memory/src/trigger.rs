//! The geometric trigger and historical retrieval (paper Eq. 4–6).

use rememnav_geometry::{
    AgentPose, Camera, CameraIntrinsics, CameraMount, ImageMask, Pixel, Real, ViewLabel, wrap_angle,
};
use serde::{Deserialize, Serialize};

use crate::episodic::MemoryNode;
use crate::error::MemoryError;

/// The paper's angular threshold τθ = 40° (about half the 79° HFOV).
pub const DEFAULT_TAU_THETA_DEG: Real = 40.0;

/// The selected view of the current step, as the trigger needs it: the agent's pose, that view's
/// camera and its navigability mask `Mask_nav(a_dir)`.
#[derive(Debug, Clone)]
pub struct TriggerQuery<'a> {
    pose: AgentPose,
    view: ViewLabel,
    camera: Camera,
    heading_rad: Real,
    mask: &'a ImageMask,
}

impl<'a> TriggerQuery<'a> {
    /// The query for view `view` of an agent at `pose`.
    ///
    /// # Errors
    /// [`MemoryError::MaskSize`] when `mask` does not have the image size of `intrinsics`.
    pub fn new(
        pose: AgentPose,
        mount: &CameraMount,
        intrinsics: CameraIntrinsics,
        view: ViewLabel,
        mask: &'a ImageMask,
    ) -> Result<Self, MemoryError> {
        if !mask.matches(&intrinsics) {
            return Err(MemoryError::MaskSize {
                mask_width: mask.width(),
                mask_height: mask.height(),
                image_width: intrinsics.width(),
                image_height: intrinsics.height(),
            });
        }
        Ok(Self {
            pose,
            view,
            camera: Camera::for_view(intrinsics, &pose, mount, view),
            heading_rad: view.camera_yaw(pose.yaw_rad),
            mask,
        })
    }

    /// The selected view.
    pub fn view(&self) -> ViewLabel {
        self.view
    }

    /// The posed camera of the selected view.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }
}

/// A historical node that satisfies the trigger condition of Eq. 5.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriggerHit {
    /// Index of the node in 𝓜ₜ₋₁ as iterated (0 = oldest).
    pub index: usize,
    /// The step at which the node was stored.
    pub step: u32,
    /// (uᵢ, vᵢ): where the node projects in the selected view.
    pub pixel: Pixel,
    /// λᵢ: the node's depth along the optical axis (metres, > 0).
    pub depth_m: Real,
    /// Δθᵢ: the node's planar bearing from the agent minus the selected view's heading, in
    /// `(−π, π]`; positive means the node is to the left of the view's centre line.
    pub delta_theta_rad: Real,
    /// ‖**p**ᵢʷ − **p**ₜʷ‖₂, the quantity maximised by Eq. 6 (metres).
    pub distance_m: Real,
}

/// The geometry trigger: 𝓘ₜʰⁱᵗ = { i | λᵢ > 0, (uᵢ, vᵢ) ∈ `Mask_nav(a_dir)`, |Δθᵢ| < τθ } (Eq. 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trigger {
    /// τθ in radians.
    pub tau_theta_rad: Real,
}

impl Default for Trigger {
    /// τθ = 40°.
    fn default() -> Self {
        Self { tau_theta_rad: DEFAULT_TAU_THETA_DEG.to_radians() }
    }
}

impl Trigger {
    /// A trigger with threshold τθ.
    ///
    /// # Errors
    /// [`MemoryError::Threshold`] unless `0 < tau_theta_rad ≤ π`.
    pub fn new(tau_theta_rad: Real) -> Result<Self, MemoryError> {
        let trigger = Self { tau_theta_rad };
        trigger.validate()?;
        Ok(trigger)
    }

    /// Checks a trigger built from its public field (e.g. deserialised).
    ///
    /// # Errors
    /// As [`Trigger::new`].
    pub fn validate(&self) -> Result<(), MemoryError> {
        let t = self.tau_theta_rad;
        if t.is_finite() && t > 0.0 && t <= std::f64::consts::PI {
            Ok(())
        } else {
            Err(MemoryError::Threshold { value: t })
        }
    }

    /// Tests one node against Eq. 5.
    fn test(
        &self,
        index: usize,
        node: &MemoryNode,
        query: &TriggerQuery<'_>,
    ) -> Option<TriggerHit> {
        // λᵢ [uᵢ vᵢ 1]ᵀ = K T_{w→t} [pᵢ 1]ᵀ, with λᵢ > 0.
        let projection = query.camera.project(&node.position)?;
        let (column, row) = projection.pixel_index(query.camera.intrinsics())?;
        if !query.mask.get(column, row) {
            return None;
        }
        let delta_theta_rad = wrap_angle(query.pose.bearing_to(&node.position) - query.heading_rad);
        if delta_theta_rad.abs() >= self.tau_theta_rad {
            return None;
        }
        Some(TriggerHit {
            index,
            step: node.step,
            pixel: projection.pixel,
            depth_m: projection.depth,
            delta_theta_rad,
            distance_m: (node.position - query.pose.position).norm(),
        })
    }

    /// Every node of `history` (𝓜ₜ₋₁, oldest first) that satisfies Eq. 5, in history order.
    pub fn hits<'m>(
        &self,
        history: impl IntoIterator<Item = &'m MemoryNode>,
        query: &TriggerQuery<'_>,
    ) -> Vec<TriggerHit> {
        history.into_iter().enumerate().filter_map(|(i, n)| self.test(i, n, query)).collect()
    }

    /// Eq. 6: the hit furthest from the agent, `argmax ‖pᵢ − pₜ‖₂`, or `None` when 𝓘ₜʰⁱᵗ = ∅
    /// (no correction is triggered).
    ///
    /// **Tie rule:** when several hits are exactly equally far, the oldest one (lowest index)
    /// wins, so the result does not depend on anything but the memory's order.
    pub fn retrieve<'m>(
        &self,
        history: impl IntoIterator<Item = &'m MemoryNode>,
        query: &TriggerQuery<'_>,
    ) -> Option<TriggerHit> {
        history.into_iter().enumerate().filter_map(|(i, n)| self.test(i, n, query)).fold(
            None,
            |best: Option<TriggerHit>, hit| match best {
                Some(b) if b.distance_m >= hit.distance_m => Some(b),
                _ => Some(hit),
            },
        )
    }
}
