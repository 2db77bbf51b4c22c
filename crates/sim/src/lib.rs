//! The rememnav simulator: voxel houses, a procedural house generator and an RGB-D-semantic
//! renderer.
//!
//! A [`Scene`] is a dense voxel grid (5 cm by default) whose cells point into a palette of
//! [`Surface`]s (object instance + [`Material`]), with tables of objects (id, [`Category`], room,
//! bounding box) and rooms (id, [`RoomType`], interior box). The walkable floor is the plane
//! `z = 0` of the world frame of `rememnav-geometry`.
//!
//! The simulator is synchronous and deterministic: no clocks, no global random state.

mod category;
mod error;
pub mod house;
mod scene;
mod topdown;

pub use category::{Category, HM3D_GOAL_CATEGORIES, RoomType};
pub use error::{SceneFileProblem, SimError};
pub use house::{HouseConfig, generate_house};
pub use scene::{
    Aabb, DEFAULT_VOXEL_SIZE_M, InstanceId, MAX_CELLS, MAX_SIDE_CELLS, Material, ObjectInfo,
    RoomId, RoomInfo, Scene, SceneBuilder, SceneMeta, Surface, Texture, VoxelGrid,
};
pub use topdown::{top_down_image, top_down_pixel};
