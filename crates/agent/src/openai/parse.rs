//! Tolerant answer parsing: find the JSON object in what the model wrote, then validate each
//! field against the query (direction ∈ 𝒜, arrow number among the candidates, booleans).
//!
//! Where the object is looked for, in order (the first candidate that parses as an object
//! wins): the whole text (after a `<think>…</think>` block, if any), fenced code blocks (last
//! first), balanced `{…}` spans (last first: the final answer usually follows the reasoning),
//! and WMNav's first `{` to last `}` (with and without those braces, for `{{…}}` answers). Each candidate is parsed as JSON or as a Python literal
//! (single quotes, `True`/`False`/`None`, trailing commas), as WMNav does.

use rememnav_geometry::ViewLabel;
use serde_json::{Map, Value};

use super::loose;
use crate::backend::ActionMode;

/// The JSON object in a model's answer.
///
/// # Errors
/// A short reason (quoted back to the model in the re-ask) when there is none.
pub fn extract_json_object(text: &str) -> Result<Map<String, Value>, String> {
    // An answer that is one object as a whole is that object, even when a string in it
    // mentions `</think>`.
    let whole = text.trim();
    if whole.starts_with('{')
        && let Ok(Value::Object(map)) = loose::parse(whole)
    {
        return Ok(map);
    }
    let text = text.rsplit_once("</think>").map_or(text, |(_, after)| after).trim();
    if text.is_empty() {
        return Err("the answer is empty".into());
    }
    let mut candidates: Vec<&str> = vec![text];
    candidates.extend(fenced_blocks(text).into_iter().rev());
    candidates.extend(balanced_objects(text).into_iter().rev());
    if let (Some(first), Some(last)) = (text.find('{'), text.rfind('}'))
        && first < last
    {
        candidates.push(&text[first..=last]);
        candidates.push(&text[first + 1..last]);
    }
    let mut saw_value = false;
    for candidate in candidates {
        match loose::parse(candidate.trim()) {
            Ok(Value::Object(map)) => return Ok(map),
            Ok(_) => saw_value = true,
            Err(_) => {}
        }
    }
    Err(if saw_value {
        "the answer is not a JSON object".into()
    } else if text.contains('{') {
        "the answer contains no valid JSON object".into()
    } else {
        "the answer contains no JSON object".into()
    })
}

/// The bodies of ```` ``` ```` fenced blocks (an info string such as `json` is dropped).
fn fenced_blocks(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("```") {
        let after = &rest[start + 3..];
        let body_start = after.find('\n').map_or(0, |i| i + 1);
        let Some(end) = after[body_start..].find("```") else { break };
        out.push(&after[body_start..body_start + end]);
        rest = &after[body_start + end + 3..];
    }
    out
}

/// Top-level balanced `{…}` spans, quotes respected.
fn balanced_objects(text: &str) -> Vec<&str> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let (mut depth, mut start, mut quote) = (0usize, 0usize, None::<u8>);
    for (i, &c) in bytes.iter().enumerate() {
        if let Some(q) = quote {
            if c == q && bytes.get(i.wrapping_sub(1)) != Some(&b'\\') {
                quote = None;
            }
            continue;
        }
        match c {
            b'"' if depth > 0 => quote = Some(c),
            b'{' => {
                if depth == 0 {
                    start = i;
                }
                depth += 1;
            }
            b'}' if depth > 0 => {
                depth -= 1;
                if depth == 0 {
                    out.push(&text[start..=i]);
                }
            }
            _ => {}
        }
    }
    out
}

/// The value of the first of `keys` present, matched case-insensitively.
fn field<'a>(map: &'a Map<String, Value>, keys: &[&str]) -> Option<&'a Value> {
    keys.iter()
        .find_map(|k| map.iter().find(|(key, _)| key.eq_ignore_ascii_case(k)).map(|(_, v)| v))
}

/// A text field (missing or null: empty).
pub(crate) fn text_field(map: &Map<String, Value>, keys: &[&str]) -> Result<String, String> {
    match field(map, keys) {
        None | Some(Value::Null) => Ok(String::new()),
        Some(Value::String(s)) => Ok(s.trim().to_owned()),
        Some(Value::Number(n)) => Ok(n.to_string()),
        Some(other) => Err(format!("\"{}\" must be a string, got {other}", keys[0])),
    }
}

/// A boolean field: `true`/`false`, 0/1, or the strings "true", "yes", "false", "no".
pub(crate) fn bool_field(map: &Map<String, Value>, keys: &[&str]) -> Result<bool, String> {
    let name = keys[0];
    match field(map, keys) {
        None => Err(format!("\"{name}\" is missing")),
        Some(Value::Bool(b)) => Ok(*b),
        Some(Value::Number(n)) if n.as_f64() == Some(1.0) => Ok(true),
        Some(Value::Number(n)) if n.as_f64() == Some(0.0) => Ok(false),
        Some(Value::String(s)) => match s.trim().to_ascii_lowercase().as_str() {
            "true" | "yes" | "1" => Ok(true),
            "false" | "no" | "0" => Ok(false),
            _ => Err(format!("\"{name}\" must be true or false, got {s:?}")),
        },
        Some(other) => Err(format!("\"{name}\" must be true or false, got {other}")),
    }
}

/// An integer field: a number with no fraction, or a string holding one (`"3"`, `"Angle 90"`,
/// `"90°"`: the first run of digits).
fn integer_field(map: &Map<String, Value>, keys: &[&str]) -> Result<i64, String> {
    let name = keys[0];
    match field(map, keys) {
        None => Err(format!("\"{name}\" is missing")),
        Some(Value::Number(n)) => n
            .as_i64()
            .or_else(|| n.as_f64().filter(|f| f.fract() == 0.0 && f.abs() < 1e9).map(|f| f as i64))
            .ok_or_else(|| format!("\"{name}\" must be an integer, got {n}")),
        Some(Value::String(s)) => {
            let digits: String = s
                .trim_start_matches(|c: char| !c.is_ascii_digit() && c != '-')
                .chars()
                .take_while(|c| c.is_ascii_digit() || *c == '-')
                .collect();
            digits.parse().map_err(|_| format!("\"{name}\" must be an integer, got {s:?}"))
        }
        Some(other) => Err(format!("\"{name}\" must be an integer, got {other}")),
    }
}

/// A direction ∈ 𝒜 = {30, 90, 150, 210, 270, 330}.
pub(crate) fn direction_field(map: &Map<String, Value>) -> Result<ViewLabel, String> {
    let degrees = integer_field(map, &["direction", "angle", "dir"])?;
    ViewLabel::from_degrees(degrees)
        .map_err(|_| format!("\"direction\" {degrees} is not one of 30, 90, 150, 210, 270, 330"))
}

/// An arrow number among `1..=n` (explore) or `0..=n` (approach: 0 = no arrow reaches the
/// target).
pub(crate) fn arrow_field(
    map: &Map<String, Value>,
    n: usize,
    mode: ActionMode,
) -> Result<u32, String> {
    let number = integer_field(map, &["action", "number", "arrow"])?;
    let low = match mode {
        ActionMode::Explore => 1,
        ActionMode::Approach => 0,
    };
    if (low..=n as i64).contains(&number) {
        Ok(number as u32)
    } else {
        Err(format!("\"action\" {number} is not an arrow number from {low} to {n}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(text: &str) -> Map<String, Value> {
        extract_json_object(text).unwrap_or_else(|e| panic!("{e}: {text}"))
    }

    #[test]
    fn finds_the_object_wherever_it_is() {
        assert_eq!(obj(r#"{"direction": 90}"#)["direction"], 90);
        assert_eq!(obj("I think 150.\n```json\n{\"direction\": 150}\n```\n")["direction"], 150);
        assert_eq!(
            obj("First {'a': 1} then the answer: {'direction': 210} done.")["direction"],
            210
        );
        assert_eq!(
            obj("<think>maybe {'direction': 30}</think> {\"direction\": 330}")["direction"],
            330
        );
        assert_eq!(obj("{{'Number': 2}}")["Number"], 2);
        assert_eq!(obj("{'flag': True, 'why': \"it's {odd}\"}")["flag"], true);
        assert!(extract_json_object("   ").unwrap_err().contains("empty"));
        assert!(extract_json_object("go left").unwrap_err().contains("no JSON object"));
        assert!(extract_json_object("{\"direction\": 90").is_err());
    }

    #[test]
    fn fields_are_validated() {
        let m = obj(r#"{"Direction": "Angle 270", "target_visible": "yes", "action": 3.0}"#);
        assert_eq!(direction_field(&m), Ok(ViewLabel::Deg270));
        assert_eq!(bool_field(&m, &["target_visible"]), Ok(true));
        assert_eq!(arrow_field(&m, 3, ActionMode::Explore), Ok(3));
        assert!(arrow_field(&m, 2, ActionMode::Explore).unwrap_err().contains("from 1 to 2"));
        let m =
            obj(r#"{"direction": 45, "target_visible": "maybe", "action": 0, "rationale": [1]}"#);
        assert!(direction_field(&m).unwrap_err().contains("45 is not one of"));
        assert!(bool_field(&m, &["target_visible"]).is_err());
        assert_eq!(arrow_field(&m, 2, ActionMode::Approach), Ok(0));
        assert!(arrow_field(&m, 2, ActionMode::Explore).is_err());
        assert!(text_field(&m, &["rationale"]).is_err());
        assert_eq!(text_field(&m, &["description"]), Ok(String::new()));
    }
}
