//! Estimated cost of model calls: a dated price table (USD per million prompt and completion
//! tokens, per model name), built in and replaceable with `--prices FILE` (the same TOML).
//!
//! A model missing from the table costs "unknown", never zero: a run's cost is only a number when
//! every request it made has a price. List prices change and providers bill extras (cached
//! input, images billed as tokens they report, batch discounts); the figure is an estimate from
//! the servers' own `usage` token counts.
//!
//! A cost is never computed from counts that cannot be trusted: an episode whose servers
//! reported an unusable token count (negative, fractional, not a number, or above
//! `QueryUsage::MAX_TOKENS_PER_RESPONSE` for one response) has an unknown cost, and so has one
//! whose cost would not be a finite number of dollars up to [`MAX_EPISODE_COST_USD`]. Prices
//! in a table are at most [`MAX_PRICE_USD_PER_MTOK`].

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, bail};
use rememnav_agent::EpisodeStats;
use serde::{Deserialize, Serialize};

/// The highest price a table may give, USD per million tokens (list prices are below 100).
pub(crate) const MAX_PRICE_USD_PER_MTOK: f64 = 10_000.0;

/// The highest cost of one episode that is taken as a figure, USD; above it the token counts
/// behind it are not believed and the cost is unknown.
pub(crate) const MAX_EPISODE_COST_USD: f64 = 1e6;

/// The built-in table. Prices are the providers' public list prices on `date`; check them
/// before relying on a figure.
const BUILTIN: &str = r#"
date = "2025-06-01"
source = "OpenAI and Google list prices for text/image input and output tokens, standard tier"

[models."gpt-4.1"]
input = 2.00
output = 8.00

[models."gpt-4.1-mini"]
input = 0.40
output = 1.60

[models."gpt-4.1-nano"]
input = 0.10
output = 0.40

[models."gpt-4o"]
input = 2.50
output = 10.00

[models."gpt-4o-mini"]
input = 0.15
output = 0.60

[models."gemini-2.5-pro"]
input = 1.25
output = 10.00

[models."gemini-2.5-flash"]
input = 0.30
output = 2.50

[models."gemini-2.0-flash"]
input = 0.10
output = 0.40
"#;

/// USD per million tokens of one model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Price {
    /// Prompt (input) tokens.
    pub input: f64,
    /// Completion (output) tokens.
    pub output: f64,
}

impl Price {
    /// The cost of `prompt` and `completion` tokens, USD.
    pub(crate) fn cost(self, prompt: u64, completion: u64) -> f64 {
        (prompt as f64 * self.input + completion as f64 * self.output) / 1e6
    }
}

/// A price table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PriceTable {
    /// The day the prices were read.
    pub date: String,
    /// Where they come from.
    #[serde(default)]
    pub source: String,
    /// By model name as sent to the server.
    pub models: BTreeMap<String, Price>,
}

impl PriceTable {
    /// The built-in table.
    pub(crate) fn builtin() -> Self {
        toml::from_str(BUILTIN).expect("the built-in price table is valid TOML")
    }

    /// A table from a TOML file of the built-in table's shape.
    pub(crate) fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the price table {}", path.display()))?;
        let table: Self = toml::from_str(&text)
            .with_context(|| format!("in the price table {}", path.display()))?;
        for (model, p) in &table.models {
            let valid =
                |price: f64| price.is_finite() && (0.0..=MAX_PRICE_USD_PER_MTOK).contains(&price);
            if !(valid(p.input) && valid(p.output)) {
                bail!(
                    "{}: models.{model:?} must have non-negative input and output prices of at \
                     most {MAX_PRICE_USD_PER_MTOK} (USD per million tokens), got input = {:?}, \
                     output = {:?}",
                    path.display(),
                    p.input,
                    p.output
                );
            }
        }
        Ok(table)
    }

    /// The price of `model`: an exact name, else the longest table name that `model` starts
    /// with followed by `-` (dated snapshots such as `gpt-4.1-mini-2025-04-14`).
    pub(crate) fn price(&self, model: &str) -> Option<Price> {
        if let Some(p) = self.models.get(model) {
            return Some(*p);
        }
        self.models
            .iter()
            .filter(|(name, _)| {
                model.len() > name.len()
                    && model.starts_with(name.as_str())
                    && model.as_bytes()[name.len()] == b'-'
            })
            .max_by_key(|(name, _)| name.len())
            .map(|(_, p)| *p)
    }
}

/// The cost of an episode's tokens: `Some(0)` when it made no VLM request, `None` (unknown)
/// when it did and the model has no price, when a server reported an unusable token count,
/// or when the figure is not a finite amount up to [`MAX_EPISODE_COST_USD`].
pub(crate) fn episode_cost(price: Option<Price>, stats: &EpisodeStats) -> Option<f64> {
    if stats.vlm_requests == 0 {
        return Some(0.0);
    }
    if stats.unusable_token_counts > 0 {
        return None;
    }
    let cost = price?.cost(stats.prompt_tokens, stats.completion_tokens);
    (cost.is_finite() && (0.0..=MAX_EPISODE_COST_USD).contains(&cost)).then_some(cost)
}

/// The expected requests, tokens and cost of a run of `episodes` episodes with `settings`, from
/// the per-step averages of the finished episodes `pilot` (of the run directory `from`).
pub(crate) fn estimate(
    pilot: &[super::results::EpisodeLine],
    from: &Path,
    settings: &super::settings::EvalSettings,
    episodes: usize,
) -> anyhow::Result<String> {
    use std::fmt::Write as _;
    let done: Vec<_> = pilot.iter().filter(|l| l.error.is_none() && l.steps > 0).collect();
    if done.is_empty() {
        bail!(
            "--estimate-from {}: no finished episode to measure (run a short pilot first, e.g. \
             the same options with --limit 5 --out pilot)",
            from.display()
        );
    }
    let steps: f64 = done.iter().map(|l| f64::from(l.steps)).sum();
    let per_step = |f: &dyn Fn(&super::results::EpisodeLine) -> f64| {
        done.iter().map(|l| f(l)).sum::<f64>() / steps
    };
    let vlm = per_step(&|l| f64::from(l.stats.vlm_requests));
    let tag = per_step(&|l| f64::from(l.stats.tag_requests));
    let prompt = per_step(&|l| l.stats.prompt_tokens as f64);
    let completion = per_step(&|l| l.stats.completion_tokens as f64);
    let mean_steps = (steps / done.len() as f64).min(f64::from(settings.agent.max_steps));
    let n = episodes as f64;
    let max_steps = f64::from(settings.agent.max_steps);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "estimate for {episodes} episodes from {} pilot episodes in {} ({:.1} steps per episode; \
         at most {max_steps} steps)",
        done.len(),
        from.display(),
        mean_steps
    );
    let _ = writeln!(out, "{:<22} {:>16} {:>16}", "", "expected", "at most");
    let row = |out: &mut String, name: &str, per: f64| {
        let _ = writeln!(
            out,
            "{name:<22} {:>16.0} {:>16.0}",
            per * mean_steps * n,
            per * max_steps * n
        );
    };
    row(&mut out, "VLM requests", vlm);
    row(&mut out, "tagging requests", tag);
    row(&mut out, "prompt tokens", prompt);
    row(&mut out, "completion tokens", completion);
    match settings.price {
        Some(p) => {
            let cost = |s: f64| p.cost((prompt * s * n) as u64, (completion * s * n) as u64);
            let _ = writeln!(
                out,
                "{:<22} {:>16} {:>16}   (prices of {})",
                "cost (USD)",
                format!("{:.2}", cost(mean_steps)),
                format!("{:.2}", cost(max_steps)),
                settings.prices.date
            );
        }
        None => {
            let _ =
                writeln!(out, "cost (USD)             unknown: the model has no price (--prices)");
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn costs_are_per_million_tokens() {
        let p = Price { input: 0.40, output: 1.60 };
        // 1,000,000 prompt tokens at $0.40 + 250,000 completion tokens at $1.60 = $0.80.
        assert!((p.cost(1_000_000, 250_000) - 0.80).abs() < 1e-12);
        let stats = |requests: u32, prompt: u64, completion: u64| EpisodeStats {
            vlm_requests: requests,
            prompt_tokens: prompt,
            completion_tokens: completion,
            ..EpisodeStats::default()
        };
        assert_eq!(episode_cost(None, &stats(0, 0, 0)), Some(0.0));
        assert_eq!(episode_cost(None, &stats(3, 10, 10)), None, "unknown is never zero");
        // 2,000 × $0.40 / 10⁶ + 100 × $1.60 / 10⁶ = $0.0008 + $0.00016.
        assert!((episode_cost(Some(p), &stats(1, 2_000, 100)).unwrap() - 0.00096).abs() < 1e-12);
    }

    #[test]
    fn absurd_counts_make_the_cost_unknown_never_a_garbage_figure() {
        let p = Price { input: 0.40, output: 1.60 };
        let unusable = EpisodeStats {
            vlm_requests: 2,
            prompt_tokens: 700,
            unusable_token_counts: 1,
            ..EpisodeStats::default()
        };
        assert_eq!(episode_cost(Some(p), &unusable), None);
        // u64::MAX prompt tokens at $0.40 per million is about $7.4 × 10¹², far above the cap.
        let saturated =
            EpisodeStats { vlm_requests: 1, prompt_tokens: u64::MAX, ..EpisodeStats::default() };
        assert_eq!(episode_cost(Some(p), &saturated), None);
        let top = Price { input: MAX_PRICE_USD_PER_MTOK, output: MAX_PRICE_USD_PER_MTOK };
        let at_cap =
            EpisodeStats { vlm_requests: 1, prompt_tokens: 100_000_000, ..EpisodeStats::default() };
        // 10⁸ tokens × $10⁴ / 10⁶ = $10⁶: exactly the cap, still a figure.
        assert_eq!(episode_cost(Some(top), &at_cap), Some(MAX_EPISODE_COST_USD));
        let over = EpisodeStats { prompt_tokens: 100_000_001, ..at_cap };
        assert_eq!(episode_cost(Some(top), &over), None);
    }

    #[test]
    fn the_builtin_table_is_dated_and_matches_snapshots() {
        let t = PriceTable::builtin();
        assert!(!t.date.is_empty());
        assert_eq!(t.price("gpt-4.1-mini"), Some(Price { input: 0.40, output: 1.60 }));
        assert_eq!(t.price("gpt-4.1-mini-2025-04-14"), t.price("gpt-4.1-mini"));
        assert_eq!(t.price("gpt-4.1-2025-04-14"), t.price("gpt-4.1"));
        assert_eq!(t.price("Qwen/Qwen3-VL-4B-Instruct"), None);
        assert_eq!(t.price("gpt-4.1x"), None);
    }

    #[test]
    fn a_table_file_is_checked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.toml");
        std::fs::write(&path, "date = \"2026-12-01\"\n[models.local]\ninput = 0.0\noutput = 0.0\n")
            .unwrap();
        let t = PriceTable::load(&path).unwrap();
        assert_eq!(t.price("local").map(|p| p.cost(5, 5)), Some(0.0));
        std::fs::write(&path, "date = \"x\"\n[models.m]\ninput = -1.0\noutput = 0.0\n").unwrap();
        let err = format!("{:#}", PriceTable::load(&path).unwrap_err());
        assert!(err.contains("models.\"m\"") && err.contains("non-negative"), "{err}");
        std::fs::write(&path, "date = \"x\"\n[models.m]\ninput = 1.0\noutput = 1e300\n").unwrap();
        let err = format!("{:#}", PriceTable::load(&path).unwrap_err());
        assert!(err.contains("models.\"m\"") && err.contains("output = 1e300"), "{err}");
    }
}
