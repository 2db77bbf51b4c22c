//! The HTTP machinery shared by the OpenAI-compatible VLM client and the RAM client: one
//! [`HttpClient`] (connection pool, timeouts, bounded retries with exponential backoff and
//! jitter, `Retry-After`, a global concurrency limit), the [`HttpPolicy`] that configures it,
//! a [`RequestGate`] that caps a run's requests and cost, an [`ApiKey`] that never prints,
//! and image encoding for data URLs ([`ImageFormat`]).
//!
//! Feature `http` (on by default).

mod client;
mod gate;
mod image;
mod join;
mod policy;
mod retry_after;
mod secret;
mod url;

pub use client::HttpClient;
pub use gate::{RequestGate, TokenPrice};
pub use image::ImageFormat;
pub use policy::HttpPolicy;
pub use retry_after::{RETRY_AFTER_CEILING, parse_retry_after};
pub use secret::ApiKey;
pub use url::redact_url;

pub(crate) use client::{ImageStats, PostJson};
pub(crate) use image::{EncodedImage, encode_in_turn};
pub(crate) use join::join_all;
pub(crate) use url::{endpoint, has_credentials, parse_base};
