//! One 8×8 block: level shift, forward DCT (the accurate integer DCT of the IJG's libjpeg,
//! `jfdctint.c`), quantisation with precomputed reciprocals, zigzag order.
//!
//! The block is held as eight rows of eight `i32` lanes and every step is a loop over lanes with
//! no branches, which the compiler vectorises for whatever the target's baseline is; the
//! arithmetic is integer throughout, so the result is the same on every machine.

use super::tables::ZIGZAG;

/// Eight samples along one direction (the first index) for eight lanes (the second).
type Lanes = [[i16; 8]; 8];

/// Fixed-point bits of the DCT's multipliers.
const CONST_BITS: u32 = 13;
/// Extra bits kept between the two passes.
const PASS1_BITS: u32 = 2;

// The multipliers of jfdctint.c, `round(x × 2^13)`.
const FIX_0_298631336: i32 = 2446;
const FIX_0_390180644: i32 = 3196;
const FIX_0_541196100: i32 = 4433;
const FIX_0_765366865: i32 = 6270;
const FIX_0_899976223: i32 = 7373;
const FIX_1_175875602: i32 = 9633;
const FIX_1_501321110: i32 = 12299;
const FIX_1_847759065: i32 = 15137;
const FIX_1_961570560: i32 = 16069;
const FIX_2_053119869: i32 = 16819;
const FIX_2_562915447: i32 = 20995;
const FIX_3_072711026: i32 = 25172;

/// `x / 2^n`, rounded (half up), as a coefficient.
#[inline]
fn descale(x: i32, n: u32) -> i16 {
    ((x + (1 << (n - 1))) >> n) as i16
}

/// `a × c` in 32 bits (16-bit operands, so that the compiler multiplies 16-bit lanes).
#[inline]
fn mul(a: i16, c: i32) -> i32 {
    i32::from(a) * c
}

/// The 1-D DCT along the first index of `d`, in all eight lanes: jfdctint.c's arithmetic, with
/// its two shared products (`z1` of the even part, `z5` of the odd part) distributed so that
/// every multiplier's operand is a sum of at most four inputs. The first pass scales its output
/// up by `2^PASS1_BITS`; the second removes that, leaving the 2-D result 8 times the
/// orthonormal DCT.
///
/// Ranges (the reason 16 bits suffice): first-pass inputs are level-shifted samples
/// (−128..=127) and its outputs at most 4096 in magnitude, so second-pass sums of four inputs
/// stay within ±16384 and the final coefficients within ±8192.
#[inline]
fn dct_pass<const FIRST: bool>(d: &Lanes) -> Lanes {
    let mut out = [[0i16; 8]; 8];
    let odd_bits = if FIRST { CONST_BITS - PASS1_BITS } else { CONST_BITS + PASS1_BITS };
    for l in 0..8 {
        let tmp0 = d[0][l].wrapping_add(d[7][l]);
        let tmp7 = d[0][l].wrapping_sub(d[7][l]);
        let tmp1 = d[1][l].wrapping_add(d[6][l]);
        let tmp6 = d[1][l].wrapping_sub(d[6][l]);
        let tmp2 = d[2][l].wrapping_add(d[5][l]);
        let tmp5 = d[2][l].wrapping_sub(d[5][l]);
        let tmp3 = d[3][l].wrapping_add(d[4][l]);
        let tmp4 = d[3][l].wrapping_sub(d[4][l]);

        let tmp10 = tmp0.wrapping_add(tmp3);
        let tmp13 = tmp0.wrapping_sub(tmp3);
        let tmp11 = tmp1.wrapping_add(tmp2);
        let tmp12 = tmp1.wrapping_sub(tmp2);
        let (sum, difference) =
            (i32::from(tmp10) + i32::from(tmp11), i32::from(tmp10) - i32::from(tmp11));
        if FIRST {
            out[0][l] = (sum << PASS1_BITS) as i16;
            out[4][l] = (difference << PASS1_BITS) as i16;
        } else {
            out[0][l] = descale(sum, PASS1_BITS);
            out[4][l] = descale(difference, PASS1_BITS);
        }
        // z1 = (tmp12 + tmp13) × FIX_0_541196100, distributed.
        out[2][l] = descale(
            mul(tmp13, FIX_0_541196100 + FIX_0_765366865) + mul(tmp12, FIX_0_541196100),
            odd_bits,
        );
        out[6][l] = descale(
            mul(tmp13, FIX_0_541196100) - mul(tmp12, FIX_1_847759065 - FIX_0_541196100),
            odd_bits,
        );

        let (s1, s2) = (tmp4.wrapping_add(tmp7), tmp5.wrapping_add(tmp6));
        let (s3, s4) = (tmp4.wrapping_add(tmp6), tmp5.wrapping_add(tmp7));
        // z5 = (s3 + s4) × FIX_1_175875602, distributed into z3 and z4.
        let z1 = -mul(s1, FIX_0_899976223);
        let z2 = -mul(s2, FIX_2_562915447);
        let z3 = mul(s3, FIX_1_175875602 - FIX_1_961570560) + mul(s4, FIX_1_175875602);
        let z4 = mul(s3, FIX_1_175875602) + mul(s4, FIX_1_175875602 - FIX_0_390180644);
        out[7][l] = descale(mul(tmp4, FIX_0_298631336) + z1 + z3, odd_bits);
        out[5][l] = descale(mul(tmp5, FIX_2_053119869) + z2 + z4, odd_bits);
        out[3][l] = descale(mul(tmp6, FIX_3_072711026) + z2 + z3, odd_bits);
        out[1][l] = descale(mul(tmp7, FIX_1_501321110) + z1 + z4, odd_bits);
    }
    out
}

/// The reciprocal, correction and scale with which two 16-bit high multiplications divide by
/// `divisor` (8..=2040) rounding to nearest, exactly (libjpeg-turbo's `compute_reciprocal`):
/// `q = (((m + correction) × reciprocal) >> 16) × scale >> 16`.
fn reciprocal(divisor: u32) -> (u16, u16, u16) {
    let floor_log2 = divisor.ilog2();
    let mut bits = 16 + floor_log2;
    let mut reciprocal = (1u32 << bits) / divisor;
    let remainder = (1u32 << bits) % divisor;
    let mut correction = divisor / 2;
    if remainder == 0 {
        // A power of two: the reciprocal would need 17 bits.
        reciprocal >>= 1;
        bits -= 1;
    } else if remainder <= divisor / 2 {
        correction += 1;
    } else {
        reciprocal += 1;
    }
    (reciprocal as u16, correction as u16, (1u32 << (32 - bits)) as u16)
}

/// A quantisation table prepared for [`Quantiser::block`].
///
/// The DCT's output is transposed (`[horizontal frequency][vertical frequency]`, the transpose
/// of the natural order), so the tables here are kept in that order.
pub(super) struct Quantiser {
    /// See [`reciprocal`]; the divisor is 8 × the table entry (the DCT's scale).
    reciprocal: [u16; 64],
    /// See [`reciprocal`].
    correction: [u16; 64],
    /// See [`reciprocal`].
    scale: [u16; 64],
    /// The largest magnitude baseline Huffman coding can carry at each position (2047 for DC,
    /// 1023 for AC).
    limit: [u16; 64],
}

/// Transposed-order index (`[horizontal frequency][vertical frequency]`) of natural index `i`.
const fn transposed(i: usize) -> usize {
    (i % 8) * 8 + i / 8
}

/// For each zigzag position, the index of its coefficient in [`Coefficients::values`].
pub(super) const ZIGZAG_TRANSPOSED: [u8; 64] = {
    let mut out = [0u8; 64];
    let mut k = 0;
    while k < 64 {
        out[k] = transposed(ZIGZAG[k]) as u8;
        k += 1;
    }
    out
};

/// `ZIGZAG_BITS[n][v]`: the zigzag-order bits of the coefficients `4n..4n + 4` (transposed
/// order) whose bits are set in the nibble `v`; a transposed-order mask becomes a zigzag-order
/// one with 16 look-ups.
const ZIGZAG_BITS: [[u64; 16]; 16] = {
    let mut zigzag_of = [0u32; 64];
    let mut k = 0;
    while k < 64 {
        zigzag_of[ZIGZAG_TRANSPOSED[k] as usize] = k as u32;
        k += 1;
    }
    let mut out = [[0u64; 16]; 16];
    let mut n = 0;
    while n < 16 {
        let mut v = 0;
        while v < 16 {
            let mut bit = 0;
            while bit < 4 {
                if v & (1 << bit) != 0 {
                    out[n][v] |= 1 << zigzag_of[4 * n + bit];
                }
                bit += 1;
            }
            v += 1;
        }
        n += 1;
    }
    out
};

/// One block's quantised coefficients.
pub(super) struct Coefficients {
    /// In transposed order (see [`ZIGZAG_TRANSPOSED`]).
    pub values: [i16; 64],
    /// Bit `k` set where the coefficient at zigzag position `k` is not zero.
    pub nonzero_zigzag: u64,
}

impl Coefficients {
    /// All zero.
    pub(super) fn new() -> Self {
        Self { values: [0; 64], nonzero_zigzag: 0 }
    }
}

/// Bit `i` set where `values[i] != 0`.
#[inline]
fn nonzero_mask(values: &[i16; 64]) -> u64 {
    // One byte 0 or 1 per coefficient (vectorised compares), then each 8 bytes gathered into
    // 8 bits by one multiplication: byte i (value b) times 2^(56 − 7i) puts b at bit 56 + i,
    // and no two partial products overlap.
    let flags: [u8; 64] = std::array::from_fn(|i| u8::from(values[i] != 0));
    let mut mask = 0u64;
    for (j, eight) in flags.chunks_exact(8).enumerate() {
        let bytes = u64::from_le_bytes(std::array::from_fn(|i| eight[i]));
        mask |= (bytes.wrapping_mul(0x0102_0408_1020_4080) >> 56) << (8 * j);
    }
    mask
}

/// `mask` (bits in transposed order) in zigzag order.
#[inline]
fn to_zigzag(mask: u64) -> u64 {
    let mut out = 0;
    for (n, bits) in ZIGZAG_BITS.iter().enumerate() {
        out |= bits[((mask >> (4 * n)) & 15) as usize];
    }
    out
}

/// Rows of 16-bit lanes interleaved: `a0 b0 a1 b1 a2 b2 a3 b3` from the low halves…
#[inline]
fn interleave_16(a: [i16; 8], b: [i16; 8]) -> ([i16; 8], [i16; 8]) {
    (
        [a[0], b[0], a[1], b[1], a[2], b[2], a[3], b[3]],
        [a[4], b[4], a[5], b[5], a[6], b[6], a[7], b[7]],
    )
}

/// … of pairs of lanes …
#[inline]
fn interleave_32(a: [i16; 8], b: [i16; 8]) -> ([i16; 8], [i16; 8]) {
    (
        [a[0], a[1], b[0], b[1], a[2], a[3], b[2], b[3]],
        [a[4], a[5], b[4], b[5], a[6], a[7], b[6], b[7]],
    )
}

/// … and of halves (the three stages of an 8×8 transpose by unpacking).
#[inline]
fn interleave_64(a: [i16; 8], b: [i16; 8]) -> ([i16; 8], [i16; 8]) {
    (
        [a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]],
        [a[4], a[5], a[6], a[7], b[4], b[5], b[6], b[7]],
    )
}

/// The transpose of `r`.
#[inline]
fn transpose(r: &Lanes) -> Lanes {
    let (t0, t1) = interleave_16(r[0], r[1]);
    let (t2, t3) = interleave_16(r[2], r[3]);
    let (t4, t5) = interleave_16(r[4], r[5]);
    let (t6, t7) = interleave_16(r[6], r[7]);
    let (u0, u1) = interleave_32(t0, t2);
    let (u2, u3) = interleave_32(t1, t3);
    let (u4, u5) = interleave_32(t4, t6);
    let (u6, u7) = interleave_32(t5, t7);
    let (c0, c1) = interleave_64(u0, u4);
    let (c2, c3) = interleave_64(u1, u5);
    let (c4, c5) = interleave_64(u2, u6);
    let (c6, c7) = interleave_64(u3, u7);
    [c0, c1, c2, c3, c4, c5, c6, c7]
}

impl Quantiser {
    /// The quantiser of `table` (natural order, entries 1..=255).
    pub(super) fn new(table: &[u8; 64]) -> Self {
        let divisors: [u32; 64] =
            std::array::from_fn(|i| 8 * u32::from(table[transposed(i)].max(1)));
        let parts = divisors.map(reciprocal);
        Self {
            reciprocal: parts.map(|p| p.0),
            correction: parts.map(|p| p.1),
            scale: parts.map(|p| p.2),
            limit: std::array::from_fn(|i| if i == 0 { 2047 } else { 1023 }),
        }
    }

    /// Sets `out` to the quantised DCT coefficients of the 8×8 block of `plane` (8-bit samples,
    /// `stride` bytes a row) whose top-left sample is at `offset`.
    #[inline]
    pub(super) fn block(&self, plane: &[u8], offset: usize, stride: usize, out: &mut Coefficients) {
        let mut rows = [[0i16; 8]; 8];
        for (r, row) in rows.iter_mut().enumerate() {
            let start = offset + r * stride;
            if let Some(samples) = plane.get(start..start + 8) {
                for (lane, &sample) in row.iter_mut().zip(samples) {
                    *lane = i16::from(sample) - 128;
                }
            }
        }
        // Vertical pass (lanes are columns), transpose, horizontal pass (lanes are rows).
        let coefficients = dct_pass::<false>(&transpose(&dct_pass::<true>(&rows)));
        let flat = coefficients.as_flattened();
        #[allow(clippy::needless_range_loop, reason = "six arrays in step read clearer indexed")]
        for i in 0..64 {
            let c = flat[i];
            let sign = c >> 15;
            let magnitude = (c ^ sign).wrapping_sub(sign) as u16;
            let t = (u32::from(magnitude.wrapping_add(self.correction[i]))
                * u32::from(self.reciprocal[i]))
                >> 16;
            let q = ((t * u32::from(self.scale[i])) >> 16) as u16;
            out.values[i] = (q.min(self.limit[i]) as i16 ^ sign).wrapping_sub(sign);
        }
        out.nonzero_zigzag = to_zigzag(nonzero_mask(&out.values));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_transpose_and_the_zigzag_masks_agree_with_their_definitions() {
        let rows: Lanes = std::array::from_fn(|r| std::array::from_fn(|c| (r * 8 + c) as i16));
        let t = transpose(&rows);
        for (r, row) in rows.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                assert_eq!(t[c][r], v);
            }
        }
        for i in 0..64 {
            let mut values = [0i16; 64];
            values[i] = -3;
            let k = ZIGZAG_TRANSPOSED.iter().position(|&p| usize::from(p) == i).unwrap_or(64);
            assert_eq!(to_zigzag(nonzero_mask(&values)), 1 << k, "coefficient {i}");
        }
    }

    #[test]
    fn reciprocals_divide_exactly_rounding_to_nearest() {
        for divisor in (8..=2040).step_by(8) {
            let (reciprocal, correction, scale) = reciprocal(divisor);
            for magnitude in (0..=9000u32).step_by(7).chain([divisor / 2, divisor / 2 + 1]) {
                let t = ((magnitude + u32::from(correction)) * u32::from(reciprocal)) >> 16;
                let q = (t * u32::from(scale)) >> 16;
                assert_eq!(q, (magnitude + divisor / 2) / divisor, "{magnitude} / {divisor}");
            }
        }
    }
}
