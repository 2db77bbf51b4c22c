//! [`RequestGate`]: hard caps on the requests and the estimated cost of every [`super::HttpClient`]
//! that shares it (an evaluation's `--max-requests` and `--max-usd`).
//!
//! The client asks the gate before every attempt, retries and re-asks included. Requests are
//! counted when admitted, so the request cap is exact: the gate never admits more than its
//! limit. Dollars are known only once an answer reports its token counts, so requests already in
//! flight when the cost cap is reached may still finish and add to it; no request starts after.
//! "In flight" starts at admission: an admitted request still waiting for one of the client's
//! concurrency permits counts as in flight.
//! Counters saturate: an answer claiming absurd token counts spends the budget, never wraps it.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::Deserialize;

use crate::error::{AgentError, BackendError, QueryKind};
use crate::usage::QueryUsage;

/// Nano-dollars in one US dollar: the gate counts cost in whole nano-dollars.
const NANO_USD_PER_USD: f64 = 1e9;

/// A model's list price, USD per million tokens (equal to micro-dollars per token).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TokenPrice {
    /// Prompt (input) tokens.
    pub input_usd_per_mtok: f64,
    /// Completion (output) tokens.
    pub output_usd_per_mtok: f64,
}

impl TokenPrice {
    /// The cost of `prompt` and `completion` tokens, nano-dollars, saturating at `u64::MAX`.
    fn cost_nano_usd(self, prompt: u64, completion: u64) -> u64 {
        // USD per million tokens is micro-dollars per token; a thousand nano-dollars each.
        let nano = (prompt as f64 * self.input_usd_per_mtok
            + completion as f64 * self.output_usd_per_mtok)
            * 1e3;
        // A float-to-integer `as` saturates (and maps NaN to 0, which validation rules out).
        nano.ceil() as u64
    }
}

/// The dollar cap and the price it is measured with.
#[derive(Debug, Clone, Copy)]
struct CostCap {
    max_nano_usd: u64,
    price: TokenPrice,
}

/// Admits or refuses each HTTP attempt against a request cap and a cost cap, shared (in an
/// `Arc`) by every client of a run.
#[derive(Debug)]
pub struct RequestGate {
    max_requests: Option<u64>,
    cost: Option<CostCap>,
    admitted: AtomicU64,
    refused: AtomicU64,
    spent_nano_usd: AtomicU64,
}

/// The token counts of an answer (`usage` of a chat completion); anything else is ignored.
#[derive(Deserialize)]
struct Reply {
    #[serde(default)]
    usage: Option<ReplyUsage>,
}

#[derive(Deserialize)]
struct ReplyUsage {
    #[serde(default)]
    prompt_tokens: Option<u64>,
    #[serde(default)]
    completion_tokens: Option<u64>,
}

impl RequestGate {
    /// A gate admitting at most `max_requests` attempts (`None`: no request cap) and none once
    /// the answers' tokens at `price` cost `max_usd` (`None`: no cost cap).
    ///
    /// # Errors
    /// [`AgentError::Config`] naming `max_requests` when it is 0, `max_usd` when it is not a
    /// positive finite amount, and `price` when a price is negative or not finite.
    pub fn new(
        max_requests: Option<u64>,
        max_usd: Option<(f64, TokenPrice)>,
    ) -> Result<Self, AgentError> {
        if max_requests == Some(0) {
            return Err(AgentError::Config {
                field: "max_requests",
                expected: "at least 1",
                value: "0".into(),
            });
        }
        let cost = match max_usd {
            None => None,
            Some((max, price)) => {
                if !(max.is_finite() && max > 0.0) {
                    return Err(AgentError::Config {
                        field: "max_usd",
                        expected: "a positive finite amount of US dollars",
                        value: format!("{max:?}"),
                    });
                }
                let valid = |p: f64| p.is_finite() && p >= 0.0;
                if !(valid(price.input_usd_per_mtok) && valid(price.output_usd_per_mtok)) {
                    return Err(AgentError::Config {
                        field: "price",
                        expected: "non-negative finite USD per million tokens",
                        value: format!("{price:?}"),
                    });
                }
                Some(CostCap { max_nano_usd: (max * NANO_USD_PER_USD).ceil() as u64, price })
            }
        };
        Ok(Self {
            max_requests,
            cost,
            admitted: AtomicU64::new(0),
            refused: AtomicU64::new(0),
            spent_nano_usd: AtomicU64::new(0),
        })
    }

    /// Admits one attempt of `query`, counting it, or refuses it with [`BackendError::Budget`]
    /// (carrying `usage`, what the call cost so far) once a cap is reached.
    ///
    /// # Errors
    /// [`BackendError::Budget`] naming the cap that is reached.
    pub fn admit(&self, query: QueryKind, usage: &QueryUsage) -> Result<(), BackendError> {
        let refuse = |message: String| {
            self.refused.fetch_add(1, Ordering::SeqCst);
            Err(BackendError::Budget { query, message, usage: Some(*usage) })
        };
        if let Some(cap) = self.cost {
            let spent = self.spent_nano_usd.load(Ordering::SeqCst);
            if spent >= cap.max_nano_usd {
                return refuse(format!(
                    "the cost budget is spent: ${:.4} estimated of max_usd = ${:.4}",
                    spent as f64 / NANO_USD_PER_USD,
                    cap.max_nano_usd as f64 / NANO_USD_PER_USD
                ));
            }
        }
        let Some(max) = self.max_requests else {
            self.admitted.fetch_add(1, Ordering::SeqCst);
            return Ok(());
        };
        let taken = self
            .admitted
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| (n < max).then(|| n + 1));
        match taken {
            Ok(_) => Ok(()),
            Err(_) => refuse(format!("the request budget is spent: max_requests = {max} sent")),
        }
    }

    /// Adds the cost of the tokens a successful answer `body` reports (`usage.prompt_tokens`,
    /// `usage.completion_tokens`; none, or a body that is not such JSON, costs nothing).
    pub fn settle(&self, body: &[u8]) {
        let Some(cap) = self.cost else { return };
        let Ok(Reply { usage: Some(usage) }) = serde_json::from_slice::<Reply>(body) else {
            return;
        };
        let nano = cap
            .price
            .cost_nano_usd(usage.prompt_tokens.unwrap_or(0), usage.completion_tokens.unwrap_or(0));
        // The closure always returns `Some`, so the update cannot fail.
        let _ = self
            .spent_nano_usd
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |s| Some(s.saturating_add(nano)));
    }

    /// Attempts admitted so far.
    pub fn requests(&self) -> u64 {
        self.admitted.load(Ordering::SeqCst)
    }

    /// Attempts refused so far.
    pub fn refusals(&self) -> u64 {
        self.refused.load(Ordering::SeqCst)
    }

    /// The estimated cost of the answers so far, USD (0 without a cost cap).
    pub fn spent_usd(&self) -> f64 {
        self.spent_nano_usd.load(Ordering::SeqCst) as f64 / NANO_USD_PER_USD
    }

    /// Whether a cap is reached: the next attempt would be refused.
    pub fn exhausted(&self) -> bool {
        self.max_requests.is_some_and(|max| self.requests() >= max)
            || self
                .cost
                .is_some_and(|cap| self.spent_nano_usd.load(Ordering::SeqCst) >= cap.max_nano_usd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PRICE: TokenPrice = TokenPrice { input_usd_per_mtok: 2.0, output_usd_per_mtok: 8.0 };

    #[test]
    fn the_request_cap_admits_exactly_its_limit() {
        let gate = RequestGate::new(Some(3), None).unwrap_or_else(|e| panic!("{e}"));
        let usage = QueryUsage::default();
        for _ in 0..3 {
            assert!(gate.admit(QueryKind::Navigate, &usage).is_ok());
        }
        assert!(gate.exhausted());
        let err = gate.admit(QueryKind::Verify, &usage).unwrap_err();
        assert!(matches!(err, BackendError::Budget { query: QueryKind::Verify, .. }), "{err}");
        assert!(err.to_string().contains("max_requests = 3"), "{err}");
        assert_eq!((gate.requests(), gate.refusals()), (3, 1));
    }

    #[test]
    fn the_request_cap_holds_under_contention() {
        let gate = RequestGate::new(Some(100), None).unwrap_or_else(|e| panic!("{e}"));
        let admitted = AtomicU64::new(0);
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| {
                    for _ in 0..50 {
                        if gate.admit(QueryKind::Tag, &QueryUsage::default()).is_ok() {
                            admitted.fetch_add(1, Ordering::SeqCst);
                        }
                    }
                });
            }
        });
        assert_eq!(admitted.load(Ordering::SeqCst), 100);
        assert_eq!(gate.refusals(), 300);
    }

    #[test]
    fn answers_spend_the_cost_budget_at_the_price() {
        // 1000 prompt tokens at $2/M = $0.002, 100 completion at $8/M = $0.0008: $0.0028 each.
        let gate = RequestGate::new(None, Some((0.005, PRICE))).unwrap_or_else(|e| panic!("{e}"));
        let answer =
            br#"{"choices": [], "usage": {"prompt_tokens": 1000, "completion_tokens": 100}}"#;
        let usage = QueryUsage::default();
        assert!(gate.admit(QueryKind::Navigate, &usage).is_ok());
        gate.settle(answer);
        assert!((gate.spent_usd() - 0.0028).abs() < 1e-12, "{}", gate.spent_usd());
        assert!(gate.admit(QueryKind::Navigate, &usage).is_ok());
        gate.settle(answer);
        assert!((gate.spent_usd() - 0.0056).abs() < 1e-12);
        assert!(gate.exhausted());
        let err = gate.admit(QueryKind::Navigate, &usage).unwrap_err().to_string();
        assert!(err.contains("max_usd") && err.contains("$0.0056"), "{err}");
        // No usage, or not JSON: nothing spent.
        let before = gate.spent_usd();
        gate.settle(br#"{"tags": ["a"]}"#);
        gate.settle(b"\xff not json");
        assert_eq!(gate.spent_usd(), before);
    }

    #[test]
    fn absurd_token_counts_saturate_into_a_spent_budget() {
        let gate = RequestGate::new(None, Some((1.0, PRICE))).unwrap_or_else(|e| panic!("{e}"));
        let max = u64::MAX;
        let answer =
            format!(r#"{{"usage": {{"prompt_tokens": {max}, "completion_tokens": {max}}}}}"#);
        gate.settle(answer.as_bytes());
        gate.settle(answer.as_bytes());
        assert_eq!(gate.spent_nano_usd.load(Ordering::SeqCst), u64::MAX);
        assert!(gate.exhausted());
        // Token counts that are not unsigned integers are not counts.
        let gate = RequestGate::new(None, Some((1.0, PRICE))).unwrap_or_else(|e| panic!("{e}"));
        gate.settle(br#"{"usage": {"prompt_tokens": -5, "completion_tokens": 1e400}}"#);
        assert_eq!(gate.spent_usd(), 0.0);
    }

    #[test]
    fn invalid_caps_name_their_field() {
        let err = RequestGate::new(Some(0), None).unwrap_err().to_string();
        assert!(err.contains("max_requests"), "{err}");
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = RequestGate::new(None, Some((bad, PRICE))).unwrap_err().to_string();
            assert!(err.contains("max_usd"), "{err}");
        }
        let price = TokenPrice { input_usd_per_mtok: f64::NAN, output_usd_per_mtok: 1.0 };
        let err = RequestGate::new(None, Some((1.0, price))).unwrap_err().to_string();
        assert!(err.contains("price"), "{err}");
    }
}
