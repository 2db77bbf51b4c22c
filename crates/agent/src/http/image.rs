//! Images as data URLs: JPEG (jpeg-encoder) or PNG (image), downscaled to a maximum side.

use std::sync::atomic::{AtomicUsize, Ordering};

use base64::Engine;
use image::ImageEncoder;
use rememnav_geometry::RgbImage;
use serde::{Deserialize, Serialize};

/// How images are encoded in `image_url` data URLs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageFormat {
    /// `data:image/jpeg;base64,…` (smaller, faster; the default).
    #[default]
    Jpeg,
    /// `data:image/png;base64,…` (lossless, as WMNav sends; 5–10× larger).
    Png,
}

impl ImageFormat {
    /// The MIME type.
    pub fn mime(self) -> &'static str {
        match self {
            Self::Jpeg => "image/jpeg",
            Self::Png => "image/png",
        }
    }
}

/// An encoded image, ready for a request body.
#[derive(Debug, Clone)]
pub(crate) struct EncodedImage {
    /// `data:<mime>;base64,<data>`, built once (requests borrow it, re-asks and retries reuse
    /// it).
    pub data_url: String,
    /// Width as encoded (after any downscaling).
    pub width: u32,
    /// Height as encoded.
    pub height: u32,
    /// Encoded bytes (before base64).
    pub bytes: usize,
}

/// `rgb` as a data URL, downscaled (aspect kept, triangle filter) so that neither side exceeds
/// `max_side_px` (0: no limit).
///
/// JPEG is baseline, 4:2:0 chroma subsampling below quality 90 and 4:4:4 from 90 up
/// (jpeg-encoder's choice), standard Huffman tables, a restart marker after every row of
/// blocks; a large image is encoded in horizontal strips on several threads and joined when no
/// other encoding is running ([`encode_jpeg`]: the bytes do not depend on the number of
/// threads). The encoded bytes go
/// into a buffer sized for a typical image and are base64-encoded once into the data URL.
///
/// # Errors
/// A message when the encoder refuses the image (e.g. a side above 65535 px for JPEG).
pub(crate) fn encode_image(
    rgb: &RgbImage,
    format: ImageFormat,
    jpeg_quality: u8,
    max_side_px: u32,
) -> Result<EncodedImage, String> {
    let (w, h) = (rgb.width(), rgb.height());
    let longest = w.max(h);
    let resized;
    let (pixels, width, height): (&[u8], u32, u32) = if max_side_px > 0 && longest > max_side_px {
        let scale = f64::from(max_side_px) / f64::from(longest);
        let nw = ((f64::from(w) * scale).round() as u32).max(1);
        let nh = ((f64::from(h) * scale).round() as u32).max(1);
        let source = image::RgbImage::from_raw(w, h, rgb.as_slice().as_flattened().to_vec())
            .ok_or_else(|| "image buffer does not match its size".to_owned())?;
        resized = image::imageops::resize(&source, nw, nh, image::imageops::FilterType::Triangle);
        (resized.as_raw().as_slice(), nw, nh)
    } else {
        (rgb.as_slice().as_flattened(), w, h)
    };
    // A rendered view at quality 85 is about 1/10 of its raw size; 1/6 leaves room, so the
    // buffer rarely grows (each growth copies what is already written).
    let mut out = Vec::with_capacity(pixels.len() / 6 + 1024);
    match format {
        ImageFormat::Jpeg => {
            let too_big = || format!("a {width}×{height} image is too large for JPEG");
            let jw = u16::try_from(width).map_err(|_| too_big())?;
            let jh = u16::try_from(height).map_err(|_| too_big())?;
            let (_slot, alone) = EncodeSlot::take();
            let strips = jpeg_threads(pixels, alone);
            encode_jpeg(&mut out, pixels, jw, jh, jpeg_quality.clamp(1, 100), strips)
                .map_err(|e| format!("JPEG encoding failed: {e}"))?;
        }
        ImageFormat::Png => {
            image::codecs::png::PngEncoder::new(&mut out)
                .write_image(pixels, width, height, image::ExtendedColorType::Rgb8)
                .map_err(|e| format!("PNG encoding failed: {e}"))?;
        }
    }
    let mime = format.mime();
    let prefix_len = "data:;base64,".len() + mime.len();
    let mut data_url = String::with_capacity(prefix_len + out.len().div_ceil(3) * 4);
    data_url.push_str("data:");
    data_url.push_str(mime);
    data_url.push_str(";base64,");
    base64::engine::general_purpose::STANDARD.encode_string(&out, &mut data_url);
    Ok(EncodedImage { data_url, width, height, bytes: out.len() })
}

/// Images with at least this many pixels are JPEG-encoded on several threads.
const PARALLEL_JPEG_MIN_PIXELS: usize = 512 * 1024;

/// At most this many strips (threads) per image.
const MAX_JPEG_STRIPS: usize = 4;

/// JPEG encodings in progress in this process (over all clients and episodes).
static JPEG_ENCODES: AtomicUsize = AtomicUsize::new(0);

/// Counts one encoding in [`JPEG_ENCODES`] while it lives.
struct EncodeSlot;

impl EncodeSlot {
    /// The slot and whether no other encoding was running when it was taken.
    fn take() -> (Self, bool) {
        let before = JPEG_ENCODES.fetch_add(1, Ordering::Relaxed);
        (Self, before == 0)
    }
}

impl Drop for EncodeSlot {
    fn drop(&mut self) {
        JPEG_ENCODES.fetch_sub(1, Ordering::Relaxed);
    }
}

/// How many strips to encode `pixels` (RGB bytes) in: the available parallelism (at most
/// [`MAX_JPEG_STRIPS`]) for a large image when `alone` (no other encoding is running, so the
/// other cores are likely idle); else 1 — with many episodes in flight the cores are already
/// busy encoding, and strips would only add threads. The bytes are the same either way.
fn jpeg_threads(pixels: &[u8], alone: bool) -> usize {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    if !alone || pixels.len() / 3 < PARALLEL_JPEG_MIN_PIXELS {
        return 1;
    }
    *CORES.get_or_init(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZero::get).min(MAX_JPEG_STRIPS)
    })
}

/// Baseline JPEG of `rgb` (`width × height`, row-major RGB) at `quality`, appended to `out`,
/// with a restart interval of one row of MCUs, encoded as up to `strips` horizontal strips in
/// parallel.
///
/// Each strip (whole MCU rows) is encoded as its own JPEG with the same settings; the first
/// strip's headers get the full height, and the strips' entropy-coded data are joined with the
/// restart markers renumbered as in one pass. Because every strip starts at a restart
/// boundary (DC predictions reset, bit buffer flushed) and jpeg-encoder pads only the image's
/// last row and column, the result is byte for byte the single-pass encoding with the same
/// restart interval, whatever `strips` is. Restart markers change only the entropy coding, not
/// the quantised coefficients: a decoder shows exactly the pixels of an encoding without them.
fn encode_jpeg(
    out: &mut Vec<u8>,
    rgb: &[u8],
    width: u16,
    height: u16,
    quality: u8,
    strips: usize,
) -> Result<(), jpeg_encoder::EncodingError> {
    // jpeg-encoder's own default, made explicit so that the MCU height is known here.
    let (sampling, mcu) = if quality < 90 {
        (jpeg_encoder::SamplingFactor::F_2_2, 16usize)
    } else {
        (jpeg_encoder::SamplingFactor::F_1_1, 8usize)
    };
    let encode = |out: &mut Vec<u8>, rows: &[u8], h: u16| {
        let mut encoder = jpeg_encoder::Encoder::new(out, quality);
        encoder.set_sampling_factor(sampling);
        encoder.set_restart_interval(u16::try_from(usize::from(width).div_ceil(mcu)).unwrap_or(0));
        encoder.encode(rows, width, h, jpeg_encoder::ColorType::Rgb)
    };
    let mcu_rows = usize::from(height).div_ceil(mcu);
    let strips = strips.clamp(1, mcu_rows.max(1));
    if strips == 1 || usize::from(width) * 3 * usize::from(height) != rgb.len() {
        return encode(out, rgb, height);
    }
    let row_bytes = usize::from(width) * 3;
    // Strip k holds MCU rows [first_row(k), first_row(k + 1)).
    let first_row = |k: usize| k * mcu_rows / strips;
    let encoded: Vec<Result<Vec<u8>, jpeg_encoder::EncodingError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (1..strips)
            .map(|k| {
                let y0 = first_row(k) * mcu;
                let y1 = (first_row(k + 1) * mcu).min(usize::from(height));
                let rows = &rgb[y0 * row_bytes..y1 * row_bytes];
                let encode = &encode;
                scope.spawn(move || {
                    let mut strip = Vec::with_capacity(rows.len() / 6 + 1024);
                    encode(&mut strip, rows, (y1 - y0) as u16).map(|()| strip)
                })
            })
            .collect();
        let y1 = first_row(1) * mcu;
        let first = encode(out, &rgb[..y1 * row_bytes], y1 as u16).map(|()| Vec::new());
        std::iter::once(first)
            .chain(
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))),
            )
            .collect()
    });
    let mut strips_out = Vec::with_capacity(strips);
    for strip in encoded {
        strips_out.push(strip?);
    }
    join_strips(out, &strips_out[1..], height, |k| first_row(k + 1));
    Ok(())
}

/// Appends `rest` (complete JPEGs of the strips after the first, already in `out`) to `out`:
/// drops `out`'s EOI, sets its frame height to `height`, then for each strip adds the restart
/// marker that precedes its first MCU row (`first_row(k)` is strip `k`'s, counted in the whole
/// image) and its entropy-coded data with the restart markers renumbered.
fn join_strips(
    out: &mut Vec<u8>,
    rest: &[Vec<u8>],
    height: u16,
    first_row: impl Fn(usize) -> usize,
) {
    const EOI: [u8; 2] = [0xFF, 0xD9];
    if let Some(sof) = segment(out, 0xC0) {
        out[sof + 5..sof + 7].copy_from_slice(&height.to_be_bytes());
    }
    out.truncate(out.len() - 2);
    for (k, strip) in rest.iter().enumerate() {
        let offset = first_row(k);
        // The marker before MCU row j (j ≥ 1) is RST((j - 1) mod 8).
        out.extend_from_slice(&[0xFF, 0xD0 + ((offset - 1) % 8) as u8]);
        let data_start = segment(strip, 0xDA).map_or(strip.len(), |sos| {
            sos + 2 + usize::from(u16::from_be_bytes([strip[sos + 2], strip[sos + 3]]))
        });
        let data = &strip[data_start..strip.len() - 2];
        out.reserve(data.len());
        let mut i = 0;
        while i < data.len() {
            let byte = data[i];
            out.push(byte);
            if byte == 0xFF && i + 1 < data.len() {
                let next = data[i + 1];
                out.push(if (0xD0..=0xD7).contains(&next) {
                    0xD0 + ((usize::from(next - 0xD0) + offset) % 8) as u8
                } else {
                    next
                });
                i += 1;
            }
            i += 1;
        }
    }
    out.extend_from_slice(&EOI);
}

/// The position of the first header segment with marker `0xFF marker` (before the scan data).
fn segment(jpeg: &[u8], marker: u8) -> Option<usize> {
    let mut at = 2; // after SOI
    while at + 4 <= jpeg.len() && jpeg[at] == 0xFF {
        if jpeg[at + 1] == marker {
            return Some(at);
        }
        if jpeg[at + 1] == 0xDA {
            return None;
        }
        at += 2 + usize::from(u16::from_be_bytes([jpeg[at + 2], jpeg[at + 3]]));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(url: &str) -> image::DynamicImage {
        let (_, b64) = url.split_once(";base64,").unwrap_or_default();
        let bytes = base64::engine::general_purpose::STANDARD.decode(b64).unwrap_or_default();
        image::load_from_memory(&bytes).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn round_trips_with_the_right_size() {
        let rgb = RgbImage::filled(64, 48, [200, 10, 10]).unwrap_or_else(|e| panic!("{e}"));
        let jpeg = encode_image(&rgb, ImageFormat::Jpeg, 85, 0).unwrap_or_else(|e| panic!("{e}"));
        assert!(jpeg.data_url.starts_with("data:image/jpeg;base64,"));
        assert_eq!((decode(&jpeg.data_url).width(), decode(&jpeg.data_url).height()), (64, 48));
        let png = encode_image(&rgb, ImageFormat::Png, 85, 32).unwrap_or_else(|e| panic!("{e}"));
        assert!(png.data_url.starts_with("data:image/png;base64,"));
        assert_eq!((png.width, png.height), (32, 24));
        let img = decode(&png.data_url).to_rgb8();
        assert_eq!((img.width(), img.height()), (32, 24));
        assert_eq!(img.get_pixel(5, 5).0, [200, 10, 10]);
    }

    #[test]
    fn strips_give_the_bytes_of_one_pass_and_the_pixels_of_no_restarts() {
        // A textured image whose height is not a multiple of 16, with more than 8 MCU rows
        // (restart numbers wrap).
        let (w, h) = (100u16, 203u16);
        let rgb: Vec<u8> = (0..usize::from(w) * usize::from(h) * 3)
            .map(|i| ((i * 7919) % 251 + (i / 300) % 5) as u8)
            .collect();
        for quality in [85, 95] {
            let mut one = Vec::new();
            encode_jpeg(&mut one, &rgb, w, h, quality, 1).unwrap_or_else(|e| panic!("{e}"));
            for strips in [2, 3, 4, 50] {
                let mut many = Vec::new();
                encode_jpeg(&mut many, &rgb, w, h, quality, strips)
                    .unwrap_or_else(|e| panic!("{e}"));
                assert!(one == many, "quality {quality}, {strips} strips");
            }
            let mut plain = Vec::new();
            jpeg_encoder::Encoder::new(&mut plain, quality)
                .encode(&rgb, w, h, jpeg_encoder::ColorType::Rgb)
                .unwrap_or_else(|e| panic!("{e}"));
            let load = |b: &[u8]| image::load_from_memory(b).unwrap_or_else(|e| panic!("{e}"));
            assert!(load(&one).to_rgb8() == load(&plain).to_rgb8(), "quality {quality}");
        }
    }
}
