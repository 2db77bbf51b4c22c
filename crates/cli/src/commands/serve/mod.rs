//! `rememnav serve`: the agent as an HTTP service. A robot, habitat-lab in another process or a
//! simulator in another language sends its six RGB-D views and pose each step and gets the
//! next action back; the service owns each episode's memory and goal buffer and the calls to
//! the VLM and RAM servers. The API is `crates/cli/openapi.json` (also served at
//! `/openapi.json`); docs/service.md walks through it.

mod api;
mod body;
mod bounded;
mod budget;
mod conn;
mod decode;
mod error;
pub(crate) mod fuzzing;
mod lift;
mod metrics;
mod openapi;
mod pool;
mod routes;
mod state;

use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, bail};
use rememnav_agent::AgentConfig;
use rememnav_sim::SimConfig;
use serde_json::json;

use super::eval::args::resolve_backends;
use super::eval::print_stdout;
use crate::cli::{ReasonerChoice, ServeArgs, TaggerChoice};
use crate::eval::settings::{FileConfig, load_backend_file};

/// The longest bearer token accepted, bytes (the comparison pads to this length).
const MAX_TOKEN_BYTES: usize = routes::MAX_TOKEN_BYTES;

/// `value` within `range`, or an error naming `flag` and its unit.
fn in_range<T: PartialOrd + std::fmt::Display + Copy>(
    flag: &str,
    value: T,
    range: std::ops::RangeInclusive<T>,
    unit: &str,
) -> anyhow::Result<()> {
    if !range.contains(&value) {
        bail!("{flag} expects {} to {} {unit}, got {value}", range.start(), range.end());
    }
    Ok(())
}

/// Refuses limits out of their ranges.
fn check_limits(args: &ServeArgs) -> anyhow::Result<()> {
    in_range("--max-body-mib", args.max_body_mib, 1..=4096, "MiB")?;
    in_range("--buffer-pool-mib", args.buffer_pool_mib, 0..=1 << 20, "MiB")?;
    in_range("--max-image-side", args.max_image_side, 1..=16_384, "px")?;
    in_range("--max-episodes", args.max_episodes, 1..=1 << 20, "episodes")?;
    in_range("--idle-timeout-s", args.idle_timeout_s, 1..=30 * 86_400, "seconds")?;
    in_range("--max-connections", args.max_connections, 1..=65_536, "connections")?;
    in_range("--header-timeout-s", args.header_timeout_s, 1..=3600, "seconds")?;
    in_range("--body-timeout-s", args.body_timeout_s, 1..=3600, "seconds")?;
    in_range("--connection-idle-timeout-s", args.connection_idle_timeout_s, 1..=3600, "seconds")?;
    in_range("--shutdown-timeout-s", args.shutdown_timeout_s, 1..=3600, "seconds")?;
    in_range("--body-budget-mib", args.body_budget_mib, 1..=1 << 20, "MiB")?;
    if args.body_budget_mib < args.max_body_mib {
        bail!(
            "--body-budget-mib {} is below --max-body-mib {}: the largest body could never be read",
            args.body_budget_mib,
            args.max_body_mib
        );
    }
    in_range("--max-step-decode-mib", args.max_step_decode_mib, 1..=65_536, "MiB")?;
    in_range("--decode-budget-mib", args.decode_budget_mib, 1..=1 << 20, "MiB")?;
    if args.decode_budget_mib < args.max_step_decode_mib {
        bail!(
            "--decode-budget-mib {} is below --max-step-decode-mib {}: no step could ever decode",
            args.decode_budget_mib,
            args.max_step_decode_mib
        );
    }
    Ok(())
}

/// Runs the service until SIGTERM or Ctrl-C.
pub(crate) fn run(args: &ServeArgs, quiet: bool) -> anyhow::Result<()> {
    if args.print_openapi {
        return print_stdout(&openapi::DOCUMENT);
    }
    let file = match &args.config {
        Some(path) => load_backend_file(path)?,
        None => FileConfig::default(),
    };
    let backends = resolve_backends(&args.backends, &file, args.seed.or(file.seed()))?;
    check_limits(args)?;
    let token = match &args.token_env {
        Some(var) => match std::env::var(var) {
            Ok(token) if token.trim().len() > MAX_TOKEN_BYTES => bail!(
                "--token-env {var}: the token is {} bytes; at most {MAX_TOKEN_BYTES}",
                token.trim().len()
            ),
            Ok(token) if !token.trim().is_empty() => Some(token.trim().to_owned()),
            _ => bail!(
                "--token-env {var}: the variable is unset or empty; export the token, or drop \
                 --token-env to serve without authentication"
            ),
        },
        None => None,
    };
    let mut agent = AgentConfig::default();
    agent.modules.semantic_grounding = backends.tagger != TaggerChoice::None;
    let (reasoner, tagger) = backends.build(true)?;
    let sim = SimConfig::default();
    let settings = json!({
        "reasoner": reasoner.info(),
        "tagger": tagger.as_ref().map(|t| t.info()),
        "auth": token.is_some(),
        "max_body_mib": args.max_body_mib,
        "body_budget_mib": args.body_budget_mib,
        "buffer_pool_mib": args.buffer_pool_mib,
        "max_image_side_px": args.max_image_side,
        "max_episodes": args.max_episodes,
        "idle_timeout_s": args.idle_timeout_s,
        "max_connections": args.max_connections,
        "header_timeout_s": args.header_timeout_s,
        "body_timeout_s": args.body_timeout_s,
        "connection_idle_timeout_s": args.connection_idle_timeout_s,
        "shutdown_timeout_s": args.shutdown_timeout_s,
        "max_step_decode_mib": args.max_step_decode_mib,
        "decode_budget_mib": args.decode_budget_mib,
    });
    // Before the service's runtime: the SDK's server starts its own.
    let live = crate::commands::eval::start_live(&args.live)?;
    let max_body = args.max_body_mib << 20;
    let body_timeout = Duration::from_secs(args.body_timeout_s);
    let open = Arc::new(conn::OpenConnections::default());
    let service = Arc::new(routes::Service {
        registry: state::Registry::new(args.max_episodes),
        metrics: Arc::new(metrics::Metrics::new()),
        reasoner,
        tagger,
        agent,
        camera: (sim.intrinsics, sim.mount),
        token: token.map(|t| routes::Token::new(t.as_bytes())),
        live,
        body: body::BodyLimits { max_bytes: max_body, timeout: body_timeout },
        pools: pool::Pools::new(args.buffer_pool_mib << 20),
        max_image_side_px: args.max_image_side,
        record_dir: args.record_dir.clone(),
        needs_semantics: backends.reasoner == ReasonerChoice::Oracle
            || backends.tagger == TaggerChoice::Oracle,
        settings,
        body_budget: budget::BodyBudget::new(args.body_budget_mib << 20),
        decode_budget: budget::DecodeBudget::new(
            args.max_step_decode_mib << 20,
            args.decode_budget_mib << 20,
        ),
        steps_in_flight: Arc::new(state::StepsInFlight::default()),
        open_connections: Arc::clone(&open),
    });
    let limits = conn::ConnLimits {
        header_timeout: Duration::from_secs(args.header_timeout_s),
        idle_timeout: Duration::from_secs(args.connection_idle_timeout_s),
        max_connections: args.max_connections,
    };
    let shutdown_deadline = Duration::from_secs(args.shutdown_timeout_s);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("rememnav-serve")
        .build()
        .context("starting the service's runtime")?;
    let deadline = runtime.block_on(serve(args, service, limits, shutdown_deadline, quiet))?;
    // Blocking threads still running a step are not waited for past the deadline.
    let left = deadline.saturating_duration_since(tokio::time::Instant::now());
    runtime.shutdown_timeout(left);
    Ok(())
}

/// Binds `--addr`, serves until SIGTERM or Ctrl-C, then shuts down as `--shutdown-timeout-s`
/// says; returns the shutdown deadline.
async fn serve(
    args: &ServeArgs,
    service: Arc<routes::Service>,
    limits: conn::ConnLimits,
    shutdown_deadline: Duration,
    quiet: bool,
) -> anyhow::Result<tokio::time::Instant> {
    let idle = Duration::from_secs(args.idle_timeout_s);
    let open = Arc::clone(&service.open_connections);
    let listener = tokio::net::TcpListener::bind(args.addr)
        .await
        .with_context(|| format!("binding {}", args.addr))?;
    let addr = listener.local_addr().context("reading the bound address")?;
    // Scripts and tests read this line to find a port picked with `--addr …:0`.
    print_stdout(&format!("listening on http://{addr}\n"))?;
    if !quiet && !addr.ip().is_loopback() && service.token.is_none() {
        tracing::warn!(
            "{addr} is not loopback and no --token-env is set: anyone who can reach it drives the agent"
        );
    }
    let expiry = tokio::spawn({
        let service = Arc::clone(&service);
        async move {
            let period = (idle / 4).clamp(Duration::from_millis(250), Duration::from_secs(30));
            loop {
                tokio::time::sleep(period).await;
                let n = service.registry.expire(idle);
                if n > 0 {
                    service.metrics.expired(n);
                }
            }
        }
    });
    let router = routes::router(Arc::clone(&service));
    let stopping = Arc::new(std::sync::Mutex::new(None));
    let signal = {
        let stopping = Arc::clone(&stopping);
        async move {
            shutdown_signal().await;
            *stopping.lock().unwrap_or_else(std::sync::PoisonError::into_inner) =
                Some(tokio::time::Instant::now());
            tracing::info!(
                "stopping: requests in progress have {} s to finish",
                shutdown_deadline.as_secs()
            );
        }
    };
    let metrics = Arc::clone(&service.metrics);
    let dropped =
        conn::serve(listener, router, limits, metrics, open, signal, shutdown_deadline).await;
    expiry.abort();
    let began = stopping
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .unwrap_or_else(tokio::time::Instant::now);
    let deadline = began + shutdown_deadline;
    // A step whose connection was dropped still runs on its blocking thread, holding its
    // episode; it may finish (and its recording be finished) until the deadline.
    let steps_done =
        tokio::time::timeout_at(deadline, service.steps_in_flight.wait_idle()).await.is_ok();
    let unfinished = service.registry.drain("shutdown");
    if dropped > 0 || !steps_done || unfinished > 0 {
        tracing::warn!(
            "the shutdown deadline passed: {dropped} connections dropped, {unfinished} \
             recordings left unfinished (their steps still ran)"
        );
    }
    tracing::info!("stopped");
    anyhow::Ok(deadline)
}

/// Resolves on SIGTERM or Ctrl-C (SIGINT).
async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {}
        () = term => {}
    }
}
