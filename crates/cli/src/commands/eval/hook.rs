//! Per-episode step hook: where MCAP recordings plug in.
//!
//! RECORDER INTEGRATION POINT. `rememnav_agent::recording::EpisodeRecorder` is being written
//! separately; to wire it:
//! 1. give [`EpisodeHook`] a `recorder: Option<EpisodeRecorder>` field, created in
//!    [`EpisodeHook::start`] when `recordings_dir` is `Some` (the file is
//!    `recordings_dir/<episode_id>.mcap`);
//! 2. forward [`EpisodeHook::on_step`] to the recorder's `on_step(observation, record)`;
//! 3. finish the file in [`EpisodeHook::finish`] (its error becomes the returned error, which
//!    the runner logs without failing the episode).
//!
//! `--no-record` / `--record` (and the ≤ 100-episode default) decide whether `recordings_dir`
//! is `Some`; see `runner::run_one`.

use std::path::{Path, PathBuf};

use rememnav_agent::StepRecord;
use rememnav_geometry::Observation;
use rememnav_sim::Episode;

/// Sees every step of one episode.
pub(super) struct EpisodeHook {
    /// `recordings/<episode_id>.mcap` when recordings are on.
    path: Option<PathBuf>,
    steps: u32,
}

impl EpisodeHook {
    /// A hook for `episode`; `recordings_dir` is `Some` when recordings are on.
    pub(super) fn start(recordings_dir: Option<&Path>, episode: &Episode) -> Self {
        let path = recordings_dir.map(|d| d.join(format!("{}.mcap", episode.episode_id)));
        Self { path, steps: 0 }
    }

    /// Called by `run_episode` after each environment step with the observation the decision
    /// was made on and its record.
    pub(super) fn on_step(&mut self, _observation: &Observation, _record: &StepRecord) {
        self.steps += 1;
        // RECORDER: `if let Some(r) = &mut self.recorder { r.on_step(observation, record) }`
    }

    /// Called once the episode has ended (also after an error).
    #[allow(clippy::unnecessary_wraps, reason = "finishing a recording will be fallible")]
    pub(super) fn finish(self) -> anyhow::Result<()> {
        // RECORDER: finish and close the MCAP file at `self.path`.
        let _ = (self.path, self.steps);
        Ok(())
    }
}
