//! Base URLs parsed and joined with the `url` crate (WHATWG rules), and shown without
//! credentials.
//!
//! The join rule ([`endpoint`]): the endpoint's segments are appended to the base URL's path,
//! a trailing slash of the base ignored; the base's query string is kept; its fragment is
//! dropped. `http://h/v1` and `http://h/v1/` → `http://h/v1/chat/completions`;
//! `http://h/v1/?x=1` → `http://h/v1/chat/completions?x=1`; `http://h/proxy/v1#f` →
//! `http://h/proxy/v1/chat/completions`. Credentials (`http://user:pass@h/v1`) stay in the
//! request URL, from which the HTTP client sends them as Basic authentication; they are never
//! shown ([`redact_url`]).

use url::Url;

/// `base` parsed as an http(s) URL with a host, or why not (the message never quotes the
/// URL: it may hold credentials).
pub(crate) fn parse_base(base: &str) -> Result<Url, String> {
    let base = base.trim();
    // WHATWG parsing reads `http:///v1` as the host `v1`: a missing host is refused first.
    if base.split_once("://").is_none_or(|(_, rest)| rest.is_empty() || rest.starts_with('/')) {
        return Err("the URL has no host".into());
    }
    let url = Url::parse(base).map_err(|e| format!("not a URL ({e})"))?;
    if !matches!(url.scheme(), "http" | "https") {
        return Err(format!("the scheme {:?} is not http or https", url.scheme()));
    }
    if url.host_str().is_none_or(str::is_empty) {
        return Err("the URL has no host".into());
    }
    Ok(url)
}

/// `base` (an http(s) URL) with the `/`-separated `endpoint` appended to its path, by the
/// rule in this module's header.
///
/// # Errors
/// What is wrong with `base` ([`parse_base`]).
pub(crate) fn endpoint(base: &str, endpoint: &str) -> Result<Url, String> {
    let mut url = parse_base(base)?;
    url.set_fragment(None);
    {
        // An http(s) URL always has a path that can take segments.
        let mut segments =
            url.path_segments_mut().map_err(|()| "the URL cannot take a path".to_owned())?;
        segments.pop_if_empty();
        segments.extend(endpoint.split('/').filter(|s| !s.is_empty()));
    }
    Ok(url)
}

/// Whether `url` carries a user name or a password.
pub(crate) fn has_credentials(url: &Url) -> bool {
    !url.username().is_empty() || url.password().is_some()
}

/// `url` without userinfo (`user:password@`), without its query string and without its
/// fragment, for logs, errors and result files: `https://user:key@host/v1?key=k` →
/// `https://host/v1`. A text that is not a URL is cut at its first `?` or `#` and loses
/// everything up to the last `@` of its authority.
pub fn redact_url(url: &str) -> String {
    let trimmed = url.trim();
    if let Ok(mut parsed) = Url::parse(trimmed)
        && parsed.has_host()
    {
        // Both only fail for URLs without a host, excluded above.
        let _ = parsed.set_username("");
        let _ = parsed.set_password(None);
        parsed.set_query(None);
        parsed.set_fragment(None);
        let mut shown = String::from(parsed.as_str());
        // The parser writes an empty path as `/`; shown as given, `http://h:1` stays as it was
        // (configurations are compared as text on resume).
        let given = trimmed.split(['?', '#']).next().unwrap_or_default();
        if parsed.path() == "/" && !given.ends_with('/') {
            shown.pop();
        }
        return shown;
    }
    let url = trimmed.split(['?', '#']).next().unwrap_or_default();
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_owned();
    };
    let (authority, path) = rest.find('/').map_or((rest, ""), |i| rest.split_at(i));
    let host = authority.rsplit_once('@').map_or(authority, |(_, host)| host);
    format!("{scheme}://{host}{path}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joined(base: &str) -> String {
        endpoint(base, "chat/completions").map_or_else(|e| e, String::from)
    }

    #[test]
    fn credentials_and_queries_are_removed() {
        assert_eq!(redact_url("https://u:secret@example.com/v1?key=k"), "https://example.com/v1");
        assert_eq!(redact_url("http://127.0.0.1:8000/v1"), "http://127.0.0.1:8000/v1");
        assert_eq!(redact_url("http://a@b@host:1"), "http://host:1");
        assert_eq!(redact_url("http://host:1/"), "http://host:1/");
        assert_eq!(redact_url("http://u:p@host/v1/#frag"), "http://host/v1/");
        assert_eq!(redact_url("not a url"), "not a url");
        assert_eq!(redact_url("http://u:p@[::1/x?k=1"), "http://[::1/x");
    }

    #[test]
    fn endpoints_join_by_the_documented_rule() {
        assert_eq!(joined("http://h/v1"), "http://h/v1/chat/completions");
        assert_eq!(joined("http://h/v1/"), "http://h/v1/chat/completions");
        assert_eq!(joined("http://h/v1/?x=1"), "http://h/v1/chat/completions?x=1");
        assert_eq!(joined("http://h/v1?x=1&y=2"), "http://h/v1/chat/completions?x=1&y=2");
        assert_eq!(joined("http://h/proxy/v1#f"), "http://h/proxy/v1/chat/completions");
        assert_eq!(joined("http://h"), "http://h/chat/completions");
        assert_eq!(joined("http://h:8000/"), "http://h:8000/chat/completions");
        assert_eq!(joined("https://u:p@h/v1"), "https://u:p@h/v1/chat/completions");
        assert_eq!(
            endpoint("http://h:8001/", "tag").map(String::from),
            Ok("http://h:8001/tag".to_owned())
        );
    }

    #[test]
    fn bases_must_be_http_with_a_host() {
        for bad in ["ftp://h/v1", "localhost:8000", "http://", "http:///v1", "", "file:///tmp"] {
            assert!(parse_base(bad).is_err(), "{bad}");
        }
        let url = parse_base("http://user:pw@h/v1").unwrap_or_else(|e| panic!("{e}"));
        assert!(has_credentials(&url));
        assert!(!has_credentials(&parse_base("http://h/v1").unwrap_or_else(|e| panic!("{e}"))));
    }
}
