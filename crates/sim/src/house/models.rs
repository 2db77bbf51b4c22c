//! Voxel models of furniture, each drawn in a local frame ([`Spot`]): `u` across the object's
//! front (0 to `w`), `v` from its back (0, usually against a wall) to its front (`d`), `z` up
//! from the floor. Every model stays inside its footprint `[0, w) × [0, d)`, so the placer's
//! footprint covers all of its voxels.
//!
//! The shapes are chosen so a vision-language model can tell them apart in a 640×480 render:
//! a bed is a wooden frame with a headboard, a white mattress, pillows and a coloured blanket;
//! a sofa a low fabric seat with a backrest, armrests and cushions; a chair four thin legs, a
//! seat at 0.45 m and a backrest; a toilet a white bowl with a tank and a raised lid; a plant a
//! terracotta pot under a blob of leaves; a tv a thin dark screen in a bezel on a stand.

use crate::category::Category;
use crate::house::frame::Frame;
use crate::house::paint::Painter;
use crate::house::palette::{self as pal, choose};
use crate::rng::Rng;
use crate::scene::{InstanceId, Material, Texture};

/// Where a model goes: its frame and footprint size (metres).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Spot {
    pub(crate) f: Frame,
    pub(crate) w: f64,
    pub(crate) d: f64,
}

impl Spot {
    pub(crate) fn new(f: Frame, w_cells: i32, d_cells: i32, s: f64) -> Spot {
        Spot { f, w: f64::from(w_cells) * s, d: f64::from(d_cells) * s }
    }

    /// World xy (metres) of local `(u, v)`.
    pub(crate) fn world(&self, s: f64, u: f64, v: f64) -> (f64, f64) {
        self.f.world(s, u, v)
    }
}

pub(crate) fn darker(m: Material, by: u8) -> Material {
    Material::new(m.color.map(|c| c.saturating_sub(by)), m.texture)
}

pub(crate) fn lighter(m: Material, by: u8) -> Material {
    Material::new(m.color.map(|c| c.saturating_add(by)), m.texture)
}

/// Draws a box in the spot's frame.
pub(crate) fn part(
    p: &mut Painter<'_>,
    id: InstanceId,
    m: Material,
    at: &Spot,
    lo: [f64; 3],
    hi: [f64; 3],
) {
    p.part(id, m, &at.f, lo, hi);
}

/// Four square legs of side `t` at the corners of `[u0, u1) × [v0, v1)`, from `z0` to `z1`.
pub(crate) fn legs(
    p: &mut Painter<'_>,
    id: InstanceId,
    m: Material,
    at: &Spot,
    uv: [f64; 4],
    t: f64,
    z: (f64, f64),
) {
    let [u0, v0, u1, v1] = uv;
    for (u, v) in [(u0, v0), (u1 - t, v0), (u0, v1 - t), (u1 - t, v1 - t)] {
        part(p, id, m, at, [u, v, z.0], [u + t, v + t, z.1]);
    }
}

/// A bed: wooden frame and headboard at `v = 0`, mattress, pillows, blanket; maybe a pile of
/// clothes (a separate object) on the blanket.
pub(crate) fn bed(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, clothes: bool) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Bed);
    let wood = choose(pal::WOODS, rng, 8);
    let head = if rng.chance(0.4) { choose(pal::UPHOLSTERY, rng, 8) } else { wood };
    let blanket = choose(pal::BLANKETS, rng, 10);
    let pillow = if rng.chance(0.7) { pal::MATTRESS } else { choose(pal::ACCENTS, rng, 8) };
    let head_h = rng.uniform(0.9, 1.1);
    part(p, id, wood, at, [0.0, 0.0, 0.0], [w, d, 0.3]);
    part(p, id, head, at, [0.0, 0.0, 0.0], [w, 2.0 * s, head_h]);
    part(p, id, pal::MATTRESS, at, [s, 2.0 * s, 0.3], [w - s, d - s, 0.5]);
    // The blanket hangs over the sides and the foot, one voxel proud of the mattress.
    let fold = rng.uniform(0.55, 0.8);
    part(p, id, blanket, at, [0.0, fold, 0.3], [w, d, 0.55]);
    part(p, id, lighter(blanket, 30), at, [0.0, fold, 0.55], [w, fold + 2.0 * s, 0.55 + s]);
    let n = if w >= 1.3 { 2 } else { 1 };
    let pw = (w - 0.2 - 0.1 * f64::from(n - 1)) / f64::from(n);
    for i in 0..n {
        let u0 = 0.1 + f64::from(i) * (pw + 0.1);
        part(p, id, pillow, at, [u0, 3.0 * s, 0.5], [u0 + pw, 0.45, 0.6]);
    }
    if clothes {
        let c = p.object(Category::Clothes);
        let u0 = rng.uniform(0.1, (w - 0.5).max(0.1));
        let v0 = (d - 0.6).max(fold + 0.1);
        for layer in 0..3 {
            let m = choose(pal::TEXTILES, rng, 10);
            let z0 = 0.55 + f64::from(layer) * s;
            let inset = f64::from(layer) * 0.02;
            part(
                p,
                c,
                m,
                at,
                [u0 + inset, v0 + inset, z0],
                [u0 + 0.4 - inset, v0 + 0.3 - inset, z0 + s],
            );
        }
    }
}

/// A bedside table with a drawer and, maybe, a lamp.
pub(crate) fn nightstand(
    p: &mut Painter<'_>,
    at: &Spot,
    rng: &mut Rng,
    wood: Material,
    lamp: bool,
) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Nightstand);
    part(p, id, wood, at, [0.0, 0.0, 0.0], [w, d, 0.55]);
    part(p, id, darker(wood, 40), at, [s, d - s, 0.3], [w - s, d, 0.3 + s]);
    part(p, id, pal::CHROME, at, [w / 2.0 - s / 2.0, d - s, 0.4], [w / 2.0 + s / 2.0, d, 0.4 + s]);
    if lamp {
        table_lamp(p, at, rng, (w / 2.0, d / 2.0), 0.55);
    }
}

/// A small lamp standing at local `(u, v)` on a surface at height `z`.
pub(crate) fn table_lamp(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, uv: (f64, f64), z: f64) {
    let s = p.s;
    let id = p.object(Category::Lamp);
    let base = if rng.chance(0.5) { pal::CERAMIC } else { pal::BLACK_METAL };
    let shade = choose(pal::SHADES, rng, 6);
    let (u, v) = uv;
    part(p, id, base, at, [u - 0.05, v - 0.05, z], [u + 0.05, v + 0.05, z + s]);
    part(p, id, base, at, [u - s / 2.0, v - s / 2.0, z + s], [u + s / 2.0, v + s / 2.0, z + 0.22]);
    part(p, id, shade, at, [u - 0.12, v - 0.12, z + 0.2], [u + 0.12, v + 0.12, z + 0.36]);
}

/// A tall two-door wardrobe or a low cabinet (sideboard, vanity base, tv stand), `h` high.
pub(crate) fn cabinet(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, h: f64) -> InstanceId {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Cabinet);
    let body = if rng.chance(0.5) {
        choose(pal::WOODS, rng, 8)
    } else {
        choose(pal::FURNITURE_PAINTS, rng, 6)
    };
    part(p, id, darker(body, 50), at, [0.0, 0.0, 0.0], [w, d - s, 2.0 * s]);
    part(p, id, body, at, [0.0, 0.0, 2.0 * s], [w, d, h]);
    let doors = ((w / 0.5).round() as i32).max(1);
    let dw = w / f64::from(doors);
    for i in 1..doors {
        let u = f64::from(i) * dw;
        part(p, id, darker(body, 35), at, [u - s / 2.0, d - s, 3.0 * s], [u + s / 2.0, d, h - s]);
    }
    for i in 0..doors {
        let u = f64::from(i) * dw + if i % 2 == 0 { dw - 2.0 * s } else { s };
        let zc = if h > 1.2 { 1.05 } else { h - 0.15 };
        part(p, id, pal::CHROME, at, [u, d - s, zc - s], [u + s, d, zc + s]);
    }
    id
}

/// A chest of drawers, `h` high.
pub(crate) fn chest_of_drawers(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, h: f64) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::ChestOfDrawers);
    let body = if rng.chance(0.6) {
        choose(pal::WOODS, rng, 8)
    } else {
        choose(pal::FURNITURE_PAINTS, rng, 6)
    };
    part(p, id, body, at, [0.0, 0.0, 0.0], [w, d, h]);
    let drawers = ((h - 0.1) / 0.2).floor().max(2.0) as i32;
    let dh = (h - 0.1) / f64::from(drawers);
    for i in 1..drawers {
        let z = 0.1 + f64::from(i) * dh;
        part(p, id, darker(body, 40), at, [s, d - s, z], [w - s, d, z + s]);
    }
    for i in 0..drawers {
        let z = 0.1 + (f64::from(i) + 0.5) * dh;
        for u in [w * 0.25, w * 0.75] {
            part(p, id, pal::CHROME, at, [u - s / 2.0, d - s, z], [u + s / 2.0, d, z + s]);
        }
    }
}

/// A sofa (or an armchair, when `category` is [`Category::Chair`]) with decorative cushions.
pub(crate) fn sofa(
    p: &mut Painter<'_>,
    at: &Spot,
    rng: &mut Rng,
    category: Category,
    fabric: Material,
) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(category);
    let leg = choose(pal::WOODS, rng, 4);
    let arm = if w > 1.2 { rng.uniform(0.15, 0.25) } else { 0.15 };
    let back = 0.2;
    legs(p, id, darker(leg, 30), at, [s, s, w - s, d - s], s, (0.0, 0.08));
    part(p, id, fabric, at, [0.0, 0.0, 0.08], [w, d, 0.25]);
    part(p, id, lighter(fabric, 12), at, [arm, back, 0.25], [w - arm, d, 0.45]);
    part(p, id, fabric, at, [0.0, 0.0, 0.08], [w, back, rng.uniform(0.8, 0.9)]);
    let arm_h = rng.uniform(0.55, 0.65);
    part(p, id, fabric, at, [0.0, 0.0, 0.08], [arm, d, arm_h]);
    part(p, id, fabric, at, [w - arm, 0.0, 0.08], [w, d, arm_h]);
    // Seams between the seat cushions.
    let seats = ((w - 2.0 * arm) / 0.65).round().max(1.0) as i32;
    let sw = (w - 2.0 * arm) / f64::from(seats);
    for i in 1..seats {
        let u = arm + f64::from(i) * sw;
        part(p, id, darker(fabric, 30), at, [u - s / 2.0, back, 0.45 - s], [u + s / 2.0, d, 0.45]);
    }
    let cushions =
        if category == Category::Sofa { rng.range_i32(1, 3) } else { i32::from(rng.chance(0.5)) };
    for i in 0..cushions {
        let c = p.object(Category::Cushion);
        let m = choose(pal::ACCENTS, rng, 10);
        let u0 = match i {
            0 => arm + 0.05,
            1 => w - arm - 0.45,
            _ => w / 2.0 - 0.2,
        };
        part(p, c, m, at, [u0, back, 0.45], [u0 + 0.4, back + 0.15, 0.8]);
    }
}

/// A dining or kitchen chair facing `+v` (its backrest at `v = 0`).
pub(crate) fn chair(p: &mut Painter<'_>, at: &Spot, wood: Material, seat: Material) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Chair);
    legs(p, id, wood, at, [0.0, 0.0, w, d], s, (0.0, 0.42));
    part(p, id, seat, at, [0.0, 0.0, 0.42], [w, d, 0.47]);
    part(p, id, wood, at, [0.0, 0.0, 0.47], [s, s, 0.92]);
    part(p, id, wood, at, [w - s, 0.0, 0.47], [w, s, 0.92]);
    part(p, id, wood, at, [0.0, 0.0, 0.72], [w, s, 0.92]);
    part(p, id, wood, at, [2.0 * s, 0.0, 0.47], [w - 2.0 * s, s, 0.52]);
}

/// An office chair facing `+v`: star base, column, padded seat and tall back.
pub(crate) fn office_chair(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Chair);
    let fabric = if rng.chance(0.6) { pal::BLACK_METAL } else { choose(pal::UPHOLSTERY, rng, 8) };
    let fabric = Material::new(fabric.color, Texture::Fabric);
    let (cu, cv) = (w / 2.0, d / 2.0);
    part(p, id, pal::BLACK_METAL, at, [0.0, cv - s / 2.0, 0.0], [w, cv + s / 2.0, s]);
    part(p, id, pal::BLACK_METAL, at, [cu - s / 2.0, 0.0, 0.0], [cu + s / 2.0, d, s]);
    part(
        p,
        id,
        pal::STEEL,
        at,
        [cu - s / 2.0, cv - s / 2.0, s],
        [cu + s / 2.0, cv + s / 2.0, 0.42],
    );
    part(p, id, fabric, at, [s, s, 0.42], [w - s, d - s, 0.5]);
    part(p, id, fabric, at, [2.0 * s, 0.0, 0.5], [w - 2.0 * s, 2.0 * s, 1.0]);
    // Armrests on posts standing on the seat's edge.
    for u in [0.0, w - s] {
        part(p, id, pal::BLACK_METAL, at, [u, 0.1, 0.6], [u + s, d - 0.1, 0.65]);
        part(
            p,
            id,
            pal::BLACK_METAL,
            at,
            [u, d / 2.0 - s / 2.0, 0.42],
            [u + s, d / 2.0 + s / 2.0, 0.6],
        );
    }
}

/// A table `h` high (dining, kitchen, coffee) with an apron under the top.
pub(crate) fn table(p: &mut Painter<'_>, at: &Spot, wood: Material, h: f64) -> InstanceId {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Table);
    let t = if w > 1.0 { 2.0 * s } else { s };
    legs(p, id, darker(wood, 20), at, [s, s, w - s, d - s], t, (0.0, h - s));
    part(p, id, wood, at, [0.0, 0.0, h - s], [w, d, h]);
    part(p, id, darker(wood, 20), at, [s, s, h - 2.0 * s], [w - s, 2.0 * s, h - s]);
    part(p, id, darker(wood, 20), at, [s, d - 2.0 * s, h - 2.0 * s], [w - s, d - s, h - s]);
    id
}

/// A tv stand (a low cabinet) with a flat-screen tv on it facing `+v`; returns the tv's top.
pub(crate) fn tv_on_stand(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng) -> f64 {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let stand_h = rng.uniform(0.45, 0.55);
    cabinet(p, at, rng, stand_h);
    let tv = p.object(Category::TvMonitor);
    let sw = (w - 0.2).min(rng.uniform(1.0, 1.4)).max(0.6);
    let sh = sw * 0.58;
    let (u0, u1) = (w / 2.0 - sw / 2.0, w / 2.0 + sw / 2.0);
    let v = (d / 2.0).max(2.0 * s);
    let z0 = stand_h + 0.1;
    part(
        p,
        tv,
        pal::BLACK_METAL,
        at,
        [w / 2.0 - 0.15, v - 0.1, stand_h],
        [w / 2.0 + 0.15, v + 0.1, stand_h + s],
    );
    part(
        p,
        tv,
        pal::BLACK_METAL,
        at,
        [w / 2.0 - s / 2.0, v - s, stand_h + s],
        [w / 2.0 + s / 2.0, v, z0],
    );
    screen(p, tv, at, (u0, u1), v, (z0, z0 + sh));
    z0 + sh
}

/// A screen one voxel thick at `v`: a dark bezel around a glossy black panel, facing `+v`.
fn screen(p: &mut Painter<'_>, id: InstanceId, at: &Spot, u: (f64, f64), v: f64, z: (f64, f64)) {
    let s = p.s;
    part(p, id, pal::BLACK_METAL, at, [u.0, v, z.0], [u.1, v + s, z.1]);
    part(p, id, pal::SCREEN, at, [u.0 + s, v, z.0 + s], [u.1 - s, v + s, z.1 - s]);
}

/// A desk with a drawer pedestal, a keyboard, one or two monitors (`tv_monitor`, one object
/// each) and maybe a lamp.
///
/// `monitors` are the `u` spans (metres) of the screens, at the back of the desk.
pub(crate) fn desk(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, monitors: &[(f64, f64)]) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Desk);
    let wood = if rng.chance(0.6) {
        choose(pal::WOODS, rng, 8)
    } else {
        choose(pal::FURNITURE_PAINTS, rng, 6)
    };
    let top = 0.75;
    part(p, id, wood, at, [0.0, 0.0, top - s], [w, d, top]);
    let ped = 0.4f64.min(w / 3.0);
    let left = rng.chance(0.5);
    let (p0, p1) = if left { (0.0, ped) } else { (w - ped, w) };
    part(p, id, wood, at, [p0, 0.0, 0.0], [p1, d, top - s]);
    for z in [0.25, 0.5] {
        part(p, id, darker(wood, 40), at, [p0 + s, d - s, z], [p1 - s, d, z + s]);
    }
    let (l0, l1) = if left { (w - s, w) } else { (0.0, s) };
    part(p, id, wood, at, [l0, 0.0, 0.0], [l1, d, top - s]);
    part(p, id, darker(wood, 20), at, [0.0, 0.0, 0.3], [w, s, top - s]);
    // Keyboard in front of the monitor.
    let kc = w / 2.0;
    part(p, id, pal::BLACK_METAL, at, [kc - 0.22, d - 0.3, top], [kc + 0.22, d - 0.15, top + s]);
    let v = 0.12f64.min(d / 3.0);
    let z0 = top + 0.12;
    for &(a, b) in monitors {
        let tv = p.object(Category::TvMonitor);
        let c = f64::midpoint(a, b);
        part(p, tv, pal::BLACK_METAL, at, [c - 0.1, v - 0.05, top], [c + 0.1, v + 0.1, top + s]);
        part(p, tv, pal::BLACK_METAL, at, [c - s / 2.0, v - s, top + s], [c + s / 2.0, v, z0]);
        screen(p, tv, at, (a, b), v, (z0, z0 + (b - a) * 0.6));
    }
    if rng.chance(0.5) {
        let u = if left { w - 0.15 } else { 0.15 };
        table_lamp(p, at, rng, (u, 0.15), top);
    }
}

/// The monitor's footprint on a desk of depth `d` (local `v` range), for reachability.
pub(crate) fn desk_monitor_depth(d: f64) -> f64 {
    0.12f64.min(d / 3.0) + 0.1
}

/// A bookshelf: frame, back, shelves and rows of coloured books.
pub(crate) fn shelving(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, h: f64) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Shelving);
    let wood = if rng.chance(0.7) {
        choose(pal::WOODS, rng, 8)
    } else {
        choose(pal::FURNITURE_PAINTS, rng, 6)
    };
    part(p, id, wood, at, [0.0, 0.0, 0.0], [s, d, h]);
    part(p, id, wood, at, [w - s, 0.0, 0.0], [w, d, h]);
    part(p, id, darker(wood, 25), at, [0.0, 0.0, 0.0], [w, s, h]);
    part(p, id, wood, at, [0.0, 0.0, 0.0], [w, d, 0.08]);
    part(p, id, wood, at, [0.0, 0.0, h - s], [w, d, h]);
    let shelves = ((h - 0.1) / 0.36).floor().max(2.0) as i32;
    let gap = (h - 0.08 - s) / f64::from(shelves);
    for i in 0..shelves {
        let z = 0.08 + f64::from(i) * gap;
        if i > 0 {
            part(p, id, wood, at, [0.0, 0.0, z - s], [w, d, z]);
        }
        // Books, one voxel wide each, with a gap now and then.
        let mut u = s;
        while u + s <= w - s + 1e-9 {
            if rng.chance(0.12) {
                u += s * f64::from(rng.range_i32(1, 3));
                continue;
            }
            let m = choose(pal::BOOKS, rng, 14);
            let bh = rng.uniform(0.5, 0.85) * (gap - s);
            part(p, id, m, at, [u, s, z], [u + s, d - s, z + bh]);
            u += s;
        }
    }
}

/// A bar or kitchen stool, `h` high.
pub(crate) fn stool(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, h: f64) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Stool);
    let wood = choose(pal::WOODS, rng, 8);
    let metal = if rng.chance(0.5) { pal::BLACK_METAL } else { wood };
    legs(p, id, metal, at, [s, s, w - s, d - s], s, (0.0, h - s));
    part(p, id, metal, at, [s, s, 0.25], [w - s, 2.0 * s, 0.25 + s]);
    part(p, id, metal, at, [s, d - 2.0 * s, 0.25], [w - s, d - s, 0.25 + s]);
    let c = at.world(s, w / 2.0, d / 2.0);
    p.disc(id, wood, c, w / 2.0, (h - s, h));
}

/// A bench (seating): a padded top on legs.
pub(crate) fn bench(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Seating);
    let wood = choose(pal::WOODS, rng, 8);
    let pad = choose(pal::UPHOLSTERY, rng, 8);
    legs(p, id, wood, at, [0.0, 0.0, w, d], s, (0.0, 0.38));
    part(p, id, wood, at, [0.0, 0.0, 0.38], [w, d, 0.4]);
    part(p, id, pad, at, [s, s, 0.4], [w - s, d - s, 0.47]);
}

/// A fireplace with a chimney breast up to the ceiling: stone surround, dark firebox with
/// embers, wooden mantel.
pub(crate) fn fireplace(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, ceiling: f64) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Fireplace);
    let stone = choose(pal::FIREPLACE_STONE, rng, 8);
    let wood = choose(pal::WOODS, rng, 8);
    part(p, id, stone, at, [0.0, 0.0, 0.0], [w, d, 1.0]);
    part(p, id, darker(stone, 20), at, [0.0, 0.0, 0.0], [w, d, 0.1]);
    let (a, b) = (w * 0.25, w * 0.75);
    part(p, id, pal::FIREBOX, at, [a, 2.0 * s, 0.1], [b, d, 0.7]);
    part(p, id, pal::EMBER, at, [a + s, 3.0 * s, 0.1], [b - s, d - 2.0 * s, 0.1 + s]);
    part(p, id, wood, at, [0.0, 0.0, 1.0], [w, d, 1.0 + s]);
    part(p, id, stone, at, [s * 2.0, 0.0, 1.0 + s], [w - 2.0 * s, (d - 0.1).max(s), ceiling]);
}
