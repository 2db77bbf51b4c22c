//! Frames, poses, pinhole cameras, projection, image masks and polar actions: the vocabulary that
//! every rememnav crate shares.
//!
//! The simulator (`rememnav-sim`) and the agent (`rememnav-agent`) never import each other; they
//! meet at the types defined here.
//!
//! # Conventions
//!
//! * **Units.** Metres, seconds and radians everywhere in code and files. Degrees only appear in
//!   text shown to a VLM and in view labels ([`ViewLabel`]).
//! * **World frame.** Right-handed, +Z up (ROS REP-103, as Foxglove). The floor of a single-floor
//!   scene is `z = 0`.
//! * **Agent pose** ([`AgentPose`]). The base of the agent on the floor plus a yaw ψ measured
//!   counter-clockwise from world +X. **Body frame**: +X forward, +Y left, +Z up, origin on the
//!   floor under the agent.
//! * **Views** ([`ViewLabel`]). α ∈ {30, 90, 150, 210, 270, 330}° measured **clockwise** from the
//!   heading; the camera of view α has yaw `ψ − α`.
//! * **Camera** ([`CameraIntrinsics`], [`CameraMount`]). Pinhole, square pixels,
//!   `fx = fy = (W/2)/tan(HFOV/2)`, principal point at `(W/2, H/2)` in continuous pixel
//!   coordinates whose origin is the top-left corner of the image. **Optical frame**: +Z along the
//!   optical axis, +X right, +Y down. Mounted `height_m` above the floor and pitched by `tilt_rad`
//!   (negative looks down).
//! * **Depth.** z-depth along the optical axis in metres (as Habitat's depth sensor), `f32` in
//!   images; 0 means no hit within range. λ of the paper's Eq. 4 is this z.
//! * **Polar action** ([`PolarAction`]). Turn by θ (counter-clockwise positive), then move r
//!   forward. The paper's goal estimate `g = p + R·[r cos θ, r sin θ, 0]` ([`endpoint_in_world`])
//!   uses the same convention.
//! * **Transforms** are named by what they map and read right to left:
//!   `world_from_camera * point_in_camera` is a point in the world.
//! * **Habitat** (Y up, −Z forward, quaternions `[x, y, z, w]`) is converted in [`habitat`] only.
//!
//! ```text
//!  Top view (world +Z out of the page), agent heading ψ along body +X:
//!
//!                        270  (left, body +Y)
//!                  210    |    330
//!                     \   |   /          view α looks along yaw ψ − α:
//!                      \  |  /           30 and 330 flank the heading by 30°,
//!                       \ | /            90 is the agent's right, 270 its left
//!          back  <-------(o)------->  heading ψ (body +X)
//!                       / | \
//!                      /  |  \
//!                     /   |   \
//!                  150    |    30
//!                         90  (right, body −Y)
//!
//!  Side view of one view's camera:
//!
//!        optical centre o - - - - - - - - - -  level
//!        0.88 m above   | `-._    tilt = −0.25 rad (negative looks down)
//!        the floor      |     `-._
//!                       |         `-> optical +Z (the optical axis)
//!                       |             optical +Y points down-and-back, +X to the right
//!     ==================+=================================  floor, z = 0
//!                  agent base = body origin
//!
//!  Image of a view:
//!
//!     (0,0) +------------------------------> u (columns)
//!           |
//!           |            + (W/2, H/2) principal point
//!           |
//!           v v (rows)          λ [u v 1]ᵀ = K · camera_from_world · p_world
//! ```
//!
//! # Example
//!
//! ```
//! use rememnav_geometry::{AgentPose, Camera, CameraIntrinsics, CameraMount, Point3, ViewLabel};
//!
//! let pose = AgentPose::new(Point3::new(0.0, 0.0, 0.0), 0.0)?;
//! let camera = Camera::for_view(
//!     CameraIntrinsics::default(),   // 640×480, 79° HFOV
//!     &pose,
//!     &CameraMount::default(),       // 0.88 m high, tilted −0.25 rad
//!     ViewLabel::Deg30,              // 30° to the right of the heading
//! );
//! // A floor point 2 m away along the view's heading lands in the middle column.
//! let yaw = ViewLabel::Deg30.camera_yaw(pose.yaw_rad);
//! let on_floor = Point3::new(2.0 * yaw.cos(), 2.0 * yaw.sin(), 0.0);
//! let projection = camera.project(&on_floor).expect("in front of the camera");
//! assert!((projection.pixel.u - 320.0).abs() < 1e-9);
//! # Ok::<(), rememnav_geometry::GeometryError>(())
//! ```

mod action;
mod camera;
pub mod draw;
mod environment;
mod error;
pub mod habitat;
mod hash;
mod image;
mod lazy;
mod mask;
pub mod math;
mod pose;
mod quantile;
mod view;

pub use action::{Action, PolarAction, endpoint_in_world};
pub use camera::{
    Camera, CameraIntrinsics, CameraMount, DEFAULT_CAMERA_HEIGHT_M, DEFAULT_CAMERA_TILT_RAD,
    DEFAULT_HEIGHT, DEFAULT_HFOV_DEG, DEFAULT_WIDTH, Pixel, Projection, camera_from_world,
    world_from_camera,
};
pub use environment::{
    Environment, MotionSummary, Observation, PoseSource, PrivilegedObservation, StepResult,
    ViewObservation,
};
pub use error::GeometryError;
pub use hash::{FNV1A_OFFSET, SPLITMIX64_GAMMA, SplitMix64, fnv1a, fnv1a_continue, mix64};
pub use image::{DepthImage, ImageBuf, RgbImage, SemanticImage};
pub use lazy::{LazyImage, LazyRgbImage};
pub use mask::ImageMask;
pub use math::{Isometry3, Point3, Real, Vec3};
pub use pose::{AgentPose, wrap_angle};
pub use quantile::{percentile, percentile_sorted};
pub use view::ViewLabel;
