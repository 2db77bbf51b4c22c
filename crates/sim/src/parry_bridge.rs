//! The one boundary between the workspace's nalgebra types and parry3d's glam types, and parry
//! colliders built from a [`Scene`].
//!
//! parry3d 0.31 does its math in `f32` glam (`glam::Vec3`, `glamx::Pose3`); the rest of rememnav
//! uses `f64` nalgebra ([`rememnav_geometry::math`]). Conversions happen here and nowhere else.
//!
//! Besides conversions this module builds parry [`Voxels`] and [`TriMesh`] shapes of a scene and
//! casts **one ray per pixel centre** of a [`Camera`] against them ([`ParryScene::cast_camera`]). That ray
//! cast is the ground truth the rasteriser is checked against and the baseline it is timed
//! against (see [`crate::render_bench`]):
//!
//! * the ray through pixel `(i, j)` has direction `R · ((i + ½ − cx)/f, (j + ½ − cy)/f, 1)`
//!   (`R` the camera's rotation), so its optical-frame z component is 1 and the time of impact
//!   *is* the z-depth;
//! * the instance of a hit is that of the voxel containing the hit point nudged a thousandth of a
//!   voxel further along the ray;
//! * as in [`crate::Renderer`], a hit beyond the depth range keeps its instance but gets depth 0.

use std::collections::BTreeMap;
use std::sync::Arc;

use parry3d::math::{Pose, Rotation, Vector};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{TriMesh, Voxels};
use rememnav_geometry::math::{Translation3, UnitQuaternion};
use rememnav_geometry::{
    Camera, DepthImage, ImageBuf, Isometry3, Point3, Real, SemanticImage, Vec3,
};

use crate::error::SimError;
use crate::mesh::{Quad, greedy_mesh};
use crate::render::image;
use crate::scene::{Scene, VoxelGrid};

/// A workspace vector as a parry vector (`f64` → `f32`).
pub fn vector_to_parry(v: &Vec3) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// A workspace point as a parry vector (`f64` → `f32`).
pub fn point_to_parry(p: &Point3) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

/// A parry vector as a workspace point.
pub fn point_from_parry(v: Vector) -> Point3 {
    Point3::new(Real::from(v.x), Real::from(v.y), Real::from(v.z))
}

/// A parry vector as a workspace vector.
pub fn vector_from_parry(v: Vector) -> Vec3 {
    Vec3::new(Real::from(v.x), Real::from(v.y), Real::from(v.z))
}

/// A workspace isometry as a parry pose.
pub fn pose_to_parry(iso: &Isometry3) -> Pose {
    let q = iso.rotation.quaternion();
    let rotation = Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize();
    Pose::from_parts(vector_to_parry(&iso.translation.vector), rotation)
}

/// A parry pose as a workspace isometry.
pub fn pose_from_parry(pose: &Pose) -> Isometry3 {
    let r = pose.rotation;
    let q = nalgebra::Quaternion::new(
        Real::from(r.w),
        Real::from(r.x),
        Real::from(r.y),
        Real::from(r.z),
    );
    Isometry3::from_parts(
        Translation3::from(vector_from_parry(pose.translation)),
        UnitQuaternion::from_quaternion(q),
    )
}

/// The pose of a scene's [`Voxels`] shape in the world: voxel `(i, j, k)` of the shape spans
/// `[ijk·s, (ijk+1)·s)` locally, so the pose is a translation by the grid origin.
pub fn world_from_voxels(grid: &VoxelGrid) -> Pose {
    Pose::from_translation(point_to_parry(&grid.origin()))
}

/// A parry [`Voxels`] shape with the scene's occupied voxels (place it with
/// [`world_from_voxels`]).
pub fn voxels_from_scene(scene: &Scene) -> Voxels {
    let grid = scene.grid();
    let [nx, ny, _] = grid.dims().map(|d| d as usize);
    let coords: Vec<_> = grid
        .cells()
        .iter()
        .enumerate()
        .filter(|&(_, &c)| c != 0)
        .map(|(idx, _)| {
            let (i, rest) = (idx % nx, idx / nx);
            let (j, k) = (rest % ny, rest / ny);
            parry3d::math::IVector::new(i as i32, j as i32, k as i32)
        })
        .collect();
    let s = grid.voxel_size_m() as f32;
    Voxels::new(Vector::splat(s), &coords)
}

/// World-space vertices and triangles of quads (two triangles each, counter-clockwise seen from
/// outside), with shared corners merged.
pub fn triangles_from_quads(grid: &VoxelGrid, quads: &[Quad]) -> (Vec<Vector>, Vec<[u32; 3]>) {
    let mut index: BTreeMap<[i32; 3], u32> = BTreeMap::new();
    let mut vertices = Vec::new();
    let mut triangles = Vec::with_capacity(quads.len() * 2);
    let s = grid.voxel_size_m();
    let o = grid.origin();
    for q in quads {
        let ids = q.corners().map(|c| {
            *index.entry(c).or_insert_with(|| {
                vertices.push(Vector::new(
                    (o.x + f64::from(c[0]) * s) as f32,
                    (o.y + f64::from(c[1]) * s) as f32,
                    (o.z + f64::from(c[2]) * s) as f32,
                ));
                (vertices.len() - 1) as u32
            })
        });
        triangles.push([ids[0], ids[1], ids[2]]);
        triangles.push([ids[0], ids[2], ids[3]]);
    }
    (vertices, triangles)
}

/// A parry [`TriMesh`] (world coordinates) of the scene's greedy-meshed exposed voxel faces.
///
/// # Errors
/// [`SimError::InvalidParameter`] when the scene has no occupied voxel (parry needs a triangle).
pub fn trimesh_from_scene(scene: &Scene) -> Result<TriMesh, SimError> {
    let (vertices, triangles) = triangles_from_quads(scene.grid(), &greedy_mesh(scene.grid()));
    TriMesh::new(vertices, triangles).map_err(|e| SimError::InvalidParameter {
        field: "scene",
        reason: format!("has no surface to build a parry TriMesh from ({e})"),
    })
}

/// The world-space ray through the centre of every pixel of `camera`, row-major, with optical-
/// frame z component 1 (so a time of impact is a z-depth).
pub fn camera_rays(camera: &Camera) -> Vec<Ray> {
    let k = camera.intrinsics();
    let rotation = camera.world_from_camera().rotation;
    let origin = point_to_parry(&camera.center_in_world());
    let (w, h) = (k.width(), k.height());
    let mut rays = Vec::with_capacity(k.pixel_count());
    for row in 0..h {
        for col in 0..w {
            let d = Vec3::new(
                (Real::from(col) + 0.5 - k.cx()) / k.fx(),
                (Real::from(row) + 0.5 - k.cy()) / k.fy(),
                1.0,
            );
            rays.push(Ray::new(origin, vector_to_parry(&(rotation * d))));
        }
    }
    rays
}

/// Which parry shape to cast rays against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Collider {
    /// The [`Voxels`] shape (solid: a ray starting inside a voxel hits at 0).
    Voxels,
    /// The [`TriMesh`] of the greedy-meshed faces.
    TriMesh,
}

/// A scene with its parry shapes, for reference ray casts.
pub struct ParryScene {
    scene: Arc<Scene>,
    voxels: Voxels,
    world_from_voxels: Pose,
    trimesh: TriMesh,
}

impl std::fmt::Debug for ParryScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParryScene")
            .field("scene", &self.scene.meta().name)
            .field("triangles", &self.trimesh.num_triangles())
            .finish_non_exhaustive()
    }
}

/// One ray's result: z-depth (the time of impact; 0 when beyond range) and instance id (0 when
/// nothing is hit).
pub type RayHit = (f32, u32);

impl ParryScene {
    /// Builds both shapes of `scene`.
    ///
    /// # Errors
    /// As [`trimesh_from_scene`].
    pub fn new(scene: Arc<Scene>) -> Result<Self, SimError> {
        let trimesh = trimesh_from_scene(&scene)?;
        let voxels = voxels_from_scene(&scene);
        let world_from_voxels = world_from_voxels(scene.grid());
        Ok(Self { scene, voxels, world_from_voxels, trimesh })
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The voxel shape (local frame; see [`world_from_voxels`]).
    pub fn voxels(&self) -> &Voxels {
        &self.voxels
    }

    /// The triangle mesh (world frame).
    pub fn trimesh(&self) -> &TriMesh {
        &self.trimesh
    }

    /// Casts one ray against `collider`.
    pub fn cast(&self, collider: Collider, ray: &Ray, max_depth_m: f32) -> RayHit {
        let max_toi = max_time_of_impact(self.scene.grid(), ray.origin);
        let toi = match collider {
            Collider::Voxels => self.voxels.cast_ray(&self.world_from_voxels, ray, max_toi, true),
            Collider::TriMesh => self.trimesh.cast_ray(&Pose::IDENTITY, ray, max_toi, true),
        };
        hit_result(&self.scene, ray, toi, max_depth_m)
    }

    /// Casts `rays` against `collider` on `threads` threads (0 = every core), in order.
    pub fn cast_rays(
        &self,
        collider: Collider,
        rays: &[Ray],
        max_depth_m: f32,
        threads: usize,
    ) -> Vec<RayHit> {
        let threads = match threads {
            0 => std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
            t => t,
        };
        if threads <= 1 || rays.len() < 2 {
            return rays.iter().map(|r| self.cast(collider, r, max_depth_m)).collect();
        }
        let mut out = vec![(0.0, 0); rays.len()];
        let chunk = rays.len().div_ceil(threads * 16).max(1);
        let next = std::sync::atomic::AtomicUsize::new(0);
        let pieces: Vec<(&[Ray], &mut [RayHit])> =
            rays.chunks(chunk).zip(out.chunks_mut(chunk)).collect();
        let pieces = std::sync::Mutex::new(pieces.into_iter().map(Some).collect::<Vec<_>>());
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| {
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let piece = match pieces.lock() {
                            Ok(mut p) => p.get_mut(i).and_then(Option::take),
                            Err(_) => None,
                        };
                        let Some((rays, out)) = piece else { break };
                        for (r, o) in rays.iter().zip(out.iter_mut()) {
                            *o = self.cast(collider, r, max_depth_m);
                        }
                    }
                });
            }
        });
        out
    }

    /// Depth and semantic images of `camera` by casting one ray per pixel centre against
    /// `collider` (see the [module docs](self)).
    pub fn cast_camera(
        &self,
        collider: Collider,
        camera: &Camera,
        max_depth_m: f32,
    ) -> (DepthImage, SemanticImage) {
        let hits = self.cast_rays(collider, &camera_rays(camera), max_depth_m, 1);
        let k = camera.intrinsics();
        (
            image(k.width(), k.height(), hits.iter().map(|h| h.0).collect()),
            image(k.width(), k.height(), hits.iter().map(|h| h.1).collect()),
        )
    }
}

/// Depth and semantic images from per-pixel results in row-major order.
///
/// # Errors
/// [`SimError::Geometry`] when `hits` does not have one entry per pixel of `camera`.
pub fn images_from_hits(
    camera: &Camera,
    hits: &[RayHit],
) -> Result<(DepthImage, SemanticImage), SimError> {
    let k = camera.intrinsics();
    let depth = ImageBuf::from_vec(k.width(), k.height(), hits.iter().map(|h| h.0).collect())?;
    let semantic = ImageBuf::from_vec(k.width(), k.height(), hits.iter().map(|h| h.1).collect())?;
    Ok((depth, semantic))
}

/// A time of impact large enough to cross the whole grid from `origin` (ray directions have
/// length ≥ 1).
fn max_time_of_impact(grid: &VoxelGrid, origin: Vector) -> f32 {
    let b = grid.bounds();
    let far = |lo: f64, hi: f64, o: f32| (f64::from(o) - lo).abs().max((hi - f64::from(o)).abs());
    let (dx, dy, dz) = (
        far(b.min.x, b.max.x, origin.x),
        far(b.min.y, b.max.y, origin.y),
        far(b.min.z, b.max.z, origin.z),
    );
    ((dx * dx + dy * dy + dz * dz).sqrt() + 1.0) as f32
}

/// The z-depth and instance of a parry time of impact.
fn hit_result(scene: &Scene, ray: &Ray, toi: Option<f32>, max_depth_m: f32) -> RayHit {
    let Some(t) = toi else { return (0.0, 0) };
    let grid = scene.grid();
    let len = ray.dir.length();
    let nudge = 1e-3 * grid.voxel_size_m() as f32 / len.max(f32::MIN_POSITIVE);
    let p = point_from_parry(ray.origin + ray.dir * (t + nudge));
    let [i, j, k] = grid.voxel_of(&p);
    let instance = scene.surface_at(i, j, k).map_or(0, |s| s.instance.0);
    let depth = if t <= max_depth_m { t } else { 0.0 };
    (depth, instance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn poses_round_trip_through_parry() {
        let iso = Isometry3::new(Vec3::new(1.0, -2.0, 0.5), Vec3::new(0.1, -0.7, 2.0));
        let back = pose_from_parry(&pose_to_parry(&iso));
        assert_relative_eq!(back.translation.vector, iso.translation.vector, epsilon = 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
        let p = Point3::new(0.3, 0.2, -1.0);
        let a = iso * p;
        let b = point_from_parry(pose_to_parry(&iso) * point_to_parry(&p));
        assert_relative_eq!(a, b, epsilon = 1e-5);
    }
}
