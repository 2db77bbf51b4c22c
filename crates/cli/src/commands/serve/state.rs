//! The live episodes: each owns an agent (memory, goal buffer, explored map), its camera and
//! optional recording, behind its own lock; the registry maps ids to them and drops idle ones.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rememnav_agent::Agent;
use rememnav_agent::recording::EpisodeRecorder;
use rememnav_geometry::{CameraIntrinsics, CameraMount};

use super::api::End;

/// One episode's state. Steps of one episode run one at a time (its lock); episodes run in
/// parallel.
pub(super) struct Episode {
    /// The agent, reset for this episode.
    pub agent: Agent,
    /// The camera every step's views must match.
    pub intrinsics: CameraIntrinsics,
    /// The camera mount.
    pub mount: CameraMount,
    /// Category of each instance id, for the oracle backends.
    pub instance_categories: Option<Arc<Vec<String>>>,
    /// Steps answered so far.
    pub steps: u32,
    /// Why the episode is over, once it is.
    pub end: Option<End>,
    /// The last step's answer (its step number and bytes), for a retried request.
    pub last_reply: Option<(u32, Vec<u8>)>,
    /// The MCAP recording, when asked for; `None` again after a write fails.
    pub recorder: Option<EpisodeRecorder>,
    /// This episode's stream to the live view (`--live`), when it is the one streamed.
    pub live: Option<rememnav_agent::recording::LiveEpisode>,
    /// Where the recording goes.
    pub recording_path: Option<PathBuf>,
}

impl Episode {
    /// Finishes the recording (if any) with `reason` as the outcome's `end`.
    pub(super) fn finish_recording(&mut self, id: &str, reason: &str) {
        if let Some(recorder) = self.recorder.take() {
            let outcome = serde_json::json!({
                "episode_id": id,
                "end": reason,
                "steps": self.steps,
            });
            if let Err(err) = recorder.finish(outcome) {
                tracing::warn!("{id}: finishing the recording failed: {err}");
            }
        }
    }
}

/// An episode and when it was last used.
pub(super) struct Slot {
    /// The state; `try_lock` refuses a step while another runs.
    pub episode: Arc<tokio::sync::Mutex<Episode>>,
    last_used: Mutex<Instant>,
}

impl Slot {
    /// Marks the episode used now.
    pub(super) fn touch(&self) {
        *self.last_used.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = Instant::now();
    }

    fn idle_for(&self) -> Duration {
        self.last_used.lock().unwrap_or_else(std::sync::PoisonError::into_inner).elapsed()
    }
}

/// Why an episode could not be added.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Full {
    /// The limit.
    pub max_episodes: usize,
}

/// The live episodes.
pub(super) struct Registry {
    episodes: Mutex<HashMap<String, Arc<Slot>>>,
    next: AtomicU64,
    /// Distinguishes this process's ids from an earlier one's (`ep-<prefix>-<n>`).
    prefix: String,
    max_episodes: usize,
}

impl Registry {
    /// An empty registry holding at most `max_episodes`.
    pub(super) fn new(max_episodes: usize) -> Self {
        // Not a secret: ids only need to differ across restarts (a client holding an old id
        // then gets 404, not another episode). Seconds and the process id are enough.
        let since_epoch =
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        let mixed = since_epoch.as_secs() ^ (u64::from(std::process::id()) << 20);
        Self {
            episodes: Mutex::new(HashMap::new()),
            next: AtomicU64::new(1),
            prefix: format!("{:06x}", mixed & 0xff_ffff),
            max_episodes,
        }
    }

    fn map(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Slot>>> {
        self.episodes.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// A fresh id (not yet registered).
    pub(super) fn fresh_id(&self) -> String {
        format!("ep-{}-{}", self.prefix, self.next.fetch_add(1, Ordering::Relaxed))
    }

    /// Adds `episode` under `id`.
    ///
    /// # Errors
    /// [`Full`] at the limit.
    pub(super) fn insert(&self, id: String, episode: Episode) -> Result<(), Full> {
        let mut map = self.map();
        if map.len() >= self.max_episodes {
            return Err(Full { max_episodes: self.max_episodes });
        }
        let slot = Slot {
            episode: Arc::new(tokio::sync::Mutex::new(episode)),
            last_used: Mutex::new(Instant::now()),
        };
        map.insert(id, Arc::new(slot));
        Ok(())
    }

    /// The episode `id`, marked used.
    pub(super) fn get(&self, id: &str) -> Option<Arc<Slot>> {
        let slot = self.map().get(id).cloned();
        if let Some(slot) = &slot {
            slot.touch();
        }
        slot
    }

    /// Removes the episode `id`.
    pub(super) fn remove(&self, id: &str) -> Option<Arc<Slot>> {
        self.map().remove(id)
    }

    /// Episodes alive.
    pub(super) fn len(&self) -> usize {
        self.map().len()
    }

    /// Removes the episodes idle for longer than `idle` whose lock is free (a step in flight
    /// keeps its episode), finishing their recordings; returns how many.
    pub(super) fn expire(&self, idle: Duration) -> u64 {
        let expired: Vec<(String, Arc<Slot>)> = {
            let mut map = self.map();
            let ids: Vec<String> = map
                .iter()
                .filter(|(_, slot)| slot.idle_for() > idle && slot.episode.try_lock().is_ok())
                .map(|(id, _)| id.clone())
                .collect();
            ids.into_iter().filter_map(|id| map.remove(&id).map(|slot| (id, slot))).collect()
        };
        for (id, slot) in &expired {
            if let Ok(mut episode) = slot.episode.try_lock() {
                episode.finish_recording(id, "expired");
            }
            tracing::info!("{id}: dropped after {} s without a request", idle.as_secs());
        }
        expired.len() as u64
    }

    /// Removes every episode, finishing their recordings (at shutdown, once no request runs);
    /// returns how many recordings could not be finished (a step still held their episode).
    pub(super) fn drain(&self, reason: &str) -> usize {
        let all: Vec<(String, Arc<Slot>)> = self.map().drain().collect();
        let mut unfinished = 0;
        for (id, slot) in all {
            match slot.episode.try_lock() {
                Ok(mut episode) => episode.finish_recording(&id, reason),
                Err(_) => unfinished += 1,
            }
        }
        unfinished
    }
}

/// Steps running now (on their blocking threads), so that a shutdown can wait for them.
#[derive(Debug, Default)]
pub(super) struct StepsInFlight {
    running: AtomicUsize,
    idle: tokio::sync::Notify,
}

impl StepsInFlight {
    /// Counts a step until the guard is dropped.
    pub(super) fn enter(self: &Arc<Self>) -> StepGuard {
        self.running.fetch_add(1, Ordering::AcqRel);
        StepGuard(Arc::clone(self))
    }

    /// Resolves once no step runs.
    pub(super) async fn wait_idle(&self) {
        loop {
            let notified = self.idle.notified();
            if self.running.load(Ordering::Acquire) == 0 {
                return;
            }
            notified.await;
        }
    }
}

/// A step counted by [`StepsInFlight`].
#[derive(Debug)]
pub(super) struct StepGuard(Arc<StepsInFlight>);

impl Drop for StepGuard {
    fn drop(&mut self) {
        if self.0.running.fetch_sub(1, Ordering::AcqRel) == 1 {
            self.0.idle.notify_waiters();
        }
    }
}
