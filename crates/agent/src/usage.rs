//! [`QueryUsage`]: what one backend call cost (requests, retries, re-asks, tokens, images).

use serde::{Deserialize, Serialize};

/// The cost of one backend call, as the HTTP backends count it.
///
/// One call of a [`crate::Reasoner`] or [`crate::Tagger`] method may send several HTTP
/// requests: transport retries (connection errors, timeouts, 429, 5xx) and one re-ask after an
/// invalid answer. Tokens are summed from every response's `usage` object; servers that send
/// none count zero. Oracle backends report no usage (`None` wherever a usage is optional).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(default)]
pub struct QueryUsage {
    /// HTTP requests sent, retries and re-asks included.
    pub requests: u32,
    /// Requests repeated because of a transient transport failure.
    pub retries: u32,
    /// Requests that asked again after an invalid answer (at most one per query).
    pub reasks: u32,
    /// Prompt tokens reported by the server (`usage.prompt_tokens`), over all requests.
    pub prompt_tokens: u64,
    /// Completion tokens reported by the server (`usage.completion_tokens`), over all requests.
    pub completion_tokens: u64,
    /// Images sent, over all requests (an image re-sent by a retry counts again).
    pub images: u32,
    /// Pixels of the images sent (width × height as encoded), over all requests.
    pub image_pixels: u64,
    /// Bytes of the encoded images sent (before base64), over all requests.
    pub image_bytes: u64,
}

impl QueryUsage {
    /// Adds `other` field by field.
    pub fn accumulate(&mut self, other: &Self) {
        self.requests += other.requests;
        self.retries += other.retries;
        self.reasks += other.reasks;
        self.prompt_tokens += other.prompt_tokens;
        self.completion_tokens += other.completion_tokens;
        self.images += other.images;
        self.image_pixels += other.image_pixels;
        self.image_bytes += other.image_bytes;
    }

    /// The sum of `usages`, `None` when there is none.
    pub fn sum<'a>(usages: impl IntoIterator<Item = &'a Self>) -> Option<Self> {
        usages.into_iter().fold(None, |total, u| {
            let mut total = total.unwrap_or_default();
            total.accumulate(u);
            Some(total)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sums_field_by_field() {
        let a = QueryUsage { requests: 2, retries: 1, prompt_tokens: 10, ..QueryUsage::default() };
        let b = QueryUsage { requests: 1, reasks: 1, completion_tokens: 5, images: 1, ..a };
        let s = QueryUsage::sum([&a, &b]).unwrap_or_default();
        assert_eq!((s.requests, s.retries, s.reasks, s.prompt_tokens), (3, 2, 1, 20));
        assert_eq!((s.completion_tokens, s.images), (5, 1));
        assert_eq!(QueryUsage::sum([]), None);
    }
}
