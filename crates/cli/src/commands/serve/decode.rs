//! Decoding the images of a step request: PNG/JPEG/raw colour, little-endian float32 or
//! 16-bit PNG depth, little-endian uint32 instance ids, each given as base64 (optionally a data
//! URL) in the JSON or as a part of a `multipart/form-data` body. Every error names the field;
//! an encoded image's size is checked from its header before it is decoded.

use std::borrow::Cow;
use std::collections::HashMap;

use axum::body::Bytes;
use rememnav_geometry::{DepthImage, RgbImage, SemanticImage};
use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, Visitor};

use super::error::ApiError;

/// The binary parts of a multipart body, by name (empty for a JSON body).
pub(super) type Parts = HashMap<String, Bytes>;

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
    /// The bytes of `field`: base64-decoded, or the named part of `parts`.
    pub(super) fn bytes<'p>(
        &self,
        field: &str,
        parts: &'p Parts,
    ) -> Result<Cow<'p, [u8]>, ApiError> {
        match self {
            Payload::Base64(data) => bytes(field, data).map(Cow::Owned),
            Payload::Part(name) => {
                parts.get(name).map(|b| Cow::Borrowed(b.as_ref())).ok_or_else(|| {
                    ApiError::field(field, format!("the body has no multipart part named {name:?}"))
                })
            }
        }
    }
}

/// How colour is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum DepthEncoding {
    /// Row-major little-endian float32, metres along the optical axis (0: no hit).
    F32le,
    /// A 16-bit greyscale PNG of millimetres (0: no hit), as habitat and ROS depth cameras write.
    Png16Mm,
}

/// The bytes of a base64 field, which may be a `data:…;base64,` URL.
fn bytes(field: &str, data: &str) -> Result<Vec<u8>, ApiError> {
    let payload = match data.strip_prefix("data:") {
        Some(url) => url.split_once(";base64,").map(|(_, b64)| b64).ok_or_else(|| {
            ApiError::field(field, "a data URL must be `data:<mime>;base64,<data>`")
        })?,
        None => data,
    };
    base64_simd::STANDARD
        .decode_to_vec(payload.trim())
        .map_err(|e| ApiError::field(field, format!("not standard base64 with padding ({e})")))
}

/// Decodes an encoded image after checking that its header says `width × height` and that
/// neither side exceeds `max_side_px`.
fn decode_encoded(
    field: &str,
    encoded: &[u8],
    format: image::ImageFormat,
    (width, height): (u32, u32),
    max_side_px: u32,
) -> Result<image::DynamicImage, ApiError> {
    let reader = || image::ImageReader::with_format(std::io::Cursor::new(encoded), format);
    let (w, h) = reader().into_dimensions().map_err(|e| {
        ApiError::field(field, format!("not a readable {} image ({e})", format_name(format)))
    })?;
    if w.max(h) > max_side_px {
        return Err(ApiError::field(
            field,
            format!("the image is {w}×{h}; the service accepts at most {max_side_px} px a side"),
        )
        .with(axum::http::StatusCode::PAYLOAD_TOO_LARGE, "image_too_large"));
    }
    if (w, h) != (width, height) {
        return Err(ApiError::field(
            field,
            format!("the image is {w}×{h}; the episode's camera is {width}×{height}"),
        ));
    }
    let mut reader = reader();
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(max_side_px);
    limits.max_image_height = Some(max_side_px);
    reader.limits(limits);
    reader.decode().map_err(|e| {
        ApiError::field(field, format!("the {} image does not decode ({e})", format_name(format)))
    })
}

fn format_name(format: image::ImageFormat) -> &'static str {
    match format {
        image::ImageFormat::Png => "PNG",
        image::ImageFormat::Jpeg => "JPEG",
        _ => "image",
    }
}

/// The colour image of `field` from its bytes (`format`: from the request, else guessed from the
/// bytes).
pub(super) fn rgb(
    field: &str,
    encoded: &[u8],
    format: Option<RgbFormat>,
    (width, height): (u32, u32),
    max_side_px: u32,
) -> Result<RgbImage, ApiError> {
    let size = (width, height);
    let format = match format {
        Some(RgbFormat::Raw) => {
            let expected = width as usize * height as usize * 3;
            if encoded.len() != expected {
                return Err(ApiError::field(
                    format!("{field}.data"),
                    format!(
                        "{} bytes of raw RGB; a {width}×{height} camera needs {expected}",
                        encoded.len()
                    ),
                ));
            }
            let pixels = encoded.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
            return RgbImage::from_vec(width, height, pixels)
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
    let decoded = decode_encoded(&format!("{field}.data"), encoded, format, size, max_side_px)?;
    let rgb = decoded.into_rgb8();
    let (w, h) = rgb.dimensions();
    let pixels: Vec<[u8; 3]> = rgb.into_raw().chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    RgbImage::from_vec(w, h, pixels).map_err(|e| ApiError::field(field, e.to_string()))
}

/// The depth image of `field` from its bytes, in metres (0 = no hit).
pub(super) fn depth(
    field: &str,
    encoded: &[u8],
    encoding: DepthEncoding,
    (width, height): (u32, u32),
    max_side_px: u32,
) -> Result<DepthImage, ApiError> {
    let data_field = format!("{field}.data");
    let metres: Vec<f32> = match encoding {
        DepthEncoding::F32le => {
            let expected = width as usize * height as usize * 4;
            if encoded.len() != expected {
                return Err(ApiError::field(
                    data_field,
                    format!(
                        "{} bytes of float32 depth; a {width}×{height} camera needs {expected}",
                        encoded.len()
                    ),
                ));
            }
            let metres: Vec<f32> = encoded
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            if let Some(i) = metres.iter().position(|d| !d.is_finite() || *d < 0.0) {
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
            metres
        }
        DepthEncoding::Png16Mm => {
            let decoded = decode_encoded(
                &data_field,
                encoded,
                image::ImageFormat::Png,
                (width, height),
                max_side_px,
            )?;
            let image::DynamicImage::ImageLuma16(mm) = decoded else {
                return Err(ApiError::field(
                    data_field,
                    format!(
                        "a png16_mm depth image must be 16-bit greyscale, found {:?}",
                        decoded.color()
                    ),
                ));
            };
            mm.into_raw().into_iter().map(|v| f32::from(v) / 1000.0).collect()
        }
    };
    DepthImage::from_vec(width, height, metres).map_err(|e| ApiError::field(field, e.to_string()))
}

/// The instance-id image of `field` from its bytes (little-endian uint32, 0 = nothing); every
/// id must name one of `categories` (index 0 is nothing).
pub(super) fn semantics(
    field: &str,
    encoded: &[u8],
    (width, height): (u32, u32),
    categories: usize,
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
    let ids: Vec<u32> =
        encoded.chunks_exact(4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    if let Some(bad) = ids.iter().find(|&&id| id as usize >= categories.max(1)) {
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

    use super::*;

    fn b64(bytes: &[u8]) -> String {
        base64::engine::general_purpose::STANDARD.encode(bytes)
    }

    /// The bytes of a base64 field, as the request handler gets them.
    fn of(field: &str, data: &str) -> Vec<u8> {
        Payload::Base64(Cow::Borrowed(data)).bytes(field, &Parts::new()).unwrap().into_owned()
    }

    #[test]
    fn float_depth_round_trips_and_refuses_nan_and_wrong_lengths() {
        let values = [0.0f32, 1.5, 2.25, 10.0, 0.125, 3.0];
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let d = depth("views[0].depth", &bytes, DepthEncoding::F32le, (3, 2), 64).unwrap();
        assert_eq!(d.as_slice(), &values);
        let err =
            depth("views[0].depth", &bytes[..20], DepthEncoding::F32le, (3, 2), 64).unwrap_err();
        assert_eq!(err.field.as_deref(), Some("views[0].depth.data"));
        assert!(err.message.contains("needs 24"), "{}", err.message);
        let mut nan = bytes.clone();
        nan[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
        let err = depth("views[0].depth", &nan, DepthEncoding::F32le, (3, 2), 64).unwrap_err();
        assert!(err.message.contains("pixel (1, 0)"), "{}", err.message);
    }

    #[test]
    fn millimetre_png_depth_is_metres() {
        let mm =
            image::ImageBuffer::<image::Luma<u16>, _>::from_raw(2, 1, vec![0u16, 1234]).unwrap();
        let mut png = Vec::new();
        mm.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
        let d = depth("d", &png, DepthEncoding::Png16Mm, (2, 1), 64).unwrap();
        assert_eq!(d.as_slice(), &[0.0, 1.234]);
        // An 8-bit PNG is not millimetres.
        let grey = image::GrayImage::from_raw(2, 1, vec![0, 9]).unwrap();
        let mut png8 = Vec::new();
        grey.write_to(&mut std::io::Cursor::new(&mut png8), image::ImageFormat::Png).unwrap();
        let err = depth("d", &png8, DepthEncoding::Png16Mm, (2, 1), 64).unwrap_err();
        assert!(err.message.contains("16-bit"), "{}", err.message);
    }

    #[test]
    fn colour_checks_size_before_decoding_and_accepts_data_urls() {
        let img = image::RgbImage::from_raw(2, 2, (0..12).collect()).unwrap();
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
        let url = format!("data:image/png;base64,{}", b64(&png));
        let image = rgb("views[1].rgb", &of("views[1].rgb.data", &url), None, (2, 2), 64).unwrap();
        assert_eq!(image.as_slice()[3], [9, 10, 11]);
        let err = rgb("views[1].rgb", &png, None, (4, 4), 64).unwrap_err();
        assert!(err.message.contains("2×2") && err.message.contains("4×4"), "{}", err.message);
        let err = rgb("views[1].rgb", &png, None, (2, 2), 1).unwrap_err();
        assert_eq!(err.status, axum::http::StatusCode::PAYLOAD_TOO_LARGE);
        let none = Parts::new();
        let err = Payload::Base64(Cow::Borrowed("!!!")).bytes("views[1].rgb.data", &none);
        let err = err.unwrap_err();
        assert!(err.message.contains("base64"), "{}", err.message);
        let err = rgb("views[1].rgb", b"GIF89a....", None, (2, 2), 64).unwrap_err();
        assert!(err.message.contains("neither PNG nor JPEG"), "{}", err.message);
    }

    #[test]
    fn instance_ids_must_have_a_category() {
        let ids: Vec<u8> = [0u32, 2, 1, 0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let s = semantics("s", &ids, (2, 2), 3).unwrap();
        assert_eq!(s.as_slice(), &[0, 2, 1, 0]);
        let err = semantics("s", &ids, (2, 2), 2).unwrap_err();
        assert!(err.message.contains("instance id 2"), "{}", err.message);
    }

    #[test]
    fn raw_colour_and_multipart_parts() {
        let raw: Vec<u8> = (0..12).collect();
        let image = rgb("v", &raw, Some(RgbFormat::Raw), (2, 2), 64).unwrap();
        assert_eq!(image.as_slice()[1], [3, 4, 5]);
        let err = rgb("v", &raw[..11], Some(RgbFormat::Raw), (2, 2), 64).unwrap_err();
        assert!(err.message.contains("needs 12"), "{}", err.message);
        let mut parts = Parts::new();
        parts.insert("rgb_30".into(), Bytes::from(raw.clone()));
        let payload: Payload<'_> = serde_json::from_str(r#"{"part": "rgb_30"}"#).unwrap();
        assert_eq!(payload.bytes("v.data", &parts).unwrap().as_ref(), raw.as_slice());
        let missing: Payload<'_> = serde_json::from_str(r#"{"part": "depth_30"}"#).unwrap();
        let err = missing.bytes("v.data", &parts).unwrap_err();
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
