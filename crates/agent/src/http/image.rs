//! Images as data URLs: JPEG (our own encoder, [`crate::jpeg`]) or PNG (image), downscaled to a
//! maximum side.

use std::sync::atomic::{AtomicUsize, Ordering};

use base64::Engine;
use image::ImageEncoder;
use rememnav_geometry::{LazyRgbImage, RgbImage};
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
/// JPEG is baseline, 4:2:0 chroma subsampling below quality 90 and 4:4:4 from 90 up, Annex K
/// quantisation and Huffman tables, a restart marker after every row of MCUs; a large image is
/// encoded in horizontal strips on several threads when no other encoding is running
/// ([`crate::jpeg::encode`]: the bytes do not depend on the number of threads). The encoded
/// bytes go into a buffer sized for a typical image and are base64-encoded once into the data
/// URL.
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
            let (_slot, alone) = EncodeSlot::take();
            let strips = jpeg_threads(pixels, alone);
            crate::jpeg::encode(&mut out, pixels, width, height, jpeg_quality, strips)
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

/// Image work (shading a lazy image, encoding it) takes turns here, first come first served, at
/// most one image per core at a time.
///
/// Without it every episode in flight encodes at once and the OS shares the cores among them
/// all, so a burst of panoramas finishes *together*, late, and the episodes stay in step; in
/// turn, the first encodings finish early and their requests leave at once. The permit is held
/// only while the synchronous work runs, never across an await. Measured with the
/// `http_backends` bench's part (b) on 2 idle cores: 0.91–0.94 of the ideal rate in turn,
/// 0.85–0.89 without.
fn image_gate() -> &'static tokio::sync::Semaphore {
    static GATE: std::sync::OnceLock<tokio::sync::Semaphore> = std::sync::OnceLock::new();
    GATE.get_or_init(|| {
        tokio::sync::Semaphore::new(
            std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
        )
    })
}

/// [`encode_image`] of `image` (computing its pixels first when they are deferred), once this
/// call's turn at the [`image_gate`] has come.
///
/// # Errors
/// As [`encode_image`].
pub(crate) async fn encode_in_turn(
    image: &LazyRgbImage,
    format: ImageFormat,
    jpeg_quality: u8,
    max_side_px: u32,
) -> Result<EncodedImage, String> {
    // The gate is never closed; were acquiring to fail, encoding without a turn is still right.
    let _turn = image_gate().acquire().await.ok();
    encode_image(image.get(), format, jpeg_quality, max_side_px)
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
}
