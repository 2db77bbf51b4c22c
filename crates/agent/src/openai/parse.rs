//! Tolerant answer parsing: find the JSON object in what the model wrote (the reasoner then
//! validates each field against the query, `fields`).
//!
//! Where the object is looked for, in order (the first candidate that parses as an object
//! wins): the whole text (after a `<think>…</think>` block, if any), fenced code blocks (last
//! first), balanced `{…}` spans (last first: the final answer usually follows the reasoning),
//! and WMNav's first `{` to last `}` (with and without those braces, for `{{…}}` answers). Each candidate is parsed as JSON or as a Python literal
//! (single quotes, `True`/`False`/`None`, trailing commas), as WMNav does.

use serde_json::{Map, Value};

use super::loose;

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
}
