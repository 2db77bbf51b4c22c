//! The RAM (Recognize Anything) tagging client: [`RamTagger`] with its [`RamConfig`] (feature
//! `http`), the answer format ([`parse_tag_response`]) and the synonym table from RAM's
//! vocabulary to the dataset categories ([`RAM_SYNONYMS`]); the last two need no transport and
//! are there without the feature.
//!
//! No standard RAM server exists; the contract this client speaks (and
//! `scripts/ram_server.py` serves) is documented in `docs/backends.md`:
//! `POST {url}/tag` with `{"image": "<data URL>", "threshold": <optional float>}` →
//! `{"tags": ["armchair", …], "scores": {"armchair": 0.91, …}}` (scores optional), where
//! `tags` may also be RAM's own `"armchair | lamp | …"` string.

#[cfg(feature = "http")]
mod config;
mod response;
mod synonyms;
#[cfg(feature = "http")]
mod tagger;

#[cfg(feature = "http")]
pub use config::RamConfig;
pub use response::{MAX_TAG_BYTES, MAX_TAGS_PER_ANSWER, parse_tag_response};
pub use synonyms::{RAM_SYNONYMS, category_for_tag, map_tags};
#[cfg(feature = "http")]
pub use tagger::RamTagger;
