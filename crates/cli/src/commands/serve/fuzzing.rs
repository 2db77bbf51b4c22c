//! Entry points for the fuzz targets (`crates/fuzz`, through `crate::fuzzing::serve`): the
//! service's parsers run as a request runs them, with their errors as text. Not a stable API.

use std::ops::Range;
use std::sync::Arc;

use rememnav_agent::AgentConfig;
use rememnav_geometry::{CameraIntrinsics, CameraMount};
use serde_json::Value;

use super::api::{self, CreateEpisode, Expect};
use super::budget::DecodeBudget;
use super::decode::{self, DepthEncoding, Parts, RgbFormat};
use super::error::ApiError;
use super::pool::Pools;
use super::{body, lift, routes};

/// An error as the client would read it: status, code, field and message.
fn text(error: &ApiError) -> String {
    format!(
        "{} {} {} {}",
        error.status.as_u16(),
        error.code,
        error.field.as_deref().unwrap_or("-"),
        error.message
    )
}

/// Part names and the ranges of the body that hold their contents.
pub type NamedRanges = Vec<(String, Range<usize>)>;

/// The boundary and the parts of a multipart body of `content_type`, in body order.
///
/// # Errors
/// The service's error, as text.
pub fn multipart(body: &[u8], content_type: &str) -> Result<(String, NamedRanges), String> {
    let boundary = body::boundary(content_type).map_err(|e| text(&e))?;
    let form = body::parse_form(body, &boundary).map_err(|e| text(&e))?;
    let mut parts: NamedRanges = form.parts.into_iter().collect();
    parts.sort_by_key(|(_, range)| range.start);
    Ok((boundary, parts))
}

/// The longest part name.
pub const MAX_PART_NAME_BYTES: usize = body::MAX_PART_NAME_BYTES;

/// `body` parsed as the step route parses JSON: its long strings lifted out first, the
/// placeholders then replaced by the strings they stand for; a body that does not parse gives
/// the error of the body as sent.
///
/// # Errors
/// The service's error, as text.
pub fn lift_then_parse(body: &[u8]) -> Result<Value, String> {
    let lifted = lift::lift(body);
    match api::parse::<Value>(lifted.json()) {
        Ok(value) => unlift(value, &lifted),
        Err(e) if lifted.lifted_any() => Err(text(&api::parse::<Value>(body).err().unwrap_or(e))),
        Err(e) => Err(text(&e)),
    }
}

/// `body` parsed by `serde_json` alone, as the service reports it.
///
/// # Errors
/// The service's error, as text.
pub fn plain_parse(body: &[u8]) -> Result<Value, String> {
    api::parse::<Value>(body).map_err(|e| text(&e))
}

fn unlift(value: Value, lifted: &lift::Lifted<'_>) -> Result<Value, String> {
    Ok(match value {
        Value::String(s) => match lifted.resolve(&s) {
            Some(bytes) => Value::String(
                String::from_utf8(bytes.to_vec())
                    .map_err(|_| "a lifted string is not UTF-8".to_owned())?,
            ),
            None => Value::String(s),
        },
        Value::Array(items) => {
            Value::Array(items.into_iter().map(|v| unlift(v, lifted)).collect::<Result<_, _>>()?)
        }
        Value::Object(map) => {
            let mut out = serde_json::Map::new();
            for (key, value) in map {
                if lifted.resolve(&key).is_some() {
                    return Err("an object key was lifted".into());
                }
                out.insert(key, unlift(value, lifted)?);
            }
            Value::Object(out)
        }
        other => other,
    })
}

/// A `POST /v1/episodes` body checked as the route checks it (everything but building the
/// agent); the episode's target and camera size.
///
/// # Errors
/// The service's error, as text.
pub fn create(body: &[u8]) -> Result<(String, u32, u32), String> {
    let run = || -> Result<(String, u32, u32), ApiError> {
        let request: CreateEpisode = api::parse(body)?;
        let target = request.target()?;
        request.name()?;
        let categories = request.instance_categories()?;
        request.agent_config(&AgentConfig::default())?;
        let sim = rememnav_sim::SimConfig::default();
        let (intrinsics, _) = request.camera((sim.intrinsics, sim.mount), 4096)?;
        let budget = DecodeBudget::new(512 << 20, 512 << 20);
        budget.check_step(
            api::decoded_view_bytes(intrinsics.width(), intrinsics.height(), categories.is_some()),
            "camera",
        )?;
        Ok((target, intrinsics.width(), intrinsics.height()))
    };
    run().map_err(|e| text(&e))
}

/// The camera of [`step`]: 4×3 px.
pub const STEP_CAMERA_PX: (u32, u32) = (4, 3);

/// The instance categories of [`step`]'s episode.
pub const STEP_CATEGORIES: [&str; 3] = ["", "bed", "chair"];

/// What a step body became.
#[derive(Debug, Clone, PartialEq)]
pub struct StepSummary {
    /// The pose: x, y, z (metres), yaw (radians).
    pub pose: [f64; 4],
    /// Each view's colour and depth sizes, in label order.
    pub sizes: Vec<((u32, u32), (u32, u32))>,
    /// Whether the instance ids came.
    pub semantics: bool,
    /// Decoding memory still reserved once the step is done (must be 0).
    pub reserved_after: usize,
    /// Decoding memory the step held while answered.
    pub reserved_during: usize,
}

/// A step body (JSON, or multipart when `content_type` says) run as the step route runs it,
/// up to the observation, for an episode of a [`STEP_CAMERA_PX`] camera with
/// [`STEP_CATEGORIES`]; `per_step_bytes` and `total_bytes` are the decoding limits.
///
/// # Errors
/// The service's error, as text.
pub fn step(
    body: &[u8],
    content_type: Option<&str>,
    per_step_bytes: usize,
    total_bytes: usize,
) -> Result<StepSummary, String> {
    let budget = DecodeBudget::new(per_step_bytes, total_bytes);
    let pools = Pools::new(1 << 20);
    let intrinsics = CameraIntrinsics::new(STEP_CAMERA_PX.0, STEP_CAMERA_PX.1, 1.2)
        .map_err(|e| e.to_string())?;
    let mount = CameraMount::new(0.88, -0.25).map_err(|e| e.to_string())?;
    let categories = Arc::new(STEP_CATEGORIES.iter().map(|c| (*c).to_owned()).collect());
    let run = || -> Result<StepSummary, ApiError> {
        let boundary = content_type.map(body::boundary).transpose()?;
        let (json, form) = routes::split_step_body(body, boundary.as_deref())?;
        let json = &body[json];
        let lifted = lift::lift(json);
        let request = routes::parse_step_request(&lifted, json)?;
        let expect = Expect {
            intrinsics: &intrinsics,
            mount: &mount,
            instance_categories: Some(&categories),
            max_side_px: 16,
            parts: Parts::of(body, form.as_ref().map(|f| &f.parts), &lifted),
            pools: &pools,
            needs_semantics: false,
            budget: &budget,
        };
        let (observation, reservation) = request.observation(0, &expect)?;
        let reserved_during = budget.reserved_bytes();
        let summary = StepSummary {
            pose: [
                observation.pose.position.x,
                observation.pose.position.y,
                observation.pose.position.z,
                observation.pose.yaw_rad,
            ],
            sizes: observation
                .views
                .iter()
                .map(|v| {
                    let rgb = v.rgb.get();
                    ((rgb.width(), rgb.height()), (v.depth.width(), v.depth.height()))
                })
                .collect(),
            semantics: observation.privileged.is_some(),
            reserved_after: 0,
            reserved_during,
        };
        drop(reservation);
        Ok(summary)
    };
    let result = run();
    let reserved_after = budget.reserved_bytes();
    match result {
        Ok(summary) => Ok(StepSummary { reserved_after, ..summary }),
        Err(e) if reserved_after != 0 => {
            Err(format!("{} (and {reserved_after} bytes stayed reserved)", text(&e)))
        }
        Err(e) => Err(text(&e)),
    }
}

/// What [`image`] decodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageKind {
    /// Colour, PNG.
    Png,
    /// Colour, JPEG.
    Jpeg,
    /// Colour, raw RGB8.
    Raw,
    /// Colour, format guessed from the bytes.
    Guessed,
    /// Depth, float32.
    F32Depth,
    /// Depth, 16-bit PNG of millimetres.
    PngDepth,
    /// Instance ids, uint32.
    Ids,
}

/// `encoded` decoded as `kind` for a `width × height` camera with at most `max_side_px` a
/// side; the decoded image's size.
///
/// # Errors
/// The service's error, as text.
pub fn image(
    kind: ImageKind,
    encoded: &[u8],
    (width, height): (u32, u32),
    max_side_px: u32,
) -> Result<(u32, u32), String> {
    let pools = Pools::new(1 << 20);
    let size = (width, height);
    let colour = |format| {
        decode::rgb("v", encoded, format, size, max_side_px, &pools)
            .map(|i| (i.width(), i.height()))
    };
    let result = match kind {
        ImageKind::Png => colour(Some(RgbFormat::Png)),
        ImageKind::Jpeg => colour(Some(RgbFormat::Jpeg)),
        ImageKind::Raw => colour(Some(RgbFormat::Raw)),
        ImageKind::Guessed => colour(None),
        ImageKind::F32Depth | ImageKind::PngDepth => {
            let encoding = if kind == ImageKind::F32Depth {
                DepthEncoding::F32le
            } else {
                DepthEncoding::Png16Mm
            };
            decode::depth("d", encoded, encoding, size, max_side_px, &pools)
                .map(|d| (d.width(), d.height()))
        }
        ImageKind::Ids => decode::semantics("s", encoded, size, STEP_CATEGORIES.len(), &pools)
            .map(|s| (s.width(), s.height())),
    };
    result.map_err(|e| text(&e))
}

/// CRC-32 (ISO-HDLC, as PNG chunks use).
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffff_u32;
    for &byte in bytes {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// `png` (an encoded PNG) with its header's size replaced by `width × height`: an image bomb
/// when the size is large, a few dozen bytes either way.
fn resized_header(mut png: Vec<u8>, width: u32, height: u32) -> Vec<u8> {
    // Signature (8), IHDR length (4) and type (4), then width and height; the chunk's CRC
    // covers type and data (17 bytes) and follows them.
    if png.len() >= 33 {
        png[16..20].copy_from_slice(&width.to_be_bytes());
        png[20..24].copy_from_slice(&height.to_be_bytes());
        let crc = crc32(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
    }
    png
}

fn encoded(image: &image::DynamicImage, format: image::ImageFormat) -> Vec<u8> {
    let mut out = Vec::new();
    // Encoding a few pixels in memory does not fail; a seed left empty would only be weaker.
    let _ = image.write_to(&mut std::io::Cursor::new(&mut out), format);
    out
}

/// Valid inputs of [`image`] for a `STEP_CAMERA_PX` camera: every kind, every colour layout the
/// decoder takes, and a PNG whose header declares 60000×60000 (an image bomb).
pub fn image_seeds() -> Vec<(ImageKind, Vec<u8>)> {
    let (w, h) = STEP_CAMERA_PX;
    let rgb = image::RgbImage::from_fn(w, h, |x, y| image::Rgb([x as u8 * 60, y as u8 * 80, 7]));
    let png = encoded(&rgb.clone().into(), image::ImageFormat::Png);
    let rgba = image::DynamicImage::ImageRgb8(rgb.clone()).into_rgba8();
    let grey = image::DynamicImage::ImageRgb8(rgb.clone()).into_luma8();
    let rgb16 = image::DynamicImage::ImageRgb8(rgb.clone()).into_rgb16();
    let mm = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(w, h, |x, y| {
        image::Luma([(x * 1000 + y * 250) as u16])
    });
    let pixels = (w * h) as usize;
    vec![
        (ImageKind::Png, png.clone()),
        (ImageKind::Png, encoded(&rgba.into(), image::ImageFormat::Png)),
        (ImageKind::Guessed, encoded(&grey.into(), image::ImageFormat::Png)),
        (ImageKind::Png, encoded(&rgb16.into(), image::ImageFormat::Png)),
        (ImageKind::Jpeg, encoded(&rgb.clone().into(), image::ImageFormat::Jpeg)),
        (ImageKind::Guessed, encoded(&rgb.clone().into(), image::ImageFormat::Jpeg)),
        (ImageKind::Raw, rgb.into_raw()),
        (ImageKind::F32Depth, (0..pixels).flat_map(|i| (i as f32 * 0.5).to_le_bytes()).collect()),
        (ImageKind::PngDepth, encoded(&mm.into(), image::ImageFormat::Png)),
        (ImageKind::Ids, (0..pixels).flat_map(|i| (i as u32 % 3).to_le_bytes()).collect()),
        (ImageKind::Png, resized_header(png, 60_000, 60_000)),
    ]
}

/// Valid step bodies for [`step`] (a `STEP_CAMERA_PX` camera): JSON with every encoding, a
/// Habitat pose, data URLs, and a multipart body of raw parts; each with its content type when
/// it is multipart.
pub fn step_seeds() -> Vec<(Option<String>, Vec<u8>)> {
    use base64::Engine;
    let b64 = |bytes: &[u8]| base64::engine::general_purpose::STANDARD.encode(bytes);
    let images = image_seeds();
    let of = |kind: ImageKind| {
        images.iter().find(|(k, _)| *k == kind).map(|(_, b)| b.clone()).unwrap_or_default()
    };
    let labels = [30, 90, 150, 210, 270, 330];
    let json_body = |colour: (&str, &[u8]), depth: (&str, &[u8]), ids: bool, pose: Value| {
        let views: Vec<Value> = labels
            .iter()
            .map(|label| {
                let mut view = serde_json::json!({
                    "label": label,
                    "rgb": {"format": colour.0, "data": b64(colour.1)},
                    "depth": {"encoding": depth.0, "data": b64(depth.1)},
                });
                if ids {
                    view["semantics"] = Value::String(b64(&of(ImageKind::Ids)));
                }
                view
            })
            .collect();
        serde_json::json!({"step": 0, "pose": pose, "views": views, "include_record": false})
            .to_string()
            .into_bytes()
    };
    let ours = serde_json::json!({"x": 1.5, "y": -2.0, "z": 0.0, "yaw_rad": 0.7});
    let habitat = serde_json::json!({"frame": "habitat", "position": [1.0, 0.1, -2.0],
                                     "rotation": [0.0, 0.382_683_4, 0.0, 0.923_879_5]});
    let (png, jpeg, raw) = (of(ImageKind::Png), of(ImageKind::Jpeg), of(ImageKind::Raw));
    let (f32_depth, png_depth) = (of(ImageKind::F32Depth), of(ImageKind::PngDepth));
    let mut seeds = vec![
        (None, json_body(("png", &png), ("f32le", &f32_depth), true, ours.clone())),
        (None, json_body(("jpeg", &jpeg), ("png16_mm", &png_depth), false, habitat)),
        (None, json_body(("raw", &raw), ("f32le", &f32_depth), true, ours.clone())),
    ];
    let data_url =
        String::from_utf8(json_body(("png", &png), ("f32le", &f32_depth), false, ours.clone()))
            .unwrap_or_default()
            .replace("\"data\":\"iVBOR", "\"data\":\"data:image/png;base64,iVBOR");
    seeds.push((None, data_url.into_bytes()));
    // Multipart: the JSON in `request`, raw parts for every view.
    let boundary = "fuzz-boundary-0b5e";
    let mut parts: Vec<(String, Vec<u8>)> = Vec::new();
    let views: Vec<Value> = labels
        .iter()
        .map(|label| {
            parts.push((format!("rgb_{label}"), raw.clone()));
            parts.push((format!("depth_{label}"), f32_depth.clone()));
            parts.push((format!("ids_{label}"), of(ImageKind::Ids)));
            serde_json::json!({
                "label": label,
                "rgb": {"format": "raw", "data": {"part": format!("rgb_{label}")}},
                "depth": {"encoding": "f32le", "data": {"part": format!("depth_{label}")}},
                "semantics": {"part": format!("ids_{label}")},
            })
        })
        .collect();
    let request = serde_json::json!({"pose": ours, "views": views}).to_string();
    let mut body = Vec::new();
    for (name, bytes) in std::iter::once(("request".to_owned(), request.into_bytes())).chain(parts)
    {
        body.extend_from_slice(
            format!("--{boundary}\r\nContent-Disposition: form-data; name=\"{name}\"\r\n\r\n")
                .as_bytes(),
        );
        body.extend_from_slice(&bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    seeds.push((Some(format!("multipart/form-data; boundary={boundary}")), body));
    seeds
}

/// Valid `POST /v1/episodes` bodies.
pub fn create_seeds() -> Vec<Vec<u8>> {
    [
        r#"{"target": "bed"}"#,
        r#"{"target": " tv_monitor ", "episode_seed": 18446744073709551615, "record": false,
            "name": "ep-7", "instance_categories": ["", "bed", "chair", "tv_monitor"]}"#,
        r#"{"target": "chair", "config": {"max_steps": 60, "modules": {"memory_correction": false}},
            "camera": {"width_px": 320, "height_px": 240, "hfov_rad": 1.2, "height_m": 0.88,
                       "tilt_rad": -0.25}}"#,
        r#"{"target": "sofa", "config": {"memory_capacity": 32}, "camera": {"width_px": 4096}}"#,
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect()
}
