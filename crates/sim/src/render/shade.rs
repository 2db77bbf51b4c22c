//! Deferred shading: one colour per pixel from its quad and depth.
//!
//! * **Light** per face direction: tops brightest, sides by direction (a soft key light from
//!   +X/+Y), undersides dim, ceilings (objects of [`Category::Ceiling`]) dimmer still; a small
//!   head-light term darkens surfaces seen at grazing angles, and a mild falloff darkens distant
//!   surfaces.
//! * **Texture**: per-voxel variation from a deterministic hash of the voxel coordinates, by
//!   [`Texture`] (paint very subtle, wood streaks along the grain, tile grout lines, fabric soft
//!   noise, stone coarse noise, leaves strong noise, glass dark and glossy, metal brushed, ceramic
//!   glazed), plus a view-dependent gloss on glass, ceramic, metal, tile and wood.
//! * **No moiré**: every voxel-scale pattern fades to its mean when a voxel covers fewer than two
//!   pixels (it is gone at one pixel; the size accounts for foreshortening), and the sub-voxel
//!   grout lines fade when they get thinner than a pixel, so distant and grazing surfaces are
//!   smooth instead of striped.
//!
//! **Flat-shaded voxels.** Light and texture are evaluated once per voxel face, at its centre, so
//! every pixel of a voxel face has the same colour (only tile grout varies inside a voxel). That
//! is the voxel look, and it is what makes shading cheap: a row is shaded in two passes, a
//! branch-free one (vectorised: depth and the hit's in-plane voxel coordinates for every pixel)
//! and one over runs of pixels that see the same voxel face, which reuses the colour of the row
//! above when that row saw the same face and computes it otherwise. The colour of a face does not
//! depend on where it was computed, so images are deterministic.

use crate::category::Category;
use crate::mesh::{FaceDir, Quad};
use crate::render::raster::{INDEX_MASK, NO_QUAD, View};
use crate::scene::{InstanceId, Scene, Texture};

/// What the shader needs to know about one quad.
#[derive(Debug, Clone, Copy)]
pub(crate) struct QuadLook {
    /// Instance id written to the semantic image.
    instance: u32,
    /// Base colour times the face's light, sRGB in 0..1.
    lit: [f32; 3],
    texture: Texture,
    /// Axis of the normal and the in-plane axes (u, v).
    axis: u8,
    ua: u8,
    va: u8,
    /// Voxel layer along the normal's axis.
    layer: i32,
    /// Whether the normal points along the positive axis.
    positive: bool,
    /// Gloss `a + b·(1 − cos)³`.
    gloss: [f32; 2],
    /// A per-instance salt for patterns that should differ between objects.
    salt: u32,
}

impl QuadLook {
    pub(crate) fn new(q: &Quad, scene: &Scene) -> Self {
        let (instance, material) =
            scene.surface(q.cell).map_or((0, None), |s| (s.instance.0, Some(s.material)));
        let base = material.map_or([0.5; 3], |m| m.color.map(|c| f32::from(c) / 255.0));
        let texture = material.map_or(Texture::Paint, |m| m.texture);
        let ceiling =
            scene.object(InstanceId(instance)).is_some_and(|o| o.category == Category::Ceiling);
        let light = face_light(q.dir) * if ceiling { 0.78 } else { 1.0 };
        let (albedo, gloss) = match texture {
            Texture::Glass => (0.55, [0.02, 0.14]),
            Texture::Ceramic => (1.0, [0.03, 0.20]),
            Texture::Metal => (1.0, [0.02, 0.15]),
            Texture::Tile => (1.0, [0.0, 0.06]),
            Texture::Wood => (1.0, [0.0, 0.03]),
            _ => (1.0, [0.0, 0.0]),
        };
        let (ua, va) = q.dir.plane_axes();
        Self {
            instance,
            lit: base.map(|c| c * light * albedo),
            texture,
            axis: q.dir.axis() as u8,
            ua: ua as u8,
            va: va as u8,
            layer: q.layer(),
            positive: q.dir.is_positive(),
            gloss,
            salt: instance.wrapping_mul(0x9e37_79b9),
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

#[inline]
fn to_u8(c: f32) -> u8 {
    // Rounds to nearest by adding 2²³ (the integer lands in the low mantissa bits): much cheaper
    // than a saturating `as` cast in the inner loop.
    ((c * 255.0).clamp(0.0, 255.0) + 8_388_608.0).to_bits() as u8
}

/// `floor` for the pixel math, branch-free and without a libm call: rounds `x − ½` to the
/// nearest integer by adding 1.5·2²³ (the integer lands in the low mantissa bits). Correct for
/// |x| < 2²¹ except exactly at integers, where it may return `x − 1` (a voxel boundary, where
/// either voxel is right).
#[inline]
fn floor_i32(x: f32) -> i32 {
    ((x - 0.5) + 12_582_912.0).to_bits() as i32 - 0x4b40_0000
}

/// A 32-bit hash of integer voxel coordinates and a salt.
#[inline]
fn hash3(x: i32, y: i32, z: i32, salt: u32) -> u32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f)
        ^ salt;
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

/// Tile side in voxels, grout half-width as a fraction of a voxel, and how dark grout is.
const TILE_VOXELS: i32 = 6;
const GROUT_HALF: f32 = 0.12;
const GROUT_DARK: f32 = 0.30;

/// The per-voxel colour multiplier of a texture (around 1), faded by `fade` (0 = the mean,
/// 1 = full contrast).
fn voxel_variation(look: &QuadLook, voxel: [i32; 3], iuv: [i32; 2], fade: f32) -> [f32; 3] {
    let [x, y, z] = voxel;
    let salt = look.salt;
    let m = match look.texture {
        Texture::Paint => 1.0 + 0.01 * fade * noise(x, y, z, 1),
        Texture::Wood => {
            // Streaks along the grain (X on horizontal faces, horizontal on vertical faces):
            // the streak value depends on the across-grain coordinate only.
            let across = if look.axis == 2 { y } else { z };
            let streak = noise(across, across.div_euclid(3), i32::from(look.axis), 2 ^ salt);
            1.0 + fade * (0.07 * streak + 0.025 * noise(x, y, z, 3))
        }
        Texture::Tile => {
            let tile = |c: i32| c.div_euclid(TILE_VOXELS);
            1.0 + 0.035 * fade * noise(tile(iuv[0]), tile(iuv[1]), look.layer, 4 ^ salt)
        }
        Texture::Fabric => {
            1.0 + fade * (0.045 * noise(x, y, z, 5) + 0.03 * noise(x >> 1, y >> 1, z >> 1, 6))
        }
        Texture::Stone => {
            let coarse = noise(x.div_euclid(3), y.div_euclid(3), z.div_euclid(3), 7);
            1.0 + fade * (0.07 * coarse + 0.04 * noise(x, y, z, 8))
        }
        Texture::Leaf => {
            let m = 1.0 + fade * 0.32 * noise(x, y, z, 9);
            let hue = fade * noise(x, y, z, 10);
            return [m * (1.0 + 0.12 * hue), m, m * (1.0 - 0.10 * hue)];
        }
        Texture::Glass => 1.0,
        Texture::Metal => 1.0 + fade * 0.05 * noise(iuv[1], look.layer, i32::from(look.axis), 11),
        Texture::Ceramic => 1.0 + 0.012 * fade * noise(x, y, z, 12),
    };
    [m; 3]
}

/// The grout factor of a tile at in-plane voxel `iuv` with fractional position `frac` in the
/// voxel, for `voxel_px` pixels per voxel.
#[inline]
fn grout(iuv: [i32; 2], frac: [f32; 2], voxel_px: f32) -> f32 {
    let near = |i: i32, f: f32| match i.rem_euclid(TILE_VOXELS) {
        0 => f < GROUT_HALF,
        r if r == TILE_VOXELS - 1 => f > 1.0 - GROUT_HALF,
        _ => false,
    };
    let line_px = 2.0 * GROUT_HALF * voxel_px;
    let line_fade = (line_px - 0.5).clamp(0.0, 1.0);
    let mean = 1.0 - GROUT_DARK * (4.0 * GROUT_HALF / TILE_VOXELS as f32);
    let sharp = if near(iuv[0], frac[0]) || near(iuv[1], frac[1]) { 1.0 - GROUT_DARK } else { 1.0 };
    mean + line_fade * (sharp - mean)
}

/// Background colour and depth limit for [`Shader`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct ShadeParams {
    pub(crate) background: [u8; 3],
    pub(crate) max_depth_m: f32,
}

/// The lit colour of one voxel face seen from the camera, before grout, and its size on screen
/// in pixels.
///
/// Lighting is evaluated at the centre of the face (`centre`, grid units), so every pixel of a
/// voxel face gets the same colour: the flat-shaded voxel look, and it lets [`shade`] compute
/// it once per run of pixels.
#[inline]
fn voxel_color(
    look: &QuadLook,
    voxel: [i32; 3],
    iuv: [i32; 2],
    centre: [f32; 3],
    k: &Consts,
) -> ([f32; 3], f32) {
    let v = [centre[0] - k.cam[0], centre[1] - k.cam[1], centre[2] - k.cam[2]];
    let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let inv_len = 1.0 / len2.sqrt().max(1e-6);
    let cos = (v[usize::from(look.axis)].abs() * inv_len).min(1.0);
    // Distance in metres, and pixels per voxel (foreshortened) at the face centre.
    let r = (k.s * len2 * inv_len).min(20.0);
    let voxel_px = k.f * cos * inv_len;
    // 0 at ≤ 1 px per voxel, 1 at ≥ 2 px: voxel patterns fade out before they alias.
    let fade = (voxel_px - 1.0).clamp(0.0, 1.0);
    let variation = if fade > 0.0 { voxel_variation(look, voxel, iuv, fade) } else { [1.0; 3] };
    // ≈ 1/(1 + 0.035 r) on [0, 20] m, without a division: a mild distance falloff.
    let falloff = 1.0 - r * (0.033 - 0.0008 * r);
    let lum = (0.88 + 0.12 * cos) * falloff;
    let grazing = 1.0 - cos;
    let gloss = (look.gloss[0] + look.gloss[1] * grazing * grazing * grazing) * falloff;
    (
        [
            look.lit[0] * variation[0] * lum + gloss,
            look.lit[1] * variation[1] * lum + gloss,
            look.lit[2] * variation[2] * lum + gloss,
        ],
        voxel_px,
    )
}

/// Per-view constants of [`shade`].
struct Consts {
    cam: [f32; 3],
    /// Voxel size, metres.
    s: f32,
    /// Focal length, pixels.
    f: f32,
}

/// Per-row scratch of [`shade`].
struct RowScratch {
    /// In-plane voxel coordinates `(u, v)` of each pixel's hit, packed as two `i16`.
    uv: Vec<u32>,
    /// z-depth of each pixel before the range test.
    z: Vec<f32>,
    /// Quad codes and `uv` of the previous row (to reuse colours computed there).
    prev_code: Vec<u32>,
    prev_uv: Vec<u32>,
    /// Quad codes of this row (the buffer itself is overwritten with instance ids).
    code: Vec<u32>,
}

fn pack_uv(u: i32, v: i32) -> u32 {
    (u as u32 & 0xffff) | (v as u32) << 16
}

fn unpack_uv(uv: u32) -> [i32; 2] {
    [i32::from(uv as u16 as i16), i32::from((uv >> 16) as u16 as i16)]
}

/// Pass 1 of a row, branch-free so that it vectorises: depth from `1/z` (in place; 0 for no hit
/// or beyond the range) and the in-plane voxel coordinates of the hit (the quad's axis comes from
/// the top bits of its code).
#[allow(clippy::too_many_arguments, reason = "the per-row constants of one inner loop")]
fn row_geometry(
    zs: &mut [f32],
    codes: &[u32],
    scratch: &mut RowScratch,
    x0: f32,
    inv_f: f32,
    row_dir: [f32; 3],
    ax: [f32; 3],
    cam: [f32; 3],
    inv_s: f32,
    max_depth_m: f32,
) {
    let n = zs.len().min(codes.len()).min(scratch.uv.len()).min(scratch.z.len());
    let (zs, codes) = (&mut zs[..n], &codes[..n]);
    let (uvs, raw) = (&mut scratch.uv[..n], &mut scratch.z[..n]);
    let unlimited = max_depth_m.is_nan();
    for (i, (((zv, code), uv), rz)) in
        zs.iter_mut().zip(codes).zip(uvs.iter_mut()).zip(raw.iter_mut()).enumerate()
    {
        let w = *zv;
        let z = 1.0 / w;
        *rz = z;
        let x = (x0 + i as u32 as f32) * inv_f;
        let t = z * inv_s;
        let gx = floor_i32(cam[0] + (row_dir[0] + ax[0] * x) * t);
        let gy = floor_i32(cam[1] + (row_dir[1] + ax[1] * x) * t);
        let gz = floor_i32(cam[2] + (row_dir[2] + ax[2] * x) * t);
        // In-plane axes of a face with normal axis a: u = (a + 1) % 3, v = (a + 2) % 3.
        let axis = code >> crate::render::raster::AXIS_SHIFT;
        let u = if axis == 0 {
            gy
        } else if axis == 1 {
            gz
        } else {
            gx
        };
        let v = if axis == 0 {
            gz
        } else if axis == 1 {
            gx
        } else {
            gy
        };
        *uv = pack_uv(u, v);
        // `w > 0` is false for no hit (0); NaN or +∞ ranges keep every depth.
        let keep = w > 0.0 && (z <= max_depth_m || unlimited);
        *zv = if keep { z } else { 0.0 };
    }
}

/// The depth and semantic images of rasterised pixels without their colour: exactly the values
/// [`Shader::rows`] writes (depth `1/(1/z)` within the range, else 0; the quad's instance, or 0
/// where nothing was hit), appended to `depth` and `semantic`, so that colour can be shaded
/// later from the same buffers.
pub(crate) fn depth_and_instances(
    looks: &[QuadLook],
    max_depth_m: f32,
    inv_depth: &[f32],
    codes: &[u32],
    depth: &mut Vec<f32>,
    semantic: &mut Vec<u32>,
) {
    let unlimited = max_depth_m.is_nan();
    depth.extend(inv_depth.iter().map(|&w| {
        let z = 1.0 / w;
        // The same test as `row_geometry`: no hit (0), or beyond a finite range, is 0.
        let keep = w > 0.0 && (z <= max_depth_m || unlimited);
        if keep { z } else { 0.0 }
    }));
    semantic.extend(
        codes.iter().map(|&code| looks.get((code & INDEX_MASK) as usize).map_or(0, |l| l.instance)),
    );
}

/// The deferred shading pass of one view, run over bands of rows in order (see
/// [`Shader::rows`]): it keeps the previous row's quad codes to reuse colours across rows.
pub(crate) struct Shader<'a> {
    looks: &'a [QuadLook],
    params: &'a ShadeParams,
    k: Consts,
    width: usize,
    inv_f: f32,
    inv_s: f32,
    /// World (grid) direction of the camera axes: columns of `r_wc` = rows of `r_cw`.
    ax: [f32; 3],
    ay: [f32; 3],
    az: [f32; 3],
    cy: f32,
    /// Offset of the first pixel centre from the principal point.
    x0: f32,
    scratch: RowScratch,
    /// The next row [`Shader::rows`] expects.
    next_row: usize,
}

impl<'a> Shader<'a> {
    pub(crate) fn new(looks: &'a [QuadLook], view: &View, params: &'a ShadeParams) -> Self {
        let w = view.width;
        let f = view.f as f32;
        let s = view.voxel_size_m as f32;
        let cam = view.cam.map(|v| v as f32);
        Self {
            looks,
            params,
            k: Consts { cam, s, f },
            width: w,
            inv_f: 1.0 / f,
            inv_s: 1.0 / s,
            ax: view.r_cw[0].map(|v| v as f32),
            ay: view.r_cw[1].map(|v| v as f32),
            az: view.r_cw[2].map(|v| v as f32),
            cy: view.cy as f32,
            x0: 0.5 - view.cx as f32,
            scratch: RowScratch {
                uv: vec![0; w],
                z: vec![0.0; w],
                prev_code: vec![NO_QUAD; w],
                prev_uv: vec![0; w],
                code: vec![NO_QUAD; w],
            },
            next_row: 0,
        }
    }

    /// Turns rows `rows` of the rasteriser's buffers into the three images, in place where
    /// possible: `inv_depth` becomes the depth image and `quad_ids` the semantic image. The
    /// buffers are whole images; bands must come in order, top to bottom, without gaps.
    pub(crate) fn rows(
        &mut self,
        rows: std::ops::Range<usize>,
        inv_depth: &mut [f32],
        quad_ids: &mut [u32],
        rgb: &mut [[u8; 3]],
    ) {
        debug_assert_eq!(rows.start, self.next_row, "bands are shaded in order");
        self.next_row = rows.end;
        let w = self.width;
        let (inv_f, inv_s, x0) = (self.inv_f, self.inv_s, self.x0);
        let (ax, ay, az, cam) = (self.ax, self.ay, self.az, self.k.cam);
        let scratch = &mut self.scratch;
        for row in rows {
            let y = (row as f32 + 0.5 - self.cy) * inv_f;
            let row_dir = [az[0] + ay[0] * y, az[1] + ay[1] * y, az[2] + ay[2] * y];
            let base = row * w;
            let zs = &mut inv_depth[base..base + w];
            let ids = &mut quad_ids[base..base + w];
            let (above, rest) = rgb.split_at_mut(base);
            let px = &mut rest[..w];
            let above = if row == 0 { &[][..] } else { &above[base - w..] };
            scratch.code.copy_from_slice(ids);
            row_geometry(
                zs,
                ids,
                scratch,
                x0,
                inv_f,
                row_dir,
                ax,
                cam,
                inv_s,
                self.params.max_depth_m,
            );
            let hit_uv = |col: usize, ua: usize, va: usize, t: f32| {
                // Grout needs the position inside the voxel: the hit on this very pixel.
                let x = (col as f32 + x0) * inv_f;
                [cam[ua] + (row_dir[ua] + ax[ua] * x) * t, cam[va] + (row_dir[va] + ax[va] * x) * t]
            };
            shade_row(self.looks, scratch, &self.k, self.params.background, above, ids, px, hit_uv);
            std::mem::swap(&mut scratch.prev_code, &mut scratch.code);
            scratch.prev_uv.copy_from_slice(&scratch.uv);
        }
    }
}

/// Pass 2 of a row: colour and instance per run of pixels that see the same voxel face. A run's
/// colour is taken from the row above when that row saw the same voxel face at the run's first
/// or last column, and computed otherwise.
#[allow(clippy::too_many_arguments, reason = "the per-row inputs of one inner loop")]
fn shade_row(
    looks: &[QuadLook],
    scratch: &RowScratch,
    k: &Consts,
    background: [u8; 3],
    above: &[[u8; 3]],
    ids: &mut [u32],
    px: &mut [[u8; 3]],
    hit_uv: impl Fn(usize, usize, usize, f32) -> [f32; 2],
) {
    let inv_s = 1.0 / k.s;
    let codes = &scratch.code;
    let uvs = &scratch.uv;
    let n = ids.len().min(px.len()).min(codes.len()).min(uvs.len());
    let mut col = 0;
    while col < n {
        let code = codes[col];
        let key = uvs[col];
        let mut end = col + 1;
        while end < n && codes[end] == code && uvs[end] == key {
            end += 1;
        }
        let Some(look) = looks.get((code & crate::render::raster::INDEX_MASK) as usize) else {
            ids[col..end].fill(0);
            px[col..end].fill(background);
            col = end;
            continue;
        };
        ids[col..end].fill(look.instance);
        let tile = look.texture == Texture::Tile;
        let seen_above = |c: usize| {
            scratch.prev_code.get(c) == Some(&code) && scratch.prev_uv.get(c) == Some(&key)
        };
        let reuse = if tile {
            None
        } else if seen_above(col) {
            above.get(col)
        } else if seen_above(end - 1) {
            above.get(end - 1)
        } else {
            None
        };
        if let Some(&c) = reuse {
            px[col..end].fill(c);
            col = end;
            continue;
        }
        let [iu, iv] = unpack_uv(key);
        let (axis, ua, va) = (usize::from(look.axis), usize::from(look.ua), usize::from(look.va));
        let mut voxel = [0; 3];
        voxel[axis] = look.layer;
        voxel[ua] = iu;
        voxel[va] = iv;
        let mut centre = [0.0; 3];
        centre[axis] = (look.layer + i32::from(look.positive)) as f32;
        centre[ua] = iu as f32 + 0.5;
        centre[va] = iv as f32 + 0.5;
        let (color, voxel_px) = voxel_color(look, voxel, [iu, iv], centre, k);
        if tile {
            for (c, out) in px.iter_mut().enumerate().take(end).skip(col) {
                let t = scratch.z.get(c).copied().unwrap_or(0.0) * inv_s;
                let [gu, gv] = hit_uv(c, ua, va, t);
                let g = grout([iu, iv], [gu - iu as f32, gv - iv as f32], voxel_px);
                *out = color.map(|ch| to_u8(ch * g));
            }
        } else {
            px[col..end].fill(color.map(to_u8));
        }
        col = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_u8_rounds_and_saturates() {
        assert_eq!(to_u8(0.0), 0);
        assert_eq!(to_u8(1.0), 255);
        assert_eq!(to_u8(2.0), 255);
        assert_eq!(to_u8(-1.0), 0);
        assert_eq!(to_u8(100.4 / 255.0), 100);
        assert_eq!(to_u8(100.6 / 255.0), 101);
    }

    #[test]
    fn fast_floor_matches_floor() {
        for x in [-2.5f32, -1.5, -0.999, -0.3, 0.3, 0.7, 1.25, 7.99, 8191.9, -8191.9, 1e5 + 0.5] {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
        for x in [-1.0f32, 0.0, 1.0, 4096.0] {
            assert!((x as i32 - 1..=x as i32).contains(&floor_i32(x)), "{x}");
        }
    }

    #[test]
    fn grout_fades_to_its_mean() {
        let mean = 1.0 - GROUT_DARK * (4.0 * GROUT_HALF / TILE_VOXELS as f32);
        // Tiny voxels: the line and the tile centre look the same.
        assert_eq!(grout([0, 3], [0.01, 0.5], 0.5), mean);
        assert_eq!(grout([3, 3], [0.5, 0.5], 0.5), mean);
        // Big voxels: grout is dark, tiles are bright.
        assert_eq!(grout([0, 3], [0.01, 0.5], 40.0), 1.0 - GROUT_DARK);
        assert_eq!(grout([3, 3], [0.5, 0.5], 40.0), 1.0);
    }

    #[test]
    fn noise_is_in_range_and_deterministic() {
        for i in -50..50 {
            let n = noise(i, 2 * i, -i, 3);
            assert!((-1.0..1.0).contains(&n));
            assert_eq!(n, noise(i, 2 * i, -i, 3));
        }
    }
}
