//! The live view (feature `live`): the Foxglove SDK's WebSocket server streaming the topics of a
//! recording while an episode runs. Open Foxglove → "Open connection" → `ws://ADDR`.
//!
//! **One episode at a time**: the first episode to start while none is streamed is streamed,
//! from its first step to its last; the next one to start after it ends is streamed next, and
//! the session is cleared then (clients reset their state, and the episode's time starts at 0
//! again). Other episodes in flight are not streamed and cost nothing. Depth and the
//! navigability mask are on by default (a recording's [`RecordingOptions`] say).
//!
//! **Images at a watchable rate**: the views, depth, panorama and action images of a step are
//! streamed when at least `1 / max_image_rate_hz` seconds have passed since the last step whose
//! images were (in any episode); transforms, the 3D scene, the decision and the log go out every
//! step. With a VLM (seconds a step) that is every step's images; with the oracle backends
//! (hundreds of steps a second) it keeps a subscribed client from slowing the run down by the
//! cost of shading and encoding every image.
//!
//! The server's messages go out through the SDK's own runtime and per-client queues: a slow or
//! absent client never blocks an episode (the SDK drops what a client's queue cannot hold).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use foxglove::{Context, WebSocketServer, WebSocketServerHandle};
use rememnav_geometry::Observation;

use super::error::RecordingError;
use super::recorder::{Channels, Publisher, RecordingOptions};
use crate::record::StepRecord;

/// What a live view streams.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveOptions {
    /// The topics and their content (depth and the navigability mask on by default).
    pub content: RecordingOptions,
    /// The most steps a second whose images are streamed; 0 streams every step's.
    pub max_image_rate_hz: f64,
}

impl LiveOptions {
    /// The default image rate, steps a second: what a person can follow.
    pub const DEFAULT_IMAGE_RATE_HZ: f64 = 2.0;

    /// The least time between two steps whose images are streamed (`None`: no limit).
    ///
    /// # Errors
    /// A rate that is negative or not finite, as a message naming `max_image_rate_hz`.
    pub fn image_interval(&self) -> Result<Option<Duration>, String> {
        let hz = self.max_image_rate_hz;
        if !hz.is_finite() || hz < 0.0 {
            return Err(format!("max_image_rate_hz must be a finite rate ≥ 0, got {hz}"));
        }
        Ok((hz > 0.0).then(|| Duration::from_secs_f64((1.0 / hz).min(3600.0))))
    }
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            content: RecordingOptions {
                depth: true,
                navigability: true,
                ..RecordingOptions::default()
            },
            max_image_rate_hz: Self::DEFAULT_IMAGE_RATE_HZ,
        }
    }
}

/// A running live view.
pub struct LiveView {
    /// Kept alive with the server: dropping it disconnects the channels.
    _context: Arc<Context>,
    server: WebSocketServerHandle,
    channels: Arc<Channels>,
    options: RecordingOptions,
    /// The least time between two steps whose images are streamed.
    image_interval: Option<Duration>,
    addr: SocketAddr,
    /// The episode being streamed.
    streaming: Mutex<Option<String>>,
    /// When the last step whose images were streamed was.
    last_images: Mutex<Option<Instant>>,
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
    /// Starts the server on `addr` (port 0 picks a free port; [`LiveView::local_addr`] says
    /// which). Call it outside an async context: the SDK starts its own runtime.
    ///
    /// # Errors
    /// [`RecordingError::Sdk`] when the server cannot bind or start, or the options are invalid.
    pub fn start(addr: SocketAddr, options: LiveOptions) -> Result<Arc<Self>, RecordingError> {
        let label = PathBuf::from(format!("live view ws://{addr}"));
        let image_interval = options
            .image_interval()
            .map_err(|message| RecordingError::Sdk { path: label.clone(), message })?;
        let sdk = |e: foxglove::FoxgloveError| RecordingError::Sdk {
            path: label.clone(),
            message: e.to_string(),
        };
        let options = options.content;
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
            image_interval,
            addr,
            streaming: Mutex::new(None),
            last_images: Mutex::new(None),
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
    /// Streams one step, as [`super::EpisodeRecorder::record_step`] records it, with its
    /// images when the view's image rate allows.
    ///
    /// # Errors
    /// As [`super::EpisodeRecorder::record_step`].
    pub fn record_step(
        &mut self,
        observation: &Observation,
        record: &StepRecord,
    ) -> Result<(), RecordingError> {
        let now = Instant::now();
        let images = {
            let mut last = self.live.last_images.lock().unwrap_or_else(PoisonError::into_inner);
            let due = images_due(self.live.image_interval, *last, now);
            if due {
                *last = Some(now);
            }
            due
        };
        self.publisher.publish_step(observation, record, images)
    }
}

/// Whether a step at `now` streams its images, the last step that did having been at `last`
/// (`None`: none yet), at most one every `interval` (`None`: every step).
fn images_due(interval: Option<Duration>, last: Option<Instant>, now: Instant) -> bool {
    match (interval, last) {
        (None, _) | (_, None) => true,
        (Some(interval), Some(last)) => now.saturating_duration_since(last) >= interval,
    }
}

impl Drop for LiveEpisode {
    fn drop(&mut self) {
        *self.live.streaming.lock().unwrap_or_else(PoisonError::into_inner) = None;
    }
}

#[cfg(test)]
mod tests {
    use std::time::{Duration, Instant};

    use super::{LiveOptions, images_due};

    #[test]
    fn the_image_rate_is_a_least_interval_and_bad_rates_are_refused() {
        let interval = |hz: f64| LiveOptions { max_image_rate_hz: hz, ..LiveOptions::default() };
        assert_eq!(interval(10.0).image_interval(), Ok(Some(Duration::from_millis(100))));
        assert_eq!(interval(0.5).image_interval(), Ok(Some(Duration::from_secs(2))));
        assert_eq!(interval(0.0).image_interval(), Ok(None));
        // Tiny rates stop at an hour; negative and non-finite ones are refused.
        assert_eq!(interval(1e-9).image_interval(), Ok(Some(Duration::from_hours(1))));
        for hz in [-1.0, f64::NAN, f64::INFINITY] {
            let err = interval(hz).image_interval().unwrap_err();
            assert!(err.contains("max_image_rate_hz"), "{err}");
        }
        assert_eq!(LiveOptions::default().max_image_rate_hz, 2.0);
        assert!(
            LiveOptions::default().content.depth && LiveOptions::default().content.navigability
        );
    }

    #[test]
    fn images_go_out_on_the_first_step_and_then_once_an_interval() {
        let t0 = Instant::now();
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        let every = Some(Duration::from_millis(100));
        assert!(images_due(every, None, at(0)), "the first step");
        assert!(!images_due(every, Some(at(0)), at(99)));
        assert!(images_due(every, Some(at(0)), at(100)));
        // A clock that went backwards is not a step past the interval.
        assert!(!images_due(every, Some(at(50)), at(10)));
        // No limit: every step.
        assert!(images_due(None, Some(at(0)), at(0)));
    }
}
