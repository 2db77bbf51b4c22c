//! [`OracleReasoner`]: the four VLM queries answered from the privileged semantic channel.

use rememnav_geometry::{
    AgentPose, Camera, Observation, Pixel, Point3, Real, Vec3, ViewLabel, endpoint_in_world,
    wrap_angle,
};

use super::config::OracleConfig;
use super::noise::{Draws, Purpose, mix, name_salt};
use super::priors::{
    category_for_name, cooccurrence_weight, infer_room, lookalikes, mentions, room_affinity, words,
};
use super::scene::{ViewScene, describe_panorama, panorama, semantic_image, view_semantics};
use crate::backend::{
    ActionMode, BackendInfo, BackendResult, BoxFuture, CorrectAnswer, CorrectRequest,
    NavigateAnswer, NavigateRequest, Reasoner, SelectActionAnswer, SelectActionRequest,
    VerifyAnswer, VerifyRequest, ViewTags,
};
use crate::error::{AgentError, BackendError, QueryKind};
use crate::sampling::Candidate;

/// The co-occurrence prior of a view saturates at this sum of weights.
const PRIOR_CAP: Real = 2.0;
/// Weight of the room affinity in a direction's score.
const ROOM_WEIGHT: Real = 0.5;
/// Explore arrows: weight of the arrow's length relative to the longest one.
const LENGTH_WEIGHT: Real = 0.5;
/// Explore arrows: bonus of an arrow into unexplored space.
const UNEXPLORED_BONUS: Real = 0.25;

/// Answers the paper's four queries from [`rememnav_geometry::PrivilegedObservation`] with the
/// seeded noise model of [`OracleConfig::noise`](super::OracleNoise). `docs/oracle.md` says
/// exactly what each query reads.
///
/// Perception is shared: at one step, "the target in view *i* is overlooked" and "look-alike
/// *j* in view *i* passes for the target" are decided by latent uniforms that navigate,
/// correct and the arrow choice read alike and that verify reuses with the configured
/// correlations; decisions (direction sampling, keeping, bearing noise) draw their own.
///
/// * **navigate**: the view where the target covers the most pixels, unless overlooked
///   (`target_miss_rate` per view); else, with `lookalike_rate` × similarity, a view that shows
///   only a look-alike (answered as if it were the target); else a direction sampled from
///   `softmax(score / direction_temperature)`, where a view's score is its co-occurrence prior
///   (related categories and doors, capped at 2) + 0.5 × the target's affinity to the room the
///   view suggests + its free space (floor fraction and farthest floor point, in `[0, 1]`).
///   With tags (semantic grounding on), a view whose tags include the target's tag has its miss
///   rate multiplied by `grounded_miss_factor` and its look-alike rate by
///   `misled_lookalike_factor` (the tag may be wrong); a view whose tags include a
///   look-alike's tag but not the target's has its look-alike rate multiplied by
///   `grounded_lookalike_factor`.
/// * **correct**: keeps the initial direction with `correction_keep_rate`
///   (`correction_recall_keep_rate` when `d_i*` mentions the target), or when the target is
///   seen there (not overlooked); otherwise chooses as navigate among the views that do not
///   point at the retrieved node `p_i*` (heading within
///   [`OracleConfig::explored_half_angle_rad`] of its bearing) and are not the initial
///   direction (nor its neighbours with [`OracleConfig::correction_avoids_neighbours`]).
/// * **verify**: a visible target is accepted unless `verify_miss_rate`; a view with only
///   look-alikes is accepted when one of them passes with `verify_lookalike_rate` ×
///   similarity; anything else is rejected.
/// * **`select_action`**: approaching, the arrow ending within reach of what the oracle takes
///   for the target (its pixels when visible, else the most visible look-alike) whose bearing
///   is closest to that object's plus Gaussian noise, 0 when none ends within reach; exploring,
///   the arrow that best combines alignment with the view's centre line (with the target's
///   bearing instead when the target is visible and not overlooked), length and unexplored
///   space, each bearing perturbed by Gaussian noise.
///
/// Every draw is a pure function of the seed, the [`crate::QueryContext`], the query and a
/// salt. Without a privileged channel every query fails with [`BackendError::Unsupported`].
#[derive(Debug, Clone, PartialEq)]
pub struct OracleReasoner {
    config: OracleConfig,
}

/// A direction with why.
struct Choice {
    view: ViewLabel,
    target_visible: bool,
    rationale: String,
}

impl OracleReasoner {
    /// A reasoner with a validated configuration.
    ///
    /// # Errors
    /// [`AgentError::Config`] when the configuration is invalid.
    pub fn new(config: OracleConfig) -> Result<Self, AgentError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &OracleConfig {
        &self.config
    }

    fn draws(&self, context: crate::QueryContext, kind: QueryKind) -> Draws {
        Draws::new(self.config.seed, context, kind)
    }

    /// The perception draws shared by every query at `context`.
    fn perception(&self, context: crate::QueryContext) -> Draws {
        Draws::perception(self.config.seed, context)
    }

    /// The target miss rate of a view given its tags.
    fn miss_rate(&self, target: &str, tags: Option<&[String]>) -> Real {
        let n = &self.config.noise;
        let grounded = tags.is_some_and(|t| t.iter().any(|c| c == target));
        n.target_miss_rate * if grounded { n.grounded_miss_factor } else { 1.0 }
    }

    /// The rate at which `alike` (similarity `weight`) passes for `target` in navigate, given
    /// the view's tags: a tag naming the target (right or wrong) makes a look-alike more
    /// convincing, a tag naming only the look-alike less.
    fn lookalike_rate(
        &self,
        target: &str,
        alike: &str,
        weight: Real,
        tags: Option<&[String]>,
    ) -> Real {
        let n = &self.config.noise;
        let factor = match tags {
            Some(t) if t.iter().any(|c| c == target) => n.misled_lookalike_factor,
            Some(t) if t.iter().any(|c| c == alike) => n.grounded_lookalike_factor,
            _ => 1.0,
        };
        (n.lookalike_rate * weight * factor).min(1.0)
    }

    /// Direction score of a view for `target`: (total, prior, room, free space).
    fn score(&self, scene: &ViewScene, target: &str) -> (Real, Real, Option<&'static str>, Real) {
        let min = self.config.noise.min_target_fraction;
        let prior: Real = scene
            .objects_at_least(min)
            .map(|c| cooccurrence_weight(target, c))
            .sum::<Real>()
            .min(PRIOR_CAP);
        let visible: Vec<&str> = scene.objects_at_least(min).collect();
        let room = infer_room(&visible);
        let affinity = room.map_or(0.0, |r| room_affinity(target, r));
        let free = scene.free_space_score();
        (prior + ROOM_WEIGHT * affinity + free, prior, room, free)
    }

    /// The navigate decision restricted to the `allowed` views (at least one must be):
    /// perception from `perception`, the direction sample from `draws`.
    fn choose(
        &self,
        scenes: &[ViewScene],
        target: &str,
        tags: Option<&[ViewTags]>,
        perception: &Draws,
        draws: &Draws,
        allowed: [bool; 6],
    ) -> Choice {
        let n = &self.config.noise;
        let tag_categories: Vec<Option<Vec<String>>> =
            ViewLabel::ALL.iter().map(|view| tagged_categories(tags, *view)).collect();
        let allowed_scenes = || scenes.iter().enumerate().filter(|(i, _)| allowed[*i]);

        // 1. The target, where it is visible and not overlooked.
        let mut best_target: Option<(usize, Real)> = None;
        for (i, scene) in allowed_scenes() {
            let fraction = scene.fraction(target);
            if fraction < n.min_target_fraction {
                continue;
            }
            let miss = self.miss_rate(target, tag_categories[i].as_deref());
            if overlooked(perception, i, miss) {
                continue;
            }
            if best_target.is_none_or(|(_, b)| fraction > b) {
                best_target = Some((i, fraction));
            }
        }
        if let Some((i, fraction)) = best_target {
            let view = scenes[i].view;
            return Choice {
                view,
                target_visible: true,
                rationale: format!(
                    "the {} is visible at angle {} ({:.1}% of the view)",
                    words(target),
                    view.degrees(),
                    100.0 * fraction
                ),
            };
        }

        // 2. A look-alike mistaken for the target.
        let mut best_alike: Option<(usize, &str, Real)> = None;
        for (i, scene) in allowed_scenes() {
            let view_tags = tag_categories[i].as_deref();
            for &(alike, weight) in lookalikes(target) {
                let fraction = scene.fraction(alike);
                if fraction < n.min_target_fraction {
                    continue;
                }
                let rate = self.lookalike_rate(target, alike, weight, view_tags);
                if perception.uniform(Purpose::Lookalike, lookalike_index(i, alike)) < rate
                    && best_alike.is_none_or(|(_, _, b)| fraction * weight > b)
                {
                    best_alike = Some((i, alike, fraction * weight));
                }
            }
        }
        if let Some((i, alike, _)) = best_alike {
            let view = scenes[i].view;
            return Choice {
                view,
                target_visible: true,
                rationale: format!(
                    "the {} appears to be at angle {} (oracle: a {} taken for it)",
                    words(target),
                    view.degrees(),
                    words(alike)
                ),
            };
        }

        // 3. Explore: sample a direction from the softmax of the scores.
        let scored: Vec<Option<_>> = scenes
            .iter()
            .enumerate()
            .map(|(i, s)| allowed[i].then(|| self.score(s, target)))
            .collect();
        let totals: Vec<Option<Real>> = scored.iter().map(|s| s.map(|s| s.0)).collect();
        let index = draws
            .softmax_choice(&totals, n.direction_temperature, Purpose::Direction)
            .or_else(|| allowed.iter().position(|a| *a))
            .unwrap_or(0);
        let view = scenes[index].view;
        let rationale = match scored[index] {
            Some((total, prior, room, free)) => format!(
                "no {} in sight; angle {} scores {total:.2} (co-occurrence prior {prior:.2}, \
                 room {}, free space {free:.2})",
                words(target),
                view.degrees(),
                room.map_or_else(|| "unknown".to_owned(), words),
            ),
            None => format!("no {} in sight; angle {} by default", words(target), view.degrees()),
        };
        Choice { view, target_visible: false, rationale }
    }

    fn navigate_now(&self, request: &NavigateRequest<'_>) -> BackendResult<NavigateAnswer> {
        let target = category_for_name(request.target);
        let scenes =
            panorama(request.observation, self.config.floor_tolerance_m, QueryKind::Navigate)?;
        let draws = self.draws(request.context, QueryKind::Navigate);
        let perception = self.perception(request.context);
        let choice = self.choose(&scenes, &target, request.tags, &perception, &draws, [true; 6]);
        Ok(NavigateAnswer {
            direction: choice.view,
            target_visible: choice.target_visible,
            rationale: choice.rationale,
            description: describe_panorama(&scenes, self.config.noise.min_target_fraction),
            raw: None,
            usage: None,
        })
    }

    fn correct_now(&self, request: &CorrectRequest<'_>) -> BackendResult<CorrectAnswer> {
        let navigate = &request.navigate;
        let n = &self.config.noise;
        let target = category_for_name(navigate.target);
        let initial = request.initial_direction;
        let scenes =
            panorama(navigate.observation, self.config.floor_tolerance_m, QueryKind::Correct)?;
        let draws = self.draws(navigate.context, QueryKind::Correct);
        let perception = self.perception(navigate.context);
        let keep = |rationale: String| {
            Ok(CorrectAnswer { direction: initial, rationale, raw: None, usage: None })
        };
        // d_i*: a node whose description names the target is where the agent saw it before.
        let recalled = mentions(request.historical_description, &target);
        let keep_rate =
            if recalled { n.correction_recall_keep_rate } else { n.correction_keep_rate };
        if draws.bernoulli(keep_rate, Purpose::Keep, 0) {
            return keep(if recalled {
                format!(
                    "keeping angle {}: the {} was seen near the place visited there before",
                    initial.degrees(),
                    words(&target)
                )
            } else {
                format!(
                    "keeping angle {} although the agent has been there before",
                    initial.degrees(),
                )
            });
        }
        let i = initial.index();
        let fraction = scenes[i].fraction(&target);
        if fraction >= n.min_target_fraction {
            let tags = tagged_categories(navigate.tags, initial);
            let miss = self.miss_rate(&target, tags.as_deref());
            if !overlooked(&perception, i, miss) {
                return keep(format!(
                    "keeping angle {}: the {} is visible there",
                    initial.degrees(),
                    words(&target)
                ));
            }
        }
        // p_i*: the views heading at the retrieved node lead into explored space.
        let observation = navigate.observation;
        let explored = explored_views(
            &observation.pose,
            request.historical_position,
            self.config.explored_half_angle_rad,
        );
        let mut allowed = explored.map(|e| !e);
        allowed[i] = false;
        if self.config.correction_avoids_neighbours {
            allowed[(i + 1) % 6] = false;
            allowed[(i + 5) % 6] = false;
        }
        if !allowed.iter().any(|a| *a) {
            allowed = [true; 6];
            allowed[i] = false;
        }
        let choice = self.choose(&scenes, &target, navigate.tags, &perception, &draws, allowed);
        let avoided: Vec<String> = ViewLabel::ALL
            .iter()
            .filter(|v| !allowed[v.index()])
            .map(|v| v.degrees().to_string())
            .collect();
        Ok(CorrectAnswer {
            direction: choice.view,
            rationale: format!(
                "angle {} leads back to where the agent has been (avoiding angles {}); {}",
                initial.degrees(),
                avoided.join(", "),
                choice.rationale
            ),
            raw: None,
            usage: None,
        })
    }

    fn verify_now(&self, request: &VerifyRequest<'_>) -> BackendResult<VerifyAnswer> {
        let n = &self.config.noise;
        let target = category_for_name(request.target);
        let scene = view_semantics(request.observation, request.view, QueryKind::Verify)?;
        let draws = self.draws(request.context, QueryKind::Verify);
        let perception = self.perception(request.context);
        let i = request.view.index();
        let (target_words, degrees) = (words(&target), request.view.degrees());
        let fraction = scene.fraction(&target);
        if fraction >= n.min_target_fraction {
            let u = draws.coupled_uniform(
                &perception,
                n.miss_correlation,
                Purpose::TargetMiss,
                i as u64,
            );
            let verified = u >= n.verify_miss_rate;
            let rationale = if verified {
                format!("a {target_words} is in view {degrees} ({:.1}% of it)", 100.0 * fraction)
            } else {
                format!("no {target_words} recognised in view {degrees} (oracle: missed)")
            };
            return Ok(VerifyAnswer { verified, rationale, raw: None, usage: None });
        }
        // Each visible look-alike passes or not on its own coupled uniform; the most similar
        // one that passes (else the most similar one) is named.
        let visible =
            lookalikes(&target).iter().filter(|(c, _)| scene.fraction(c) >= n.min_target_fraction);
        let fooled = visible.clone().filter(|&&(alike, weight)| {
            draws.coupled_uniform(
                &perception,
                n.lookalike_correlation,
                Purpose::Lookalike,
                lookalike_index(i, alike),
            ) < n.verify_lookalike_rate * weight
        });
        let answer = if let Some(&(alike, _)) = most_similar(fooled) {
            VerifyAnswer {
                verified: true,
                rationale: format!(
                    "a {target_words} is in view {degrees} (oracle: a {} taken for it)",
                    words(alike)
                ),
                raw: None,
                usage: None,
            }
        } else if let Some(&(alike, _)) = most_similar(visible) {
            VerifyAnswer {
                verified: false,
                rationale: format!("view {degrees} shows a {}, not a {target_words}", words(alike)),
                raw: None,
                usage: None,
            }
        } else {
            VerifyAnswer {
                verified: false,
                rationale: format!("no {target_words} in view {degrees}"),
                raw: None,
                usage: None,
            }
        };
        Ok(answer)
    }

    /// Where `category` is in `view` (whose category counts are `scene`): its bearing
    /// (radians, counter-clockwise from the heading) and the world points of its pixels that
    /// have depth (about [`MAX_OBJECT_POINTS`], evenly subsampled; the bearing is the mean of
    /// those points). `None` when no pixel of `view` shows `category`.
    fn object_in_view(
        observation: &Observation,
        view: ViewLabel,
        scene: &ViewScene,
        category: &str,
    ) -> BackendResult<Option<SeenObject>> {
        if scene.fraction(category) <= 0.0 {
            return Ok(None);
        }
        let (channel, image) = semantic_image(observation, view, QueryKind::SelectAction)?;
        let camera =
            Camera::for_view(observation.intrinsics, &observation.pose, &observation.mount, view);
        let depth = &observation.view(view).depth;
        let width = image.width();
        // Unproject about MAX_OBJECT_POINTS of the object's pixels, evenly spread: every
        // `stride`-th one, from the category's pixel count.
        let total = scene.categories.iter().find(|(c, _)| *c == category).map_or(0, |(_, n)| *n);
        let stride = total.div_ceil(MAX_OBJECT_POINTS).max(1);
        let mut points = Vec::with_capacity(total.min(MAX_OBJECT_POINTS) + 1);
        let (mut column_sum, mut pixels) = (0.0, 0usize);
        let mut matches = 0usize;
        let mut last = (0u32, false);
        for (i, &id) in image.as_slice().iter().enumerate() {
            if id != last.0 {
                last = (id, id != 0 && channel.category_of(id) == Some(category));
            }
            if !last.1 {
                continue;
            }
            let (col, row) = ((i % width as usize) as u32, (i / width as usize) as u32);
            column_sum += Real::from(col) + 0.5;
            pixels += 1;
            matches += 1;
            if !(matches - 1).is_multiple_of(stride) {
                continue;
            }
            if let Some(&d) = depth.get(col, row)
                && d > 0.0
                && d.is_finite()
            {
                points.push(camera.unproject(Pixel::center_of(col, row), Real::from(d)));
            }
        }
        let bearing = if points.is_empty() {
            // No depth on the object: bearing of its mean column (ignores the tilt).
            let k = &observation.intrinsics;
            let u = column_sum / pixels.max(1) as Real;
            wrap_angle(-view.alpha_rad() - ((u - k.cx()) / k.fx()).atan())
        } else {
            let sum: Vec3 = points.iter().map(|p| p.coords).sum();
            let centre = Point3::from(sum / points.len() as Real);
            let rel = centre - observation.pose.position;
            wrap_angle(rel.y.atan2(rel.x) - observation.pose.yaw_rad)
        };
        Ok(Some(SeenObject { bearing, category: category.to_owned(), points }))
    }

    /// Explore mode: the long arrow best aligned with `toward` (the target's bearing when it is
    /// noticed in view, else the view's centre line θ = −α).
    fn explore_choice(
        &self,
        request: &SelectActionRequest<'_>,
        draws: &Draws,
        toward: Option<Real>,
    ) -> (u32, String) {
        let sigma = self.config.noise.select_noise_rad;
        let centre = toward.unwrap_or_else(|| wrap_angle(-request.view.alpha_rad()));
        let half_fov = request.observation.intrinsics.hfov_rad() / 2.0;
        let longest = request.candidates.iter().map(|c| c.action.r_m).fold(0.0, Real::max);
        let score = |c: &Candidate| {
            let noisy =
                c.action.theta_rad + sigma * draws.normal(Purpose::Select, u64::from(c.number));
            let alignment = -wrap_angle(noisy - centre).abs() / half_fov;
            let length = if longest > 0.0 { c.action.r_m / longest } else { 0.0 };
            alignment + LENGTH_WEIGHT * length + if c.explored { 0.0 } else { UNEXPLORED_BONUS }
        };
        let best = best_by(request.candidates, score);
        (
            best.number,
            format!(
                "arrow {} ({:.1} m) best follows angle {} into {} space",
                best.number,
                best.action.r_m,
                request.view.degrees(),
                if best.explored { "explored" } else { "unexplored" }
            ),
        )
    }

    /// Approach mode: among the arrows that end within [`REACH_M`] of the object, the one
    /// whose bearing is closest to the object's plus Gaussian noise; 0 when none does.
    fn approach_choice(
        &self,
        request: &SelectActionRequest<'_>,
        draws: &Draws,
        object: &SeenObject,
        target: &str,
    ) -> (u32, String) {
        let noisy =
            object.bearing + self.config.noise.select_noise_rad * draws.normal(Purpose::Select, 0);
        let seen = if object.category == target {
            String::new()
        } else {
            format!(" (oracle: a {})", words(&object.category))
        };
        // Only arrows that end within reach of the object localise it ("close enough that a
        // person standing there could touch it"); when none does, answer 0 and let the agent
        // explore towards it.
        let reach = |c: &Candidate| {
            let end = endpoint_in_world(&request.observation.pose, &c.action);
            object.points.iter().map(|p| (p - end).xy().norm()).fold(Real::INFINITY, Real::min)
        };
        let reaching: Vec<Candidate> =
            request.candidates.iter().filter(|c| reach(c) <= REACH_M).copied().collect();
        if reaching.is_empty() {
            return (0, format!("no arrow ends next to the {}{seen}; none fits", words(target)));
        }
        let best = best_by(&reaching, |c| -wrap_angle(c.action.theta_rad - noisy).abs());
        (best.number, format!("arrow {} ends next to the {}{seen}", best.number, words(target)))
    }

    fn select_action_now(
        &self,
        request: &SelectActionRequest<'_>,
    ) -> BackendResult<SelectActionAnswer> {
        if request.candidates.is_empty() {
            return Err(BackendError::Unusable {
                query: QueryKind::SelectAction,
                reason: "there are no candidate arrows to choose from".into(),
                raw: None,
                usage: None,
            });
        }
        let n = &self.config.noise;
        let draws = self.draws(request.context, QueryKind::SelectAction);
        let target = category_for_name(request.target);
        let (observation, view) = (request.observation, request.view);
        let scene = view_semantics(observation, view, QueryKind::SelectAction)?;
        let (number, rationale) = match request.mode {
            ActionMode::Explore => {
                // The target's bearing steers only where navigate would notice the target:
                // visible, and not overlooked on the shared draw (at the untagged miss rate:
                // this query has no tags).
                let perception = self.perception(request.context);
                let noticed = scene.fraction(&target) >= n.min_target_fraction
                    && !overlooked(&perception, view.index(), n.target_miss_rate);
                let seen = if noticed {
                    Self::object_in_view(observation, view, &scene, &target)?
                } else {
                    None
                };
                self.explore_choice(request, &draws, seen.map(|o| o.bearing))
            }
            ActionMode::Approach => {
                // What the agent takes for the target here: the target when visible, else the
                // look-alike that passed for it, else any target pixel. No verification draw:
                // that is the verification module's.
                let category = if scene.fraction(&target) >= n.min_target_fraction {
                    Some(target.as_str())
                } else if let Some(alike) =
                    most_visible_lookalike(&scene, &target, n.min_target_fraction)
                {
                    Some(alike)
                } else {
                    (scene.fraction(&target) > 0.0).then_some(target.as_str())
                };
                let object = match category {
                    Some(c) => Self::object_in_view(observation, view, &scene, c)?,
                    None => None,
                };
                match object {
                    Some(object) => self.approach_choice(request, &draws, &object, &target),
                    None => (0, format!("no {} in view; none fits", words(&target))),
                }
            }
        };
        Ok(SelectActionAnswer { number, rationale, raw: None, usage: None })
    }
}

/// The categories of the tags of `view`, `None` without tags (semantic grounding off).
fn tagged_categories(tags: Option<&[ViewTags]>, view: ViewLabel) -> Option<Vec<String>> {
    tags.map(|all| {
        all.iter()
            .filter(|t| t.view == view)
            .flat_map(|t| t.tags.iter().map(|tag| category_for_name(tag)))
            .collect()
    })
}

/// Whether the target in view `view_index` is overlooked at `rate`, on the shared perception
/// draw of that view.
fn overlooked(perception: &Draws, view_index: usize, rate: Real) -> bool {
    perception.uniform(Purpose::TargetMiss, view_index as u64) < rate
}

/// The salt of the perception draw of look-alike `alike` in view `view_index`.
fn lookalike_index(view_index: usize, alike: &str) -> u64 {
    mix(view_index as u64) ^ name_salt(alike)
}

/// The look-alike with the largest weight (the first listed on ties).
fn most_similar<'t>(
    alikes: impl Iterator<Item = &'t (&'static str, Real)>,
) -> Option<&'t (&'static str, Real)> {
    alikes.fold(None, |best, entry| match best {
        Some((_, b)) if *b >= entry.1 => best,
        _ => Some(entry),
    })
}

/// The look-alike of `target` covering at least `min_fraction` of the view with the largest
/// fraction × weight (what navigate claims when several pass; the first listed on ties).
fn most_visible_lookalike(
    scene: &ViewScene,
    target: &str,
    min_fraction: Real,
) -> Option<&'static str> {
    lookalikes(target)
        .iter()
        .map(|&(c, w)| (c, scene.fraction(c), w))
        .filter(|(_, f, _)| *f >= min_fraction)
        .fold(None, |best: Option<(&'static str, Real)>, (c, f, w)| match best {
            Some((_, b)) if b >= f * w => best,
            _ => Some((c, f * w)),
        })
        .map(|(c, _)| c)
}

/// Which views head within `half_angle_rad` of the planar bearing from the agent to
/// `node_in_world` (none when the node is where the agent stands).
fn explored_views(pose: &AgentPose, node_in_world: Point3, half_angle_rad: Real) -> [bool; 6] {
    let rel = node_in_world - pose.position;
    if rel.xy().norm() < 1e-6 {
        return [false; 6];
    }
    let bearing = wrap_angle(rel.y.atan2(rel.x) - pose.yaw_rad);
    ViewLabel::ALL.map(|v| wrap_angle(-v.alpha_rad() - bearing).abs() < half_angle_rad)
}

/// What the oracle sees of an object in one view.
struct SeenObject {
    bearing: Real,
    category: String,
    points: Vec<Point3>,
}

/// At most this many object points are kept for the reach test.
const MAX_OBJECT_POINTS: usize = 512;

/// An approach arrow localises the object when its end lies within this planar distance of one
/// of the object's points (metres).
const REACH_M: Real = 1.0;

/// The candidate with the highest score (the lowest number on ties). `candidates` is non-empty.
fn best_by(candidates: &[Candidate], score: impl Fn(&Candidate) -> Real) -> &Candidate {
    let mut best = &candidates[0];
    let mut best_score = score(best);
    for c in &candidates[1..] {
        let s = score(c);
        if s > best_score {
            best = c;
            best_score = s;
        }
    }
    best
}

impl Reasoner for OracleReasoner {
    fn info(&self) -> BackendInfo {
        self.config.backend_info()
    }

    fn navigate<'a>(
        &'a self,
        request: &'a NavigateRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<NavigateAnswer>> {
        Box::pin(std::future::ready(self.navigate_now(request)))
    }

    fn correct<'a>(
        &'a self,
        request: &'a CorrectRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<CorrectAnswer>> {
        Box::pin(std::future::ready(self.correct_now(request)))
    }

    fn verify<'a>(
        &'a self,
        request: &'a VerifyRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<VerifyAnswer>> {
        Box::pin(std::future::ready(self.verify_now(request)))
    }

    fn select_action<'a>(
        &'a self,
        request: &'a SelectActionRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<SelectActionAnswer>> {
        Box::pin(std::future::ready(self.select_action_now(request)))
    }
}
