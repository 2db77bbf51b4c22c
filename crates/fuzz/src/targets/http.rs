//! Targets for what model and tagging servers send (headers, chat completions, answer texts,
//! tag lists), for the base URLs the clients join, and for the JPEG encoder whose images they
//! send.

use std::time::{Duration, SystemTime};

use rememnav_agent::http::{RETRY_AFTER_CEILING, parse_retry_after, redact_url};
use rememnav_agent::openai::extract_json_object;
use rememnav_agent::openai::fuzzing::{CompletionFields, completion, endpoint, jpeg, loose};
use rememnav_agent::ram::{MAX_TAG_BYTES, MAX_TAGS_PER_ANSWER, parse_tag_response};
use serde_json::{Map, Value, json};

use crate::Target;

/// This module's targets.
pub const TARGETS: &[Target] = &[
    Target {
        name: "retry_after",
        about: "Retry-After values (delay-seconds, fractions, HTTP-dates): never a panic, never past the cap",
        run: retry_after,
        seeds: || {
            [
                "120",
                "0",
                " 1.5 ",
                "Sun, 06 Nov 1994 08:49:37 GMT",
                "Fri, 31 Dec 9999 23:59:59 GMT",
                "1e300",
                "-0",
            ]
            .iter()
            .map(|s| s.as_bytes().to_vec())
            .collect()
        },
        max_len: 64,
        test_cases: 20_000,
    },
    Target {
        name: "chat_completion",
        about: "chat-completions bodies: the reasoner's parser agrees with a serde_json::Value reading of every well-formed body, token counts read as documented",
        run: chat_completion,
        seeds: chat_completion_seeds,
        max_len: 2048,
        test_cases: 6_000,
    },
    Target {
        name: "answer_text",
        about: "answer texts: the loose literal parser and the object extraction give serde_json's value on valid JSON, never a panic or a stack overflow otherwise",
        run: answer_text,
        seeds: answer_text_seeds,
        max_len: 4096,
        test_cases: 8_000,
    },
    Target {
        name: "ram_tags",
        about: "RAM /tag bodies: the tags a serde_json::Value reading gives, each trimmed, non-empty and bounded, a bounded number of them",
        run: ram_tags,
        seeds: || {
            [
                r#"{"tags": ["armchair", "lamp"], "scores": {"armchair": 0.9}}"#,
                r#"{"tags": "armchair | lamp | "}"#,
                r#""couch | television""#,
                r#"{"tags": []}"#,
                r#"{"tags": null}"#,
                r#"{"tags": ["  bed ", 3, null, "", "tv screen"]}"#,
                r#"["chair", "table"]"#,
            ]
            .iter()
            .map(|s| s.as_bytes().to_vec())
            .collect()
        },
        max_len: 1024,
        test_cases: 8_000,
    },
    Target {
        name: "base_url",
        about: "--vlm-url / --ram-url values: joined endpoints keep host and query and end in the endpoint; shown URLs carry no credentials, query or fragment",
        run: base_url,
        seeds: || {
            [
                "http://localhost:8000/v1",
                "http://h/v1/?x=1",
                "https://user:secret@api.example.com/proxy/v1?key=k#frag",
                "http://127.0.0.1:8001",
                "http://[::1]:30000/v1/",
                "https://generativelanguage.googleapis.com/v1beta/openai/",
            ]
            .iter()
            .map(|s| s.as_bytes().to_vec())
            .collect()
        },
        max_len: 256,
        test_cases: 10_000,
    },
    Target {
        name: "jpeg",
        about: "the JPEG encoder on random sizes, qualities and content: strips give one pass's bytes, image decodes it back at its size, gradients above 30 dB from quality 50",
        run: jpeg_round_trip,
        seeds: jpeg_seeds,
        max_len: 512,
        test_cases: 600,
    },
];

fn retry_after(data: &[u8]) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(data) else { return Ok(()) };
    for now in [SystemTime::UNIX_EPOCH, SystemTime::UNIX_EPOCH + Duration::from_secs(784_111_777)] {
        if let Some(d) = parse_retry_after(text, now)
            && d > RETRY_AFTER_CEILING
        {
            return Err(format!("{text:?} gave {d:?}, above the ceiling"));
        }
    }
    Ok(())
}

fn chat_completion_seeds() -> Vec<Vec<u8>> {
    let answer = r#"{"description": "a hall", "rationale": "the door", "target_visible": false, "direction": 30}"#;
    let bodies = [
        json!({
            "id": "chatcmpl-1", "object": "chat.completion", "created": 1, "model": "Qwen/Qwen3-VL-4B-Instruct",
            "choices": [{"index": 0, "logprobs": null, "finish_reason": "stop",
                "message": {"role": "assistant", "content": answer, "refusal": null}}],
            "usage": {"prompt_tokens": 700, "completion_tokens": 30, "total_tokens": 730},
        }),
        json!({
            "model": "gpt-4.1-mini-2025-04-14",
            "choices": [{"finish_reason": "length", "message": {"content": [{"type": "text", "text": "{\"dir"}, {"type": "text", "text": "ection\": 90}"}]}}],
            "usage": {"prompt_tokens": 1.0e3, "completion_tokens": "12"},
        }),
        json!({
            "choices": [{"message": {"content": null, "refusal": "I cannot help with that."}}],
            "usage": {"prompt_tokens": 18_446_744_073_709_551_615_u64, "completion_tokens": -3},
        }),
        json!({"choices": [], "usage": null}),
        json!({"model": 7, "choices": [{"message": {"content": "<think>hmm</think>{'action': 2}"}, "finish_reason": 3}], "usage": "lots"}),
    ];
    let mut seeds: Vec<Vec<u8>> = bodies.iter().map(|b| b.to_string().into_bytes()).collect();
    seeds.push(br#"{"choices": [{"message": {"content": "\ud83d\ude00 {\"verified\": true}"}}], "usage": {"prompt_tokens": 1e400}}"#.to_vec());
    seeds
}

/// A token count read independently of the reasoner: absent or null is zero, a whole
/// non-negative number or a string of digits is its value (saturated), anything else none.
fn reference_tokens(value: Option<&Value>) -> Option<u64> {
    match value {
        None | Some(Value::Null) => Some(0),
        Some(Value::Number(n)) => {
            if let Some(u) = n.as_u64() {
                return Some(u);
            }
            if n.as_i64().is_some() {
                return None;
            }
            let f = n.as_f64()?;
            (f >= 0.0 && f.fract() == 0.0 && f < 2f64.powi(64)).then_some(f as u64)
        }
        Some(Value::String(s)) => {
            let digits = s.trim();
            if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
                return None;
            }
            Some(digits.parse().unwrap_or(u64::MAX))
        }
        Some(_) => None,
    }
}

/// An optional string field: `Ok(None)` when absent or null, `Err` when another type.
fn opt_str(map: &Map<String, Value>, key: &str) -> Result<Option<String>, ()> {
    match map.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(s)) => Ok(Some(s.clone())),
        Some(_) => Err(()),
    }
}

/// What a well-formed chat-completions body says, read from its `Value`; `None` when the body
/// is not of the documented shape (then only the absence of a panic is checked).
fn reference_completion(v: &Value, max_tokens: u32) -> Option<CompletionFields> {
    let body = v.as_object()?;
    let choices = body.get("choices")?.as_array()?;
    let mut first = None;
    for (i, choice) in choices.iter().enumerate() {
        let choice = choice.as_object()?;
        let (text, refusal) = match choice.get("message") {
            None | Some(Value::Null) => (None, None),
            Some(Value::Object(m)) => {
                let text = match m.get("content") {
                    None | Some(Value::Null) => None,
                    Some(Value::String(s)) => Some(s.clone()),
                    Some(Value::Array(parts)) => {
                        let mut joined = String::new();
                        for part in parts {
                            if let Some(t) = opt_str(part.as_object()?, "text").ok()? {
                                joined.push_str(&t);
                            }
                        }
                        Some(joined)
                    }
                    Some(_) => return None,
                };
                (text, opt_str(m, "refusal").ok()?)
            }
            Some(_) => return None,
        };
        if i == 0 {
            let finish_reason =
                choice.get("finish_reason").and_then(Value::as_str).map(str::to_owned);
            first = Some((text, refusal, finish_reason));
        }
    }
    let (text, refusal, finish_reason) = first.unwrap_or((None, None, None));
    let (prompt_tokens, completion_tokens) = match body.get("usage") {
        None | Some(Value::Null) => (Some(0), Some(0)),
        Some(Value::Object(u)) => {
            (reference_tokens(u.get("prompt_tokens")), reference_tokens(u.get("completion_tokens")))
        }
        Some(_) => (None, None),
    };
    let model = body
        .get("model")
        .and_then(Value::as_str)
        .filter(|m| !m.is_empty() && m.chars().count() <= 200 && !m.chars().any(char::is_control))
        .map(str::to_owned);
    let checked = if finish_reason.as_deref() == Some("length") {
        Err(format!(
            "the answer was cut off at the token limit ({max_tokens}, finish_reason \"length\")"
        ))
    } else {
        match (&text, &refusal) {
            (Some(t), _) if !t.trim().is_empty() => Ok(t.clone()),
            (_, Some(r)) if !r.trim().is_empty() => Err("refused".into()),
            _ => Err("the answer is empty".into()),
        }
    };
    Some(CompletionFields {
        text,
        refusal,
        finish_reason,
        prompt_tokens,
        completion_tokens,
        model,
        checked,
    })
}

/// The fields compared (the reason of a refusal is a message, compared as "an error").
fn comparable(c: &CompletionFields) -> CompletionFields {
    let mut c = c.clone();
    if let Err(reason) = &c.checked
        && reason.starts_with("the model refused")
    {
        c.checked = Err("refused".into());
    }
    c
}

fn chat_completion(data: &[u8]) -> Result<(), String> {
    let max_tokens = 1024;
    let ours = completion(data, max_tokens);
    // serde_json skips the fields a struct ignores without checking their UTF-8 or number
    // ranges, so a body that is not valid as a whole may still be read: nothing to compare.
    let Ok(value) = serde_json::from_slice::<Value>(data) else { return Ok(()) };
    let Some(expected) = reference_completion(&value, max_tokens) else { return Ok(()) };
    // The canonical text of the value has no duplicate keys: a well-formed body must be read.
    let canonical = serde_json::to_vec(&value).map_err(|e| e.to_string())?;
    match completion(&canonical, max_tokens) {
        Ok(c) if comparable(&c) == expected => {}
        Ok(c) => return Err(format!("read {c:?}, serde_json's value says {expected:?}")),
        Err(e) => return Err(format!("a well-formed body was refused: {e}")),
    }
    if let Ok(c) = ours
        && comparable(&c) != expected
    {
        return Err(format!(
            "read {c:?} from the original bytes, serde_json's value says {expected:?}"
        ));
    }
    Ok(())
}

fn answer_text_seeds() -> Vec<Vec<u8>> {
    [
        r#"{"description": "a hall with a door", "rationale": "the door", "target_visible": false, "direction": 30}"#,
        "{'Flag': True, 'Subtask': 'go to the door', 'x': None,}",
        "I think 150.\n```json\n{\"direction\": 150, \"v\": -2.5e1}\n```\n",
        "<think>maybe {'direction': 30}</think> {\"direction\": 330}",
        "{{'Number': 2, 'why': \"it's {odd}\"}}",
        r#"{"s": "a\"b\\n\u00e9 \ud83d\ude00", "n": [18446744073709551615, -9223372036854775808, -0, 1e-7, 0.1]}"#,
        "{'why': 'it's a bed, don't go', 't': (1, 2)}",
        r#"[[[[{"a": [[[[null]]]]}]]]]"#,
        "{\"action\": 3, \"rationale\": \"open floor\"} trailing words",
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect()
}

fn answer_text(data: &[u8]) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(data) else { return Ok(()) };
    let ours = loose(text);
    let extracted = extract_json_object(text);
    if let Ok(theirs) = serde_json::from_str::<Value>(text) {
        if ours.as_ref() != Ok(&theirs) {
            return Err(format!("the loose parser gave {ours:?} where serde_json gives {theirs}"));
        }
        if let Value::Object(map) = &theirs
            && extracted.as_ref() != Ok(map)
        {
            return Err(format!(
                "the answer extraction gave {extracted:?} where serde_json gives {theirs}"
            ));
        }
    }
    if let Ok(Value::Object(map)) = &ours
        && text.trim_start().starts_with('{')
        && extracted.as_ref() != Ok(map)
    {
        return Err(format!("a whole-text object {map:?} was extracted as {extracted:?}"));
    }
    Ok(())
}

fn ram_tags(data: &[u8]) -> Result<(), String> {
    let ours = parse_tag_response(data);
    if let Ok(tags) = &ours {
        if tags.len() > MAX_TAGS_PER_ANSWER {
            return Err(format!("{} tags kept", tags.len()));
        }
        if let Some(bad) =
            tags.iter().find(|t| t.is_empty() || t.len() > MAX_TAG_BYTES || t.trim() != t.as_str())
        {
            return Err(format!("tag {bad:?} kept"));
        }
    }
    let Ok(value) = serde_json::from_slice::<Value>(data) else {
        return match ours {
            Ok(_) => Err("a body serde_json refuses gave tags".into()),
            Err(_) => Ok(()),
        };
    };
    let tags = match &value {
        Value::Object(map) => map.get("tags"),
        other => Some(other),
    };
    let expected: Option<Vec<String>> = match tags {
        Some(Value::Null) => Some(Vec::new()),
        Some(Value::String(s)) => Some(s.split('|').map(str::to_owned).collect()),
        Some(Value::Array(items)) => {
            Some(items.iter().filter_map(|v| v.as_str().map(str::to_owned)).collect())
        }
        // No `tags`, or `tags` of another type: not the contract.
        _ => None,
    }
    .map(|all| {
        all.iter()
            .map(|t| t.trim())
            .filter(|t| !t.is_empty() && t.len() <= MAX_TAG_BYTES)
            .take(MAX_TAGS_PER_ANSWER)
            .map(str::to_owned)
            .collect()
    });
    match (ours, expected) {
        (Ok(a), Some(b)) if a == b => Ok(()),
        (Err(_), None) => Ok(()),
        (a, b) => Err(format!("parsed {a:?}, serde_json's value gives {b:?}")),
    }
}

fn base_url(data: &[u8]) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(data) else { return Ok(()) };
    let shown = redact_url(text);
    if shown.contains(['?', '#']) {
        return Err(format!("{text:?} is shown as {shown:?}, with a query or fragment"));
    }
    if let Ok(parsed) = url::Url::parse(text.trim())
        && parsed.has_host()
        && let Ok(shown_parsed) = url::Url::parse(&shown)
        && (!shown_parsed.username().is_empty() || shown_parsed.password().is_some())
    {
        return Err(format!("{text:?} is shown as {shown:?}, with credentials"));
    }
    let Ok(joined) = endpoint(text, "chat/completions") else { return Ok(()) };
    let base = url::Url::parse(text.trim())
        .map_err(|e| format!("{text:?} joined but does not parse: {e}"))?;
    let joined =
        url::Url::parse(&joined).map_err(|e| format!("joined {joined:?} does not parse: {e}"))?;
    if joined.host_str() != base.host_str()
        || joined.port() != base.port()
        || joined.scheme() != base.scheme()
    {
        return Err(format!("{text:?} joined to another server: {joined}"));
    }
    if joined.query() != base.query() || joined.fragment().is_some() {
        return Err(format!("{text:?} joined to {joined}: query changed or fragment kept"));
    }
    if !joined.path().ends_with("/chat/completions") {
        return Err(format!("{text:?} joined to {joined}: wrong path"));
    }
    let base_path = base.path().trim_end_matches('/');
    if !joined.path().starts_with(base_path) {
        return Err(format!("{text:?} joined to {joined}: the base path {base_path:?} is lost"));
    }
    Ok(())
}

fn jpeg_seeds() -> Vec<Vec<u8>> {
    // width, height, quality, content mode, strips, then content bytes.
    let mut seeds = Vec::new();
    for (w, h, q, mode) in
        [(31u8, 23u8, 85u8, 0u8), (8, 8, 95, 1), (47, 5, 50, 2), (0, 0, 1, 1), (16, 40, 100, 0)]
    {
        let mut s = vec![w, h, q, mode, 3];
        s.extend((0..120u32).map(|i| (i * 37 % 251) as u8));
        seeds.push(s);
    }
    seeds
}

fn psnr_db(a: &[u8], b: &[u8]) -> f64 {
    let mse = a.iter().zip(b).map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2)).sum::<f64>()
        / a.len() as f64;
    10.0 * (255.0 * 255.0 / mse.max(1e-12)).log10()
}

fn decoded(jpeg: &[u8]) -> Result<image::RgbImage, String> {
    image::load_from_memory_with_format(jpeg, image::ImageFormat::Jpeg)
        .map(|i| i.to_rgb8())
        .map_err(|e| format!("image cannot decode it: {e}"))
}

/// Smooth content: each channel a bilinear blend of four corner values.
fn smooth(width: usize, height: usize, corners: &[u8]) -> Vec<u8> {
    let c = |i: usize| f64::from(corners.get(i).copied().unwrap_or(128));
    let mut rgb = Vec::with_capacity(width * height * 3);
    for y in 0..height {
        let fy = if height > 1 { y as f64 / (height - 1) as f64 } else { 0.0 };
        for x in 0..width {
            let fx = if width > 1 { x as f64 / (width - 1) as f64 } else { 0.0 };
            for ch in 0..3 {
                let top = c(ch) * (1.0 - fx) + c(3 + ch) * fx;
                let bottom = c(6 + ch) * (1.0 - fx) + c(9 + ch) * fx;
                rgb.push((top * (1.0 - fy) + bottom * fy).round() as u8);
            }
        }
    }
    rgb
}

fn jpeg_round_trip(data: &[u8]) -> Result<(), String> {
    let Some((head, content)) = data.split_first_chunk::<5>() else { return Ok(()) };
    let [w, h, quality, mode, strips] = *head;
    let (width, height) = (usize::from(w % 64) + 1, usize::from(h % 64) + 1);
    let strips = usize::from(strips % 4) + 1;
    let rgb: Vec<u8> = match mode % 3 {
        0 if !content.is_empty() => {
            content.iter().copied().cycle().take(width * height * 3).collect()
        }
        2 => content
            .iter()
            .copied()
            .chain([128, 128, 128])
            .take(3)
            .cycle()
            .take(width * height * 3)
            .collect(),
        _ => smooth(width, height, content),
    };
    let (w32, h32) = (width as u32, height as u32);
    let ours = jpeg(&rgb, w32, h32, quality, 1)?;
    if !(ours.starts_with(&[0xFF, 0xD8]) && ours.ends_with(&[0xFF, 0xD9])) {
        return Err("not framed by SOI and EOI".into());
    }
    if strips > 1 && jpeg(&rgb, w32, h32, quality, strips)? != ours {
        return Err(format!("{strips} strips gave other bytes than one pass"));
    }
    let back = decoded(&ours)?;
    if (back.width(), back.height()) != (w32, h32) {
        return Err(format!(
            "a {width}×{height} image decoded as {}×{}",
            back.width(),
            back.height()
        ));
    }
    let psnr = psnr_db(&rgb, back.as_raw());
    let quality = quality.clamp(1, 100);
    // No bound relative to jpeg-encoder: on some small, noisy or colourful images this encoder
    // is measurably worse (docs/backends.md, "Our JPEG encoder"), a gap of the encoder to fix,
    // not a property this target can hold yet.
    // Only a gradient spread over 16 pixels or more is smooth: across fewer, the corner colours
    // stand side by side as edges, which 4:2:0 chroma blurs in any encoder.
    if mode % 3 != 0 && width >= 16 && height >= 16 && quality >= 50 && psnr < 30.0 {
        return Err(format!("smooth {width}×{height} q{quality}: only {psnr:.2} dB"));
    }
    Ok(())
}
