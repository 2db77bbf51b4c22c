//! `rememnav serve`: the agent as an HTTP service. A robot, habitat-lab in another process or a
//! simulator in another language sends its six RGB-D views and pose each step and gets the
//! next action back; the service owns each episode's memory and goal buffer and the calls to
//! the VLM and RAM servers. The API is `crates/cli/openapi.json` (also served at
//! `/openapi.json`); docs/service.md walks through it.

mod api;
mod body;
mod decode;
mod error;
mod lift;
mod metrics;
mod pool;
mod routes;
mod state;

use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, bail};
use axum::serve::ListenerExt;
use rememnav_agent::AgentConfig;
use rememnav_sim::SimConfig;
use serde_json::json;

use super::eval::{BackendSettings, load_backend_file, print_stdout};
use crate::cli::{ReasonerChoice, ServeArgs, TaggerChoice};

/// Refuses limits out of their ranges.
fn check_limits(args: &ServeArgs) -> anyhow::Result<()> {
    if args.max_body_mib == 0 || args.max_body_mib > 4096 {
        bail!("--max-body-mib expects 1 to 4096 MiB, got {}", args.max_body_mib);
    }
    if args.buffer_pool_mib > 1 << 20 {
        bail!("--buffer-pool-mib expects 0 to 1048576 MiB, got {}", args.buffer_pool_mib);
    }
    if args.max_image_side == 0 || args.max_image_side > 16_384 {
        bail!("--max-image-side expects 1 to 16384 px, got {}", args.max_image_side);
    }
    if args.max_episodes == 0 {
        bail!("--max-episodes expects at least 1 episode, got 0");
    }
    if args.idle_timeout_s == 0 {
        bail!("--idle-timeout-s expects at least 1 second, got 0");
    }
    Ok(())
}

/// Runs the service until SIGTERM or Ctrl-C.
pub(crate) fn run(args: &ServeArgs, quiet: bool) -> anyhow::Result<()> {
    if args.print_openapi {
        return print_stdout(routes::OPENAPI);
    }
    let file = match &args.config {
        Some(path) => load_backend_file(path)?,
        None => super::eval::FileConfig::default(),
    };
    let backends = BackendSettings::resolve(&args.backends, &file, args.seed.or(file.seed()))?;
    check_limits(args)?;
    let token = match &args.token_env {
        Some(var) => match std::env::var(var) {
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
        "buffer_pool_mib": args.buffer_pool_mib,
        "max_image_side_px": args.max_image_side,
        "max_episodes": args.max_episodes,
        "idle_timeout_s": args.idle_timeout_s,
    });
    let max_body = args.max_body_mib << 20;
    let service = Arc::new(routes::Service {
        registry: state::Registry::new(args.max_episodes),
        metrics: metrics::Metrics::default(),
        reasoner,
        tagger,
        agent,
        camera: (sim.intrinsics, sim.mount),
        token,
        max_body_bytes: max_body,
        pools: pool::Pools::new(args.buffer_pool_mib << 20),
        max_image_side_px: args.max_image_side,
        record_dir: args.record_dir.clone(),
        needs_semantics: backends.reasoner == ReasonerChoice::Oracle
            || backends.tagger == TaggerChoice::Oracle,
        settings,
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("rememnav-serve")
        .build()
        .context("starting the service's runtime")?;
    let idle = Duration::from_secs(args.idle_timeout_s);
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(args.addr)
            .await
            .with_context(|| format!("binding {}", args.addr))?;
        let addr = listener.local_addr().context("reading the bound address")?;
        // Scripts and tests read this line to find a port picked with `--addr …:0`.
        print_stdout(&format!("listening on http://{addr}\n"))?;
        if !quiet && !addr.ip().is_loopback() && service.token.is_none() {
            tracing::warn!("{addr} is not loopback and no --token-env is set: anyone who can reach it drives the agent");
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
        // Answers leave at once instead of waiting on Nagle's algorithm.
        let listener = listener.tap_io(|tcp| {
            if let Err(e) = tcp.set_nodelay(true) {
                tracing::debug!("TCP_NODELAY not set on a connection: {e}");
            }
        });
        axum::serve(listener, routes::router(Arc::clone(&service), max_body))
            .with_graceful_shutdown(shutdown_signal())
            .await
            .context("serving")?;
        expiry.abort();
        // Requests in flight have finished; recordings of live episodes end here.
        service.registry.drain("shutdown");
        tracing::info!("stopped");
        anyhow::Ok(())
    })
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
