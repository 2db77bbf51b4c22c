//! The stages of one ReMemNav decision step (`shared/DESIGN.md` § One decision step), each a
//! function with explicit inputs and a typed output that carries its own timing, so that other
//! agents (VLMnav- or WMNav-style baselines) reuse them instead of copying [`crate::Agent`]'s
//! loop.
//!
//! | stage | paper | function | output |
//! |---|---|---|---|
//! | ground | 𝒮ₜ (§ Semantic Grounding) | [`ground`] | [`Grounding`] |
//! | navigate | Eq. 1 | [`navigate`] | [`Navigation`] |
//! | verify | Eq. 8–9 | [`verify`] | [`Verification`] |
//! | recall (trigger) | Eq. 4–6 | [`recall`] | [`Recall`] |
//! | correct | Eq. 7 | [`correct`] | [`Correction`] |
//! | remember | Eq. 2–3 | [`remember`] | — |
//! | sample | Eq. 11 (in the view ā of Eq. 10) | [`sample`] | [`Candidates`] |
//! | select | Eq. 12 | [`select`] | [`Selection`] |
//! | estimate | Eq. 13–15 | [`estimate`], [`forget_abandoned`] | [`GoalUpdate`] |
//!
//! Stages never read each other's state: what one needs from another comes in as an argument.
//! The per-view sampling of a step is shared through one [`ViewSampler`], which samples each
//! view at most once.

use std::time::Instant;

use rememnav_geometry::{
    AgentPose, Camera, ImageMask, LazyRgbImage, Observation, Point3, PolarAction, Real, ViewLabel,
    endpoint_in_world, wrap_angle,
};
use rememnav_memory::{EpisodicMemory, GoalBuffer, MemoryNode, Trigger, TriggerQuery};
use serde::{Deserialize, Serialize};

use crate::backend::{
    ActionMode, CorrectAnswer, CorrectRequest, NavigateAnswer, NavigateRequest, QueryContext,
    Reasoner, SelectActionAnswer, SelectActionRequest, TagRequest, Tagger, VerifyAnswer,
    VerifyRequest, ViewTags, WithUsage,
};
use crate::config::{GoalBufferPolicy, SamplingConfig};
use crate::error::{AgentError, BackendError, QueryKind};
use crate::record::{ApproachRecord, Fallback, QueryRecord, RetrievedNode, TriggerRecord, secs};
use crate::sampling::{
    Candidate, ExploredMap, FloorTest, FreeRay, cast_rays, cast_rays_with, clip_rays_to_obstacles,
    draw_candidates, navigability_mask, number_candidates, propose,
};
use crate::usage::QueryUsage;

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

/// Puts the observation's step into an observation error raised by code that does not know it.
fn at_step(step: u32) -> impl Fn(AgentError) -> AgentError {
    move |e| match e {
        AgentError::Observation { message, .. } => AgentError::Observation { step, message },
        other => other,
    }
}

/// One view's free rays (the input of the action proposer).
#[derive(Debug, Clone)]
pub struct ViewSample {
    /// The view.
    pub view: ViewLabel,
    /// Its camera at the step's pose.
    pub camera: Camera,
    /// The free rays cast in its navigability mask.
    pub rays: Vec<FreeRay>,
}

impl ViewSample {
    /// The longest free distance of its rays (metres; 0 without rays).
    pub fn longest_free_m(&self) -> Real {
        self.rays.iter().map(|r| r.free_distance_m).fold(0.0, Real::max)
    }
}

/// The navigability masks and free rays of one step's views, each computed at most once.
#[derive(Debug)]
pub struct ViewSampler<'a> {
    observation: &'a Observation,
    sampling: SamplingConfig,
    masks: [Option<ImageMask>; 6],
    samples: [Option<ViewSample>; 6],
    seconds: f64,
}

impl<'a> ViewSampler<'a> {
    /// A sampler of `observation`'s views with `sampling`'s constants.
    pub fn new(observation: &'a Observation, sampling: SamplingConfig) -> Self {
        Self {
            observation,
            sampling,
            masks: Default::default(),
            samples: Default::default(),
            seconds: 0.0,
        }
    }

    /// The sampling constants.
    pub fn sampling(&self) -> &SamplingConfig {
        &self.sampling
    }

    /// The camera of `view` at the observation's pose.
    pub fn camera(&self, view: ViewLabel) -> Camera {
        let o = self.observation;
        Camera::for_view(o.intrinsics, &o.pose, &o.mount, view)
    }

    /// Seconds spent sampling rays so far (masks built for the trigger are not counted: the
    /// trigger stage times them).
    pub fn seconds(&self) -> f64 {
        self.seconds
    }

    /// The navigability mask of `view`, when it was computed, moved out of the sampler.
    pub fn take_mask(&mut self, view: ViewLabel) -> Option<ImageMask> {
        self.masks[view.index()].take()
    }

    /// The full navigability mask of `view` (`Mask_nav`, Eq. 5).
    ///
    /// # Errors
    /// [`AgentError::Observation`] when the depth image does not match the camera.
    pub fn mask(&mut self, view: ViewLabel) -> Result<&ImageMask, AgentError> {
        let o = self.observation;
        let tolerance = self.sampling.floor_tolerance_m;
        let slot = &mut self.masks[view.index()];
        match slot {
            Some(mask) => Ok(mask),
            None => {
                let mask = navigability_mask(
                    &o.view(view).depth,
                    &Camera::for_view(o.intrinsics, &o.pose, &o.mount, view),
                    o.pose.position.z,
                    tolerance,
                )
                .map_err(at_step(o.step))?;
                Ok(slot.insert(mask))
            }
        }
    }

    /// The free rays of `view` (timed in [`seconds`](Self::seconds)).
    ///
    /// # Errors
    /// [`AgentError::Observation`] when the depth image does not match the camera.
    pub fn sample(&mut self, view: ViewLabel) -> Result<ViewSample, AgentError> {
        if let Some(sample) = &self.samples[view.index()] {
            return Ok(sample.clone());
        }
        let begin = Instant::now();
        let o = self.observation;
        let s = &self.sampling;
        let depth = &o.view(view).depth;
        let camera = self.camera(view);
        let mut rays = match &self.masks[view.index()] {
            Some(mask) => cast_rays(depth, mask, &camera, &o.pose, view, s),
            None => {
                // Only the pixels on the rays are tested: no full mask for this view.
                let test = FloorTest::new(depth, &camera, o.pose.position.z, s.floor_tolerance_m)
                    .map_err(at_step(o.step))?;
                let is_floor = |c, r| test.is_floor(c, r);
                cast_rays_with(depth, is_floor, &camera, &o.pose, view, s)
            }
        };
        if s.clip_to_obstacles {
            clip_rays_to_obstacles(&mut rays, depth, &camera, &o.pose, s);
        }
        let sample = ViewSample { view, camera, rays };
        self.samples[view.index()] = Some(sample.clone());
        self.seconds += secs(begin.elapsed());
        Ok(sample)
    }

    /// The views other than `except`, by decreasing longest free ray (ties: view order).
    ///
    /// # Errors
    /// As [`sample`](Self::sample).
    pub fn by_free_space(
        &mut self,
        except: Option<ViewLabel>,
    ) -> Result<Vec<ViewSample>, AgentError> {
        let mut samples = Vec::with_capacity(6);
        for view in ViewLabel::ALL {
            if Some(view) != except {
                samples.push(self.sample(view)?);
            }
        }
        samples.sort_by(|a, b| b.longest_free_m().total_cmp(&a.longest_free_m()));
        Ok(samples)
    }
}

/// The semantic-grounding stage's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Grounding {
    /// 𝒮ₜ: the tags of each view, `None` when the tagger's answer was unusable.
    pub tags: Option<Vec<ViewTags>>,
    /// What the tagging cost (summed over the views).
    pub usage: Option<QueryUsage>,
    /// The fallback applied to an unusable answer.
    pub fallback: Option<Fallback>,
    /// Seconds in the tagger.
    pub seconds: f64,
}

/// Semantic grounding: 𝒮ₜ = ⟨(θᵢ, RAM(Vᵢ))⟩ from the tagger, as it returned them.
///
/// # Errors
/// [`AgentError::Backend`] for any tagger error but an unusable answer (that one is recorded,
/// and navigate runs without tag lines).
pub async fn ground(
    tagger: &dyn Tagger,
    context: QueryContext,
    observation: &Observation,
) -> Result<Grounding, AgentError> {
    let begin = Instant::now();
    let result = tagger.tag(&TagRequest { context, observation }).await;
    let seconds = secs(begin.elapsed());
    match result {
        Ok(mut tags) => {
            let usage = QueryUsage::sum(
                tags.iter_mut().filter_map(|t| t.usage.take()).collect::<Vec<_>>().iter(),
            );
            Ok(Grounding { tags: Some(tags), usage, fallback: None, seconds })
        }
        Err(BackendError::Unusable { usage, .. }) => Ok(Grounding {
            tags: None,
            usage,
            fallback: Some(Fallback::UnusableAnswer {
                query: QueryKind::Tag,
                applied: "navigate without tag lines".into(),
            }),
            seconds,
        }),
        Err(other) => Err(AgentError::Backend(other)),
    }
}

/// The initial decision's result (Eq. 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Navigation {
    /// `⟨a_dir, f_goal, e, d⟩`, or the documented default when the answer was unusable.
    pub answer: NavigateAnswer,
    /// The query as asked and answered.
    pub record: QueryRecord<NavigateAnswer>,
    /// The fallback applied to an unusable answer.
    pub fallback: Option<Fallback>,
    /// Seconds in the reasoner.
    pub seconds: f64,
}

/// The initial decision (Eq. 1): `𝓡ₜ = VLM(V_pan, 𝒮ₜ, c, q_nav)`. An unusable answer becomes
/// the view with the longest free ray, target not visible (recorded as a fallback).
///
/// # Errors
/// [`AgentError::Backend`] for any reasoner error but an unusable answer.
pub async fn navigate(
    reasoner: &dyn Reasoner,
    request: &NavigateRequest<'_>,
    sampler: &mut ViewSampler<'_>,
) -> Result<Navigation, AgentError> {
    let begin = Instant::now();
    let result = reasoner.navigate(request).await;
    let seconds = secs(begin.elapsed());
    let (answer, record) = settle(result)?;
    if let Some(answer) = answer {
        return Ok(Navigation { answer, record, fallback: None, seconds });
    }
    let direction = sampler.by_free_space(None)?.first().map_or(ViewLabel::Deg30, |s| s.view);
    let fallback = Fallback::UnusableAnswer {
        query: QueryKind::Navigate,
        applied: format!("direction {direction} (longest free ray), target not visible"),
    };
    let answer = NavigateAnswer {
        direction,
        target_visible: false,
        rationale: String::new(),
        description: String::new(),
        raw: None,
        usage: None,
    };
    Ok(Navigation { answer, record, fallback: Some(fallback), seconds })
}

/// The verification stage's result (Eq. 8).
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    /// vₜ (false when the answer was unusable).
    pub verified: bool,
    /// The query as asked and answered.
    pub record: QueryRecord<VerifyAnswer>,
    /// The fallback applied to an unusable answer.
    pub fallback: Option<Fallback>,
    /// Seconds in the reasoner.
    pub seconds: f64,
}

/// Target verification (Eq. 8): `vₜ = VLM(V^j(a_dir), c, q_ver)` on the single claimed view. An
/// unusable answer rejects the claim ([`Fallback::TargetNotVerifiable`]).
///
/// # Errors
/// [`AgentError::Backend`] for any reasoner error but an unusable answer.
pub async fn verify(
    reasoner: &dyn Reasoner,
    context: QueryContext,
    observation: &Observation,
    view: ViewLabel,
    target: &str,
) -> Result<Verification, AgentError> {
    let request =
        VerifyRequest { context, observation, view, image: &observation.view(view).rgb, target };
    let begin = Instant::now();
    let result = reasoner.verify(&request).await;
    let seconds = secs(begin.elapsed());
    let (answer, record) = settle(result)?;
    Ok(match answer {
        Some(answer) => Verification { verified: answer.verified, record, fallback: None, seconds },
        None => Verification {
            verified: false,
            record,
            fallback: Some(Fallback::TargetNotVerifiable { view }),
            seconds,
        },
    })
}

/// The trigger stage's result (Eq. 4–6).
#[derive(Debug, Clone, PartialEq)]
pub struct Recall {
    /// `𝓘_hit` and the retrieved node `i*`.
    pub record: TriggerRecord,
    /// Seconds for the mask, the projection and the retrieval.
    pub seconds: f64,
}

/// Geometry-triggered retrieval (Eq. 4–6): projects the nodes of 𝓜ₜ₋₁ (those stored before
/// `step`) into the camera of `view`; hits lie in front of it, inside `Mask_nav(view)` and
/// within τθ of its heading; `i*` is the hit furthest from the agent.
///
/// # Errors
/// [`AgentError::Observation`] when the depth image does not match the camera.
pub fn recall(
    trigger: &Trigger,
    memory: &EpisodicMemory,
    sampler: &mut ViewSampler<'_>,
    view: ViewLabel,
) -> Result<Recall, AgentError> {
    let begin = Instant::now();
    let o = sampler.observation;
    let mask = sampler.mask(view)?;
    let query = TriggerQuery::new(o.pose, &o.mount, o.intrinsics, view, mask)?;
    let history: Vec<&MemoryNode> = memory.history_before(o.step).collect();
    let hits = trigger.hits(history.iter().copied(), &query);
    let retrieved = trigger.retrieve(history.iter().copied(), &query).and_then(|hit| {
        history.get(hit.index).map(|node| RetrievedNode {
            hit,
            position: node.position,
            description: node.description.clone(),
        })
    });
    let record = TriggerRecord { view, history_len: history.len(), hits, retrieved };
    Ok(Recall { record, seconds: secs(begin.elapsed()) })
}

/// The correction stage's result (Eq. 7).
#[derive(Debug, Clone, PartialEq)]
pub struct Correction {
    /// `ã_dir` (the initial direction when the answer was unusable).
    pub direction: ViewLabel,
    /// The query as asked and answered.
    pub record: QueryRecord<CorrectAnswer>,
    /// The fallback applied to an unusable answer.
    pub fallback: Option<Fallback>,
    /// Seconds in the reasoner.
    pub seconds: f64,
}

/// History-conditioned revision (Eq. 7): `ã_dir = VLM_dir(V_pan, 𝒮ₜ, c, d_i*, q_corr)`. An
/// unusable answer keeps the initial direction.
///
/// # Errors
/// [`AgentError::Backend`] for any reasoner error but an unusable answer.
pub async fn correct(
    reasoner: &dyn Reasoner,
    request: &CorrectRequest<'_>,
) -> Result<Correction, AgentError> {
    let begin = Instant::now();
    let result = reasoner.correct(request).await;
    let seconds = secs(begin.elapsed());
    let (answer, record) = settle(result)?;
    let initial = request.initial_direction;
    Ok(match answer {
        Some(answer) => Correction { direction: answer.direction, record, fallback: None, seconds },
        None => Correction {
            direction: initial,
            record,
            fallback: Some(Fallback::UnusableAnswer {
                query: QueryKind::Correct,
                applied: format!("kept direction {initial}"),
            }),
            seconds,
        },
    })
}

/// Memory update (Eq. 3): `𝓜ₜ = Tail_K(𝓜ₜ₋₁ ⊕ (pₜ, dₜ))`.
///
/// # Errors
/// [`AgentError`] from the memory for a non-finite position.
pub fn remember(
    memory: &mut EpisodicMemory,
    position: Point3,
    description: &str,
    step: u32,
) -> Result<(), AgentError> {
    memory.push(MemoryNode { position, description: description.to_owned(), step })?;
    Ok(())
}

/// The sampling stage's result (Eq. 11).
#[derive(Debug, Clone)]
pub struct Candidates {
    /// The view the candidates are in (another one than asked after a fallback).
    pub sample: ViewSample,
    /// 𝒞ₜ, numbered from 1; empty when no view has any.
    pub candidates: Vec<Candidate>,
    /// The mode the candidates were proposed for: [`ActionMode::Approach`] only when the
    /// approached view has approach candidates.
    pub mode: ActionMode,
    /// Fallbacks applied ([`Fallback::NoApproachCandidate`], [`Fallback::NoCandidateInView`]).
    pub fallbacks: Vec<Fallback>,
    /// Seconds spent (the rays of the view are sampled by the [`ViewSampler`] and timed there).
    pub seconds: f64,
}

/// Candidate actions (Eq. 11) in `view`, whose free rays are marked explored: approach arrows
/// when `mode` is [`ActionMode::Approach`], else exploration arrows.
///
/// Fallbacks, in order: an approached view without approach arrows is explored instead
/// ([`Fallback::NoApproachCandidate`]: never exploration arrows under the approach prompt, never
/// a goal estimate from one); a view without exploration arrows gives way to the other views by
/// decreasing longest free ray ([`Fallback::NoCandidateInView`]).
///
/// # Errors
/// [`AgentError::Observation`] when a depth image does not match its camera.
pub fn sample(
    sampler: &mut ViewSampler<'_>,
    explored: &mut ExploredMap,
    view: ViewLabel,
    mode: ActionMode,
) -> Result<Candidates, AgentError> {
    let first = sampler.sample(view)?;
    let begin = Instant::now();
    let pose = sampler.observation.pose;
    let s = sampler.sampling;
    explored.mark_rays(&pose, &first.rays, &s);
    let mut fallbacks = Vec::new();
    let candidates = candidates_in(&first, mode, explored, &pose, &s);
    if !candidates.is_empty() {
        return Ok(Candidates {
            sample: first,
            candidates,
            mode,
            fallbacks,
            seconds: secs(begin.elapsed()),
        });
    }
    if mode == ActionMode::Approach {
        fallbacks.push(Fallback::NoApproachCandidate { view });
    }
    let seconds = secs(begin.elapsed());
    let mut out = explore_from(sampler, explored, first, mode == ActionMode::Approach)?;
    fallbacks.append(&mut out.fallbacks);
    out.fallbacks = fallbacks;
    out.seconds += seconds;
    Ok(out)
}

fn candidates_in(
    sample: &ViewSample,
    mode: ActionMode,
    explored: &ExploredMap,
    pose: &AgentPose,
    s: &SamplingConfig,
) -> Vec<Candidate> {
    let proposals = propose(&sample.rays, mode, explored, pose, s);
    number_candidates(&proposals, &sample.camera, pose, s)
}

/// Exploration candidates in `sample`'s view (when `try_view`), else in the other views by
/// decreasing longest free ray.
fn explore_from(
    sampler: &mut ViewSampler<'_>,
    explored: &mut ExploredMap,
    sample: ViewSample,
    try_view: bool,
) -> Result<Candidates, AgentError> {
    let pose = sampler.observation.pose;
    let s = sampler.sampling;
    let begin = Instant::now();
    if try_view {
        let candidates = candidates_in(&sample, ActionMode::Explore, explored, &pose, &s);
        if !candidates.is_empty() {
            return Ok(Candidates {
                sample,
                candidates,
                mode: ActionMode::Explore,
                fallbacks: Vec::new(),
                seconds: secs(begin.elapsed()),
            });
        }
    }
    let chosen = sample.view;
    let mut seconds = secs(begin.elapsed());
    let others = sampler.by_free_space(Some(chosen))?;
    let begin = Instant::now();
    let mut found = None;
    for other in others {
        let c = candidates_in(&other, ActionMode::Explore, explored, &pose, &s);
        if !c.is_empty() {
            explored.mark_rays(&pose, &other.rays, &s);
            found = Some((other, c));
            break;
        }
    }
    let fallback =
        Fallback::NoCandidateInView { view: chosen, used: found.as_ref().map(|(s, _)| s.view) };
    let (sample, candidates) = found.unwrap_or((sample, Vec::new()));
    seconds += secs(begin.elapsed());
    Ok(Candidates {
        sample,
        candidates,
        mode: ActionMode::Explore,
        fallbacks: vec![fallback],
        seconds,
    })
}

/// The selection stage's result (Eq. 12).
#[derive(Debug, Clone)]
pub struct Selection {
    /// aₜ = (r, θ) to execute.
    pub action: PolarAction,
    /// The mode of the arrows finally shown.
    pub mode: ActionMode,
    /// The view of the arrows finally shown.
    pub view: ViewLabel,
    /// The arrows finally shown.
    pub candidates: Vec<Candidate>,
    /// The query over them (`None` when there were none).
    pub record: Option<QueryRecord<SelectActionAnswer>>,
    /// The approach query answered 0 before the agent explored instead.
    pub approach: Option<ApproachRecord>,
    /// The annotated image of the arrows finally shown.
    pub annotated: Option<LazyRgbImage>,
    /// The approach arrow the model chose: `Some` only for a usable approach answer naming one
    /// of the arrows (Eq. 13 estimates the goal from it; fallbacks never do).
    pub goal_arrow: Option<Candidate>,
    /// Fallbacks applied (unusable answers, the fallback move, a re-sampling after 0).
    pub fallbacks: Vec<Fallback>,
    /// Seconds drawing arrows.
    pub drawing_seconds: f64,
    /// Seconds in the reasoner.
    pub selection_seconds: f64,
    /// Seconds re-sampling after an approach answered 0.
    pub sampling_seconds: f64,
}

/// The documented default when select-action's answer is unusable: the candidate closest to
/// the view's centre line (smallest |θ + α|), longer first on ties.
pub fn default_candidate(candidates: &[Candidate], view: ViewLabel) -> Option<&Candidate> {
    let centre = -view.alpha_rad();
    candidates.iter().min_by(|a, b| {
        let da = wrap_angle(a.action.theta_rad - centre).abs();
        let db = wrap_angle(b.action.theta_rad - centre).abs();
        da.total_cmp(&db).then(b.action.r_m.total_cmp(&a.action.r_m))
    })
}

/// Action selection (Eq. 12): the arrows of `proposed` drawn on its view's RGB, one query, the
/// chosen arrow's (r, θ).
///
/// * Approaching, an answer of 0 (no arrow ends near the target: WMNav's approach rule) explores
///   the same view instead (recorded in [`Selection::approach`]).
/// * An unusable answer, or a number that is not an arrow, moves along
///   [`default_candidate`] (and, approaching, estimates no goal).
/// * Without any arrow: `fallback_move_m` along the longest free ray of any view.
///
/// # Errors
/// [`AgentError::Backend`] for any reasoner error but an unusable answer;
/// [`AgentError::Observation`] from re-sampling.
pub async fn select(
    reasoner: &dyn Reasoner,
    context: QueryContext,
    target: &str,
    sampler: &mut ViewSampler<'_>,
    explored: &mut ExploredMap,
    proposed: Candidates,
) -> Result<Selection, AgentError> {
    let observation = sampler.observation;
    let Candidates { mut sample, mut candidates, mut mode, .. } = proposed;
    let mut out = Selection {
        action: PolarAction { r_m: 0.0, theta_rad: 0.0 },
        mode,
        view: sample.view,
        candidates: Vec::new(),
        record: None,
        approach: None,
        annotated: None,
        goal_arrow: None,
        fallbacks: Vec::new(),
        drawing_seconds: 0.0,
        selection_seconds: 0.0,
        sampling_seconds: 0.0,
    };
    loop {
        if candidates.is_empty() {
            // Nowhere to go with an arrow: a short move along the longest free ray seen.
            let best = sampler
                .by_free_space(None)?
                .into_iter()
                .flat_map(|s| s.rays)
                .max_by(|a, b| a.free_distance_m.total_cmp(&b.free_distance_m));
            let theta = best.map_or(0.0, |r| r.theta_rad);
            let r_m = sampler.sampling.fallback_move_m;
            out.fallbacks.push(Fallback::NoCandidateAnywhere { r_m, theta_rad: theta });
            out.action = PolarAction::new(r_m, theta)?;
            break;
        }
        let begin = Instant::now();
        let annotated = {
            let rgb = observation.view(sample.view).rgb.clone();
            let (camera, pose, arrows) = (sample.camera, observation.pose, candidates.clone());
            LazyRgbImage::deferred(rgb.width(), rgb.height(), move || {
                draw_candidates(rgb.get(), &camera, &pose, &arrows, None)
            })
        };
        out.drawing_seconds += secs(begin.elapsed());
        let request = SelectActionRequest {
            context,
            observation,
            view: sample.view,
            annotated: &annotated,
            candidates: &candidates,
            target,
            mode,
        };
        let begin = Instant::now();
        let result = reasoner.select_action(&request).await;
        out.selection_seconds += secs(begin.elapsed());
        let (answer, mut record) = settle(result)?;
        if mode == ActionMode::Approach && answer.as_ref().is_some_and(|a| a.number == 0) {
            // No arrow reaches the target (WMNav's GoalVLM answers 0): explore towards it.
            out.approach = Some(ApproachRecord {
                view: sample.view,
                candidates: std::mem::take(&mut candidates),
                selection: record,
                annotated: Some(annotated),
            });
            mode = ActionMode::Explore;
            let mut again = explore_from(sampler, explored, sample, true)?;
            out.sampling_seconds += again.seconds;
            out.fallbacks.append(&mut again.fallbacks);
            (sample, candidates) = (again.sample, again.candidates);
            continue;
        }
        let chosen =
            answer.as_ref().and_then(|a| candidates.iter().find(|c| c.number == a.number).copied());
        match chosen {
            Some(arrow) => {
                out.action = arrow.action;
                if mode == ActionMode::Approach {
                    out.goal_arrow = Some(arrow);
                }
            }
            None => {
                let (action, fallback) = unusable_selection(
                    answer.as_ref(),
                    &mut record,
                    &candidates,
                    sample.view,
                    mode,
                );
                out.action = action;
                out.fallbacks.push(fallback);
            }
        }
        out.record = Some(record);
        out.annotated = Some(annotated);
        break;
    }
    out.mode = mode;
    out.view = sample.view;
    out.candidates = candidates;
    Ok(out)
}

/// The move and the fallback record of an unusable select-action answer (or one naming no
/// arrow): [`default_candidate`]; approaching, no goal estimate.
fn unusable_selection(
    answer: Option<&SelectActionAnswer>,
    record: &mut QueryRecord<SelectActionAnswer>,
    candidates: &[Candidate],
    view: ViewLabel,
    mode: ActionMode,
) -> (PolarAction, Fallback) {
    let fallback = default_candidate(candidates, view);
    let number = fallback.map_or(0, |c| c.number);
    let reason = match answer {
        Some(a) => {
            let reason = format!("number {} is not among 1..={}", a.number, candidates.len());
            record.unusable = Some(reason.clone());
            reason
        }
        None => "unusable answer".into(),
    };
    let estimate = if mode == ActionMode::Approach { "; no goal estimate" } else { "" };
    let applied = format!("{reason}: arrow {number}, closest to the view's centre{estimate}");
    (
        fallback.map_or(PolarAction { r_m: 0.0, theta_rad: 0.0 }, |c| c.action),
        Fallback::UnusableAnswer { query: QueryKind::SelectAction, applied },
    )
}

/// Why the goal buffer was emptied (see [`GoalBufferPolicy`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum DiscardReason {
    /// The step's decision is not a verified claim (f̃ₜ = 0).
    ClaimAbandoned,
    /// The new estimate lies this far (planar metres) from the buffer's mean.
    FarFromMean {
        /// Planar distance of the new estimate to the old mean.
        distance_m: Real,
    },
}

/// Estimates the goal buffer dropped at a step, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalDiscard {
    /// Why.
    #[serde(flatten)]
    pub reason: DiscardReason,
    /// The estimates dropped.
    pub estimates: Vec<Point3>,
}

/// What the estimate stage did to the goal buffer.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GoalUpdate {
    /// 𝐠ₜ (Eq. 13), when the step chose an approach arrow.
    pub estimate: Option<Point3>,
    /// The estimates dropped first, when a rule of the policy did.
    pub discarded: Option<GoalDiscard>,
}

/// Empties 𝒢 when the step's decision is not a verified claim and
/// [`GoalBufferPolicy::clear_when_abandoned`] is on.
pub fn forget_abandoned(
    goals: &mut GoalBuffer,
    policy: &GoalBufferPolicy,
    verified: bool,
) -> Option<GoalDiscard> {
    if verified || !policy.clear_when_abandoned || goals.is_empty() {
        return None;
    }
    let estimates = goals.estimates().to_vec();
    goals.clear();
    Some(GoalDiscard { reason: DiscardReason::ClaimAbandoned, estimates })
}

/// Goal estimation (Eq. 13–14): 𝐠ₜ = pₜ + Rₜ·[r cos θ, r sin θ, 0] of the chosen approach
/// arrow, pushed into 𝒢 (emptied first when 𝐠ₜ lies farther than
/// [`GoalBufferPolicy::restart_distance_m`] from its mean). Nothing without an approach arrow.
///
/// # Errors
/// [`AgentError`] from the buffer for a non-finite estimate.
pub fn estimate(
    goals: &mut GoalBuffer,
    policy: &GoalBufferPolicy,
    pose: &AgentPose,
    goal_arrow: Option<&Candidate>,
) -> Result<GoalUpdate, AgentError> {
    let Some(arrow) = goal_arrow else {
        return Ok(GoalUpdate::default());
    };
    let estimate = endpoint_in_world(pose, &arrow.action);
    let mut discarded = None;
    if policy.restart_distance_m > 0.0
        && let Some(distance_m) = goals.planar_distance(&estimate)
        && distance_m > policy.restart_distance_m
    {
        discarded = Some(GoalDiscard {
            reason: DiscardReason::FarFromMean { distance_m },
            estimates: goals.estimates().to_vec(),
        });
        goals.clear();
    }
    goals.push(estimate)?;
    Ok(GoalUpdate { estimate: Some(estimate), discarded })
}
