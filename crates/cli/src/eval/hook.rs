//! Per-episode step hook: the MCAP recording of an episode
//! (`recordings/<episode_id>.mcap`, see `rememnav_agent::recording`).
//!
//! `--no-record` / `--record` (and the ≤ 100-episode default) decide whether the runner passes
//! a recordings directory. A recording that fails is dropped (its partial file is removed) with
//! a warning; the episode's result does not depend on it.

use std::path::Path;

use anyhow::Context as _;
use rememnav_agent::StepRecord;
use rememnav_agent::recording::{EpisodeRecorder, RecordingMeta, RecordingOptions};
use rememnav_geometry::Observation;
use rememnav_sim::Episode;

/// A running live view (`--live`), shared by the episodes of a run.
#[cfg(feature = "cli")]
pub(crate) type LiveView = std::sync::Arc<rememnav_agent::recording::LiveView>;
/// No live view without the command line's feature: never constructed.
#[cfg(not(feature = "cli"))]
#[derive(Debug, Clone)]
pub(crate) enum LiveView {}

/// Sees every step of one episode: its recording and the live view, each unaware of the other.
pub(crate) struct EpisodeHook {
    recorder: Option<EpisodeRecorder>,
    #[cfg(feature = "cli")]
    live: Option<rememnav_agent::recording::LiveEpisode>,
    episode_id: String,
    /// Where the body was at each step, when the recorded poses are odometry's (drift on).
    true_path: Option<Vec<[f64; 3]>>,
}

impl EpisodeHook {
    /// A hook for `episode`; `recordings_dir` is `Some` when recordings are on.
    pub(crate) fn start(
        recordings_dir: Option<&Path>,
        live: Option<&LiveView>,
        episode: &Episode,
        meta: impl FnOnce() -> RecordingMeta,
        options: RecordingOptions,
    ) -> Self {
        let episode_id = episode.episode_id.clone();
        let recorder = recordings_dir.and_then(|dir| {
            let path = dir.join(crate::paths::file_name_for_id(&episode_id, "mcap"));
            let created = std::fs::create_dir_all(dir)
                .with_context(|| format!("creating {}", dir.display()))
                .and_then(|()| Ok(EpisodeRecorder::create(&path, &meta(), options)?));
            match created {
                Ok(recorder) => Some(recorder),
                Err(err) => {
                    tracing::warn!("{episode_id}: no recording: {err:#}");
                    None
                }
            }
        });
        #[cfg(feature = "cli")]
        let live = live.and_then(|l| l.episode(&episode_id));
        #[cfg(not(feature = "cli"))]
        let _ = live;
        Self {
            recorder,
            #[cfg(feature = "cli")]
            live,
            episode_id,
            true_path: None,
        }
    }

    /// The true path (one position per observation), for a recording whose poses drift: it is
    /// written with the outcome as `true_path`.
    pub(crate) fn set_true_path(&mut self, path: &[rememnav_geometry::Point3]) {
        if self.recorder.is_some() {
            self.true_path = Some(path.iter().map(|p| [p.x, p.y, p.z]).collect());
        }
    }

    /// Called by `run_episode` after each environment step with the observation the decision
    /// was made on and its record.
    pub(crate) fn on_step(&mut self, observation: &Observation, record: &StepRecord) {
        if let Some(recorder) = &mut self.recorder
            && let Err(err) = recorder.record_step(observation, record)
        {
            tracing::warn!("{}: recording dropped: {err}", self.episode_id);
            self.recorder = None;
        }
        #[cfg(feature = "cli")]
        if let Some(live) = &mut self.live
            && let Err(err) = live.record_step(observation, record)
        {
            tracing::warn!("{}: live view stopped for this episode: {err}", self.episode_id);
            self.live = None;
        }
    }

    /// Called once the episode has ended, with its result line as the recording's outcome (and
    /// the true path, when one was set).
    pub(crate) fn finish(self, mut outcome: serde_json::Value) -> anyhow::Result<()> {
        if let Some(recorder) = self.recorder {
            if let (Some(path), Some(o)) = (self.true_path, outcome.as_object_mut()) {
                o.insert("true_path".to_owned(), serde_json::json!(path));
            }
            recorder.finish(outcome)?;
        }
        Ok(())
    }
}
