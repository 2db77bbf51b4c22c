//! The rememnav simulator: voxel houses, a procedural house generator and an RGB-D-semantic
//! renderer.
//!
//! A [`Scene`] is a dense voxel grid (5 cm by default) whose cells point into a palette of
//! [`Surface`]s (object instance + [`Material`]), with tables of objects (id, [`Category`], room,
//! bounding box) and rooms (id, [`RoomType`], interior box). The walkable floor is the plane
//! `z = 0` of the world frame of `rememnav-geometry`.
//!
//! The simulator is synchronous and deterministic: no clocks, no global random state.

pub mod builtin;
mod category;
mod env;
pub mod episodes;
mod error;
pub mod format;
pub mod geodesic;
pub mod goals;
pub mod house;
pub mod map;
pub mod mesh;
pub mod metrics;
mod motion;
mod navgrid;
mod noise;
pub mod parry_bridge;
mod ply;
pub mod render;
pub mod render_bench;
mod rng;
mod scene;
mod topdown;

pub use category::{Category, HM3D_GOAL_CATEGORIES, RoomType};
pub use env::{SceneRuntime, SimConfig, SimEnvironment};
pub use episodes::{
    Episode, EpisodeConfig, EpisodeSet, GoalObject, SceneEpisodes, SceneGoals, generate_episodes,
};
pub use error::{EpisodeProblem, SceneFileProblem, SimError};
pub use format::{load_scene, save_scene};
pub use geodesic::DistanceField;
pub use goals::{ViewPointConfig, first_instance_on_segment, view_points};
pub use house::{HouseConfig, generate_house};
pub use metrics::{AggregateMetrics, EpisodeMetrics, EpisodeMetricsTracker, aggregate_by};
pub use motion::{BodyConfig, ColliderKind, MotionModel, MotionOutcome};
pub use navgrid::{NavGrid, NavGridConfig};
pub use noise::{
    ActuationNoise, DepthNoise, DepthNoiser, EpisodeNoise, ExecutedMove, NoiseConfig, OdometryDrift,
};
pub use ply::{PlyStats, write_ply};
pub use render::{RenderSettings, Renderer, ViewRender};
pub use scene::{
    Aabb, DEFAULT_VOXEL_SIZE_M, InstanceId, MAX_CELLS, MAX_COORDINATE_M, MAX_NAME_BYTES,
    MAX_OBJECTS, MAX_PALETTE_ENTRIES, MAX_ROOMS, MAX_SIDE_CELLS, MAX_VOXEL_SIZE_M,
    MIN_VOXEL_SIZE_M, Material, ObjectInfo, RoomId, RoomInfo, Scene, SceneBuilder, SceneMeta,
    Surface, Texture, VoxelGrid,
};
pub use topdown::{top_down_image, top_down_pixel};
