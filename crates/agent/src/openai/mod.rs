//! The OpenAI-compatible VLM reasoner: [`OpenAiReasoner`] with its [`OpenAiConfig`] (feature
//! `http`), the four [`prompts`] and tolerant answer parsing ([`extract_json_object`]). The
//! prompts and the parser need no transport and are there without the feature, for reasoners
//! that reach their model some other way.
//!
//! See `docs/backends.md` for the servers it has been written for (vLLM, SGLang, Ollama,
//! Gemini's OpenAI-compatible endpoint, OpenAI) and which structured-output mode each takes.

#[cfg(feature = "http")]
mod config;
#[cfg(feature = "http")]
mod fields;
mod loose;
mod parse;
pub mod prompts;
#[cfg(feature = "http")]
mod reasoner;

#[cfg(feature = "http")]
pub use config::{MaxTokensField, OpenAiConfig, StructuredOutput};
pub use parse::extract_json_object;
pub use prompts::target_name;
#[cfg(feature = "http")]
pub use reasoner::OpenAiReasoner;

#[cfg(feature = "http")]
pub(crate) use config::{check_image, check_url};
#[cfg(feature = "http")]
pub(crate) use reasoner::check_credentials;

/// Entry points for `rememnav-fuzz` (crates/fuzz): the private parsers of model answers. Not a
/// stable API.
#[cfg(feature = "http")]
#[doc(hidden)]
pub mod fuzzing {
    use serde_json::Value;

    /// What [`completion`] read from a chat-completions body.
    #[derive(Debug, Clone, PartialEq, Eq)]
    pub struct CompletionFields {
        /// The first choice's message text (parts joined).
        pub text: Option<String>,
        /// The first choice's refusal.
        pub refusal: Option<String>,
        /// The first choice's finish reason, when a string.
        pub finish_reason: Option<String>,
        /// `usage.prompt_tokens` as counted (`None`: not a count).
        pub prompt_tokens: Option<u64>,
        /// `usage.completion_tokens` as counted.
        pub completion_tokens: Option<u64>,
        /// The model id kept.
        pub model: Option<String>,
        /// The text the reasoner would parse, or why it would not (`check`).
        pub checked: Result<String, String>,
    }

    /// The chat-completions response parser on `body`.
    ///
    /// # Errors
    /// Why `body` is not a chat completion.
    pub fn completion(body: &[u8], max_tokens: u32) -> Result<CompletionFields, String> {
        let c = super::reasoner::Completion::parse(body)?;
        let checked = c.check(max_tokens).map(str::to_owned);
        Ok(CompletionFields {
            text: c.text,
            refusal: c.refusal,
            finish_reason: c.finish_reason,
            prompt_tokens: c.prompt_tokens,
            completion_tokens: c.completion_tokens,
            model: c.model,
            checked,
        })
    }

    /// How a token count in a `usage` object is read.
    pub fn token_count(value: Option<&Value>) -> Option<u64> {
        super::reasoner::token_count(value)
    }

    /// The tolerant literal parser of answer texts.
    ///
    /// # Errors
    /// Why `text` is not one literal.
    pub fn loose(text: &str) -> Result<Value, String> {
        super::loose::parse(text)
    }

    /// The deepest nesting the tolerant parser accepts.
    pub const LOOSE_MAX_DEPTH: u32 = super::loose::MAX_DEPTH;

    /// `base` joined with `endpoint` as the clients join their base URLs.
    ///
    /// # Errors
    /// Why `base` is not an http(s) URL with a host.
    pub fn endpoint(base: &str, endpoint: &str) -> Result<String, String> {
        crate::http::endpoint(base, endpoint).map(String::from)
    }

    /// The JPEG encoder on `rgb` (`width × height` RGB pixels) in `strips` strips.
    ///
    /// # Errors
    /// The encoder's refusal (a side of 0 or above 65535, a buffer of the wrong length).
    pub fn jpeg(
        rgb: &[u8],
        width: u32,
        height: u32,
        quality: u8,
        strips: usize,
    ) -> Result<Vec<u8>, String> {
        let mut out = Vec::new();
        crate::jpeg::encode(&mut out, rgb, width, height, quality, strips)
            .map_err(|e| e.to_string())?;
        Ok(out)
    }

    /// The longest answer text used for a token limit, bytes.
    pub fn longest_answer_bytes(max_tokens: u32) -> usize {
        super::reasoner::longest_answer_bytes(max_tokens)
    }
}
