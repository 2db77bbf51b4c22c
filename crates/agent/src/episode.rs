//! Running an agent through one episode of an [`Environment`].

use std::time::Instant;

use rememnav_geometry::{Action, Environment, Observation};
use serde::{Deserialize, Serialize};

use crate::agent::Agent;
use crate::error::AgentError;
use crate::record::{StepRecord, secs};

/// How an episode run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeEnd {
    /// The agent called STOP.
    Stopped,
    /// The environment ended the episode (its step limit).
    EnvironmentDone,
    /// The agent's `max_steps` decisions were used up.
    StepLimit,
}

/// The result of [`run_episode`].
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRun {
    /// One record per decision step, without images ([`StepRecord::drop_images`]; `on_step`
    /// sees them).
    pub records: Vec<StepRecord>,
    /// How it ended.
    pub end: EpisodeEnd,
    /// The last observation (after the last action).
    pub final_observation: Observation,
}

/// Resets `env` and `agent` (target `target`, backend seed `episode_seed`) and runs decision
/// steps until the agent stops, the environment says done, or `max_steps` decisions were made.
/// `on_step` sees each observation with the record of the decision taken on it (after the
/// environment step, so that `timings.environment_s` is filled in), e.g. to stream a recording.
///
/// The environment is stepped synchronously on the calling task; run episodes on a
/// multi-threaded runtime (or one per thread) when environments are expensive.
///
/// # Errors
/// Agent errors as [`Agent::step`]; environment errors as [`AgentError::Environment`].
pub async fn run_episode<E: Environment>(
    agent: &mut Agent,
    env: &mut E,
    target: &str,
    episode_seed: u64,
    mut on_step: impl FnMut(&Observation, &StepRecord),
) -> Result<EpisodeRun, AgentError> {
    agent.reset(target, episode_seed)?;
    let mut observation = env.reset().map_err(|e| AgentError::Environment(Box::new(e)))?;
    let mut records = Vec::new();
    let max_steps = agent.config().max_steps;
    let end = loop {
        if records.len() >= max_steps as usize {
            break EpisodeEnd::StepLimit;
        }
        let mut record = agent.step(&observation).await?;
        let begin = Instant::now();
        let result = env.step(&record.action).map_err(|e| AgentError::Environment(Box::new(e)))?;
        record.timings.environment_s = secs(begin.elapsed());
        on_step(&observation, &record);
        // The images are for `on_step` (a recorder); kept, they would keep every step's render
        // buffers alive until the episode ends.
        record.drop_images();
        let stopped = record.action == Action::Stop;
        records.push(record);
        observation = result.observation;
        if stopped {
            break EpisodeEnd::Stopped;
        }
        if result.done {
            break EpisodeEnd::EnvironmentDone;
        }
    };
    Ok(EpisodeRun { records, end, final_observation: observation })
}
