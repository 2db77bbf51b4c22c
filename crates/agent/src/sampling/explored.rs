//! The top-down explored map (VLMnav § 1.6): where the agent has already looked from close by.
//!
//! Choices (compare with `shared/reference/vlm-navigators.md` §§ 1.5–1.6):
//!
//! * **Strokes.** Per traced ray, VLMnav paints a 0.6 m thick stroke from the agent to
//!   `min(0.8·r, 1.7 m)`; we paint the capsule (round ends, as `OpenCV`'s thick lines) of
//!   half-width `explored_stroke_half_width_m` from the agent's position to
//!   `min(explored_probe_fraction·r, max_arrow_m)` along the ray: every cell whose centre lies
//!   within the half-width of that segment. A ray with `r = 0` still marks the disc around the
//!   agent. We keep VLMnav's 0.8 factor (WMNav drops it). Only the explored map is kept; VLMnav's
//!   free-space map is visualisation only.
//! * **Grid.** World cells of `cell_m` (VLMnav: 1 cm pixels on a fixed 50 m raster centred on the
//!   start; we default to 5 cm), indexed `floor(x / cell_m)`, `floor(y / cell_m)`, stored as a
//!   dense grid that re-allocates (with a margin, so growth is rare) when a stroke leaves it. The
//!   grid never exceeds [`MAX_GRID_SIDE_CELLS`] per side; cells of a stroke that would grow it
//!   beyond that are not marked (at 5 cm that is 204 m, larger than any scene).
//! * **Probe test.** VLMnav calls a ray unexplored when fewer than 3 of an 8-pixel cross
//!   (±2 cm at 1 cm per pixel) around its probe point are explored: a cross smaller than one of
//!   our cells. We test the plus-shaped cross of 5 cells (the probe cell and its 4 edge
//!   neighbours, ±1 cell) and call the probe explored when at least 2 of them are, the same
//!   fraction (3/8 ≈ 2/5) over the smallest cross our grid can resolve
//!   ([`ExploredMap::is_probe_explored`]).
//! * Nothing is erased within an episode; [`ExploredMap::clear`] starts over.

use rememnav_geometry::{AgentPose, Point3, Real};

use super::rays::FreeRay;
use crate::config::SamplingConfig;

/// Largest side of the explored grid, in cells (16 M cells, 16 MiB).
pub const MAX_GRID_SIDE_CELLS: i64 = 4096;

/// Cell size used when [`ExploredMap::new`] is given a non-positive or non-finite one (metres).
const FALLBACK_CELL_M: Real = 0.05;

/// Smallest cell size accepted (metres): smaller ones are raised to it.
const MIN_CELL_M: Real = 0.001;

/// Extra cells added on each side when the grid grows.
const GROWTH_MARGIN_CELLS: i64 = 64;

/// Explored cells of the probe cross needed for the probe to count as explored.
const PROBE_EXPLORED_CELLS: usize = 2;

/// Top-down explored cells of one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct ExploredMap {
    cell_m: Real,
    /// Cell index (x, y) of `cells[0]`.
    origin: (i64, i64),
    /// Grid size in cells (x, y).
    size: (i64, i64),
    /// Row-major (y outer) flags.
    cells: Vec<bool>,
    count: usize,
}

impl ExploredMap {
    /// An empty map with square cells of `cell_m` metres (non-positive or non-finite sizes fall
    /// back to 0.05 m, sizes below 1 mm are raised to 1 mm).
    pub fn new(cell_m: Real) -> Self {
        let cell_m = if cell_m.is_finite() && cell_m > 0.0 {
            cell_m.max(MIN_CELL_M)
        } else {
            FALLBACK_CELL_M
        };
        Self { cell_m, origin: (0, 0), size: (0, 0), cells: Vec::new(), count: 0 }
    }

    /// The cell size (metres).
    pub fn cell_m(&self) -> Real {
        self.cell_m
    }

    /// Paints one explored stroke per ray from `pose` (see the module docs). Rays with a
    /// non-finite angle or distance are ignored.
    pub fn mark_rays(&mut self, pose: &AgentPose, rays: &[FreeRay], config: &SamplingConfig) {
        let half_width = config.explored_stroke_half_width_m;
        if !(half_width.is_finite() && half_width >= 0.0) {
            return;
        }
        let (ax, ay) = (pose.position.x, pose.position.y);
        for ray in rays {
            let r = ray.free_distance_m;
            if !(r.is_finite() && ray.theta_rad.is_finite()) {
                continue;
            }
            let length = (config.explored_probe_fraction * r).min(config.max_arrow_m).max(0.0);
            let length = if length.is_finite() { length } else { 0.0 };
            let yaw = pose.yaw_rad + ray.theta_rad;
            self.paint_capsule(
                (ax, ay),
                (ax + length * yaw.cos(), ay + length * yaw.sin()),
                half_width,
            );
        }
    }

    /// Whether the cell containing `point_in_world` (its x and y) is explored.
    pub fn is_explored(&self, point_in_world: &Point3) -> bool {
        self.cell_of(point_in_world.x, point_in_world.y).is_some_and(|(i, j)| self.get(i, j))
    }

    /// The proposer's test: whether at least 2 of the 5 cells of the plus-shaped cross around
    /// the cell of `point_in_world` are explored (see the module docs).
    pub fn is_probe_explored(&self, point_in_world: &Point3) -> bool {
        let Some((i, j)) = self.cell_of(point_in_world.x, point_in_world.y) else {
            return false;
        };
        let cross = [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)];
        cross.iter().filter(|(di, dj)| self.get(i + di, j + dj)).count() >= PROBE_EXPLORED_CELLS
    }

    /// How many cells are explored.
    pub fn explored_cell_count(&self) -> usize {
        self.count
    }

    /// Forgets everything (a new episode or sub-goal).
    pub fn clear(&mut self) {
        *self = Self::new(self.cell_m);
    }

    /// Cell index of a world point; `None` when not finite or absurdly far.
    fn cell_of(&self, x: Real, y: Real) -> Option<(i64, i64)> {
        let (i, j) = ((x / self.cell_m).floor(), (y / self.cell_m).floor());
        let limit = 1e15;
        (i.abs() < limit && j.abs() < limit).then_some((i as i64, j as i64))
    }

    fn index(&self, i: i64, j: i64) -> Option<usize> {
        let (x, y) = (i - self.origin.0, j - self.origin.1);
        ((0..self.size.0).contains(&x) && (0..self.size.1).contains(&y))
            .then(|| (y * self.size.0 + x) as usize)
    }

    fn get(&self, i: i64, j: i64) -> bool {
        self.index(i, j).is_some_and(|k| self.cells[k])
    }

    /// Makes the grid cover cells `lo..=hi` if that keeps it within the size limit.
    fn cover(&mut self, lo: (i64, i64), hi: (i64, i64)) {
        let (old_lo, old_hi) =
            (self.origin, (self.origin.0 + self.size.0 - 1, self.origin.1 + self.size.1 - 1));
        let empty = self.size.0 == 0 || self.size.1 == 0;
        if !empty && lo.0 >= old_lo.0 && lo.1 >= old_lo.1 && hi.0 <= old_hi.0 && hi.1 <= old_hi.1 {
            return;
        }
        // Grow only the sides that must grow, by a margin of half the new extent (amortised
        // doubling), shrunk so that the side stays within the limit.
        let grow = |a_lo: i64, a_hi: i64, b_lo: i64, b_hi: i64| -> (i64, i64) {
            if empty {
                let margin =
                    GROWTH_MARGIN_CELLS.min((MAX_GRID_SIDE_CELLS - (b_hi - b_lo + 1)).max(0) / 2);
                return (b_lo - margin, b_hi + margin);
            }
            let (lo, hi) = (a_lo.min(b_lo), a_hi.max(b_hi));
            let margin = GROWTH_MARGIN_CELLS.max((hi - lo + 1) / 2);
            let margin = margin.min((MAX_GRID_SIDE_CELLS - (hi - lo + 1)).max(0) / 2);
            (
                if b_lo < a_lo { lo - margin } else { a_lo },
                if b_hi > a_hi { hi + margin } else { a_hi },
            )
        };
        let (x_lo, x_hi) = grow(old_lo.0, old_hi.0, lo.0, hi.0);
        let (y_lo, y_hi) = grow(old_lo.1, old_hi.1, lo.1, hi.1);
        let size = (x_hi - x_lo + 1, y_hi - y_lo + 1);
        if size.0 > MAX_GRID_SIDE_CELLS || size.1 > MAX_GRID_SIDE_CELLS {
            return;
        }
        let mut cells = vec![false; (size.0 * size.1) as usize];
        if !empty {
            for y in 0..self.size.1 {
                let src = (y * self.size.0) as usize;
                let dst = ((y + old_lo.1 - y_lo) * size.0 + (old_lo.0 - x_lo)) as usize;
                cells[dst..dst + self.size.0 as usize]
                    .copy_from_slice(&self.cells[src..src + self.size.0 as usize]);
            }
        }
        self.origin = (x_lo, y_lo);
        self.size = size;
        self.cells = cells;
    }

    /// Marks every cell whose centre is within `half_width` of the segment `a`–`b` (metres).
    ///
    /// The capsule is convex, so each row of cells meets it in one run: the union of the row's
    /// intersections with the two end discs and the rectangle between them.
    fn paint_capsule(&mut self, a: (Real, Real), b: (Real, Real), half_width: Real) {
        let c = self.cell_m;
        let bounds = (
            self.cell_of(a.0.min(b.0) - half_width, a.1.min(b.1) - half_width),
            self.cell_of(a.0.max(b.0) + half_width, a.1.max(b.1) + half_width),
        );
        let (Some(lo), Some(hi)) = bounds else {
            return;
        };
        if hi.0 - lo.0 >= MAX_GRID_SIDE_CELLS || hi.1 - lo.1 >= MAX_GRID_SIDE_CELLS {
            return;
        }
        self.cover(lo, hi);
        let capsule = Capsule::new(a, b, half_width);
        for j in lo.1..=hi.1 {
            let y = (j as Real + 0.5) * c;
            let Some((x_lo, x_hi)) = capsule.row(y) else {
                continue;
            };
            // Cells whose centre (i + 0.5)·c lies in [x_lo, x_hi].
            let i_lo = ((x_lo / c - 0.5).ceil() as i64).max(lo.0);
            let i_hi = ((x_hi / c - 0.5).floor() as i64).min(hi.0);
            if i_lo > i_hi {
                continue;
            }
            let (Some(k_lo), Some(k_hi)) = (self.index(i_lo, j), self.index(i_hi, j)) else {
                continue;
            };
            let run = &mut self.cells[k_lo..=k_hi];
            self.count += run.iter().filter(|&&set| !set).count();
            run.fill(true);
        }
    }
}

/// A stroke: the points within `r` of the segment `a`–`b`, with the segment's direction
/// precomputed for the per-row intersections.
struct Capsule {
    a: (Real, Real),
    b: (Real, Real),
    r: Real,
    /// Unit direction `a → b` and length; `None` for a point.
    direction: Option<((Real, Real), Real)>,
}

impl Capsule {
    fn new(a: (Real, Real), b: (Real, Real), r: Real) -> Self {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let length = (dx * dx + dy * dy).sqrt();
        let direction = (length > 0.0).then(|| ((dx / length, dy / length), length));
        Self { a, b, r, direction }
    }

    /// The x-interval of the row at height `y` inside the capsule, if any.
    fn row(&self, y: Real) -> Option<(Real, Real)> {
        let r = self.r;
        let disc = |centre: (Real, Real)| {
            let dy = y - centre.1;
            let h2 = r * r - dy * dy;
            (h2 >= 0.0).then(|| (centre.0 - h2.sqrt(), centre.0 + h2.sqrt()))
        };
        let mut run: Option<(Real, Real)> = None;
        let mut join = |part: Option<(Real, Real)>| {
            if let Some((l, h)) = part {
                run = Some(run.map_or((l, h), |(rl, rh)| (rl.min(l), rh.max(h))));
            }
        };
        join(disc(self.a));
        join(disc(self.b));
        if let Some(((ux, uy), length)) = self.direction {
            // The rectangle: 0 ≤ along ≤ length and |across| ≤ r, each `k·x + m` on this row.
            let along = (ux, uy * (y - self.a.1) - ux * self.a.0);
            let across = (-uy, ux * (y - self.a.1) + uy * self.a.0);
            let slab = |(k, m): (Real, Real), lo: Real, hi: Real| -> Option<(Real, Real)> {
                if k.abs() < 1e-12 {
                    return (lo..=hi).contains(&m).then_some((Real::NEG_INFINITY, Real::INFINITY));
                }
                let (p, q) = ((lo - m) / k, (hi - m) / k);
                Some((p.min(q), p.max(q)))
            };
            if let (Some(s1), Some(s2)) = (slab(along, 0.0, length), slab(across, -r, r)) {
                let (l, h) = (s1.0.max(s2.0), s1.1.min(s2.1));
                join((l <= h && l.is_finite() && h.is_finite()).then_some((l, h)));
            }
        }
        run
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(theta_rad: Real, free_distance_m: Real) -> FreeRay {
        FreeRay { theta_rad, free_distance_m, boundary_pixel: None }
    }

    fn at(x: Real, y: Real) -> Point3 {
        Point3::new(x, y, 0.0)
    }

    #[test]
    fn a_stroke_reaches_the_probe_fraction_with_round_ends() {
        let config = SamplingConfig::default();
        let mut map = ExploredMap::new(config.explored_cell_m);
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        // r = 1 m: the stroke runs to 0.8 m, 0.3 m wide on each side, round ends.
        map.mark_rays(&pose, &[ray(0.0, 1.0)], &config);
        assert!(map.is_explored(&at(0.5, 0.0)) && map.is_explored(&at(0.5, 0.22)));
        assert!(!map.is_explored(&at(0.5, 0.36)));
        assert!(map.is_explored(&at(1.04, 0.0)) && !map.is_explored(&at(1.16, 0.0)));
        assert!(map.is_explored(&at(-0.24, 0.0)) && !map.is_explored(&at(-0.36, 0.0)));
        // Capsule area (0.8·0.6 + π·0.3²) in 5 cm cells, within the boundary cells.
        let expected = (0.8 * 0.6 + std::f64::consts::PI * 0.09) / 0.0025;
        let count = map.explored_cell_count() as Real;
        assert!((count - expected).abs() < 0.1 * expected, "{count} vs {expected}");
    }

    #[test]
    fn long_rays_are_capped_at_the_max_arrow_and_heading_is_applied() {
        let config = SamplingConfig::default();
        let mut map = ExploredMap::new(config.explored_cell_m);
        // Facing +Y; θ = +90° (left) points along −X.
        let pose = AgentPose::new(at(2.0, 3.0), std::f64::consts::FRAC_PI_2).unwrap();
        map.mark_rays(&pose, &[ray(std::f64::consts::FRAC_PI_2, 10.0)], &config);
        assert!(map.is_explored(&at(2.0 - 1.95, 3.0)));
        assert!(!map.is_explored(&at(2.0 - 2.1, 3.0)));
        assert!(!map.is_explored(&at(2.0 + 0.5, 3.0)));
    }

    #[test]
    fn grows_keeps_old_cells_and_counts_each_cell_once() {
        let config = SamplingConfig::default();
        let mut map = ExploredMap::new(config.explored_cell_m);
        let rays: Vec<FreeRay> = (0..60).map(|k| ray(-1.0 + Real::from(k) / 30.0, 2.5)).collect();
        let here = AgentPose::new(Point3::origin(), 0.0).unwrap();
        map.mark_rays(&here, &rays, &config);
        let first = map.explored_cell_count();
        map.mark_rays(&here, &rays, &config);
        assert_eq!(map.explored_cell_count(), first, "repainting adds nothing");
        let far = AgentPose::new(at(-40.0, 25.0), 2.0).unwrap();
        map.mark_rays(&far, &rays, &config);
        // A far fan (turned, so rasterised slightly differently) adds about as much.
        let added = map.explored_cell_count() - first;
        assert!(added.abs_diff(first) * 100 < first, "{added} vs {first}");
        assert!(map.is_explored(&at(1.0, 0.0)) && map.is_explored(&at(-40.0, 25.0)));
        map.clear();
        assert_eq!(map.explored_cell_count(), 0);
        assert!(!map.is_explored(&at(1.0, 0.0)));
    }

    #[test]
    fn probe_needs_two_of_the_five_cross_cells() {
        let mut map = ExploredMap::new(0.1);
        map.paint_capsule((0.05, 0.05), (0.05, 0.05), 0.01); // one cell: (0, 0)
        assert_eq!(map.explored_cell_count(), 1);
        assert!(map.is_explored(&at(0.05, 0.05)));
        assert!(!map.is_probe_explored(&at(0.05, 0.05)), "1 of 5");
        map.paint_capsule((0.15, 0.05), (0.15, 0.05), 0.01); // and (1, 0)
        assert!(map.is_probe_explored(&at(0.05, 0.05)) && map.is_probe_explored(&at(0.15, 0.05)));
        assert!(!map.is_probe_explored(&at(0.25, 0.05)), "only (1, 0) of its cross");
        assert!(!map.is_probe_explored(&at(Real::NAN, 0.0)) && !map.is_explored(&at(1e300, 0.0)));
    }

    /// The per-row runs mark exactly the cells whose centres are within the half-width.
    #[test]
    fn rows_match_the_brute_force_capsule() {
        let cases = [
            ((0.0, 0.0), (1.7, 0.0)),
            ((0.0, 0.0), (0.0, -1.3)),
            ((0.13, -0.4), (1.1, 0.97)),
            ((2.0, 3.0), (2.0, 3.0)),
            ((-1.0, 0.5), (-2.61, -0.2)),
        ];
        for (a, b) in cases {
            let mut map = ExploredMap::new(0.05);
            map.paint_capsule(a, b, 0.3);
            let mut brute = 0;
            for j in -100..100 {
                for i in -100..100 {
                    let (px, py) = ((Real::from(i) + 0.5) * 0.05, (Real::from(j) + 0.5) * 0.05);
                    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                    let len2 = dx * dx + dy * dy;
                    let t = if len2 > 0.0 {
                        (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let (qx, qy) = (a.0 + t * dx - px, a.1 + t * dy - py);
                    let inside = qx * qx + qy * qy <= 0.09;
                    // Cells right on the edge may go either way by rounding.
                    let margin = (qx * qx + qy * qy).sqrt() - 0.3;
                    if margin.abs() > 1e-9 {
                        assert_eq!(
                            map.is_explored(&at(px, py)),
                            inside,
                            "{a:?}–{b:?} at ({px}, {py})"
                        );
                    }
                    brute += usize::from(inside);
                }
            }
            assert!(map.explored_cell_count().abs_diff(brute) <= 2, "{a:?}–{b:?}");
        }
    }

    #[test]
    fn odd_inputs_are_harmless() {
        let config = SamplingConfig::default();
        let mut map = ExploredMap::new(-1.0);
        assert_eq!(map.cell_m(), 0.05);
        let pose = AgentPose::new(at(1e9, -1e9), 0.0).unwrap();
        map.mark_rays(
            &pose,
            &[ray(Real::NAN, 1.0), ray(0.0, Real::INFINITY), ray(0.0, 1.0)],
            &config,
        );
        assert!(map.is_explored(&at(1e9, -1e9)));
        let home = AgentPose::new(Point3::origin(), 0.0).unwrap();
        map.mark_rays(&home, &[ray(0.0, 1.0)], &config);
        assert!(!map.is_explored(&at(0.0, 0.0)), "beyond the grid limit: not marked");
    }
}
