//! The live view (feature `live`): the Foxglove SDK's WebSocket server streaming the topics of a
//! recording while an episode runs. Open Foxglove → "Open connection" → `ws://ADDR`.
//!
//! **One episode at a time**: the first episode to start while none is streamed is streamed,
//! from its first step to its last; the next one to start after it ends is streamed next, and
//! the session is cleared then (clients reset their state, and the episode's time starts at 0
//! again). Other episodes in flight are not streamed and cost nothing. Depth and the
//! navigability mask are on by default (a recording's [`RecordingOptions`] say).
//!
//! The server's messages go out through the SDK's own runtime and per-client queues: a slow or
//! absent client never blocks an episode (the SDK drops what a client's queue cannot hold).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};

use foxglove::{Context, WebSocketServer, WebSocketServerHandle};
use rememnav_geometry::Observation;

use super::error::RecordingError;
use super::recorder::{Channels, Publisher, RecordingOptions};
use crate::record::StepRecord;

/// A running live view.
pub struct LiveView {
    /// Kept alive with the server: dropping it disconnects the channels.
    _context: Arc<Context>,
    server: WebSocketServerHandle,
    channels: Arc<Channels>,
    options: RecordingOptions,
    addr: SocketAddr,
    /// The episode being streamed.
    streaming: Mutex<Option<String>>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView")
            .field("addr", &self.addr)
            .field("streaming", &self.streaming)
            .finish_non_exhaustive()
    }
}

impl LiveView {
    /// The default options of a live view: depth and the navigability mask on.
    pub fn default_options() -> RecordingOptions {
        RecordingOptions { depth: true, navigability: true, ..RecordingOptions::default() }
    }

    /// Starts the server on `addr` (port 0 picks a free port; [`LiveView::local_addr`] says
    /// which). Call it outside an async context: the SDK starts its own runtime.
    ///
    /// # Errors
    /// [`RecordingError::Sdk`] when the server cannot bind or start.
    pub fn start(addr: SocketAddr, options: RecordingOptions) -> Result<Arc<Self>, RecordingError> {
        let label = PathBuf::from(format!("live view ws://{addr}"));
        let sdk = |e: foxglove::FoxgloveError| RecordingError::Sdk {
            path: label.clone(),
            message: e.to_string(),
        };
        let context = Context::new();
        let channels = Arc::new(Channels::new(&context, options).map_err(sdk)?);
        let server = WebSocketServer::new()
            .name(format!("rememnav {}", env!("CARGO_PKG_VERSION")))
            .context(&context)
            .bind(addr.ip().to_string(), addr.port())
            .start_blocking()
            .map_err(sdk)?;
        let addr = SocketAddr::new(addr.ip(), server.port());
        Ok(Arc::new(Self {
            _context: context,
            server,
            channels,
            options,
            addr,
            streaming: Mutex::new(None),
        }))
    }

    /// The address the server listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The episode being streamed, if any.
    pub fn streaming(&self) -> Option<String> {
        self.streaming.lock().unwrap_or_else(PoisonError::into_inner).clone()
    }

    /// A stream of `episode_id`'s steps when no other episode is streamed (`None` otherwise).
    /// The episode is streamed until the returned value is dropped.
    pub fn episode(self: &Arc<Self>, episode_id: &str) -> Option<LiveEpisode> {
        let mut slot = self.streaming.lock().unwrap_or_else(PoisonError::into_inner);
        if slot.is_some() {
            return None;
        }
        *slot = Some(episode_id.to_owned());
        drop(slot);
        // Clients reset their state: the new episode's time starts at 0 again.
        self.server.clear_session(Some(format!("rememnav {episode_id}")));
        let label = PathBuf::from(format!("live view ws://{} ({episode_id})", self.addr));
        Some(LiveEpisode {
            live: Arc::clone(self),
            publisher: Publisher::new(Arc::clone(&self.channels), self.options, label),
        })
    }
}

/// One episode streamed by a [`LiveView`]; dropping it frees the view for the next episode.
pub struct LiveEpisode {
    live: Arc<LiveView>,
    publisher: Publisher,
}

impl std::fmt::Debug for LiveEpisode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveEpisode").field("live", &self.live).finish_non_exhaustive()
    }
}

impl LiveEpisode {
    /// Streams one step, as [`super::EpisodeRecorder::record_step`] records it.
    ///
    /// # Errors
    /// As [`super::EpisodeRecorder::record_step`].
    pub fn record_step(
        &mut self,
        observation: &Observation,
        record: &StepRecord,
    ) -> Result<(), RecordingError> {
        self.publisher.publish(observation, record)
    }
}

impl Drop for LiveEpisode {
    fn drop(&mut self) {
        *self.live.streaming.lock().unwrap_or_else(PoisonError::into_inner) = None;
    }
}
