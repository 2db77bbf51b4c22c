//! One 8×8 block: level shift, forward DCT (the accurate integer DCT of the IJG's libjpeg,
//! `jfdctint.c`), quantisation with precomputed reciprocals, zigzag order.
//!
//! The block is held as eight rows of eight `i32` lanes and every step is a loop over lanes with
//! no branches, which the compiler vectorises for whatever the target's baseline is; the
//! arithmetic is integer throughout, so the result is the same on every machine.

use super::tables::ZIGZAG;

/// Eight samples along one direction (the first index) for eight lanes (the second).
type Lanes = [[i32; 8]; 8];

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

/// Fixed-point bits of the quantisation reciprocals.
const RECIPROCAL_BITS: u32 = 20;

/// `x / 2^n`, rounded (half up).
#[inline(always)]
fn descale(x: i32, n: u32) -> i32 {
    (x + (1 << (n - 1))) >> n
}

/// The 1-D DCT along the first index of `d`, in all eight lanes. The first pass scales its
/// output up by `2^PASS1_BITS`; the second removes that, leaving the 2-D result 8 times the
/// orthonormal DCT.
#[inline(always)]
fn dct_pass<const FIRST: bool>(d: &Lanes) -> Lanes {
    let mut out = [[0i32; 8]; 8];
    let odd_bits = if FIRST { CONST_BITS - PASS1_BITS } else { CONST_BITS + PASS1_BITS };
    for l in 0..8 {
        let tmp0 = d[0][l] + d[7][l];
        let tmp7 = d[0][l] - d[7][l];
        let tmp1 = d[1][l] + d[6][l];
        let tmp6 = d[1][l] - d[6][l];
        let tmp2 = d[2][l] + d[5][l];
        let tmp5 = d[2][l] - d[5][l];
        let tmp3 = d[3][l] + d[4][l];
        let tmp4 = d[3][l] - d[4][l];

        let tmp10 = tmp0 + tmp3;
        let tmp13 = tmp0 - tmp3;
        let tmp11 = tmp1 + tmp2;
        let tmp12 = tmp1 - tmp2;
        if FIRST {
            out[0][l] = (tmp10 + tmp11) << PASS1_BITS;
            out[4][l] = (tmp10 - tmp11) << PASS1_BITS;
        } else {
            out[0][l] = descale(tmp10 + tmp11, PASS1_BITS);
            out[4][l] = descale(tmp10 - tmp11, PASS1_BITS);
        }
        let z1 = (tmp12 + tmp13) * FIX_0_541196100;
        out[2][l] = descale(z1 + tmp13 * FIX_0_765366865, odd_bits);
        out[6][l] = descale(z1 - tmp12 * FIX_1_847759065, odd_bits);

        let z1 = tmp4 + tmp7;
        let z2 = tmp5 + tmp6;
        let z3 = tmp4 + tmp6;
        let z4 = tmp5 + tmp7;
        let z5 = (z3 + z4) * FIX_1_175875602;
        let tmp4 = tmp4 * FIX_0_298631336;
        let tmp5 = tmp5 * FIX_2_053119869;
        let tmp6 = tmp6 * FIX_3_072711026;
        let tmp7 = tmp7 * FIX_1_501321110;
        let z1 = -z1 * FIX_0_899976223;
        let z2 = -z2 * FIX_2_562915447;
        let z3 = z5 - z3 * FIX_1_961570560;
        let z4 = z5 - z4 * FIX_0_390180644;
        out[7][l] = descale(tmp4 + z1 + z3, odd_bits);
        out[5][l] = descale(tmp5 + z2 + z4, odd_bits);
        out[3][l] = descale(tmp6 + z2 + z3, odd_bits);
        out[1][l] = descale(tmp7 + z1 + z4, odd_bits);
    }
    out
}

/// A quantisation table prepared for [`Quantiser::block`].
///
/// The DCT's output is transposed (`[horizontal frequency][vertical frequency]`, the transpose
/// of the natural order), so the tables here are kept in that order.
pub(super) struct Quantiser {
    /// `ceil(2^RECIPROCAL_BITS / divisor)`, the divisor being 8 × the table entry (the DCT's
    /// scale); transposed order.
    reciprocal: [u32; 64],
    /// Half the divisor (rounding to nearest); transposed order.
    half: [u32; 64],
    /// The largest magnitude baseline Huffman coding can carry at each position (2047 for DC,
    /// 1023 for AC); transposed order.
    limit: [u32; 64],
    /// For each zigzag position, the index of its coefficient in transposed order.
    zigzag: [usize; 64],
}

impl Quantiser {
    /// The quantiser of `table` (natural order, entries 1..=255).
    pub(super) fn new(table: &[u8; 64]) -> Self {
        let transposed = |i: usize| (i % 8) * 8 + i / 8;
        let divisor = |i: usize| 8 * u32::from(table[transposed(i)].max(1));
        Self {
            reciprocal: std::array::from_fn(|i| (1u32 << RECIPROCAL_BITS).div_ceil(divisor(i))),
            half: std::array::from_fn(|i| divisor(i) / 2),
            limit: std::array::from_fn(|i| if i == 0 { 2047 } else { 1023 }),
            zigzag: ZIGZAG.map(transposed),
        }
    }

    /// The quantised DCT coefficients, in zigzag order, of the 8×8 block of `plane` (8-bit
    /// samples, `stride` bytes a row) whose top-left sample is at `offset`.
    #[inline]
    pub(super) fn block(&self, plane: &[u8], offset: usize, stride: usize) -> [i32; 64] {
        let mut rows = [[0i32; 8]; 8];
        for (r, row) in rows.iter_mut().enumerate() {
            let start = offset + r * stride;
            if let Some(samples) = plane.get(start..start + 8) {
                for (lane, &sample) in row.iter_mut().zip(samples) {
                    *lane = i32::from(sample) - 128;
                }
            }
        }
        // Vertical pass (lanes are columns), transpose, horizontal pass (lanes are rows).
        let vertical = dct_pass::<true>(&rows);
        let transposed: Lanes = std::array::from_fn(|i| std::array::from_fn(|j| vertical[j][i]));
        let coefficients = dct_pass::<false>(&transposed);
        let flat = coefficients.as_flattened();
        let mut quantised = [0i32; 64];
        for i in 0..64 {
            let c = flat[i];
            let sign = c >> 31;
            let magnitude = ((c ^ sign) - sign) as u32;
            let q = (((magnitude + self.half[i]) * self.reciprocal[i]) >> RECIPROCAL_BITS)
                .min(self.limit[i]) as i32;
            quantised[i] = (q ^ sign) - sign;
        }
        self.zigzag.map(|i| quantised[i])
    }
}
