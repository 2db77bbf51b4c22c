//! The service's own accept loop and connection driver: what `axum::serve` does not offer.
//!
//! - A cap on open connections: one past it is answered `503` and closed at once, so the
//!   listener keeps draining its backlog and a client learns why.
//! - A header timeout (from a request's first byte until its headers are complete) and an idle
//!   timeout (a keep-alive connection with no request); hyper's own header timer also runs while
//!   a connection is idle, so both are kept here, from what the connection reads. The body
//!   timeout is the body reader's (`body.rs`).
//! - Accept errors (out of file descriptors, say) back off instead of spinning or ending the loop.
//! - A shutdown with a deadline: connections without a request in progress close at once, those
//!   with one may finish it until the deadline, then every connection still open is dropped.

use std::future::Future;
use std::io;
use std::pin::Pin;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::task::{Context, Poll};
use std::time::Duration;

use axum::Router;
use hyper::body::Incoming;
use hyper_util::rt::TokioIo;
use hyper_util::service::TowerToHyperService;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Semaphore, watch};
use tokio::task::JoinSet;
use tokio::time::Instant;

use super::metrics::{CloseReason, Metrics};

/// The connection limits (flags, checked at start).
#[derive(Debug, Clone, Copy)]
pub(super) struct ConnLimits {
    /// From a request's first byte to the end of its headers.
    pub header_timeout: Duration,
    /// A keep-alive connection with no request in progress.
    pub idle_timeout: Duration,
    /// Connections open at once.
    pub max_connections: usize,
}

/// The longest an accept back-off grows to.
const MAX_BACKOFF: Duration = Duration::from_secs(1);

/// The first back-off after a failed accept.
const FIRST_BACKOFF: Duration = Duration::from_millis(10);

/// What is answered past the connection cap, without reading the request.
const REFUSAL: &[u8] = b"HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\n\
connection: close\r\nretry-after: 1\r\ncontent-length: 118\r\n\r\n\
{\"error\":{\"status\":503,\"code\":\"too_many_connections\",\"message\":\"the service's --max-connections are open; try again\"}}";

/// Open connections, for the `/metrics` gauge.
#[derive(Debug, Default)]
pub(super) struct OpenConnections(AtomicUsize);

impl OpenConnections {
    /// Connections open now.
    pub(super) fn get(&self) -> usize {
        self.0.load(Ordering::Relaxed)
    }
}

/// Counts a connection while it lives.
struct Open(Arc<OpenConnections>);

impl Open {
    fn new(open: &Arc<OpenConnections>) -> Self {
        open.0.fetch_add(1, Ordering::Relaxed);
        Self(Arc::clone(open))
    }
}

impl Drop for Open {
    fn drop(&mut self) {
        self.0.0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// Serves `router` on `listener` until `shutdown` resolves, then stops accepting and closes the
/// connections as the module says; returns once every connection is closed or `deadline` (from
/// the start of the shutdown) has passed, with the number dropped at the deadline.
pub(super) async fn serve(
    listener: TcpListener,
    router: Router,
    limits: ConnLimits,
    metrics: Arc<Metrics>,
    open: Arc<OpenConnections>,
    shutdown: impl Future<Output = ()>,
    deadline: Duration,
) -> usize {
    let permits = Arc::new(Semaphore::new(limits.max_connections));
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut connections = JoinSet::new();
    let mut backoff = Duration::ZERO;
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        let accepted = tokio::select! {
            () = &mut shutdown => break,
            accepted = listener.accept() => accepted,
            // Finished connections are reaped as they end, so the set stays the open ones.
            Some(_) = connections.join_next(), if !connections.is_empty() => continue,
        };
        match accepted {
            Ok((stream, _peer)) => {
                backoff = Duration::ZERO;
                let Ok(permit) = Arc::clone(&permits).try_acquire_owned() else {
                    metrics.connection_refused();
                    refuse(&stream);
                    continue;
                };
                if let Err(e) = stream.set_nodelay(true) {
                    tracing::debug!("TCP_NODELAY not set on a connection: {e}");
                }
                let (router, metrics, stop) =
                    (router.clone(), Arc::clone(&metrics), stop_rx.clone());
                let open = Open::new(&open);
                connections.spawn(async move {
                    drive(stream, router, limits, &metrics, stop).await;
                    drop((permit, open));
                });
            }
            Err(e) if is_per_connection(&e) => {
                tracing::debug!("a connection failed before it was accepted: {e}");
            }
            Err(e) => {
                metrics.accept_error();
                backoff = (backoff * 2).clamp(FIRST_BACKOFF, MAX_BACKOFF);
                tracing::warn!(
                    "accepting a connection failed ({e}); trying again in {} ms",
                    backoff.as_millis()
                );
                tokio::select! {
                    () = &mut shutdown => break,
                    () = tokio::time::sleep(backoff) => {}
                }
            }
        }
    }
    drop(listener);
    let _ = stop_tx.send(true);
    let until = Instant::now() + deadline;
    let drained =
        tokio::time::timeout_at(until, async { while connections.join_next().await.is_some() {} })
            .await
            .is_ok();
    if drained {
        return 0;
    }
    let left = connections.len();
    connections.abort_all();
    while connections.join_next().await.is_some() {}
    for _ in 0..left {
        metrics.connection_closed(CloseReason::Shutdown);
    }
    left
}

/// Whether an accept error concerns only the connection being accepted (the peer reset it
/// before it was accepted), not the listener or the process's resources.
fn is_per_connection(error: &io::Error) -> bool {
    matches!(
        error.kind(),
        io::ErrorKind::ConnectionAborted
            | io::ErrorKind::ConnectionReset
            | io::ErrorKind::ConnectionRefused
            | io::ErrorKind::Interrupted
    )
}

/// Answers 503 without waiting (what the socket takes at once) and closes the connection.
fn refuse(stream: &TcpStream) {
    if let Err(e) = stream.try_write(REFUSAL) {
        tracing::debug!("the refusal of a connection over the cap was not sent: {e}");
    }
}

/// Where a connection is, for its timeouts.
#[derive(Debug, Clone, Copy)]
struct Phase {
    /// Requests in progress (handler running or answer not yet handed to hyper).
    requests: u32,
    /// Whether bytes of a next request arrived while no request was in progress.
    reading_head: bool,
    /// When the connection became idle, or when the head's first byte arrived.
    since: Instant,
}

/// A connection's phase, shared by its reader, its service and its driver.
#[derive(Debug)]
struct Activity(Mutex<Phase>);

impl Activity {
    fn new() -> Self {
        Self(Mutex::new(Phase { requests: 0, reading_head: false, since: Instant::now() }))
    }

    fn with<T>(&self, f: impl FnOnce(&mut Phase) -> T) -> T {
        f(&mut self.0.lock().unwrap_or_else(PoisonError::into_inner))
    }

    /// Bytes arrived.
    fn read(&self) {
        self.with(|p| {
            if p.requests == 0 && !p.reading_head {
                p.reading_head = true;
                p.since = Instant::now();
            }
        });
    }

    /// A request's headers are in: its handler starts.
    fn begin(self: &Arc<Self>) -> InRequest {
        self.with(|p| {
            p.requests = p.requests.saturating_add(1);
            p.reading_head = false;
        });
        InRequest(Arc::clone(self))
    }

    /// Whether a request is in progress.
    fn busy(&self) -> bool {
        self.with(|p| p.requests > 0)
    }

    /// When the connection's current timeout ends and which it is; `None` while a request is in
    /// progress (its body has its own timeout, and its handler may take long on purpose).
    fn deadline(&self, limits: &ConnLimits) -> Option<(Instant, CloseReason)> {
        self.with(|p| {
            if p.requests > 0 {
                None
            } else if p.reading_head {
                Some((p.since + limits.header_timeout, CloseReason::HeaderTimeout))
            } else {
                Some((p.since + limits.idle_timeout, CloseReason::IdleTimeout))
            }
        })
    }
}

/// A request in progress; ends (the connection is idle again) when dropped.
struct InRequest(Arc<Activity>);

impl Drop for InRequest {
    fn drop(&mut self) {
        self.0.with(|p| {
            p.requests = p.requests.saturating_sub(1);
            if p.requests == 0 {
                p.reading_head = false;
                p.since = Instant::now();
            }
        });
    }
}

/// A TCP stream that tells its connection's [`Activity`] when bytes arrive.
struct Tracked {
    stream: TcpStream,
    activity: Arc<Activity>,
}

impl AsyncRead for Tracked {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let polled = Pin::new(&mut self.stream).poll_read(cx, buf);
        if buf.filled().len() > before {
            self.activity.read();
        }
        polled
    }
}

impl AsyncWrite for Tracked {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.stream).poll_write(cx, buf)
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.stream).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }
}

/// Serves one connection until it ends, times out, or the shutdown closes it.
async fn drive(
    stream: TcpStream,
    router: Router,
    limits: ConnLimits,
    metrics: &Metrics,
    mut stop: watch::Receiver<bool>,
) {
    let activity = Arc::new(Activity::new());
    let io = TokioIo::new(Tracked { stream, activity: Arc::clone(&activity) });
    let tower = TowerToHyperService::new(router);
    let service = {
        let activity = Arc::clone(&activity);
        hyper::service::service_fn(move |request: hyper::Request<Incoming>| {
            let in_request = activity.begin();
            let answer = hyper::service::Service::call(&tower, request);
            async move {
                let answer = answer.await;
                drop(in_request);
                answer
            }
        })
    };
    let mut builder = hyper::server::conn::http1::Builder::new();
    // The header timeout is kept here (see the module's header): hyper's would also end idle
    // keep-alive connections after the header timeout.
    builder.header_read_timeout(None).keep_alive(true).max_headers(64);
    let connection = builder.serve_connection(io, service);
    let mut connection = std::pin::pin!(connection);
    // Once a timeout or the shutdown has asked the connection to close: when it is dropped if
    // it has not closed by then (a client that never reads its answer, say).
    let mut closing: Option<(Instant, CloseReason)> = None;
    let mut stopping = false;
    loop {
        // The phase can change while this waits (bytes arrive, a request starts or ends), so
        // it looks again after the shorter timeout at the latest: a deadline that started
        // since is never later than that, and is then waited for exactly.
        let recheck = Instant::now() + limits.header_timeout.min(limits.idle_timeout);
        let (wake, reason) = match closing {
            Some(at) => at,
            None => match activity.deadline(&limits) {
                Some((deadline, reason)) => (deadline.min(recheck), reason),
                None => (recheck, CloseReason::IdleTimeout),
            },
        };
        tokio::select! {
            result = connection.as_mut() => {
                if let Err(e) = result {
                    tracing::debug!("a connection ended with an error: {e}");
                }
                if let Some((_, reason)) = closing {
                    metrics.connection_closed(reason);
                }
                return;
            }
            () = tokio::time::sleep_until(wake) => {
                if closing.is_some() {
                    metrics.connection_closed(reason);
                    return;
                }
                let Some((deadline, reason)) = activity.deadline(&limits) else { continue };
                if Instant::now() < deadline {
                    continue;
                }
                if reason == CloseReason::HeaderTimeout {
                    // Half-sent headers: nothing to answer, the connection is dropped.
                    metrics.connection_closed(reason);
                    return;
                }
                connection.as_mut().graceful_shutdown();
                closing = Some((Instant::now() + limits.header_timeout, reason));
            }
            changed = stop.changed(), if !stopping => {
                stopping = true;
                if changed.is_err() || !activity.busy() {
                    // No request in progress: nothing is owed to this client.
                    metrics.connection_closed(CloseReason::Shutdown);
                    return;
                }
                // The request in progress may finish (until the shutdown deadline); no other
                // starts on this connection.
                connection.as_mut().graceful_shutdown();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_refusal_is_a_complete_http_answer() {
        let text = std::str::from_utf8(REFUSAL).unwrap();
        let (head, body) = text.split_once("\r\n\r\n").unwrap();
        let length: usize =
            head.lines().find_map(|l| l.strip_prefix("content-length: ")).unwrap().parse().unwrap();
        assert_eq!(body.len(), length);
        let value: serde_json::Value = serde_json::from_str(body).unwrap();
        assert_eq!(value["error"]["code"], "too_many_connections");
    }

    #[test]
    fn a_connection_times_out_by_phase() {
        let limits = ConnLimits {
            header_timeout: Duration::from_secs(2),
            idle_timeout: Duration::from_secs(7),
            max_connections: 1,
        };
        let activity = Arc::new(Activity::new());
        let start = activity.with(|p| p.since);
        assert_eq!(
            activity.deadline(&limits),
            Some((start + Duration::from_secs(7), CloseReason::IdleTimeout))
        );
        activity.read();
        let head = activity.with(|p| p.since);
        assert_eq!(
            activity.deadline(&limits),
            Some((head + limits.header_timeout, CloseReason::HeaderTimeout))
        );
        // More bytes of the same head do not extend its deadline.
        activity.read();
        assert_eq!(activity.with(|p| p.since), head);
        let request = activity.begin();
        assert!(activity.busy());
        assert_eq!(activity.deadline(&limits), None);
        // Bytes read while a request runs (its body) are not a new head.
        activity.read();
        drop(request);
        let (deadline, reason) = activity.deadline(&limits).unwrap();
        assert_eq!(reason, CloseReason::IdleTimeout);
        assert!(deadline >= head + limits.idle_timeout);
    }
}
