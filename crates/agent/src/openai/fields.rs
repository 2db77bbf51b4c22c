//! The fields of a model's answer object validated against the query: direction ∈ 𝒜, arrow
//! number among the candidates, booleans, free text.

use rememnav_geometry::ViewLabel;
use serde_json::{Map, Value};

use crate::backend::ActionMode;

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
    use crate::openai::extract_json_object;

    fn obj(text: &str) -> Map<String, Value> {
        extract_json_object(text).unwrap_or_else(|e| panic!("{e}: {text}"))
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
