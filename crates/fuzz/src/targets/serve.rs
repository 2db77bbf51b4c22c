//! Targets for what clients of `rememnav serve` send: multipart bodies, JSON step bodies (with
//! their long strings lifted out before parsing), create and step requests to typed requests
//! and observations, and the images of a step.

use rememnav::fuzzing::serve::{self as service, ImageKind, STEP_CAMERA_PX};

use crate::Target;

/// This module's targets.
pub const TARGETS: &[Target] = &[
    Target {
        name: "multipart",
        about: "multipart/form-data bodies (first line: the boundary): parts are in-bounds, ordered, bounded, and never hold a delimiter line",
        run: multipart,
        seeds: multipart_seeds,
        max_len: 4096,
        test_cases: 20_000,
    },
    Target {
        name: "json_lift",
        about: "step JSON with long strings lifted out, then parsed: the same value and the same error as a plain serde_json parse",
        run: json_lift,
        seeds: lift_seeds,
        max_len: 24 * 1024,
        test_cases: 2_000,
    },
    Target {
        name: "serve_requests",
        about: "create and step bodies (JSON or multipart) to typed requests and observations: only 4xx errors, right-sized images, the decoding budget given back",
        run: requests,
        seeds: request_seeds,
        max_len: 8192,
        test_cases: 3_000,
    },
    Target {
        name: "serve_images",
        about: "PNG/JPEG/raw colour, float32/16-bit PNG depth and instance ids for a small camera: only the camera's size decodes, bombs refused from the header",
        run: images,
        seeds: image_seeds,
        max_len: 2048,
        test_cases: 10_000,
    },
];

/// The first line of `data` (without its newline) and the rest.
fn first_line(data: &[u8]) -> Option<(&str, &[u8])> {
    let newline = data.iter().position(|&b| b == b'\n')?;
    let line = std::str::from_utf8(&data[..newline]).ok()?;
    Some((line, &data[newline + 1..]))
}

fn multipart(data: &[u8]) -> Result<(), String> {
    let Some((boundary, body)) = first_line(data) else { return Ok(()) };
    let content_type = format!("multipart/form-data; boundary={boundary}");
    let Ok((boundary, parts)) = service::multipart(body, &content_type) else { return Ok(()) };
    if parts.len() > 256 {
        return Err(format!("{} parts; at most 256", parts.len()));
    }
    let delimiter = format!("\r\n--{boundary}");
    let mut end_of_last = 0;
    for (name, range) in &parts {
        if range.start > range.end || range.end > body.len() {
            return Err(format!("part {name:?} has range {range:?} of a {}-byte body", body.len()));
        }
        if range.start < end_of_last {
            return Err(format!("part {name:?} starts inside the part before it"));
        }
        end_of_last = range.end;
        if name.len() > service::MAX_PART_NAME_BYTES {
            return Err(format!("a part name of {} bytes passed", name.len()));
        }
        let content = &body[range.clone()];
        if content.windows(delimiter.len()).any(|w| w == delimiter.as_bytes()) {
            return Err(format!("part {name:?} holds a delimiter line"));
        }
    }
    Ok(())
}

fn multipart_seeds() -> Vec<Vec<u8>> {
    let mut seeds = vec![
        b"XyZ\n--XyZ\r\nContent-Disposition: form-data; name=\"request\"\r\n\r\n{\"a\": 1}\r\n--XyZ\r\ncontent-disposition: FORM-DATA; filename=\"x.bin\"; name=rgb_30\r\nContent-Type: application/octet-stream\r\n\r\n\x00\r\n--XyQ\xff\r\n--XyZ--\r\nepilogue"
            .to_vec(),
        b"b\npreamble\r\n--b  \r\nContent-Disposition: form-data; name=\"a \\\"q\\\" b\"\r\n\r\n4\r\n--b\r\nContent-Disposition: form-data; name=\"\"\r\n\r\n\r\n--b--".to_vec(),
    ];
    for (content_type, body) in service::step_seeds() {
        if let Some(boundary) = content_type.as_deref().and_then(|c| c.split_once("boundary=")) {
            let mut seed = format!("{}\n", boundary.1).into_bytes();
            seed.extend_from_slice(&body);
            seeds.push(seed);
        }
    }
    seeds
}

fn json_lift(data: &[u8]) -> Result<(), String> {
    let lifted = service::lift_then_parse(data);
    let plain = service::plain_parse(data);
    if lifted != plain {
        return Err(format!("lifted {lifted:?} but plain {plain:?}"));
    }
    Ok(())
}

fn lift_seeds() -> Vec<Vec<u8>> {
    let long = "QUJD".repeat(1100);
    let longer = format!("data:image/png;base64,{}", "iVBORw0KGgo=".repeat(400));
    let mut seeds = vec![
        format!(r#"{{"pose": {{"x": 1, "y": 2}}, "views": [{{"label": 30, "rgb": {{"data": "{long}"}}}}, "{longer}", "short \"q\" \n"]}}"#),
        format!(r#"["{long}", "{long}x", {{"k": "{long}"}}, 1e5, -0.0, null, true]"#),
        format!(r#"{{"{long}": "{long}", "a": ["{long}"]}}"#),
        format!(r#"["{long}", "{}\\n"]"#, "x".repeat(5000)),
        format!(r#"["{long}", "{long}"#),
    ]
    .into_iter()
    .map(String::into_bytes)
    .collect::<Vec<_>>();
    // A real step body, its base64 grown past the lifting length.
    if let Some((_, body)) = service::step_seeds().into_iter().find(|(ct, _)| ct.is_none()) {
        let text =
            String::from_utf8_lossy(&body).replace("\"data\":\"", &format!("\"data\":\"{long}"));
        seeds.push(text.into_bytes());
    }
    seeds
}

/// The first byte picks the route: create, a JSON step, or a multipart step (whose next line
/// is its content type).
fn requests(data: &[u8]) -> Result<(), String> {
    let Some((&route, rest)) = data.split_first() else { return Ok(()) };
    let four_xx = |e: &str| {
        if e.starts_with('4') && !e.contains("stayed reserved") {
            Ok(())
        } else {
            Err(format!("not a client error: {e}"))
        }
    };
    match route % 3 {
        0 => match service::create(rest) {
            Ok((target, width, height)) => {
                if target.is_empty() || target.len() > 64 || width == 0 || height == 0 {
                    return Err(format!("accepted target {target:?}, camera {width}×{height}"));
                }
                Ok(())
            }
            Err(e) => four_xx(&e),
        },
        kind => {
            let (content_type, body) = if kind == 1 {
                (None, rest)
            } else {
                match first_line(rest) {
                    Some((line, body)) => (Some(line), body),
                    None => return Ok(()),
                }
            };
            match service::step(body, content_type, 1 << 20, 1 << 20) {
                Ok(summary) => {
                    let camera = (STEP_CAMERA_PX, STEP_CAMERA_PX);
                    if summary.sizes.len() != 6 || summary.sizes.iter().any(|s| *s != camera) {
                        return Err(format!("decoded sizes {:?}", summary.sizes));
                    }
                    if summary.reserved_after != 0 || summary.reserved_during > 1 << 20 {
                        return Err(format!(
                            "budget held {} during the step and {} after",
                            summary.reserved_during, summary.reserved_after
                        ));
                    }
                    if summary.pose.iter().any(|v| !v.is_finite()) {
                        return Err(format!("pose {:?}", summary.pose));
                    }
                    Ok(())
                }
                Err(e) => four_xx(&e),
            }
        }
    }
}

fn request_seeds() -> Vec<Vec<u8>> {
    let mut seeds: Vec<Vec<u8>> =
        service::create_seeds().into_iter().map(|body| [&[0u8][..], &body].concat()).collect();
    for (content_type, body) in service::step_seeds() {
        seeds.push(match content_type {
            None => [&[1u8][..], &body].concat(),
            Some(content_type) => [&[2u8][..], content_type.as_bytes(), b"\n", &body].concat(),
        });
    }
    seeds
}

const KINDS: [ImageKind; 7] = [
    ImageKind::Png,
    ImageKind::Jpeg,
    ImageKind::Raw,
    ImageKind::Guessed,
    ImageKind::F32Depth,
    ImageKind::PngDepth,
    ImageKind::Ids,
];

/// Byte 0 picks the kind, bytes 1 and 2 the camera's width and height (1 to 8 px); the rest is
/// the encoded image.
fn images(data: &[u8]) -> Result<(), String> {
    let [kind, width, height, encoded @ ..] = data else { return Ok(()) };
    let kind = KINDS[usize::from(*kind) % KINDS.len()];
    let camera = (u32::from(*width % 8) + 1, u32::from(*height % 8) + 1);
    match service::image(kind, encoded, camera, 16) {
        Ok(size) if size == camera => Ok(()),
        Ok(size) => Err(format!("{kind:?} decoded to {size:?} for a {camera:?} camera")),
        Err(e) if e.starts_with('4') => Ok(()),
        Err(e) => Err(format!("not a client error: {e}")),
    }
}

fn image_seeds() -> Vec<Vec<u8>> {
    let (w, h) = STEP_CAMERA_PX;
    service::image_seeds()
        .into_iter()
        .map(|(kind, bytes)| {
            let index = KINDS.iter().position(|k| *k == kind).unwrap_or(0) as u8;
            // Sizes are stored minus one (see `images`).
            [&[index, (w - 1) as u8, (h - 1) as u8][..], &bytes].concat()
        })
        .collect()
}
