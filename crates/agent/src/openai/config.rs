//! [`OpenAiConfig`]: where the VLM server is and how to talk to it.

use serde::{Deserialize, Serialize};

use crate::error::AgentError;
use crate::http::{HttpPolicy, ImageFormat};

/// How the answer format is enforced (servers differ; `docs/backends.md`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StructuredOutput {
    /// `response_format: {type: "json_schema", json_schema: {name, schema, strict: true}}` with
    /// a schema per query (vLLM, SGLang, Ollama, OpenAI; the default).
    #[default]
    JsonSchema,
    /// `response_format: {type: "json_object"}` (JSON mode; the prompt describes the fields).
    JsonObject,
    /// No `response_format`: the prompt alone asks for JSON and the parser is tolerant.
    None,
}

impl StructuredOutput {
    /// The snake-case name (`"json_schema"`, `"json_object"`, `"none"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::JsonSchema => "json_schema",
            Self::JsonObject => "json_object",
            Self::None => "none",
        }
    }
}

/// Which request field carries the answer-length limit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaxTokensField {
    /// `max_tokens` (local servers; the default).
    #[default]
    MaxTokens,
    /// `max_completion_tokens` (OpenAI's current name; required by its reasoning models).
    MaxCompletionTokens,
}

impl MaxTokensField {
    /// The JSON field name.
    pub fn name(self) -> &'static str {
        match self {
            Self::MaxTokens => "max_tokens",
            Self::MaxCompletionTokens => "max_completion_tokens",
        }
    }
}

/// The OpenAI-compatible reasoner's settings. Every field has a default; unknown fields are
/// refused. It holds the *name* of the API key's environment variable, never the key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OpenAiConfig {
    /// Base URL up to `/v1`; requests go to `{base_url}/chat/completions`. Default
    /// `http://localhost:8000/v1` (vLLM and SGLang's default port is 8000 and 30000).
    pub base_url: String,
    /// Model name as the server knows it. Default `Qwen/Qwen3-VL-4B-Instruct`.
    pub model: String,
    /// Environment variable holding the API key (sent as a bearer token); empty, or a variable
    /// that is unset, sends none (local servers). Default `OPENAI_API_KEY`.
    pub api_key_env: String,
    /// Sampling temperature, 0..=2. Default 0.
    pub temperature: f64,
    /// Answer-length limit per request (tokens), 1..=10000000. Default 1024. An answer text
    /// longer than `32 × max_tokens` bytes (at least 64 KiB) is unusable.
    pub max_tokens: u32,
    /// The field that carries it. Default `max_tokens`.
    pub max_tokens_field: MaxTokensField,
    /// How the answer format is enforced. Default `json_schema`.
    pub structured_output: StructuredOutput,
    /// Image encoding of the data URLs. Default `jpeg`.
    pub image_format: ImageFormat,
    /// JPEG quality, 1..=100. Default 85. Below 90 the chroma is subsampled 4:2:0, from 90 up
    /// it is kept at full resolution (4:4:4); baseline JPEG with a restart marker per row of
    /// blocks (`docs/backends.md`).
    pub jpeg_quality: u8,
    /// Images with a longer side are downscaled to it (0: never; else 16..=65535). Default 2048 (the default
    /// panorama, 1940 px wide, is sent as drawn).
    pub max_image_side_px: u32,
    /// Ask once more, quoting the error, when an answer is invalid. Default true.
    pub reask: bool,
    /// Timeouts, retries, concurrency.
    pub http: HttpPolicy,
}

impl Default for OpenAiConfig {
    fn default() -> Self {
        Self {
            base_url: "http://localhost:8000/v1".into(),
            model: "Qwen/Qwen3-VL-4B-Instruct".into(),
            api_key_env: "OPENAI_API_KEY".into(),
            temperature: 0.0,
            max_tokens: 1024,
            max_tokens_field: MaxTokensField::MaxTokens,
            structured_output: StructuredOutput::JsonSchema,
            image_format: ImageFormat::Jpeg,
            jpeg_quality: 85,
            max_image_side_px: 2048,
            reask: true,
            http: HttpPolicy::default(),
        }
    }
}

/// `url` must be an http(s) URL with a host (the message shows it without credentials).
pub(crate) fn check_url(field: &'static str, url: &str) -> Result<(), AgentError> {
    crate::http::parse_base(url).map(drop).map_err(|reason| AgentError::Config {
        field,
        expected: "an http:// or https:// URL with a host",
        value: format!("{:?} ({reason})", crate::http::redact_url(url)),
    })
}

pub(crate) fn check_image(
    quality_field: &'static str,
    quality: u8,
    side_field: &'static str,
    side: u32,
) -> Result<(), AgentError> {
    if !(1..=100).contains(&quality) {
        return Err(AgentError::Config {
            field: quality_field,
            expected: "1..=100",
            value: quality.to_string(),
        });
    }
    // JPEG cannot encode a side above 65535 pixels; PNG could, but no server takes such an image.
    if side != 0 && !(16..=65_535).contains(&side) {
        return Err(AgentError::Config {
            field: side_field,
            expected: "0 (no limit) or 16 to 65535 pixels",
            value: side.to_string(),
        });
    }
    Ok(())
}

impl OpenAiConfig {
    /// `{base_url}/chat/completions` by the join rule of `docs/backends.md`: a trailing slash
    /// of the base is ignored and its query string kept (`http://h/v1/?x=1` →
    /// `http://h/v1/chat/completions?x=1`); its fragment is dropped.
    ///
    /// # Errors
    /// [`AgentError::Config`] naming `base_url` when it is not an http(s) URL with a host.
    pub fn chat_completions_url(&self) -> Result<String, AgentError> {
        crate::http::endpoint(&self.base_url, "chat/completions").map(String::from).map_err(
            |reason| AgentError::Config {
                field: "base_url",
                expected: "an http:// or https:// URL with a host",
                value: format!("{:?} ({reason})", crate::http::redact_url(&self.base_url)),
            },
        )
    }

    /// Checks every field; the error names it.
    ///
    /// # Errors
    /// [`AgentError::Config`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), AgentError> {
        check_url("base_url", &self.base_url)?;
        if self.model.trim().is_empty() {
            return Err(AgentError::Config {
                field: "model",
                expected: "a model name",
                value: format!("{:?}", self.model),
            });
        }
        if !(self.temperature.is_finite() && (0.0..=2.0).contains(&self.temperature)) {
            return Err(AgentError::Config {
                field: "temperature",
                expected: "a number in 0..=2",
                value: format!("{:?}", self.temperature),
            });
        }
        if self.max_tokens == 0
            || u64::from(self.max_tokens) > crate::QueryUsage::MAX_TOKENS_PER_RESPONSE
        {
            return Err(AgentError::Config {
                field: "max_tokens",
                expected: "1 to 10000000 tokens",
                value: self.max_tokens.to_string(),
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
