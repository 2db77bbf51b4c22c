//! The generator's configuration and version.

use rememnav_geometry::Real;

use crate::error::SimError;
use crate::scene::DEFAULT_VOXEL_SIZE_M;

/// The version of the house generator. It goes into [`SceneMeta::generator`] as
/// `"rememnav-house/{GENERATOR_VERSION}"`.
///
/// Bump it whenever the same [`HouseConfig`] would produce a different scene, and update the
/// pinned fingerprints in the generator's tests in the same commit.
///
/// [`SceneMeta::generator`]: crate::SceneMeta::generator
pub const GENERATOR_VERSION: u32 = 1;

/// Fewest rooms a house may have.
pub const MIN_ROOMS: u32 = 3;

/// Most rooms a house may have.
pub const MAX_ROOMS: u32 = 10;

/// Smallest voxel edge the generator accepts (metres).
pub const MIN_VOXEL_SIZE_M: Real = 0.025;

/// Largest voxel edge the generator accepts (metres).
pub const MAX_VOXEL_SIZE_M: Real = 0.1;

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HouseConfig {
    /// The seed: the same configuration always gives the same scene, bit for bit.
    pub seed: u64,
    /// Number of rooms, hallway included, in `3..=10`; `None` lets the seed choose.
    pub rooms: Option<u32>,
    /// Voxel edge length in metres, in `[0.025, 0.1]` (default 0.05).
    pub voxel_size_m: Real,
}

impl Default for HouseConfig {
    fn default() -> Self {
        Self { seed: 0, rooms: None, voxel_size_m: DEFAULT_VOXEL_SIZE_M }
    }
}

impl HouseConfig {
    /// The default configuration with another seed.
    pub fn with_seed(seed: u64) -> Self {
        Self { seed, ..Self::default() }
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a room count outside `3..=10` or a voxel size outside
    /// `[0.025, 0.1]` m (or not a number).
    pub fn validate(&self) -> Result<(), SimError> {
        if let Some(n) = self.rooms
            && !(MIN_ROOMS..=MAX_ROOMS).contains(&n)
        {
            return Err(SimError::InvalidParameter {
                field: "rooms",
                reason: format!("must be in {MIN_ROOMS}..={MAX_ROOMS}, got {n}"),
            });
        }
        if !(self.voxel_size_m >= MIN_VOXEL_SIZE_M && self.voxel_size_m <= MAX_VOXEL_SIZE_M) {
            return Err(SimError::InvalidParameter {
                field: "voxel_size_m",
                reason: format!(
                    "must be in [{MIN_VOXEL_SIZE_M}, {MAX_VOXEL_SIZE_M}] m, got {:?}",
                    self.voxel_size_m
                ),
            });
        }
        Ok(())
    }
}
