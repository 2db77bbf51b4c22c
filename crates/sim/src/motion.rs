//! The agent's body and polar motion with collision: a rapier3d kinematic character controller.
//!
//! The agent is a vertical cylinder (radius 0.18 m, height 0.88 m) standing on the floor plane
//! `z = 0`. A [`PolarAction`] turns it by θ and then moves it `r` forward in sub-steps of at most
//! [`BodyConfig::sub_step_m`], each resolved by rapier's `KinematicCharacterController` against
//! the static scene collider, sliding along walls when [`BodyConfig::allow_slide`] is set (as
//! WMNav) and stopping at the first contact otherwise.
//!
//! **The static collider.** The body spans the whole height band `(max_step_m, height_m]`, so a
//! voxel in that band collides with it exactly when its footprint square meets the body's disk:
//! the band's voxel columns, projected to the floor, are an exact 2-D obstacle map. Those columns
//! (plus every column without floor, so the agent never walks off the floor) are merged into
//! maximal rectangles and extruded into a compound of cuboids spanning the middle of the band.
//! The same columns can instead be held in parry's `Voxels` shape ([`ColliderKind::Voxels`]);
//! both keep the body out of the obstacles and agree on free motion (tested; sliding is smoother
//! against the cuboids, whose faces have no internal voxel edges), and the navigation benchmark
//! (`cargo bench -p rememnav-sim --bench navigation`, `polar_step_*`) times both: the compound
//! is the faster and is the default.
//!
//! This module and the renderer's parry bridge are the only places that name glam types.

use parry3d::math::{Pose, Rot3, Vector};
use parry3d::shape::{Shape, SharedShape};
use rapier3d::control::{CharacterLength, KinematicCharacterController};
use rapier3d::prelude::{ColliderBuilder, PhysicsWorld};
use rememnav_geometry::{AgentPose, Point3, PolarAction, Real, Vec3, wrap_angle};
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::parry_bridge::point_to_parry;
use crate::scene::Scene;

/// The agent's body and how it moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyConfig {
    /// Cylinder radius, 0.18 m.
    pub radius_m: Real,
    /// Cylinder height, 0.88 m.
    pub height_m: Real,
    /// Obstacles at most this high (rugs, thresholds) are stepped over, 0.05 m.
    pub max_step_m: Real,
    /// Longest motion resolved by one controller call, 0.1 m.
    pub sub_step_m: Real,
    /// Slide along obstacles (WMNav's `allow_slide`); when off, the move ends at the first contact.
    pub allow_slide: bool,
    /// Gap the controller keeps between the body and obstacles, 0.01 m.
    pub skin_m: Real,
}

impl BodyConfig {
    /// The largest body radius [`BodyConfig::validate`] accepts (metres).
    pub const MAX_RADIUS_M: Real = 2.0;
    /// The largest body height [`BodyConfig::validate`] accepts (metres).
    pub const MAX_HEIGHT_M: Real = 10.0;
    /// The shortest sub-step [`BodyConfig::validate`] accepts (metres): it bounds the number of
    /// controller calls one move takes.
    pub const MIN_SUB_STEP_M: Real = 0.001;

    /// Checks every field; the error names it (`body.radius_m`, …) and what was expected:
    /// `radius_m` in (0, [`Self::MAX_RADIUS_M`]], `height_m` in (0, [`Self::MAX_HEIGHT_M`]],
    /// `max_step_m` in [0, `height_m`), `sub_step_m` finite and at least
    /// [`Self::MIN_SUB_STEP_M`], `skin_m` in (0, `radius_m`); `allow_slide` is either way.
    ///
    /// # Errors
    /// [`SimError::Config`] for the first field out of its bounds.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field, expected, value: Real| {
            Err(SimError::Config { field, expected, value: format!("{value:?}") })
        };
        if !(self.radius_m.is_finite()
            && self.radius_m > 0.0
            && self.radius_m <= Self::MAX_RADIUS_M)
        {
            return bad("body.radius_m", "a radius in (0, 2] metres", self.radius_m);
        }
        if !(self.height_m.is_finite()
            && self.height_m > 0.0
            && self.height_m <= Self::MAX_HEIGHT_M)
        {
            return bad("body.height_m", "a height in (0, 10] metres", self.height_m);
        }
        if !(self.max_step_m.is_finite()
            && self.max_step_m >= 0.0
            && self.max_step_m < self.height_m)
        {
            return bad(
                "body.max_step_m",
                "a height in [0, body.height_m) metres",
                self.max_step_m,
            );
        }
        if !(self.sub_step_m.is_finite() && self.sub_step_m >= Self::MIN_SUB_STEP_M) {
            return bad(
                "body.sub_step_m",
                "a finite distance of at least 0.001 metres",
                self.sub_step_m,
            );
        }
        if !(self.skin_m.is_finite() && self.skin_m > 0.0 && self.skin_m < self.radius_m) {
            return bad("body.skin_m", "a distance in (0, body.radius_m) metres", self.skin_m);
        }
        Ok(())
    }
}

impl Default for BodyConfig {
    fn default() -> Self {
        Self {
            radius_m: 0.18,
            height_m: 0.88,
            max_step_m: 0.05,
            sub_step_m: 0.1,
            allow_slide: true,
            skin_m: 0.01,
        }
    }
}

/// Which parry shape holds the static obstacles. Both describe exactly the same obstacles (the
/// blocked floor columns extruded over the body's height band); they differ only in speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColliderKind {
    /// A compound of cuboids, one per maximal rectangle of blocked columns (the default: fastest).
    Cuboids,
    /// parry's `Voxels` shape with one (voxel × voxel × band) cell per blocked column.
    Voxels,
}

/// What executing one polar action did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotionOutcome {
    /// The pose after the action.
    pub pose: AgentPose,
    /// The executed displacement (world frame, metres); shorter than `r` when blocked.
    pub displacement: Vec3,
    /// Number of sub-steps in which the body touched an obstacle.
    pub collisions: u32,
}

/// The static collider of a scene and the character controller that moves the agent through it.
pub struct MotionModel {
    config: BodyConfig,
    world: PhysicsWorld,
    shape: SharedShape,
    controller: KinematicCharacterController,
    rectangles: usize,
}

impl std::fmt::Debug for MotionModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MotionModel")
            .field("config", &self.config)
            .field("rectangles", &self.rectangles)
            .finish_non_exhaustive()
    }
}

/// Blocked floor columns of a scene at voxel resolution: band occupancy or no floor.
/// Row-major, `index = i + nx·j`.
pub(crate) fn blocked_columns(scene: &Scene, max_step_m: Real, height_m: Real) -> Vec<bool> {
    let (floor, band) = crate::navgrid::column_occupancy(scene, max_step_m, height_m);
    band.iter().zip(&floor).map(|(&b, &f)| b || !f).collect()
}

/// Merges a row-major boolean map into maximal-width rectangles, extended downwards while the
/// next row has the same run: `(i0, j0, i1, j1)`, upper bounds exclusive.
pub(crate) fn rectangles(map: &[bool], nx: usize, ny: usize) -> Vec<(usize, usize, usize, usize)> {
    let mut done = Vec::new();
    // Open rectangles keyed by their run (i0, i1), with their first row.
    let mut open: Vec<(usize, usize, usize)> = Vec::new();
    for j in 0..=ny {
        let mut runs = Vec::new();
        if j < ny {
            let row = &map[j * nx..(j + 1) * nx];
            let mut i = 0;
            while i < nx {
                if row[i] {
                    let start = i;
                    while i < nx && row[i] {
                        i += 1;
                    }
                    runs.push((start, i));
                } else {
                    i += 1;
                }
            }
        }
        let mut next_open = Vec::with_capacity(runs.len());
        for &(i0, i1, j0) in &open {
            if runs.contains(&(i0, i1)) {
                next_open.push((i0, i1, j0));
            } else {
                done.push((i0, j0, i1, j));
            }
        }
        for &(i0, i1) in &runs {
            if !open.iter().any(|&(a, b, _)| (a, b) == (i0, i1)) {
                next_open.push((i0, i1, j));
            }
        }
        open = next_open;
    }
    done.sort_unstable();
    done
}

impl MotionModel {
    /// The collider of `scene` for a body described by `config`.
    ///
    /// # Errors
    /// [`SimError::Config`] when `config` fails [`BodyConfig::validate`].
    pub fn new(scene: &Scene, config: BodyConfig) -> Result<Self, SimError> {
        Self::with_collider(scene, config, ColliderKind::Cuboids)
    }

    /// As [`MotionModel::new`] with the obstacles held in the given kind of parry shape (for
    /// measuring one against the other; the motion is the same).
    ///
    /// # Errors
    /// As [`MotionModel::new`].
    pub fn with_collider(
        scene: &Scene,
        config: BodyConfig,
        kind: ColliderKind,
    ) -> Result<Self, SimError> {
        config.validate()?;
        let c = &config;
        let grid = scene.grid();
        let [nx, ny, _] = grid.dims();
        let (nx, ny) = (nx as usize, ny as usize);
        let s = grid.voxel_size_m();
        let o = grid.origin();
        let map = blocked_columns(scene, c.max_step_m, c.height_m);
        let rects = rectangles(&map, nx, ny);
        // Boxes span the middle of the body's height so that contacts are on their sides.
        let (z0, z1) = (c.height_m * 0.25, c.height_m * 0.75);
        let zc = f64::midpoint(z0, z1);
        let mut parts: Vec<(Pose, SharedShape)> = rects
            .iter()
            .map(|&(i0, j0, i1, j1)| {
                let (x0, x1) = (o.x + i0 as Real * s, o.x + i1 as Real * s);
                let (y0, y1) = (o.y + j0 as Real * s, o.y + j1 as Real * s);
                let centre = Point3::new(f64::midpoint(x0, x1), f64::midpoint(y0, y1), zc);
                let half = [(x1 - x0) / 2.0, (y1 - y0) / 2.0, (z1 - z0) / 2.0].map(|v| v as f32);
                (
                    Pose::from_translation(point_to_parry(&centre)),
                    SharedShape::cuboid(half[0], half[1], half[2]),
                )
            })
            .collect();
        // A frame one voxel thick around the grid, so nothing leaves it.
        let b = grid.bounds();
        let (w, h) = (b.max.x - b.min.x, b.max.y - b.min.y);
        for (cx, cy, hx, hy) in [
            (b.min.x + w / 2.0, b.min.y - s / 2.0, w / 2.0 + s, s / 2.0),
            (b.min.x + w / 2.0, b.max.y + s / 2.0, w / 2.0 + s, s / 2.0),
            (b.min.x - s / 2.0, b.min.y + h / 2.0, s / 2.0, h / 2.0 + s),
            (b.max.x + s / 2.0, b.min.y + h / 2.0, s / 2.0, h / 2.0 + s),
        ] {
            parts.push((
                Pose::from_translation(point_to_parry(&Point3::new(cx, cy, zc))),
                SharedShape::cuboid(hx as f32, hy as f32, ((z1 - z0) / 2.0) as f32),
            ));
        }
        let mut world = PhysicsWorld::default();
        let rectangles = match kind {
            ColliderKind::Cuboids => {
                let n = parts.len();
                world.insert_collider(ColliderBuilder::compound(parts).build(), None);
                n
            }
            ColliderKind::Voxels => {
                // The same columns, plus a one-voxel ring around the grid.
                let (nxi, nyi) = (nx as i32, ny as i32);
                let mut coords: Vec<parry3d::math::IVector> = Vec::new();
                for j in -1..=nyi {
                    for i in -1..=nxi {
                        let outside = i < 0 || j < 0 || i >= nxi || j >= nyi;
                        if outside || map[i as usize + nx * j as usize] {
                            coords.push(parry3d::math::IVector::new(i, j, 0));
                        }
                    }
                }
                let size = Vector::new(s as f32, s as f32, (z1 - z0) as f32);
                let collider = ColliderBuilder::voxels(size, &coords)
                    .translation(point_to_parry(&Point3::new(o.x, o.y, z0)))
                    .build();
                world.insert_collider(collider, None);
                coords.len()
            }
        };
        world.detect_collisions(&(), &());
        let controller = KinematicCharacterController {
            up: Vector::Z,
            offset: CharacterLength::Absolute(c.skin_m as f32),
            slide: c.allow_slide,
            autostep: None,
            snap_to_ground: None,
            ..KinematicCharacterController::default()
        };
        let shape = SharedShape::cylinder((c.height_m / 2.0) as f32, c.radius_m as f32);
        Ok(Self { config, world, shape, controller, rectangles })
    }

    /// The body configuration.
    pub fn config(&self) -> &BodyConfig {
        &self.config
    }

    /// Number of parts (cuboids or voxels) in the static collider.
    pub fn collider_parts(&self) -> usize {
        self.rectangles
    }

    fn body_pose(&self, x: Real, y: Real) -> Pose {
        // parry's cylinder is along +Y; rotate it to stand along +Z.
        Pose::from_parts(
            Vector::new(x as f32, y as f32, (self.config.height_m / 2.0) as f32),
            Rot3::from_rotation_x(std::f32::consts::FRAC_PI_2),
        )
    }

    /// Whether the body fits at `(x, y)` without touching the static collider.
    pub fn is_free(&self, x: Real, y: Real) -> bool {
        let pose = self.body_pose(x, y);
        let shape: &dyn Shape = self.shape.as_ref();
        self.world.query_pipeline().intersect_shape(pose, shape).next().is_none()
    }

    /// Executes a polar action from `pose`: turn by θ, then move `r` forward with collision.
    pub fn execute(&self, pose: &AgentPose, action: &PolarAction) -> MotionOutcome {
        let yaw = wrap_angle(pose.yaw_rad + action.theta_rad);
        let direction = Vec3::new(yaw.cos(), yaw.sin(), 0.0);
        let (mut x, mut y) = (pose.position.x, pose.position.y);
        let mut remaining = action.r_m.max(0.0);
        let mut collisions = 0u32;
        let queries = self.world.query_pipeline();
        let shape: &dyn Shape = self.shape.as_ref();
        while remaining > 1e-6 {
            let step = remaining.min(self.config.sub_step_m);
            remaining -= step;
            let desired = direction * step;
            let mut touched = false;
            let moved = self.controller.move_shape(
                1.0 / 60.0,
                &queries,
                shape,
                &self.body_pose(x, y),
                Vector::new(desired.x as f32, desired.y as f32, 0.0),
                |_| touched = true,
            );
            x += Real::from(moved.translation.x);
            y += Real::from(moved.translation.y);
            if touched {
                collisions += 1;
                if !self.config.allow_slide {
                    break;
                }
            }
        }
        let position = Point3::new(x, y, pose.position.z);
        MotionOutcome {
            pose: AgentPose { position, yaw_rad: yaw },
            displacement: position - pose.position,
            collisions,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangles_cover_the_map_exactly() {
        #[rustfmt::skip]
        let map = [
            true,  true,  false, true,
            true,  true,  false, true,
            false, true,  true,  true,
        ];
        let rects = rectangles(&map, 4, 3);
        let mut covered = [false; 12];
        for &(i0, j0, i1, j1) in &rects {
            for j in j0..j1 {
                for i in i0..i1 {
                    assert!(!covered[i + 4 * j], "overlap at ({i}, {j})");
                    covered[i + 4 * j] = true;
                }
            }
        }
        assert_eq!(covered, map);
        // Rows 0–1 share runs (0..2) and (3..4); row 2 is one run (1..4).
        assert_eq!(rects, vec![(0, 0, 2, 2), (1, 2, 4, 3), (3, 0, 4, 2)]);
    }
}
