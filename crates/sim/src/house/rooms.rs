//! What goes in each type of room, and where (the placement rules).
//!
//! Each room is furnished most important piece first, so that the goal objects get the best
//! spots: the bed of a bedroom, the toilet of a bathroom, the tv and sofa of a living room.
//! Candidate positions are enumerated (along every wall, or on a grid for free-standing groups),
//! scored (centred, in a corner, away from doorways, plus a random jitter that varies houses)
//! and tried best first; the [`Placer`] accepts the first one that keeps the room walkable.
//!
//! * **Living room**: a tv on a stand against one wall and a sofa facing it 2.0–2.8 m away
//!   (against the opposite wall when that is close), a coffee table between them on a rug; then
//!   an armchair beside the coffee table facing it, a floor lamp by the sofa, a bookshelf, corner
//!   plants, sometimes a fireplace or a chest, and pictures (above the sofa when it is against a
//!   wall).
//! * **Bedroom**: a bed with its headboard against a wall, nightstands with lamps either side;
//!   a wardrobe, a chest of drawers, sometimes a desk with a chair, an armchair, a tv on a stand
//!   facing the bed, a plant, a rug at the foot of the bed, clothes on it, a picture above it.
//! * **Bathroom**: a toilet (tank against a wall), a vanity with a basin, a bathtub along a wall
//!   (wall to wall when the room is that wide) or a corner shower, towels on rails, a bath mat.
//! * **Kitchen**: a counter run along a wall with a sink and a stove (range hood above), a fridge
//!   at one end, often a second run round the corner, wall cabinets above the counters (not over
//!   windows), then a table with chairs or an island with stools, and plants.
//! * **Dining room**: a table with chairs on all sides, a pendant lamp over it, maybe a rug under
//!   it and a plant on it; a sideboard, plants, pictures.
//! * **Office**: a desk against a wall with one or two monitors and an office chair, bookshelves,
//!   a plant, an armchair or a small sofa, a cabinet, pictures.
//! * **Hallway**: a plant, a bench or a chest, pictures, sometimes a runner rug.
//!
//! Pictures, towels and wall cabinets hang on free wall (no doorway or window there, and at least
//! 0.1 m above whatever stands below). Tall furniture never stands in front of a window.

use crate::category::{Category, RoomType};
use crate::house::frame::{Dir, Frame, Rect, Side};
use crate::house::models::{self, Module, Spot};
use crate::house::paint::Painter;
use crate::house::palette::{self as pal, choose};
use crate::house::placer::{Footprint, Placer};
use crate::house::rng::Rng;

/// Most connectivity checks spent on one item before giving up on it.
const MAX_CHECKS: usize = 40;

/// Where along a wall an item prefers to stand.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pref {
    Centre,
    Corner,
    Any,
}

/// Furnishing state of one room.
pub(crate) struct Room<'a> {
    pub(crate) p: Painter<'a>,
    pub(crate) pl: Placer,
    pub(crate) rng: Rng,
    pub(crate) ceiling: f64,
}

fn blocking(rect: Rect, top_m: f64, goal: bool) -> Footprint {
    Footprint { rect, top_m, blocking: true, goal, keep_clear: false }
}

fn goal_only(rect: Rect) -> Footprint {
    Footprint { rect, top_m: 0.0, blocking: false, goal: true, keep_clear: false }
}

/// Depth of the zone kept free in front of a goal object (metres), so that it is not walled in
/// by other furniture and can be seen.
const APRON_M: f64 = 0.3;

/// The zone in front of a piece `w × d` (cells) standing in frame `f`, `depth` cells deep,
/// clipped to `interior` (`None` if nothing is left).
fn apron(interior: &Rect, f: &Frame, (w, d): (i32, i32), depth: i32) -> Option<Footprint> {
    let ahead = Frame { ox: f.corner(0, d).0, oy: f.corner(0, d).1, facing: f.facing };
    let rect = ahead.rect(w, depth).intersection(interior);
    (!rect.is_empty()).then_some(Footprint {
        rect,
        top_m: 0.0,
        blocking: false,
        goal: false,
        keep_clear: true,
    })
}

impl Room<'_> {
    fn s(&self) -> f64 {
        self.p.s
    }

    /// Metres to cells (rounded, at least one).
    fn c(&self, m: f64) -> i32 {
        ((m / self.p.s).round() as i32).max(1)
    }

    /// A random length in `[lo, hi)` metres, in cells.
    fn cr(&mut self, lo: f64, hi: f64) -> i32 {
        let m = self.rng.uniform(lo, hi);
        self.c(m)
    }

    fn interior(&self) -> Rect {
        self.pl.walls.interior
    }

    fn spot(&self, rect: &Rect, facing: Dir) -> Spot {
        let (w, d) = Frame::local_size(rect, facing);
        Spot::new(Frame::for_rect(rect, facing), w, d, self.s())
    }

    /// Tries candidates best first; returns the first accepted one.
    fn search<T: Copy>(
        &mut self,
        mut cands: Vec<(f64, T)>,
        make: impl Fn(&T) -> Vec<Footprint>,
    ) -> Option<T> {
        cands.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut checks = 0;
        for (_, c) in cands {
            let fps = make(&c);
            if !self.pl.fits(&fps) {
                continue;
            }
            if self.pl.try_place(&fps) {
                return Some(c);
            }
            checks += 1;
            if checks >= MAX_CHECKS {
                break;
            }
        }
        None
    }

    /// Positions `(side, u)` along the walls for an item `w` wide, scored by `pref`.
    fn wall_cands(&mut self, w: i32, pref: Pref, avoid_doors: bool) -> Vec<(f64, (Side, i32))> {
        let step = self.c(0.1);
        let mut out = Vec::new();
        for side in Side::ALL {
            let len = self.pl.walls.length(side);
            if w > len {
                continue;
            }
            let door_penalty = if avoid_doors && self.pl.has_door(side) { 0.3 } else { 0.0 };
            let mut us: Vec<i32> = (0..=len - w).step_by(step.max(1) as usize).collect();
            us.push(len - w);
            for u in us {
                let mid = f64::from(u) + f64::from(w) / 2.0;
                let lenf = f64::from(len);
                let score = match pref {
                    Pref::Centre => -(mid - lenf / 2.0).abs() / lenf,
                    Pref::Corner => -f64::from(u.min(len - w - u)) / lenf,
                    Pref::Any => 0.0,
                };
                out.push((score - door_penalty + self.rng.uniform(0.0, 0.35), (side, u)));
            }
        }
        out
    }

    /// Places one piece `w × d` (metres) against a wall; returns its spot.
    fn against_wall(
        &mut self,
        w_m: f64,
        d_m: f64,
        top_m: f64,
        goal: bool,
        pref: Pref,
    ) -> Option<(Spot, Side, i32)> {
        let (w, d) = (self.c(w_m), self.c(d_m));
        let interior = self.interior();
        let cands = self.wall_cands(w, pref, true);
        let depth = self.c(APRON_M);
        let (side, u) = self.search(cands, |&(side, u)| {
            let f = Frame::on_side(&interior, side, u, 0);
            let mut v = vec![blocking(f.rect(w, d), top_m, goal)];
            if goal {
                v.extend(apron(&interior, &f, (w, d), depth));
            }
            v
        })?;
        let f = Frame::on_side(&interior, side, u, 0);
        Some((Spot::new(f, w, d, self.s()), side, u))
    }

    /// Hangs something `w_m` wide from `z0` to `z1` on a wall, centred at `near = (side, u)` if
    /// given (trying a little either side), anywhere otherwise.
    fn hang(
        &mut self,
        w_m: f64,
        z: (f64, f64),
        near: Option<(Side, i32)>,
    ) -> Option<(Spot, Side, i32)> {
        let w = self.c(w_m);
        let mut cands = match near {
            Some((side, uc)) => {
                (-4..=4).map(|k| (-f64::from(k).abs(), (side, uc - w / 2 + k))).collect()
            }
            None => self.wall_cands(w, Pref::Centre, false),
        };
        cands.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, (side, u)) in cands {
            if self.pl.try_hang(side, u, u + w, z.0, z.1) {
                let f = Frame::on_side(&self.interior(), side, u, 0);
                return Some((Spot::new(f, w, 1, self.s()), side, u));
            }
        }
        None
    }

    /// A framed picture on a free wall (above `near` if given).
    fn picture(&mut self, near: Option<(Side, i32, i32)>) {
        let (w_m, h_m) = match near {
            Some((_, a, b)) => {
                ((f64::from(b - a) * self.s() * 0.6).clamp(0.4, 1.2), self.rng.uniform(0.4, 0.7))
            }
            None => (self.rng.uniform(0.4, 1.0), self.rng.uniform(0.3, 0.7)),
        };
        let z0 = match near {
            Some((side, a, b)) => {
                let top = (a..b).map(|u| self.pl.wall_top(side, u)).fold(0.0, f64::max);
                (top + 0.25).max(1.2)
            }
            None => 1.5 - h_m / 2.0,
        };
        let z1 = (z0 + h_m).min(self.ceiling - 0.3);
        if z1 - z0 < 0.25 {
            return;
        }
        let at = near.map(|(side, a, b)| (side, i32::midpoint(a, b)));
        if let Some((spot, _, _)) = self.hang(w_m, (z0, z1), at) {
            models::picture(&mut self.p, &spot, &mut self.rng, z0, z1);
        }
    }

    /// A floor plant, preferably in a corner.
    fn floor_plant(&mut self, size_m: f64) {
        let size = self.rng.uniform(0.8, 1.2) * size_m;
        let height = self.rng.uniform(0.9, 1.6).min(self.ceiling - 0.3);
        if let Some((spot, _, _)) = self.against_wall(size, size, height, true, Pref::Corner) {
            models::plant(&mut self.p, &spot, &mut self.rng, 0.0, height);
        }
    }

    /// A small plant standing on a surface at height `z` within local `(u, v)` of `at`, kept
    /// only if approachable.
    fn small_plant_on(&mut self, at: &Spot, uv: (f64, f64), z: f64) {
        let s = self.s();
        let size = self.c(0.25);
        let (ax, ay) = at.world(s, uv.0, uv.1);
        let i = (ax / s).round() as i32 - size / 2;
        let j = (ay / s).round() as i32 - size / 2;
        let rect = Rect::new(i, j, i + size, j + size);
        if !self.interior().contains_rect(&rect) || !self.pl.try_goal(rect) {
            return;
        }
        let spot = self.spot(&rect, Dir::PosY);
        let height = self.rng.uniform(0.25, 0.4);
        models::plant(&mut self.p, &spot, &mut self.rng, z, height);
    }

    /// A rug over `rect` (clipped to the room). Rugs are one voxel thick, so there are none when
    /// a voxel is thicker than the 5 cm step the agent walks over.
    fn rug(&mut self, rect: Rect) {
        if self.s() > 0.05 + 1e-9 {
            return;
        }
        let r = rect.intersection(&self.interior());
        if r.width() >= self.c(0.5) && r.height() >= self.c(0.5) {
            let spot = self.spot(&r, Dir::PosY);
            models::rug(&mut self.p, &spot, &mut self.rng);
        }
    }

    fn shelving(&mut self) {
        let (w, h) =
            (self.rng.uniform(0.8, 1.2), self.rng.uniform(1.6, 2.0).min(self.ceiling - 0.4));
        if let Some((spot, _, _)) = self.against_wall(w, 0.35, h, false, Pref::Any) {
            models::shelving(&mut self.p, &spot, &mut self.rng, h);
        }
    }

    fn chest(&mut self) {
        let (w, h) = (self.rng.uniform(0.8, 1.1), self.rng.uniform(0.8, 1.0));
        if let Some((spot, side, u)) = self.against_wall(w, 0.45, h, false, Pref::Any) {
            models::chest_of_drawers(&mut self.p, &spot, &mut self.rng, h);
            if self.rng.chance(0.3) {
                let w_cells = self.c(w);
                self.picture(Some((side, u, u + w_cells)));
            }
        }
    }

    fn cabinet(&mut self, w: f64, d: f64, h: f64) -> Option<Spot> {
        let (spot, _, _) = self.against_wall(w, d, h, false, Pref::Corner)?;
        models::cabinet(&mut self.p, &spot, &mut self.rng, h);
        Some(spot)
    }

    fn armchair(&mut self) {
        if let Some((spot, _, _)) = self.against_wall(0.8, 0.8, 0.9, true, Pref::Corner) {
            let fabric = choose(pal::UPHOLSTERY, &mut self.rng, 8);
            models::sofa(&mut self.p, &spot, &mut self.rng, Category::Chair, fabric);
        }
    }

    fn floor_lamp(&mut self) {
        if let Some((spot, _, _)) = self.against_wall(0.35, 0.35, 1.85, false, Pref::Corner) {
            models::floor_lamp(&mut self.p, &spot, &mut self.rng);
        }
    }
}

/// Furnishes one room.
pub(crate) fn furnish(room: &mut Room<'_>, room_type: RoomType) {
    match room_type {
        RoomType::LivingRoom => living_room(room),
        RoomType::Bedroom => bedroom(room),
        RoomType::Bathroom => bathroom(room),
        RoomType::Kitchen => kitchen(room),
        RoomType::DiningRoom => dining_room(room),
        RoomType::Office => office(room),
        RoomType::Hallway => hallway(room),
    }
}

/// The tv, sofa and coffee table of a living room, as placed: all along-wall and depth values
/// in cells of the tv wall's frame.
#[derive(Debug, Clone, Copy)]
struct Lounge {
    side: Side,
    /// Centre of the group along the tv wall.
    uc: i32,
    /// Distance of the sofa's back from the tv wall.
    back: i32,
    with_table: bool,
    /// Sofa, tv stand and coffee table sizes (along the wall, away from it).
    sofa: (i32, i32),
    stand: (i32, i32),
    table: (i32, i32),
    /// Gap between the coffee table and the sofa.
    gap: i32,
}

impl Lounge {
    fn at(&self, interior: &Rect, u: i32, v: i32, (w, d): (i32, i32)) -> Rect {
        Frame::on_side(interior, self.side, u, v).rect(w, d)
    }

    fn stand_rect(&self, interior: &Rect) -> Rect {
        self.at(interior, self.uc - self.stand.0 / 2, 0, self.stand)
    }

    /// The middle of the stand, where the tv (a goal) stands.
    fn tv_rect(&self, interior: &Rect, half: i32) -> Rect {
        self.at(interior, self.uc - half, self.stand.1 / 2 - 2, (2 * half, 4))
    }

    fn sofa_rect(&self, interior: &Rect) -> Rect {
        self.at(interior, self.uc - self.sofa.0 / 2, self.back - self.sofa.1, self.sofa)
    }

    /// Distance of the coffee table's far edge from the tv wall.
    fn table_v(&self) -> i32 {
        self.back - self.sofa.1 - self.gap - self.table.1
    }

    fn table_rect(&self, interior: &Rect) -> Rect {
        self.at(interior, self.uc - self.table.0 / 2, self.table_v(), self.table)
    }
}

/// Finds a place for the tv, the sofa facing it and the coffee table, trying smaller sofas and
/// shorter viewing distances when the room is tight.
fn place_lounge(r: &mut Room<'_>) -> Option<Lounge> {
    let interior = r.interior();
    for (sofa_m, view) in
        [(r.rng.uniform(1.8, 2.4), (2.0, 2.8)), (1.6, (1.6, 2.4)), (1.4, (1.3, 1.8))]
    {
        let sofa = (r.c(sofa_m), r.cr(0.85, 0.95));
        let stand = (r.cr(1.2, 1.8).min(sofa.0), r.c(0.45));
        let table = (r.cr(0.9, 1.2).min(sofa.0 - r.c(0.4)), r.c(0.55));
        let (gap, walk) = (r.c(0.4), r.c(0.7));
        let step = r.c(0.1);
        let mut cands = Vec::new();
        for side in Side::ALL {
            let (len, depth) = (r.pl.walls.length(side), r.pl.walls.depth(side));
            let mut back = stand.1 + r.cr(view.0, view.1) + sofa.1;
            if depth - back < r.c(0.9) {
                back = depth;
            }
            let span = sofa.0.max(stand.0);
            if back > depth || span > len {
                continue;
            }
            let with_table = back - sofa.1 - gap - table.1 - stand.1 >= walk;
            for uc in (span / 2..=len - (span - span / 2)).step_by(step as usize) {
                let lenf = f64::from(len);
                let mut score =
                    -(f64::from(uc) - lenf / 2.0).abs() / lenf + r.rng.uniform(0.0, 0.4);
                if !r.pl.has_door(side) {
                    score += 0.3;
                }
                if back == depth {
                    score += 0.2;
                }
                for with_table in [with_table, false] {
                    let l = Lounge { side, uc, back, with_table, sofa, stand, table, gap };
                    cands.push((score + if with_table { 0.5 } else { 0.0 }, l));
                }
            }
        }
        let half = r.c(0.3);
        let depth = r.c(APRON_M);
        let pieces = |l: &Lounge| {
            let stand = l.stand_rect(&interior);
            let sofa = l.sofa_rect(&interior);
            let mut v = vec![
                blocking(stand, 1.4, false),
                goal_only(l.tv_rect(&interior, half)),
                blocking(sofa, 0.9, true),
            ];
            let facing = l.side.inward();
            v.extend(apron(&interior, &Frame::for_rect(&stand, facing), l.stand, depth));
            v.extend(apron(&interior, &Frame::for_rect(&sofa, facing.opposite()), l.sofa, depth));
            if l.with_table {
                v.push(blocking(l.table_rect(&interior), 0.45, false));
            }
            v
        };
        if let Some(l) = r.search(cands, pieces) {
            return Some(l);
        }
    }
    None
}

/// Draws a placed lounge and what goes with it: rug, armchair, floor lamp, picture.
fn draw_lounge(r: &mut Room<'_>, l: &Lounge) {
    let interior = r.interior();
    let inward = l.side.inward();
    if l.with_table && r.rng.chance(0.7) {
        let extra = r.c(0.35);
        let size = (l.table.0 + 2 * extra, l.table.1 + l.gap + 2 * extra);
        r.rug(l.at(&interior, l.uc - l.table.0 / 2 - extra, l.table_v() - extra, size));
    }
    let stand = r.spot(&l.stand_rect(&interior), inward);
    models::tv_on_stand(&mut r.p, &stand, &mut r.rng);
    let sofa_rect = l.sofa_rect(&interior);
    let sofa = r.spot(&sofa_rect, inward.opposite());
    let fabric = choose(pal::UPHOLSTERY, &mut r.rng, 8);
    models::sofa(&mut r.p, &sofa, &mut r.rng, Category::Sofa, fabric);
    if l.with_table {
        let spot = r.spot(&l.table_rect(&interior), inward);
        let wood = choose(pal::WOODS, &mut r.rng, 8);
        models::table(&mut r.p, &spot, wood, 0.42);
        if r.rng.chance(0.3) {
            r.small_plant_on(&spot, (spot.w / 2.0, spot.d / 2.0), 0.42);
        }
        if r.rng.chance(0.6) {
            lounge_armchair(r, l);
        }
    }
    if r.rng.chance(0.5) {
        let lw = r.c(0.35);
        let sw = l.sofa.0;
        let u = if r.rng.chance(0.5) { l.uc + sw - sw / 2 + 1 } else { l.uc - sw / 2 - 1 - lw };
        let rect = l.at(&interior, u, l.back - lw, (lw, lw));
        if r.pl.try_place(&[blocking(rect, 1.85, false)]) {
            let spot = r.spot(&rect, inward);
            models::floor_lamp(&mut r.p, &spot, &mut r.rng);
        }
    }
    if l.back == r.pl.walls.depth(l.side) && r.rng.chance(0.8) {
        let behind =
            r.pl.walls.touching(&sofa_rect, 0).into_iter().find(|t| t.0 == l.side.opposite());
        if let Some(wall) = behind {
            r.picture(Some(wall));
        }
    }
}

fn living_room(r: &mut Room<'_>) {
    if let Some(l) = place_lounge(r) {
        draw_lounge(r, &l);
    } else {
        // A cramped room: a sofa and a tv wherever they fit.
        if let Some((spot, _, _)) = r.against_wall(1.4, 0.85, 0.9, true, Pref::Centre) {
            let fabric = choose(pal::UPHOLSTERY, &mut r.rng, 8);
            models::sofa(&mut r.p, &spot, &mut r.rng, Category::Sofa, fabric);
        }
        stand_with_tv(r, None);
    }
    if r.rng.chance(0.7) {
        r.shelving();
    }
    if r.rng.chance(0.25) {
        let w = r.rng.uniform(1.2, 1.6);
        let ceiling = r.ceiling;
        if let Some((spot, _, _)) = r.against_wall(w, 0.4, ceiling, false, Pref::Centre) {
            models::fireplace(&mut r.p, &spot, &mut r.rng, ceiling);
        }
    }
    if r.rng.chance(0.9) {
        r.floor_plant(0.55);
    }
    if r.rng.chance(0.5) {
        r.floor_plant(0.45);
    }
    if r.rng.chance(0.3) {
        r.chest();
    }
    for _ in 0..r.rng.range_i32(1, 2) {
        r.picture(None);
    }
}

/// An armchair beside the coffee table, facing it.
fn lounge_armchair(r: &mut Room<'_>, l: &Lounge) {
    let interior = r.interior();
    let a = r.c(0.8);
    let v = l.table_v() + l.table.1 / 2 - a / 2;
    let clear = r.c(0.3);
    let cw = l.table.0;
    let u_axis = l.side.inward().clockwise();
    let options =
        [(l.uc + cw - cw / 2 + clear, u_axis.opposite()), (l.uc - cw / 2 - clear - a, u_axis)];
    let first = usize::from(r.rng.chance(0.5));
    for k in 0..2 {
        let (u, facing) = options[(first + k) % 2];
        let rect = Frame::on_side(&interior, l.side, u, v).rect(a, a);
        let mut pieces = vec![blocking(rect, 0.9, true)];
        pieces.extend(apron(&interior, &Frame::for_rect(&rect, facing), (a, a), r.c(0.2)));
        if r.pl.try_place(&pieces) {
            let spot = r.spot(&rect, facing);
            let fabric = choose(pal::UPHOLSTERY, &mut r.rng, 8);
            models::sofa(&mut r.p, &spot, &mut r.rng, Category::Chair, fabric);
            return;
        }
    }
}

/// Which nightstands go with a bed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stands {
    Both,
    Left,
    Right,
    Neither,
}

/// A bed `bw × bd` (cells) with its headboard against a wall and nightstands `ns` either side
/// when they fit; returns where it went.
fn place_bed(
    r: &mut Room<'_>,
    (bw, bd): (i32, i32),
    (nw, nd): (i32, i32),
) -> Option<(Side, i32, Stands)> {
    let interior = r.interior();
    let gap = 1;
    let step = r.c(0.1) as usize;
    let mut cands = Vec::new();
    for side in Side::ALL {
        let len = r.pl.walls.length(side);
        if bw > len {
            continue;
        }
        let door = if r.pl.has_door(side) { -0.3 } else { 0.0 };
        for u in (0..=len - bw).step_by(step) {
            let lenf = f64::from(len);
            let centred = -(f64::from(u) + f64::from(bw) / 2.0 - lenf / 2.0).abs() / lenf * 0.5;
            let left_ok = u - gap - nw >= 0;
            let right_ok = u + bw + gap + nw <= len;
            for (stands, bonus, ok) in [
                (Stands::Both, 1.0, left_ok && right_ok),
                (Stands::Left, 0.5, left_ok),
                (Stands::Right, 0.5, right_ok),
                (Stands::Neither, 0.0, true),
            ] {
                if ok {
                    let score = centred + bonus + door + r.rng.uniform(0.0, 0.3);
                    cands.push((score, (side, u, stands)));
                }
            }
        }
    }
    r.search(cands, |&(side, u, stands)| {
        let at = |u: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, 0).rect(w, d);
        let mut v = vec![blocking(at(u, bw, bd), 1.1, true)];
        if matches!(stands, Stands::Both | Stands::Left) {
            v.push(blocking(at(u - gap - nw, nw, nd), 0.95, false));
        }
        if matches!(stands, Stands::Both | Stands::Right) {
            v.push(blocking(at(u + bw + gap, nw, nd), 0.95, false));
        }
        v
    })
}

fn bedroom(r: &mut Room<'_>) {
    let interior = r.interior();
    let short = interior.width().min(interior.height());
    let double = short >= r.c(2.9) && r.rng.chance(0.85);
    let bw = if double { r.cr(1.4, 1.8) } else { r.cr(0.9, 1.2) };
    let bd = r.cr(2.0, 2.1);
    let (nw, nd) = (r.c(0.45), r.c(0.4));
    let gap = 1;
    let mut bed = (bw, bd);
    let mut found = place_bed(r, bed, (nw, nd));
    if found.is_none() {
        bed = (r.c(0.9), r.c(2.0));
        found = place_bed(r, bed, (nw, nd));
    }
    if let Some((side, u, stands)) = found {
        let (bw, bd) = bed;
        let at = |u: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, 0).rect(w, d);
        let inward = side.inward();
        if r.rng.chance(0.5) {
            let extra = r.c(0.3);
            r.rug(
                Frame::on_side(&interior, side, u - extra, bd / 2)
                    .rect(bw + 2 * extra, bd / 2 + r.c(0.6)),
            );
        }
        let bed = r.spot(&at(u, bw, bd), inward);
        let clothes = r.rng.chance(0.3);
        models::bed(&mut r.p, &bed, &mut r.rng, clothes);
        let wood = choose(pal::WOODS, &mut r.rng, 8);
        let lamp_left = r.rng.chance(0.5);
        if matches!(stands, Stands::Both | Stands::Left) {
            let spot = r.spot(&at(u - gap - nw, nw, nd), inward);
            let lamp = lamp_left || stands == Stands::Left || r.rng.chance(0.6);
            models::nightstand(&mut r.p, &spot, &mut r.rng, wood, lamp);
        }
        if matches!(stands, Stands::Both | Stands::Right) {
            let spot = r.spot(&at(u + bw + gap, nw, nd), inward);
            let lamp = !lamp_left || stands == Stands::Right || r.rng.chance(0.6);
            models::nightstand(&mut r.p, &spot, &mut r.rng, wood, lamp);
        }
        if r.rng.chance(0.8) {
            r.picture(Some((side, u, u + bw)));
        }
        if r.rng.chance(0.15) {
            bedroom_tv(r, side, u + bw / 2);
        }
    }
    if r.rng.chance(0.7) {
        let h = r.rng.uniform(1.9, 2.1).min(r.ceiling - 0.3);
        let w = r.rng.uniform(1.0, 1.6);
        r.cabinet(w, 0.6, h);
    }
    if r.rng.chance(0.6) {
        r.chest();
    }
    if r.rng.chance(0.3) {
        desk_group(r);
    }
    if r.rng.chance(0.2) {
        r.armchair();
    }
    if r.rng.chance(0.5) {
        r.floor_plant(0.45);
    }
    if r.rng.chance(0.4) {
        r.picture(None);
    }
}

/// A tv on a stand against a wall, centred near `near = (side, u)` if given; the tv (a goal)
/// is a strip in the middle of the stand.
fn stand_with_tv(r: &mut Room<'_>, near: Option<(Side, i32)>) {
    let interior = r.interior();
    let (tw, td) = (r.cr(1.0, 1.4), r.c(0.45));
    let cands: Vec<(f64, (Side, i32))> = match near {
        Some((side, uc)) => {
            (-10..=10).map(|k| (-f64::from(k).abs(), (side, uc - tw / 2 + k * 2))).collect()
        }
        None => r.wall_cands(tw, Pref::Centre, true),
    };
    let half = r.c(0.3);
    let depth = r.c(APRON_M);
    let found = r.search(cands, |&(side, u)| {
        let at = |u: i32, v: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, v).rect(w, d);
        let mut v = vec![
            blocking(at(u, 0, tw, td), 1.4, false),
            goal_only(at(u + tw / 2 - half, td / 2 - 2, 2 * half, 4)),
        ];
        v.extend(apron(&interior, &Frame::on_side(&interior, side, u, 0), (tw, td), depth));
        v
    });
    if let Some((side, u)) = found {
        let spot = r.spot(&Frame::on_side(&interior, side, u, 0).rect(tw, td), side.inward());
        models::tv_on_stand(&mut r.p, &spot, &mut r.rng);
    }
}

/// A tv on a stand on the wall opposite the bed, facing it.
fn bedroom_tv(r: &mut Room<'_>, bed_side: Side, bed_uc: i32) {
    let side = bed_side.opposite();
    // Along-wall coordinates run the other way on the opposite wall.
    let uc = r.pl.walls.length(side) - bed_uc;
    stand_with_tv(r, Some((side, uc)));
}

/// A desk against a wall with an office chair in front of it (a goal: its monitor).
fn desk_group(r: &mut Room<'_>) -> bool {
    let interior = r.interior();
    let (dw, dd) = (r.cr(1.2, 1.6), r.cr(0.6, 0.7));
    let cw = r.c(0.55);
    let mon = r.c(models::desk_monitor_depth(f64::from(dd) * r.s()));
    let offset = r.rng.range_i32(-2, 2);
    // One or two monitors (each a goal), as `u` spans in cells.
    let sw = r.cr(0.5, 0.6);
    let monitors = if f64::from(dw) * r.s() >= 1.4 && r.rng.chance(0.35) {
        vec![(dw / 2 - sw, dw / 2), (dw / 2 + 1, dw / 2 + 1 + sw)]
    } else {
        vec![(dw / 2 - sw / 2, dw / 2 - sw / 2 + sw)]
    };
    let walls = r.wall_cands(dw, Pref::Any, true);
    let mut cands: Vec<(f64, (Side, i32, bool))> =
        walls.iter().map(|&(s, (side, u))| (s + 0.5, (side, u, true))).collect();
    cands.extend(walls.iter().map(|&(s, (side, u))| (s - 0.5, (side, u, false))));
    let room_in_front = r.c(0.6);
    let found = r.search(cands, |&(side, u, with_chair)| {
        let at = |u: i32, v: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, v).rect(w, d);
        let mut v = vec![blocking(at(u, 0, dw, dd), 1.2, false)];
        v.extend(monitors.iter().map(|&(a, b)| goal_only(at(u + a, 0, b - a, mon))));
        if with_chair {
            v.push(blocking(at(u + dw / 2 - cw / 2 + offset, dd, cw, cw), 1.0, true));
        } else {
            let f = Frame::on_side(&interior, side, u, 0);
            v.extend(apron(&interior, &f, (dw, dd), room_in_front));
        }
        v
    });
    let Some((side, u, with_chair)) = found else { return false };
    let at = |u: i32, v: i32, w: i32, d: i32| Frame::on_side(&interior, side, u, v).rect(w, d);
    let spot = r.spot(&at(u, 0, dw, dd), side.inward());
    let s = r.s();
    let spans: Vec<(f64, f64)> =
        monitors.iter().map(|&(a, b)| (f64::from(a) * s, f64::from(b) * s)).collect();
    models::desk(&mut r.p, &spot, &mut r.rng, &spans);
    if with_chair {
        let spot = r.spot(&at(u + dw / 2 - cw / 2 + offset, dd, cw, cw), side.inward().opposite());
        models::office_chair(&mut r.p, &spot, &mut r.rng);
    }
    true
}

fn bathroom(r: &mut Room<'_>) {
    // The toilet's footprint keeps 0.1 m free either side when it can.
    for width in [0.6, 0.5, 0.4] {
        if let Some((spot, _, _)) = r.against_wall(width, 0.7, 0.85, true, Pref::Any) {
            models::toilet(&mut r.p, &spot, &mut r.rng);
            break;
        }
    }
    if !(r.rng.chance(0.8) && bathtub(r)) {
        shower(r);
    }
    let vw = r.rng.uniform(0.6, 0.9);
    for width in [vw, 0.5] {
        if let Some((spot, _, _)) = r.against_wall(width, 0.5, 1.1, false, Pref::Any) {
            models::vanity(&mut r.p, &spot, &mut r.rng);
            break;
        }
    }
    for _ in 0..r.rng.range_i32(1, 2) {
        let w = r.rng.uniform(0.4, 0.5);
        let z0 = r.rng.uniform(0.95, 1.1);
        if let Some((spot, _, _)) = r.hang(w, (z0, z0 + 0.6), None) {
            models::towel(&mut r.p, &spot, &mut r.rng, z0, z0 + 0.6);
        }
    }
    if r.rng.chance(0.3) {
        let h = r.rng.uniform(1.6, 1.9);
        let w = r.rng.uniform(0.4, 0.6);
        r.cabinet(w, 0.35, h);
    }
    if r.rng.chance(0.2) {
        r.floor_plant(0.35);
    }
}

fn bathtub(r: &mut Room<'_>) -> bool {
    let interior = r.interior();
    let d = r.cr(0.7, 0.75);
    let mut cands = Vec::new();
    for side in Side::ALL {
        let len = r.pl.walls.length(side);
        // Wall to wall when the room is just a bathtub wide.
        let w = if len >= r.c(1.5) && len <= r.c(1.8) { len } else { r.cr(1.5, 1.7) };
        if w > len {
            continue;
        }
        let jitter = r.rng.uniform(0.0, 0.3);
        cands.push((1.0 + jitter, (side, 0, w)));
        cands.push((1.0 + jitter - 0.1, (side, len - w, w)));
    }
    let found = r.search(cands, |&(side, u, w)| {
        vec![blocking(Frame::on_side(&interior, side, u, 0).rect(w, d), 0.75, false)]
    });
    let Some((side, u, w)) = found else { return false };
    let rect = Frame::on_side(&interior, side, u, 0).rect(w, d);
    let spot = r.spot(&rect, side.inward());
    models::bathtub(&mut r.p, &spot);
    if r.rng.chance(0.5) {
        let mw = r.c(0.8);
        r.rug(Frame::on_side(&interior, side, u + w / 2 - mw / 2, d + 1).rect(mw, r.c(0.5)));
    }
    true
}

fn shower(r: &mut Room<'_>) -> bool {
    let interior = r.interior();
    for size in [0.9, 0.8] {
        let w = r.c(size);
        let mut cands = Vec::new();
        for side in Side::ALL {
            let len = r.pl.walls.length(side);
            if w > len {
                continue;
            }
            cands.push((r.rng.unit(), (side, 0)));
            cands.push((r.rng.unit(), (side, len - w)));
        }
        let found = r.search(cands, |&(side, u)| {
            vec![blocking(Frame::on_side(&interior, side, u, 0).rect(w, w), 2.0, false)]
        });
        if let Some((side, u)) = found {
            let spot = r.spot(&Frame::on_side(&interior, side, u, 0).rect(w, w), side.inward());
            models::shower(&mut r.p, &spot, u == 0);
            return true;
        }
    }
    false
}

/// Splits `len` cells of counter into modules `(kind, u0, u1)` (cells): a sink and a stove when
/// they fit, base cabinets of at most 0.6 m in between.
fn counter_modules(r: &mut Room<'_>, len: i32, sink: bool, stove: bool) -> Vec<(Module, i32, i32)> {
    let mut special = Vec::new();
    let (sw, tw) = (r.c(0.8), r.c(0.6));
    let mut rest = len;
    if sink && rest >= sw + r.c(0.3) {
        special.push((Module::Sink, sw));
        rest -= sw;
    }
    if stove && rest >= tw + r.c(0.3) {
        special.push((Module::Stove, tw));
        rest -= tw;
    }
    r.rng.shuffle(&mut special);
    // Base cabinet lengths before, between and after the special modules.
    let slots = special.len() + 1;
    let mut parts = vec![0; slots];
    let unit = r.c(0.3);
    let mut left = rest;
    while left >= unit {
        let i = r.rng.below(slots as u64) as usize;
        parts[i] += unit;
        left -= unit;
    }
    parts[slots - 1] += left;
    let mut out = Vec::new();
    let mut u = 0;
    let max_base = r.c(0.6);
    for (i, &part) in parts.iter().enumerate() {
        let mut p = part;
        while p > 0 {
            let w = if p > max_base + unit / 2 { max_base } else { p };
            out.push((Module::Base, u, u + w));
            u += w;
            p -= w;
        }
        if let Some(&(kind, w)) = special.get(i) {
            out.push((kind, u, u + w));
            u += w;
        }
    }
    out
}

/// Where a counter run went.
#[derive(Debug, Clone, Copy)]
struct Run {
    side: Side,
    u: i32,
    len: i32,
}

fn kitchen(r: &mut Room<'_>) {
    let style = models::KitchenStyle::new(&mut r.rng);
    let interior = r.interior();
    let d = r.c(0.6);
    let fw = r.c(0.7);
    let want = r.cr(1.8, 3.6);
    let fridge_h = r.rng.uniform(1.75, 1.95).min(r.ceiling - 0.3);
    let mut cands = Vec::new();
    for side in Side::ALL {
        let len = r.pl.walls.length(side);
        for fridge in [0, 1, 2] {
            let f = if fridge == 0 { 0 } else { fw };
            let run = want.min(len - f);
            if run < r.c(1.2) {
                continue;
            }
            let score = f64::from(run) / f64::from(want)
                + if fridge > 0 { 0.5 } else { 0.0 }
                + r.rng.uniform(0.0, 0.3);
            let door = if r.pl.has_door(side) { 0.2 } else { 0.0 };
            cands.push((score - door, (side, 0, run, fridge)));
            cands.push((score - door - 0.05, (side, len - run - f, run, fridge)));
        }
    }
    // fridge: 0 none, 1 before the run (at u), 2 after it.
    let pieces = |&(side, u, run, fridge): &(Side, i32, i32, i32)| {
        let at = |u: i32, w: i32, h: i32| Frame::on_side(&interior, side, u, 0).rect(w, h);
        match fridge {
            1 => vec![
                blocking(at(u, fw, d), fridge_h, false),
                blocking(at(u + fw, run, d), 1.1, false),
            ],
            2 => vec![
                blocking(at(u, run, d), 1.1, false),
                blocking(at(u + run, fw, d), fridge_h, false),
            ],
            _ => vec![blocking(at(u, run, d), 1.1, false)],
        }
    };
    let mut first = None;
    if let Some((side, u, run, fridge)) = r.search(cands, pieces) {
        let start = if fridge == 1 { u + fw } else { u };
        if fridge > 0 {
            let fu = if fridge == 1 { u } else { u + run };
            let spot = r.spot(&Frame::on_side(&interior, side, fu, 0).rect(fw, d), side.inward());
            models::refrigerator(&mut r.p, &spot, &mut r.rng, fridge_h);
        }
        let modules = counter_modules(r, run, true, true);
        draw_run(r, &style, Run { side, u: start, len: run }, &modules);
        first = Some(Run { side, u: start, len: run });
    }
    if let Some(run) = first
        && r.rng.chance(0.6)
    {
        second_run(r, &style, run, d);
    }
    let area = f64::from(interior.width() * interior.height()) * r.s() * r.s();
    if area > 14.0 && r.rng.chance(0.35) {
        island_group(r, &style);
    } else if r.rng.chance(0.6) {
        let (tw, td) = (r.rng.uniform(0.8, 1.2), r.rng.uniform(0.7, 0.8));
        table_group(r, (tw, td), 2, false);
    }
    if r.rng.chance(0.3) {
        r.floor_plant(0.45);
    }
    if r.rng.chance(0.3) {
        r.picture(None);
    }
}

fn draw_run(
    r: &mut Room<'_>,
    style: &models::KitchenStyle,
    run: Run,
    modules: &[(Module, i32, i32)],
) {
    let interior = r.interior();
    let s = r.s();
    let d = r.c(0.6);
    let f = Frame::on_side(&interior, run.side, run.u, 0);
    let spot = Spot::new(f, run.len, d, s);
    let metres: Vec<(Module, f64, f64)> =
        modules.iter().map(|&(k, a, b)| (k, f64::from(a) * s, f64::from(b) * s)).collect();
    models::counter_run(&mut r.p, &spot, &metres, style);
    let top = (r.ceiling - 0.3).min(2.2);
    for &(kind, a, b) in modules {
        let (ua, ub) = (run.u + a, run.u + b);
        let (fa, fb) = (f64::from(a) * s, f64::from(b) * s);
        match kind {
            Module::Stove => {
                if r.pl.try_hang(run.side, ua, ub, 1.5, r.ceiling) {
                    let ceiling = r.ceiling;
                    models::range_hood(&mut r.p, &spot, (fa, fb), 1.5, ceiling);
                }
            }
            Module::Base | Module::Sink => {
                if r.pl.try_hang(run.side, ua, ub, 1.45, top) {
                    models::wall_cabinet(&mut r.p, &spot, (fa, fb), (1.45, top), style);
                } else if kind == Module::Base && r.rng.chance(0.3) {
                    r.small_plant_on(&spot, (f64::midpoint(fa, fb), 0.15), 0.9);
                }
            }
        }
    }
}

/// A second counter run round a corner of the first.
fn second_run(r: &mut Room<'_>, style: &models::KitchenStyle, first: Run, d: i32) {
    let interior = r.interior();
    let (start_side, end_side) = first.side.neighbours();
    let len_first = r.pl.walls.length(first.side);
    let mut cands = Vec::new();
    let want = r.cr(1.2, 2.4);
    for (side, at_start) in [(start_side, true), (end_side, false)] {
        let len = r.pl.walls.length(side);
        // The corner shared with the first run's wall: the neighbour's end for the start side.
        let touches = if at_start { first.u == 0 } else { first.u + first.len == len_first };
        let run = want.min(len - if touches { d } else { 0 });
        if run < r.c(0.9) {
            continue;
        }
        // Leave the corner square to the first run when it reaches the corner; otherwise take it.
        let skip = if touches { d } else { 0 };
        let u = if at_start { len - skip - run } else { skip };
        cands.push((if touches { 1.0 } else { 0.5 } + r.rng.uniform(0.0, 0.2), (side, u, run)));
    }
    let found = r.search(cands, |&(side, u, run)| {
        vec![blocking(Frame::on_side(&interior, side, u, 0).rect(run, d), 1.1, false)]
    });
    if let Some((side, u, run)) = found {
        let modules = counter_modules(r, run, false, false);
        draw_run(r, style, Run { side, u, len: run }, &modules);
    }
}

/// A kitchen island with stools along its overhang.
fn island_group(r: &mut Room<'_>, style: &models::KitchenStyle) {
    let interior = r.interior();
    let (iw, id) = (r.cr(1.2, 1.8), r.cr(0.8, 0.9));
    let sw = r.c(0.35);
    let n = ((f64::from(iw) * r.s() / 0.6).floor() as i32).clamp(1, 3);
    let mut cands = Vec::new();
    let step = r.c(0.2);
    for facing in [Dir::PosY, Dir::NegY, Dir::PosX, Dir::NegX] {
        for y in (interior.y0..interior.y1).step_by(step as usize) {
            for x in (interior.x0..interior.x1).step_by(step as usize) {
                let cx = f64::from(interior.x0 + interior.x1) / 2.0;
                let cy = f64::from(interior.y0 + interior.y1) / 2.0;
                let dist = (f64::from(x) - cx).hypot(f64::from(y) - cy)
                    / f64::from(interior.width().max(interior.height()));
                cands.push((-dist + r.rng.uniform(0.0, 0.2), (x, y, facing)));
            }
        }
    }
    let layout = |&(x, y, facing): &(i32, i32, Dir)| {
        let f = Frame { ox: x, oy: y, facing };
        let mut v = vec![(f.rect(iw, id), facing)];
        for i in 0..n {
            let u = iw * (2 * i + 1) / (2 * n) - sw / 2;
            v.push((
                Frame { ox: f.corner(u, id).0, oy: f.corner(u, id).1, facing }.rect(sw, sw),
                facing.opposite(),
            ));
        }
        v
    };
    let found = r
        .search(cands, |c| layout(c).iter().map(|&(rect, _)| blocking(rect, 0.9, false)).collect());
    if let Some(c) = found {
        for (i, (rect, facing)) in layout(&c).into_iter().enumerate() {
            let spot = r.spot(&rect, facing);
            if i == 0 {
                models::island(&mut r.p, &spot, style);
            } else {
                models::stool(&mut r.p, &spot, &mut r.rng, 0.65);
            }
        }
    }
}

/// A table with chairs around it (`per_side` along each long side, maybe one at each end),
/// near the middle of the room; fewer chairs are tried when they do not fit.
fn table_group(r: &mut Room<'_>, size_m: (f64, f64), per_side: i32, ends: bool) -> Option<Rect> {
    let interior = r.interior();
    let (tw, td) = (r.c(size_m.0), r.c(size_m.1));
    let (cw, cd) = (r.c(0.45), r.c(0.45));
    let step = r.c(0.15);
    let long_x = interior.width() >= interior.height();
    let mut configs = vec![(per_side, ends)];
    if ends {
        configs.push((per_side, false));
    }
    for n in (1..per_side).rev() {
        configs.push((n, false));
    }
    let wood = choose(pal::WOODS, &mut r.rng, 8);
    let seat = if r.rng.chance(0.5) { wood } else { choose(pal::UPHOLSTERY, &mut r.rng, 8) };
    for (n, ends) in configs {
        let mut cands = Vec::new();
        for along_x in [long_x, !long_x] {
            let (gw, gh) = if along_x { (tw, td) } else { (td, tw) };
            for y in (interior.y0..=interior.y1 - gh).step_by(step as usize) {
                for x in (interior.x0..=interior.x1 - gw).step_by(step as usize) {
                    let cx = f64::from(x) + f64::from(gw) / 2.0
                        - f64::from(interior.x0 + interior.x1) / 2.0;
                    let cy = f64::from(y) + f64::from(gh) / 2.0
                        - f64::from(interior.y0 + interior.y1) / 2.0;
                    let dist = cx.hypot(cy) / f64::from(interior.width().max(interior.height()));
                    let pref = if along_x == long_x { 0.2 } else { 0.0 };
                    cands.push((pref - dist + r.rng.uniform(0.0, 0.15), (x, y, along_x)));
                }
            }
        }
        let layout = |&(x, y, along_x): &(i32, i32, bool)| {
            table_layout((x, y, along_x), (tw, td), (cw, cd), n, ends)
        };
        let found =
            r.search(cands, |c| {
                layout(c)
                    .iter()
                    .enumerate()
                    .map(|(i, &(rect, _))| {
                        if i == 0 { blocking(rect, 0.8, false) } else { blocking(rect, 0.95, true) }
                    })
                    .collect()
            });
        if let Some(c) = found {
            let pieces = layout(&c);
            let table_rect = pieces[0].0;
            for (i, (rect, facing)) in pieces.into_iter().enumerate() {
                let spot = r.spot(&rect, facing);
                if i == 0 {
                    models::table(&mut r.p, &spot, wood, 0.75);
                } else {
                    models::chair(&mut r.p, &spot, wood, seat);
                }
            }
            return Some(table_rect);
        }
    }
    None
}

/// Table rect and chairs `(rect, facing)` for a table at `(x, y)` with its long side along x
/// (`along_x`) or y.
fn table_layout(
    (x, y, along_x): (i32, i32, bool),
    (tw, td): (i32, i32),
    (cw, cd): (i32, i32),
    n: i32,
    ends: bool,
) -> Vec<(Rect, Dir)> {
    let mut out = Vec::new();
    if along_x {
        let t = Rect::new(x, y, x + tw, y + td);
        out.push((t, Dir::PosY));
        for i in 0..n {
            let cx = x + tw * (2 * i + 1) / (2 * n) - cw / 2;
            out.push((Rect::new(cx, y + td, cx + cw, y + td + cd), Dir::NegY));
            out.push((Rect::new(cx, y - cd, cx + cw, y), Dir::PosY));
        }
        if ends {
            let cy = y + td / 2 - cw / 2;
            out.push((Rect::new(x - cd, cy, x, cy + cw), Dir::PosX));
            out.push((Rect::new(x + tw, cy, x + tw + cd, cy + cw), Dir::NegX));
        }
    } else {
        let t = Rect::new(x, y, x + td, y + tw);
        out.push((t, Dir::PosX));
        for i in 0..n {
            let cy = y + tw * (2 * i + 1) / (2 * n) - cw / 2;
            out.push((Rect::new(x + td, cy, x + td + cd, cy + cw), Dir::NegX));
            out.push((Rect::new(x - cd, cy, x, cy + cw), Dir::PosX));
        }
        if ends {
            let cx = x + td / 2 - cw / 2;
            out.push((Rect::new(cx, y - cd, cx + cw, y), Dir::PosY));
            out.push((Rect::new(cx, y + tw, cx + cw, y + tw + cd), Dir::NegY));
        }
    }
    out
}

fn dining_room(r: &mut Room<'_>) {
    let tw = r.rng.uniform(1.2, 1.8);
    let td = r.rng.uniform(0.8, 1.0);
    let per_side = ((tw / 0.6).floor() as i32).max(1);
    let ends = r.rng.chance(0.6);
    let rug = r.rng.chance(0.4);
    if let Some(table) = table_group(r, (tw, td), per_side, ends) {
        let s = r.s();
        let centre =
            (f64::from(table.x0 + table.x1) * s / 2.0, f64::from(table.y0 + table.y1) * s / 2.0);
        if r.rng.chance(0.7) {
            let z = (r.ceiling - 0.85).max(1.6);
            let ceiling = r.ceiling;
            models::pendant_lamp(&mut r.p, &mut r.rng, centre, z, ceiling);
        }
        if r.rng.chance(0.3) {
            let spot = r.spot(&table, Dir::PosY);
            r.small_plant_on(&spot, (spot.w / 2.0, spot.d / 2.0), 0.75);
        }
        if rug {
            r.rug(table.expand(r.c(0.75)));
        }
    }
    if r.rng.chance(0.8) {
        let w = r.rng.uniform(1.2, 1.8);
        if let Some(spot) = r.cabinet(w, 0.45, 0.85)
            && r.rng.chance(0.4)
        {
            r.small_plant_on(&spot, (spot.w * 0.25, spot.d / 2.0), 0.85);
        }
    }
    if r.rng.chance(0.3) {
        r.shelving();
    }
    if r.rng.chance(0.7) {
        r.floor_plant(0.5);
    }
    if r.rng.chance(0.3) {
        r.floor_plant(0.4);
    }
    for _ in 0..r.rng.range_i32(1, 2) {
        r.picture(None);
    }
}

fn office(r: &mut Room<'_>) {
    desk_group(r);
    r.shelving();
    if r.rng.chance(0.5) {
        r.shelving();
    }
    if r.rng.chance(0.7) {
        r.floor_plant(0.45);
    }
    if r.rng.chance(0.25) {
        if let Some((spot, _, _)) = r.against_wall(1.5, 0.85, 0.9, true, Pref::Any) {
            let fabric = choose(pal::UPHOLSTERY, &mut r.rng, 8);
            models::sofa(&mut r.p, &spot, &mut r.rng, Category::Sofa, fabric);
        }
    } else if r.rng.chance(0.4) {
        r.armchair();
    }
    if r.rng.chance(0.4) {
        r.cabinet(0.8, 0.5, 1.2);
    }
    if r.rng.chance(0.4) {
        r.floor_lamp();
    }
    if r.rng.chance(0.6) {
        r.picture(None);
    }
}

fn hallway(r: &mut Room<'_>) {
    let interior = r.interior();
    let narrow = interior.width().min(interior.height());
    if r.rng.chance(0.6) {
        r.floor_plant(0.4);
    }
    if narrow >= r.c(1.4) && r.rng.chance(0.5) {
        let w = r.rng.uniform(1.0, 1.4);
        if let Some((spot, _, _)) = r.against_wall(w, 0.4, 0.5, false, Pref::Any) {
            models::bench(&mut r.p, &spot, &mut r.rng);
        }
    } else if narrow >= r.c(1.4) && r.rng.chance(0.3) {
        r.chest();
    }
    for _ in 0..r.rng.range_i32(1, 3) {
        r.picture(None);
    }
    if r.rng.chance(0.3) {
        let inset = r.c(0.25);
        let along_x = interior.width() >= interior.height();
        let rect = if along_x {
            Rect::new(
                interior.x0 + r.c(0.5),
                interior.y0 + inset,
                interior.x1 - r.c(0.5),
                interior.y1 - inset,
            )
        } else {
            Rect::new(
                interior.x0 + inset,
                interior.y0 + r.c(0.5),
                interior.x1 - inset,
                interior.y1 - r.c(0.5),
            )
        };
        r.rug(rect);
    }
}
