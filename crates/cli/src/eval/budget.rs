//! The run's budget as a hard cap: one [`RequestGate`] (`--max-requests`, `--max-usd`) that
//! every HTTP attempt of the reasoner's and the tagger's clients passes, so that the requests
//! of episodes already in flight count against it too.

use std::sync::Arc;

use anyhow::Context as _;
use rememnav_agent::http::{RequestGate, TokenPrice};
use rememnav_agent::{ApiKey, HttpClient, OpenAiReasoner, RamTagger, Reasoner, Tagger};

use super::choices::{ReasonerChoice, TaggerChoice};
use super::settings::{BackendSettings, Backends, EvalSettings};

/// The gate of `settings`' budgets; `None` without one.
pub(crate) fn gate(settings: &EvalSettings) -> anyhow::Result<Option<Arc<RequestGate>>> {
    gate_of(settings, settings.max_requests, settings.max_usd)
        .context("invalid budget (--max-requests, --max-usd)")
}

/// A gate of `max_requests` and `max_usd` at `settings`' price (a run's budget, or a chunk's
/// lease of it); `None` without either.
pub(crate) fn gate_of(
    settings: &EvalSettings,
    max_requests: Option<u64>,
    max_usd: Option<f64>,
) -> anyhow::Result<Option<Arc<RequestGate>>> {
    if max_requests.is_none() && max_usd.is_none() {
        return Ok(None);
    }
    // Without a price (the oracle) nothing is billed, so there is no cost to cap.
    let price = settings
        .price
        .map(|p| TokenPrice { input_usd_per_mtok: p.input, output_usd_per_mtok: p.output });
    Ok(Some(Arc::new(RequestGate::new(max_requests, max_usd.zip(price))?)))
}

/// The backends of `backends`, their HTTP clients behind `gate` when there is one.
pub(crate) fn build_backends(
    backends: &BackendSettings,
    grounding: bool,
    gate: Option<&Arc<RequestGate>>,
) -> anyhow::Result<Backends> {
    let (reasoner, tagger) = backends.build(grounding)?;
    let Some(gate) = gate else { return Ok((reasoner, tagger)) };
    // The shared builder makes ungated clients; the HTTP backends are made again on gated ones
    // (a client is cheap to build, and no request has been sent yet).
    let reasoner: Arc<dyn Reasoner> = match backends.reasoner {
        ReasonerChoice::Oracle => reasoner,
        ReasonerChoice::OpenAi => {
            let config = backends.openai.clone();
            let key = ApiKey::from_env(&config.api_key_env);
            let http = HttpClient::new(&config.http)?.with_gate(Arc::clone(gate));
            Arc::new(
                OpenAiReasoner::with_client(config, key, http)
                    .context("setting up --reasoner openai")?,
            )
        }
    };
    let tagger: Option<Arc<dyn Tagger>> = match (tagger, backends.tagger) {
        (Some(_), TaggerChoice::Ram) => {
            let config = backends.ram.clone();
            let key = ApiKey::from_env(&config.api_key_env);
            let http = HttpClient::new(&config.http)?.with_gate(Arc::clone(gate));
            Some(Arc::new(
                RamTagger::with_client(config, key, http).context("setting up --tagger ram")?,
            ))
        }
        (tagger, _) => tagger,
    };
    Ok((reasoner, tagger))
}
