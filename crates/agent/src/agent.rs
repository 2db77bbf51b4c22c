//! [`Agent`]: one ReMemNav decision per call of [`Agent::step`] (`shared/DESIGN.md` § One
//! decision step; paper Eq. 1–15).

use std::sync::Arc;
use std::time::Instant;

use rememnav_geometry::{
    Action, Camera, ImageMask, LazyRgbImage, Observation, PolarAction, Real, ViewLabel, draw,
    endpoint_in_world, wrap_angle,
};
use rememnav_memory::{EpisodicMemory, GoalBuffer, MemoryNode, Trigger, TriggerQuery};

use crate::backend::WithUsage;
use crate::backend::{
    ActionMode, CorrectRequest, CorrectionContext, NavigateAnswer, NavigateRequest, QueryContext,
    Reasoner, SelectActionRequest, TagRequest, Tagger, VerifyRequest, ViewTags,
};
use crate::config::AgentConfig;
use crate::error::{AgentError, BackendError, QueryKind};
use crate::record::{
    ApproachRecord, Fallback, GoalBufferRecord, ModuleTimings, QueryRecord, RetrievedNode,
    StepImages, StepRecord, TriggerRecord, secs,
};
use crate::sampling::{
    Candidate, ExploredMap, FloorTest, FreeRay, cast_rays, cast_rays_with, clip_rays_to_obstacles,
    draw_candidates, navigability_mask, number_candidates, propose,
};
use crate::usage::QueryUsage;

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

/// How a query's result is turned into a value: usable answers pass, unusable ones become a
/// record (the caller applies the fallback), other errors end the step.
/// The answer's usage moves into the record.
fn settle<A: Clone + WithUsage>(
    result: Result<A, BackendError>,
) -> Result<(Option<A>, QueryRecord<A>), AgentError> {
    match result {
        Ok(mut answer) => {
            let usage = answer.take_usage();
            let record = QueryRecord { usage, ..QueryRecord::answered(answer.clone()) };
            Ok((Some(answer), record))
        }
        Err(BackendError::Unusable { reason, raw, usage, .. }) => {
            Ok((None, QueryRecord { answer: None, unusable: Some(reason), raw, usage }))
        }
        Err(other) => Err(AgentError::Backend(other)),
    }
}

/// A tagging result: the tags (their usage summed out), or `None` and the error's usage for an
/// unusable answer; other errors end the step.
fn settle_tags(
    result: Result<Vec<ViewTags>, BackendError>,
) -> Result<(Option<Vec<ViewTags>>, Option<QueryUsage>), AgentError> {
    match result {
        Ok(mut tags) => {
            let usage = QueryUsage::sum(
                tags.iter_mut().filter_map(|t| t.usage.take()).collect::<Vec<_>>().iter(),
            );
            Ok((Some(tags), usage))
        }
        Err(BackendError::Unusable { usage, .. }) => Ok((None, usage)),
        Err(other) => Err(AgentError::Backend(other)),
    }
}

/// Puts the observation's step into an observation error raised by code that does not know it.
fn at_step(step: u32) -> impl Fn(AgentError) -> AgentError {
    move |e| match e {
        AgentError::Observation { message, .. } => AgentError::Observation { step, message },
        other => other,
    }
}

/// The views sampled so far in a step, by [`ViewLabel::index`].
type SampleCache = [Option<ViewSample>; 6];

/// A view's sampling result.
#[derive(Clone)]
struct ViewSample {
    view: ViewLabel,
    camera: Camera,
    rays: Vec<FreeRay>,
}

impl ViewSample {
    fn longest_free_m(&self) -> Real {
        self.rays.iter().map(|r| r.free_distance_m).fold(0.0, Real::max)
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

    fn camera(obs: &Observation, view: ViewLabel) -> Camera {
        Camera::for_view(obs.intrinsics, &obs.pose, &obs.mount, view)
    }

    fn mask(&self, obs: &Observation, view: ViewLabel) -> Result<ImageMask, AgentError> {
        navigability_mask(
            &obs.view(view).depth,
            &Self::camera(obs, view),
            obs.pose.position.z,
            self.config.sampling.floor_tolerance_m,
        )
        .map_err(at_step(obs.step))
    }

    fn sample_view(
        &self,
        obs: &Observation,
        view: ViewLabel,
        mask: Option<&ImageMask>,
    ) -> Result<ViewSample, AgentError> {
        let sampling = &self.config.sampling;
        let depth = &obs.view(view).depth;
        let camera = Self::camera(obs, view);
        let mut rays = match mask {
            Some(mask) => cast_rays(depth, mask, &camera, &obs.pose, view, sampling),
            None => {
                // Only the pixels on the rays are tested: no full mask for this view.
                let test =
                    FloorTest::new(depth, &camera, obs.pose.position.z, sampling.floor_tolerance_m)
                        .map_err(at_step(obs.step))?;
                let is_floor = |c, r| test.is_floor(c, r);
                cast_rays_with(depth, is_floor, &camera, &obs.pose, view, sampling)
            }
        };
        if sampling.clip_to_obstacles {
            clip_rays_to_obstacles(&mut rays, depth, &camera, &obs.pose, sampling);
        }
        Ok(ViewSample { view, camera, rays })
    }

    /// The views other than `except`, by decreasing longest free ray (ties: view order). Views
    /// are sampled once per step: `cache` holds what this step already computed.
    fn views_by_free_space(
        &self,
        obs: &Observation,
        except: Option<ViewLabel>,
        cache: &mut SampleCache,
    ) -> Result<Vec<ViewSample>, AgentError> {
        let mut samples = Vec::with_capacity(6);
        for view in ViewLabel::ALL {
            if Some(view) == except {
                continue;
            }
            let slot = &mut cache[view.index()];
            let sample = match slot {
                Some(sample) => sample.clone(),
                None => slot.insert(self.sample_view(obs, view, None)?).clone(),
            };
            samples.push(sample);
        }
        samples.sort_by(|a, b| b.longest_free_m().total_cmp(&a.longest_free_m()));
        Ok(samples)
    }

    /// The documented default when select-action's answer is unusable: the candidate closest to
    /// the view's centre line (smallest |θ + α|), longer first on ties.
    fn default_candidate(candidates: &[Candidate], view: ViewLabel) -> Option<&Candidate> {
        let centre = -view.alpha_rad();
        candidates.iter().min_by(|a, b| {
            let da = wrap_angle(a.action.theta_rad - centre).abs();
            let db = wrap_angle(b.action.theta_rad - centre).abs();
            da.total_cmp(&db).then(b.action.r_m.total_cmp(&a.action.r_m))
        })
    }

    /// The numbered candidates of `sample` in `mode`; when there are none, the other views by
    /// decreasing longest free ray, exploring (recorded as [`Fallback::NoCandidateInView`]).
    /// Returns the view actually used and its candidates (empty when no view has any).
    fn candidates_with_fallback(
        &mut self,
        obs: &Observation,
        sample: ViewSample,
        mode: ActionMode,
        fallbacks: &mut Vec<Fallback>,
        timings: &mut ModuleTimings,
        cache: &mut SampleCache,
    ) -> Result<(ViewSample, Vec<Candidate>), AgentError> {
        let begin = Instant::now();
        let sampling = self.config.sampling;
        let proposals = propose(&sample.rays, mode, &self.explored, &obs.pose, &sampling);
        let candidates = number_candidates(&proposals, &sample.camera, &obs.pose, &sampling);
        if !candidates.is_empty() {
            timings.sampling_s += secs(begin.elapsed());
            return Ok((sample, candidates));
        }
        let chosen = sample.view;
        let mut found = None;
        for other in self.views_by_free_space(obs, Some(chosen), cache)? {
            let p = propose(&other.rays, ActionMode::Explore, &self.explored, &obs.pose, &sampling);
            let c = number_candidates(&p, &other.camera, &obs.pose, &sampling);
            if !c.is_empty() {
                self.explored.mark_rays(&obs.pose, &other.rays, &sampling);
                found = Some((other, c));
                break;
            }
        }
        fallbacks.push(Fallback::NoCandidateInView {
            view: chosen,
            used: found.as_ref().map(|(s, _)| s.view),
        });
        timings.sampling_s += secs(begin.elapsed());
        Ok(found.unwrap_or((sample, Vec::new())))
    }

    /// One decision step on `obs`: returns the record, whose `action` the caller executes.
    ///
    /// # Errors
    /// [`AgentError::Observation`] for an observation that does not match its intrinsics or
    /// before [`Agent::reset`]; [`AgentError::Backend`] when a backend fails with anything but
    /// an unusable answer (those fall back, see [`Fallback`]).
    #[allow(clippy::too_many_lines, reason = "the decision step reads as the paper's sequence")]
    pub async fn step(&mut self, obs: &Observation) -> Result<StepRecord, AgentError> {
        let started = Instant::now();
        self.check_observation(obs)?;
        let t = obs.step;
        let position = obs.pose.position;
        let context = QueryContext { episode_seed: self.episode_seed, step: t };
        let mut timings = ModuleTimings::default();
        let mut fallbacks = Vec::new();
        let mut cache: SampleCache = Default::default();
        let goal_distance = self.goals.planar_distance(&position);
        let mut record = StepRecord {
            step: t,
            pose: obs.pose,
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
                planar_distance_m: goal_distance,
            },
            memory_len: self.memory.len(),
            fallbacks: Vec::new(),
            timings,
            images: StepImages::default(),
        };

        // 2. Stop check on the goal buffer (Eq. 15).
        if self.goals.should_stop(&position, self.config.stop_distance_m) {
            record.stop_check = true;
            record.timings.decision_s = secs(started.elapsed());
            return Ok(record);
        }

        // 3. Semantic grounding.
        let mut tags: Option<Vec<ViewTags>> = None;
        if self.config.modules.semantic_grounding
            && let Some(tagger) = &self.tagger
        {
            let begin = Instant::now();
            let result = tagger.tag(&TagRequest { context, observation: obs }).await;
            timings.tagging_s = secs(begin.elapsed());
            let (result, usage) = settle_tags(result)?;
            record.tag_usage = usage;
            match result {
                Some(t) => tags = Some(t),
                None => fallbacks.push(Fallback::UnusableAnswer {
                    query: QueryKind::Tag,
                    applied: "navigate without tag lines".into(),
                }),
            }
        }
        record.tags.clone_from(&tags);

        // 4. Initial decision over the panorama (Eq. 1).
        // Tiled when first read (by a backend that looks at images, or a recorder): the oracle
        // never does, so a run without recordings never tiles. `panorama_s` times the set-up
        // here; a backend's own tiling falls in its query's time.
        let begin = Instant::now();
        let panorama = {
            let first = &obs.views[0].rgb;
            let (w, h) = draw::panorama_size(first.width(), first.height(), draw::PANORAMA_GAP_PX)?;
            let views = obs.views.each_ref().map(|v| v.rgb.clone());
            LazyRgbImage::deferred(w, h, move || tiled_panorama(&views))
        };
        timings.panorama_s = secs(begin.elapsed());
        let navigate_request = NavigateRequest {
            context,
            observation: obs,
            panorama: &panorama,
            tags: tags.as_deref(),
            target: &self.target,
        };
        let begin = Instant::now();
        let result = self.reasoner.navigate(&navigate_request).await;
        timings.navigate_s = secs(begin.elapsed());
        let (answer, navigate_record) = settle(result)?;
        record.navigate = Some(navigate_record);
        let initial: NavigateAnswer = match answer {
            Some(answer) => answer,
            None => {
                // Documented default: the view with the longest free ray, target not visible.
                let begin = Instant::now();
                let best = self.views_by_free_space(obs, None, &mut cache)?;
                timings.sampling_s += secs(begin.elapsed());
                let direction = best.first().map_or(ViewLabel::Deg30, |s| s.view);
                fallbacks.push(Fallback::UnusableAnswer {
                    query: QueryKind::Navigate,
                    applied: format!(
                        "direction {direction} (longest free ray), target not visible"
                    ),
                });
                NavigateAnswer {
                    direction,
                    target_visible: false,
                    rationale: String::new(),
                    description: String::new(),
                    raw: None,
                    usage: None,
                }
            }
        };
        let a_dir = initial.direction;
        record.initial_direction = Some(a_dir);

        // 5. Verification of a claimed target (Eq. 8–9).
        let mut verified = initial.target_visible;
        if initial.target_visible && self.config.modules.target_verification {
            let request = VerifyRequest {
                context,
                observation: obs,
                view: a_dir,
                image: &obs.view(a_dir).rgb,
                target: &self.target,
            };
            let begin = Instant::now();
            let result = self.reasoner.verify(&request).await;
            timings.verification_s = secs(begin.elapsed());
            let (answer, verify_record) = settle(result)?;
            record.verification = Some(verify_record);
            verified = match answer {
                Some(answer) => answer.verified,
                None => {
                    fallbacks.push(Fallback::TargetNotVerifiable { view: a_dir });
                    false
                }
            };
        }
        record.verified_target = verified;

        // 6. Memory-based correction when the target is not (verifiedly) visible (Eq. 4–7).
        let mut final_direction = a_dir;
        let mut initial_mask: Option<ImageMask> = None;
        if !verified && self.config.modules.memory_correction {
            let begin = Instant::now();
            let mask = self.mask(obs, a_dir)?;
            let query = TriggerQuery::new(obs.pose, &obs.mount, obs.intrinsics, a_dir, &mask)?;
            let history: Vec<&MemoryNode> = self.memory.history_before(t).collect();
            let hits = self.trigger.hits(history.iter().copied(), &query);
            let retrieved =
                self.trigger.retrieve(history.iter().copied(), &query).and_then(|hit| {
                    history.get(hit.index).map(|node| RetrievedNode {
                        hit,
                        position: node.position,
                        description: node.description.clone(),
                    })
                });
            timings.trigger_s = secs(begin.elapsed());
            record.trigger = Some(TriggerRecord {
                view: a_dir,
                history_len: history.len(),
                hits,
                retrieved: retrieved.clone(),
            });
            initial_mask = Some(mask);
            if let Some(node) = retrieved {
                let rationale = (!initial.target_visible).then_some(initial.rationale.as_str());
                let request = CorrectRequest {
                    navigate: navigate_request,
                    initial_direction: a_dir,
                    historical_description: &node.description,
                    historical_position: node.position,
                    context: self.config.correction_context.then(|| CorrectionContext {
                        initial_rationale: rationale,
                        steps_ago: t.saturating_sub(node.hit.step),
                        distance_m: (node.position - position).xy().norm(),
                    }),
                };
                let begin = Instant::now();
                let result = self.reasoner.correct(&request).await;
                timings.correction_s = secs(begin.elapsed());
                let (answer, correct_record) = settle(result)?;
                record.correction = Some(correct_record);
                match answer {
                    Some(answer) => final_direction = answer.direction,
                    None => fallbacks.push(Fallback::UnusableAnswer {
                        query: QueryKind::Correct,
                        applied: format!("kept direction {a_dir}"),
                    }),
                }
            }
        }

        // 7. Memory append (Eq. 3).
        self.memory.push(MemoryNode {
            position,
            description: initial.description.clone(),
            step: t,
        })?;

        // 8. Action sampling in the final view (Eq. 10) and selection (Eq. 11).
        let begin = Instant::now();
        let cached = initial_mask.as_ref().filter(|_| final_direction == a_dir);
        let sample = match &cache[final_direction.index()] {
            Some(sample) => sample.clone(),
            None => self.sample_view(obs, final_direction, cached)?,
        };
        cache[final_direction.index()] = Some(sample.clone());
        self.explored.mark_rays(&obs.pose, &sample.rays, &self.config.sampling);
        timings.sampling_s += secs(begin.elapsed());
        let mut mode = if verified { ActionMode::Approach } else { ActionMode::Explore };
        let (mut sample, mut candidates) = self.candidates_with_fallback(
            obs,
            sample,
            mode,
            &mut fallbacks,
            &mut timings,
            &mut cache,
        )?;
        let action = loop {
            if candidates.is_empty() {
                // Nowhere to go with an arrow: a short move along the longest free ray seen.
                let best = self
                    .views_by_free_space(obs, None, &mut cache)?
                    .into_iter()
                    .flat_map(|s| s.rays)
                    .max_by(|a, b| a.free_distance_m.total_cmp(&b.free_distance_m));
                let theta = best.map_or(0.0, |r| r.theta_rad);
                let r_m = self.config.sampling.fallback_move_m;
                fallbacks.push(Fallback::NoCandidateAnywhere { r_m, theta_rad: theta });
                break PolarAction::new(r_m, theta)?;
            }
            let begin = Instant::now();
            let annotated = {
                let rgb = obs.view(sample.view).rgb.clone();
                let (camera, pose, arrows) = (sample.camera, obs.pose, candidates.clone());
                LazyRgbImage::deferred(rgb.width(), rgb.height(), move || {
                    draw_candidates(rgb.get(), &camera, &pose, &arrows, None)
                })
            };
            timings.drawing_s += secs(begin.elapsed());
            let request = SelectActionRequest {
                context,
                observation: obs,
                view: sample.view,
                annotated: &annotated,
                candidates: &candidates,
                target: &self.target,
                mode,
            };
            let begin = Instant::now();
            let result = self.reasoner.select_action(&request).await;
            timings.selection_s += secs(begin.elapsed());
            let (answer, mut selection) = settle(result)?;
            if mode == ActionMode::Approach && answer.as_ref().is_some_and(|a| a.number == 0) {
                // No arrow reaches the target (WMNav's GoalVLM answers 0): explore towards it.
                record.approach = Some(ApproachRecord {
                    view: sample.view,
                    candidates: std::mem::take(&mut candidates),
                    selection,
                    annotated: Some(annotated),
                });
                mode = ActionMode::Explore;
                (sample, candidates) = self.candidates_with_fallback(
                    obs,
                    sample,
                    mode,
                    &mut fallbacks,
                    &mut timings,
                    &mut cache,
                )?;
                continue;
            }
            let chosen = answer.as_ref().and_then(|a| a.action_in(&candidates));
            let action = match chosen {
                Some(action) => action,
                None => {
                    let fallback = Self::default_candidate(&candidates, sample.view);
                    let number = fallback.map_or(0, |c| c.number);
                    let reason = match &answer {
                        Some(a) => {
                            let reason = format!(
                                "number {} is not among 1..={}",
                                a.number,
                                candidates.len()
                            );
                            selection.unusable = Some(reason.clone());
                            reason
                        }
                        None => "unusable answer".into(),
                    };
                    fallbacks.push(Fallback::UnusableAnswer {
                        query: QueryKind::SelectAction,
                        applied: format!("{reason}: arrow {number}, closest to the view's centre"),
                    });
                    fallback.map_or(PolarAction { r_m: 0.0, theta_rad: 0.0 }, |c| c.action)
                }
            };
            record.selection = Some(selection);
            record.images.annotated = Some(annotated);
            break action;
        };
        record.final_direction = Some(sample.view);
        record.mode = Some(mode);
        record.candidates = candidates;

        // Goal estimate while approaching a verified target (Eq. 12–13).
        if mode == ActionMode::Approach {
            let estimate = endpoint_in_world(&obs.pose, &action);
            self.goals.push(estimate)?;
            record.goal_estimate = Some(estimate);
        }
        record.goal_buffer.estimates = self.goals.estimates().to_vec();
        record.goal_buffer.mean = self.goals.mean();
        record.memory_len = self.memory.len();
        record.action = Action::Move(action);
        record.fallbacks = fallbacks;
        record.images.panorama = Some(panorama);
        timings.decision_s = secs(started.elapsed());
        record.timings = timings;
        Ok(record)
    }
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
