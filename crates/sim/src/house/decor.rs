//! Plants, lamps, pictures and rugs, in the local frames of [`Spot`].

use crate::category::Category;
use crate::house::models::{Spot, darker, part};
use crate::house::paint::Painter;
use crate::house::palette::{self as pal, choose, vary};
use crate::rng::Rng;
use crate::scene::InstanceId;

/// The kinds of potted plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PlantShape {
    Bush,
    Tree,
    Spiky,
}

/// A potted plant centred in its footprint, `height` metres tall above the surface at `z` (0
/// for the floor): a pot (terracotta mostly) with soil, and a bush on a short stem, a small tree
/// on a trunk, or spiky upright leaves. Plants under 0.5 m are always bushes.
pub(crate) fn plant(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, z: f64, height: f64) {
    let s = p.s;
    let id = p.object(Category::Plant);
    let r = (at.w.min(at.d) / 2.0).max(s);
    let centre = at.world(s, at.w / 2.0, at.d / 2.0);
    let pot = choose(pal::POTS, rng, 8);
    let pot_r = (r * rng.uniform(0.5, 0.65)).max(s);
    let pot_h = (height * rng.uniform(0.2, 0.3)).clamp(2.0 * s, 0.4);
    p.disc(id, pot, centre, pot_r, (z, z + pot_h - s));
    p.disc(id, darker(pot, 25), centre, pot_r, (z + pot_h - s, z + pot_h));
    p.disc(id, pal::SOIL, centre, (pot_r - s).max(s * 0.5), (z + pot_h - s, z + pot_h));
    let shape = if height < 0.5 {
        PlantShape::Bush
    } else {
        match rng.below(3) {
            0 => PlantShape::Bush,
            1 => PlantShape::Tree,
            _ => PlantShape::Spiky,
        }
    };
    let (base, top) = (z + pot_h, z + height);
    let bark = darker(pal::WOODS[2], 10);
    match shape {
        PlantShape::Bush => {
            let rz = (r * rng.uniform(0.8, 1.1)).min((top - base) / 1.8).max(s);
            let cz = top - rz;
            if cz - rz * 0.8 > base + s {
                p.disc(id, bark, centre, s * 0.5, (base, cz));
            }
            foliage(p, id, rng, (centre.0, centre.1, cz), (r, rz));
        }
        PlantShape::Tree => {
            let rz = (r * 0.9).min((top - base) * 0.4).max(s);
            let cz = top - rz;
            p.disc(id, bark, centre, s * 0.5, (base, cz));
            foliage(p, id, rng, (centre.0, centre.1, cz), (r, rz));
        }
        PlantShape::Spiky => spiky_leaves(p, id, rng, centre, r, (base, top)),
    }
}

/// An ellipsoid of leaf voxels (radii `r.0` across, `r.1` up) with a ragged surface.
fn foliage(p: &mut Painter<'_>, id: InstanceId, rng: &mut Rng, c: (f64, f64, f64), r: (f64, f64)) {
    let s = p.s;
    let (rx, rz) = (r.0.max(s), r.1.max(s));
    let i0 = ((c.0 - rx) / s).floor() as i64;
    let i1 = ((c.0 + rx) / s).ceil() as i64;
    let j0 = ((c.1 - rx) / s).floor() as i64;
    let j1 = ((c.1 + rx) / s).ceil() as i64;
    let k0 = ((c.2 - rz) / s).floor().max(0.0) as i64;
    let k1 = ((c.2 + rz) / s).ceil() as i64;
    for k in k0..k1 {
        let dz = ((k as f64 + 0.5) * s - c.2) / rz;
        for j in j0..j1 {
            let dy = ((j as f64 + 0.5) * s - c.1) / rx;
            for i in i0..i1 {
                let dx = ((i as f64 + 0.5) * s - c.0) / rx;
                let q = dx * dx + dy * dy + dz * dz;
                // Solid core, ragged shell.
                if q > 1.0 || (q > 0.6 && rng.chance(0.35)) {
                    continue;
                }
                let m = vary(rng.pick_copy(pal::LEAVES, pal::LEAVES[0]), rng, 12);
                p.voxel(id, m, i, j, k);
            }
        }
    }
}

/// Upright leaves of varying heights (a snake plant), within radius `r` of `c`.
fn spiky_leaves(
    p: &mut Painter<'_>,
    id: InstanceId,
    rng: &mut Rng,
    c: (f64, f64),
    r: f64,
    z: (f64, f64),
) {
    let s = p.s;
    let i0 = ((c.0 - r) / s).floor() as i64;
    let i1 = ((c.0 + r) / s).ceil() as i64;
    let j0 = ((c.1 - r) / s).floor() as i64;
    let j1 = ((c.1 + r) / s).ceil() as i64;
    let k0 = (z.0 / s).round() as i64;
    for j in j0..j1 {
        for i in i0..i1 {
            let dx = (i as f64 + 0.5) * s - c.0;
            let dy = (j as f64 + 0.5) * s - c.1;
            let q = (dx * dx + dy * dy).sqrt() / r;
            if q > 0.9 || rng.chance(0.25) {
                continue;
            }
            let top = z.0 + (z.1 - z.0) * (1.0 - 0.6 * q) * rng.uniform(0.6, 1.0);
            let m = vary(rng.pick_copy(pal::LEAVES, pal::LEAVES[0]), rng, 10);
            let k1 = (top / s).round() as i64;
            for k in k0..k1.max(k0 + 1) {
                p.voxel(id, m, i, j, k);
            }
        }
    }
}

/// A floor lamp: a round base, a pole and a shade.
pub(crate) fn floor_lamp(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng) {
    let s = p.s;
    let id = p.object(Category::Lamp);
    let c = at.world(s, at.w / 2.0, at.d / 2.0);
    let metal = if rng.chance(0.5) { pal::BLACK_METAL } else { pal::STEEL };
    let shade = choose(pal::SHADES, rng, 6);
    let r = at.w.min(at.d) / 2.0;
    let h = rng.uniform(1.4, 1.65);
    p.disc(id, metal, c, r * 0.7, (0.0, s));
    p.disc(id, metal, c, s * 0.5, (s, h));
    p.disc(id, shade, c, r, (h - 0.1, h + 0.05));
    p.disc(id, shade, c, r * 0.75, (h + 0.05, h + 0.2));
}

/// A lamp hanging from the ceiling at world `c`, its shade's bottom at `z`.
pub(crate) fn pendant_lamp(
    p: &mut Painter<'_>,
    rng: &mut Rng,
    c: (f64, f64),
    z: f64,
    ceiling: f64,
) {
    let s = p.s;
    let id = p.object(Category::Lamp);
    let shade = if rng.chance(0.5) { pal::BLACK_METAL } else { choose(pal::SHADES, rng, 6) };
    p.disc(id, pal::BLACK_METAL, c, s * 0.5, (z + 0.2, ceiling));
    p.disc(id, shade, c, 0.2, (z, z + 0.1));
    p.disc(id, shade, c, 0.12, (z + 0.1, z + 0.2));
    p.disc(id, pal::WARM_LIGHT, c, 0.1, (z, z + s));
}

/// A framed picture hanging flat on the wall at `v = 0`, from `z0` to `z1`: a landscape, an
/// abstract of colour blocks, or a dark portrait.
pub(crate) fn picture(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng, z0: f64, z1: f64) {
    let s = p.s;
    let id = p.object(Category::Picture);
    let frame = choose(pal::PICTURE_FRAMES, rng, 4);
    let w = at.w;
    part(p, id, frame, at, [0.0, 0.0, z0], [w, s, z1]);
    let (a, b, c0, c1) = (s, w - s, z0 + s, z1 - s);
    if b <= a || c1 <= c0 {
        return;
    }
    match rng.below(3) {
        0 => {
            let horizon = c0 + (c1 - c0) * rng.uniform(0.35, 0.55);
            part(p, id, vary(pal::ART[0], rng, 12), at, [a, 0.0, horizon], [b, s, c1]);
            let ground = if rng.chance(0.5) { pal::ART[2] } else { pal::ART[1] };
            part(p, id, vary(ground, rng, 12), at, [a, 0.0, c0], [b, s, horizon]);
            let u = rng.uniform(a, (b - s).max(a));
            part(p, id, pal::ART[3], at, [u, 0.0, c1 - 2.0 * s], [u + s, s, c1 - s]);
        }
        1 => {
            let n = rng.range_i32(2, 4);
            let bw = (b - a) / f64::from(n);
            for i in 0..n {
                let m = choose(pal::ART, rng, 16);
                let u = a + f64::from(i) * bw;
                let split = c0 + (c1 - c0) * rng.uniform(0.3, 0.7);
                part(p, id, m, at, [u, 0.0, c0], [u + bw, s, split]);
                part(p, id, choose(pal::ART, rng, 16), at, [u, 0.0, split], [u + bw, s, c1]);
            }
        }
        _ => {
            part(p, id, pal::ART[6], at, [a, 0.0, c0], [b, s, c1]);
            let (cu, cz) = (f64::midpoint(a, b), f64::midpoint(c0, c1));
            let (ru, rz) = ((b - a) * 0.22, (c1 - c0) * 0.3);
            part(
                p,
                id,
                choose(pal::ART, rng, 16),
                at,
                [cu - ru, 0.0, cz - rz],
                [cu + ru, s, cz + rz],
            );
        }
    }
}

/// A rug one voxel thick, with a border; fills only empty floor voxels (it lies under what
/// already stands on it).
pub(crate) fn rug(p: &mut Painter<'_>, at: &Spot, rng: &mut Rng) {
    let s = p.s;
    let id = p.object(Category::Rug);
    let base = choose(pal::RUGS, rng, 10);
    let border = choose(pal::RUGS, rng, 10);
    let (w, d) = (at.w, at.d);
    p.part_under(id, border, &at.f, [0.0, 0.0, 0.0], [w, d, s]);
    p.part_under(id, base, &at.f, [0.1, 0.1, 0.0], [w - 0.1, d - 0.1, s]);
    if rng.chance(0.5) && w > 0.6 && d > 0.6 {
        p.part_under(id, border, &at.f, [0.2, 0.2, 0.0], [w - 0.2, d - 0.2, s]);
        p.part_under(id, base, &at.f, [0.2 + s, 0.2 + s, 0.0], [w - 0.2 - s, d - 0.2 - s, s]);
    }
}
