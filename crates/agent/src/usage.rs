//! [`QueryUsage`]: what one backend call cost (requests, retries, re-asks, tokens, images).

use serde::{Deserialize, Serialize};

/// The cost of one backend call, as the HTTP backends count it.
///
/// One call of a [`crate::Reasoner`] or [`crate::Tagger`] method may send several HTTP
/// requests: transport retries (connection errors, timeouts, 429, 5xx) and one re-ask after an
/// invalid answer. Tokens are summed from every response's `usage` object; servers that send
/// none count zero. Oracle backends report no usage (`None` wherever a usage is optional).
///
/// Every sum saturates at the type's maximum instead of wrapping.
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
    /// Token counts a server reported that are not usable (see [`QueryUsage::MAX_TOKENS_PER_RESPONSE`]):
    /// when above zero the token sums are incomplete and no cost can be computed from them.
    /// Left out of serialised records when zero.
    #[serde(skip_serializing_if = "is_zero")]
    pub unusable_token_counts: u32,
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

impl QueryUsage {
    /// The largest token count one response's `usage` may report (prompt or completion). No
    /// model serves a context this long; a larger count, or one that is not a whole number of
    /// tokens (negative, a fraction, a string that is no number), is not added to the usage:
    /// it is counted in [`QueryUsage::unusable_token_counts`] instead, and a cost computed from
    /// such a usage is unknown.
    pub const MAX_TOKENS_PER_RESPONSE: u64 = 10_000_000;

    /// Adds `other` field by field, saturating.
    pub fn accumulate(&mut self, other: &Self) {
        self.requests = self.requests.saturating_add(other.requests);
        self.retries = self.retries.saturating_add(other.retries);
        self.reasks = self.reasks.saturating_add(other.reasks);
        self.prompt_tokens = self.prompt_tokens.saturating_add(other.prompt_tokens);
        self.completion_tokens = self.completion_tokens.saturating_add(other.completion_tokens);
        self.images = self.images.saturating_add(other.images);
        self.image_pixels = self.image_pixels.saturating_add(other.image_pixels);
        self.image_bytes = self.image_bytes.saturating_add(other.image_bytes);
        self.unusable_token_counts =
            self.unusable_token_counts.saturating_add(other.unusable_token_counts);
    }

    /// Adds one response's reported token counts: each is `Some` when it is a usable count
    /// (at most [`Self::MAX_TOKENS_PER_RESPONSE`]), `None` when the server sent one that is not.
    pub fn add_reported_tokens(&mut self, prompt: Option<u64>, completion: Option<u64>) {
        for (sum, count) in
            [(&mut self.prompt_tokens, prompt), (&mut self.completion_tokens, completion)]
        {
            match count {
                Some(n) if n <= Self::MAX_TOKENS_PER_RESPONSE => *sum = sum.saturating_add(n),
                _ => self.unusable_token_counts = self.unusable_token_counts.saturating_add(1),
            }
        }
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

    #[test]
    fn sums_saturate_instead_of_wrapping() {
        let full = QueryUsage {
            requests: u32::MAX,
            prompt_tokens: u64::MAX - 1,
            image_bytes: u64::MAX,
            unusable_token_counts: u32::MAX,
            ..QueryUsage::default()
        };
        let one = QueryUsage {
            requests: 1,
            prompt_tokens: 5,
            image_bytes: 1,
            unusable_token_counts: 1,
            ..QueryUsage::default()
        };
        let s = QueryUsage::sum([&full, &one, &one]).unwrap_or_default();
        assert_eq!((s.requests, s.prompt_tokens, s.image_bytes), (u32::MAX, u64::MAX, u64::MAX));
        assert_eq!(s.unusable_token_counts, u32::MAX);
    }

    #[test]
    fn implausible_token_counts_are_counted_apart() {
        let mut u = QueryUsage::default();
        u.add_reported_tokens(Some(700), Some(30));
        u.add_reported_tokens(Some(QueryUsage::MAX_TOKENS_PER_RESPONSE), Some(0));
        assert_eq!((u.prompt_tokens, u.completion_tokens), (10_000_700, 30));
        assert_eq!(u.unusable_token_counts, 0);
        u.add_reported_tokens(Some(QueryUsage::MAX_TOKENS_PER_RESPONSE + 1), None);
        assert_eq!((u.prompt_tokens, u.completion_tokens), (10_000_700, 30));
        assert_eq!(u.unusable_token_counts, 2);
    }

    #[test]
    fn a_zero_unusable_count_is_left_out_of_records() {
        let text = serde_json::to_string(&QueryUsage::default()).unwrap_or_default();
        assert!(!text.contains("unusable"), "{text}");
        let u = QueryUsage { unusable_token_counts: 2, ..QueryUsage::default() };
        let text = serde_json::to_string(&u).unwrap_or_default();
        let back: QueryUsage = serde_json::from_str(&text).unwrap_or_default();
        assert_eq!(back, u);
    }
}
