//! Greedy meshing: the exposed faces of a [`VoxelGrid`] merged into axis-aligned rectangles.
//!
//! A voxel face is *exposed* when the voxel is occupied and its neighbour across the face is
//! empty or outside the grid (faces on the grid boundary are emitted). Faces between two occupied
//! voxels are never emitted, whatever their surfaces.
//!
//! For every axis, direction and slice the exposed faces form a 2-D mask of palette indices;
//! [`greedy_mesh`] covers each mask with maximal rectangles of one palette index, scanning rows
//! and growing each rectangle first along `u` and then along `v`. Two faces merge only when they
//! are coplanar, adjacent, face the same way and carry the same palette index (so the same
//! instance and material); per-voxel colour variation is therefore not stored in the mesh, the
//! renderer computes it from the hit point's voxel coordinates.
//!
//! [`greedy_mesh_chunked`] does the same but never lets a rectangle cross a multiple of the chunk
//! size along its in-plane axes, so that every quad lies in one cubic chunk of the grid (the
//! renderer culls whole chunks at a time). The union of the quads is the same surface either way.
//!
//! Coordinates are *grid-corner* integers: corner `(i, j, k)` is the world point
//! `origin + (i, j, k)·s` (see [`VoxelGrid`]).

use crate::scene::VoxelGrid;

/// The outward normal of a voxel face: an axis and a sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FaceDir {
    /// Normal along world +X.
    PosX,
    /// Normal along world −X.
    NegX,
    /// Normal along world +Y.
    PosY,
    /// Normal along world −Y.
    NegY,
    /// Normal along world +Z (tops of things, the floor).
    PosZ,
    /// Normal along world −Z (undersides, the ceiling).
    NegZ,
}

impl FaceDir {
    /// All six directions, in [`index`](Self::index) order.
    pub const ALL: [FaceDir; 6] =
        [FaceDir::PosX, FaceDir::NegX, FaceDir::PosY, FaceDir::NegY, FaceDir::PosZ, FaceDir::NegZ];

    /// Position in [`FaceDir::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The axis of the normal: 0 = X, 1 = Y, 2 = Z.
    pub const fn axis(self) -> usize {
        self.index() / 2
    }

    /// Whether the normal points along the positive axis.
    pub const fn is_positive(self) -> bool {
        self.index().is_multiple_of(2)
    }

    /// The direction with this axis and sign.
    pub const fn from_axis(axis: usize, positive: bool) -> FaceDir {
        match (axis, positive) {
            (0, true) => FaceDir::PosX,
            (0, false) => FaceDir::NegX,
            (1, true) => FaceDir::PosY,
            (1, false) => FaceDir::NegY,
            (_, true) => FaceDir::PosZ,
            (_, false) => FaceDir::NegZ,
        }
    }

    /// The outward unit normal as integers.
    pub const fn normal(self) -> [i32; 3] {
        let mut n = [0; 3];
        n[self.axis()] = if self.is_positive() { 1 } else { -1 };
        n
    }

    /// The two in-plane axes `(u, v)` of a face with this normal: `u = (axis + 1) % 3`,
    /// `v = (axis + 2) % 3`, so that `û × v̂` is the positive axis.
    pub const fn plane_axes(self) -> (usize, usize) {
        let a = self.axis();
        ((a + 1) % 3, (a + 2) % 3)
    }
}

/// A rectangle of merged voxel faces, in grid-corner coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Quad {
    /// The outward normal.
    pub dir: FaceDir,
    /// The coordinate of the face plane along the normal's axis (grid corners): `l + 1` for a
    /// positive face of voxel layer `l`, `l` for a negative one.
    pub plane: i32,
    /// Minimum corner along the in-plane axes `(u, v)` of [`FaceDir::plane_axes`].
    pub min: [i32; 2],
    /// Maximum corner (exclusive voxel index, i.e. the far corner) along `(u, v)`.
    pub max: [i32; 2],
    /// The palette index of the voxels behind the faces (never 0).
    pub cell: u16,
}

impl Quad {
    /// The voxel layer (index along the normal's axis) of the occupied voxels behind the quad.
    pub const fn layer(&self) -> i32 {
        if self.dir.is_positive() { self.plane - 1 } else { self.plane }
    }

    /// The number of voxel faces merged into this quad.
    pub fn face_count(&self) -> u64 {
        let du = u64::try_from(self.max[0] - self.min[0]).unwrap_or(0);
        let dv = u64::try_from(self.max[1] - self.min[1]).unwrap_or(0);
        du * dv
    }

    /// A grid-corner point of the quad's plane with in-plane coordinates `(u, v)`.
    pub fn point(&self, u: i32, v: i32) -> [i32; 3] {
        let (ua, va) = self.dir.plane_axes();
        let mut p = [0; 3];
        p[self.dir.axis()] = self.plane;
        p[ua] = u;
        p[va] = v;
        p
    }

    /// The four corners, counter-clockwise seen from outside (around the outward normal).
    pub fn corners(&self) -> [[i32; 3]; 4] {
        let [u0, v0] = self.min;
        let [u1, v1] = self.max;
        let ccw = [self.point(u0, v0), self.point(u1, v0), self.point(u1, v1), self.point(u0, v1)];
        if self.dir.is_positive() { ccw } else { [ccw[0], ccw[3], ccw[2], ccw[1]] }
    }
}

/// Counts the exposed voxel faces per direction (indexed by [`FaceDir::index`]), without merging.
pub fn exposed_face_counts(grid: &VoxelGrid) -> [u64; 6] {
    let mut counts = [0u64; 6];
    let [nx, ny, nz] = grid.dims().map(i64::from);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if !grid.is_occupied(i, j, k) {
                    continue;
                }
                for dir in FaceDir::ALL {
                    let [a, b, c] = dir.normal().map(i64::from);
                    if !grid.is_occupied(i + a, j + b, k + c) {
                        counts[dir.index()] += 1;
                    }
                }
            }
        }
    }
    counts
}

/// The exposed faces of `grid` merged into maximal rectangles (no chunk limit), in a fixed order:
/// by direction, then slice, then row.
pub fn greedy_mesh(grid: &VoxelGrid) -> Vec<Quad> {
    mesh_with_limit(grid, u32::MAX)
}

/// As [`greedy_mesh`], but no quad crosses a multiple of `chunk_cells` along its in-plane axes,
/// so each quad lies in one `chunk_cells³` chunk of the grid. A `chunk_cells` of 0 means no limit.
pub fn greedy_mesh_chunked(grid: &VoxelGrid, chunk_cells: u32) -> Vec<Quad> {
    mesh_with_limit(grid, if chunk_cells == 0 { u32::MAX } else { chunk_cells })
}

fn mesh_with_limit(grid: &VoxelGrid, chunk: u32) -> Vec<Quad> {
    let dims = grid.dims().map(|d| d as usize);
    let strides = [1, dims[0], dims[0] * dims[1]];
    let cells = grid.cells();
    let chunk = chunk as usize;
    let mut quads = Vec::new();
    let mut mask = Vec::new();
    for dir in FaceDir::ALL {
        let axis = dir.axis();
        let (ua, va) = dir.plane_axes();
        let (nu, nv, nd) = (dims[ua], dims[va], dims[axis]);
        let (su, sv, sd) = (strides[ua], strides[va], strides[axis]);
        mask.clear();
        mask.resize(nu * nv, 0u16);
        for layer in 0..nd {
            // The neighbour layer across the face, if inside the grid.
            let neighbour = if dir.is_positive() {
                (layer + 1 < nd).then(|| layer + 1)
            } else {
                layer.checked_sub(1)
            };
            let mut any = false;
            for v in 0..nv {
                let row = &mut mask[v * nu..(v + 1) * nu];
                let base = layer * sd + v * sv;
                match neighbour {
                    Some(n) => {
                        let nbase = n * sd + v * sv;
                        for (u, m) in row.iter_mut().enumerate() {
                            let c = cells[base + u * su];
                            *m = if c != 0 && cells[nbase + u * su] == 0 { c } else { 0 };
                            any |= *m != 0;
                        }
                    }
                    None => {
                        for (u, m) in row.iter_mut().enumerate() {
                            *m = cells[base + u * su];
                            any |= *m != 0;
                        }
                    }
                }
            }
            if any {
                let plane = if dir.is_positive() { layer + 1 } else { layer };
                merge_mask(&mut mask, nu, nv, chunk, |min, max, cell| {
                    quads.push(Quad {
                        dir,
                        plane: plane as i32,
                        min: min.map(|c| c as i32),
                        max: max.map(|c| c as i32),
                        cell,
                    });
                });
            }
        }
    }
    quads
}

/// Covers the non-zero entries of a `nu × nv` mask (row-major, `u` fastest) with maximal
/// rectangles of equal value, clearing the mask as it goes.
fn merge_mask(
    mask: &mut [u16],
    nu: usize,
    nv: usize,
    chunk: usize,
    mut emit: impl FnMut([usize; 2], [usize; 2], u16),
) {
    for v in 0..nv {
        let v_limit = nv.min((v / chunk).saturating_add(1).saturating_mul(chunk));
        let mut u = 0;
        while u < nu {
            let c = mask[v * nu + u];
            if c == 0 {
                u += 1;
                continue;
            }
            let u_limit = nu.min((u / chunk).saturating_add(1).saturating_mul(chunk));
            let mut width = 1;
            while u + width < u_limit && mask[v * nu + u + width] == c {
                width += 1;
            }
            let mut height = 1;
            while v + height < v_limit {
                let row = &mask[(v + height) * nu + u..(v + height) * nu + u + width];
                if row.iter().any(|&m| m != c) {
                    break;
                }
                height += 1;
            }
            for r in v..v + height {
                mask[r * nu + u..r * nu + u + width].fill(0);
            }
            emit([u, v], [u + width, v + height], c);
            u += width;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rememnav_geometry::Point3;

    fn grid(dims: [u32; 3]) -> VoxelGrid {
        VoxelGrid::new(0.1, Point3::origin(), dims).unwrap()
    }

    fn total_faces(quads: &[Quad]) -> [u64; 6] {
        let mut t = [0; 6];
        for q in quads {
            t[q.dir.index()] += q.face_count();
        }
        t
    }

    #[test]
    fn a_single_voxel_gives_six_unit_quads() {
        let mut g = grid([3, 3, 3]);
        g.set(1, 1, 1, 1);
        let quads = greedy_mesh(&g);
        assert_eq!(quads.len(), 6);
        for q in &quads {
            assert_eq!(q.face_count(), 1);
            assert_eq!(q.layer(), 1);
            assert_eq!(q.cell, 1);
        }
        let px = quads.iter().find(|q| q.dir == FaceDir::PosX).unwrap();
        assert_eq!(px.plane, 2);
        let nx = quads.iter().find(|q| q.dir == FaceDir::NegX).unwrap();
        assert_eq!(nx.plane, 1);
    }

    #[test]
    fn a_3x2x1_box_gives_six_merged_quads() {
        let mut g = grid([5, 5, 5]);
        for i in 1..4 {
            for j in 1..3 {
                g.set(i, j, 2, 7);
            }
        }
        let quads = greedy_mesh(&g);
        assert_eq!(quads.len(), 6, "{quads:?}");
        assert_eq!(total_faces(&quads), [2, 2, 3, 3, 6, 6]);
        assert_eq!(total_faces(&quads), exposed_face_counts(&g));
        let top = quads.iter().find(|q| q.dir == FaceDir::PosZ).unwrap();
        // Z faces have u = X, v = Y.
        assert_eq!((top.plane, top.min, top.max), (3, [1, 1], [4, 3]));
    }

    #[test]
    fn touching_voxels_of_different_surfaces_do_not_merge_and_hide_their_shared_face() {
        let mut g = grid([4, 3, 3]);
        g.set(1, 1, 1, 1);
        g.set(2, 1, 1, 2);
        let quads = greedy_mesh(&g);
        // 5 faces each, none merged (different palette entries), the shared face not emitted.
        assert_eq!(quads.len(), 10);
        assert_eq!(total_faces(&quads), [1, 1, 2, 2, 2, 2]);
        assert!(!quads.iter().any(|q| q.dir == FaceDir::PosX && q.plane == 2));
        assert!(!quads.iter().any(|q| q.dir == FaceDir::NegX && q.plane == 2));
        // The same surface on both merges them.
        g.set(2, 1, 1, 1);
        assert_eq!(greedy_mesh(&g).len(), 6);
    }

    #[test]
    fn interior_faces_are_not_emitted() {
        let mut g = grid([5, 5, 5]);
        for k in 1..4 {
            for j in 1..4 {
                for i in 1..4 {
                    g.set(i, j, k, 3);
                }
            }
        }
        let quads = greedy_mesh(&g);
        assert_eq!(quads.len(), 6);
        assert_eq!(total_faces(&quads), [9; 6]);
    }

    #[test]
    fn faces_on_the_grid_boundary_are_emitted() {
        let mut g = grid([2, 1, 1]);
        g.set(0, 0, 0, 1);
        g.set(1, 0, 0, 1);
        let quads = greedy_mesh(&g);
        assert_eq!(quads.len(), 6);
        assert_eq!(total_faces(&quads), [1, 1, 2, 2, 2, 2]);
        let nx = quads.iter().find(|q| q.dir == FaceDir::NegX).unwrap();
        assert_eq!(nx.plane, 0);
    }

    #[test]
    fn chunked_quads_stay_in_one_chunk_and_cover_the_same_faces() {
        let mut g = grid([20, 9, 3]);
        for j in 0..9 {
            for i in 0..20 {
                g.set(i, j, 0, 1);
            }
        }
        g.set(5, 5, 1, 2);
        let whole = greedy_mesh(&g);
        let chunked = greedy_mesh_chunked(&g, 8);
        assert!(chunked.len() > whole.len());
        assert_eq!(total_faces(&whole), total_faces(&chunked));
        assert_eq!(total_faces(&whole), exposed_face_counts(&g));
        for q in &chunked {
            assert_eq!(q.min[0] / 8, (q.max[0] - 1) / 8, "{q:?}");
            assert_eq!(q.min[1] / 8, (q.max[1] - 1) / 8, "{q:?}");
        }
    }

    #[test]
    fn corners_wind_counter_clockwise_around_the_outward_normal() {
        for dir in FaceDir::ALL {
            let q = Quad { dir, plane: 1, min: [0, 0], max: [2, 3], cell: 1 };
            let c = q.corners().map(|p| p.map(i64::from));
            let e1 = [c[1][0] - c[0][0], c[1][1] - c[0][1], c[1][2] - c[0][2]];
            let e2 = [c[2][0] - c[1][0], c[2][1] - c[1][1], c[2][2] - c[1][2]];
            let cross = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            let n = dir.normal().map(i64::from);
            let dot: i64 = (0..3).map(|a| cross[a] * n[a]).sum();
            assert!(dot > 0, "{dir:?}");
        }
    }
}
