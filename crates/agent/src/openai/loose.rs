//! A tolerant literal parser: JSON, plus what VLMs write instead (Python dicts with single
//! quotes, `True`/`False`/`None`, bare keys, trailing commas, apostrophes inside words).
//!
//! On text that is valid JSON it gives what `serde_json` gives (the fuzz target
//! `loose_json` checks it): the same numbers (an unsigned, a signed or a float, `-0` a float),
//! the same strings (surrogate pairs joined), and at least `serde_json`'s nesting depth. Deeper
//! nesting than [`MAX_DEPTH`] is an error, never a stack overflow.

use serde_json::{Map, Number, Value};

/// The deepest nesting of lists and objects accepted (one more than `serde_json` takes).
pub(crate) const MAX_DEPTH: u32 = 128;

/// Parses `text` as one literal (JSON or Python-like); trailing text is an error.
pub(crate) fn parse(text: &str) -> Result<Value, String> {
    let mut p = Parser { s: text.as_bytes(), text, i: 0, depth: 0 };
    let value = p.value()?;
    p.ws();
    if p.i != p.s.len() {
        return Err(format!("unexpected text after the value at byte {}", p.i));
    }
    Ok(value)
}

struct Parser<'a> {
    s: &'a [u8],
    text: &'a str,
    i: usize,
    depth: u32,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn value(&mut self) -> Result<Value, String> {
        self.ws();
        match self.peek() {
            Some(b'{' | b'[' | b'(') => {
                self.depth += 1;
                if self.depth > MAX_DEPTH {
                    return Err(format!("nested deeper than {MAX_DEPTH} levels"));
                }
                let v = if self.peek() == Some(b'{') { self.object() } else { self.list() };
                self.depth -= 1;
                v
            }
            _ => self.scalar(),
        }
    }

    fn scalar(&mut self) -> Result<Value, String> {
        match self.peek() {
            Some(q @ (b'"' | b'\'')) => self.string(q).map(Value::String),
            Some(b'-' | b'+' | b'0'..=b'9' | b'.') => self.number(),
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let word = self.word();
                match word {
                    "true" | "True" => Ok(Value::Bool(true)),
                    "false" | "False" => Ok(Value::Bool(false)),
                    "null" | "None" => Ok(Value::Null),
                    _ => Err(format!("unexpected word {word:?}")),
                }
            }
            Some(c) => Err(format!("unexpected character {:?} at byte {}", c as char, self.i)),
            None => Err("unexpected end of text".into()),
        }
    }

    fn word(&mut self) -> &str {
        let start = self.i;
        while self.peek().is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_') {
            self.i += 1;
        }
        &self.text[start..self.i]
    }

    fn object(&mut self) -> Result<Value, String> {
        self.i += 1;
        let mut map = Map::new();
        loop {
            self.ws();
            match self.peek() {
                Some(b'}') => {
                    self.i += 1;
                    return Ok(Value::Object(map));
                }
                Some(b',') => {
                    self.i += 1;
                    continue;
                }
                _ => {}
            }
            let key = match self.peek() {
                Some(q @ (b'"' | b'\'')) => self.string(q)?,
                Some(c) if c.is_ascii_alphanumeric() || c == b'_' => self.word().to_owned(),
                Some(c) => {
                    return Err(format!("unexpected {:?} where a key was expected", c as char));
                }
                None => return Err("unexpected end of text in an object".into()),
            };
            self.ws();
            if self.peek() != Some(b':') {
                return Err(format!("expected ':' after key {key:?}"));
            }
            self.i += 1;
            let value = self.value()?;
            map.insert(key, value);
            self.ws();
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(b'}') => {}
                Some(c) => return Err(format!("expected ',' or '}}', found {:?}", c as char)),
                None => return Err("unexpected end of text in an object".into()),
            }
        }
    }

    fn list(&mut self) -> Result<Value, String> {
        let close = if self.peek() == Some(b'(') { b')' } else { b']' };
        self.i += 1;
        let mut items = Vec::new();
        loop {
            self.ws();
            match self.peek() {
                Some(c) if c == close => {
                    self.i += 1;
                    return Ok(Value::Array(items));
                }
                Some(b',') => {
                    self.i += 1;
                    continue;
                }
                None => return Err("unexpected end of text in a list".into()),
                _ => {}
            }
            items.push(self.value()?);
            self.ws();
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(c) if c == close => {}
                Some(c) => return Err(format!("expected ',' in a list, found {:?}", c as char)),
                None => return Err("unexpected end of text in a list".into()),
            }
        }
    }

    /// A quoted string. In a single-quoted string an apostrophe between two letters ("don't")
    /// is part of the text, as WMNav's parser assumes.
    fn string(&mut self, quote: u8) -> Result<String, String> {
        self.i += 1;
        let mut out = String::new();
        let mut start = self.i;
        while self.i < self.s.len() {
            let c = self.s[self.i];
            if c == quote {
                let inner_apostrophe = quote == b'\''
                    && self.i > 0
                    && self.s[self.i - 1].is_ascii_alphabetic()
                    && self.s.get(self.i + 1).is_some_and(u8::is_ascii_alphabetic);
                if !inner_apostrophe {
                    out.push_str(&self.text[start..self.i]);
                    self.i += 1;
                    return Ok(out);
                }
                self.i += 1;
            } else if c == b'\\' {
                out.push_str(&self.text[start..self.i]);
                let escaped = self.s.get(self.i + 1).copied().ok_or("unterminated escape")?;
                self.i += 2;
                match escaped {
                    b'n' => out.push('\n'),
                    b't' => out.push('\t'),
                    b'r' => out.push('\r'),
                    b'b' => out.push('\u{8}'),
                    b'f' => out.push('\u{c}'),
                    b'u' => out.push(self.unicode_escape()?),
                    other => {
                        // \" \' \\ \/ and anything else: the character itself.
                        let ch_len =
                            self.text[self.i - 1..].chars().next().map_or(1, char::len_utf8);
                        out.push_str(&self.text[self.i - 1..self.i - 1 + ch_len]);
                        self.i += ch_len - 1;
                        let _ = other;
                    }
                }
                start = self.i;
            } else {
                self.i += 1;
            }
        }
        Err("unterminated string".into())
    }

    /// The character of a `\\uXXXX` escape whose `XXXX` starts at the cursor; a high surrogate
    /// followed by a `\\u` low surrogate is one character (as in JSON), a lone surrogate
    /// U+FFFD.
    fn unicode_escape(&mut self) -> Result<char, String> {
        let high = self.hex4()?;
        if (0xD800..0xDC00).contains(&high)
            && self.s.get(self.i..self.i + 2) == Some(b"\\u".as_slice())
        {
            let save = self.i;
            self.i += 2;
            let low = self.hex4()?;
            if (0xDC00..0xE000).contains(&low) {
                let code = 0x10000 + ((high - 0xD800) << 10) + (low - 0xDC00);
                return Ok(char::from_u32(code).unwrap_or('\u{fffd}'));
            }
            self.i = save;
        }
        Ok(char::from_u32(high).unwrap_or('\u{fffd}'))
    }

    /// Four hex digits at the cursor (nothing else, not even a sign).
    fn hex4(&mut self) -> Result<u32, String> {
        let hex = self.s.get(self.i..self.i + 4).ok_or("short \\u escape")?;
        if !hex.iter().all(u8::is_ascii_hexdigit) {
            return Err("bad \\u escape".into());
        }
        self.i += 4;
        // Four hex digits always fit.
        Ok(hex.iter().fold(0, |code, &d| code * 16 + (d as char).to_digit(16).unwrap_or(0)))
    }

    fn number(&mut self) -> Result<Value, String> {
        let start = self.i;
        while self
            .peek()
            .is_some_and(|c| c.is_ascii_digit() || matches!(c, b'-' | b'+' | b'.' | b'e' | b'E'))
        {
            self.i += 1;
        }
        let text = self.text[start..self.i].trim_start_matches('+');
        // As serde_json: a non-negative integer is unsigned, a negative one signed, `-0` (no
        // signed zero among integers) and anything out of their ranges a float.
        if let Ok(n) = text.parse::<u64>() {
            return Ok(Value::Number(n.into()));
        }
        if let Ok(n) = text.parse::<i64>() {
            if n == 0 {
                return Ok(Number::from_f64(-0.0).map_or(Value::Number(0.into()), Value::Number));
            }
            return Ok(Value::Number(n.into()));
        }
        text.parse::<f64>()
            .ok()
            .and_then(Number::from_f64)
            .map(Value::Number)
            .ok_or_else(|| format!("bad number {text:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::parse;
    use serde_json::json;

    #[test]
    fn json_and_python_literals() {
        assert_eq!(parse(r#"{"a": 1, "b": [true, null]}"#), Ok(json!({"a": 1, "b": [true, null]})));
        assert_eq!(
            parse("{'Flag': True, 'Subtask': 'go to the door', 'x': None,}"),
            Ok(json!({"Flag": true, "Subtask": "go to the door", "x": null}))
        );
        assert_eq!(
            parse("{'why': 'it's a bed, don't go'}"),
            Ok(json!({"why": "it's a bed, don't go"}))
        );
        assert_eq!(parse("{action: 3, 'v': -2.5e1}"), Ok(json!({"action": 3, "v": -25.0})));
        assert_eq!(parse(r#"{"s": "a\"b\\n\u00e9"}"#), Ok(json!({"s": "a\"b\\né"})));
        assert_eq!(parse("{'t': (1, 2)}"), Ok(json!({"t": [1, 2]})));
        assert!(parse("{'a': 1").is_err());
        assert!(parse("{'a': maybe}").is_err());
        assert!(parse("{} trailing").is_err());
    }

    #[test]
    fn valid_json_reads_as_serde_json_reads_it() {
        for text in [
            r#""\ud83d\ude00 and \u00e9""#,
            r#""\ud83d alone""#,
            "18446744073709551615",
            "-9223372036854775808",
            "-0",
            "-0.0",
            "1e-7",
            "123456789012345678901234567890",
            "[0.1, 2.5e10, -3]",
        ] {
            let ours = parse(text);
            if let Ok(theirs) = serde_json::from_str::<serde_json::Value>(text) {
                assert_eq!(ours, Ok(theirs), "{text}");
            }
        }
        assert_eq!(parse(r#""\ud83d\ude00""#), Ok(json!("😀")));
    }

    #[test]
    fn nesting_is_bounded_at_serde_jsons_depth() {
        let nested = |n: usize| format!("{}{}", "[".repeat(n), "]".repeat(n));
        // serde_json takes 127 levels and refuses 128; this parser takes one more.
        let serde_deepest = nested(super::MAX_DEPTH as usize - 1);
        assert!(serde_json::from_str::<serde_json::Value>(&serde_deepest).is_ok());
        assert!(parse(&serde_deepest).is_ok());
        assert!(serde_json::from_str::<serde_json::Value>(&nested(128)).is_err());
        assert!(parse(&nested(super::MAX_DEPTH as usize)).is_ok());
        let err = parse(&nested(super::MAX_DEPTH as usize + 1)).unwrap_err();
        assert!(err.contains("nested deeper"), "{err}");
        // Far deeper than any stack would take if it recursed without a bound.
        assert!(parse(&"{'a': [".repeat(1_000_000)).is_err());
    }
}
