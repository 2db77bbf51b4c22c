//! The 2-D navigability grid at the floor, and its connected components.
//!
//! A cell is **navigable** when the agent, a vertical cylinder standing on the cell's centre,
//! fits there: the column below has floor (an occupied voxel whose top is at most `max_step_m`
//! above `z = 0`), and no voxel in the agent's height band — voxels whose top is above
//! `max_step_m` and whose bottom is below `agent_height_m` — lies within `agent_radius_m`
//! (horizontal distance from the cell centre to the voxel's footprint square). Voxels that only
//! rise `max_step_m` above the floor (rugs, thresholds) do not block.
//!
//! Cells are squares of `cell_size_m` (by default the voxel size), indexed `(cx, cy)` with
//! `cx` along world +X and `cy` along +Y; cell `(0, 0)` has its corner at `origin_xy`. Storage is
//! row-major with rows along y: `index = cx + width·cy` (the `"yx"` index order of exported grids).
//!
//! Components are 4-connected: the agent moves between cells that share an edge.

use std::collections::VecDeque;

use rememnav_geometry::Real;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::scene::Scene;

/// How the navigability grid is computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NavGridConfig {
    /// Cell edge length; `None` uses the scene's voxel size.
    pub cell_size_m: Option<Real>,
    /// Agent (cylinder) radius, 0.18 m.
    pub agent_radius_m: Real,
    /// Agent height, 0.88 m.
    pub agent_height_m: Real,
    /// Obstacles whose top is at most this far above the floor do not block (one 5 cm voxel).
    pub max_step_m: Real,
}

impl Default for NavGridConfig {
    fn default() -> Self {
        Self { cell_size_m: None, agent_radius_m: 0.18, agent_height_m: 0.88, max_step_m: 0.05 }
    }
}

/// Per floor column of the scene's voxel grid (row-major, `index = i + nx·j`): whether it has
/// floor (an occupied voxel whose top is at most `max_step_m` above `z = 0`) and whether a voxel
/// lies in the height band (top above `max_step_m`, bottom below `height_m`). The navigability
/// grid and the motion model's collider are both built from this one classification.
pub(crate) fn column_occupancy(
    scene: &Scene,
    max_step_m: Real,
    height_m: Real,
) -> (Vec<bool>, Vec<bool>) {
    let grid = scene.grid();
    let s = grid.voxel_size_m();
    let [nx, ny, nz] = grid.dims();
    let columns = nx as usize * ny as usize;
    let mut floor = vec![false; columns];
    let mut band = vec![false; columns];
    for k in 0..nz {
        let bottom = grid.origin().z + Real::from(k) * s;
        let top = bottom + s;
        let is_floor = top <= max_step_m + EPS && top >= -s - EPS;
        let in_band = top > max_step_m + EPS && bottom < height_m - EPS;
        if !(is_floor || in_band) {
            continue;
        }
        let layer = &grid.cells()[k as usize * columns..(k as usize + 1) * columns];
        for (col, &cell) in layer.iter().enumerate() {
            if cell != 0 {
                floor[col] |= is_floor;
                band[col] |= in_band;
            }
        }
    }
    (floor, band)
}

/// A boolean navigability grid over the floor with 4-connected component labels.
#[derive(Debug, Clone, PartialEq)]
pub struct NavGrid {
    origin_xy: [Real; 2],
    cell_size_m: Real,
    width: u32,
    height: u32,
    navigable: Vec<bool>,
    /// 0 = not navigable, `n ≥ 1` = component `n`.
    component: Vec<u32>,
    component_sizes: Vec<u32>,
}

const EPS: Real = 1e-9;

impl NavGrid {
    /// The navigability grid of a scene.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a non-positive radius, height or cell size, or a step
    /// height outside `[0, agent_height_m)`.
    pub fn from_scene(scene: &Scene, config: &NavGridConfig) -> Result<Self, SimError> {
        let invalid = |field, reason: String| SimError::InvalidParameter { field, reason };
        let c = config;
        if !(c.agent_radius_m.is_finite() && c.agent_radius_m >= 0.0) {
            return Err(invalid(
                "agent_radius_m",
                format!("must be ≥ 0, got {:?}", c.agent_radius_m),
            ));
        }
        if !(c.agent_height_m.is_finite() && c.agent_height_m > 0.0) {
            return Err(invalid(
                "agent_height_m",
                format!("must be > 0, got {:?}", c.agent_height_m),
            ));
        }
        if !(c.max_step_m.is_finite() && c.max_step_m >= 0.0 && c.max_step_m < c.agent_height_m) {
            return Err(invalid(
                "max_step_m",
                format!("must be in [0, agent_height_m), got {:?}", c.max_step_m),
            ));
        }
        let grid = scene.grid();
        let s = grid.voxel_size_m();
        let [nx, ny, _] = grid.dims();
        let origin = grid.origin();
        let (floor, blocked) = column_occupancy(scene, c.max_step_m, c.agent_height_m);
        // Stamp every blocked column's footprint, grown by the radius, at voxel resolution.
        let reach = (c.agent_radius_m / s + 0.5).ceil() as i64;
        let mut offsets = Vec::new();
        for dj in -reach..=reach {
            for di in -reach..=reach {
                let dx = ((di.abs() as Real) - 0.5).max(0.0) * s;
                let dy = ((dj.abs() as Real) - 0.5).max(0.0) * s;
                if dx.hypot(dy) < c.agent_radius_m - EPS {
                    offsets.push((di, dj));
                }
            }
        }
        let mut free = floor;
        let (nxi, nyi) = (i64::from(nx), i64::from(ny));
        for j in 0..nyi {
            for i in 0..nxi {
                if !blocked[(i + nxi * j) as usize] {
                    continue;
                }
                for &(di, dj) in &offsets {
                    let (a, b) = (i + di, j + dj);
                    if a >= 0 && b >= 0 && a < nxi && b < nyi {
                        free[(a + nxi * b) as usize] = false;
                    }
                }
            }
        }
        let voxel_grid = Self::from_mask([origin.x, origin.y], s, nx, ny, free)?;
        match c.cell_size_m {
            None => Ok(voxel_grid),
            Some(cell) if (cell - s).abs() < EPS => Ok(voxel_grid),
            Some(cell) => voxel_grid.resampled(cell),
        }
    }

    /// A grid from a row-major mask (`index = cx + width·cy`).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a bad cell size, origin or mask length.
    pub fn from_mask(
        origin_xy: [Real; 2],
        cell_size_m: Real,
        width: u32,
        height: u32,
        navigable: Vec<bool>,
    ) -> Result<Self, SimError> {
        if !(cell_size_m.is_finite() && cell_size_m > 0.0) {
            return Err(SimError::InvalidParameter {
                field: "cell_size_m",
                reason: format!("must be a positive number of metres, got {cell_size_m:?}"),
            });
        }
        if !origin_xy.iter().all(|v| v.is_finite()) {
            return Err(SimError::InvalidParameter {
                field: "origin_xy",
                reason: format!("must be finite, got {origin_xy:?}"),
            });
        }
        if width == 0 || height == 0 || navigable.len() != width as usize * height as usize {
            return Err(SimError::InvalidParameter {
                field: "navigable",
                reason: format!(
                    "has {} cells, expected {width}×{height} (both non-zero)",
                    navigable.len()
                ),
            });
        }
        let mut grid = Self {
            origin_xy,
            cell_size_m,
            width,
            height,
            navigable,
            component: Vec::new(),
            component_sizes: Vec::new(),
        };
        grid.label_components();
        Ok(grid)
    }

    fn resampled(&self, cell: Real) -> Result<Self, SimError> {
        if !(cell.is_finite() && cell > 0.0) {
            return Err(SimError::InvalidParameter {
                field: "cell_size_m",
                reason: format!("must be a positive number of metres, got {cell:?}"),
            });
        }
        let w = ((Real::from(self.width) * self.cell_size_m) / cell).floor().max(1.0) as u32;
        let h = ((Real::from(self.height) * self.cell_size_m) / cell).floor().max(1.0) as u32;
        let mut mask = Vec::with_capacity(w as usize * h as usize);
        for cy in 0..h {
            for cx in 0..w {
                let x = self.origin_xy[0] + (Real::from(cx) + 0.5) * cell;
                let y = self.origin_xy[1] + (Real::from(cy) + 0.5) * cell;
                mask.push(self.is_navigable_at(x, y));
            }
        }
        Self::from_mask(self.origin_xy, cell, w, h, mask)
    }

    fn label_components(&mut self) {
        let (w, h) = (self.width as usize, self.height as usize);
        self.component = vec![0; w * h];
        self.component_sizes.clear();
        let mut queue = VecDeque::new();
        for start in 0..w * h {
            if !self.navigable[start] || self.component[start] != 0 {
                continue;
            }
            let label = self.component_sizes.len() as u32 + 1;
            let mut size = 0u32;
            self.component[start] = label;
            queue.push_back(start);
            while let Some(idx) = queue.pop_front() {
                size += 1;
                let (x, y) = (idx % w, idx / w);
                let mut visit = |n: usize| {
                    if self.navigable[n] && self.component[n] == 0 {
                        self.component[n] = label;
                        queue.push_back(n);
                    }
                };
                if x > 0 {
                    visit(idx - 1);
                }
                if x + 1 < w {
                    visit(idx + 1);
                }
                if y > 0 {
                    visit(idx - w);
                }
                if y + 1 < h {
                    visit(idx + w);
                }
            }
            self.component_sizes.push(size);
        }
    }

    /// World `[x, y]` of the corner of cell `(0, 0)`.
    pub fn origin_xy(&self) -> [Real; 2] {
        self.origin_xy
    }

    /// Cell edge length (metres).
    pub fn cell_size_m(&self) -> Real {
        self.cell_size_m
    }

    /// Cells along x.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Cells along y.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The row-major navigability mask (`index = cx + width·cy`).
    pub fn mask(&self) -> &[bool] {
        &self.navigable
    }

    /// Linear index of cell `(cx, cy)`, or `None` outside the grid.
    pub fn index(&self, cx: i64, cy: i64) -> Option<usize> {
        (cx >= 0 && cy >= 0 && cx < i64::from(self.width) && cy < i64::from(self.height))
            .then(|| (cx + i64::from(self.width) * cy) as usize)
    }

    /// The cell containing world point `(x, y)` (it may be outside the grid).
    pub fn cell_of(&self, x: Real, y: Real) -> (i64, i64) {
        (
            ((x - self.origin_xy[0]) / self.cell_size_m).floor() as i64,
            ((y - self.origin_xy[1]) / self.cell_size_m).floor() as i64,
        )
    }

    /// World `(x, y)` of the centre of cell `(cx, cy)`.
    pub fn cell_center(&self, cx: i64, cy: i64) -> (Real, Real) {
        (
            self.origin_xy[0] + (cx as Real + 0.5) * self.cell_size_m,
            self.origin_xy[1] + (cy as Real + 0.5) * self.cell_size_m,
        )
    }

    /// Whether cell `(cx, cy)` is navigable (`false` outside the grid).
    pub fn is_navigable(&self, cx: i64, cy: i64) -> bool {
        self.index(cx, cy).is_some_and(|i| self.navigable[i])
    }

    /// Whether the cell containing `(x, y)` is navigable.
    pub fn is_navigable_at(&self, x: Real, y: Real) -> bool {
        let (cx, cy) = self.cell_of(x, y);
        self.is_navigable(cx, cy)
    }

    /// The component label (≥ 1) of cell `(cx, cy)`, or `None` if it is not navigable.
    pub fn component(&self, cx: i64, cy: i64) -> Option<u32> {
        self.index(cx, cy).map(|i| self.component[i]).filter(|&c| c != 0)
    }

    /// Number of cells of each component (`component_sizes()[n − 1]` for label `n`).
    pub fn component_sizes(&self) -> &[u32] {
        &self.component_sizes
    }

    /// Number of navigable cells.
    pub fn navigable_count(&self) -> usize {
        self.navigable.iter().filter(|&&b| b).count()
    }

    /// The navigable cell whose centre is nearest to `(x, y)` within `max_distance_m`, or `None`.
    /// Ties go to the cell scanned first (lowest `cy`, then lowest `cx`).
    pub fn nearest_navigable(&self, x: Real, y: Real, max_distance_m: Real) -> Option<(i64, i64)> {
        let (cx, cy) = self.cell_of(x, y);
        if self.is_navigable(cx, cy) {
            return Some((cx, cy));
        }
        let reach = (max_distance_m / self.cell_size_m).ceil() as i64 + 1;
        let mut best: Option<((i64, i64), Real)> = None;
        for j in (cy - reach)..=(cy + reach) {
            for i in (cx - reach)..=(cx + reach) {
                if !self.is_navigable(i, j) {
                    continue;
                }
                let (px, py) = self.cell_center(i, j);
                let d = (px - x).hypot(py - y);
                if d <= max_distance_m && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some(((i, j), d));
                }
            }
        }
        best.map(|(c, _)| c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::category::Category;
    use crate::scene::{Material, SceneBuilder, SceneMeta, Texture};
    use rememnav_geometry::Point3;

    const M: Material = Material::new([100, 100, 100], Texture::Paint);

    /// A 2 m × 2 m room with a floor slab and a 10 cm wall at x ∈ [1.0, 1.1) for y < 1.5.
    fn room() -> Scene {
        let meta = SceneMeta { name: "nav".into(), seed: None, generator: "test".into() };
        let mut b = SceneBuilder::new(meta, [2.0, 2.0, 1.5], 0.05).unwrap();
        let floor = b.add_object(Category::Floor, None);
        b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.05), Point3::new(2.0, 2.0, 0.0));
        let wall = b.add_object(Category::Wall, None);
        b.fill_box(wall, M, Point3::new(1.0, 0.0, 0.0), Point3::new(1.1, 1.5, 1.5));
        let rug = b.add_object(Category::Rug, None);
        b.fill_box(rug, M, Point3::new(0.2, 0.2, 0.0), Point3::new(0.6, 0.6, 0.05));
        b.finish()
    }

    #[test]
    fn clearance_is_the_agent_radius_from_the_wall_footprint() {
        let g = NavGrid::from_scene(&room(), &NavGridConfig::default()).unwrap();
        assert_eq!((g.width(), g.height()), (40, 40));
        // Cell centres at x = 0.775 (0.225 from the wall face at 1.0) are free;
        // x = 0.825 is 0.175 < 0.18 from it and blocked.
        assert!(g.is_navigable_at(0.775, 0.5));
        assert!(!g.is_navigable_at(0.825, 0.5));
        assert!(!g.is_navigable_at(1.05, 0.5));
        assert!(g.is_navigable_at(1.325, 0.5));
        assert!(!g.is_navigable_at(1.275, 0.5));
        // The rug (5 cm high) does not block.
        assert!(g.is_navigable_at(0.4, 0.4));
        // Past the wall's end (y ≥ 1.5 + 0.18) both sides connect: one component.
        assert_eq!(g.component_sizes().len(), 1);
    }

    #[test]
    fn a_full_wall_splits_the_floor_into_two_components() {
        let meta = SceneMeta { name: "split".into(), seed: None, generator: "test".into() };
        let mut b = SceneBuilder::new(meta, [2.0, 2.0, 1.5], 0.05).unwrap();
        let floor = b.add_object(Category::Floor, None);
        b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.05), Point3::new(2.0, 2.0, 0.0));
        let wall = b.add_object(Category::Wall, None);
        b.fill_box(wall, M, Point3::new(1.0, 0.0, 0.0), Point3::new(1.1, 2.0, 1.5));
        let g = NavGrid::from_scene(&b.finish(), &NavGridConfig::default()).unwrap();
        assert_eq!(g.component_sizes().len(), 2);
        let (a, b2) = (g.cell_of(0.3, 1.0), g.cell_of(1.7, 1.0));
        assert_ne!(g.component(a.0, a.1), g.component(b2.0, b2.1));
    }

    #[test]
    fn no_floor_means_not_navigable_and_high_shelves_do_not_block() {
        let meta = SceneMeta { name: "hole".into(), seed: None, generator: "test".into() };
        let mut b = SceneBuilder::new(meta, [2.0, 2.0, 2.0], 0.05).unwrap();
        let floor = b.add_object(Category::Floor, None);
        b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.05), Point3::new(1.0, 2.0, 0.0));
        let shelf = b.add_object(Category::Shelving, None);
        // Above the agent's 0.88 m height: does not block.
        b.fill_box(shelf, M, Point3::new(0.3, 0.3, 1.2), Point3::new(0.7, 0.7, 1.3));
        let g = NavGrid::from_scene(&b.finish(), &NavGridConfig::default()).unwrap();
        assert!(g.is_navigable_at(0.5, 0.5));
        assert!(!g.is_navigable_at(1.5, 1.0));
    }

    #[test]
    fn resampling_and_nearest_navigable() {
        let g = NavGrid::from_scene(
            &room(),
            &NavGridConfig { cell_size_m: Some(0.1), ..Default::default() },
        )
        .unwrap();
        assert_eq!((g.width(), g.height()), (20, 20));
        assert!((g.cell_size_m() - 0.1).abs() < 1e-12);
        let (cx, cy) = g.nearest_navigable(1.05, 0.5, 0.5).unwrap();
        let (x, _) = g.cell_center(cx, cy);
        assert!((x - 0.75).abs() < 1e-9 || (x - 1.35).abs() < 1e-9, "{x}");
        assert_eq!(g.nearest_navigable(1.05, 0.5, 0.1), None);
    }

    #[test]
    fn bad_masks_are_rejected() {
        assert!(NavGrid::from_mask([0.0, 0.0], 0.05, 2, 2, vec![true; 3]).is_err());
        assert!(NavGrid::from_mask([0.0, 0.0], 0.0, 2, 2, vec![true; 4]).is_err());
    }
}
