//! URLs as they may be shown: without credentials.

/// `url` without userinfo (`user:password@`) and without its query string, for logs, errors
/// and result files: `https://user:key@host/v1?key=k` → `https://host/v1`.
pub fn redact_url(url: &str) -> String {
    let url = url.split(['?', '#']).next().unwrap_or_default();
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_owned();
    };
    let (authority, path) = rest.find('/').map_or((rest, ""), |i| rest.split_at(i));
    let host = authority.rsplit_once('@').map_or(authority, |(_, host)| host);
    format!("{scheme}://{host}{path}")
}

#[cfg(test)]
mod tests {
    use super::redact_url;

    #[test]
    fn credentials_and_queries_are_removed() {
        assert_eq!(redact_url("https://u:secret@example.com/v1?key=k"), "https://example.com/v1");
        assert_eq!(redact_url("http://127.0.0.1:8000/v1"), "http://127.0.0.1:8000/v1");
        assert_eq!(redact_url("http://a@b@host:1"), "http://host:1");
        assert_eq!(redact_url("not a url"), "not a url");
    }
}
