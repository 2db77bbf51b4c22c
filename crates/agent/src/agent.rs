//! [`Agent`]: one ReMemNav decision per call of [`Agent::step`] (`shared/DESIGN.md` § One
//! decision step; paper Eq. 1–15).

use std::sync::Arc;
use std::time::Instant;

use rememnav_geometry::{Action, LazyRgbImage, Observation, Point3, ViewLabel, draw};
use rememnav_memory::{EpisodicMemory, GoalBuffer, Trigger};

use crate::backend::{
    ActionMode, CorrectRequest, CorrectionContext, NavigateAnswer, NavigateRequest, QueryContext,
    Reasoner, Tagger,
};
use crate::config::AgentConfig;
use crate::error::AgentError;
use crate::record::{
    Fallback, GoalBufferRecord, ModuleTimings, RetrievedNode, StepImages, StepRecord, secs,
};
use crate::sampling::ExploredMap;
use crate::stages::{self, ViewSampler};

/// The ReMemNav agent: configuration, backends and the per-episode state (memory 𝓜, goal
/// buffer 𝒢, explored map).
///
/// Call [`Agent::reset`] at the start of each episode, then [`Agent::step`] with each
/// observation; the returned [`StepRecord`] carries the action to execute. The loop itself is
/// deterministic: given the same observations and the same backend answers it makes the same
/// decisions (only the timings in the record differ).
pub struct Agent {
    config: AgentConfig,
    reasoner: Arc<dyn Reasoner>,
    tagger: Option<Arc<dyn Tagger>>,
    trigger: Trigger,
    memory: EpisodicMemory,
    goals: GoalBuffer,
    explored: ExploredMap,
    target: String,
    episode_seed: u64,
}

impl std::fmt::Debug for Agent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Agent")
            .field("config", &self.config)
            .field("reasoner", &self.reasoner.info())
            .field("tagger", &self.tagger.as_ref().map(|t| t.info()))
            .field("target", &self.target)
            .field("memory_len", &self.memory.len())
            .field("goal_estimates", &self.goals.len())
            .finish_non_exhaustive()
    }
}

impl Agent {
    /// An agent with `reasoner` and, when semantic grounding is on, `tagger`.
    ///
    /// # Errors
    /// [`AgentError::Config`] for an invalid config, or when semantic grounding is on and no
    /// tagger is given (switch `modules.semantic_grounding` off to run without one).
    pub fn new(
        config: AgentConfig,
        reasoner: Arc<dyn Reasoner>,
        tagger: Option<Arc<dyn Tagger>>,
    ) -> Result<Self, AgentError> {
        config.validate()?;
        if config.modules.semantic_grounding && tagger.is_none() {
            return Err(AgentError::Config {
                field: "modules.semantic_grounding",
                expected: "false when no tagger is configured",
                value: "true".into(),
            });
        }
        Ok(Self {
            trigger: Trigger::new(config.tau_theta_rad)?,
            memory: EpisodicMemory::new(config.memory_capacity)?,
            goals: GoalBuffer::new(),
            explored: ExploredMap::new(config.sampling.explored_cell_m),
            target: String::new(),
            episode_seed: 0,
            config,
            reasoner,
            tagger,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &AgentConfig {
        &self.config
    }

    /// The reasoner.
    pub fn reasoner(&self) -> &Arc<dyn Reasoner> {
        &self.reasoner
    }

    /// The tagger, when there is one.
    pub fn tagger(&self) -> Option<&Arc<dyn Tagger>> {
        self.tagger.as_ref()
    }

    /// The episodic memory 𝓜ₜ.
    pub fn memory(&self) -> &EpisodicMemory {
        &self.memory
    }

    /// The goal buffer 𝒢ₜ.
    pub fn goal_buffer(&self) -> &GoalBuffer {
        &self.goals
    }

    /// The explored map used by the proposer.
    pub fn explored(&self) -> &ExploredMap {
        &self.explored
    }

    /// The current target category.
    pub fn target(&self) -> &str {
        &self.target
    }

    /// Starts an episode: clears memory, goal buffer and explored map, sets the target and the
    /// seed that backends use for their draws.
    ///
    /// # Errors
    /// [`AgentError::Target`] when `target` is empty or has control characters.
    pub fn reset(&mut self, target: &str, episode_seed: u64) -> Result<(), AgentError> {
        let target = target.trim();
        if target.is_empty() || target.chars().any(char::is_control) {
            return Err(AgentError::Target(target.to_owned()));
        }
        target.clone_into(&mut self.target);
        self.episode_seed = episode_seed;
        self.memory.clear();
        self.goals.clear();
        self.explored.clear();
        Ok(())
    }

    fn check_observation(&self, obs: &Observation) -> Result<(), AgentError> {
        let bad = |message: String| Err(AgentError::Observation { step: obs.step, message });
        if self.target.is_empty() {
            return bad("the agent has no target: call Agent::reset first".into());
        }
        let (w, h) = (obs.intrinsics.width(), obs.intrinsics.height());
        for (expected, view) in ViewLabel::ALL.iter().zip(&obs.views) {
            if view.view != *expected {
                return bad(format!(
                    "views must be in order 30..330, found {} at {expected}",
                    view.view
                ));
            }
            if (view.rgb.width(), view.rgb.height()) != (w, h)
                || (view.depth.width(), view.depth.height()) != (w, h)
            {
                return bad(format!(
                    "view {}: rgb is {}×{} and depth {}×{} but the intrinsics say {w}×{h}",
                    view.view,
                    view.rgb.width(),
                    view.rgb.height(),
                    view.depth.width(),
                    view.depth.height()
                ));
            }
        }
        if !obs.pose.position.coords.iter().all(|c| c.is_finite()) || !obs.pose.yaw_rad.is_finite()
        {
            return bad(format!("pose is not finite: {:?}", obs.pose));
        }
        Ok(())
    }

    /// The record of a step before anything is decided: the goal buffer as the step finds it.
    fn new_record(&self, obs: &Observation) -> StepRecord {
        StepRecord {
            step: obs.step,
            pose: obs.pose,
            pose_source: obs.pose_source,
            target: self.target.clone(),
            stop_check: false,
            tags: None,
            tag_usage: None,
            navigate: None,
            initial_direction: None,
            verification: None,
            verified_target: false,
            trigger: None,
            correction: None,
            final_direction: None,
            mode: None,
            candidates: Vec::new(),
            selection: None,
            approach: None,
            action: Action::Stop,
            goal_estimate: None,
            goal_buffer: GoalBufferRecord {
                estimates: self.goals.estimates().to_vec(),
                mean: self.goals.mean(),
                planar_distance_m: self.goals.planar_distance(&obs.pose.position),
                discarded: None,
            },
            memory_len: self.memory.len(),
            fallbacks: Vec::new(),
            timings: ModuleTimings::default(),
            images: StepImages::default(),
        }
    }

    /// The correction query (Eq. 7) for the retrieved `node`, with the extra context only when
    /// [`AgentConfig::correction_context`] is on.
    async fn correct(
        &self,
        navigate: &NavigateRequest<'_>,
        initial: &NavigateAnswer,
        node: &RetrievedNode,
        position: Point3,
        step: u32,
    ) -> Result<stages::Correction, AgentError> {
        // After a rejected claim the initial rationale says the target is visible: it is never
        // quoted.
        let rationale = (!initial.target_visible).then_some(initial.rationale.as_str());
        let request = CorrectRequest {
            navigate: *navigate,
            initial_direction: initial.direction,
            historical_description: &node.description,
            historical_position: node.position,
            context: self.config.correction_context.then(|| CorrectionContext {
                initial_rationale: rationale,
                steps_ago: step.saturating_sub(node.hit.step),
                distance_m: (node.position - position).xy().norm(),
            }),
        };
        stages::correct(self.reasoner.as_ref(), &request).await
    }

    /// One decision step on `obs`: returns the record, whose `action` the caller executes.
    ///
    /// # Errors
    /// [`AgentError::Observation`] for an observation that does not match its intrinsics or
    /// before [`Agent::reset`]; [`AgentError::Backend`] when a backend fails with anything but
    /// an unusable answer (those fall back, see [`Fallback`]).
    pub async fn step(&mut self, obs: &Observation) -> Result<StepRecord, AgentError> {
        let started = Instant::now();
        self.check_observation(obs)?;
        let t = obs.step;
        let position = obs.pose.position;
        let context = QueryContext { episode_seed: self.episode_seed, step: t };
        let (mut timings, mut fallbacks) = (ModuleTimings::default(), Vec::new());
        let mut sampler = ViewSampler::new(obs, self.config.sampling);
        let mut record = self.new_record(obs);

        // 2. Stop check on the goal buffer (Eq. 15).
        if self.goals.should_stop(&position, self.config.stop_distance_m) {
            record.stop_check = true;
            record.timings.decision_s = secs(started.elapsed());
            return Ok(record);
        }

        // 3. Semantic grounding (𝒮ₜ).
        if self.config.modules.semantic_grounding
            && let Some(tagger) = &self.tagger
        {
            let grounding = stages::ground(tagger.as_ref(), context, obs).await?;
            timings.tagging_s = grounding.seconds;
            record.tag_usage = grounding.usage;
            record.tags = grounding.tags;
            fallbacks.extend(grounding.fallback);
        }

        // 4. Initial decision over the panorama (Eq. 1); `panorama_s` times the lazy set-up.
        let begin = Instant::now();
        let panorama = lazy_panorama(obs)?;
        timings.panorama_s = secs(begin.elapsed());
        let navigate_request = NavigateRequest {
            context,
            observation: obs,
            panorama: &panorama,
            tags: record.tags.as_deref(),
            target: &self.target,
        };
        let navigation =
            stages::navigate(self.reasoner.as_ref(), &navigate_request, &mut sampler).await?;
        timings.navigate_s = navigation.seconds;
        record.navigate = Some(navigation.record);
        fallbacks.extend(navigation.fallback);
        let initial = navigation.answer;
        let a_dir = initial.direction;
        record.initial_direction = Some(a_dir);

        // 5. Verification of a claimed target (Eq. 8–9): f̃ = f ∧ v; without the module f̃ = f.
        let mut verified = initial.target_visible;
        if initial.target_visible && self.config.modules.target_verification {
            let verification =
                stages::verify(self.reasoner.as_ref(), context, obs, a_dir, &self.target).await?;
            timings.verification_s = verification.seconds;
            record.verification = Some(verification.record);
            fallbacks.extend(verification.fallback);
            verified = verification.verified;
        }
        record.verified_target = verified;
        let abandoned =
            stages::forget_abandoned(&mut self.goals, &self.config.goal_buffer, verified);

        // 6. Memory-based correction when the target is not (verifiedly) visible (Eq. 4–7, 10).
        let mut final_direction = a_dir;
        if !verified && self.config.modules.memory_correction {
            let recall = stages::recall(&self.trigger, &self.memory, &mut sampler, a_dir)?;
            timings.trigger_s = recall.seconds;
            let retrieved = recall.record.retrieved.clone();
            record.trigger = Some(recall.record);
            if let Some(node) = retrieved {
                let correction =
                    self.correct(&navigate_request, &initial, &node, position, t).await?;
                timings.correction_s = correction.seconds;
                record.correction = Some(correction.record);
                fallbacks.extend(correction.fallback);
                final_direction = correction.direction;
            }
        }

        // 7. Memory append (Eq. 3).
        stages::remember(&mut self.memory, position, &initial.description, t)?;

        // 8. Action sampling in the final view (Eq. 11) and selection (Eq. 12).
        let mode = if verified { ActionMode::Approach } else { ActionMode::Explore };
        let mut proposed = stages::sample(&mut sampler, &mut self.explored, final_direction, mode)?;
        let proposing_s = proposed.seconds;
        fallbacks.append(&mut proposed.fallbacks);
        let selection = stages::select(
            self.reasoner.as_ref(),
            context,
            &self.target,
            &mut sampler,
            &mut self.explored,
            proposed,
        )
        .await?;
        timings.sampling_s = sampler.seconds() + proposing_s + selection.sampling_seconds;
        record.images.navigability = sampler.take_mask(selection.view).map(Arc::new);
        let (goal_arrow, action) = (selection.goal_arrow, selection.action);
        fallbacks.extend(record_selection(&mut record, &mut timings, selection));

        // 9. Goal estimate from a chosen approach arrow (Eq. 13–14).
        let policy = &self.config.goal_buffer;
        let update = stages::estimate(&mut self.goals, policy, &obs.pose, goal_arrow.as_ref())?;
        record.goal_estimate = update.estimate;
        record.goal_buffer.estimates = self.goals.estimates().to_vec();
        record.goal_buffer.mean = self.goals.mean();
        record.goal_buffer.discarded = update.discarded.or(abandoned);
        record.memory_len = self.memory.len();
        record.action = Action::Move(action);
        record.fallbacks = fallbacks;
        record.images.panorama = Some(panorama);
        timings.decision_s = secs(started.elapsed());
        record.timings = timings;
        Ok(record)
    }
}

/// The step's panorama, tiled when first read (by a backend that looks at images, or a
/// recorder): the oracle never does, so a run without recordings never tiles. A backend's own
/// tiling falls in its query's time.
fn lazy_panorama(obs: &Observation) -> Result<LazyRgbImage, AgentError> {
    let first = &obs.views[0].rgb;
    let (w, h) = draw::panorama_size(first.width(), first.height(), draw::PANORAMA_GAP_PX)?;
    let views = obs.views.each_ref().map(|v| v.rgb.clone());
    Ok(LazyRgbImage::deferred(w, h, move || tiled_panorama(&views)))
}

/// Moves what the selection stage shows (view, mode, arrows, queries, image) into `record` and
/// its timings into `timings`; returns its fallbacks.
fn record_selection(
    record: &mut StepRecord,
    timings: &mut ModuleTimings,
    selection: stages::Selection,
) -> Vec<Fallback> {
    timings.drawing_s = selection.drawing_seconds;
    timings.selection_s = selection.selection_seconds;
    record.final_direction = Some(selection.view);
    record.mode = Some(selection.mode);
    record.candidates = selection.candidates;
    record.selection = selection.record;
    record.approach = selection.approach;
    record.images.annotated = selection.annotated;
    selection.fallbacks
}

/// The labelled 2×3 panorama of six views (the recipe of the step's lazy panorama).
///
/// # Panics
/// Never for views whose size [`draw::panorama_size`] accepted, which the step checks before
/// building the recipe.
fn tiled_panorama(views: &[LazyRgbImage; 6]) -> rememnav_geometry::RgbImage {
    draw::tile_panorama(views.each_ref().map(LazyRgbImage::get), draw::PANORAMA_GAP_PX, true)
        .expect("panorama_size accepted this size, so tiling cannot fail")
}

#[cfg(test)]
mod tests;
