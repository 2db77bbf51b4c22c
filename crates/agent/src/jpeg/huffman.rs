//! Huffman coding of quantised blocks into a byte-stuffed entropy-coded segment.

use super::block::{Coefficients, ZIGZAG_TRANSPOSED};
use super::tables::HuffmanSpec;

/// The code of every symbol of a [`HuffmanSpec`], as `(code, length in bits)`; length 0 for a
/// symbol the table lacks.
pub(super) struct CodeTable([(u32, u32); 256]);

impl CodeTable {
    /// The canonical codes of `spec` (ITU-T T.81 Annex C).
    pub(super) fn new(spec: &HuffmanSpec) -> Self {
        let mut codes = [(0, 0); 256];
        let mut code = 0u32;
        let mut symbols = spec.symbols.iter();
        for (length, &count) in (1..=16u32).zip(&spec.counts) {
            for &symbol in symbols.by_ref().take(usize::from(count)) {
                codes[usize::from(symbol)] = (code, length);
                code += 1;
            }
            code <<= 1;
        }
        Self(codes)
    }
}

/// The tables one component is coded with.
pub(super) struct ComponentCodes<'a> {
    /// DC differences.
    pub dc: &'a CodeTable,
    /// AC run/size symbols.
    pub ac: &'a CodeTable,
}

/// Bits not yet written, most significant first, and the bytes written so far.
pub(super) struct BitWriter {
    /// The segment's bytes (with a 0x00 after every 0xFF).
    pub out: Vec<u8>,
    /// Pending bits in the low `bits` bits (higher bits are stale).
    acc: u64,
    /// How many bits of `acc` are pending (< 32 between calls).
    bits: u32,
}

/// The number of bits of `v`'s magnitude (its JPEG size category) and its `size` low bits as
/// coded (one's complement for negative values).
#[inline]
fn category(v: i32) -> (u32, u32) {
    let size = 32 - v.unsigned_abs().leading_zeros();
    let bits = (v + (v >> 31)) as u32 & ((1u32 << size) - 1);
    (size, bits)
}

impl BitWriter {
    /// A writer appending to `out`.
    pub(super) fn new(out: Vec<u8>) -> Self {
        Self { out, acc: 0, bits: 0 }
    }

    /// Appends the low `length` (≤ 32) bits of `code`.
    #[allow(clippy::inline_always, reason = "called per symbol; left out of line it costs ~5%")]
    #[inline(always)]
    fn put(&mut self, code: u32, length: u32) {
        self.acc = (self.acc << length) | u64::from(code);
        self.bits += length;
        if self.bits >= 32 {
            self.bits -= 32;
            let word = (self.acc >> self.bits) as u32;
            // A byte 0xFF in the word: the complement has a zero byte.
            let inverse = !word;
            if inverse.wrapping_sub(0x0101_0101) & !inverse & 0x8080_8080 == 0 {
                self.out.extend_from_slice(&word.to_be_bytes());
            } else {
                for byte in word.to_be_bytes() {
                    self.push_byte(byte);
                }
            }
        }
    }

    /// Appends one byte of entropy-coded data, stuffed.
    #[inline]
    fn push_byte(&mut self, byte: u8) {
        self.out.push(byte);
        if byte == 0xFF {
            self.out.push(0);
        }
    }

    /// Codes one block with DC prediction `previous_dc` (updated).
    #[inline]
    pub(super) fn block(
        &mut self,
        block: &Coefficients,
        previous_dc: &mut i32,
        codes: &ComponentCodes,
    ) {
        let dc = i32::from(block.values[0]);
        let (size, bits) = category(dc - *previous_dc);
        *previous_dc = dc;
        let (code, length) = codes.dc.0[size as usize];
        self.put((code << size) | bits, length + size);

        let nonzero = block.nonzero_zigzag & !1;
        let (mut nonzero, mut last) = (nonzero, 0);
        while nonzero != 0 {
            let k = nonzero.trailing_zeros();
            nonzero &= nonzero - 1;
            let mut run = k - last - 1;
            while run >= 16 {
                let (code, length) = codes.ac.0[0xF0];
                self.put(code, length);
                run -= 16;
            }
            let value = block.values[usize::from(ZIGZAG_TRANSPOSED[k as usize & 63] & 63)];
            let (size, bits) = category(i32::from(value));
            let (code, length) = codes.ac.0[((run << 4) | size) as usize];
            self.put((code << size) | bits, length + size);
            last = k;
        }
        if last != 63 {
            let (code, length) = codes.ac.0[0x00];
            self.put(code, length);
        }
    }

    /// Pads the pending bits with ones to a whole byte and writes them (the end of a restart
    /// interval or of the scan).
    pub(super) fn flush(&mut self) {
        let pad = (8 - self.bits % 8) % 8;
        self.put((1 << pad) - 1, pad);
        while self.bits >= 8 {
            self.bits -= 8;
            self.push_byte((self.acc >> self.bits) as u8);
        }
    }
}
