//! [`RamTagger`]: the six views tagged concurrently by a RAM service.

use std::future::Future;
use std::pin::Pin;

use rememnav_geometry::ViewLabel;
use serde_json::json;

use super::config::RamConfig;
use super::response::parse_tag_response;
use super::synonyms::map_tags;
use crate::backend::{BackendInfo, BackendResult, BoxFuture, TagRequest, Tagger, ViewTags};
use crate::error::{AgentError, BackendError, QueryKind};
use crate::http::{ApiKey, HttpClient, ImageStats, PostJson, encode_in_turn, join_all, redact_url};
use crate::usage::QueryUsage;

/// A [`Tagger`] backed by a RAM service (`docs/backends.md`, `scripts/ram_server.py`).
///
/// The six views are encoded and sent as six concurrent `POST {url}/tag` requests through one
/// [`HttpClient`] (same timeout and retry policy as the VLM client). Tags come back in the
/// server's order, mapped to the dataset categories when
/// [`RamConfig::map_to_categories`] is on. Each view's [`QueryUsage`] is in its
/// [`ViewTags::usage`]. A view that fails after the retries fails the call with
/// [`BackendError::Transport`]; a body that does not follow the contract is a permanent
/// transport error (a misconfigured URL must not pass for "no tags").
pub struct RamTagger {
    config: RamConfig,
    http: HttpClient,
    key: Option<ApiKey>,
    url: String,
    shown_url: String,
}

impl std::fmt::Debug for RamTagger {
    // The request URL may hold credentials: only the shown one is printed.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RamTagger")
            .field("url", &self.shown_url)
            .field("key", &self.key)
            .field("http", &self.http)
            .finish_non_exhaustive()
    }
}

type ViewFuture<'a> =
    Pin<Box<dyn Future<Output = (Result<Vec<String>, BackendError>, QueryUsage)> + Send + 'a>>;

impl RamTagger {
    /// A tagger with the bearer token from `config.api_key_env` (none when empty or unset) and
    /// its own [`HttpClient`].
    ///
    /// # Errors
    /// [`AgentError::Config`] naming the invalid field.
    pub fn new(config: RamConfig) -> Result<Self, AgentError> {
        let key = ApiKey::from_env(&config.api_key_env);
        config.validate()?;
        let http = HttpClient::new(&config.http)?;
        Self::with_client(config, key, http)
    }

    /// A tagger on an existing client (shared pool and concurrency limit).
    ///
    /// # Errors
    /// [`AgentError::Config`] naming the invalid field.
    pub fn with_client(
        config: RamConfig,
        key: Option<ApiKey>,
        http: HttpClient,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        let url = config.tag_url()?;
        crate::openai::check_credentials("url", &config.url, key.as_ref())?;
        let shown_url = redact_url(&url);
        Ok(Self { config, http, key, url, shown_url })
    }

    /// The configuration.
    pub fn config(&self) -> &RamConfig {
        &self.config
    }

    fn view_future(&self, view: ViewLabel, body: Vec<u8>, images: ImageStats) -> ViewFuture<'_> {
        Box::pin(async move {
            let mut usage = QueryUsage::default();
            let request = PostJson {
                url: &self.url,
                shown_url: &self.shown_url,
                body,
                key: self.key.as_ref(),
                query: QueryKind::Tag,
                images,
            };
            let result = match self.http.post_json(request, &mut usage).await {
                Ok(bytes) => parse_tag_response(&bytes).map_err(|e| BackendError::Transport {
                    query: QueryKind::Tag,
                    transient: false,
                    message: format!(
                        "view {}: the answer does not follow the RAM contract ({e}): POST {}",
                        view.degrees(),
                        self.shown_url
                    ),
                    retry_after: None,
                    usage: None,
                }),
                Err(e) => Err(e),
            };
            (result, usage)
        })
    }
}

/// A `/tag` request body, written from the borrowed data URL (no JSON tree, one copy).
#[derive(serde::Serialize)]
struct TagBody<'a> {
    image: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    threshold: Option<f64>,
}

impl Tagger for RamTagger {
    fn info(&self) -> BackendInfo {
        let c = &self.config;
        BackendInfo {
            kind: "ram".into(),
            model: "ram".into(),
            settings: json!({
                "url": redact_url(&c.url),
                "threshold": c.threshold,
                "map_to_categories": c.map_to_categories,
                "max_tags_per_view": c.max_tags_per_view,
                "image_format": c.image_format,
                "jpeg_quality": c.jpeg_quality,
                "max_image_side_px": c.max_image_side_px,
                "api_key_present": self.key.is_some(),
                "http": self.http.policy(),
            }),
        }
    }

    fn tag<'a>(
        &'a self,
        request: &'a TagRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<Vec<ViewTags>>> {
        Box::pin(async move {
            let mut futures = Vec::with_capacity(6);
            for view in ViewLabel::ALL {
                let encoded = encode_in_turn(
                    &request.observation.view(view).rgb,
                    self.config.image_format,
                    self.config.jpeg_quality,
                    self.config.max_image_side_px,
                )
                .await
                .map_err(|message| BackendError::Unsupported { query: QueryKind::Tag, message })?;
                let images = ImageStats {
                    images: 1,
                    pixels: u64::from(encoded.width) * u64::from(encoded.height),
                    bytes: encoded.bytes as u64,
                };
                let tag_body =
                    TagBody { image: &encoded.data_url, threshold: self.config.threshold };
                let mut body = Vec::with_capacity(encoded.data_url.len() + 64);
                serde_json::to_writer(&mut body, &tag_body).map_err(|e| {
                    BackendError::Unsupported {
                        query: QueryKind::Tag,
                        message: format!("request not serialisable: {e}"),
                    }
                })?;
                futures.push(self.view_future(view, body, images));
            }
            let results = join_all(futures).await;
            let total = QueryUsage::sum(results.iter().map(|(_, u)| u));
            let mut out = Vec::with_capacity(6);
            for (view, (result, usage)) in ViewLabel::ALL.into_iter().zip(results) {
                let tags = match result {
                    Ok(tags) => tags,
                    Err(BackendError::Transport {
                        query, transient, message, retry_after, ..
                    }) => {
                        return Err(BackendError::Transport {
                            query,
                            transient,
                            message,
                            retry_after,
                            usage: total,
                        });
                    }
                    Err(other) => return Err(other),
                };
                let mut tags = if self.config.map_to_categories { map_tags(&tags) } else { tags };
                if self.config.max_tags_per_view > 0 {
                    tags.truncate(self.config.max_tags_per_view);
                }
                out.push(ViewTags { view, tags, usage: Some(usage) });
            }
            Ok(out)
        })
    }
}
