//! From the final view's depth image to numbered, collision-free candidate moves (paper
//! Eq. 11), following VLMnav/WMNav (`shared/reference/vlm-navigators.md` §§ 1.3–1.7, 2.8).
//!
//! 1. [`navigability_mask`]: floor pixels from depth.
//! 2. Rays over ±1.5·HFOV/2, traced in image space from the agent's floor point to the
//!    obstacle boundary, give each direction's free distance.
//!    [`clip_rays_to_obstacles`] then shortens rays that run under furniture (our addition).
//! 3. The proposer keeps spaced arrows (explore: 0.66·free, ≤ 1.7 m, > 0.75 m, biased towards
//!    unexplored directions; approach: unclipped, finer spacing).
//! 4. Arrows whose ends project inside the image are numbered 1..N left to right and drawn.

mod arrows;
mod clearance;
mod explored;
mod navigability;
mod proposer;
mod rays;
#[cfg(test)]
pub(crate) mod test_scenes;

pub use arrows::{
    ARROW_RED, CIRCLE_WHITE, HIGHLIGHT_GREEN, NUMBER_BLACK, draw_candidates, number_candidates,
};
pub use clearance::clip_rays_to_obstacles;
pub use explored::{ExploredMap, MAX_GRID_SIDE_CELLS};
pub use navigability::{FloorTest, navigability_mask};
pub use proposer::{Proposal, propose};
pub use rays::{FreeRay, cast_rays, cast_rays_with};

use rememnav_geometry::{Pixel, PolarAction, Real};
use serde::{Deserialize, Serialize};

/// A numbered arrow offered to the reasoner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Its number on the image, 1..=N, left to right.
    pub number: u32,
    /// The move: turn θ (counter-clockwise, relative to the agent's heading), then go r.
    pub action: PolarAction,
    /// Free distance along the ray before the obstacle boundary (metres).
    pub free_distance_m: Real,
    /// Whether the ray's probe point lies in already explored space.
    pub explored: bool,
    /// Where the arrow's end (the floor point r along θ) projects in the view.
    pub end_pixel: Pixel,
}
