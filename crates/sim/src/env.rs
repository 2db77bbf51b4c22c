//! [`SimEnvironment`]: the simulator behind the agent-facing [`Environment`] trait.
//!
//! A [`SceneRuntime`] holds what every episode of a scene shares — the scene, its renderer, the
//! motion model, the navigability grid and the geodesic fields of each target category — and is
//! built once. A [`SimEnvironment`] runs one episode on it: `reset` places the agent at the
//! episode's start and renders the six views; `step` turns and moves the body with collision (or
//! stops) and renders again.
//!
//! Ground truth stays here: the agent gets poses and images (and, when enabled, the privileged
//! semantic channel that only oracle backends read); distances to goal and the Habitat metrics are
//! read by the evaluator through [`SimEnvironment::distance_to_goal`] and
//! [`SimEnvironment::metrics`].
//!
//! With [`SimConfig::noise`] (off by default) the executed moves are drawn around the commanded
//! ones, depth is noisy, and the pose observations carry is the agent's drifting odometry
//! ([`SimEnvironment::believed_pose`]); the views are rendered, and the metrics computed, at the
//! true pose ([`SimEnvironment::true_pose`]).

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use rememnav_geometry::{
    Action, AgentPose, CameraIntrinsics, CameraMount, Environment, MotionSummary, Observation,
    Point3, PoseSource, PrivilegedObservation, Real, StepResult, ViewLabel, ViewObservation,
    wrap_angle,
};

use crate::category::Category;
use crate::episodes::{Episode, GoalObject, START_HEIGHT_TOLERANCE_M};
use crate::error::SimError;
use crate::geodesic::DistanceField;
use crate::metrics::{EpisodeMetrics, EpisodeMetricsTracker, PAPER_SUCCESS_DISTANCE_M};
use crate::motion::{BodyConfig, MotionModel};
use crate::navgrid::{NavGrid, NavGridConfig};
use crate::noise::{DepthNoiser, EpisodeNoise, NoiseConfig};
use crate::render::{RenderSettings, Renderer};
use crate::scene::Scene;

/// Settings of the simulated agent and task.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Camera intrinsics of every view.
    pub intrinsics: CameraIntrinsics,
    /// Camera mount.
    pub mount: CameraMount,
    /// Renderer settings.
    pub render: RenderSettings,
    /// The agent's body.
    pub body: BodyConfig,
    /// Success distance (1.0 m for the paper's protocol, 0.1 m for Habitat's strict one).
    pub success_distance_m: Real,
    /// Episode step limit: the episode ends (as a failure unless STOP was called) after this many
    /// actions.
    pub max_steps: u32,
    /// Whether observations carry the privileged semantic channel (for oracle backends).
    pub privileged: bool,
    /// Actuation, odometry and depth noise (all off by default).
    pub noise: NoiseConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            intrinsics: CameraIntrinsics::default(),
            mount: CameraMount::default(),
            render: RenderSettings::default(),
            body: BodyConfig::default(),
            success_distance_m: PAPER_SUCCESS_DISTANCE_M,
            max_steps: 40,
            privileged: true,
            noise: NoiseConfig::default(),
        }
    }
}

impl SimConfig {
    /// The longest episode [`SimConfig::validate`] accepts (steps; the shortest is 1).
    pub const MAX_STEPS: u32 = 100_000;
    /// The largest success distance [`SimConfig::validate`] accepts (metres; it must be above 0).
    pub const MAX_SUCCESS_DISTANCE_M: Real = 100.0;
    /// The smallest image side [`SimConfig::validate`] accepts (pixels).
    pub const MIN_IMAGE_SIDE: u32 = 16;
    /// The largest image side [`SimConfig::validate`] accepts (pixels).
    pub const MAX_IMAGE_SIDE: u32 = 4096;
    /// The highest camera mount [`SimConfig::validate`] accepts (metres; it must be above 0).
    pub const MAX_CAMERA_HEIGHT_M: Real = 10.0;

    /// Checks every field; the error names it (`max_steps`, `intrinsics.width`, `mount.tilt_rad`,
    /// `body.radius_m`, …) and what was expected. These are the bounds of the simulator's
    /// options everywhere (the CLI, the Python wheel):
    ///
    /// - `intrinsics`: width and height [`Self::MIN_IMAGE_SIDE`] to [`Self::MAX_IMAGE_SIDE`]
    ///   pixels (the field of view is in (0, π) by construction of [`CameraIntrinsics`]);
    /// - `mount`: height in (0, [`Self::MAX_CAMERA_HEIGHT_M`]] metres, tilt in (−π/2, π/2)
    ///   radians (as [`CameraMount::validate`]);
    /// - `render`: [`RenderSettings::validate`];
    /// - `body`: [`BodyConfig::validate`];
    /// - `success_distance_m`: in (0, [`Self::MAX_SUCCESS_DISTANCE_M`]] metres;
    /// - `max_steps`: 1 to [`Self::MAX_STEPS`];
    /// - `privileged`: either way;
    /// - `noise`: [`NoiseConfig::validate`].
    ///
    /// [`SceneRuntime::new`] and [`SimEnvironment::new`] call it.
    ///
    /// # Errors
    /// [`SimError::Config`] for the first field out of its bounds.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field, expected, value: String| Err(SimError::Config { field, expected, value });
        let sides = Self::MIN_IMAGE_SIDE..=Self::MAX_IMAGE_SIDE;
        let k = &self.intrinsics;
        if !sides.contains(&k.width()) {
            return bad("intrinsics.width", "16 to 4096 pixels", k.width().to_string());
        }
        if !sides.contains(&k.height()) {
            return bad("intrinsics.height", "16 to 4096 pixels", k.height().to_string());
        }
        let m = &self.mount;
        if !(m.height_m.is_finite() && m.height_m > 0.0 && m.height_m <= Self::MAX_CAMERA_HEIGHT_M)
        {
            return bad(
                "mount.height_m",
                "a height in (0, 10] metres",
                format!("{:?}", m.height_m),
            );
        }
        if !(m.tilt_rad.is_finite() && m.tilt_rad.abs() < std::f64::consts::FRAC_PI_2) {
            return bad(
                "mount.tilt_rad",
                "an angle in (−π/2, π/2) radians",
                format!("{:?}", m.tilt_rad),
            );
        }
        self.render.validate()?;
        self.body.validate()?;
        let d = self.success_distance_m;
        if !(d.is_finite() && d > 0.0 && d <= Self::MAX_SUCCESS_DISTANCE_M) {
            return bad("success_distance_m", "a distance in (0, 100] metres", format!("{d:?}"));
        }
        if !(1..=Self::MAX_STEPS).contains(&self.max_steps) {
            return bad("max_steps", "1 to 100000", self.max_steps.to_string());
        }
        self.noise.validate()
    }
}

/// What all episodes of one scene share.
pub struct SceneRuntime {
    scene: Arc<Scene>,
    renderer: Renderer,
    motion: MotionModel,
    grid: NavGrid,
    instance_categories: Arc<Vec<String>>,
    fields: Mutex<BTreeMap<Category, Arc<DistanceField>>>,
}

impl std::fmt::Debug for SceneRuntime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneRuntime")
            .field("scene", &self.scene.meta().name)
            .finish_non_exhaustive()
    }
}

impl SceneRuntime {
    /// Builds the renderer, motion model and navigability grid of a scene.
    ///
    /// # Errors
    /// [`SimError::Config`] when `config` fails [`SimConfig::validate`]; otherwise as
    /// [`MotionModel::new`] and [`NavGrid::from_scene`].
    pub fn new(scene: Arc<Scene>, config: &SimConfig) -> Result<Self, SimError> {
        config.validate()?;
        let motion = MotionModel::new(&scene, config.body)?;
        let nav = NavGridConfig {
            cell_size_m: None,
            agent_radius_m: config.body.radius_m,
            agent_height_m: config.body.height_m,
            max_step_m: config.body.max_step_m,
        };
        let grid = NavGrid::from_scene(&scene, &nav)?;
        let mut names = vec![String::new()];
        names.extend(scene.objects().iter().map(|o| o.category.as_str().to_owned()));
        let renderer = Renderer::new(Arc::clone(&scene), config.render.clone());
        Ok(Self {
            scene,
            renderer,
            motion,
            grid,
            instance_categories: Arc::new(names),
            fields: Mutex::new(BTreeMap::new()),
        })
    }

    /// The scene.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// The navigability grid.
    pub fn grid(&self) -> &NavGrid {
        &self.grid
    }

    /// The motion model.
    pub fn motion(&self) -> &MotionModel {
        &self.motion
    }

    /// The renderer.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// Checks that `episode` can start in this scene: its start is finite and on the floor plane
    /// (`|z| ≤` [`START_HEIGHT_TOLERANCE_M`]), the body's disk lies inside the scene's extent, the
    /// body touches no obstacle and has floor under it, and the start is on navigable floor.
    ///
    /// # Errors
    /// [`SimError::EpisodeStart`] naming the episode and saying which rule the start breaks.
    pub fn check_start(&self, episode: &Episode) -> Result<(), SimError> {
        let refuse = |reason: String| {
            Err(SimError::EpisodeStart {
                episode_id: episode.episode_id.clone(),
                position: episode.start_position,
                reason,
            })
        };
        let [x, y, z] = episode.start_position;
        if !(x.is_finite() && y.is_finite() && z.is_finite()) {
            return refuse("must be finite".to_owned());
        }
        if z.abs() > START_HEIGHT_TOLERANCE_M {
            return refuse(format!(
                "is not on the floor plane z = 0 (|z| at most {START_HEIGHT_TOLERANCE_M} m)"
            ));
        }
        let body = self.motion.config();
        let r = body.radius_m;
        let b = self.scene.grid().bounds();
        let inside = x - r >= b.min.x && x + r <= b.max.x && y - r >= b.min.y && y + r <= b.max.y;
        if !inside {
            return refuse(format!(
                "is outside the scene: the body (radius {r} m) must lie within x {:.3}..{:.3} m, \
                 y {:.3}..{:.3} m",
                b.min.x, b.max.x, b.min.y, b.max.y
            ));
        }
        if !self.motion.is_free(x, y) {
            let obstacle = self
                .scene
                .first_instance_in_cylinder(x, y, r, body.max_step_m, body.height_m)
                .and_then(|id| self.scene.object(id));
            return refuse(match obstacle {
                Some(o) => format!(
                    "is inside an obstacle: the body meets {} (instance {})",
                    o.category.as_str(),
                    o.id.0
                ),
                None => "is not free for the body: it touches an obstacle or has no floor under it"
                    .to_owned(),
            });
        }
        if !self.grid.is_navigable_at(x, y) {
            return refuse(
                "is not on navigable floor (too close to an obstacle or the floor's edge)"
                    .to_owned(),
            );
        }
        Ok(())
    }

    /// The geodesic field to the view points of `goals` (all instances of `category`), computed
    /// once per category and shared.
    pub fn field(&self, category: Category, goals: &[GoalObject]) -> Arc<DistanceField> {
        if let Ok(cache) = self.fields.lock()
            && let Some(f) = cache.get(&category)
        {
            return Arc::clone(f);
        }
        let sources: Vec<(Real, Real)> =
            goals.iter().flat_map(|g| g.view_points.iter().map(|v| (v[0], v[1]))).collect();
        let field = Arc::new(DistanceField::compute(&self.grid, &sources));
        if let Ok(mut cache) = self.fields.lock() {
            cache.insert(category, Arc::clone(&field));
        }
        field
    }
}

#[derive(Debug, Clone)]
struct Running {
    /// Where the body is: what is rendered and scored.
    pose: AgentPose,
    /// Where the agent's odometry says it is: what observations carry (the true pose without
    /// odometry drift).
    believed_pose: AgentPose,
    noise: EpisodeNoise,
    /// The true position at each observation so far (index = step).
    true_path: Vec<Point3>,
    step: u32,
    tracker: EpisodeMetricsTracker,
    done: bool,
    stop_called: bool,
    collisions: u32,
}

/// One episode in the simulator, behind the [`Environment`] trait.
#[derive(Debug)]
pub struct SimEnvironment {
    runtime: Arc<SceneRuntime>,
    config: SimConfig,
    episode: Episode,
    field: Arc<DistanceField>,
    running: Option<Running>,
}

impl SimEnvironment {
    /// An environment for `episode`, whose target instances are `goals`.
    ///
    /// The caller pairs the episode with its scene's runtime (`episode.scene_id` names the scene
    /// file or built-in house; a scene does not carry that id, so it is not checked here). An
    /// episode of another house whose start happens to be free would run there, with meaningless
    /// metrics.
    ///
    /// # Errors
    /// [`SimError::Config`] when `config` fails [`SimConfig::validate`],
    /// [`SimError::InvalidParameter`] when the target has no view point, and
    /// [`SimError::EpisodeStart`] when the start is outside the scene, off the floor plane, inside
    /// an obstacle or not on navigable floor ([`SceneRuntime::check_start`]): such an episode
    /// cannot run, which is not a navigation failure.
    pub fn new(
        runtime: Arc<SceneRuntime>,
        config: SimConfig,
        episode: Episode,
        goals: &[GoalObject],
    ) -> Result<Self, SimError> {
        config.validate()?;
        let bad = |reason: String| Err(SimError::InvalidParameter { field: "episode", reason });
        if goals.iter().all(|g| g.view_points.is_empty()) {
            return bad(format!("{:?}: the target has no view points", episode.episode_id));
        }
        runtime.check_start(&episode)?;
        let field = runtime.field(episode.object_category, goals);
        Ok(Self { runtime, config, episode, field, running: None })
    }

    /// The episode.
    pub fn episode(&self) -> &Episode {
        &self.episode
    }

    /// The shared scene runtime.
    pub fn runtime(&self) -> &Arc<SceneRuntime> {
        &self.runtime
    }

    /// The current true pose (`None` before reset), as [`SimEnvironment::true_pose`].
    pub fn pose(&self) -> Option<AgentPose> {
        self.true_pose()
    }

    /// Where the body truly is (`None` before reset): where the views are rendered from and what
    /// the metrics, geodesic distances and success are computed from.
    pub fn true_pose(&self) -> Option<AgentPose> {
        self.running.as_ref().map(|r| r.pose)
    }

    /// The true position at each observation of the episode so far, the reset's first (index =
    /// step): the path that was walked, whatever the observations' poses say. Empty before
    /// reset.
    pub fn true_path(&self) -> &[Point3] {
        self.running.as_ref().map_or(&[], |r| r.true_path.as_slice())
    }

    /// The pose the observations carry (`None` before reset): the true pose, or with odometry
    /// drift ([`NoiseConfig::odometry_active`]) the drifting estimate of it.
    pub fn believed_pose(&self) -> Option<AgentPose> {
        self.running.as_ref().map(|r| r.believed_pose)
    }

    /// Geodesic distance from `position` to the nearest view point of the target category.
    pub fn distance_from(&self, position: &Point3) -> Option<Real> {
        self.field.distance_at(position.x, position.y)
    }

    /// Current distance to goal (`None` before reset or when unreachable).
    pub fn distance_to_goal(&self) -> Option<Real> {
        self.running.as_ref().and_then(|r| self.distance_from(&r.pose.position))
    }

    /// Collisions so far in this episode.
    pub fn collisions(&self) -> u32 {
        self.running.as_ref().map_or(0, |r| r.collisions)
    }

    /// The Habitat metrics of the episode so far (final once it is done); `None` before reset.
    pub fn metrics(&self) -> Option<EpisodeMetrics> {
        let r = self.running.as_ref()?;
        Some(r.tracker.finish(r.stop_called, self.distance_from(&r.pose.position)))
    }

    /// Whether the episode is over.
    pub fn is_done(&self) -> bool {
        self.running.as_ref().is_some_and(|r| r.done)
    }

    /// Renders the views at the true pose `pose` and builds the observation carrying
    /// `believed_pose`, with the depth noise of `noise`.
    fn observe(
        &self,
        pose: &AgentPose,
        believed_pose: &AgentPose,
        noise: DepthNoiser,
        step: u32,
    ) -> Observation {
        // Colour is shaded when (and only when) someone first reads it.
        let renders = self.runtime.renderer.render_panorama_lazy(
            pose,
            &self.config.mount,
            self.config.intrinsics,
        );
        // Move every image into the observation (no copies): split each render into its view
        // (colour, depth with its noise added in place) and its semantic image.
        let split = |index: usize, r: crate::render::LazyViewRender| {
            let mut depth = r.depth;
            noise.apply(&mut depth, step, index);
            (ViewObservation { view: ViewLabel::ALL[index], rgb: r.rgb, depth }, r.semantic)
        };
        let [r0, r1, r2, r3, r4, r5] = renders;
        let parts =
            [split(0, r0), split(1, r1), split(2, r2), split(3, r3), split(4, r4), split(5, r5)];
        let [(o0, s0), (o1, s1), (o2, s2), (o3, s3), (o4, s4), (o5, s5)] = parts;
        let views = [o0, o1, o2, o3, o4, o5];
        let privileged = self.config.privileged.then(|| PrivilegedObservation {
            semantic: [s0, s1, s2, s3, s4, s5],
            instance_categories: Arc::clone(&self.runtime.instance_categories),
        });
        Observation {
            step,
            pose: *believed_pose,
            pose_source: if self.config.noise.odometry_active() {
                PoseSource::Odometry
            } else {
                PoseSource::GroundTruth
            },
            intrinsics: self.config.intrinsics,
            mount: self.config.mount,
            views,
            privileged,
        }
    }
}

impl Environment for SimEnvironment {
    type Error = SimError;

    fn reset(&mut self) -> Result<Observation, SimError> {
        let [x, y, z] = self.episode.start_position;
        let pose = AgentPose::new(Point3::new(x, y, z), self.episode.start_yaw_rad)?;
        // d* is measured live at reset, as Habitat does.
        let d_star = self.distance_from(&pose.position);
        // The noise streams restart: the same episode gets the same noise.
        let noise = EpisodeNoise::new(&self.config.noise, &self.episode.episode_id);
        let depth_noise = noise.depth();
        self.running = Some(Running {
            pose,
            believed_pose: pose,
            noise,
            true_path: vec![pose.position],
            step: 0,
            tracker: EpisodeMetricsTracker::new(
                self.config.success_distance_m,
                pose.position,
                d_star,
            ),
            done: false,
            stop_called: false,
            collisions: 0,
        });
        Ok(self.observe(&pose, &pose, depth_noise, 0))
    }

    fn step(&mut self, action: &Action) -> Result<StepResult, SimError> {
        let bad = |reason: &str| SimError::InvalidParameter {
            field: "action",
            reason: reason.to_owned(),
        };
        let running = self.running.as_mut().ok_or_else(|| bad("step called before reset"))?;
        if running.done {
            return Err(bad("step called after the episode ended"));
        }
        running.step += 1;
        let motion = match action {
            Action::Stop => {
                running.stop_called = true;
                running.done = true;
                None
            }
            Action::Move(polar) => {
                polar.validate()?;
                let executed = running.noise.actuate(polar);
                let mut out = self.runtime.motion.execute(&running.pose, &executed.action);
                if executed.heading_slip_rad != 0.0 {
                    // A turn in place: the body is a vertical cylinder, so it collides with
                    // nothing new.
                    out.pose.yaw_rad = wrap_angle(out.pose.yaw_rad + executed.heading_slip_rad);
                }
                let believed_before = running.believed_pose;
                running.believed_pose =
                    running.noise.odometry(&believed_before, &running.pose, &out.pose);
                running.pose = out.pose;
                running.tracker.moved_to(out.pose.position);
                running.collisions += out.collisions;
                // The agent is told the displacement its odometry measured (the true one without
                // drift), not the ground truth it could correct its drift with.
                let displacement = if self.config.noise.odometry_active() {
                    running.believed_pose.position - believed_before.position
                } else {
                    out.displacement
                };
                Some(MotionSummary { displacement, collisions: out.collisions })
            }
        };
        if running.step >= self.config.max_steps {
            running.done = true;
        }
        running.true_path.push(running.pose.position);
        let (pose, believed, step, done) =
            (running.pose, running.believed_pose, running.step, running.done);
        let depth_noise = running.noise.depth();
        Ok(StepResult {
            observation: self.observe(&pose, &believed, depth_noise, step),
            done,
            motion,
        })
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::{FRAC_PI_2, PI};

    use super::*;

    /// The field, expected text and value of `c`'s refusal, and its message.
    fn refusal(c: &SimConfig) -> (&'static str, &'static str, String, String) {
        let err = c.validate().unwrap_err();
        let text = err.to_string();
        match err {
            SimError::Config { field, expected, value } => (field, expected, value, text),
            other => panic!("not a config error: {other}"),
        }
    }

    /// `edit` applied to the default configuration.
    fn with(edit: impl FnOnce(&mut SimConfig)) -> SimConfig {
        let mut c = SimConfig::default();
        edit(&mut c);
        c
    }

    fn intrinsics(width: u32, height: u32) -> CameraIntrinsics {
        CameraIntrinsics::new(width, height, 79f64.to_radians()).unwrap()
    }

    /// Every configuration of `accepted` validates; every one of `refused` is refused naming
    /// `field`, with `expected` in the message.
    fn bounds(field: &str, expected: &str, accepted: &[SimConfig], refused: &[SimConfig]) {
        for c in accepted {
            c.validate().unwrap_or_else(|e| panic!("{field}: {c:?} refused: {e}"));
        }
        for c in refused {
            let (f, e, _, text) = refusal(c);
            assert_eq!((f, e), (field, expected), "{text}");
            assert!(
                text.starts_with(&format!("sim config field `{field}` must be {expected}, got "))
            );
        }
    }

    #[test]
    fn the_defaults_and_the_constants() {
        SimConfig::default().validate().unwrap();
        assert_eq!(SimConfig::MAX_STEPS, 100_000);
        assert_eq!(SimConfig::MAX_SUCCESS_DISTANCE_M, 100.0);
        assert_eq!((SimConfig::MIN_IMAGE_SIDE, SimConfig::MAX_IMAGE_SIDE), (16, 4096));
        assert_eq!(SimConfig::MAX_CAMERA_HEIGHT_M, 10.0);
        assert_eq!(RenderSettings::MAX_THREADS, 1024);
        assert_eq!((BodyConfig::MAX_RADIUS_M, BodyConfig::MAX_HEIGHT_M), (2.0, 10.0));
        assert_eq!(BodyConfig::MIN_SUB_STEP_M, 0.001);
    }

    #[test]
    fn max_steps_is_1_to_100000() {
        let at = |n| with(|c| c.max_steps = n);
        bounds(
            "max_steps",
            "1 to 100000",
            &[at(1), at(100_000)],
            &[at(0), at(100_001), at(u32::MAX)],
        );
        let (.., text) = refusal(&at(0));
        assert_eq!(text, "sim config field `max_steps` must be 1 to 100000, got 0");
    }

    #[test]
    fn success_distance_is_in_0_to_100_metres() {
        let at = |d| with(|c| c.success_distance_m = d);
        bounds(
            "success_distance_m",
            "a distance in (0, 100] metres",
            &[at(1e-9), at(0.1), at(100.0)],
            &[at(0.0), at(-1.0), at(100.000_001), at(Real::NAN), at(Real::INFINITY)],
        );
        let (.., text) = refusal(&at(0.0));
        assert_eq!(
            text,
            "sim config field `success_distance_m` must be a distance in (0, 100] metres, got 0.0"
        );
    }

    #[test]
    fn image_sides_are_16_to_4096_pixels() {
        let at = |w, h| with(|c| c.intrinsics = intrinsics(w, h));
        bounds(
            "intrinsics.width",
            "16 to 4096 pixels",
            &[at(16, 16), at(4096, 4096), at(16, 4096)],
            &[at(15, 480), at(4097, 480), at(1, 1)],
        );
        bounds("intrinsics.height", "16 to 4096 pixels", &[], &[at(640, 15), at(640, 4097)]);
        let (.., text) = refusal(&at(15, 480));
        assert_eq!(text, "sim config field `intrinsics.width` must be 16 to 4096 pixels, got 15");
    }

    #[test]
    fn the_mount_is_at_most_10_metres_high_and_tilted_less_than_a_right_angle() {
        let high = |h| with(|c| c.mount.height_m = h);
        bounds(
            "mount.height_m",
            "a height in (0, 10] metres",
            &[high(1e-9), high(10.0)],
            &[high(0.0), high(-0.5), high(10.000_001), high(Real::NAN)],
        );
        let tilt = |t| with(|c| c.mount.tilt_rad = t);
        let below = FRAC_PI_2 - 1e-9;
        bounds(
            "mount.tilt_rad",
            "an angle in (−π/2, π/2) radians",
            &[tilt(0.0), tilt(below), tilt(-below)],
            &[tilt(FRAC_PI_2), tilt(-FRAC_PI_2), tilt(PI), tilt(Real::NAN)],
        );
    }

    #[test]
    fn render_settings() {
        let depth = |d| with(|c| c.render.max_depth_m = d);
        bounds(
            "render.max_depth_m",
            "a distance > 0 metres, or NaN or +inf for no limit",
            &[depth(1e-6), depth(10.0), depth(f32::MAX), depth(f32::INFINITY), depth(f32::NAN)],
            &[depth(0.0), depth(-1.0), depth(f32::NEG_INFINITY)],
        );
        let threads = |n| with(|c| c.render.threads = n);
        bounds(
            "render.threads",
            "0 (every core) to 1024",
            &[threads(0), threads(1), threads(1024)],
            &[threads(1025), threads(usize::MAX)],
        );
        // Any background colour.
        with(|c| c.render.background_rgb = [255, 0, 7]).validate().unwrap();
    }

    #[test]
    fn body() {
        let radius = |r| with(|c| c.body.radius_m = r);
        bounds(
            "body.radius_m",
            "a radius in (0, 2] metres",
            &[radius(0.011), radius(2.0)],
            &[radius(0.0), radius(-0.18), radius(2.000_001), radius(Real::NAN)],
        );
        let height = |h| with(|c| c.body.height_m = h);
        bounds(
            "body.height_m",
            "a height in (0, 10] metres",
            &[height(0.051), height(10.0)],
            &[height(0.0), height(10.000_001), height(Real::INFINITY)],
        );
        let step = |s| with(|c| c.body.max_step_m = s);
        bounds(
            "body.max_step_m",
            "a height in [0, body.height_m) metres",
            &[step(0.0), step(0.879)],
            &[step(-0.01), step(0.88), step(Real::NAN)],
        );
        let sub = |s| with(|c| c.body.sub_step_m = s);
        bounds(
            "body.sub_step_m",
            "a finite distance of at least 0.001 metres",
            &[sub(0.001), sub(5.0)],
            &[sub(0.000_999), sub(0.0), sub(Real::INFINITY)],
        );
        let skin = |s| with(|c| c.body.skin_m = s);
        bounds(
            "body.skin_m",
            "a distance in (0, body.radius_m) metres",
            &[skin(1e-6), skin(0.179)],
            &[skin(0.0), skin(0.18), skin(Real::NAN)],
        );
        // Sliding and the privileged channel either way.
        with(|c| c.body.allow_slide = false).validate().unwrap();
        with(|c| c.privileged = false).validate().unwrap();
    }

    #[test]
    fn a_scene_runtime_refuses_an_invalid_config() {
        let scene = Arc::new(crate::builtin::scene(crate::builtin::SCENE_SEEDS[0]).unwrap());
        let config = with(|c| c.max_steps = 0);
        let err = SceneRuntime::new(scene, &config).unwrap_err().to_string();
        assert!(err.contains("`max_steps`"), "{err}");
    }
}
