//! [`ApiKey`]: a bearer token that never appears in Debug output, errors or files.

use reqwest::header::HeaderValue;

/// An API key, sent as `Authorization: Bearer <key>`.
///
/// It has no `Display` and no `Serialize`; `Debug` prints `ApiKey(<redacted>)`. Configs hold
/// the name of the environment variable, never the key ([`ApiKey::from_env`]).
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKey(String);

impl ApiKey {
    /// A key, `None` when `key` is empty or blank.
    pub fn new(key: impl Into<String>) -> Option<Self> {
        let key = key.into().trim().to_owned();
        (!key.is_empty()).then_some(Self(key))
    }

    /// The key in environment variable `name`, `None` when `name` is empty or the variable is
    /// unset, empty or not Unicode.
    pub fn from_env(name: &str) -> Option<Self> {
        if name.is_empty() {
            return None;
        }
        std::env::var(name).ok().and_then(Self::new)
    }

    /// The `Authorization` header value, marked sensitive (hyper never logs it).
    pub(crate) fn header_value(&self) -> Option<HeaderValue> {
        let mut value = HeaderValue::from_str(&format!("Bearer {}", self.0)).ok()?;
        value.set_sensitive(true);
        Some(value)
    }

    /// `text` with every occurrence of the key replaced by `<redacted>` (servers may echo it).
    pub(crate) fn redact(&self, text: &str) -> String {
        text.replace(&self.0, "<redacted>")
    }
}

impl std::fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ApiKey(<redacted>)")
    }
}

#[cfg(test)]
mod tests {
    use super::ApiKey;

    #[test]
    fn the_key_never_prints() {
        let key = ApiKey::new("sk-very-secret").unwrap_or_else(|| unreachable!());
        assert_eq!(format!("{key:?}"), "ApiKey(<redacted>)");
        assert_eq!(key.redact("bad key sk-very-secret given"), "bad key <redacted> given");
        assert!(key.header_value().is_some_and(|v| v.is_sensitive()));
        assert!(ApiKey::new("  ").is_none());
        assert!(ApiKey::from_env("").is_none());
    }
}
