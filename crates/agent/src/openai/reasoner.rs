//! [`OpenAiReasoner`]: the four queries over an OpenAI-compatible `/chat/completions`.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use rememnav_geometry::LazyRgbImage;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value, json};

use super::config::{OpenAiConfig, StructuredOutput};
use super::fields::{arrow_field, bool_field, direction_field, text_field};
use super::parse::extract_json_object;
use super::prompts::{self, Prompt, SchemaKind};
use crate::backend::{
    BackendInfo, BackendResult, BoxFuture, CorrectAnswer, CorrectRequest, NavigateAnswer,
    NavigateRequest, Reasoner, SelectActionAnswer, SelectActionRequest, VerifyAnswer,
    VerifyRequest,
};
use crate::error::{AgentError, BackendError, QueryKind};
use crate::http::{
    ApiKey, EncodedImage, HttpClient, ImageStats, PostJson, encode_in_turn, redact_url,
};
use crate::usage::QueryUsage;

/// A [`Reasoner`] backed by a VLM behind an OpenAI-compatible chat-completions server (vLLM,
/// SGLang, Ollama, Gemini's compatibility endpoint, OpenAI).
///
/// * Requests: a system message and a user message with the image(s) as `image_url` data URLs
///   followed by the prompt text ([`prompts`](super::prompts)); `temperature`, `max_tokens` or
///   `max_completion_tokens`, and `response_format` per [`StructuredOutput`].
/// * Answers: tolerant parsing ([`extract_json_object`]) and validation; `finish_reason:
///   "length"` is a truncated, invalid answer. An invalid answer is asked again once, quoting
///   the error (the conversation so far is re-sent); if that fails too the call returns
///   [`BackendError::Unusable`] and the loop falls back.
/// * Transport: [`HttpClient`] retries; what is left after the retries is
///   [`BackendError::Transport`] (`transient` for timeouts, connection errors, 429, 5xx;
///   permanent for other 4xx, e.g. 401 or an unknown model, and for bodies that are not chat
///   completions), naming the query and the URL without credentials.
/// * Usage: every answer and error carries a [`QueryUsage`] (requests, retries, re-asks,
///   tokens from `usage`, images).
///
/// The HTTP client needs a Tokio runtime with I/O and time enabled.
pub struct OpenAiReasoner {
    config: OpenAiConfig,
    http: HttpClient,
    key: Option<ApiKey>,
    url: String,
    shown_url: String,
    cache: EncodedCache,
    /// The model ids the server said it answered with (`model` of the responses), in order of
    /// first appearance: servers map names to versions (`gpt-4.1-mini` → a dated snapshot).
    served: std::sync::Mutex<Vec<String>>,
}

impl std::fmt::Debug for OpenAiReasoner {
    // The request URL may hold credentials: only the shown one is printed.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OpenAiReasoner")
            .field("url", &self.shown_url)
            .field("model", &self.config.model)
            .field("key", &self.key)
            .field("http", &self.http)
            .field("cache", &self.cache)
            .finish_non_exhaustive()
    }
}

impl OpenAiReasoner {
    /// A reasoner with the API key from the environment variable `config.api_key_env` (none
    /// when it is empty or unset) and its own [`HttpClient`].
    ///
    /// # Errors
    /// [`AgentError::Config`] naming the invalid field.
    pub fn new(config: OpenAiConfig) -> Result<Self, AgentError> {
        let key = ApiKey::from_env(&config.api_key_env);
        Self::with_api_key(config, key)
    }

    /// A reasoner with an explicit key (`None`: no `Authorization` header).
    ///
    /// # Errors
    /// [`AgentError::Config`] naming the invalid field.
    pub fn with_api_key(config: OpenAiConfig, key: Option<ApiKey>) -> Result<Self, AgentError> {
        config.validate()?;
        let http = HttpClient::new(&config.http)?;
        Self::with_client(config, key, http)
    }

    /// A reasoner on an existing client (to share its pool and concurrency limit with other
    /// backends); `config.http` is then only recorded, the client's own policy applies.
    ///
    /// # Errors
    /// [`AgentError::Config`] naming the invalid field.
    pub fn with_client(
        config: OpenAiConfig,
        key: Option<ApiKey>,
        http: HttpClient,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        let url = config.chat_completions_url()?;
        check_credentials("base_url", &config.base_url, key.as_ref())?;
        let shown_url = redact_url(&url);
        Ok(Self {
            config,
            http,
            key,
            url,
            shown_url,
            cache: EncodedCache::default(),
            served: std::sync::Mutex::new(Vec::new()),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &OpenAiConfig {
        &self.config
    }

    /// The HTTP client (clone it to share the pool and the concurrency limit).
    pub fn http(&self) -> &HttpClient {
        &self.http
    }

    /// Whether requests carry an API key.
    pub fn has_api_key(&self) -> bool {
        self.key.is_some()
    }

    /// The serialised request body of a chat (messages so far), with the format switches
    /// applied. Written straight from borrowed parts: the data URLs are copied once, into the
    /// body, and no JSON tree of the request is built.
    fn body(
        &self,
        messages: &[ChatMessage<'_>],
        schema: SchemaKind,
    ) -> serde_json::Result<Vec<u8>> {
        let response_format = match self.config.structured_output {
            StructuredOutput::JsonSchema => {
                let (name, schema) = prompts::schema(schema);
                Some(json!({
                    "type": "json_schema",
                    "json_schema": {"name": name, "schema": schema, "strict": true},
                }))
            }
            StructuredOutput::JsonObject => Some(json!({"type": "json_object"})),
            StructuredOutput::None => None,
        };
        let body = ChatBody {
            model: &self.config.model,
            messages,
            temperature: self.config.temperature,
            max_tokens: self.config.max_tokens,
            max_tokens_field: self.config.max_tokens_field.name(),
            response_format: response_format.as_ref(),
        };
        let images: usize = messages.iter().map(ChatMessage::url_len).sum();
        let mut out = Vec::with_capacity(images + 16 * 1024);
        serde_json::to_writer(&mut out, &body)?;
        Ok(out)
    }

    /// `image` encoded per the config; the panorama, sent by both navigate and correct in one
    /// step, is encoded once ([`EncodedCache`]).
    async fn encode(
        &self,
        query: QueryKind,
        image: &LazyRgbImage,
    ) -> BackendResult<Arc<EncodedImage>> {
        if let Some(hit) = self.cache.get(image) {
            return Ok(hit);
        }
        let encoded = encode_in_turn(
            image,
            self.config.image_format,
            self.config.jpeg_quality,
            self.config.max_image_side_px,
        )
        .await
        .map_err(|message| BackendError::Unsupported { query, message })?;
        let encoded = Arc::new(encoded);
        if matches!(query, QueryKind::Navigate | QueryKind::Correct) {
            self.cache.put(image, Arc::clone(&encoded));
        }
        Ok(encoded)
    }

    /// Sends a chat (re-asking once on an invalid answer) and parses its answer with `parse`.
    async fn ask<T>(
        &self,
        query: QueryKind,
        prompt: Prompt,
        images: &[&LazyRgbImage],
        schema: SchemaKind,
        parse: impl Fn(&Map<String, Value>) -> Result<T, String>,
    ) -> BackendResult<(T, String, QueryUsage)> {
        let mut stats = ImageStats::default();
        let mut encoded = Vec::with_capacity(images.len());
        for image in images {
            let image = self.encode(query, image).await?;
            stats.images += 1;
            stats.pixels += u64::from(image.width) * u64::from(image.height);
            stats.bytes += image.bytes as u64;
            encoded.push(image);
        }
        let mut parts: Vec<ReqPart<'_>> = encoded
            .iter()
            .map(|e| ReqPart::ImageUrl { image_url: ImageUrl { url: &e.data_url } })
            .collect();
        parts.push(ReqPart::Text { text: &prompt.user });
        let mut messages = vec![
            ChatMessage::System { content: ReqContent::Text(prompt.system.clone()) },
            ChatMessage::User { content: ReqContent::Parts(parts) },
        ];
        let mut usage = QueryUsage::default();
        loop {
            let body = self.body(&messages, schema).map_err(|e| BackendError::Unsupported {
                query,
                message: format!("request not serialisable: {e}"),
            })?;
            let request = PostJson {
                url: &self.url,
                shown_url: &self.shown_url,
                body,
                key: self.key.as_ref(),
                query,
                images: stats,
            };
            let bytes = self.http.post_json(request, &mut usage).await?;
            let completion = Completion::parse(&bytes).map_err(|e| BackendError::Transport {
                query,
                transient: false,
                message: format!(
                    "the answer is not a chat completion ({e}): POST {}",
                    self.shown_url
                ),
                retry_after: None,
                usage: Some(usage),
            })?;
            usage.add_reported_tokens(completion.prompt_tokens, completion.completion_tokens);
            if let Some(model) = &completion.model {
                let mut served =
                    self.served.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                if !served.contains(model) && served.len() < 8 {
                    served.push(model.clone());
                }
            }
            let longest = longest_answer_bytes(self.config.max_tokens);
            let raw =
                completion.text.as_deref().map_or_else(String::new, |t| kept_answer(t, longest));
            let verdict = completion.check(self.config.max_tokens).and_then(|text| {
                if text.len() > longest {
                    return Err(format!(
                        "the answer is {} bytes long, more than {longest} for a limit of {} \
                         tokens",
                        text.len(),
                        self.config.max_tokens
                    ));
                }
                let object = extract_json_object(text)?;
                parse(&object)
            });
            match verdict {
                Ok(answer) => return Ok((answer, raw, usage)),
                Err(reason) if self.config.reask && usage.reasks == 0 => {
                    tracing::debug!(%query, url = %self.shown_url, "re-asking: {reason}");
                    if !raw.trim().is_empty() {
                        messages.push(ChatMessage::Assistant { content: raw });
                    }
                    messages.push(ChatMessage::User {
                        content: ReqContent::Text(prompts::reask(&reason)),
                    });
                    usage.reasks += 1;
                }
                Err(reason) => {
                    let reason = if usage.reasks > 0 {
                        format!("{reason} (after a re-ask)")
                    } else {
                        reason
                    };
                    return Err(BackendError::Unusable {
                        query,
                        reason,
                        raw: (!raw.trim().is_empty()).then_some(raw),
                        usage: Some(usage),
                    });
                }
            }
        }
    }
}

/// A chat-completions request body (`serde_json::to_writer` of borrowed parts).
struct ChatBody<'a> {
    model: &'a str,
    messages: &'a [ChatMessage<'a>],
    temperature: f64,
    max_tokens: u32,
    max_tokens_field: &'static str,
    response_format: Option<&'a Value>,
}

impl Serialize for ChatBody<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry("model", self.model)?;
        map.serialize_entry("messages", self.messages)?;
        map.serialize_entry("temperature", &self.temperature)?;
        map.serialize_entry(self.max_tokens_field, &self.max_tokens)?;
        if let Some(format) = self.response_format {
            map.serialize_entry("response_format", format)?;
        }
        map.end()
    }
}

/// One chat message of a request.
#[derive(Serialize)]
#[serde(tag = "role", rename_all = "snake_case")]
enum ChatMessage<'a> {
    System { content: ReqContent<'a> },
    User { content: ReqContent<'a> },
    Assistant { content: String },
}

impl ChatMessage<'_> {
    /// The length of the data URLs in the message.
    fn url_len(&self) -> usize {
        match self {
            Self::System { content: ReqContent::Parts(parts) }
            | Self::User { content: ReqContent::Parts(parts) } => parts
                .iter()
                .map(|p| match p {
                    ReqPart::ImageUrl { image_url } => image_url.url.len(),
                    ReqPart::Text { text } => text.len(),
                })
                .sum(),
            _ => 0,
        }
    }
}

/// A message's content: a text, or images and texts.
#[derive(Serialize)]
#[serde(untagged)]
enum ReqContent<'a> {
    Text(String),
    Parts(Vec<ReqPart<'a>>),
}

/// One part of a user message.
#[derive(Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum ReqPart<'a> {
    ImageUrl { image_url: ImageUrl<'a> },
    Text { text: &'a str },
}

#[derive(Serialize)]
struct ImageUrl<'a> {
    url: &'a str,
}

/// The data URLs of the last few panoramas, so that a correct query re-sends the navigate
/// query's encoding of the same panorama instead of encoding it again.
///
/// Keyed by identity: an entry holds a clone of the [`LazyRgbImage`] (which shares the image,
/// so its address cannot be reused by another image while the entry lives) and matches a
/// request image only when both read the very same pixels in memory. Equal pixels in another
/// image are encoded afresh (the bytes would be the same). [`ENCODED_CACHE_ENTRIES`] entries,
/// the oldest dropped first.
#[derive(Default)]
struct EncodedCache(Mutex<VecDeque<(LazyRgbImage, Arc<EncodedImage>)>>);

/// How many panoramas [`EncodedCache`] keeps (each holds its image and its data URL, a few MB).
const ENCODED_CACHE_ENTRIES: usize = 4;

impl EncodedCache {
    fn get(&self, image: &LazyRgbImage) -> Option<Arc<EncodedImage>> {
        let pixels = image.get_if_ready()?;
        let entries = self.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        entries
            .iter()
            .find(|(kept, _)| kept.get_if_ready().is_some_and(|p| std::ptr::eq(p, pixels)))
            .map(|(_, encoded)| Arc::clone(encoded))
    }

    fn put(&self, image: &LazyRgbImage, encoded: Arc<EncodedImage>) {
        let mut entries = self.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if entries.len() >= ENCODED_CACHE_ENTRIES {
            entries.pop_front();
        }
        entries.push_back((image.clone(), encoded));
    }
}

impl std::fmt::Debug for EncodedCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.0.lock().map_or(0, |e| e.len());
        f.debug_struct("EncodedCache").field("entries", &n).finish()
    }
}

/// The longest answer text used for a request whose answer may have `max_tokens` tokens,
/// bytes: a token is a few bytes of text, so a longer answer is not what was asked for (and
/// would be kept in every record and re-sent by a re-ask).
pub(crate) fn longest_answer_bytes(max_tokens: u32) -> usize {
    (32 * max_tokens as usize).max(64 * 1024)
}

/// The longest served model id kept (`served_models` of the backend info).
const MODEL_ID_MAX_CHARS: usize = 200;

/// `text` as kept in records and errors: whole when at most `longest` bytes, else its first
/// [`RAW_EXCERPT_CHARS`] characters and a note of its length.
fn kept_answer(text: &str, longest: usize) -> String {
    if text.len() <= longest {
        return text.to_owned();
    }
    let cut: String = text.chars().take(RAW_EXCERPT_CHARS).collect();
    format!("{cut}… ({} bytes in all)", text.len())
}

/// The characters of an over-long answer or refusal kept for a record or a message.
const RAW_EXCERPT_CHARS: usize = 1000;

/// With an API key, the URL of `field` must not carry credentials as well: the server would
/// get two `Authorization` headers.
pub(crate) fn check_credentials(
    field: &'static str,
    url: &str,
    key: Option<&ApiKey>,
) -> Result<(), AgentError> {
    match crate::http::parse_base(url) {
        Ok(parsed) if key.is_some() && crate::http::has_credentials(&parsed) => {
            Err(AgentError::Config {
                field,
                expected: "a URL without credentials when an API key is set (one of the two)",
                value: format!("{:?}", redact_url(url)),
            })
        }
        _ => Ok(()),
    }
}

/// What a chat-completions response says that we need.
#[derive(Debug)]
#[allow(clippy::struct_field_names, reason = "the response's own field names")]
pub(crate) struct Completion {
    pub text: Option<String>,
    pub refusal: Option<String>,
    pub finish_reason: Option<String>,
    /// `usage.prompt_tokens`: `Some(0)` when absent, `None` when not a whole non-negative
    /// number ([`token_count`]).
    pub prompt_tokens: Option<u64>,
    /// `usage.completion_tokens`, as `prompt_tokens`.
    pub completion_tokens: Option<u64>,
    /// The model id the server reports (a string of at most [`MODEL_ID_MAX_CHARS`]).
    pub model: Option<String>,
}

// Only the fields the answer is made of must have their types: the rest (`model`,
// `finish_reason`, `usage`) is read from whatever JSON the server sent, so that a proxy that
// writes a count as a string or a float does not cost the answer.
#[derive(Deserialize)]
struct Envelope {
    #[serde(default)]
    model: Option<Value>,
    choices: Vec<Choice>,
    #[serde(default)]
    usage: Option<Value>,
}

#[derive(Deserialize)]
struct Choice {
    #[serde(default)]
    message: Option<Message>,
    #[serde(default)]
    finish_reason: Option<Value>,
}

#[derive(Deserialize)]
struct Message {
    #[serde(default)]
    content: Option<Content>,
    #[serde(default)]
    refusal: Option<String>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Content {
    Text(String),
    Parts(Vec<Part>),
}

#[derive(Deserialize)]
struct Part {
    #[serde(default)]
    text: Option<String>,
}

/// A token count as a server wrote it: absent or `null` is zero; a whole non-negative number
/// (`700`, `700.0`, `"700"`) is itself; anything else (negative, a fraction, a word, a list)
/// is `None`, not a count. The bound [`QueryUsage::MAX_TOKENS_PER_RESPONSE`] is applied
/// where it is added.
pub(crate) fn token_count(value: Option<&Value>) -> Option<u64> {
    match value {
        None | Some(Value::Null) => Some(0),
        Some(Value::Number(n)) => n.as_u64().or_else(|| {
            n.as_f64()
                .filter(|f| f.fract() == 0.0 && *f >= 0.0 && *f < 18_446_744_073_709_551_616.0)
                .map(|f| f as u64)
        }),
        Some(Value::String(s)) => {
            let s = s.trim();
            (!s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()))
                .then(|| s.parse::<u64>().unwrap_or(u64::MAX))
        }
        Some(_) => None,
    }
}

impl Completion {
    pub(crate) fn parse(bytes: &[u8]) -> Result<Self, String> {
        let envelope: Envelope = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
        let (prompt_tokens, completion_tokens) = match &envelope.usage {
            None | Some(Value::Null) => (Some(0), Some(0)),
            Some(Value::Object(u)) => {
                (token_count(u.get("prompt_tokens")), token_count(u.get("completion_tokens")))
            }
            Some(_) => (None, None),
        };
        let model = match envelope.model {
            Some(Value::String(m))
                if !m.is_empty()
                    && m.chars().count() <= MODEL_ID_MAX_CHARS
                    && !m.chars().any(char::is_control) =>
            {
                Some(m)
            }
            _ => None,
        };
        let choice = envelope.choices.into_iter().next();
        let (message, finish_reason) = match choice {
            Some(c) => (c.message, c.finish_reason),
            None => (None, None),
        };
        let finish_reason = match finish_reason {
            Some(Value::String(r)) => Some(r),
            _ => None,
        };
        let (text, refusal) = match message {
            Some(m) => (
                m.content.map(|c| match c {
                    Content::Text(t) => t,
                    Content::Parts(parts) => parts.into_iter().filter_map(|p| p.text).collect(),
                }),
                m.refusal,
            ),
            None => (None, None),
        };
        Ok(Self { text, refusal, finish_reason, prompt_tokens, completion_tokens, model })
    }

    /// The answer text, or why there is no usable one.
    pub(crate) fn check(&self, max_tokens: u32) -> Result<&str, String> {
        if self.finish_reason.as_deref() == Some("length") {
            return Err(format!(
                "the answer was cut off at the token limit ({max_tokens}, finish_reason \"length\")"
            ));
        }
        match (&self.text, &self.refusal) {
            (Some(t), _) if !t.trim().is_empty() => Ok(t),
            (_, Some(r)) if !r.trim().is_empty() => {
                let shown: String = r.chars().take(RAW_EXCERPT_CHARS).collect();
                Err(format!("the model refused: {shown:?}"))
            }
            _ => Err("the answer is empty".into()),
        }
    }
}

impl Reasoner for OpenAiReasoner {
    fn info(&self) -> BackendInfo {
        let c = &self.config;
        BackendInfo {
            kind: "openai".into(),
            model: c.model.clone(),
            settings: json!({
                "base_url": redact_url(&c.base_url),
                "temperature": c.temperature,
                "max_tokens": c.max_tokens,
                "max_tokens_field": c.max_tokens_field.name(),
                "structured_output": c.structured_output.name(),
                "image_format": c.image_format,
                "jpeg_quality": c.jpeg_quality,
                "max_image_side_px": c.max_image_side_px,
                "reask": c.reask,
                "api_key_env": c.api_key_env,
                "api_key_present": self.key.is_some(),
                "served_models": *self.served.lock().unwrap_or_else(std::sync::PoisonError::into_inner),
                "http": self.http.policy(),
            }),
        }
    }

    fn navigate<'a>(
        &'a self,
        request: &'a NavigateRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<NavigateAnswer>> {
        Box::pin(async move {
            let prompt = prompts::navigate(request.target, request.tags);
            let (mut answer, raw, usage) = self
                .ask(QueryKind::Navigate, prompt, &[request.panorama], SchemaKind::Navigate, |m| {
                    Ok(NavigateAnswer {
                        direction: direction_field(m)?,
                        target_visible: bool_field(
                            m,
                            &["target_visible", "visible", "flag", "target_found"],
                        )?,
                        rationale: text_field(m, &["rationale", "reason", "explanation"])?,
                        description: text_field(m, &["description", "scene", "scene_description"])?,
                        raw: None,
                        usage: None,
                    })
                })
                .await?;
            answer.raw = Some(raw);
            answer.usage = Some(usage);
            Ok(answer)
        })
    }

    fn correct<'a>(
        &'a self,
        request: &'a CorrectRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<CorrectAnswer>> {
        Box::pin(async move {
            let nav = &request.navigate;
            let prompt = prompts::correct(
                nav.target,
                nav.tags,
                request.initial_direction,
                request.historical_description,
                request.context.as_ref(),
            );
            let (mut answer, raw, usage) = self
                .ask(QueryKind::Correct, prompt, &[nav.panorama], SchemaKind::Correct, |m| {
                    Ok(CorrectAnswer {
                        direction: direction_field(m)?,
                        rationale: text_field(m, &["rationale", "reason", "explanation"])?,
                        raw: None,
                        usage: None,
                    })
                })
                .await?;
            answer.raw = Some(raw);
            answer.usage = Some(usage);
            Ok(answer)
        })
    }

    fn verify<'a>(
        &'a self,
        request: &'a VerifyRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<VerifyAnswer>> {
        Box::pin(async move {
            let prompt = prompts::verify(request.target, request.view);
            let (mut answer, raw, usage) = self
                .ask(QueryKind::Verify, prompt, &[request.image], SchemaKind::Verify, |m| {
                    Ok(VerifyAnswer {
                        verified: bool_field(m, &["verified", "verification", "is_target"])?,
                        rationale: text_field(m, &["rationale", "reason", "explanation"])?,
                        raw: None,
                        usage: None,
                    })
                })
                .await?;
            answer.raw = Some(raw);
            answer.usage = Some(usage);
            Ok(answer)
        })
    }

    fn select_action<'a>(
        &'a self,
        request: &'a SelectActionRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<SelectActionAnswer>> {
        Box::pin(async move {
            let n = request.candidates.len();
            if n == 0 {
                return Err(BackendError::Unusable {
                    query: QueryKind::SelectAction,
                    reason: "there are no candidate arrows to choose from".into(),
                    raw: None,
                    usage: None,
                });
            }
            let mode = request.mode;
            let prompt = prompts::select_action(request.target, request.view, n, mode);
            let schema = SchemaKind::SelectAction { n, mode };
            let (mut answer, raw, usage) = self
                .ask(QueryKind::SelectAction, prompt, &[request.annotated], schema, |m| {
                    Ok(SelectActionAnswer {
                        number: arrow_field(m, n, mode)?,
                        rationale: text_field(m, &["rationale", "reason", "explanation"])?,
                        raw: None,
                        usage: None,
                    })
                })
                .await?;
            answer.raw = Some(raw);
            answer.usage = Some(usage);
            Ok(answer)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::{ENCODED_CACHE_ENTRIES, EncodedCache, EncodedImage};
    use rememnav_geometry::{LazyRgbImage, RgbImage};
    use std::sync::Arc;

    fn image(value: u8) -> LazyRgbImage {
        LazyRgbImage::ready(RgbImage::filled(4, 4, [value; 3]).unwrap_or_else(|e| panic!("{e}")))
    }

    fn encoded(tag: &str) -> Arc<EncodedImage> {
        Arc::new(EncodedImage { data_url: tag.into(), width: 4, height: 4, bytes: 1 })
    }

    #[test]
    fn the_cache_matches_by_identity_and_keeps_the_last_few() {
        let cache = EncodedCache::default();
        let a = image(1);
        cache.put(&a, encoded("a"));
        assert_eq!(cache.get(&a.clone()).map(|e| e.data_url.clone()).as_deref(), Some("a"));
        // Equal pixels elsewhere are another image.
        assert!(cache.get(&image(1)).is_none());
        let later: Vec<_> = (0..ENCODED_CACHE_ENTRIES).map(|i| image(i as u8 + 2)).collect();
        for (i, img) in later.iter().enumerate() {
            cache.put(img, encoded(&i.to_string()));
        }
        assert!(cache.get(&a).is_none());
        assert!(cache.get(&later[0]).is_some());
    }
}
