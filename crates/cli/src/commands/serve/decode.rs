//! Decoding the images of a step request: PNG/JPEG/raw colour, little-endian float32 or
//! 16-bit PNG depth, little-endian uint32 instance ids, each given as base64 (optionally a data
//! URL) in the JSON or as a part of a `multipart/form-data` body. Every error names the field;
//! an encoded image's size is checked from its header before it is decoded.

use std::borrow::Cow;
use std::collections::HashMap;
use std::ops::Range;

use rememnav_geometry::{DepthImage, RgbImage, SemanticImage};
use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, Visitor};

use super::error::ApiError;
use super::lift::Lifted;
use super::pool::Pools;

/// Where a field's bytes can be besides the JSON itself: the binary parts of a multipart body
/// by name (ranges of the body), and the long strings lifted out of the JSON before parsing
/// ([`super::lift`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Parts<'b> {
    body: &'b [u8],
    ranges: Option<&'b HashMap<String, Range<usize>>>,
    lifted: Option<&'b Lifted<'b>>,
}

impl<'b> Parts<'b> {
    /// No parts, nothing lifted.
    #[cfg(test)]
    pub(super) const NONE: Parts<'static> = Parts { body: &[], ranges: None, lifted: None };

    /// The parts `ranges` of `body` (a multipart body), when there are any, and the strings
    /// `lifted` out of the JSON.
    pub(super) fn of(
        body: &'b [u8],
        ranges: Option<&'b HashMap<String, Range<usize>>>,
        lifted: &'b Lifted<'b>,
    ) -> Self {
        Self { body, ranges, lifted: Some(lifted) }
    }

    /// The content of part `name`.
    fn get(&self, name: &str) -> Option<&'b [u8]> {
        let range = self.ranges?.get(name)?;
        self.body.get(range.clone())
    }
}

/// Where a field's bytes are: base64 in the JSON (`"data": "…"`), or a part of a multipart body
/// (`"data": {"part": "rgb_30"}`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Payload<'a> {
    /// Base64, or a `data:…;base64,` URL; borrowed from the body when it has no escapes.
    Base64(Cow<'a, str>),
    /// The name of a multipart part holding the raw bytes.
    Part(String),
}

impl<'de: 'a, 'a> Deserialize<'de> for Payload<'a> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct PayloadVisitor<'a>(std::marker::PhantomData<&'a ()>);
        impl<'de: 'a, 'a> Visitor<'de> for PayloadVisitor<'a> {
            type Value = Payload<'a>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a base64 string, or {\"part\": \"<name of a multipart part>\"}")
            }
            fn visit_borrowed_str<E: de::Error>(self, v: &'de str) -> Result<Self::Value, E> {
                Ok(Payload::Base64(Cow::Borrowed(v)))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                Ok(Payload::Base64(Cow::Owned(v.to_owned())))
            }
            fn visit_string<E: de::Error>(self, v: String) -> Result<Self::Value, E> {
                Ok(Payload::Base64(Cow::Owned(v)))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut part = None;
                while let Some(key) = map.next_key::<Cow<'de, str>>()? {
                    if key != "part" {
                        return Err(de::Error::unknown_field(&key, &["part"]));
                    }
                    part = Some(map.next_value::<String>()?);
                }
                part.map(Payload::Part).ok_or_else(|| de::Error::missing_field("part"))
            }
        }
        deserializer.deserialize_any(PayloadVisitor(std::marker::PhantomData))
    }
}

impl Payload<'_> {
    /// The length of `field`'s bytes without decoding them, and whether they are base64 (and
    /// so take a buffer of that length to decode into); bad base64 padding or a missing part
    /// names the field.
    pub(super) fn encoded_len(
        &self,
        field: &str,
        parts: &Parts<'_>,
    ) -> Result<(usize, bool), ApiError> {
        match self {
            Payload::Base64(data) => {
                let text = parts.lifted.and_then(|l| l.resolve(data));
                let payload = base64_payload(field, text.unwrap_or(data.as_bytes()))?;
                let length = base64_simd::STANDARD
                    .decoded_length(payload)
                    .map_err(|e| invalid_base64(field, &e))?;
                Ok((length, true))
            }
            Payload::Part(name) => parts.get(name).map(|b| (b.len(), false)).ok_or_else(|| {
                // A name that long was lifted out of the JSON: say so, not its placeholder.
                match parts.lifted.and_then(|l| l.resolve(name)) {
                    Some(long) => ApiError::field(
                        format!("{field}.part"),
                        format!(
                            "a part name of {} bytes; multipart part names have at most {} bytes",
                            long.len(),
                            super::body::MAX_PART_NAME_BYTES
                        ),
                    ),
                    None => ApiError::field(
                        field,
                        format!("the body has no multipart part named {name:?}"),
                    ),
                }
            }),
        }
    }

    /// The bytes of `field`: base64-decoded into a buffer from `pools`, or the named part of
    /// `parts`.
    pub(super) fn bytes<'p>(
        &self,
        field: &str,
        parts: &Parts<'p>,
        pools: &'p Pools,
    ) -> Result<FieldBytes<'p>, ApiError> {
        match self {
            Payload::Base64(data) => {
                let text = parts.lifted.and_then(|l| l.resolve(data));
                base64(field, text.unwrap_or(data.as_bytes()), pools)
            }
            Payload::Part(name) => parts.get(name).map(FieldBytes::Part).ok_or_else(|| {
                ApiError::field(field, format!("the body has no multipart part named {name:?}"))
            }),
        }
    }
}

/// A field's bytes: a multipart part, or base64 decoded into a pooled buffer (given back when
/// dropped).
#[derive(Debug)]
pub(super) enum FieldBytes<'p> {
    /// A range of the body.
    Part(&'p [u8]),
    /// Decoded base64.
    Decoded(Vec<u8>, &'p Pools),
}

impl std::ops::Deref for FieldBytes<'_> {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            FieldBytes::Part(bytes) => bytes,
            FieldBytes::Decoded(bytes, _) => bytes,
        }
    }
}

impl Drop for FieldBytes<'_> {
    fn drop(&mut self) {
        if let FieldBytes::Decoded(bytes, pools) = self {
            pools.bytes.give(std::mem::take(bytes));
        }
    }
}

/// How colour is encoded (PNG or JPEG are guessed from the bytes when absent).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub(super) enum RgbFormat {
    /// PNG (8-bit RGB or RGBA; alpha is dropped).
    Png,
    /// JPEG.
    Jpeg,
    /// Row-major 8-bit RGB, `width × height × 3` bytes (no decoding at all).
    Raw,
}

/// How depth is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub(super) enum DepthEncoding {
    /// Row-major little-endian float32, metres along the optical axis (0: no hit).
    F32le,
    /// A 16-bit greyscale PNG of millimetres (0: no hit), as habitat and ROS depth cameras write.
    Png16Mm,
}

/// The base64 text of a field, which may be a `data:…;base64,` URL.
fn base64_payload<'d>(field: &str, data: &'d [u8]) -> Result<&'d [u8], ApiError> {
    let payload = match data.strip_prefix(b"data:") {
        Some(url) => {
            memchr::memmem::find(url, b";base64,").map(|i| &url[i + 8..]).ok_or_else(|| {
                ApiError::field(field, "a data URL must be `data:<mime>;base64,<data>`")
            })?
        }
        None => data,
    };
    Ok(payload.trim_ascii())
}

fn invalid_base64(field: &str, e: &base64_simd::Error) -> ApiError {
    ApiError::field(field, format!("not standard base64 with padding ({e})"))
}

/// The bytes of a base64 field, which may be a `data:…;base64,` URL, decoded into a buffer
/// from `pools`.
fn base64<'p>(field: &str, data: &[u8], pools: &'p Pools) -> Result<FieldBytes<'p>, ApiError> {
    let payload = base64_payload(field, data)?;
    let invalid = |e: base64_simd::Error| invalid_base64(field, &e);
    let length = base64_simd::STANDARD.decoded_length(payload).map_err(invalid)?;
    let mut bytes = pools.bytes.take(length);
    bytes.resize(length, 0);
    let decoded =
        match base64_simd::STANDARD.decode(payload, base64_simd::Out::from_slice(&mut bytes)) {
            Ok(decoded) => decoded.len(),
            Err(e) => {
                pools.bytes.give(bytes);
                return Err(invalid(e));
            }
        };
    bytes.truncate(decoded);
    Ok(FieldBytes::Decoded(bytes, pools))
}

/// A decoder of an encoded image whose header says `width × height`, neither side over
/// `max_side_px` (the header is read once; the pixels when the decoder is read).
fn decoder<'e>(
    field: &str,
    encoded: &'e [u8],
    format: image::ImageFormat,
    (width, height): (u32, u32),
    max_side_px: u32,
) -> Result<impl image::ImageDecoder + 'e, ApiError> {
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(encoded), format);
    // The decoders' own allocations (ancillary chunks, row buffers) are bounded too: at most
    // what the largest image decoded here could take, sixteen bytes a pixel.
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(u64::from(width) * u64::from(height) * 16 + (1 << 20));
    reader.limits(limits);
    let decoder = reader.into_decoder().map_err(|e| {
        ApiError::field(field, format!("not a readable {} image ({e})", format_name(format)))
    })?;
    let (w, h) = image::ImageDecoder::dimensions(&decoder);
    if w.max(h) > max_side_px {
        return Err(ApiError::field(
            field,
            format!(
                "the image's header says {w}×{h}; the service's --max-image-side is \
                 {max_side_px} px (nothing was decoded)"
            ),
        )
        .with(axum::http::StatusCode::PAYLOAD_TOO_LARGE, "image_too_large"));
    }
    if (w, h) != (width, height) {
        return Err(ApiError::field(
            field,
            format!(
                "the image's header says {w}×{h}; the episode's camera is {width}×{height} \
                 (nothing was decoded)"
            ),
        ));
    }
    Ok(decoder)
}

fn undecodable(field: &str, format: image::ImageFormat, e: &image::ImageError) -> ApiError {
    ApiError::field(field, format!("the {} image does not decode ({e})", format_name(format)))
}

fn format_name(format: image::ImageFormat) -> &'static str {
    match format {
        image::ImageFormat::Png => "PNG",
        image::ImageFormat::Jpeg => "JPEG",
        _ => "image",
    }
}

/// The colour image of `field` from its bytes (`format`: from the request, else guessed from the
/// bytes), in a buffer from `pools`.
pub(super) fn rgb(
    field: &str,
    encoded: &[u8],
    format: Option<RgbFormat>,
    (width, height): (u32, u32),
    max_side_px: u32,
    pools: &Pools,
) -> Result<RgbImage, ApiError> {
    let size = (width, height);
    let pixels = width as usize * height as usize;
    let format = match format {
        Some(RgbFormat::Raw) => {
            let expected = pixels * 3;
            if encoded.len() != expected {
                return Err(ApiError::field(
                    format!("{field}.data"),
                    format!(
                        "{} bytes of raw RGB; a {width}×{height} camera needs {expected}",
                        encoded.len()
                    ),
                ));
            }
            // A copy at memcpy speed (the length was checked: no remainder).
            let mut rgb = pools.rgb.take(pixels);
            rgb.extend_from_slice(encoded.as_chunks::<3>().0);
            return RgbImage::from_vec(width, height, rgb)
                .map_err(|e| ApiError::field(field, e.to_string()));
        }
        Some(RgbFormat::Png) => image::ImageFormat::Png,
        Some(RgbFormat::Jpeg) => image::ImageFormat::Jpeg,
        None => match image::guess_format(encoded) {
            Ok(f @ (image::ImageFormat::Png | image::ImageFormat::Jpeg)) => f,
            _ => {
                return Err(ApiError::field(
                    format!("{field}.data"),
                    "neither PNG nor JPEG (give `format` when the bytes are right)",
                ));
            }
        },
    };
    let data_field = format!("{field}.data");
    let decoder = decoder(&data_field, encoded, format, size, max_side_px)?;
    let mut rgb = pools.rgb.take(pixels);
    match image::ImageDecoder::color_type(&decoder) {
        // 8-bit RGB (every colour JPEG, most PNGs): decoded straight into the image's buffer.
        image::ColorType::Rgb8 => {
            rgb.resize(pixels, [0; 3]);
            image::ImageDecoder::read_image(decoder, rgb.as_flattened_mut())
                .map_err(|e| undecodable(&data_field, format, &e))?;
        }
        // 8-bit RGBA: through a scratch buffer, alpha dropped.
        image::ColorType::Rgba8 => {
            let mut rgba = pools.bytes.take(pixels * 4);
            rgba.resize(pixels * 4, 0);
            image::ImageDecoder::read_image(decoder, &mut rgba)
                .map_err(|e| undecodable(&data_field, format, &e))?;
            rgb.extend(rgba.as_chunks::<4>().0.iter().map(|&[r, g, b, _]| [r, g, b]));
            pools.bytes.give(rgba);
        }
        // Anything else (grey, 16-bit): converted by the image crate.
        _ => {
            let decoded = image::DynamicImage::from_decoder(decoder)
                .map_err(|e| undecodable(&data_field, format, &e))?;
            rgb.extend_from_slice(decoded.into_rgb8().as_raw().as_chunks::<3>().0);
        }
    }
    RgbImage::from_vec(width, height, rgb).map_err(|e| ApiError::field(field, e.to_string()))
}

/// The depth image of `field` from its bytes, in metres (0 = no hit), in a buffer from `pools`.
pub(super) fn depth(
    field: &str,
    encoded: &[u8],
    encoding: DepthEncoding,
    (width, height): (u32, u32),
    max_side_px: u32,
    pools: &Pools,
) -> Result<DepthImage, ApiError> {
    let data_field = format!("{field}.data");
    let pixels = width as usize * height as usize;
    let mut metres = pools.depth.take(pixels);
    match encoding {
        DepthEncoding::F32le => {
            let expected = pixels * 4;
            if encoded.len() != expected {
                return Err(ApiError::field(
                    data_field,
                    format!(
                        "{} bytes of float32 depth; a {width}×{height} camera needs {expected}",
                        encoded.len()
                    ),
                ));
            }
            metres.extend(encoded.as_chunks::<4>().0.iter().map(|&b| f32::from_le_bytes(b)));
            // One branch-free pass (it vectorises) over the whole image; the position of a bad
            // value is looked for only when there is one. NaN is outside every range.
            let bad = metres.iter().filter(|d| !(0.0..=f32::MAX).contains(*d)).count();
            if bad > 0
                && let Some(i) = metres.iter().position(|d| !d.is_finite() || *d < 0.0)
            {
                return Err(ApiError::field(
                    data_field,
                    format!(
                        "depth at pixel ({}, {}) is {}; depth must be finite and ≥ 0 (0: no hit)",
                        i % width as usize,
                        i / width as usize,
                        metres[i]
                    ),
                ));
            }
        }
        DepthEncoding::Png16Mm => {
            let format = image::ImageFormat::Png;
            let decoder = decoder(&data_field, encoded, format, (width, height), max_side_px)?;
            let colour = image::ImageDecoder::color_type(&decoder);
            if colour != image::ColorType::L16 {
                return Err(ApiError::field(
                    data_field,
                    format!("a png16_mm depth image must be 16-bit greyscale, found {colour:?}"),
                ));
            }
            let mut mm = pools.bytes.take(pixels * 2);
            mm.resize(pixels * 2, 0);
            image::ImageDecoder::read_image(decoder, &mut mm)
                .map_err(|e| undecodable(&data_field, format, &e))?;
            // The decoder writes 16-bit samples in native byte order.
            metres.extend(
                mm.as_chunks::<2>().0.iter().map(|&b| f32::from(u16::from_ne_bytes(b)) / 1000.0),
            );
            pools.bytes.give(mm);
        }
    }
    DepthImage::from_vec(width, height, metres).map_err(|e| ApiError::field(field, e.to_string()))
}

/// The instance-id image of `field` from its bytes (little-endian uint32, 0 = nothing), in a
/// buffer from `pools`; every id must name one of `categories` (index 0 is nothing).
pub(super) fn semantics(
    field: &str,
    encoded: &[u8],
    (width, height): (u32, u32),
    categories: usize,
    pools: &Pools,
) -> Result<SemanticImage, ApiError> {
    let expected = width as usize * height as usize * 4;
    if encoded.len() != expected {
        return Err(ApiError::field(
            field,
            format!(
                "{} bytes of uint32 instance ids; a {width}×{height} camera needs {expected}",
                encoded.len()
            ),
        ));
    }
    let mut ids = pools.ids.take(expected / 4);
    ids.extend(encoded.as_chunks::<4>().0.iter().map(|&b| u32::from_le_bytes(b)));
    // One pass for the largest id (it vectorises); the first bad one is looked for only when
    // there is one.
    let limit = u32::try_from(categories.max(1)).unwrap_or(u32::MAX);
    let largest = ids.iter().fold(0, |m, &id| m.max(id));
    if largest >= limit
        && let Some(bad) = ids.iter().find(|&&id| id >= limit)
    {
        return Err(ApiError::field(
            field,
            format!(
                "instance id {bad} has no entry in the episode's instance_categories ({categories} \
                 entries)"
            ),
        ));
    }
    SemanticImage::from_vec(width, height, ids).map_err(|e| ApiError::field(field, e.to_string()))
}

#[cfg(test)]
mod tests {
    use base64::Engine;

    use std::sync::Arc;

    use super::*;

    fn b64(bytes: &[u8]) -> String {
        base64::engine::general_purpose::STANDARD.encode(bytes)
    }

    /// The bytes of a base64 field, as the request handler gets them.
    fn of(field: &str, data: &str) -> Vec<u8> {
        let pools = Pools::new(1 << 20);
        Payload::Base64(Cow::Borrowed(data)).bytes(field, &Parts::NONE, &pools).unwrap().to_vec()
    }

    /// Pools for a test.
    fn fresh() -> Arc<Pools> {
        Pools::new(1 << 20)
    }

    #[test]
    fn float_depth_round_trips_and_refuses_nan_and_wrong_lengths() {
        let values = [0.0f32, 1.5, 2.25, 10.0, 0.125, 3.0];
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let d =
            depth("views[0].depth", &bytes, DepthEncoding::F32le, (3, 2), 64, &fresh()).unwrap();
        assert_eq!(d.as_slice(), &values);
        let err = depth("views[0].depth", &bytes[..20], DepthEncoding::F32le, (3, 2), 64, &fresh())
            .unwrap_err();
        assert_eq!(err.field.as_deref(), Some("views[0].depth.data"));
        assert!(err.message.contains("needs 24"), "{}", err.message);
        let mut nan = bytes.clone();
        nan[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
        let err =
            depth("views[0].depth", &nan, DepthEncoding::F32le, (3, 2), 64, &fresh()).unwrap_err();
        assert!(err.message.contains("pixel (1, 0)"), "{}", err.message);
    }

    #[test]
    fn millimetre_png_depth_is_metres() {
        let mm =
            image::ImageBuffer::<image::Luma<u16>, _>::from_raw(2, 1, vec![0u16, 1234]).unwrap();
        let mut png = Vec::new();
        mm.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
        let d = depth("d", &png, DepthEncoding::Png16Mm, (2, 1), 64, &fresh()).unwrap();
        assert_eq!(d.as_slice(), &[0.0, 1.234]);
        // An 8-bit PNG is not millimetres.
        let grey = image::GrayImage::from_raw(2, 1, vec![0, 9]).unwrap();
        let mut png8 = Vec::new();
        grey.write_to(&mut std::io::Cursor::new(&mut png8), image::ImageFormat::Png).unwrap();
        let err = depth("d", &png8, DepthEncoding::Png16Mm, (2, 1), 64, &fresh()).unwrap_err();
        assert!(err.message.contains("16-bit"), "{}", err.message);
    }

    #[test]
    fn colour_checks_size_before_decoding_and_accepts_data_urls() {
        let img = image::RgbImage::from_raw(2, 2, (0..12).collect()).unwrap();
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
        let url = format!("data:image/png;base64,{}", b64(&png));
        let image = rgb("views[1].rgb", &of("views[1].rgb.data", &url), None, (2, 2), 64, &fresh())
            .unwrap();
        assert_eq!(image.as_slice()[3], [9, 10, 11]);
        let err = rgb("views[1].rgb", &png, None, (4, 4), 64, &fresh()).unwrap_err();
        assert!(err.message.contains("2×2") && err.message.contains("4×4"), "{}", err.message);
        let err = rgb("views[1].rgb", &png, None, (2, 2), 1, &fresh()).unwrap_err();
        assert_eq!(err.status, axum::http::StatusCode::PAYLOAD_TOO_LARGE);
        let (none, pools) = (Parts::NONE, fresh());
        let err = Payload::Base64(Cow::Borrowed("!!!")).bytes("views[1].rgb.data", &none, &pools);
        let err = err.unwrap_err();
        assert!(err.message.contains("base64"), "{}", err.message);
        let err = rgb("views[1].rgb", b"GIF89a....", None, (2, 2), 64, &fresh()).unwrap_err();
        assert!(err.message.contains("neither PNG nor JPEG"), "{}", err.message);
    }

    #[test]
    fn every_colour_layout_decodes_to_rgb_in_reused_buffers() {
        let encode = |img: image::DynamicImage, format| {
            let mut out = Vec::new();
            img.write_to(&mut std::io::Cursor::new(&mut out), format).unwrap();
            out
        };
        let rgb8 =
            image::RgbImage::from_fn(4, 2, |x, y| image::Rgb([x as u8 * 60, y as u8 * 90, 7]));
        let expected: Vec<[u8; 3]> = rgb8.pixels().map(|p| p.0).collect();
        let pools = fresh();
        let png = encode(rgb8.clone().into(), image::ImageFormat::Png);
        let decoded = rgb("c", &png, Some(RgbFormat::Png), (4, 2), 64, &pools).unwrap();
        assert_eq!(decoded.as_slice(), expected.as_slice());
        // RGBA: alpha dropped.
        let rgba = image::DynamicImage::ImageRgb8(rgb8.clone()).into_rgba8();
        let png = encode(rgba.into(), image::ImageFormat::Png);
        let from_rgba = rgb("c", &png, None, (4, 2), 64, &pools).unwrap();
        assert_eq!(from_rgba.as_slice(), expected.as_slice());
        // Grey: through the image crate's conversion.
        let grey = image::GrayImage::from_raw(4, 2, (0..8).map(|v| v * 30).collect()).unwrap();
        let png = encode(grey.into(), image::ImageFormat::Png);
        let from_grey = rgb("c", &png, None, (4, 2), 64, &pools).unwrap();
        assert_eq!(from_grey.as_slice()[3], [90, 90, 90]);
        // JPEG (lossy: close, not equal).
        let jpeg = encode(rgb8.into(), image::ImageFormat::Jpeg);
        let from_jpeg = rgb("c", &jpeg, None, (4, 2), 64, &pools).unwrap();
        for (got, want) in from_jpeg.as_slice().iter().zip(&expected) {
            assert!(got.iter().zip(want).all(|(a, b)| a.abs_diff(*b) <= 40), "{got:?} {want:?}");
        }
        // A finished image's buffer is taken again by the next decode of the same size.
        let address = decoded.as_slice().as_ptr();
        pools.rgb.give(decoded.into_vec());
        let raw: Vec<u8> = expected.as_flattened().to_vec();
        let again = rgb("c", &raw, Some(RgbFormat::Raw), (4, 2), 64, &pools).unwrap();
        assert_eq!(again.as_slice().as_ptr(), address);
    }

    #[test]
    fn instance_ids_must_have_a_category() {
        let ids: Vec<u8> = [0u32, 2, 1, 0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let s = semantics("s", &ids, (2, 2), 3, &fresh()).unwrap();
        assert_eq!(s.as_slice(), &[0, 2, 1, 0]);
        let err = semantics("s", &ids, (2, 2), 2, &fresh()).unwrap_err();
        assert!(err.message.contains("instance id 2"), "{}", err.message);
    }

    #[test]
    fn raw_colour_and_multipart_parts() {
        let raw: Vec<u8> = (0..12).collect();
        let image = rgb("v", &raw, Some(RgbFormat::Raw), (2, 2), 64, &fresh()).unwrap();
        assert_eq!(image.as_slice()[1], [3, 4, 5]);
        let err = rgb("v", &raw[..11], Some(RgbFormat::Raw), (2, 2), 64, &fresh()).unwrap_err();
        assert!(err.message.contains("needs 12"), "{}", err.message);
        let ranges = HashMap::from([("rgb_30".to_owned(), 0..raw.len())]);
        let lifted = super::super::lift::lift(b"{}");
        let parts = Parts::of(&raw, Some(&ranges), &lifted);
        let payload: Payload<'_> = serde_json::from_str(r#"{"part": "rgb_30"}"#).unwrap();
        assert_eq!(payload.bytes("v.data", &parts, &fresh()).unwrap().to_vec(), raw);
        let missing: Payload<'_> = serde_json::from_str(r#"{"part": "depth_30"}"#).unwrap();
        let pools = fresh();
        let err = missing.bytes("v.data", &parts, &pools).unwrap_err();
        assert_eq!(err.field.as_deref(), Some("v.data"));
        assert!(err.message.contains("depth_30"), "{}", err.message);
        assert!(serde_json::from_str::<Payload<'_>>(r#"{"name": "x"}"#).is_err());
        assert!(serde_json::from_str::<Payload<'_>>("3").is_err());
        // A JSON string without escapes is borrowed, not copied.
        let text = r#""QUJD""#;
        let payload: Payload<'_> = serde_json::from_str(text).unwrap();
        assert!(matches!(payload, Payload::Base64(Cow::Borrowed("QUJD"))));
    }
}
