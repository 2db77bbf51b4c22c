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
//!  Top view (world +Z out of the page)            Side view of one camera (view 330 ≈ ahead)
//!
//!              +Y (left)                                    optical +Z
//!               ^                                  cam o---------__
//!        view   |   view                            |  \  tilt      --__  (pitched down
//!         270   |    330      heading ψ             |   v +Y (down)     --> by |tilt|)
//!          <----+----/------->  +X (forward)   0.88 m|
//!              / \  30° each side of the heading     |
//!        210  /   \   30          view α looks      |
//!            v  90 v              at yaw ψ − α     ==+======================= floor z = 0
//!        150                                        agent base (body origin)
//!
//!  Image plane of a view (what the camera sees):
//!
//!   (0,0) +-------------------------> u (columns)        optical frame: +X right, +Y down,
//!         |                                              +Z into the picture
//!         |          (W/2, H/2) principal point
//!         |                +
//!         v  v (rows)                                    λ [u v 1]ᵀ = K · camera_from_world · p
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
mod error;
pub mod habitat;
mod mask;
pub mod math;
mod pose;
mod view;

pub use action::{Action, PolarAction, endpoint_in_world};
pub use camera::{
    Camera, CameraIntrinsics, CameraMount, DEFAULT_CAMERA_HEIGHT_M, DEFAULT_CAMERA_TILT_RAD,
    DEFAULT_HEIGHT, DEFAULT_HFOV_DEG, DEFAULT_WIDTH, Pixel, Projection, camera_from_world,
    world_from_camera,
};
pub use error::GeometryError;
pub use mask::ImageMask;
pub use math::{Isometry3, Point3, Real, Vec3};
pub use pose::{AgentPose, wrap_angle};
pub use view::ViewLabel;
