//! The furnishing context of one room ([`Room`]) and the placement helpers the room recipes
//! share: candidate positions along walls, best-first search, hanging things on walls, and the
//! small pieces every room may get (plants, rugs, shelves, chests, cabinets, pictures, lamps).
//!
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
use crate::house::decor;
use crate::house::frame::{Dir, Frame, Rect, Side};
use crate::house::living::{bedroom, hallway, living_room, office};
use crate::house::models::{self, Spot};
use crate::house::paint::Painter;
use crate::house::palette::{self as pal, choose};
use crate::house::placer::{Footprint, Placer};
use crate::house::service::{bathroom, dining_room, kitchen};
use crate::rng::Rng;

/// Most connectivity checks spent on one item before giving up on it.
pub(crate) const MAX_CHECKS: usize = 40;

/// Where along a wall an item prefers to stand.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Pref {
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

pub(crate) fn blocking(rect: Rect, top_m: f64, goal: bool) -> Footprint {
    Footprint { rect, top_m, blocking: true, goal, keep_clear: false }
}

pub(crate) fn goal_only(rect: Rect) -> Footprint {
    Footprint { rect, top_m: 0.0, blocking: false, goal: true, keep_clear: false }
}

/// Depth of the zone kept free in front of a goal object (metres), so that it is not walled in
/// by other furniture and can be seen.
pub(crate) const APRON_M: f64 = 0.3;

/// The zone in front of a piece `w × d` (cells) standing in frame `f`, `depth` cells deep,
/// clipped to `interior` (`None` if nothing is left).
pub(crate) fn apron(
    interior: &Rect,
    f: &Frame,
    (w, d): (i32, i32),
    depth: i32,
) -> Option<Footprint> {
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
    pub(crate) fn s(&self) -> f64 {
        self.p.s
    }

    /// Metres to cells (rounded, at least one).
    pub(crate) fn c(&self, m: f64) -> i32 {
        ((m / self.p.s).round() as i32).max(1)
    }

    /// A random length in `[lo, hi)` metres, in cells.
    pub(crate) fn cr(&mut self, lo: f64, hi: f64) -> i32 {
        let m = self.rng.uniform(lo, hi);
        self.c(m)
    }

    pub(crate) fn interior(&self) -> Rect {
        self.pl.walls.interior
    }

    pub(crate) fn spot(&self, rect: &Rect, facing: Dir) -> Spot {
        let (w, d) = Frame::local_size(rect, facing);
        Spot::new(Frame::for_rect(rect, facing), w, d, self.s())
    }

    /// Tries candidates best first; returns the first accepted one.
    pub(crate) fn search<T: Copy>(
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
    pub(crate) fn wall_cands(
        &mut self,
        w: i32,
        pref: Pref,
        avoid_doors: bool,
    ) -> Vec<(f64, (Side, i32))> {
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
    pub(crate) fn against_wall(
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
    pub(crate) fn hang(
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
    pub(crate) fn picture(&mut self, near: Option<(Side, i32, i32)>) {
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
            decor::picture(&mut self.p, &spot, &mut self.rng, z0, z1);
        }
    }

    /// A floor plant, preferably in a corner.
    pub(crate) fn floor_plant(&mut self, size_m: f64) {
        let size = self.rng.uniform(0.8, 1.2) * size_m;
        let height = self.rng.uniform(0.9, 1.6).min(self.ceiling - 0.3);
        if let Some((spot, _, _)) = self.against_wall(size, size, height, true, Pref::Corner) {
            decor::plant(&mut self.p, &spot, &mut self.rng, 0.0, height);
        }
    }

    /// A small plant standing on a surface at height `z` within local `(u, v)` of `at`, kept
    /// only if approachable.
    pub(crate) fn small_plant_on(&mut self, at: &Spot, uv: (f64, f64), z: f64) {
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
        decor::plant(&mut self.p, &spot, &mut self.rng, z, height);
    }

    /// A rug over `rect` (clipped to the room). Rugs are one voxel thick, so there are none when
    /// a voxel is thicker than the 5 cm step the agent walks over.
    pub(crate) fn rug(&mut self, rect: Rect) {
        if self.s() > 0.05 + 1e-9 {
            return;
        }
        let r = rect.intersection(&self.interior());
        if r.width() >= self.c(0.5) && r.height() >= self.c(0.5) {
            let spot = self.spot(&r, Dir::PosY);
            decor::rug(&mut self.p, &spot, &mut self.rng);
        }
    }

    pub(crate) fn shelving(&mut self) {
        let (w, h) =
            (self.rng.uniform(0.8, 1.2), self.rng.uniform(1.6, 2.0).min(self.ceiling - 0.4));
        if let Some((spot, _, _)) = self.against_wall(w, 0.35, h, false, Pref::Any) {
            models::shelving(&mut self.p, &spot, &mut self.rng, h);
        }
    }

    pub(crate) fn chest(&mut self) {
        let (w, h) = (self.rng.uniform(0.8, 1.1), self.rng.uniform(0.8, 1.0));
        if let Some((spot, side, u)) = self.against_wall(w, 0.45, h, false, Pref::Any) {
            models::chest_of_drawers(&mut self.p, &spot, &mut self.rng, h);
            if self.rng.chance(0.3) {
                let w_cells = self.c(w);
                self.picture(Some((side, u, u + w_cells)));
            }
        }
    }

    pub(crate) fn cabinet(&mut self, w: f64, d: f64, h: f64) -> Option<Spot> {
        let (spot, _, _) = self.against_wall(w, d, h, false, Pref::Corner)?;
        models::cabinet(&mut self.p, &spot, &mut self.rng, h);
        Some(spot)
    }

    pub(crate) fn armchair(&mut self) {
        if let Some((spot, _, _)) = self.against_wall(0.8, 0.8, 0.9, true, Pref::Corner) {
            let fabric = choose(pal::UPHOLSTERY, &mut self.rng, 8);
            models::sofa(&mut self.p, &spot, &mut self.rng, Category::Chair, fabric);
        }
    }

    pub(crate) fn floor_lamp(&mut self) {
        if let Some((spot, _, _)) = self.against_wall(0.35, 0.35, 1.85, false, Pref::Corner) {
            decor::floor_lamp(&mut self.p, &spot, &mut self.rng);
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
