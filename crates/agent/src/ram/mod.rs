//! The RAM (Recognize Anything) tagging client: [`RamTagger`] with its [`RamConfig`] and the
//! synonym table from RAM's vocabulary to the dataset categories ([`RAM_SYNONYMS`]).
//!
//! No standard RAM server exists; the contract this client speaks (and
//! `scripts/ram_server.py` serves) is documented in `docs/backends.md`:
//! `POST {url}/tag` with `{"image": "<data URL>", "threshold": <optional float>}` →
//! `{"tags": ["armchair", …], "scores": {"armchair": 0.91, …}}` (scores optional), where
//! `tags` may also be RAM's own `"armchair | lamp | …"` string.

mod config;
mod synonyms;
mod tagger;

pub use config::RamConfig;
pub use synonyms::{RAM_SYNONYMS, category_for_tag, map_tags};
pub use tagger::{MAX_TAG_BYTES, MAX_TAGS_PER_ANSWER, RamTagger, parse_tag_response};
