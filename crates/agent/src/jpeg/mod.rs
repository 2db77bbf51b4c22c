//! A baseline JPEG encoder: sequential JFIF, 8-bit YCbCr, Annex K tables scaled by quality, a
//! restart marker after every MCU row, pure scalar integer Rust so that the same pixels give the
//! same bytes on every machine.
//!
//! Below quality 90 chroma is subsampled 4:2:0 (2×2 box average), from 90 it is kept 4:4:4.
//! Partial MCUs at the right and bottom edges are padded by repeating the last column and row.
//! Because every MCU row is its own restart interval (DC predictions reset, bits flushed to a
//! byte), horizontal strips of MCU rows are encoded independently — on several threads for a
//! large image — and concatenated; the bytes do not depend on the number of strips.

mod block;
mod color;
mod huffman;
mod tables;
#[cfg(test)]
mod tests;

use block::{Coefficients, Quantiser};
use color::{Band, Sampling};
use huffman::{BitWriter, CodeTable, ComponentCodes};

/// Why an image cannot be encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub(crate) enum JpegError {
    /// A side is 0 or above 65535 pixels.
    #[error("a {width}×{height} image cannot be a JPEG (sides 1 to 65535 px)")]
    Size {
        /// The width in pixels.
        width: u32,
        /// The height in pixels.
        height: u32,
    },
    /// The pixel buffer is not `width × height × 3` bytes.
    #[error("the RGB buffer has {actual} bytes, a {width}×{height} image needs {expected}")]
    BufferLength {
        /// The width in pixels.
        width: u32,
        /// The height in pixels.
        height: u32,
        /// `width × height × 3`.
        expected: usize,
        /// The buffer's length.
        actual: usize,
    },
}

/// Appends the JPEG of `rgb` (`width × height` pixels, row-major RGB, 3 bytes a pixel) at
/// `quality` (clamped to 1..=100) to `out`, encoding up to `strips` horizontal strips of MCU rows
/// on as many threads (the first on the calling thread). The bytes are the same for any
/// `strips`.
///
/// # Errors
/// [`JpegError::Size`] for a side of 0 or above 65535 px, [`JpegError::BufferLength`] when
/// `rgb` does not hold `width × height` pixels.
pub(crate) fn encode(
    out: &mut Vec<u8>,
    rgb: &[u8],
    width: u32,
    height: u32,
    quality: u8,
    strips: usize,
) -> Result<(), JpegError> {
    let quality = quality.clamp(1, 100);
    let sampling = if quality < 90 { Sampling::Subsampled } else { Sampling::Full };
    encode_with(out, rgb, width, height, quality, sampling, strips)
}

/// [`encode`] with the chroma sampling chosen by the caller.
fn encode_with(
    out: &mut Vec<u8>,
    rgb: &[u8],
    width: u32,
    height: u32,
    quality: u8,
    sampling: Sampling,
    strips: usize,
) -> Result<(), JpegError> {
    let frame = Frame::new(rgb, width, height, quality.clamp(1, 100), sampling)?;
    frame.write_headers(out);
    let strips = strips.clamp(1, frame.mcu_rows);
    // Strip k holds MCU rows [first_row(k), first_row(k + 1)).
    let first_row = |k: usize| k * frame.mcu_rows / strips;
    if strips == 1 {
        frame.encode_rows(out, 0..frame.mcu_rows);
    } else {
        let rest: Vec<Vec<u8>> = std::thread::scope(|scope| {
            let handles: Vec<_> = (1..strips)
                .map(|k| {
                    let frame = &frame;
                    let rows = first_row(k)..first_row(k + 1);
                    scope.spawn(move || {
                        let mut strip = Vec::with_capacity(frame.expected_bytes(rows.len()));
                        frame.encode_rows(&mut strip, rows);
                        strip
                    })
                })
                .collect();
            frame.encode_rows(out, 0..first_row(1));
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
                .collect()
        });
        out.reserve(rest.iter().map(Vec::len).sum::<usize>() + 2);
        for strip in &rest {
            out.extend_from_slice(strip);
        }
    }
    out.extend_from_slice(&[0xFF, 0xD9]);
    Ok(())
}

/// Everything the MCU rows of one image are encoded with.
struct Frame<'a> {
    /// The pixels.
    rgb: &'a [u8],
    /// Width in pixels (1..=65535).
    width: usize,
    /// Height in pixels (1..=65535).
    height: usize,
    /// The chroma sampling.
    sampling: Sampling,
    /// MCUs per row (the restart interval).
    mcus_x: usize,
    /// Rows of MCUs.
    mcu_rows: usize,
    /// Luma quantisation table, natural order.
    luma_table: [u8; 64],
    /// Chroma quantisation table, natural order.
    chroma_table: [u8; 64],
    /// Luma quantiser.
    luma: Quantiser,
    /// Chroma quantiser.
    chroma: Quantiser,
    /// Huffman codes: luma DC, luma AC, chroma DC, chroma AC.
    codes: [CodeTable; 4],
}

impl<'a> Frame<'a> {
    /// Checks the size and prepares the tables.
    fn new(
        rgb: &'a [u8],
        width: u32,
        height: u32,
        quality: u8,
        sampling: Sampling,
    ) -> Result<Self, JpegError> {
        if width == 0 || height == 0 || width > 65_535 || height > 65_535 {
            return Err(JpegError::Size { width, height });
        }
        let (w, h) = (width as usize, height as usize);
        if rgb.len() != w * h * 3 {
            return Err(JpegError::BufferLength {
                width,
                height,
                expected: w * h * 3,
                actual: rgb.len(),
            });
        }
        let mcu = sampling.mcu_px();
        let luma_table = tables::scaled_quant(&tables::LUMA_QUANT, quality);
        let chroma_table = tables::scaled_quant(&tables::CHROMA_QUANT, quality);
        Ok(Self {
            rgb,
            width: w,
            height: h,
            sampling,
            mcus_x: w.div_ceil(mcu),
            mcu_rows: h.div_ceil(mcu),
            luma: Quantiser::new(&luma_table),
            chroma: Quantiser::new(&chroma_table),
            luma_table,
            chroma_table,
            codes: [&tables::LUMA_DC, &tables::LUMA_AC, &tables::CHROMA_DC, &tables::CHROMA_AC]
                .map(CodeTable::new),
        })
    }

    /// A generous guess of the entropy-coded size of `mcu_rows` MCU rows (a rendered image at
    /// quality 85 takes about a tenth of its raw size).
    fn expected_bytes(&self, mcu_rows: usize) -> usize {
        mcu_rows * self.sampling.mcu_px() * self.width * 3 / 6 + 1024
    }

    /// SOI, JFIF APP0, DQT, SOF0, DHT, DRI and SOS.
    fn write_headers(&self, out: &mut Vec<u8>) {
        let segment = |out: &mut Vec<u8>, marker: u8, body: &[u8]| {
            out.extend_from_slice(&[0xFF, marker]);
            out.extend_from_slice(&((body.len() + 2) as u16).to_be_bytes());
            out.extend_from_slice(body);
        };
        out.extend_from_slice(&[0xFF, 0xD8]);
        // JFIF 1.01, no units, 1:1 pixel aspect, no thumbnail.
        segment(out, 0xE0, b"JFIF\0\x01\x01\x00\x00\x01\x00\x01\x00\x00");
        let mut dqt = Vec::with_capacity(130);
        for (id, table) in [&self.luma_table, &self.chroma_table].into_iter().enumerate() {
            dqt.push(id as u8);
            dqt.extend(tables::ZIGZAG.iter().map(|&i| table[i]));
        }
        segment(out, 0xDB, &dqt);
        let luma_factors = match self.sampling {
            Sampling::Subsampled => 0x22,
            Sampling::Full => 0x11,
        };
        let [h1, h0] = (self.height as u16).to_be_bytes();
        let [w1, w0] = (self.width as u16).to_be_bytes();
        segment(out, 0xC0, &[8, h1, h0, w1, w0, 3, 1, luma_factors, 0, 2, 0x11, 1, 3, 0x11, 1]);
        let mut dht = Vec::with_capacity(420);
        let specs = [
            (0x00, &tables::LUMA_DC),
            (0x10, &tables::LUMA_AC),
            (0x01, &tables::CHROMA_DC),
            (0x11, &tables::CHROMA_AC),
        ];
        for (class_id, spec) in specs {
            dht.push(class_id);
            dht.extend_from_slice(&spec.counts);
            dht.extend_from_slice(spec.symbols);
        }
        segment(out, 0xC4, &dht);
        segment(out, 0xDD, &(self.mcus_x as u16).to_be_bytes());
        segment(out, 0xDA, &[3, 1, 0x00, 2, 0x11, 3, 0x11, 0, 63, 0]);
    }

    /// Appends the entropy-coded data of MCU rows `rows` to `out`, each row after the first of
    /// the image preceded by its restart marker (`RSTn` before row j is n = (j − 1) mod 8).
    fn encode_rows(&self, out: &mut Vec<u8>, rows: std::ops::Range<usize>) {
        let mut band = Band::new(self.mcus_x, self.sampling);
        let mut writer = BitWriter::new(std::mem::take(out));
        writer.out.reserve(self.expected_bytes(rows.len()));
        let luma = ComponentCodes { dc: &self.codes[0], ac: &self.codes[1] };
        let chroma = ComponentCodes { dc: &self.codes[2], ac: &self.codes[3] };
        let mcu = self.sampling.mcu_px();
        let mut block = Coefficients::new();
        for row in rows {
            if row > 0 {
                writer.out.extend_from_slice(&[0xFF, 0xD0 + ((row - 1) % 8) as u8]);
            }
            band.fill(self.rgb, self.width, self.height, row * mcu);
            let mut dc = [0i32; 3];
            let (ys, cs) = (band.luma_stride, band.chroma_stride);
            for mx in 0..self.mcus_x {
                let x = mx * mcu;
                match self.sampling {
                    Sampling::Subsampled => {
                        for offset in [x, x + 8, 8 * ys + x, 8 * ys + x + 8] {
                            self.luma.block(&band.luma, offset, ys, &mut block);
                            writer.block(&block, &mut dc[0], &luma);
                        }
                        let c = mx * 8;
                        self.chroma.block(&band.cb, c, cs, &mut block);
                        writer.block(&block, &mut dc[1], &chroma);
                        self.chroma.block(&band.cr, c, cs, &mut block);
                        writer.block(&block, &mut dc[2], &chroma);
                    }
                    Sampling::Full => {
                        self.luma.block(&band.luma, x, ys, &mut block);
                        writer.block(&block, &mut dc[0], &luma);
                        self.chroma.block(&band.cb, x, cs, &mut block);
                        writer.block(&block, &mut dc[1], &chroma);
                        self.chroma.block(&band.cr, x, cs, &mut block);
                        writer.block(&block, &mut dc[2], &chroma);
                    }
                }
            }
            writer.flush();
        }
        *out = writer.out;
    }
}
