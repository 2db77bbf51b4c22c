//! The OpenAI-compatible VLM reasoner: [`OpenAiReasoner`] with its [`OpenAiConfig`], the four
//! [`prompts`] and tolerant answer parsing ([`extract_json_object`]).
//!
//! See `docs/backends.md` for the servers it has been written for (vLLM, SGLang, Ollama,
//! Gemini's OpenAI-compatible endpoint, OpenAI) and which structured-output mode each takes.

mod config;
mod loose;
mod parse;
pub mod prompts;
mod reasoner;

pub use config::{MaxTokensField, OpenAiConfig, StructuredOutput};
pub use parse::extract_json_object;
pub use prompts::target_name;
pub use reasoner::OpenAiReasoner;

pub(crate) use config::{check_image, check_url};
