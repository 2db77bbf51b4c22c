//! The answer of the RAM contract (`docs/backends.md`) read into tags, whatever carried it.

use serde_json::Value;

/// The most tags kept of one view's answer, in the server's order.
pub const MAX_TAGS_PER_ANSWER: usize = 1_000;

/// The longest tag kept, bytes (RAM's longest word is a few words long); a longer entry is
/// skipped as not a tag.
pub const MAX_TAG_BYTES: usize = 100;

/// The tags of a RAM answer: `{"tags": [..]}`, `{"tags": "a | b"}` or a bare `"a | b"` string.
/// Non-string entries, empty tags and tags longer than [`MAX_TAG_BYTES`] are skipped; at most
/// [`MAX_TAGS_PER_ANSWER`] are kept (so that what a step records stays small whatever the
/// server sends).
///
/// # Errors
/// A short reason when the body is not JSON or has no `tags`.
pub fn parse_tag_response(body: &[u8]) -> Result<Vec<String>, String> {
    let value: Value = serde_json::from_slice(body).map_err(|e| format!("not JSON: {e}"))?;
    let tags = match &value {
        Value::Object(map) => map.get("tags").ok_or("no \"tags\" field")?,
        other => other,
    };
    let keep = |t: &&str| !t.is_empty() && t.len() <= MAX_TAG_BYTES;
    match tags {
        Value::String(s) => Ok(s
            .split('|')
            .map(str::trim)
            .filter(keep)
            .take(MAX_TAGS_PER_ANSWER)
            .map(str::to_owned)
            .collect()),
        Value::Array(items) => Ok(items
            .iter()
            .filter_map(Value::as_str)
            .map(str::trim)
            .filter(keep)
            .take(MAX_TAGS_PER_ANSWER)
            .map(str::to_owned)
            .collect()),
        Value::Null => Ok(Vec::new()),
        other => {
            let shown: String = other.to_string().chars().take(100).collect();
            Err(format!("\"tags\" must be a list or a \" | \"-separated string, got {shown}"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{MAX_TAG_BYTES, MAX_TAGS_PER_ANSWER, parse_tag_response};

    #[test]
    fn the_contract_and_rams_own_string() {
        let tags = |b: &str| parse_tag_response(b.as_bytes());
        assert_eq!(
            tags(r#"{"tags": ["armchair", "lamp"], "scores": {"armchair": 0.9}}"#),
            Ok(vec!["armchair".into(), "lamp".into()])
        );
        assert_eq!(
            tags(r#"{"tags": "armchair | lamp | "}"#),
            Ok(vec!["armchair".into(), "lamp".into()])
        );
        assert_eq!(tags(r#""couch | television""#), Ok(vec!["couch".into(), "television".into()]));
        assert_eq!(tags(r#"{"tags": []}"#), Ok(vec![]));
        assert!(tags(r#"{"labels": []}"#).is_err());
        assert!(tags("<html>").is_err());
        assert!(tags(r#"{"tags": 3}"#).is_err());
    }

    #[test]
    fn hostile_answers_stay_small() {
        let many = format!(r#"{{"tags": "{}"}}"#, "lamp | ".repeat(5_000));
        assert_eq!(parse_tag_response(many.as_bytes()).map(|t| t.len()), Ok(MAX_TAGS_PER_ANSWER));
        let long = format!(r#"{{"tags": ["{}", "lamp"]}}"#, "x".repeat(MAX_TAG_BYTES + 1));
        assert_eq!(parse_tag_response(long.as_bytes()), Ok(vec!["lamp".to_owned()]));
        let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
        assert!(parse_tag_response(deep.as_bytes()).unwrap_err().contains("not JSON"));
        let wide = format!(r#"{{"tags": {{"a": "{}"}}}}"#, "y".repeat(10_000));
        assert!(parse_tag_response(wide.as_bytes()).unwrap_err().len() < 300);
    }
}
