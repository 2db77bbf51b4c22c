//! [`OracleReasoner`]: the four VLM queries answered from the privileged semantic channel.

use rememnav_geometry::{
    Camera, Observation, Pixel, Point3, Real, Vec3, ViewLabel, endpoint_in_world, wrap_angle,
};

use super::config::OracleConfig;
use super::noise::{Draws, Purpose};
use super::priors::{
    category_for_name, cooccurrence_weight, infer_room, lookalikes, room_affinity, words,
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
/// seeded noise model of [`OracleConfig::noise`](super::OracleNoise).
///
/// * **navigate**: the view where the target covers the most pixels, unless overlooked
///   (`target_miss_rate` per view); else, with `lookalike_rate` × similarity, a view that shows
///   only a look-alike (answered as if it were the target); else a direction sampled from
///   `softmax(score / direction_temperature)`, where a view's score is its co-occurrence prior
///   (related categories and doors, capped at 2) + 0.5 × the target's affinity to the room the
///   view suggests + its free space (floor fraction and farthest floor point, in `[0, 1]`).
///   With tags (semantic grounding on), a view whose tags include the target's tag has its miss
///   rate multiplied by `grounded_miss_factor`, and a view whose tags include a look-alike's tag
///   but not the target's has its look-alike rate multiplied by `grounded_lookalike_factor`.
/// * **correct**: keeps the initial direction with `correction_keep_rate`, or when the target
///   is seen there (not overlooked); otherwise chooses as navigate among the other views
///   (and not its neighbours with [`OracleConfig::correction_avoids_neighbours`]).
/// * **verify**: a visible target is accepted unless `verify_miss_rate`; a view with only a
///   look-alike is accepted with `verify_lookalike_rate` × similarity; anything else is
///   rejected.
/// * **`select_action`**: approaching, the arrow whose bearing is closest to the bearing of the
///   target's pixels (or, when the view shows none, of the most similar look-alike) plus
///   Gaussian noise; exploring, the arrow that best combines alignment with the view's centre,
///   length and unexplored space, each bearing perturbed by Gaussian noise.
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

    /// The target miss rate of a view given its tags.
    fn miss_rate(&self, target: &str, tags: Option<&[String]>) -> Real {
        let n = &self.config.noise;
        let grounded = tags.is_some_and(|t| t.iter().any(|c| c == target));
        n.target_miss_rate * if grounded { n.grounded_miss_factor } else { 1.0 }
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

    /// The navigate decision restricted to the `allowed` views (at least one must be).
    fn choose(
        &self,
        scenes: &[ViewScene],
        target: &str,
        tags: Option<&[ViewTags]>,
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
            if draws.bernoulli(miss, Purpose::TargetMiss, i as u64) {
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
            for (j, (alike, weight)) in lookalikes(target).iter().enumerate() {
                let fraction = scene.fraction(alike);
                if fraction < n.min_target_fraction {
                    continue;
                }
                let only_alike = view_tags.is_some_and(|t| {
                    t.iter().any(|c| c == alike) && !t.iter().any(|c| c == target)
                });
                let factor = if only_alike { n.grounded_lookalike_factor } else { 1.0 };
                let index = (i as u64) << 8 | j as u64;
                if draws.bernoulli(n.lookalike_rate * weight * factor, Purpose::Lookalike, index)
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
        let choice = self.choose(&scenes, &target, request.tags, &draws, [true; 6]);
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
        let target = category_for_name(navigate.target);
        let initial = request.initial_direction;
        let scenes =
            panorama(navigate.observation, self.config.floor_tolerance_m, QueryKind::Correct)?;
        let draws = self.draws(navigate.context, QueryKind::Correct);
        let keep = |rationale: String| {
            Ok(CorrectAnswer { direction: initial, rationale, raw: None, usage: None })
        };
        if draws.bernoulli(self.config.noise.correction_keep_rate, Purpose::Keep, 0) {
            return keep(format!(
                "keeping angle {} although the agent has been there before",
                initial.degrees(),
            ));
        }
        let i = initial.index();
        let fraction = scenes[i].fraction(&target);
        if fraction >= self.config.noise.min_target_fraction {
            let tags = tagged_categories(navigate.tags, initial);
            let miss = self.miss_rate(&target, tags.as_deref());
            if !draws.bernoulli(miss, Purpose::TargetMiss, i as u64) {
                return keep(format!(
                    "keeping angle {}: the {} is visible there",
                    initial.degrees(),
                    words(&target)
                ));
            }
        }
        let mut allowed = [true; 6];
        allowed[i] = false;
        if self.config.correction_avoids_neighbours {
            allowed[(i + 1) % 6] = false;
            allowed[(i + 5) % 6] = false;
        }
        let choice = self.choose(&scenes, &target, navigate.tags, &draws, allowed);
        Ok(CorrectAnswer {
            direction: choice.view,
            rationale: format!(
                "angle {} leads back to where the agent has been; {}",
                initial.degrees(),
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
        let (target_words, degrees) = (words(&target), request.view.degrees());
        let fraction = scene.fraction(&target);
        if fraction >= n.min_target_fraction {
            let verified = !draws.bernoulli(n.verify_miss_rate, Purpose::Verify, 0);
            let rationale = if verified {
                format!("a {target_words} is in view {degrees} ({:.1}% of it)", 100.0 * fraction)
            } else {
                format!("no {target_words} recognised in view {degrees} (oracle: missed)")
            };
            return Ok(VerifyAnswer { verified, rationale, raw: None, usage: None });
        }
        let answer = match closest_lookalike(&scene, &target, n.min_target_fraction) {
            Some((alike, weight)) => {
                let verified =
                    draws.bernoulli(n.verify_lookalike_rate * weight, Purpose::Verify, 1);
                let rationale = if verified {
                    format!(
                        "a {target_words} is in view {degrees} (oracle: a {} taken for it)",
                        words(alike)
                    )
                } else {
                    format!("view {degrees} shows a {}, not a {target_words}", words(alike))
                };
                VerifyAnswer { verified, rationale, raw: None, usage: None }
            }
            None => VerifyAnswer {
                verified: false,
                rationale: format!("no {target_words} in view {degrees}"),
                raw: None,
                usage: None,
            },
        };
        Ok(answer)
    }

    /// What the oracle takes for the target in `view` (the target's pixels, else the most
    /// similar look-alike's): its bearing (radians, counter-clockwise from the heading), its
    /// category and the world points of its pixels that have depth (about
    /// [`MAX_OBJECT_POINTS`], evenly subsampled; the bearing is the mean of those points).
    fn object_in_view(
        observation: &Observation,
        view: ViewLabel,
        target: &str,
        lookalikes: bool,
    ) -> BackendResult<Option<SeenObject>> {
        let (channel, image) = semantic_image(observation, view, QueryKind::SelectAction)?;
        let scene = view_semantics(observation, view, QueryKind::SelectAction)?;
        let category = if scene.fraction(target) > 0.0 {
            target.to_owned()
        } else if !lookalikes {
            return Ok(None);
        } else {
            match closest_lookalike(&scene, target, Real::MIN_POSITIVE) {
                Some((c, _)) => c.to_owned(),
                None => return Ok(None),
            }
        };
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
                last = (id, id != 0 && channel.category_of(id) == Some(category.as_str()));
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
        Ok(Some(SeenObject { bearing, category, points }))
    }

    /// Explore mode: the long arrow best aligned with `toward` (the target's bearing when it is
    /// in view, else the view's centre line θ = −α).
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
        let draws = self.draws(request.context, QueryKind::SelectAction);
        let target = category_for_name(request.target);
        let (number, rationale) = match request.mode {
            ActionMode::Explore => {
                let seen = Self::object_in_view(request.observation, request.view, &target, false)?;
                let (number, why) = self.explore_choice(request, &draws, seen.map(|o| o.bearing));
                (number, why)
            }
            ActionMode::Approach => {
                match Self::object_in_view(request.observation, request.view, &target, true)? {
                    Some(object) => {
                        let noisy = object.bearing
                            + self.config.noise.select_noise_rad * draws.normal(Purpose::Select, 0);
                        let seen = if object.category == target {
                            String::new()
                        } else {
                            format!(" (oracle: a {})", words(&object.category))
                        };
                        // Only arrows that end within reach of the object localise it (WMNav's
                        // GoalVLM: "close enough that a person standing there could touch it");
                        // when none does, answer 0 and let the agent explore towards it.
                        let reach = |c: &Candidate| {
                            let end = endpoint_in_world(&request.observation.pose, &c.action);
                            object
                                .points
                                .iter()
                                .map(|p| (p - end).xy().norm())
                                .fold(Real::INFINITY, Real::min)
                        };
                        let reaching: Vec<Candidate> = request
                            .candidates
                            .iter()
                            .filter(|c| reach(c) <= REACH_M)
                            .copied()
                            .collect();
                        if reaching.is_empty() {
                            (
                                0,
                                format!(
                                    "no arrow ends next to the {}{seen}; none fits",
                                    words(&target)
                                ),
                            )
                        } else {
                            let best = best_by(&reaching, |c| {
                                -wrap_angle(c.action.theta_rad - noisy).abs()
                            });
                            (
                                best.number,
                                format!(
                                    "arrow {} ends next to the {}{seen}",
                                    best.number,
                                    words(&target)
                                ),
                            )
                        }
                    }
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

/// The look-alike of `target` most similar to it among those covering at least `min_fraction`
/// of the view, with its weight (the first listed on ties).
fn closest_lookalike(
    scene: &ViewScene,
    target: &str,
    min_fraction: Real,
) -> Option<(&'static str, Real)> {
    lookalikes(target).iter().filter(|(c, _)| scene.fraction(c) >= min_fraction).fold(
        None,
        |best, &(c, w)| match best {
            Some((_, b)) if b >= w => best,
            _ => Some((c, w)),
        },
    )
}

/// The candidate with the highest score (the lowest number on ties). `candidates` is non-empty.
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
