//! Deferred shading: one colour per pixel from its quad and depth.
//!
//! * **Light** per face direction: tops brightest, sides by direction (a soft key light from
//!   +X/+Y), undersides dim, ceilings (objects of [`Category::Ceiling`]) dimmer still; a small
//!   head-light term darkens surfaces seen at grazing angles, and a mild falloff darkens distant
//!   surfaces.
//! * **Texture**: per-voxel variation from a deterministic hash of the voxel coordinates, by
//!   [`Texture`] (paint very subtle, wood streaks along one axis, tile grout lines, fabric soft
//!   noise, stone coarse noise, leaves strong noise, glass dark and glossy, metal brushed, ceramic
//!   glazed).
//! * **No moiré**: every voxel-scale pattern fades to its mean when a voxel covers fewer than two
//!   pixels (it is gone at one pixel), and the sub-voxel grout lines fade when they get thinner
//!   than a pixel, so distant and grazing surfaces are smooth instead of striped.

use crate::category::Category;
use crate::mesh::{FaceDir, Quad};
use crate::render::raster::{NO_QUAD, View};
use crate::scene::{Scene, Texture};

/// What the shader needs to know about one quad.
#[derive(Debug, Clone, Copy)]
pub(crate) struct QuadLook {
    /// Instance id written to the semantic image.
    pub(crate) instance: u32,
    /// Base colour, sRGB in 0..1.
    base: [f32; 3],
    texture: Texture,
    dir: FaceDir,
    /// Voxel layer along the normal's axis.
    layer: i32,
    /// In-plane voxel index range (inclusive) to clamp hit coordinates to.
    min: [i32; 2],
    max: [i32; 2],
    /// Direct light factor of the face.
    light: f32,
}

impl QuadLook {
    pub(crate) fn new(q: &Quad, scene: &Scene) -> Self {
        let (instance, material) =
            scene.surface(q.cell).map_or((0, None), |s| (s.instance.0, Some(s.material)));
        let base = material.map_or([0.5; 3], |m| m.color.map(|c| f32::from(c) / 255.0));
        let texture = material.map_or(Texture::Paint, |m| m.texture);
        let ceiling = scene
            .object(crate::scene::InstanceId(instance))
            .is_some_and(|o| o.category == Category::Ceiling);
        let light = face_light(q.dir) * if ceiling { 0.78 } else { 1.0 };
        Self {
            instance,
            base,
            texture,
            dir: q.dir,
            layer: q.layer(),
            min: q.min,
            max: [q.max[0] - 1, q.max[1] - 1],
            light,
        }
    }
}

/// Direct light by face direction: a bright ceiling-ish key light from above and +X/+Y.
fn face_light(dir: FaceDir) -> f32 {
    match dir {
        FaceDir::PosZ => 1.0,
        FaceDir::PosX => 0.86,
        FaceDir::NegX => 0.74,
        FaceDir::PosY => 0.80,
        FaceDir::NegY => 0.92,
        FaceDir::NegZ => 0.60,
    }
}

fn to_u8(c: f32) -> u8 {
    (c * 255.0 + 0.5).clamp(0.0, 255.0) as u8
}

/// A 32-bit hash of integer voxel coordinates and a salt.
#[inline]
fn hash3(x: i32, y: i32, z: i32, salt: u32) -> u32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f)
        ^ salt.wrapping_mul(0x9e37_79b9);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297a_2d39);
    h ^= h >> 15;
    h
}

/// A hash mapped to `[-1, 1)`.
#[inline]
fn noise(x: i32, y: i32, z: i32, salt: u32) -> f32 {
    (hash3(x, y, z, salt) >> 8) as f32 * (2.0 / 16_777_216.0) - 1.0
}

/// Tile side in voxels and grout half-width as a fraction of a voxel.
const TILE_VOXELS: i32 = 6;
const GROUT_HALF: f32 = 0.12;
const GROUT_DARK: f32 = 0.30;

/// Everything the per-pixel shader needs about the hit.
struct Hit {
    /// Voxel coordinates (x, y, z) of the voxel behind the face.
    voxel: [i32; 3],
    /// In-plane hit position in voxels (u, v), continuous.
    uv: [f32; 2],
    /// In-plane voxel indices (u, v).
    iuv: [i32; 2],
    /// Voxel size on screen in pixels (foreshortened).
    voxel_px: f32,
    /// |cos| of the angle between the ray and the normal.
    cos: f32,
    /// Depth, metres.
    z: f32,
}

/// The per-voxel colour multiplier of a texture (around 1), already faded for small voxels,
/// and an additive gloss term.
fn texture_terms(look: &QuadLook, hit: &Hit) -> ([f32; 3], f32) {
    let [x, y, z] = hit.voxel;
    // 0 at ≤ 1 px per voxel, 1 at ≥ 2 px: fades voxel-scale patterns before they alias.
    let fade = (hit.voxel_px - 1.0).clamp(0.0, 1.0);
    let grazing = 1.0 - hit.cos;
    let uniform = |m: f32| [m; 3];
    match look.texture {
        Texture::Paint => (uniform(1.0 + 0.018 * fade * noise(x, y, z, 1)), 0.0),
        Texture::Wood => {
            // Streaks along the grain (X on horizontal faces, horizontal on vertical faces):
            // the streak value depends on the across-grain coordinate only, plus a little per
            // voxel.
            let axis = look.dir.axis();
            let across = if axis == 2 { y } else { z };
            let streak = noise(across, across.div_euclid(3), axis as i32, 2 ^ look.instance);
            let fine = noise(x, y, z, 3);
            (uniform(1.0 + fade * (0.07 * streak + 0.025 * fine)), 0.03 * grazing * grazing)
        }
        Texture::Tile => {
            let tile = |c: i32| c.div_euclid(TILE_VOXELS);
            let tu = tile(hit.iuv[0]);
            let tv = tile(hit.iuv[1]);
            let tint = 1.0 + 0.035 * fade * noise(tu, tv, look.layer, 4);
            // Distance to the nearest grout line, in voxels, along u and v.
            let period = TILE_VOXELS as f32;
            let du = {
                let m = hit.uv[0].rem_euclid(period);
                m.min(period - m)
            };
            let dv = {
                let m = hit.uv[1].rem_euclid(period);
                m.min(period - m)
            };
            // Grout width in pixels: fade the lines to their mean darkening below one pixel.
            let line_px = 2.0 * GROUT_HALF * hit.voxel_px;
            let line_fade = (line_px - 0.5).clamp(0.0, 1.0);
            let in_grout = du < GROUT_HALF || dv < GROUT_HALF;
            let mean = 1.0 - GROUT_DARK * (2.0 * 2.0 * GROUT_HALF / period);
            let sharp = if in_grout { 1.0 - GROUT_DARK } else { 1.0 };
            let g = mean + line_fade * (sharp - mean);
            (uniform(tint * g), 0.06 * grazing * grazing * grazing)
        }
        Texture::Fabric => {
            let soft = 0.045 * noise(x, y, z, 5) + 0.03 * noise(x >> 1, y >> 1, z >> 1, 6);
            (uniform(1.0 + fade * soft), 0.0)
        }
        Texture::Stone => {
            let coarse = 0.07 * noise(x.div_euclid(3), y.div_euclid(3), z.div_euclid(3), 7)
                + 0.04 * noise(x, y, z, 8);
            (uniform(1.0 + fade * coarse), 0.0)
        }
        Texture::Leaf => {
            let n = noise(x, y, z, 9);
            let hue = noise(x, y, z, 10);
            let m = 1.0 + fade * 0.32 * n;
            ([m * (1.0 + fade * 0.12 * hue), m, m * (1.0 - fade * 0.10 * hue)], 0.0)
        }
        Texture::Glass => {
            // Dark and glossy: a reflection that brightens towards the top of the pane and at
            // grazing angles.
            let sheen = 0.10 + 0.30 * grazing * grazing;
            (uniform(0.55), sheen)
        }
        Texture::Metal => {
            let streak = noise(hit.iuv[1], look.layer, look.dir.index() as i32, 11);
            (uniform(1.0 + fade * 0.05 * streak), 0.12 * grazing)
        }
        Texture::Ceramic => (
            uniform(1.0 + 0.012 * fade * noise(x, y, z, 12)),
            0.05 + 0.22 * grazing * grazing * grazing,
        ),
    }
}

/// Background colour and depth limit for [`shade`].
pub(crate) struct ShadeParams {
    pub(crate) background: [u8; 3],
    pub(crate) max_depth_m: f32,
}

/// Turns the rasteriser's buffers into the three images, in place where possible: `inv_depth`
/// becomes the depth image and `quad_ids` the semantic image.
pub(crate) fn shade(
    looks: &[QuadLook],
    view: &View,
    params: &ShadeParams,
    inv_depth: &mut [f32],
    quad_ids: &mut [u32],
    rgb: &mut [[u8; 3]],
) {
    let (w, h) = (view.width, view.height);
    let f = view.f as f32;
    let inv_f = 1.0 / f;
    let s = view.voxel_size_m as f32;
    let inv_s = 1.0 / s;
    let cam = view.cam;
    // World (grid) direction of the camera axes: columns of r_wc = rows of r_cw.
    let ax = view.r_cw[0].map(|v| v as f32);
    let ay = view.r_cw[1].map(|v| v as f32);
    let az = view.r_cw[2].map(|v| v as f32);
    let camf = cam.map(|v| v as f32);
    for row in 0..h {
        let y = (row as f32 + 0.5 - view.cy as f32) * inv_f;
        let row_dir = [az[0] + ay[0] * y, az[1] + ay[1] * y, az[2] + ay[2] * y];
        let base = row * w;
        let zs = &mut inv_depth[base..base + w];
        let ids = &mut quad_ids[base..base + w];
        let px = &mut rgb[base..base + w];
        for (col, ((zv, idv), out)) in
            zs.iter_mut().zip(ids.iter_mut()).zip(px.iter_mut()).enumerate()
        {
            let id = *idv;
            if id == NO_QUAD {
                *zv = 0.0;
                *idv = 0;
                *out = params.background;
                continue;
            }
            let Some(look) = looks.get(id as usize) else {
                *zv = 0.0;
                *idv = 0;
                *out = params.background;
                continue;
            };
            let z = 1.0 / *zv;
            let x = (col as f32 + 0.5 - view.cx as f32) * inv_f;
            let d = [row_dir[0] + ax[0] * x, row_dir[1] + ax[1] * x, row_dir[2] + ax[2] * x];
            let t = z * inv_s;
            let axis = look.dir.axis();
            let (ua, va) = look.dir.plane_axes();
            let gu = camf[ua] + d[ua] * t;
            let gv = camf[va] + d[va] * t;
            let iu = (gu.floor() as i32).clamp(look.min[0], look.max[0]);
            let iv = (gv.floor() as i32).clamp(look.min[1], look.max[1]);
            let mut voxel = [0; 3];
            voxel[axis] = look.layer;
            voxel[ua] = iu;
            voxel[va] = iv;
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let cos = (d[axis].abs() / len).min(1.0);
            let hit = Hit { voxel, uv: [gu, gv], iuv: [iu, iv], voxel_px: f * s * cos / z, cos, z };
            let (tex, gloss) = texture_terms(look, &hit);
            let falloff = 1.0 / (1.0 + 0.035 * hit.z);
            let lum = look.light * (0.82 + 0.18 * cos) * falloff;
            *out = [
                to_u8(look.base[0] * tex[0] * lum + gloss * falloff),
                to_u8(look.base[1] * tex[1] * lum + gloss * falloff),
                to_u8(look.base[2] * tex[2] * lum + gloss * falloff),
            ];
            *zv = if z <= params.max_depth_m { z } else { 0.0 };
            *idv = look.instance;
        }
    }
}
