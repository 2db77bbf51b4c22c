//! ReMemNav's memory mechanism, equation by equation.
//!
//! * [`EpisodicMemory`]: the bounded FIFO memory 𝓜ₜ of visited positions and scene descriptions
//!   (paper Eq. 2–3), default K = 10.
//! * [`Trigger`]: projects the nodes of 𝓜ₜ₋₁ into the selected view (Eq. 4) and keeps those in
//!   front of the camera, inside the view's navigability mask and within τθ = 40° of its heading
//!   (Eq. 5); [`Trigger::retrieve`] returns the furthest (Eq. 6).
//! * [`GoalBuffer`]: goal estimates gathered while approaching a verified target, their mean and
//!   the planar stop test against `d_stop` = 0.8 m (Eq. 13–15).
//!
//! Nothing here reads a clock or a random number generator: the same inputs give the same
//! outputs, bit for bit.
//!
//! ```
//! use rememnav_geometry::{AgentPose, CameraIntrinsics, CameraMount, ImageMask, Point3, ViewLabel};
//! use rememnav_memory::{EpisodicMemory, MemoryNode, Trigger, TriggerQuery};
//!
//! let mut memory = EpisodicMemory::default();
//! memory.push(MemoryNode { position: Point3::new(3.0, 0.0, 0.0), description: "a hallway".into(), step: 0 })?;
//!
//! // Back at the origin with heading 30°: view 30 looks along yaw 30° − 30° = 0, i.e. along +X.
//! let pose = AgentPose::new(Point3::origin(), 30f64.to_radians())?;
//! let intrinsics = CameraIntrinsics::default();
//! let mask = ImageMask::for_camera(&intrinsics, true); // everything navigable
//! let query = TriggerQuery::new(pose, &CameraMount::default(), intrinsics, ViewLabel::Deg30, &mask)?;
//! let hit = Trigger::default().retrieve(memory.iter(), &query).expect("the hallway node is ahead");
//! assert_eq!(memory.get(hit.index).unwrap().description, "a hallway");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod episodic;
mod error;
mod goal;
mod trigger;

pub use episodic::{DEFAULT_CAPACITY, EpisodicMemory, MemoryNode};
pub use error::MemoryError;
pub use goal::{DEFAULT_STOP_DISTANCE_M, GoalBuffer};
pub use trigger::{DEFAULT_TAU_THETA_DEG, Trigger, TriggerHit, TriggerQuery};
