//! Geodesic distance over the navigability grid: a second-order fast marching method.
//!
//! [`DistanceField::compute`] solves the eikonal equation |∇T| = 1 on the navigable cells of a
//! [`NavGrid`] from a set of source points (ObjectNav view points), giving every reachable cell
//! its shortest-path distance to the **nearest** source — Habitat's multi-goal geodesic distance.
//!
//! * **Method.** Sethian's fast marching with second-order upwind differences where two
//!   upwind cells are known (first order otherwise), over 4-neighbour stencils, with a binary
//!   heap. Unlike 8-connected Dijkstra (up to 8% too long on diagonals) fast marching is
//!   any-angle: its error in an open room is a small fraction of a percent.
//! * **Initialisation.** Cells within [`INIT_RADIUS_CELLS`] of a source that see it along a
//!   straight navigable segment get the exact Euclidean distance to the source point, which removes
//!   the first-order error that a point source otherwise spreads through the field.
//! * **Queries.** [`DistanceField::distance_at`] interpolates bilinearly between the reachable
//!   cell centres around a point and falls back to the nearest reachable cell centre (plus the
//!   straight distance to it) within [`SNAP_RADIUS_M`]. Unreachable is `None`, never a sentinel.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rememnav_geometry::Real;

use crate::navgrid::NavGrid;

/// Cells within this many cell sizes of a source get their exact Euclidean distance.
pub const INIT_RADIUS_CELLS: Real = 2.5;

/// A query point off the navigable cells is snapped to the nearest reachable cell centre within
/// this distance (metres); further away it is unreachable.
pub const SNAP_RADIUS_M: Real = 0.25;

#[derive(Clone, Copy, PartialEq)]
struct Entry {
    t: Real,
    idx: usize,
}

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    /// A min-heap on `t`, ties broken by index for determinism.
    fn cmp(&self, other: &Self) -> Ordering {
        other.t.total_cmp(&self.t).then_with(|| other.idx.cmp(&self.idx))
    }
}

/// Geodesic distance (metres) from every navigable cell to the nearest of a set of sources.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceField {
    width: u32,
    height: u32,
    origin_xy: [Real; 2],
    cell_size_m: Real,
    /// `INFINITY` for unreachable (or non-navigable) cells.
    values: Vec<Real>,
}

impl DistanceField {
    /// The field of distances to the nearest of `sources` (world `(x, y)` points). Sources that do
    /// not lie in a navigable cell are ignored; with no usable source every cell is unreachable.
    pub fn compute(grid: &NavGrid, sources: &[(Real, Real)]) -> Self {
        let (w, h) = (grid.width() as usize, grid.height() as usize);
        let s = grid.cell_size_m();
        let mask = grid.mask();
        let mut t = vec![Real::INFINITY; w * h];
        // 0 = far, 1 = trial, 2 = known.
        let mut state = vec![0u8; w * h];
        let mut heap = BinaryHeap::new();
        let reach = INIT_RADIUS_CELLS.ceil() as i64;
        for &(sx, sy) in sources {
            let (scx, scy) = grid.cell_of(sx, sy);
            if !grid.is_navigable(scx, scy) {
                continue;
            }
            for cy in (scy - reach)..=(scy + reach) {
                for cx in (scx - reach)..=(scx + reach) {
                    let Some(idx) = grid.index(cx, cy) else { continue };
                    if !mask[idx] {
                        continue;
                    }
                    let (px, py) = grid.cell_center(cx, cy);
                    let d = (px - sx).hypot(py - sy);
                    if d <= INIT_RADIUS_CELLS * s
                        && d < t[idx]
                        && segment_is_navigable(grid, (sx, sy), (px, py))
                    {
                        t[idx] = d;
                        state[idx] = 2;
                    }
                }
            }
        }
        // Seed the narrow band around the initialised cells.
        for idx in 0..w * h {
            if state[idx] == 2 {
                for n in neighbours(idx, w, h) {
                    if mask[n] && state[n] != 2 {
                        update(n, w, h, s, &mut t, &mut state, &mut heap);
                    }
                }
            }
        }
        while let Some(Entry { t: value, idx }) = heap.pop() {
            if state[idx] == 2 || value > t[idx] {
                continue;
            }
            state[idx] = 2;
            for n in neighbours(idx, w, h) {
                if mask[n] && state[n] != 2 {
                    update(n, w, h, s, &mut t, &mut state, &mut heap);
                }
            }
        }
        Self {
            width: grid.width(),
            height: grid.height(),
            origin_xy: grid.origin_xy(),
            cell_size_m: s,
            values: t,
        }
    }

    /// The distance stored at cell `(cx, cy)`, or `None` when it is unreachable or outside.
    pub fn cell_distance(&self, cx: i64, cy: i64) -> Option<Real> {
        if cx < 0 || cy < 0 || cx >= i64::from(self.width) || cy >= i64::from(self.height) {
            return None;
        }
        let v = self.values[(cx + i64::from(self.width) * cy) as usize];
        v.is_finite().then_some(v)
    }

    /// Geodesic distance from world point `(x, y)` to the nearest source, or `None` when the point
    /// cannot reach any source (or is further than [`SNAP_RADIUS_M`] from any reachable cell).
    pub fn distance_at(&self, x: Real, y: Real) -> Option<Real> {
        let s = self.cell_size_m;
        // Bilinear interpolation between the four surrounding cell centres, when all are reachable.
        let fx = (x - self.origin_xy[0]) / s - 0.5;
        let fy = (y - self.origin_xy[1]) / s - 0.5;
        let (x0, y0) = (fx.floor() as i64, fy.floor() as i64);
        let (ax, ay) = (fx - x0 as Real, fy - y0 as Real);
        if let (Some(a), Some(b), Some(c), Some(d)) = (
            self.cell_distance(x0, y0),
            self.cell_distance(x0 + 1, y0),
            self.cell_distance(x0, y0 + 1),
            self.cell_distance(x0 + 1, y0 + 1),
        ) {
            let top = a * (1.0 - ax) + b * ax;
            let bottom = c * (1.0 - ax) + d * ax;
            return Some(top * (1.0 - ay) + bottom * ay);
        }
        // Otherwise the nearest reachable cell centre plus the straight step to it.
        let reach = (SNAP_RADIUS_M / s).ceil() as i64 + 1;
        let (cx, cy) = (
            ((x - self.origin_xy[0]) / s).floor() as i64,
            ((y - self.origin_xy[1]) / s).floor() as i64,
        );
        let mut best: Option<(Real, Real)> = None;
        for j in (cy - reach)..=(cy + reach) {
            for i in (cx - reach)..=(cx + reach) {
                let Some(v) = self.cell_distance(i, j) else { continue };
                let px = self.origin_xy[0] + (i as Real + 0.5) * s;
                let py = self.origin_xy[1] + (j as Real + 0.5) * s;
                let step = (px - x).hypot(py - y);
                if step <= SNAP_RADIUS_M && best.is_none_or(|(bs, _)| step < bs) {
                    best = Some((step, v + step));
                }
            }
        }
        best.map(|(_, v)| v)
    }

    /// The raw values, row-major (`index = cx + width·cy`), `INFINITY` where unreachable.
    pub fn values(&self) -> &[Real] {
        &self.values
    }
}

fn neighbours(idx: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (idx % w, idx / w);
    [
        (x > 0).then(|| idx - 1),
        (x + 1 < w).then(|| idx + 1),
        (y > 0).then(|| idx - w),
        (y + 1 < h).then(|| idx + w),
    ]
    .into_iter()
    .flatten()
}

/// Whether the straight segment between two points stays on navigable cells (sampled at a quarter
/// cell).
fn segment_is_navigable(grid: &NavGrid, a: (Real, Real), b: (Real, Real)) -> bool {
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let steps = (len / (grid.cell_size_m() * 0.25)).ceil().max(1.0) as u32;
    (0..=steps).all(|k| {
        let f = Real::from(k) / Real::from(steps);
        grid.is_navigable_at(a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f)
    })
}

/// The upwind term along one axis: `(coefficient, value)` of `coefficient · (T − value)²`.
fn axis_term(
    idx: usize,
    step: isize,
    in_range: impl Fn(isize) -> bool,
    t: &[Real],
    state: &[u8],
) -> Option<(Real, Real)> {
    let at = |k: isize| -> Option<Real> {
        if !in_range(k) {
            return None;
        }
        let j = (idx as isize + k * step) as usize;
        (state[j] == 2).then_some(t[j])
    };
    let (t1, dir) = match (at(-1), at(1)) {
        (Some(a), Some(b)) => {
            if a <= b {
                (a, -1)
            } else {
                (b, 1)
            }
        }
        (Some(a), None) => (a, -1),
        (None, Some(b)) => (b, 1),
        (None, None) => return None,
    };
    match at(2 * dir) {
        // Second order: (3T − 4T1 + T2) / 2h, i.e. 9/4 · (T − (4T1 − T2)/3)².
        Some(t2) if t2 <= t1 => Some((2.25, (4.0 * t1 - t2) / 3.0)),
        _ => Some((1.0, t1)),
    }
}

/// Solves Σ aₖ (T − bₖ)² = h² for the largest root that is upwind of every term used, dropping the
/// larger term when the two-axis solution is not upwind.
fn solve(terms: &mut [(Real, Real)], h: Real) -> Real {
    terms.sort_by(|p, q| p.1.total_cmp(&q.1));
    for n in (1..=terms.len()).rev() {
        let used = &terms[..n];
        let sa: Real = used.iter().map(|(a, _)| a).sum();
        let sab: Real = used.iter().map(|(a, b)| a * b).sum();
        let sabb: Real = used.iter().map(|(a, b)| a * b * b).sum();
        let disc = sab * sab - sa * (sabb - h * h);
        if disc >= 0.0 {
            let root = (sab + disc.sqrt()) / sa;
            if used.iter().all(|&(_, b)| root >= b - 1e-12) {
                return root;
            }
        }
    }
    let (a, b) = terms[0];
    b + h / a.sqrt()
}

fn update(
    idx: usize,
    w: usize,
    h: usize,
    s: Real,
    t: &mut [Real],
    state: &mut [u8],
    heap: &mut BinaryHeap<Entry>,
) {
    let (x, y) = ((idx % w) as isize, (idx / w) as isize);
    let (wi, hi) = (w as isize, h as isize);
    let known = |k: isize, along_x: bool| {
        if along_x { x + k >= 0 && x + k < wi } else { y + k >= 0 && y + k < hi }
    };
    // At most one term per axis; a fixed array keeps this hot path free of allocation.
    let mut terms = [(0.0, 0.0); 2];
    let mut n = 0;
    for term in [
        axis_term(idx, 1, |k| known(k, true), t, state),
        axis_term(idx, wi, |k| known(k, false), t, state),
    ]
    .into_iter()
    .flatten()
    {
        terms[n] = term;
        n += 1;
    }
    if n == 0 {
        return;
    }
    let value = solve(&mut terms[..n], s);
    if value < t[idx] {
        t[idx] = value;
        state[idx] = 1;
        heap.push(Entry { t: value, idx });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open_grid(w: u32, h: u32, cell: Real) -> NavGrid {
        NavGrid::from_mask([0.0, 0.0], cell, w, h, vec![true; (w * h) as usize]).unwrap()
    }

    #[test]
    fn open_room_is_within_one_percent_of_euclidean() {
        // 10 m × 10 m at 5 cm; an off-centre source.
        let g = open_grid(200, 200, 0.05);
        let src = (2.03, 3.01);
        let f = DistanceField::compute(&g, &[src]);
        let mut worst: Real = 0.0;
        for &(x, y) in
            &[(9.5, 9.5), (9.7, 3.0), (2.0, 9.8), (0.2, 0.2), (6.0, 7.7), (4.1, 3.2), (8.8, 0.4)]
        {
            let e = (x - src.0).hypot(y - src.1);
            let d = f.distance_at(x, y).unwrap();
            worst = worst.max((d - e).abs() / e);
        }
        eprintln!("open room: worst relative error {worst:.5}");
        assert!(worst < 0.01, "worst relative error {worst}");
    }

    #[test]
    fn l_shaped_corner_is_within_two_percent_of_the_analytic_path() {
        // 6 m × 6 m with the square x, y ∈ [2, 6) blocked: an L-shaped corridor.
        let cell = 0.05;
        let n = 120;
        let mask: Vec<bool> = (0..n * n)
            .map(|i| {
                let (cx, cy) = (i % n, i / n);
                let (x, y) = ((Real::from(cx) + 0.5) * cell, (Real::from(cy) + 0.5) * cell);
                !(x >= 2.0 && y >= 2.0)
            })
            .collect();
        let g = NavGrid::from_mask([0.0, 0.0], cell, n, n, mask).unwrap();
        let f = DistanceField::compute(&g, &[(5.0, 1.0)]);
        // Shortest path from (5, 1) to (1, 5) bends at the corner (2, 2):
        // √(3² + 1²) + √(1² + 3²) = 2·√10 = 6.324555.
        let analytic = 2.0 * 10f64.sqrt();
        let d = f.distance_at(1.0, 5.0).unwrap();
        eprintln!("L corner: {d:.4} vs {analytic:.4} ({:+.3}%)", 100.0 * (d - analytic) / analytic);
        assert!((d - analytic).abs() / analytic < 0.02, "{d} vs {analytic}");
        // And a point in sight of the source is Euclidean.
        let d = f.distance_at(1.0, 1.5).unwrap();
        assert!((d - (16.0f64 + 0.25).sqrt()).abs() < 0.02 * 4.0, "{d}");
    }

    #[test]
    fn nearest_of_several_sources_and_unreachable_is_none() {
        // Two rooms split by a wall column at cx = 10.
        let (w, h) = (20u32, 10u32);
        let mask: Vec<bool> = (0..w * h).map(|i| i % w != 10).collect();
        let g = NavGrid::from_mask([0.0, 0.0], 0.1, w, h, mask).unwrap();
        let f = DistanceField::compute(&g, &[(0.25, 0.55), (0.95, 0.55)]);
        let d = f.distance_at(0.55, 0.55).unwrap();
        assert!((d - 0.3).abs() < 0.01, "{d}");
        assert_eq!(f.distance_at(1.55, 0.55), None, "other side of the wall");
        assert_eq!(f.distance_at(50.0, 50.0), None, "outside the grid");
        let none = DistanceField::compute(&g, &[(1.05, 0.5)]);
        assert!(none.values().iter().all(|v| v.is_infinite()), "a source in the wall is ignored");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// In an open 5 m × 5 m room the field is Euclidean to within 1% (+1 cm near the source).
        #[test]
        fn open_room_field_is_euclidean(
            sx in 0.1..4.9f64, sy in 0.1..4.9f64, tx in 0.1..4.9f64, ty in 0.1..4.9f64,
        ) {
            let g = open_grid(100, 100, 0.05);
            let f = DistanceField::compute(&g, &[(sx, sy)]);
            let e = (tx - sx).hypot(ty - sy);
            let d = f.distance_at(tx, ty).unwrap();
            proptest::prop_assert!((d - e).abs() <= 0.01 * e + 0.01, "{} vs {}", d, e);
        }
    }
}
