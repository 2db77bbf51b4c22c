//! Furniture placement within one room, with the reachability guarantees.
//!
//! The placer keeps three masks over the room's columns (plus a ring around it):
//!
//! * `solid`: columns an agent cannot stand in — structure voxels whose centre lies in the
//!   obstacle band `z ∈ (0.05, 0.9]` m, and the whole footprint of every blocking piece of
//!   furniture placed so far (a superset of its voxels);
//! * `reserved`: the clearance zone in front of every doorway (the door width plus 0.2 m either
//!   side, 1.1 m deep), where no furniture may stand;
//! * `centre`: columns where the agent's centre cannot be, i.e. within the agent radius
//!   (0.18 m) of a solid column, measured from the cell centre to the column's footprint square
//!   as the navigation grid measures it.
//!
//! A group of pieces is accepted only if its footprints are inside the room, clear of
//! `solid` and `reserved` (checked in O(1) with a summed-area table) and of each other, and if
//! after adding them a flood fill over the free centres, started in the first doorway,
//! still reaches every other doorway of the room, comes within [`GOAL_REACH_M`] of every goal
//! object of the room, and leaves no more than a small area of free floor unreachable. Otherwise
//! the group is taken out again and the next candidate is tried. Since a footprint covers all of
//! its object's voxels, the free space of the finished scene is a superset of the placer's, so
//! the guarantees hold for the voxels too.

use crate::house::frame::{Rect, Side, Walls};
use crate::house::layout::Plan;
use crate::scene::VoxelGrid;

/// The agent's radius (metres), as in the HM3D ObjectNav configuration.
pub(crate) const AGENT_RADIUS_M: f64 = 0.18;
/// Voxels whose centre lies in `(OBSTACLE_LOW_M, OBSTACLE_HIGH_M]` block the agent; lower ones
/// (rugs) are walked over, higher ones (pictures, wall cabinets) are above its head.
pub(crate) const OBSTACLE_LOW_M: f64 = 0.05;
/// Top of the obstacle band (metres); the agent is 0.88 m tall.
pub(crate) const OBSTACLE_HIGH_M: f64 = 0.9;
/// A goal object must have a reachable free centre within this distance of its footprint
/// (metres); the tests ask for 1.0 m, measured on the voxels.
pub(crate) const GOAL_REACH_M: f64 = 0.85;
/// Depth of the furniture-free zone in front of a doorway (metres).
pub(crate) const DOOR_CLEARANCE_M: f64 = 1.1;
/// Extra width of that zone on either side of the opening (metres).
pub(crate) const DOOR_MARGIN_M: f64 = 0.2;
/// Free floor that may be cut off from the doorways by furniture (square metres).
const POCKET_LIMIT_M2: f64 = 0.3;

/// The footprint of one piece of furniture as the placer sees it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Footprint {
    pub(crate) rect: Rect,
    /// Height of its top above the floor (metres).
    pub(crate) top_m: f64,
    /// Whether it blocks the agent (false for rugs).
    pub(crate) blocking: bool,
    /// Whether it holds a goal object that must stay approachable.
    pub(crate) goal: bool,
    /// A zone to keep free of furniture from now on (in front of a goal object, so that it is
    /// seen and not walled in); it must be free of furniture now.
    pub(crate) keep_clear: bool,
}

/// Whether voxel layer `k` of a grid (`k = 0` is the floor slab) is in the obstacle band.
pub(crate) fn obstacle_layers(s: f64) -> (i64, i64) {
    // Layer k has its centre at (k − 0.5)·s.
    let lo = (OBSTACLE_LOW_M / s + 0.5).floor() as i64 + 1;
    let hi = (OBSTACLE_HIGH_M / s + 0.5 + 1e-9).floor() as i64;
    (lo, hi)
}

/// Whether a solid column `(dx, dy)` cells away (centre to centre) is within the agent radius of
/// a cell centre, measured to the column's footprint square as the navigation grid does:
/// `(|dx| − ½)₊² + (|dy| − ½)₊² ≤ (r/s)²`, written in half cells as `a² + b² ≤ r4` with
/// `r4 = ⌊4 (r/s)²⌋`.
pub(crate) const fn within_radius(dx: i64, dy: i64, r4: i64) -> bool {
    let a = 2 * dx.abs() - 1;
    let b = 2 * dy.abs() - 1;
    let a = if a > 0 { a } else { 0 };
    let b = if b > 0 { b } else { 0 };
    a * a + b * b <= r4
}

/// The largest offset (cells) along an axis that can be [`within_radius`] `r4`.
fn reach_of(r4: i64) -> i64 {
    (f64::midpoint((r4 as f64).sqrt(), 1.0) + 1e-9).floor() as i64
}

/// `r4` of [`within_radius`] for radius `r_m` at voxel size `s`, and the largest offset (cells)
/// that can be within it.
pub(crate) fn radius_in_half_cells(r_m: f64, s: f64) -> (i64, i32) {
    let r4 = (4.0 * (r_m / s).powi(2) + 1e-9).floor() as i64;
    let reach = reach_of(r4) as i32;
    (r4, reach)
}

/// Agent-centre blocking over a `w × h` mask: `true` where a `true` cell of `solid` is
/// [`within_radius`] `r4`.
pub(crate) fn dilate(solid: &[bool], w: usize, h: usize, r4: i64) -> Vec<bool> {
    let r = reach_of(r4) as usize;
    let far = (r + 1) as i64;
    // Horizontal distance to the nearest solid cell in the same row, capped at r + 1.
    let mut hd = vec![far; w * h];
    for y in 0..h {
        let row = &solid[y * w..(y + 1) * w];
        let out = &mut hd[y * w..(y + 1) * w];
        let mut last: Option<usize> = None;
        for x in 0..w {
            if row[x] {
                last = Some(x);
            }
            if let Some(l) = last {
                out[x] = ((x - l) as i64).min(far);
            }
        }
        last = None;
        for x in (0..w).rev() {
            if row[x] {
                last = Some(x);
            }
            if let Some(l) = last {
                out[x] = out[x].min(((l - x) as i64).min(far));
            }
        }
    }
    let mut blocked = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let y0 = y.saturating_sub(r);
            let y1 = (y + r).min(h - 1);
            blocked[y * w + x] = (y0..=y1).any(|yy| {
                let dy = yy.abs_diff(y) as i64;
                let dx = hd[yy * w + x];
                dx <= r as i64 && within_radius(dx, dy, r4)
            });
        }
    }
    blocked
}

/// Obstacle columns of a grid: `true` where a voxel centre lies in the obstacle band.
pub(crate) struct ColumnMask {
    s: f64,
    nx: i32,
    ny: i32,
    blocked: Vec<bool>,
}

impl ColumnMask {
    /// `false` outside the grid.
    fn get(&self, x: i32, y: i32) -> bool {
        x >= 0 && y >= 0 && x < self.nx && y < self.ny && self.blocked[(x + self.nx * y) as usize]
    }
}

/// The obstacle columns of `grid` (read once after the shell is built: furniture of one room
/// never reaches the free floor of another, as doorway zones are kept clear on both sides).
pub(crate) fn obstacle_columns(grid: &VoxelGrid) -> ColumnMask {
    let s = grid.voxel_size_m();
    let [nx, ny, nz] = grid.dims().map(|d| d as usize);
    let (k0, k1) = obstacle_layers(s);
    let mut blocked = vec![false; nx * ny];
    let cells = grid.cells();
    for k in (k0.max(0) as usize)..=(k1.max(0) as usize).min(nz.saturating_sub(1)) {
        let layer = &cells[nx * ny * k..nx * ny * (k + 1)];
        for (b, &c) in blocked.iter_mut().zip(layer) {
            *b |= c != 0;
        }
    }
    ColumnMask { s, nx: nx as i32, ny: ny as i32, blocked }
}

/// Placement state of one room.
pub(crate) struct Placer {
    pub(crate) s: f64,
    pub(crate) walls: Walls,
    /// The room's plan rectangle (interior plus half walls): where the flood fill runs.
    plan_rect: Rect,
    /// The masks' extent.
    win: Rect,
    solid: Vec<u16>,
    reserved: Vec<u16>,
    centre: Vec<u16>,
    sat: Vec<u32>,
    sat_solid: Vec<u32>,
    /// Per doorway of the room: the columns of the opening on this room's side.
    seeds: Vec<Vec<(i32, i32)>>,
    goals: Vec<Rect>,
    r_cells: i32,
    r4: i64,
    reach2: i64,
    pocket_limit: usize,
    /// Per wall, along it: the top (metres) of what stands against or hangs on it.
    wall_top: [Vec<f64>; 4],
    /// Per wall, along it: the lowest opening (metres): 0 at doorways, the sill at windows.
    wall_open: [Vec<f64>; 4],
    /// Doorways as `(side, u0, u1)`.
    pub(crate) doors: Vec<(Side, i32, i32)>,
}

impl Placer {
    /// The placer of room `room` of `plan`; `columns` marks the obstacle columns of the shell
    /// (see [`obstacle_columns`]).
    pub(crate) fn new(columns: &ColumnMask, plan: &Plan, room: usize) -> Placer {
        let s = columns.s;
        let interior = plan.interior(room);
        let plan_rect = plan.rooms[room].rect;
        let (r4, r_cells) = radius_in_half_cells(AGENT_RADIUS_M, s);
        let win = plan_rect.expand(r_cells + 2);
        let (w, h) = (win.width() as usize, win.height() as usize);
        let mut solid_mask = vec![false; w * h];
        for y in win.y0..win.y1 {
            for x in win.x0..win.x1 {
                solid_mask[((y - win.y0) as usize) * w + (x - win.x0) as usize] = columns.get(x, y);
            }
        }
        let centre_mask = dilate(&solid_mask, w, h, r4);
        let walls = Walls { interior };
        let reach = GOAL_REACH_M / s;
        let mut placer = Placer {
            s,
            walls,
            plan_rect,
            win,
            solid: solid_mask.iter().map(|&b| u16::from(b)).collect(),
            reserved: vec![0; w * h],
            centre: centre_mask.iter().map(|&b| u16::from(b)).collect(),
            sat: Vec::new(),
            sat_solid: Vec::new(),
            seeds: Vec::new(),
            goals: Vec::new(),
            r_cells,
            r4,
            reach2: (reach * reach).floor() as i64,
            pocket_limit: (POCKET_LIMIT_M2 / (s * s)) as usize,
            wall_top: Side::ALL.map(|side| vec![0.0; walls.length(side).max(0) as usize]),
            wall_open: Side::ALL
                .map(|side| vec![f64::INFINITY; walls.length(side).max(0) as usize]),
            doors: Vec::new(),
        };
        placer.add_openings(plan, room);
        placer.rebuild_sat();
        placer
    }

    /// Which wall of this room an opening on plan line `line` lies in.
    fn side_of(&self, vertical: bool, line: i32) -> Option<Side> {
        let p = &self.plan_rect;
        match (vertical, line) {
            (true, l) if l == p.x0 => Some(Side::West),
            (true, l) if l == p.x1 => Some(Side::East),
            (false, l) if l == p.y0 => Some(Side::South),
            (false, l) if l == p.y1 => Some(Side::North),
            _ => None,
        }
    }

    fn add_openings(&mut self, plan: &Plan, room: usize) {
        let s = self.s;
        let margin = (DOOR_MARGIN_M / s).round() as i32;
        let depth = (DOOR_CLEARANCE_M / s).round() as i32;
        let h = plan.half_wall;
        for door in plan.doors.iter().filter(|d| d.rooms.0 == room || d.rooms.1 == room) {
            let o = door.opening;
            let Some(side) = self.side_of(o.vertical, o.line) else { continue };
            let (u0, u1) = self.walls.along(side, o.a, o.b);
            self.doors.push((side, u0, u1));
            // Furniture-free zone in front of the doorway.
            let f = crate::house::frame::Frame::on_side(&self.walls.interior, side, u0 - margin, 0);
            let zone = f.rect(u1 - u0 + 2 * margin, depth).intersection(&self.walls.interior);
            self.mark_reserved(&zone, 1);
            self.mark_wall_open(side, u0 - 1, u1 + 1, 0.0);
            // Seeds: the opening's columns within this room's half of the wall.
            let band = if o.vertical {
                Rect::new(o.line - h, o.a, o.line + h, o.b)
            } else {
                Rect::new(o.a, o.line - h, o.b, o.line + h)
            };
            let band = band.intersection(&self.plan_rect);
            let mut seeds = Vec::new();
            for y in band.y0..band.y1 {
                for x in band.x0..band.x1 {
                    if self.centre[self.index(x, y)] == 0 {
                        seeds.push((x, y));
                    }
                }
            }
            self.seeds.push(seeds);
        }
        for w in plan.windows.iter().filter(|w| w.room == room) {
            let o = w.opening;
            let Some(side) = self.side_of(o.vertical, o.line) else { continue };
            let (u0, u1) = self.walls.along(side, o.a, o.b);
            self.mark_wall_open(side, u0, u1, f64::from(w.z0) * s);
        }
    }

    fn mark_reserved(&mut self, zone: &Rect, delta: i32) {
        for y in zone.y0..zone.y1 {
            for x in zone.x0..zone.x1 {
                let i = self.index(x, y);
                self.reserved[i] = (i32::from(self.reserved[i]) + delta) as u16;
            }
        }
    }

    fn mark_wall_open(&mut self, side: Side, u0: i32, u1: i32, z: f64) {
        let open = &mut self.wall_open[side.index()];
        let n = open.len() as i32;
        for u in u0.max(0)..u1.min(n) {
            open[u as usize] = open[u as usize].min(z);
        }
    }

    fn index(&self, x: i32, y: i32) -> usize {
        ((y - self.win.y0) * self.win.width() + (x - self.win.x0)) as usize
    }

    fn rebuild_sat(&mut self) {
        let (w, h) = (self.win.width() as usize, self.win.height() as usize);
        let mut sat = vec![0u32; (w + 1) * (h + 1)];
        let mut sat_solid = vec![0u32; (w + 1) * (h + 1)];
        for y in 0..h {
            let (mut row, mut row_solid) = (0u32, 0u32);
            for x in 0..w {
                let i = y * w + x;
                row += u32::from(self.solid[i] > 0 || self.reserved[i] > 0);
                row_solid += u32::from(self.solid[i] > 0);
                let at = (y + 1) * (w + 1) + x + 1;
                sat[at] = sat[y * (w + 1) + x + 1] + row;
                sat_solid[at] = sat_solid[y * (w + 1) + x + 1] + row_solid;
            }
        }
        self.sat = sat;
        self.sat_solid = sat_solid;
    }

    /// The sum of a summed-area table over `r` (which must lie inside the masks).
    fn sum(&self, sat: &[u32], r: &Rect) -> u32 {
        let w = self.win.width() as usize + 1;
        let (x0, x1) = ((r.x0 - self.win.x0) as usize, (r.x1 - self.win.x0) as usize);
        let (y0, y1) = ((r.y0 - self.win.y0) as usize, (r.y1 - self.win.y0) as usize);
        sat[y1 * w + x1] + sat[y0 * w + x0] - sat[y0 * w + x1] - sat[y1 * w + x0]
    }

    /// Number of solid or reserved columns in `r` (which must lie inside the masks).
    fn occupied_count(&self, r: &Rect) -> u32 {
        self.sum(&self.sat, r)
    }

    /// Whether `r` is inside the interior and clear of furniture, walls and doorway zones.
    pub(crate) fn is_free(&self, r: &Rect) -> bool {
        !r.is_empty() && self.walls.interior.contains_rect(r) && self.occupied_count(r) == 0
    }

    /// Whether a piece standing against the walls it touches leaves their doorways and windows
    /// unobstructed (low furniture may stand under a window).
    fn clear_of_openings(&self, fp: &Footprint) -> bool {
        self.walls.touching(&fp.rect, 1).iter().all(|&(side, a, b)| {
            let open = &self.wall_open[side.index()];
            (a.max(0)..b.min(open.len() as i32)).all(|u| fp.top_m <= open[u as usize] + 0.2)
        })
    }

    fn add_footprint(&mut self, rect: &Rect, delta: i32) {
        for y in rect.y0..rect.y1 {
            for x in rect.x0..rect.x1 {
                let i = self.index(x, y);
                self.solid[i] = (i32::from(self.solid[i]) + delta) as u16;
            }
        }
        let grown = rect.expand(self.r_cells).intersection(&self.win);
        for y in grown.y0..grown.y1 {
            for x in grown.x0..grown.x1 {
                let (dx, dy) = rect.gap_to_cell(x, y);
                if within_radius(dx, dy, self.r4) {
                    let i = self.index(x, y);
                    self.centre[i] = (i32::from(self.centre[i]) + delta) as u16;
                }
            }
        }
    }

    /// Whether a group of pieces fits geometrically: inside the room, blocking pieces clear of
    /// furniture, walls, doorway zones, windows (when tall) and each other.
    pub(crate) fn fits(&self, pieces: &[Footprint]) -> bool {
        for (i, p) in pieces.iter().enumerate() {
            if p.rect.is_empty() || !self.walls.interior.contains_rect(&p.rect) {
                return false;
            }
            if p.blocking && (!self.is_free(&p.rect) || !self.clear_of_openings(p)) {
                return false;
            }
            if p.keep_clear && self.sum(&self.sat_solid, &p.rect) > 0 {
                return false;
            }
            let clash = |q: &Footprint| {
                ((q.blocking && (p.blocking || p.keep_clear)) || (q.keep_clear && p.blocking))
                    && q.rect.intersects(&p.rect)
            };
            if pieces[..i].iter().any(clash) {
                return false;
            }
        }
        true
    }

    /// Adds a goal object whose footprint is already covered (a plant on a table, a monitor on
    /// a desk) if it is approachable; returns whether it was added.
    pub(crate) fn try_goal(&mut self, rect: Rect) -> bool {
        self.goals.push(rect);
        if self.reachable() {
            true
        } else {
            self.goals.pop();
            false
        }
    }

    /// Tries to place a group of pieces; on success they are recorded and `true` is returned.
    pub(crate) fn try_place(&mut self, pieces: &[Footprint]) -> bool {
        if !self.fits(pieces) {
            return false;
        }
        for p in pieces.iter().filter(|p| p.blocking) {
            self.add_footprint(&p.rect, 1);
        }
        for p in pieces.iter().filter(|p| p.keep_clear) {
            self.mark_reserved(&p.rect, 1);
        }
        let goals = self.goals.len();
        self.goals.extend(pieces.iter().filter(|p| p.goal).map(|p| p.rect));
        if !self.reachable() {
            for p in pieces.iter().filter(|p| p.blocking) {
                self.add_footprint(&p.rect, -1);
            }
            for p in pieces.iter().filter(|p| p.keep_clear) {
                self.mark_reserved(&p.rect, -1);
            }
            self.goals.truncate(goals);
            return false;
        }
        for p in pieces.iter().filter(|p| p.blocking) {
            for (side, a, b) in self.walls.touching(&p.rect, 1) {
                let top = &mut self.wall_top[side.index()];
                let n = top.len() as i32;
                for u in a.max(0)..b.min(n) {
                    top[u as usize] = top[u as usize].max(p.top_m);
                }
            }
        }
        self.rebuild_sat();
        true
    }

    /// Whether something can hang on wall `side` over `[u0, u1)` from `z0` to `z1` (metres):
    /// no doorway or window there and whatever stands below ends at least 0.1 m lower. On success
    /// the wall space is taken.
    pub(crate) fn try_hang(&mut self, side: Side, u0: i32, u1: i32, z0: f64, z1: f64) -> bool {
        let n = self.wall_top[side.index()].len() as i32;
        if u0 < 0 || u1 > n || u1 <= u0 {
            return false;
        }
        let ok = (u0..u1).all(|u| {
            self.wall_open[side.index()][u as usize].is_infinite()
                && self.wall_top[side.index()][u as usize] + 0.1 <= z0
        });
        if ok {
            for u in u0..u1 {
                self.wall_top[side.index()][u as usize] = z1;
            }
        }
        ok
    }

    /// The top of what stands against wall `side` at `u` (metres).
    pub(crate) fn wall_top(&self, side: Side, u: i32) -> f64 {
        self.wall_top[side.index()].get(u.max(0) as usize).copied().unwrap_or(f64::INFINITY)
    }

    /// Whether wall `side` has a doorway.
    pub(crate) fn has_door(&self, side: Side) -> bool {
        self.doors.iter().any(|d| d.0 == side)
    }

    /// The flood fill from the first doorway: every doorway, every goal and almost all free floor
    /// reached.
    fn reachable(&self) -> bool {
        let Some(first) = self.seeds.first() else { return true };
        let p = self.plan_rect;
        let (w, h) = (p.width() as usize, p.height() as usize);
        let mut seen = vec![false; w * h];
        let local = |x: i32, y: i32| ((y - p.y0) as usize) * w + (x - p.x0) as usize;
        let mut stack: Vec<(i32, i32)> = Vec::new();
        for &(x, y) in first {
            if self.centre[self.index(x, y)] == 0 && !seen[local(x, y)] {
                seen[local(x, y)] = true;
                stack.push((x, y));
            }
        }
        while let Some((x, y)) = stack.pop() {
            for (nx, ny) in [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)] {
                if p.contains(nx, ny)
                    && !seen[local(nx, ny)]
                    && self.centre[self.index(nx, ny)] == 0
                {
                    seen[local(nx, ny)] = true;
                    stack.push((nx, ny));
                }
            }
        }
        let doors_ok = self.seeds.iter().all(|s| s.iter().any(|&(x, y)| seen[local(x, y)]));
        if !doors_ok {
            return false;
        }
        let reach = (self.reach2 as f64).sqrt().ceil() as i32;
        let goals_ok = self.goals.iter().all(|g| {
            let area = g.expand(reach).intersection(&p);
            (area.y0..area.y1).any(|y| {
                (area.x0..area.x1)
                    .any(|x| seen[local(x, y)] && g.distance2_to_cell(x, y) <= self.reach2)
            })
        });
        if !goals_ok {
            return false;
        }
        let interior = self.walls.interior;
        let mut cut_off = 0;
        for y in interior.y0..interior.y1 {
            for x in interior.x0..interior.x1 {
                if self.centre[self.index(x, y)] == 0 && !seen[local(x, y)] {
                    cut_off += 1;
                }
            }
        }
        cut_off <= self.pocket_limit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilate_matches_brute_force() {
        let (w, h) = (23, 17);
        let mut solid = vec![false; w * h];
        for &(x, y) in &[(3, 4), (10, 10), (22, 0), (0, 16), (15, 5)] {
            solid[y * w + x] = true;
        }
        for r4 in [0, 2, 12, 13, 51] {
            let fast = dilate(&solid, w, h, r4);
            for y in 0..h {
                for x in 0..w {
                    let brute = (0..h).any(|yy| {
                        (0..w).any(|xx| {
                            let (dx, dy) = (xx.abs_diff(x) as i64, yy.abs_diff(y) as i64);
                            solid[yy * w + xx] && within_radius(dx, dy, r4)
                        })
                    });
                    assert_eq!(fast[y * w + x], brute, "r4 {r4} at ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn radius_matches_the_navigation_grid() {
        // 0.18 m at 5 cm: a column 4 cells away along an axis is 3.5 cells = 0.175 m from the
        // centre (blocks); 5 cells away is 0.225 m (does not); (3, 3) is 0.177 m (blocks).
        let (r4, reach) = radius_in_half_cells(AGENT_RADIUS_M, 0.05);
        assert_eq!((r4, reach), (51, 4));
        assert!(within_radius(4, 0, r4) && !within_radius(5, 0, r4));
        assert!(within_radius(3, 3, r4) && !within_radius(4, 3, r4));
    }

    #[test]
    fn obstacle_band_layers() {
        // At 5 cm, layers 2..=18 have centres 0.075..=0.875 m.
        assert_eq!(obstacle_layers(0.05), (2, 18));
        // At 10 cm: centres 0.15 (k = 2) ..= 0.85 (k = 9).
        assert_eq!(obstacle_layers(0.1), (2, 9));
    }
}
