//! The built-in scenes and episodes: what `rememnav eval` uses when given no files.
//!
//! Twenty procedural houses from fixed seeds ([`SCENE_SEEDS`]), each with
//! [`EPISODES_PER_SCENE`] episodes from [`EPISODE_SEED`]: 1,000 episodes that every user gets
//! bit for bit (the house generator's version is part of the scene's metadata; a generator change
//! that alters houses bumps it, and results say which version they ran on).

use crate::episodes::{EpisodeConfig, SceneEpisodes, generate_episodes};
use crate::error::SimError;
use crate::house::{HouseConfig, generate_house};
use crate::scene::Scene;

/// Seeds of the built-in houses.
pub const SCENE_SEEDS: [u64; 20] =
    [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20];

/// Episodes per built-in house.
pub const EPISODES_PER_SCENE: usize = 50;

/// Seed of the built-in episodes.
pub const EPISODE_SEED: u64 = 2026;

/// The scene id of a built-in house, as episode files refer to it.
pub fn scene_id(seed: u64) -> String {
    format!("builtin-{seed:02}")
}

/// The built-in house with this seed (any seed works; [`SCENE_SEEDS`] are the default set).
///
/// # Errors
/// As [`generate_house`].
pub fn scene(seed: u64) -> Result<Scene, SimError> {
    generate_house(&HouseConfig { seed, ..HouseConfig::default() })
}

/// The generation settings of the built-in episodes.
pub fn episode_config() -> EpisodeConfig {
    EpisodeConfig { per_scene: EPISODES_PER_SCENE, seed: EPISODE_SEED, ..EpisodeConfig::default() }
}

/// The built-in episodes of one house.
///
/// # Errors
/// As [`generate_episodes`].
pub fn episodes_of(seed: u64, scene: &Scene) -> Result<SceneEpisodes, SimError> {
    generate_episodes(&scene_id(seed), scene, &episode_config())
}
