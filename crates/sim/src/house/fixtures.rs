//! Bathroom and kitchen fixtures, in the local frames of [`Spot`]: toilet, vanity with basin,
//! bathtub, shower, towel on a rail; counter runs with sink and stove modules, range hood, wall
//! cabinets, refrigerator, island.

use crate::category::Category;
use crate::house::models::{Spot, cabinet, darker, part};
use crate::house::paint::Painter;
use crate::house::palette::{self as pal, choose};
use crate::rng::Rng;
use crate::scene::{InstanceId, Material, Texture};

/// A toilet against the wall at `v = 0`, centred in its footprint: tank, bowl with water, raised
/// lid.
pub(crate) fn toilet(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng) {
    let s = p.s;
    let id = p.object(Category::Toilet);
    let c = at.w / 2.0;
    let w = 0.4;
    let (u0, u1) = (c - w / 2.0, c + w / 2.0);
    let d = at.d.min(0.7);
    let lid = if rng.chance(0.8) { pal::CERAMIC } else { darker(pal::CERAMIC, 30) };
    part(p, id, pal::CERAMIC, at, [u0 + s, 0.0, 0.4], [u1 - s, 0.2, 0.8]);
    part(p, id, pal::CHROME, at, [c - s / 2.0, 0.1, 0.8], [c + s / 2.0, 0.1 + s, 0.8 + s]);
    part(p, id, pal::CERAMIC, at, [u0 + 2.0 * s, 0.15, 0.0], [u1 - 2.0 * s, d - 0.15, 0.25]);
    part(p, id, pal::CERAMIC, at, [u0 + s, 0.15, 0.25], [u1 - s, d, 0.35]);
    part(p, id, pal::WATER, at, [u0 + 2.0 * s, 0.25, 0.3], [u1 - 2.0 * s, d - 2.0 * s, 0.35]);
    // The rim with the seat, leaving the water visible.
    part(p, id, lid, at, [u0 + s, 0.2, 0.35], [u1 - s, 0.25, 0.4]);
    part(p, id, lid, at, [u0 + s, d - s, 0.35], [u1 - s, d, 0.4]);
    part(p, id, lid, at, [u0 + s, 0.2, 0.35], [u0 + 2.0 * s, d, 0.4]);
    part(p, id, lid, at, [u1 - 2.0 * s, 0.2, 0.35], [u1 - s, d, 0.4]);
    // Lid raised against the tank.
    part(p, id, lid, at, [u0 + s, 0.2, 0.4], [u1 - s, 0.2 + s, 0.78]);
}

/// A vanity: a cabinet with a ceramic basin and a tap on top.
pub(crate) fn vanity(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    cabinet(p, at, rng, 0.8);
    let id = p.object(Category::Sink);
    basin(p, id, at, (0.0, w), d, 0.8, pal::CERAMIC);
    let c = w / 2.0;
    part(p, id, pal::CHROME, at, [c - s / 2.0, s, 0.88], [c + s / 2.0, 2.0 * s, 1.0]);
    part(p, id, pal::CHROME, at, [c - s / 2.0, 2.0 * s, 0.95], [c + s / 2.0, 0.15, 1.0]);
}

/// A basin `[u0, u1) × [0, d)` whose rim top is at `z + 0.08`: bottom and four rims.
fn basin(
    p: &mut Painter<'_>,
    id: InstanceId,
    at: &Spot,
    u: (f64, f64),
    d: f64,
    z: f64,
    m: Material,
) {
    let s = p.s;
    let (u0, u1) = u;
    let top = z + 0.1;
    part(p, id, m, at, [u0, 0.0, z], [u1, d, z + s]);
    part(p, id, m, at, [u0, 0.0, z], [u1, 2.0 * s, top]);
    part(p, id, m, at, [u0, d - s, z], [u1, d, top]);
    part(p, id, m, at, [u0, 0.0, z], [u0 + s, d, top]);
    part(p, id, m, at, [u1 - s, 0.0, z], [u1, d, top]);
}

/// A bathtub along the wall at `v = 0`.
pub(crate) fn bathtub(p: &mut Painter<'_>, at: &Spot) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Bathtub);
    let h = 0.55;
    part(p, id, pal::CERAMIC, at, [0.0, 0.0, 0.0], [w, d, 0.1]);
    part(p, id, pal::CERAMIC, at, [0.0, 0.0, 0.1], [w, 2.0 * s, h]);
    part(p, id, pal::CERAMIC, at, [0.0, d - 2.0 * s, 0.1], [w, d, h]);
    part(p, id, pal::CERAMIC, at, [0.0, 0.0, 0.1], [2.0 * s, d, h]);
    part(p, id, pal::CERAMIC, at, [w - 2.0 * s, 0.0, 0.1], [w, d, h]);
    part(p, id, pal::WATER, at, [2.0 * s, 2.0 * s, 0.1], [w - 2.0 * s, d - 2.0 * s, 0.1 + s]);
    part(p, id, pal::CHROME, at, [0.1, 0.0, h], [0.1 + s, 2.0 * s, h + 0.15]);
}

/// A shower in a corner: tray, glass on the two open sides, a shower head; `corner_at_start`
/// puts the second wall at `u = 0`.
pub(crate) fn shower(p: &mut Painter<'_>, at: &Spot, corner_at_start: bool) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Shower);
    part(p, id, pal::CERAMIC, at, [0.0, 0.0, 0.0], [w, d, 0.1]);
    let glass = Material::new([200, 225, 235], Texture::Glass);
    part(p, id, glass, at, [0.0, d - s, 0.1], [w, d, 2.0]);
    let u = if corner_at_start { w - s } else { 0.0 };
    part(p, id, glass, at, [u, 0.0, 0.1], [u + s, d, 2.0]);
    part(p, id, pal::CHROME, at, [w / 2.0 - s, 0.0, 1.9], [w / 2.0 + s, 0.15, 1.95]);
}

/// A towel on a rail hanging on the wall at `v = 0`, from `z0` to `z1`.
pub(crate) fn towel(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, z0: f64, z1: f64) {
    let s = p.s;
    let id = p.object(Category::Towel);
    let m = choose(pal::TEXTILES, rng, 8);
    part(p, id, pal::CHROME, at, [0.0, 0.0, z1 - s], [at.w, s, z1]);
    part(p, id, m, at, [s, 0.0, z0], [at.w - s, s, z1 - s]);
}

/// One module of a kitchen counter run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Module {
    Base,
    Sink,
    Stove,
}

/// A run of kitchen counter against the wall at `v = 0`: base cabinets with a stone top, with
/// sink and stove modules (their own objects). `modules` holds `(kind, u0, u1)` in metres.
pub(crate) fn counter_run(
    p: &mut Painter<'_>,
    at: &Spot,
    modules: &[(Module, f64, f64)],
    style: &KitchenStyle,
) {
    let s = p.s;
    let d = at.d;
    let id = p.object(Category::Counter);
    let top = 0.9;
    for &(kind, u0, u1) in modules {
        match kind {
            Module::Base | Module::Sink => {
                part(p, id, darker(style.body, 60), at, [u0, 0.0, 0.0], [u1, d - s, 0.1]);
                part(p, id, style.body, at, [u0, 0.0, 0.1], [u1, d, top - s]);
                part(p, id, darker(style.body, 35), at, [u0, d - s, 0.1], [u0 + s, d, top - s]);
                part(
                    p,
                    id,
                    pal::CHROME,
                    at,
                    [u1 - 2.0 * s, d - s, top - 0.15],
                    [u1 - s, d, top - 0.1],
                );
                if kind == Module::Sink {
                    part(p, id, style.top, at, [u0, 0.0, top - s], [u1, d, top]);
                    let sink = p.object(Category::Sink);
                    let (a, b) = (u0 + 0.08, u1 - 0.08);
                    p.clear_part(&at.f, [a, 0.1, top - 0.2], [b, d - 0.08, top]);
                    part(p, sink, pal::STEEL, at, [a, 0.1, top - 0.2], [b, d - 0.08, top - 0.15]);
                    part(p, sink, pal::STEEL, at, [a, 0.1, top - 0.2], [a + s, d - 0.08, top]);
                    part(p, sink, pal::STEEL, at, [b - s, 0.1, top - 0.2], [b, d - 0.08, top]);
                    part(p, sink, pal::STEEL, at, [a, 0.1, top - 0.2], [b, 0.1 + s, top]);
                    part(p, sink, pal::STEEL, at, [a, d - 0.08 - s, top - 0.2], [b, d - 0.08, top]);
                    let c = f64::midpoint(u0, u1);
                    part(
                        p,
                        sink,
                        pal::CHROME,
                        at,
                        [c - s / 2.0, s, top],
                        [c + s / 2.0, 2.0 * s, top + 0.18],
                    );
                    part(
                        p,
                        sink,
                        pal::CHROME,
                        at,
                        [c - s / 2.0, 2.0 * s, top + 0.13],
                        [c + s / 2.0, 0.2, top + 0.18],
                    );
                } else {
                    part(p, id, style.top, at, [u0, 0.0, top - s], [u1, d, top]);
                }
            }
            Module::Stove => {
                let st = p.object(Category::Stove);
                part(p, st, style.stove, at, [u0, 0.0, 0.0], [u1, d, top - s]);
                part(p, st, pal::SCREEN, at, [u0, 0.0, top - s], [u1, d, top]);
                part(p, st, pal::SCREEN, at, [u0 + 0.05, d - s, 0.15], [u1 - 0.05, d, 0.65]);
                part(p, st, pal::CHROME, at, [u0 + 0.05, d - s, 0.7], [u1 - 0.05, d, 0.7 + s]);
                let burner = Material::new([96, 92, 92], Texture::Metal);
                for (bu, bv) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.7), (0.75, 0.7)] {
                    let (cu, cv) = (u0 + (u1 - u0) * bu, d * bv);
                    part(p, st, burner, at, [cu - s, cv - s, top], [cu + s, cv + s, top + s]);
                }
            }
        }
    }
}

/// The colours of one kitchen.
#[derive(Debug, Clone, Copy)]
pub(crate) struct KitchenStyle {
    pub(crate) body: Material,
    pub(crate) top: Material,
    pub(crate) stove: Material,
}

impl KitchenStyle {
    pub(crate) fn new(rng: &mut Rng) -> KitchenStyle {
        let body = if rng.chance(0.5) {
            choose(pal::FURNITURE_PAINTS, rng, 6)
        } else {
            choose(pal::WOODS, rng, 6)
        };
        KitchenStyle {
            body,
            top: choose(pal::COUNTERTOPS, rng, 6),
            stove: if rng.chance(0.5) { pal::STEEL } else { pal::BLACK_METAL },
        }
    }
}

/// A range hood over a stove, hanging on the wall at `v = 0` from `z0` up to the ceiling.
pub(crate) fn range_hood(p: &mut Painter<'_>, at: &Spot, u: (f64, f64), z0: f64, ceiling: f64) {
    let id = p.object(Category::Stove);
    part(p, id, pal::STEEL, at, [u.0, 0.0, z0], [u.1, 0.45, z0 + 0.15]);
    let c = f64::midpoint(u.0, u.1);
    part(p, id, pal::STEEL, at, [c - 0.15, 0.0, z0 + 0.15], [c + 0.15, 0.25, ceiling]);
}

/// Upper kitchen cabinets hanging on the wall at `v = 0` over `[u0, u1)` from `z0` to `z1`.
pub(crate) fn wall_cabinet(
    p: &mut Painter<'_>,
    at: &Spot,
    u: (f64, f64),
    z: (f64, f64),
    style: &KitchenStyle,
) {
    let s = p.s;
    let id = p.object(Category::Cabinet);
    part(p, id, style.body, at, [u.0, 0.0, z.0], [u.1, 0.35, z.1]);
    let doors = (((u.1 - u.0) / 0.45).round() as i32).max(1);
    let dw = (u.1 - u.0) / f64::from(doors);
    for i in 1..doors {
        let x = u.0 + f64::from(i) * dw;
        part(
            p,
            id,
            darker(style.body, 35),
            at,
            [x - s / 2.0, 0.35 - s, z.0 + s],
            [x + s / 2.0, 0.35, z.1 - s],
        );
    }
    for i in 0..doors {
        let x = u.0 + f64::from(i) * dw + dw / 2.0;
        part(
            p,
            id,
            pal::CHROME,
            at,
            [x - s / 2.0, 0.35 - s, z.0 + s],
            [x + s / 2.0, 0.35, z.0 + 2.0 * s],
        );
    }
}

/// A refrigerator `h` tall: a metal box with a freezer seam and handles.
pub(crate) fn refrigerator(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, h: f64) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Refrigerator);
    let body = choose(pal::FRIDGES, rng, 4);
    part(p, id, body, at, [0.0, 0.0, 0.0], [w, d, h]);
    let seam = h * 0.62;
    part(p, id, darker(body, 60), at, [0.0, d - s, seam], [w, d, seam + s]);
    let handle = if body.color[0] > 120 { pal::BLACK_METAL } else { pal::CHROME };
    part(p, id, handle, at, [w - 2.0 * s, d - s, seam - 0.55], [w - s, d, seam - 0.1]);
    part(p, id, handle, at, [w - 2.0 * s, d - s, seam + 0.1], [w - s, d, seam + 0.4]);
}

/// A kitchen island: a free-standing counter block with a top overhanging on the `+v` side.
pub(crate) fn island(p: &mut Painter<'_>, at: &Spot, style: &KitchenStyle) {
    let s = p.s;
    let (w, d) = (at.w, at.d);
    let id = p.object(Category::Counter);
    part(p, id, darker(style.body, 60), at, [s, s, 0.0], [w - s, d - 0.25, 0.1]);
    part(p, id, style.body, at, [0.0, 0.0, 0.1], [w, d - 0.2, 0.9 - s]);
    part(p, id, style.top, at, [0.0, 0.0, 0.9 - s], [w, d, 0.9]);
}
