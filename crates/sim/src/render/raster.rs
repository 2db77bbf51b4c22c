//! The rasteriser: chunked quads, per-view culling, and a z-buffer that samples pixel centres.
//!
//! Every quad is tested against the ray through each pixel centre with *homogeneous* edge
//! functions: for a quad edge from `Pa` to `Pb` (camera frame, camera at the origin) the ray
//! direction `d = ((u − cx)/f, (v − cy)/f, 1)` is inside the edge when `d · (Pb × Pa) > 0`. That is
//! a linear function of the pixel position, it needs no near-plane clipping (quads that reach
//! behind the camera, like the floor under it, are handled exactly), and for a front-facing quad
//! all four tests pass only when the ray meets the quad *in front of* the camera. Depth comes from
//! the quad's plane: `1/z` is affine in the pixel position.
//!
//! Ties (a pixel centre exactly on an edge) follow a top-left rule on the edge function's
//! coefficients, so two quads sharing an edge never both claim, nor both miss, that pixel.

use rememnav_geometry::Camera;

use crate::mesh::{FaceDir, Quad, greedy_mesh_chunked};
use crate::scene::VoxelGrid;

/// Side of the cubic chunks the quads are cut into, in voxels (1.6 m at 5 cm).
pub(crate) const CHUNK_CELLS: u32 = 32;

/// Id stored in the quad buffer for pixels that hit nothing.
pub(crate) const NO_QUAD: u32 = u32::MAX;

/// The quad buffer stores `index | axis << AXIS_SHIFT` (axis of the quad's normal), so that the
/// shader can find the in-plane coordinates of a hit without looking the quad up.
pub(crate) const AXIS_SHIFT: u32 = 30;

/// Mask of the quad index in the quad buffer.
pub(crate) const INDEX_MASK: u32 = (1 << AXIS_SHIFT) - 1;

/// Quads of one chunk facing one way: culled together.
#[derive(Debug, Clone)]
struct Group {
    dir: FaceDir,
    /// Smallest and largest plane coordinate of the group's quads.
    plane_range: [i32; 2],
    /// Box of the group's quads, grid corners.
    lo: [i32; 3],
    hi: [i32; 3],
    /// Range in [`ChunkedMesh::quads`].
    start: usize,
    end: usize,
}

/// The scene's quads cut into chunks and grouped by chunk and direction.
#[derive(Debug, Clone)]
pub(crate) struct ChunkedMesh {
    quads: Vec<Quad>,
    groups: Vec<Group>,
}

impl ChunkedMesh {
    pub(crate) fn new(grid: &VoxelGrid) -> Self {
        let mut quads = greedy_mesh_chunked(grid, CHUNK_CELLS);
        // Indices must fit under the axis bits (a billion quads is far beyond any house).
        quads.truncate(INDEX_MASK as usize);
        let chunk = CHUNK_CELLS as i32;
        let chunk_of = |q: &Quad| -> [i32; 3] {
            let p = q.point(q.min[0], q.min[1]);
            let mut c = p.map(|x| x.div_euclid(chunk));
            c[q.dir.axis()] = q.layer().div_euclid(chunk);
            c
        };
        quads.sort_by_key(|q| {
            let [cx, cy, cz] = chunk_of(q);
            (cz, cy, cx, q.dir.index(), q.plane, q.min, q.max)
        });
        let mut groups: Vec<Group> = Vec::new();
        let mut current: Option<([i32; 3], FaceDir)> = None;
        for (i, q) in quads.iter().enumerate() {
            let key = (chunk_of(q), q.dir);
            let lo = q.point(q.min[0], q.min[1]);
            let hi = q.point(q.max[0], q.max[1]);
            if current != Some(key) {
                current = Some(key);
                groups.push(Group {
                    dir: q.dir,
                    plane_range: [q.plane, q.plane],
                    lo,
                    hi,
                    start: i,
                    end: i + 1,
                });
            } else if let Some(g) = groups.last_mut() {
                g.end = i + 1;
                g.plane_range = [g.plane_range[0].min(q.plane), g.plane_range[1].max(q.plane)];
                for a in 0..3 {
                    g.lo[a] = g.lo[a].min(lo[a]);
                    g.hi[a] = g.hi[a].max(hi[a]);
                }
            }
        }
        Self { quads, groups }
    }

    pub(crate) fn quads(&self) -> &[Quad] {
        &self.quads
    }
}

/// A camera expressed in the grid frame (grid-corner units), ready for rasterising.
#[derive(Debug, Clone)]
pub(crate) struct View {
    pub(crate) width: usize,
    pub(crate) height: usize,
    /// Focal length in pixels.
    pub(crate) f: f64,
    pub(crate) cx: f64,
    pub(crate) cy: f64,
    /// Camera centre in grid-corner units: `(p − origin) / s`.
    pub(crate) cam: [f64; 3],
    /// `camera_from_world` rotation, row-major (`r_cw[r][c]`).
    pub(crate) r_cw: [[f64; 3]; 3],
    /// Voxel size, metres.
    pub(crate) voxel_size_m: f64,
    /// Frustum planes through the camera centre in the grid frame (inside ≥ 0): left, right,
    /// top, bottom, front.
    planes: [[f64; 3]; 5],
}

impl View {
    pub(crate) fn new(camera: &Camera, grid: &VoxelGrid) -> Self {
        let k = camera.intrinsics();
        let iso = camera.world_from_camera();
        let r = iso.rotation.to_rotation_matrix();
        let m = r.matrix();
        let s = grid.voxel_size_m();
        let o = grid.origin();
        let t = iso.translation.vector;
        let cam = [(t.x - o.x) / s, (t.y - o.y) / s, (t.z - o.z) / s];
        // r_cw = transpose of world_from_camera's rotation.
        let r_cw = [
            [m[(0, 0)], m[(1, 0)], m[(2, 0)]],
            [m[(0, 1)], m[(1, 1)], m[(2, 1)]],
            [m[(0, 2)], m[(1, 2)], m[(2, 2)]],
        ];
        let (f, cx, cy) = (k.fx(), k.cx(), k.cy());
        let (w, h) = (f64::from(k.width()), f64::from(k.height()));
        let planes_cam =
            [[f, 0.0, cx], [-f, 0.0, w - cx], [0.0, f, cy], [0.0, -f, h - cy], [0.0, 0.0, 1.0]];
        // World (= grid) normal of a camera-frame normal: r_wc · n = r_cwᵀ · n.
        let planes = planes_cam
            .map(|n| [0, 1, 2].map(|a| r_cw[0][a] * n[0] + r_cw[1][a] * n[1] + r_cw[2][a] * n[2]));
        Self {
            width: k.width() as usize,
            height: k.height() as usize,
            f,
            cx,
            cy,
            cam,
            r_cw,
            voxel_size_m: s,
            planes,
        }
    }

    /// A grid-frame point in the camera frame (grid units).
    fn to_camera(&self, p: [i32; 3]) -> [f64; 3] {
        let d = [
            f64::from(p[0]) - self.cam[0],
            f64::from(p[1]) - self.cam[1],
            f64::from(p[2]) - self.cam[2],
        ];
        self.r_cw.map(|row| row[0] * d[0] + row[1] * d[1] + row[2] * d[2])
    }

    /// Whether a box of grid corners is entirely outside one frustum plane.
    fn box_outside(&self, lo: [i32; 3], hi: [i32; 3]) -> bool {
        self.planes.iter().any(|n| {
            let mut dot = 0.0;
            for a in 0..3 {
                let v = if n[a] > 0.0 { hi[a] } else { lo[a] };
                dot += n[a] * (f64::from(v) - self.cam[a]);
            }
            dot < 0.0
        })
    }

    /// Whether the camera is strictly on the outward side of the plane of `dir` at `plane`.
    fn faces(&self, dir: FaceDir, plane: i32) -> bool {
        let c = self.cam[dir.axis()] - f64::from(plane);
        if dir.is_positive() { c > FRONT_EPS } else { c < -FRONT_EPS }
    }
}

/// How far (grid units) the camera must be in front of a plane for its quads to be drawn; closer
/// planes are seen edge-on.
const FRONT_EPS: f64 = 1e-7;

/// Closest z (grid units) used to bound a quad's screen rectangle.
const Z_EPS: f64 = 1e-6;

/// An edge function `a·x + b·y + c` with `x, y` pixel-centre offsets from the principal point;
/// inside when it exceeds `thr` (0, or just below 0 for top-left edges so ties count inside).
#[derive(Debug, Clone, Copy)]
struct Edge {
    a: f32,
    b: f32,
    c: f32,
    thr: f32,
}

/// A visible quad, set up for rasterising: its screen rectangle, edge functions and `1/z` plane.
#[derive(Debug, Clone, Copy)]
pub(crate) struct QuadSetup {
    /// Quad code written to the quad buffer (index and axis, see [`AXIS_SHIFT`]).
    id: u32,
    /// Inclusive pixel ranges: columns `c0..=c1`, rows `r0..=r1`.
    c0: i32,
    c1: i32,
    r0: usize,
    r1: usize,
    edges: [Edge; 4],
    /// Per edge: −1/a, to estimate where the edge crosses a row (x = −(b·y + c)/a).
    neg_inv_a: [f32; 4],
    /// `1/z = aw·x + bw·y + cw` (x, y pixel-centre offsets from the principal point).
    aw: f32,
    bw: f32,
    cw: f32,
}

/// Culls `mesh` against `view` and sets up every quad that may cover a pixel, in mesh order
/// (the order decides ties of equal depth, so it must not depend on anything else).
pub(crate) fn visible_quads(mesh: &ChunkedMesh, view: &View) -> Vec<QuadSetup> {
    let mut out = Vec::new();
    for g in &mesh.groups {
        // Back faces: the camera must be in front of at least the most favourable plane.
        let best = if g.dir.is_positive() { g.plane_range[0] } else { g.plane_range[1] };
        if !view.faces(g.dir, best) || view.box_outside(g.lo, g.hi) {
            continue;
        }
        for (i, q) in mesh.quads[g.start..g.end].iter().enumerate() {
            if view.faces(q.dir, q.plane) {
                let code = (g.start + i) as u32 | (q.dir.axis() as u32) << AXIS_SHIFT;
                out.extend(setup_quad(q, code, view));
            }
        }
    }
    out
}

/// Rasterises rows `rows` of the view: `inv_depth` (1/z in 1/m, 0 = nothing) and `quad_ids`
/// (quad codes, [`NO_QUAD`] = nothing) hold exactly those rows (`rows.len() × width` entries)
/// and must be cleared by the caller.
///
/// Rendering the image a band of rows at a time keeps the band's buffers in cache while every
/// quad crossing it is drawn; a pixel's result does not depend on how the rows are banded.
pub(crate) fn rasterise_rows(
    quads: &[QuadSetup],
    view: &View,
    rows: std::ops::Range<usize>,
    inv_depth: &mut [f32],
    quad_ids: &mut [u32],
) {
    for q in quads {
        let (r0, r1) = (q.r0.max(rows.start), q.r1.min(rows.end.saturating_sub(1)));
        if r0 <= r1 {
            draw_rows(q, view, r0, r1, rows.start, inv_depth, quad_ids);
        }
    }
}

/// Rasterises every visible quad of `mesh` into `inv_depth` and `quad_ids` (see
/// [`rasterise_rows`]), all rows at once. Both buffers have `width × height` entries and must be
/// cleared by the caller.
#[cfg(test)]
pub(crate) fn rasterise(
    mesh: &ChunkedMesh,
    view: &View,
    inv_depth: &mut [f32],
    quad_ids: &mut [u32],
) {
    let quads = visible_quads(mesh, view);
    rasterise_rows(&quads, view, 0..view.height, inv_depth, quad_ids);
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Screen rectangle (inclusive pixel index ranges) of a convex polygon in the camera frame,
/// clipped to `z ≥ Z_EPS`, or `None` when it is behind the camera or off-screen.
fn screen_rect(p: &[[f64; 3]; 4], view: &View) -> Option<[usize; 4]> {
    let (mut umin, mut umax, mut vmin, mut vmax) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    let mut add = |q: [f64; 3]| {
        let u = view.cx + view.f * q[0] / q[2];
        let v = view.cy + view.f * q[1] / q[2];
        umin = umin.min(u);
        umax = umax.max(u);
        vmin = vmin.min(v);
        vmax = vmax.max(v);
    };
    for e in 0..4 {
        let a = p[e];
        let b = p[(e + 1) % 4];
        let (ina, inb) = (a[2] >= Z_EPS, b[2] >= Z_EPS);
        if ina {
            add(a);
        }
        if ina != inb {
            let t = (Z_EPS - a[2]) / (b[2] - a[2]);
            add([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), Z_EPS]);
        }
    }
    if !(umin <= umax && vmin <= vmax) {
        return None;
    }
    // Pixel i has its centre at i + 0.5; one pixel of margin, the edge tests decide.
    let (w, h) = (view.width as f64, view.height as f64);
    let c0 = (umin - 1.5).ceil().max(0.0);
    let c1 = (umax + 0.5).floor().min(w - 1.0);
    let r0 = (vmin - 1.5).ceil().max(0.0);
    let r1 = (vmax + 0.5).floor().min(h - 1.0);
    (c0 <= c1 && r0 <= r1).then_some([c0 as usize, c1 as usize, r0 as usize, r1 as usize])
}

/// The set-up of one quad, or `None` when it covers no pixel centre of the view.
fn setup_quad(q: &Quad, id: u32, view: &View) -> Option<QuadSetup> {
    let p = q.corners().map(|c| view.to_camera(c));
    // Entirely outside one frustum plane (camera frame, unnormalised)?
    let (f, cx, cy) = (view.f, view.cx, view.cy);
    let (w, h) = (view.width as f64, view.height as f64);
    let outside = |n: [f64; 3]| p.iter().all(|c| n[0] * c[0] + n[1] * c[1] + n[2] * c[2] < 0.0);
    if outside([0.0, 0.0, 1.0])
        || outside([f, 0.0, cx])
        || outside([-f, 0.0, w - cx])
        || outside([0.0, f, cy])
        || outside([0.0, -f, h - cy])
    {
        return None;
    }
    let [c0, c1, r0, r1] = screen_rect(&p, view)?;
    // Edge functions: d · (Pb × Pa) with d = (x/f, y/f, 1), scaled by f and normalised.
    let mut edges = [Edge { a: 0.0, b: 0.0, c: 0.0, thr: 0.0 }; 4];
    for (e, edge) in edges.iter_mut().enumerate() {
        let m = cross(p[(e + 1) % 4], p[e]);
        let (a, b, c) = (m[0], m[1], m[2] * f);
        let scale = a.abs().max(b.abs()).max(c.abs());
        if !(scale > 0.0 && scale.is_finite()) {
            return None;
        }
        let (a, b, c) = ((a / scale) as f32, (b / scale) as f32, (c / scale) as f32);
        let top_left = a > 0.0 || (a == 0.0 && b > 0.0);
        *edge = Edge { a, b, c, thr: if top_left { -f32::from_bits(1) } else { 0.0 } };
    }
    // 1/z from the plane n·X = c (camera frame, metres), n the outward normal: c < 0 in front.
    let axis = q.dir.axis();
    let sign = if q.dir.is_positive() { 1.0 } else { -1.0 };
    let n = [sign * view.r_cw[0][axis], sign * view.r_cw[1][axis], sign * view.r_cw[2][axis]];
    let c_m = sign * (f64::from(q.plane) - view.cam[axis]) * view.voxel_size_m;
    if c_m >= 0.0 {
        return None;
    }
    let aw = (n[0] / (f * c_m)) as f32;
    let bw = (n[1] / (f * c_m)) as f32;
    let cw = (n[2] / c_m) as f32;
    if !(aw.is_finite() && bw.is_finite() && cw.is_finite()) {
        return None;
    }
    let neg_inv_a = edges.map(|e| if e.a == 0.0 { 0.0 } else { -1.0 / e.a });
    Some(QuadSetup { id, c0: c0 as i32, c1: c1 as i32, r0, r1, edges, neg_inv_a, aw, bw, cw })
}

/// Draws rows `r0..=r1` of a set-up quad into buffers whose first row is `first_row`.
fn draw_rows(
    q: &QuadSetup,
    view: &View,
    r0: usize,
    r1: usize,
    first_row: usize,
    inv_depth: &mut [f32],
    quad_ids: &mut [u32],
) {
    let width = view.width;
    let (cxf, cyf) = (view.cx as f32, view.cy as f32);
    let (c0i, c1i) = (q.c0, q.c1);
    let x_of = |col: i32| col as f32 + 0.5 - cxf;
    for row in r0..=r1 {
        let y = row as f32 + 0.5 - cyf;
        // The columns where each edge passes form an interval (the edge function, even rounded,
        // is monotonic along the row): estimate its end from the crossing x = −(b·y + c)/a, then
        // correct the estimate with exact tests. The span is the intersection.
        let (mut lo, mut hi) = (c0i, c1i);
        for (e, &nia) in q.edges.iter().zip(&q.neg_inv_a) {
            let rc = e.b * y + e.c;
            let passes = |col: i32| e.a * x_of(col) + rc > e.thr;
            let est = rc * nia + cxf - 0.5;
            // Clamped first (NaN and huge estimates land on the range ends).
            let guess = est.clamp(lo as f32 - 1.0, hi as f32 + 1.0);
            if e.a > 0.0 {
                // Passing columns are [k, ∞).
                let mut k = round_i32(guess).clamp(lo, hi + 1);
                while k > lo && passes(k - 1) {
                    k -= 1;
                }
                while k <= hi && !passes(k) {
                    k += 1;
                }
                lo = k;
            } else if e.a < 0.0 {
                // Passing columns are (−∞, k].
                let mut k = round_i32(guess).clamp(lo - 1, hi);
                while k < hi && passes(k + 1) {
                    k += 1;
                }
                while k >= lo && !passes(k) {
                    k -= 1;
                }
                hi = k;
            } else if !passes(lo) {
                hi = lo - 1;
            }
            if lo > hi {
                break;
            }
        }
        if lo > hi {
            continue;
        }
        let (lo, hi) = (lo as usize, hi as usize);
        let row_w = q.bw * y + q.cw;
        let base = (row - first_row) * width;
        depth_span(
            &mut inv_depth[base + lo..=base + hi],
            &mut quad_ids[base + lo..=base + hi],
            x_of(lo as i32),
            q.aw,
            row_w,
            q.id,
        );
    }
}

/// Rounds to the nearest integer (an estimate only; the caller corrects it).
#[inline]
fn round_i32(x: f32) -> i32 {
    // `as` saturates and maps NaN to 0; callers clamp `x` to a small range first.
    (x + 0.5) as i32
}

/// The z-buffer inner loop over one row span: keeps `(1/z, id)` where `1/z = aw·x + row_w` is
/// nearer (larger) than what is stored. `x0` is the first pixel's centre offset; written with
/// masks on fixed-size chunks so that it compiles to SIMD.
#[inline]
fn depth_span(zs: &mut [f32], ids: &mut [u32], x0: f32, aw: f32, row_w: f32, id: u32) {
    const LANES: usize = 8;
    let n = zs.len().min(ids.len());
    let (zs, ids) = (&mut zs[..n], &mut ids[..n]);
    let lane = |i: usize| i as u32 as f32;
    let step = |z: &mut f32, q: &mut u32, x: f32| {
        let wv = aw * x + row_w;
        let m = if wv > *z { u32::MAX } else { 0 };
        *z = f32::from_bits((wv.to_bits() & m) | (z.to_bits() & !m));
        *q = (id & m) | (*q & !m);
    };
    let mut zc = zs.chunks_exact_mut(LANES);
    let mut qc = ids.chunks_exact_mut(LANES);
    let mut start = x0;
    for (cz, cq) in (&mut zc).zip(&mut qc) {
        for l in 0..LANES {
            step(&mut cz[l], &mut cq[l], start + lane(l));
        }
        start += LANES as f32;
    }
    for (l, (z, q)) in zc.into_remainder().iter_mut().zip(qc.into_remainder()).enumerate() {
        step(z, q, start + lane(l));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rememnav_geometry::{CameraIntrinsics, Isometry3, Point3};

    /// A 1 m grid with the given voxels set to the given palette values.
    fn grid(voxels: &[([i64; 3], u16)]) -> VoxelGrid {
        let mut g = VoxelGrid::new(1.0, Point3::origin(), [6, 6, 6]).unwrap();
        for &([i, j, k], c) in voxels {
            g.set(i, j, k, c);
        }
        g
    }

    /// Rasterises `g` from `camera`; returns (1/z, quad index) per pixel.
    fn draw(g: &VoxelGrid, camera: &Camera) -> (Vec<f32>, Vec<u32>) {
        let mesh = ChunkedMesh::new(g);
        let view = View::new(camera, g);
        let n = camera.intrinsics().pixel_count();
        let (mut z, mut ids) = (vec![0.0; n], vec![NO_QUAD; n]);
        rasterise(&mesh, &view, &mut z, &mut ids);
        (z, ids)
    }

    fn covered(ids: &[u32]) -> Vec<bool> {
        ids.iter().map(|&i| i != NO_QUAD).collect()
    }

    /// Camera at `eye` with the identity rotation: optical axes = world axes (+Z forward, +X
    /// right, +Y down).
    fn axis_camera(k: CameraIntrinsics, eye: [f64; 3]) -> Camera {
        Camera::new(k, Isometry3::translation(eye[0], eye[1], eye[2]))
    }

    #[test]
    fn adjacent_faces_split_pixels_on_their_shared_edge_exactly_once() {
        // Two voxels side by side along X above a camera looking up +Z: their −Z faces meet at
        // x = 2, which projects through the centres of the middle pixel column.
        let k = CameraIntrinsics::new(9, 9, 2.0 * 1.125f64.atan()).unwrap();
        let camera = axis_camera(k, [2.0, 1.5, 0.0]);
        let both = grid(&[([1, 1, 2], 1), ([2, 1, 2], 2)]);
        let left = grid(&[([1, 1, 2], 1)]);
        let right = grid(&[([2, 1, 2], 2)]);
        let (_, ids) = draw(&both, &camera);
        let (_, l) = draw(&left, &camera);
        let (_, r) = draw(&right, &camera);
        let (cb, cl, cr) = (covered(&ids), covered(&l), covered(&r));
        let count = |c: &[bool]| c.iter().filter(|&&x| x).count();
        assert!(count(&cl) > 0 && count(&cr) > 0);
        for i in 0..cb.len() {
            assert!(!(cl[i] && cr[i]), "pixel {i} claimed by both faces");
            assert_eq!(cb[i], cl[i] || cr[i], "pixel {i}");
        }
        // Top-left rule: the centre column (on the shared edge) belongs to the right face.
        let centre_col: Vec<usize> = (0..9).map(|row| row * 9 + 4).filter(|&i| cb[i]).collect();
        assert!(!centre_col.is_empty());
        assert!(centre_col.iter().all(|&i| cr[i] && !cl[i]));
        // 2 m away: covered pixels see z = 2 exactly (to f32 rounding).
        let (z, _) = draw(&both, &camera);
        for (i, &w) in z.iter().enumerate() {
            if cb[i] {
                assert!((1.0 / w - 2.0).abs() < 1e-6, "{w}");
            }
        }
        // The merged face of two equal voxels covers the same pixels.
        let merged = grid(&[([1, 1, 2], 1), ([2, 1, 2], 1)]);
        let (_, m) = draw(&merged, &camera);
        assert_eq!(covered(&m), cb);
    }

    #[test]
    fn back_faces_and_quads_behind_the_camera_are_not_drawn() {
        let k = CameraIntrinsics::new(16, 12, 1.2).unwrap();
        let g = grid(&[([2, 2, 4], 1)]);
        // In front (above, looking up +Z): drawn; only the −Z face is seen.
        let (_, ids) = draw(&g, &axis_camera(k, [2.5, 2.5, 1.0]));
        let mesh = ChunkedMesh::new(&g);
        let drawn: Vec<u32> = ids.iter().copied().filter(|&i| i != NO_QUAD).collect();
        assert!(!drawn.is_empty());
        assert!(
            drawn.iter().all(|&i| mesh.quads()[(i & INDEX_MASK) as usize].dir == FaceDir::NegZ)
        );
        // Behind the camera (camera above the voxel, still looking up): nothing.
        let (_, ids) = draw(&g, &axis_camera(k, [2.5, 2.5, 5.5]));
        assert!(ids.iter().all(|&i| i == NO_QUAD));
    }

    #[test]
    fn a_floor_reaching_behind_the_camera_is_drawn_below_the_horizon_with_exact_depth() {
        // A 6 m × 6 m floor slab (top at z = 1); camera 1 m above it at its middle, looking along
        // +Y (optical +Z = world +Y, optical +Y = world −Z).
        let mut g = VoxelGrid::new(1.0, Point3::origin(), [6, 6, 6]).unwrap();
        for j in 0..6 {
            for i in 0..6 {
                g.set(i, j, 0, 1);
            }
        }
        let k = CameraIntrinsics::new(20, 16, 1.5).unwrap();
        let rotation = rememnav_geometry::math::UnitQuaternion::from_rotation_matrix(
            &rememnav_geometry::math::Rotation3::from_matrix_unchecked(
                rememnav_geometry::math::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0),
            ),
        );
        let iso = Isometry3::from_parts(
            rememnav_geometry::math::Translation3::new(3.0, 3.0, 2.0),
            rotation,
        );
        let camera = Camera::new(k, iso);
        let (z, ids) = draw(&g, &camera);
        let f = k.fx() as f32;
        for row in 0..16usize {
            for col in 0..20usize {
                let i = row * 20 + col;
                let v = row as f32 + 0.5 - 8.0;
                if v <= 0.0 {
                    assert_eq!(ids[i], NO_QUAD, "row {row} is at or above the horizon");
                    continue;
                }
                // Ray (x/f, v/f, 1) drops 1 m at z = f / v, if the floor is still there.
                let depth = f / v;
                let x = (col as f32 + 0.5 - 10.0) * depth / f;
                if depth < 2.9 && x.abs() < 2.9 {
                    assert_ne!(ids[i], NO_QUAD, "row {row} col {col}");
                    assert!(
                        (1.0 / z[i] - depth).abs() < 1e-5 * depth,
                        "row {row}: {} vs {depth}",
                        1.0 / z[i]
                    );
                }
            }
        }
    }

    #[test]
    fn a_one_pixel_image_sees_what_its_centre_ray_sees() {
        let k = CameraIntrinsics::new(1, 1, 0.5).unwrap();
        let g = grid(&[([2, 2, 4], 1)]);
        let (z, ids) = draw(&g, &axis_camera(k, [2.5, 2.5, 1.0]));
        assert_ne!(ids[0], NO_QUAD);
        assert!((1.0 / z[0] - 3.0).abs() < 1e-6);
        let (_, ids) = draw(&g, &axis_camera(k, [3.5, 2.5, 1.0]));
        assert_eq!(ids[0], NO_QUAD);
    }
}
