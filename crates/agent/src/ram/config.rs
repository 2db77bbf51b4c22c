//! [`RamConfig`]: where the RAM tagging service is and how to talk to it.

use serde::{Deserialize, Serialize};

use crate::error::AgentError;
use crate::http::{HttpPolicy, ImageFormat};
use crate::openai::{check_image, check_url};

/// The most tags per view [`RamConfig::max_tags_per_view`] may ask for (RAM's vocabulary has
/// a few thousand words).
const MAX_TAGS_PER_VIEW: usize = 10_000;

/// The RAM tagging client's settings. Every field has a default; unknown fields are refused.
/// The contract (`POST {url}/tag`) is in `docs/backends.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RamConfig {
    /// Base URL of the service; requests go to `{url}/tag`. Default `http://localhost:8001`.
    pub url: String,
    /// Sent as `threshold` (one score threshold for every class); `None`: the server's default
    /// (RAM's per-class thresholds). Default `None`.
    pub threshold: Option<f64>,
    /// Replace RAM's words by the dataset categories' names in 𝒮ₜ (couch → sofa, television →
    /// tv screen; see [`super::RAM_SYNONYMS`]). Default false: the paper puts RAM's labels into
    /// 𝒮ₜ as RAM returns them (`docs/paper-fidelity.md`).
    pub map_to_categories: bool,
    /// Keep at most this many tags per view, in the server's order (0: all; at most 10000).
    /// Default 0.
    pub max_tags_per_view: usize,
    /// Environment variable with a bearer token for the service; empty (the default) or unset
    /// sends none.
    pub api_key_env: String,
    /// Image encoding. Default `jpeg`.
    pub image_format: ImageFormat,
    /// JPEG quality, 1..=100. Default 90 (from 90 up the chroma is kept at full resolution,
    /// 4:4:4; below, subsampled 4:2:0; `docs/backends.md`).
    pub jpeg_quality: u8,
    /// Views with a longer side are downscaled to it (0: never). Default 640 (RAM resizes to
    /// 384×384 anyway).
    pub max_image_side_px: u32,
    /// Timeouts, retries, concurrency (the six views of a step count as six requests). Default
    /// as [`HttpPolicy::default`] with a 30 s request timeout.
    pub http: HttpPolicy,
}

impl Default for RamConfig {
    fn default() -> Self {
        Self {
            url: "http://localhost:8001".into(),
            threshold: None,
            map_to_categories: false,
            max_tags_per_view: 0,
            api_key_env: String::new(),
            image_format: ImageFormat::Jpeg,
            jpeg_quality: 90,
            max_image_side_px: 640,
            http: HttpPolicy { request_timeout_secs: 30.0, ..HttpPolicy::default() },
        }
    }
}

impl RamConfig {
    /// `{url}/tag` by the join rule of `docs/backends.md` (as
    /// [`crate::OpenAiConfig::chat_completions_url`]: `http://h:8001/?k=1` →
    /// `http://h:8001/tag?k=1`).
    ///
    /// # Errors
    /// [`AgentError::Config`] naming `url` when it is not an http(s) URL with a host.
    pub fn tag_url(&self) -> Result<String, AgentError> {
        crate::http::endpoint(&self.url, "tag").map(String::from).map_err(|reason| {
            AgentError::Config {
                field: "url",
                expected: "an http:// or https:// URL with a host",
                value: format!("{:?} ({reason})", crate::http::redact_url(&self.url)),
            }
        })
    }

    /// Checks every field; the error names it.
    ///
    /// # Errors
    /// [`AgentError::Config`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), AgentError> {
        check_url("url", &self.url)?;
        if let Some(t) = self.threshold
            && !(t.is_finite() && (0.0..=1.0).contains(&t))
        {
            return Err(AgentError::Config {
                field: "threshold",
                expected: "a score in 0..=1",
                value: t.to_string(),
            });
        }
        if self.max_tags_per_view > MAX_TAGS_PER_VIEW {
            return Err(AgentError::Config {
                field: "max_tags_per_view",
                expected: "0 (all) to 10000 tags",
                value: self.max_tags_per_view.to_string(),
            });
        }
        check_image(
            "jpeg_quality",
            self.jpeg_quality,
            "max_image_side_px",
            self.max_image_side_px,
        )?;
        self.http.validate()
    }
}
