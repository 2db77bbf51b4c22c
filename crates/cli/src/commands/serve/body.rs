//! Reading request bodies into reused buffers, and `multipart/form-data` parsed in place.
//!
//! A step body is 10–20 MB. Collecting it the usual way (hyper's read buffer split into
//! chunks that stay alive until the whole body is in, then one more contiguous copy; multer
//! copying every part again) made hyper allocate a fresh read buffer for almost every socket
//! read, and the kernel zeroed those fresh pages: `perf` put 29% of the service's CPU time in
//! `clear_page_erms` under 64 concurrent episodes. Here each chunk is copied once into a buffer
//! that earlier requests have already faulted in, and dropped at once so that hyper reuses its
//! read buffer; multipart parts are ranges of that one buffer.

use std::collections::HashMap;
use std::ops::{Deref, Range};
use std::sync::Arc;
use std::time::Duration;

use axum::body::Body;
use axum::http::StatusCode;
use http_body_util::BodyExt;

use super::budget::{BodyBudget, BodyHold};
use super::error::ApiError;
use super::pool::Pools;

/// A body's bytes in a buffer that goes back to the pools when dropped.
#[derive(Debug)]
pub(super) struct PooledBuffer {
    bytes: Vec<u8>,
    pools: Arc<Pools>,
    /// The body budget this body holds until the buffer is dropped.
    hold: BodyHold,
}

impl Deref for PooledBuffer {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        &self.bytes
    }
}

impl Drop for PooledBuffer {
    fn drop(&mut self) {
        self.pools.bytes.give(std::mem::take(&mut self.bytes));
    }
}

fn too_large() -> ApiError {
    ApiError::new(
        StatusCode::PAYLOAD_TOO_LARGE,
        "body_too_large",
        "the request body exceeds the service's --max-body-mib",
    )
}

/// How a body is read: its size limit and how long it may take to arrive.
#[derive(Debug, Clone, Copy)]
pub(super) struct BodyLimits {
    /// Largest body, bytes.
    pub max_bytes: usize,
    /// The whole body must arrive within this (`--body-timeout-s`).
    pub timeout: Duration,
}

/// Reads `body` (announced as `content_length` bytes, when the request says) into a buffer from
/// `pools`; a body over the limit is refused (413) before any of it is read when its length
/// is announced, else as soon as it passes the limit; a body that has not arrived whole within
/// the timeout is refused (408), however slowly it was trickling in. The body holds its size of
/// `budget` until the buffer is dropped: all of an announced length before reading, else
/// growing (doubling) as the bytes arrive.
///
/// # Errors
/// 413 `body_too_large`; 408 `body_timeout`; 429 `body_budget_exhausted`; 400
/// `unreadable_body` when the connection fails mid-body.
pub(super) async fn read(
    body: Body,
    content_length: Option<u64>,
    limits: BodyLimits,
    pools: &Arc<Pools>,
    budget: &Arc<BodyBudget>,
) -> Result<PooledBuffer, ApiError> {
    let deadline = tokio::time::Instant::now() + limits.timeout;
    let limit = limits.max_bytes;
    let announced = match content_length {
        Some(n) => Some(usize::try_from(n).ok().filter(|&n| n <= limit).ok_or_else(too_large)?),
        None => None,
    };
    let mut hold = budget.hold();
    hold.grow(announced.unwrap_or(0))?;
    let mut buffer = PooledBuffer {
        bytes: pools.bytes.take(announced.unwrap_or(0)),
        pools: Arc::clone(pools),
        hold,
    };
    let mut body = body;
    let timed_out = || {
        ApiError::new(
            StatusCode::REQUEST_TIMEOUT,
            "body_timeout",
            format!(
                "the request body did not arrive within the service's --body-timeout-s ({} s)",
                limits.timeout.as_secs_f64()
            ),
        )
    };
    while let Some(frame) =
        tokio::time::timeout_at(deadline, body.frame()).await.map_err(|_| timed_out())?
    {
        let frame = frame.map_err(|e| {
            ApiError::new(
                StatusCode::BAD_REQUEST,
                "unreadable_body",
                format!("the request body could not be read: {e}"),
            )
        })?;
        // Trailers carry nothing a step needs.
        let Ok(chunk) = frame.into_data() else { continue };
        let needed = buffer.bytes.len().saturating_add(chunk.len());
        if needed > limit {
            return Err(too_large());
        }
        if needed > buffer.hold.bytes() {
            let held = buffer.hold.bytes();
            let target = needed.max(held.saturating_mul(2)).min(limit);
            buffer.hold.grow(target - held)?;
        }
        buffer.bytes.extend_from_slice(&chunk);
        // `chunk` is dropped here, before the next read: hyper's read buffer is then not shared
        // and is reused in place instead of reallocated.
    }
    Ok(buffer)
}

/// The boundary of a `multipart/form-data` content type.
///
/// # Errors
/// 400 `invalid_multipart` without a usable `boundary` parameter.
pub(super) fn boundary(content_type: &str) -> Result<String, ApiError> {
    let invalid = |why: &str| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            "invalid_multipart",
            format!("Content-Type {content_type:?}: {why}"),
        )
    };
    let mut params = content_type.split(';');
    let kind = params.next().unwrap_or_default().trim();
    if !kind.eq_ignore_ascii_case("multipart/form-data") {
        return Err(invalid("expected multipart/form-data"));
    }
    let value = params
        .filter_map(|p| p.split_once('='))
        .find(|(k, _)| k.trim().eq_ignore_ascii_case("boundary"))
        .map(|(_, v)| v.trim())
        .ok_or_else(|| invalid("no boundary parameter"))?;
    let value = value
        .strip_prefix('"')
        .map_or(Some(value), |v| v.strip_suffix('"'))
        .ok_or_else(|| invalid("the boundary's quotes are not closed"))?;
    // RFC 2046 §5.1.1: 1 to 70 characters, not ending in a space.
    if value.is_empty() || value.len() > 70 || value.ends_with(' ') {
        return Err(invalid("the boundary must be 1 to 70 characters, not ending in a space"));
    }
    Ok(value.to_owned())
}

/// The parts of a `multipart/form-data` body: each part's name and the range of `body` that
/// holds its content.
#[derive(Debug, Default, PartialEq, Eq)]
pub(super) struct Form {
    /// Part name → content range.
    pub parts: HashMap<String, Range<usize>>,
}

/// At most this many parts in one body (a step has one JSON part and up to 18 arrays).
const MAX_PARTS: usize = 256;

/// The longest part name, bytes.
pub(super) const MAX_PART_NAME_BYTES: usize = 256;

/// Parses a `multipart/form-data` body (RFC 7578 over RFC 2046: a preamble, then parts between
/// `--boundary` lines each with a `Content-Disposition: form-data; name="…"` header, closed by
/// `--boundary--`; an epilogue is ignored). Part contents are not copied.
///
/// # Errors
/// 400 `invalid_multipart` naming what is wrong (and the part, when there is one).
pub(super) fn parse_form(body: &[u8], boundary: &str) -> Result<Form, ApiError> {
    let invalid = |why: String| ApiError::new(StatusCode::BAD_REQUEST, "invalid_multipart", why);
    let delimiter = format!("--{boundary}");
    let delimiter = delimiter.as_bytes();
    // A part's content ends at CRLF + delimiter. The delimiter is searched without the CRLF:
    // memchr's prefilter keys on the needle's rarest bytes, and CR and LF, rare in text, are
    // common in binary parts (searching for CRLF + delimiter ran at half the speed over
    // float32 depth).
    let finder = memchr::memmem::Finder::new(delimiter);
    let next_line = |from: usize| {
        let mut at = from;
        loop {
            let hit = at + finder.find(body.get(at..)?)?;
            if hit >= from + 2 && &body[hit - 2..hit] == b"\r\n" {
                return Some(hit - 2);
            }
            at = hit + 1;
        }
    };
    let line = 2 + delimiter.len();
    let mut pos = if body.starts_with(delimiter) {
        delimiter.len()
    } else {
        next_line(0).map(|i| i + line).ok_or_else(|| {
            invalid(format!("the body has no boundary line --{boundary} (the Content-Type's)"))
        })?
    };
    let mut form = Form::default();
    loop {
        let rest = &body[pos..];
        if rest.starts_with(b"--") {
            return Ok(form);
        }
        // Transport padding (spaces, tabs) may follow a boundary before its CRLF.
        let padding = rest.iter().take_while(|&&b| b == b' ' || b == b'\t').count();
        if !rest[padding..].starts_with(b"\r\n") {
            return Err(invalid(if rest.is_empty() {
                format!("the body ends without the closing boundary --{boundary}--")
            } else {
                "a boundary line is not followed by CRLF".to_owned()
            }));
        }
        pos += padding + 2;
        if form.parts.len() == MAX_PARTS {
            return Err(invalid(format!("more than {MAX_PARTS} parts")));
        }
        let mut headers = [httparse::EMPTY_HEADER; 16];
        let (consumed, headers) = match httparse::parse_headers(&body[pos..], &mut headers) {
            Ok(httparse::Status::Complete((n, headers))) => (n, headers),
            Ok(httparse::Status::Partial) => {
                return Err(invalid(format!(
                    "part {} of the body ends inside its headers",
                    form.parts.len() + 1
                )));
            }
            Err(e) => {
                return Err(invalid(format!(
                    "part {} has malformed headers ({e})",
                    form.parts.len() + 1
                )));
            }
        };
        let name = headers
            .iter()
            .find(|h| h.name.eq_ignore_ascii_case("content-disposition"))
            .and_then(|h| std::str::from_utf8(h.value).ok())
            .and_then(disposition_name)
            .ok_or_else(|| {
                invalid(format!(
                    "part {} has no `Content-Disposition: form-data; name=\"…\"` header",
                    form.parts.len() + 1
                ))
            })?;
        if name.len() > MAX_PART_NAME_BYTES {
            return Err(invalid(format!(
                "part {} has a name of {} bytes; at most {MAX_PART_NAME_BYTES}",
                form.parts.len() + 1,
                name.len()
            )));
        }
        let start = pos + consumed;
        let end = next_line(start).ok_or_else(|| {
            invalid(format!("the body ends inside part {name:?} (no boundary after it)"))
        })?;
        pos = end + line;
        if form.parts.insert(name.clone(), start..end).is_some() {
            return Err(ApiError::field(name, "two multipart parts have this name"));
        }
    }
}

/// The `name` parameter of a `form-data` Content-Disposition value (a token or a quoted string
/// with backslash escapes).
fn disposition_name(value: &str) -> Option<String> {
    let (kind, mut params) = value.split_once(';').unwrap_or((value, ""));
    if !kind.trim().eq_ignore_ascii_case("form-data") {
        return None;
    }
    loop {
        params = params.trim_start_matches([' ', '\t', ';']);
        if params.is_empty() {
            return None;
        }
        let (key, rest) = params.split_once('=')?;
        let key = key.trim();
        let rest = rest.trim_start();
        let (param, after) = if let Some(quoted) = rest.strip_prefix('"') {
            let mut out = String::new();
            let mut chars = quoted.char_indices();
            let mut close = None;
            while let Some((i, c)) = chars.next() {
                match c {
                    '\\' => out.push(chars.next()?.1),
                    '"' => {
                        close = Some(i);
                        break;
                    }
                    c => out.push(c),
                }
            }
            (out, &quoted[close? + 1..])
        } else {
            let end = rest.find(';').unwrap_or(rest.len());
            (rest[..end].trim().to_owned(), &rest[end..])
        };
        if key.eq_ignore_ascii_case("name") {
            return Some(param);
        }
        params = after;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(name: &str, content: &[u8]) -> Vec<u8> {
        let mut out = format!("--XyZ\r\nContent-Disposition: form-data; name=\"{name}\"\r\n\r\n")
            .into_bytes();
        out.extend_from_slice(content);
        out.extend_from_slice(b"\r\n");
        out
    }

    fn named<'a>(form: &Form, body: &'a [u8], name: &str) -> &'a [u8] {
        &body[form.parts[name].clone()]
    }

    #[test]
    fn parts_are_ranges_of_the_body() {
        // Binary content with CR, LF, a near-boundary and the delimiter not at a line start.
        let content: Vec<u8> = b"a\r\n--XyQ\r\n--Xy\0\xffb--XyZ\r\n\n--XyZ".to_vec();
        let mut body = b"preamble to ignore\r\n".to_vec();
        body.extend(part("request", br#"{"a": 1}"#));
        body.extend(part("rgb_30", &content));
        body.extend(part("empty", b""));
        body.extend_from_slice(b"--XyZ--\r\nepilogue");
        let form = parse_form(&body, "XyZ").unwrap();
        assert_eq!(form.parts.len(), 3);
        assert_eq!(named(&form, &body, "request"), br#"{"a": 1}"#);
        assert_eq!(named(&form, &body, "rgb_30"), content.as_slice());
        assert_eq!(named(&form, &body, "empty"), b"");
    }

    #[test]
    fn headers_and_names_as_clients_write_them() {
        let body = b"--b\r\ncontent-disposition: FORM-DATA; filename=\"x.bin\"; name=rgb\r\n\
                     Content-Type: application/octet-stream\r\n\r\n123\r\n\
                     --b  \r\nContent-Disposition: form-data; name=\"a \\\"q\\\" b\"\r\n\r\n4\r\n--b--"
            .to_vec();
        let form = parse_form(&body, "b").unwrap();
        assert_eq!(named(&form, &body, "rgb"), b"123");
        assert_eq!(named(&form, &body, "a \"q\" b"), b"4");
    }

    #[test]
    fn malformed_bodies_say_what_is_wrong() {
        let cases: [(&[u8], &str); 7] = [
            (b"no boundary at all", "no boundary line"),
            (
                b"--XyZ\r\nContent-Disposition: form-data; name=\"a\"\r\n\r\nabc",
                "ends inside part \"a\"",
            ),
            (b"--XyZ\r\nContent-Disposition: form-data; name=\"a\"\r\n", "ends inside its headers"),
            (b"--XyZ\r\nContent-Type: text/plain\r\n\r\nabc\r\n--XyZ--", "no `Content-Disposition"),
            (
                b"--XyZ\r\nContent-Disposition: attachment; name=\"a\"\r\n\r\nabc\r\n--XyZ--",
                "no `Content-Disposition",
            ),
            (b"--XyZxx\r\n", "not followed by CRLF"),
            (b"--XyZ", "without the closing boundary"),
        ];
        for (body, expected) in cases {
            let err = parse_form(body, "XyZ").unwrap_err();
            assert_eq!(err.code, "invalid_multipart");
            assert!(
                err.message.contains(expected),
                "{:?}: {}",
                String::from_utf8_lossy(body),
                err.message
            );
        }
        let mut twice = part("a", b"1");
        twice.extend(part("a", b"2"));
        twice.extend_from_slice(b"--XyZ--");
        let err = parse_form(&twice, "XyZ").unwrap_err();
        assert_eq!(err.field.as_deref(), Some("a"));
        let mut many = Vec::new();
        for i in 0..=MAX_PARTS {
            many.extend(part(&format!("p{i}"), b""));
        }
        many.extend_from_slice(b"--XyZ--");
        let err = parse_form(&many, "XyZ").unwrap_err();
        assert!(err.message.contains("more than 256 parts"), "{}", err.message);
    }

    #[test]
    fn boundaries_from_content_types() {
        assert_eq!(boundary("multipart/form-data; boundary=abc").unwrap(), "abc");
        assert_eq!(boundary("Multipart/Form-Data;charset=x; BOUNDARY=\"a b\"").unwrap(), "a b");
        for bad in [
            "multipart/form-data",
            "multipart/mixed; boundary=a",
            "multipart/form-data; boundary=\"ab",
            "multipart/form-data; boundary=",
        ] {
            assert_eq!(boundary(bad).unwrap_err().code, "invalid_multipart", "{bad}");
        }
        let long = format!("multipart/form-data; boundary={}", "x".repeat(71));
        assert!(boundary(&long).is_err());
    }

    #[test]
    fn bodies_are_read_into_pooled_buffers_within_the_limit() {
        let pools = Pools::new(1 << 20);
        let budget = BodyBudget::new(1 << 20);
        let runtime = tokio::runtime::Builder::new_current_thread().enable_time().build().unwrap();
        let read = |body: &'static [u8], length: Option<u64>, limit: usize| {
            let limits = BodyLimits { max_bytes: limit, timeout: Duration::from_secs(5) };
            runtime.block_on(super::read(Body::from(body), length, limits, &pools, &budget))
        };
        let first = read(b"hello", Some(5), 16).unwrap();
        assert_eq!(&*first, b"hello");
        let address = first.as_ptr();
        drop(first);
        assert_eq!(pools.held_bytes(), 5, "the buffer went back to the pool");
        let second = read(b"world", None, 16).unwrap();
        assert_eq!((&*second, second.as_ptr()), (&b"world"[..], address), "and is reused");
        drop(second);
        // Announced too large: refused before reading; too large while streaming: refused too.
        assert_eq!(read(b"x", Some(17), 16).unwrap_err().code, "body_too_large");
        assert_eq!(read(b"0123456789abcdefg", None, 16).unwrap_err().code, "body_too_large");
        assert_eq!(budget.held_bytes(), 0, "refused and dropped bodies hold nothing");
    }

    #[test]
    fn bodies_in_memory_together_stay_within_the_body_budget() {
        let pools = Pools::new(0);
        let budget = BodyBudget::new(8);
        let runtime = tokio::runtime::Builder::new_current_thread().enable_time().build().unwrap();
        let limits = BodyLimits { max_bytes: 16, timeout: Duration::from_secs(5) };
        let read = |body: &'static [u8], length: Option<u64>| {
            runtime.block_on(super::read(Body::from(body), length, limits, &pools, &budget))
        };
        // Announced: held whole before reading; streamed: held as it arrives.
        let first = read(b"hello", Some(5)).unwrap();
        assert_eq!(budget.held_bytes(), 5);
        let err = read(b"world", Some(5)).unwrap_err();
        assert_eq!(
            (err.status, err.code),
            (StatusCode::TOO_MANY_REQUESTS, "body_budget_exhausted")
        );
        assert_eq!(read(b"world", None).unwrap_err().code, "body_budget_exhausted");
        assert_eq!(budget.held_bytes(), 5, "a refused body gives back what it held");
        let small = read(b"abc", None).unwrap();
        assert_eq!((&*small, budget.held_bytes()), (&b"abc"[..], 8));
        drop((first, small));
        assert_eq!(budget.held_bytes(), 0);
    }

    #[test]
    fn a_body_that_stops_arriving_is_refused_at_the_timeout() {
        let pools = Pools::new(0);
        let budget = BodyBudget::new(1 << 20);
        let runtime = tokio::runtime::Builder::new_current_thread().enable_time().build().unwrap();
        // One chunk, then nothing: the sender is kept alive, so the body never ends.
        let (mut sender, channel) =
            http_body_util::channel::Channel::<axum::body::Bytes, std::io::Error>::new(1);
        let body = Body::new(channel);
        let limits = BodyLimits { max_bytes: 1 << 20, timeout: Duration::from_millis(300) };
        let err = runtime.block_on(async {
            sender.send_data(axum::body::Bytes::from_static(b"half")).await.unwrap();
            let began = tokio::time::Instant::now();
            let err = super::read(body, Some(100), limits, &pools, &budget).await.unwrap_err();
            let waited = began.elapsed();
            assert!(waited >= limits.timeout && waited < Duration::from_secs(3), "{waited:?}");
            err
        });
        drop(sender);
        assert_eq!((err.status, err.code), (StatusCode::REQUEST_TIMEOUT, "body_timeout"));
        assert!(err.message.contains("--body-timeout-s (0.3 s)"), "{}", err.message);
    }
}
