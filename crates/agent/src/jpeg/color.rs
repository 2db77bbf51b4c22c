//! RGB to YCbCr (JFIF, BT.601 full range) in 16-bit fixed point, one MCU row at a time into
//! planar buffers, with 2×2 box-averaged chroma for 4:2:0 and edge replication to whole MCUs.

/// How the chroma planes are sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Sampling {
    /// 4:2:0: one chroma sample per 2×2 pixels (MCU 16×16: four luma blocks, one of each chroma).
    Subsampled,
    /// 4:4:4: one chroma sample per pixel (MCU 8×8: one block of each component).
    Full,
}

impl Sampling {
    /// The MCU's side in pixels.
    pub(super) fn mcu_px(self) -> usize {
        match self {
            Self::Subsampled => 16,
            Self::Full => 8,
        }
    }
}

/// Luma weights of R, G, B, × 2^16.
const Y_WEIGHTS: [i32; 3] = [19_595, 38_470, 7_471];
/// Cb weights, × 2^16.
const CB_WEIGHTS: [i32; 3] = [-11_059, -21_709, 32_768];
/// Cr weights, × 2^16.
const CR_WEIGHTS: [i32; 3] = [32_768, -27_439, -5_329];

/// `weights · (r, g, b)` in 2^`shift` fixed point plus 128 × `offset_128` (0 for luma, 1 for
/// chroma), rounded; the rounding is just under a half for chroma so that the result stays
/// within 0..=255 with no clamp.
#[inline]
fn convert(weights: [i32; 3], r: i32, g: i32, b: i32, shift: u32, offset_128: i32) -> u8 {
    let bias = (offset_128 << (shift + 7)) + (1 << (shift - 1)) - offset_128;
    ((weights[0] * r + weights[1] * g + weights[2] * b + bias) >> shift) as u8
}

/// One MCU row of the three planes, padded to whole MCUs.
pub(super) struct Band {
    /// Luma, `luma_stride` × the MCU height.
    pub luma: Vec<u8>,
    /// Cb, `chroma_stride` × 8 (4:2:0) or × the MCU height (4:4:4).
    pub cb: Vec<u8>,
    /// Cr, like `cb`.
    pub cr: Vec<u8>,
    /// Bytes per luma row (the padded width).
    pub luma_stride: usize,
    /// Bytes per chroma row.
    pub chroma_stride: usize,
    /// The sampling.
    sampling: Sampling,
}

impl Band {
    /// An empty band for images `mcus_x` MCUs wide.
    pub(super) fn new(mcus_x: usize, sampling: Sampling) -> Self {
        let luma_stride = mcus_x * sampling.mcu_px();
        let chroma_stride = match sampling {
            Sampling::Subsampled => mcus_x * 8,
            Sampling::Full => luma_stride,
        };
        Self {
            luma: vec![0; luma_stride * sampling.mcu_px()],
            cb: vec![0; chroma_stride * 8],
            cr: vec![0; chroma_stride * 8],
            luma_stride,
            chroma_stride,
            sampling,
        }
    }

    /// Converts the MCU row whose first pixel row is `y0` of `rgb` (`width` × `height`, RGB,
    /// row-major); rows below the image repeat its last row, columns right of it its last
    /// column.
    pub(super) fn fill(&mut self, rgb: &[u8], width: usize, height: usize, y0: usize) {
        let row = |y: usize| {
            let y = y.min(height - 1);
            &rgb[y * width * 3..(y + 1) * width * 3]
        };
        match self.sampling {
            Sampling::Subsampled => {
                let luma_rows = self.luma.chunks_exact_mut(self.luma_stride * 2);
                let cb_rows = self.cb.chunks_exact_mut(self.chroma_stride);
                let cr_rows = self.cr.chunks_exact_mut(self.chroma_stride);
                for (j, ((luma, cb), cr)) in luma_rows.zip(cb_rows).zip(cr_rows).enumerate() {
                    let (top, bottom) = (row(y0 + 2 * j), row(y0 + 2 * j + 1));
                    subsampled_rows((top, bottom), luma.split_at_mut(self.luma_stride), cb, cr);
                }
            }
            Sampling::Full => {
                let luma_rows = self.luma.chunks_exact_mut(self.luma_stride);
                let cb_rows = self.cb.chunks_exact_mut(self.chroma_stride);
                let cr_rows = self.cr.chunks_exact_mut(self.chroma_stride);
                for (j, ((luma, cb), cr)) in luma_rows.zip(cb_rows).zip(cr_rows).enumerate() {
                    full_row(row(y0 + j), luma, cb, cr);
                }
            }
        }
    }
}

/// Repeats the last of the first `filled` samples of `out` to its end.
fn replicate(out: &mut [u8], filled: usize) {
    if let Some(&last) = filled.checked_sub(1).and_then(|i| out.get(i))
        && let Some(rest) = out.get_mut(filled..)
    {
        rest.fill(last);
    }
}

/// Luma of two rows (`top`, `bottom`) into `luma_top` and `luma_bottom`, and Cb and Cr of
/// their 2×2 blocks into `cb` and `cr`, each pixel read once (padded by replication; an odd last
/// column counts twice in its block).
fn subsampled_rows(
    (top, bottom): (&[u8], &[u8]),
    (luma_top, luma_bottom): (&mut [u8], &mut [u8]),
    cb: &mut [u8],
    cr: &mut [u8],
) {
    let n = top.len() / 3;
    let pairs = n / 2;
    let luma = luma_top.chunks_exact_mut(2).zip(luma_bottom.chunks_exact_mut(2));
    let chroma = cb.iter_mut().zip(cr.iter_mut());
    let pixels = top.chunks_exact(6).zip(bottom.chunks_exact(6));
    for (((yt, yb), (cb, cr)), (t, b)) in luma.zip(chroma).zip(pixels) {
        let px =
            |p: &[u8], at: usize| (i32::from(p[at]), i32::from(p[at + 1]), i32::from(p[at + 2]));
        let quad = [px(t, 0), px(t, 3), px(b, 0), px(b, 3)];
        let [y0, y1, y2, y3] = quad.map(|(r, g, b)| convert(Y_WEIGHTS, r, g, b, 16, 0));
        (yt[0], yt[1], yb[0], yb[1]) = (y0, y1, y2, y3);
        let (r, g, b) = quad.iter().fold((0, 0, 0), |s, p| (s.0 + p.0, s.1 + p.1, s.2 + p.2));
        *cb = convert(CB_WEIGHTS, r, g, b, 18, 1);
        *cr = convert(CR_WEIGHTS, r, g, b, 18, 1);
    }
    if n % 2 == 1 {
        // The last pixel alone: its block repeats it horizontally.
        let (t, b) = (&top[3 * (n - 1)..], &bottom[3 * (n - 1)..]);
        let s = |c: usize| 2 * (i32::from(t[c]) + i32::from(b[c]));
        let (r, g, bl) = (s(0), s(1), s(2));
        cb[pairs] = convert(CB_WEIGHTS, r, g, bl, 18, 1);
        cr[pairs] = convert(CR_WEIGHTS, r, g, bl, 18, 1);
        luma_top[n - 1] =
            convert(Y_WEIGHTS, i32::from(t[0]), i32::from(t[1]), i32::from(t[2]), 16, 0);
        luma_bottom[n - 1] =
            convert(Y_WEIGHTS, i32::from(b[0]), i32::from(b[1]), i32::from(b[2]), 16, 0);
    }
    replicate(luma_top, n);
    replicate(luma_bottom, n);
    replicate(cb, n.div_ceil(2));
    replicate(cr, n.div_ceil(2));
}

/// Y, Cb and Cr of one row of RGB pixels (padded by replication).
fn full_row(rgb: &[u8], luma: &mut [u8], cb: &mut [u8], cr: &mut [u8]) {
    let n = rgb.len() / 3;
    let outputs = luma.iter_mut().zip(cb.iter_mut()).zip(cr.iter_mut());
    for (((y, cb), cr), p) in outputs.zip(rgb.chunks_exact(3)) {
        let (r, g, b) = (i32::from(p[0]), i32::from(p[1]), i32::from(p[2]));
        *y = convert(Y_WEIGHTS, r, g, b, 16, 0);
        *cb = convert(CB_WEIGHTS, r, g, b, 16, 1);
        *cr = convert(CR_WEIGHTS, r, g, b, 16, 1);
    }
    replicate(luma, n);
    replicate(cb, n);
    replicate(cr, n);
}
