//! Long strings lifted out of a JSON body before it is parsed.
//!
//! A JSON step body is almost all base64 (10–20 MB). `serde_json` checks every byte of every
//! string for quotes, escapes and control characters eight bytes at a time, which took 7–12 ms
//! of a 20 MB step on one core, before any image could be decoded. Here one `memchr2` pass
//! finds the strings and each long one without escapes is replaced by a short placeholder
//! naming its range; `serde_json` then parses a skeleton of a few kilobytes, and the decoder
//! reads the lifted strings straight from the body (base64 decoding checks their bytes: only
//! the base64 alphabet passes). Anything unusual (escapes in a long string, a body that is not
//! well-formed) is left to `serde_json`, and a body that does not parse is parsed again as sent
//! so that the error is exactly `serde_json`'s.

use std::borrow::Cow;
use std::ops::Range;
use std::sync::OnceLock;

/// Strings of at least this many bytes are lifted.
const LONG_BYTES: usize = 4096;

/// The marker that starts every placeholder: a NUL character (a JSON body can hold one only
/// escaped, as `\u0000`) and a number drawn once per process, so that no request can write a
/// placeholder of its own.
fn marker() -> &'static str {
    static MARKER: OnceLock<String> = OnceLock::new();
    MARKER.get_or_init(|| {
        use std::hash::{BuildHasher, Hasher};
        let mut hasher = std::collections::hash_map::RandomState::new().build_hasher();
        hasher.write_u64(u64::from(std::process::id()));
        format!("\0lifted-{:016x}-", hasher.finish())
    })
}

/// A JSON body with its long strings lifted out.
#[derive(Debug)]
pub(super) struct Lifted<'b> {
    /// The JSON to parse: the body itself when nothing was lifted.
    json: Cow<'b, [u8]>,
    /// The body.
    body: &'b [u8],
    /// The lifted strings' ranges of `body` (their content, without the quotes).
    strings: Vec<Range<usize>>,
}

impl<'b> Lifted<'b> {
    /// The JSON to parse.
    pub(super) fn json(&self) -> &[u8] {
        &self.json
    }

    /// Whether any string was lifted.
    pub(super) fn lifted_any(&self) -> bool {
        !self.strings.is_empty()
    }

    /// The content of the string a placeholder stands for; `None` when `text` is no
    /// placeholder of this body.
    pub(super) fn resolve(&self, text: &str) -> Option<&'b [u8]> {
        let index: usize = text.strip_prefix(marker())?.parse().ok()?;
        let range = self.strings.get(index)?;
        self.body.get(range.clone())
    }
}

/// Whether the string closed at `close` is an object key (a colon follows it): keys stay, so
/// that the parsed skeleton has the body's keys.
fn is_key(body: &[u8], close: usize) -> bool {
    body.get(close + 1..)
        .and_then(|rest| rest.iter().find(|b| !matches!(b, b' ' | b'\t' | b'\n' | b'\r')))
        == Some(&b':')
}

/// Whether a string's content (between its quotes, no backslash) is what `serde_json` would read
/// as it is: printable ASCII (no control character, which JSON forbids unescaped, and nothing
/// that could be invalid UTF-8). Only such strings are lifted, so that a lifted body parses to
/// exactly the value and the errors of the body as sent; base64 is always such a string.
fn verbatim(content: &[u8]) -> bool {
    // Branch-free over each chunk so that it vectorises; a string that fails is rare.
    content
        .chunks(256)
        .all(|chunk| chunk.iter().fold(true, |ok, &b| ok & (b.wrapping_sub(0x20) < 0x60)))
}

/// `body` with every string of at least [`LONG_BYTES`] bytes of printable ASCII without a
/// backslash, other than object keys, replaced by a placeholder (a JSON string that
/// deserialises to the marker and the string's index).
pub(super) fn lift(body: &[u8]) -> Lifted<'_> {
    let mut strings = Vec::new();
    let mut json = Vec::new();
    let mut copied = 0;
    let mut at = 0;
    // Outside strings a well-formed body has no backslash: the next quote opens a string.
    while let Some(open) = memchr::memchr(b'"', &body[at..]).map(|i| at + i) {
        let start = open + 1;
        let mut escaped = false;
        let mut scan = start;
        let close = loop {
            match memchr::memchr2(b'"', b'\\', body.get(scan..).unwrap_or_default()) {
                Some(i) if body[scan + i] == b'\\' => {
                    escaped = true;
                    scan += i + 2;
                }
                Some(i) => break Some(scan + i),
                None => break None,
            }
        };
        // An unterminated string: the rest is left to serde_json, which reports it.
        let Some(close) = close else { break };
        if !escaped
            && close - start >= LONG_BYTES
            && !is_key(body, close)
            && verbatim(&body[start..close])
        {
            json.extend_from_slice(&body[copied..start]);
            // The marker's NUL, escaped as JSON requires, then the rest of the marker and the
            // index; the closing quote is copied with what follows.
            json.extend_from_slice(b"\\u0000");
            json.extend_from_slice(&marker().as_bytes()[1..]);
            json.extend_from_slice(strings.len().to_string().as_bytes());
            strings.push(start..close);
            copied = close;
        }
        at = close + 1;
    }
    if strings.is_empty() {
        return Lifted { json: Cow::Borrowed(body), body, strings };
    }
    json.extend_from_slice(&body[copied..]);
    Lifted { json: Cow::Owned(json), body, strings }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_strings_become_placeholders_that_resolve_to_them() {
        let long = "QUJD".repeat(2000);
        let escaped_long = format!("{}\\n", "x".repeat(5000));
        let body = format!(
            r#"{{"a": "short \"q\"", "b": "{long}", "c": [1, "{escaped_long}", {{"d": "{long}x"}}]}}"#
        );
        let lifted = lift(body.as_bytes());
        assert!(lifted.lifted_any());
        assert!(lifted.json().len() < 6000, "the escaped long string stays, the others go");
        let value: serde_json::Value = serde_json::from_slice(lifted.json()).unwrap();
        assert_eq!(value["a"], "short \"q\"");
        let b = value["b"].as_str().unwrap();
        assert_eq!(lifted.resolve(b), Some(long.as_bytes()));
        let d = value["c"][2]["d"].as_str().unwrap();
        assert_eq!(lifted.resolve(d), Some(format!("{long}x").as_bytes()));
        assert_eq!(value["c"][1].as_str().unwrap(), format!("{}\n", "x".repeat(5000)));
        // Not placeholders: other strings, a made-up index, a marker from another process.
        assert_eq!(lifted.resolve("short"), None);
        assert_eq!(lifted.resolve(&format!("{}9", marker())), None);
        assert_eq!(lifted.resolve("\0lifted-0000000000000000-0"), None);
    }

    #[test]
    fn keys_and_strings_json_would_refuse_as_they_are_stay() {
        let long = "K".repeat(LONG_BYTES);
        let control = format!("{}\u{1}", "x".repeat(LONG_BYTES));
        let non_ascii = format!("{}é", "x".repeat(LONG_BYTES));
        for body in [
            format!(r#"{{"{long}" : 1}}"#),
            format!(r#"["{control}"]"#),
            format!(r#"["{non_ascii}"]"#),
        ] {
            let lifted = lift(body.as_bytes());
            assert!(!lifted.lifted_any(), "{:?}", &body[..20]);
        }
        // A long value after a long key is lifted; the key is not.
        let body = format!(r#"{{"{long}": "{long}"}}"#);
        let lifted = lift(body.as_bytes());
        assert_eq!(lifted.strings.len(), 1);
        assert!(lifted.json().starts_with(format!("{{\"{long}\": ").as_bytes()));
    }

    #[test]
    fn small_and_malformed_bodies_are_left_as_they_are() {
        for body in [&br#"{"a": "b"}"#[..], b"", b"\"", br#"{"a": "unterminated"#, b"\\\\\""] {
            let lifted = lift(body);
            assert!(!lifted.lifted_any());
            assert_eq!(lifted.json(), body);
        }
        // A long unterminated string after a lifted one: lifted up to there, the rest kept.
        let long = "A".repeat(LONG_BYTES);
        let body = format!(r#"["{long}", "{long}"#);
        let lifted = lift(body.as_bytes());
        assert_eq!(lifted.strings.len(), 1);
        assert!(lifted.json().ends_with(format!(", \"{long}").as_bytes()));
    }
}
