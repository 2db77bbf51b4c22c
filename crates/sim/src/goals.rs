//! ObjectNav goals: the view points of an object instance.
//!
//! A **view point** of an object is a navigable cell centre (on the floor) within
//! [`ViewPointConfig::max_distance_m`] horizontally of the object's footprint from which some voxel
//! of the object is visible from the camera height: the straight segment from the eye
//! `(x, y, camera_height_m)` to the centre of one of the object's exposed voxels meets no voxel of
//! another instance first (a 3-D DDA through the voxel grid). This is how Habitat's ObjectNav
//! datasets turn "within 1 m of the object and able to see it" into a set of points, and the
//! distance to goal is measured to the nearest of them.

use rememnav_geometry::{Point3, Real};
use serde::{Deserialize, Serialize};

use crate::navgrid::NavGrid;
use crate::scene::{InstanceId, ObjectInfo, Scene, VoxelGrid};

/// How view points are found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewPointConfig {
    /// Largest horizontal distance from a view point to the object's footprint, 1.0 m.
    pub max_distance_m: Real,
    /// Height of the eye above the floor, 0.88 m (the camera).
    pub camera_height_m: Real,
    /// Most object voxels tried as line-of-sight targets per cell, 128.
    pub max_targets: usize,
}

impl Default for ViewPointConfig {
    fn default() -> Self {
        Self { max_distance_m: 1.0, camera_height_m: 0.88, max_targets: 128 }
    }
}

/// The first occupied voxel met along the segment from `from` to `to` (both in the world), as the
/// instance it belongs to; `None` when the segment crosses only empty voxels (or leaves the grid).
/// The voxel containing `from` is skipped.
pub fn first_instance_on_segment(scene: &Scene, from: &Point3, to: &Point3) -> Option<InstanceId> {
    let grid = scene.grid();
    let mut hit = None;
    dda(grid, from, to, |i, j, k| {
        if let Some(s) = scene.surface_at(i, j, k) {
            hit = Some(s.instance);
            true
        } else {
            false
        }
    });
    hit
}

/// Amanatides–Woo traversal of the voxels crossed by a segment; `visit` returns `true` to stop.
fn dda(grid: &VoxelGrid, from: &Point3, to: &Point3, mut visit: impl FnMut(i64, i64, i64) -> bool) {
    let s = grid.voxel_size_m();
    let o = grid.origin();
    let d = to - from;
    let len = d.norm();
    if len <= 0.0 {
        return;
    }
    let start = [(from.x - o.x) / s, (from.y - o.y) / s, (from.z - o.z) / s];
    let dir = [d.x / s, d.y / s, d.z / s];
    let mut cell = start.map(|v| v.floor() as i64);
    let end = [(to.x - o.x) / s, (to.y - o.y) / s, (to.z - o.z) / s].map(|v| v.floor() as i64);
    let mut step = [0i64; 3];
    let mut t_max = [Real::INFINITY; 3];
    let mut t_delta = [Real::INFINITY; 3];
    for a in 0..3 {
        if dir[a] > 0.0 {
            step[a] = 1;
            t_max[a] = ((cell[a] + 1) as Real - start[a]) / dir[a];
            t_delta[a] = 1.0 / dir[a];
        } else if dir[a] < 0.0 {
            step[a] = -1;
            t_max[a] = (start[a] - cell[a] as Real) / -dir[a];
            t_delta[a] = -1.0 / dir[a];
        }
    }
    // Bounded: a segment crosses at most |Δi| + |Δj| + |Δk| + 1 voxels.
    let max_steps: i64 = (0..3).map(|a| (end[a] - cell[a]).abs()).sum::<i64>() + 1;
    for _ in 0..max_steps {
        let a = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
            0
        } else if t_max[1] <= t_max[2] {
            1
        } else {
            2
        };
        if t_max[a] > 1.0 {
            return;
        }
        cell[a] += step[a];
        t_max[a] += t_delta[a];
        if visit(cell[0], cell[1], cell[2]) {
            return;
        }
    }
}

/// Exposed voxels of an object (at least one empty face neighbour), as centres, in grid order.
fn exposed_voxels(scene: &Scene, object: &ObjectInfo) -> Vec<Point3> {
    let grid = scene.grid();
    let [(i0, i1), (j0, j1), (k0, k1)] = grid.index_range(&object.aabb.min, &object.aabb.max);
    let mut out = Vec::new();
    for k in k0..k1 {
        for j in j0..j1 {
            for i in i0..i1 {
                if scene.surface_at(i, j, k).is_none_or(|s| s.instance != object.id) {
                    continue;
                }
                let exposed = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
                    .iter()
                    .any(|&(di, dj, dk)| !grid.is_occupied(i + di, j + dj, k + dk));
                if exposed {
                    out.push(grid.voxel_center(i, j, k));
                }
            }
        }
    }
    out
}

/// The view points of `object`: world `(x, y)` cell centres of `grid`, in row-major cell order.
pub fn view_points(
    scene: &Scene,
    grid: &NavGrid,
    object: &ObjectInfo,
    config: &ViewPointConfig,
) -> Vec<(Real, Real)> {
    let targets_all = exposed_voxels(scene, object);
    if targets_all.is_empty() {
        return Vec::new();
    }
    let stride = targets_all.len().div_ceil(config.max_targets.max(1));
    let targets: Vec<Point3> = targets_all.iter().step_by(stride).copied().collect();
    // Footprint columns (voxel centres in xy), deduplicated.
    let mut footprint: Vec<(Real, Real)> = targets_all.iter().map(|p| (p.x, p.y)).collect();
    footprint.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    footprint.dedup();
    let half = scene.grid().voxel_size_m() / 2.0;
    let r = config.max_distance_m;
    let (lo, hi) = (object.aabb.min, object.aabb.max);
    let (cx0, cy0) = grid.cell_of(lo.x - r, lo.y - r);
    let (cx1, cy1) = grid.cell_of(hi.x + r, hi.y + r);
    let mut out = Vec::new();
    for cy in cy0..=cy1 {
        for cx in cx0..=cx1 {
            if !grid.is_navigable(cx, cy) {
                continue;
            }
            let (x, y) = grid.cell_center(cx, cy);
            let near = footprint.iter().any(|&(fx, fy)| {
                let dx = ((x - fx).abs() - half).max(0.0);
                let dy = ((y - fy).abs() - half).max(0.0);
                dx.hypot(dy) <= r
            });
            if !near {
                continue;
            }
            let eye = Point3::new(x, y, config.camera_height_m);
            let visible = targets
                .iter()
                .any(|t| first_instance_on_segment(scene, &eye, t) == Some(object.id));
            if visible {
                out.push((x, y));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::category::Category;
    use crate::navgrid::NavGridConfig;
    use crate::scene::{Material, SceneBuilder, SceneMeta, Texture};

    const M: Material = Material::new([90, 90, 90], Texture::Paint);

    /// Floor 4 m × 3 m, a bed-sized box at x ∈ [1, 2), y ∈ [1, 2), 0.5 m high, and a full-height
    /// wall at x ∈ [2.8, 2.9) across the room.
    fn scene() -> Scene {
        let meta = SceneMeta { name: "goals".into(), seed: None, generator: "test".into() };
        let mut b = SceneBuilder::new(meta, [4.0, 3.0, 2.0], 0.05).unwrap();
        let floor = b.add_object(Category::Floor, None);
        b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.05), Point3::new(4.0, 3.0, 0.0));
        let bed = b.add_object(Category::Bed, None);
        b.fill_box(bed, M, Point3::new(1.0, 1.0, 0.0), Point3::new(2.0, 2.0, 0.5));
        let wall = b.add_object(Category::Wall, None);
        b.fill_box(wall, M, Point3::new(2.8, 0.0, 0.0), Point3::new(2.9, 3.0, 2.0));
        b.finish()
    }

    #[test]
    fn segments_stop_at_the_first_voxel() {
        let s = scene();
        // Eye at (0.5, 1.5, 0.88) looking at the bed's top centre: the bed is hit.
        let bed = s.objects_of(Category::Bed).next().unwrap().id;
        let wall = s.objects_of(Category::Wall).next().unwrap().id;
        let hit = first_instance_on_segment(
            &s,
            &Point3::new(0.5, 1.5, 0.88),
            &Point3::new(1.5, 1.5, 0.475),
        );
        assert_eq!(hit, Some(bed));
        // From behind the wall the wall is hit first.
        let hit = first_instance_on_segment(
            &s,
            &Point3::new(3.5, 1.5, 0.88),
            &Point3::new(1.975, 1.5, 0.25),
        );
        assert_eq!(hit, Some(wall));
        // A segment through free air hits nothing.
        assert_eq!(
            first_instance_on_segment(&s, &Point3::new(0.5, 0.5, 1.0), &Point3::new(0.6, 2.5, 1.2)),
            None
        );
    }

    #[test]
    fn view_points_are_near_visible_and_navigable() {
        let s = scene();
        let grid = NavGrid::from_scene(&s, &NavGridConfig::default()).unwrap();
        let bed = s.objects_of(Category::Bed).next().unwrap();
        let vps = view_points(&s, &grid, bed, &ViewPointConfig::default());
        assert!(vps.len() > 500, "{}", vps.len());
        for &(x, y) in &vps {
            assert!(grid.is_navigable_at(x, y));
            // Within 1 m of the footprint [1, 2) × [1, 2).
            let dx = (1.0 - x).max(x - 2.0).max(0.0);
            let dy = (1.0 - y).max(y - 2.0).max(0.0);
            assert!(dx.hypot(dy) <= 1.0 + 1e-9, "({x}, {y})");
            // Nothing behind the wall (x > 2.9).
            assert!(x < 2.8, "({x}, {y}) is behind the wall");
        }
        // A cell right beside the bed is a view point; one 1.2 m away is not.
        let near = vps.iter().any(|&(x, y)| (x - 2.325).abs() < 1e-6 && (y - 1.525).abs() < 1e-6);
        assert!(near);
        // Diagonal to the corner (1, 2): (0.325, 2.725) is 0.99 m away, (0.275, 2.775) 1.06 m.
        let has =
            |x: f64, y: f64| vps.iter().any(|&(a, b)| (a - x).abs() < 1e-6 && (b - y).abs() < 1e-6);
        assert!(has(0.325, 2.725));
        assert!(!has(0.275, 2.775));
    }
}
