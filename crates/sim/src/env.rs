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

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use rememnav_geometry::{
    Action, AgentPose, CameraIntrinsics, CameraMount, Environment, MotionSummary, Observation,
    Point3, PrivilegedObservation, Real, StepResult, ViewLabel, ViewObservation,
};

use crate::category::Category;
use crate::episodes::{Episode, GoalObject, START_HEIGHT_TOLERANCE_M};
use crate::error::SimError;
use crate::geodesic::DistanceField;
use crate::metrics::{EpisodeMetrics, EpisodeMetricsTracker, PAPER_SUCCESS_DISTANCE_M};
use crate::motion::{BodyConfig, MotionModel};
use crate::navgrid::{NavGrid, NavGridConfig};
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
        }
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
    /// As [`MotionModel::new`] and [`NavGrid::from_scene`].
    pub fn new(scene: Arc<Scene>, config: &SimConfig) -> Result<Self, SimError> {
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
    pose: AgentPose,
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

    /// The current pose (`None` before reset).
    pub fn pose(&self) -> Option<AgentPose> {
        self.running.as_ref().map(|r| r.pose)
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

    fn observe(&self, pose: &AgentPose, step: u32) -> Observation {
        // Colour is shaded when (and only when) someone first reads it.
        let renders = self.runtime.renderer.render_panorama_lazy(
            pose,
            &self.config.mount,
            self.config.intrinsics,
        );
        // Move every image into the observation (no copies): split each render into its view
        // (colour, depth) and its semantic image.
        let split = |view: ViewLabel, r: crate::render::LazyViewRender| {
            (ViewObservation { view, rgb: r.rgb, depth: r.depth }, r.semantic)
        };
        let [r0, r1, r2, r3, r4, r5] = renders;
        let [v0, v1, v2, v3, v4, v5] = ViewLabel::ALL;
        let parts = [
            split(v0, r0),
            split(v1, r1),
            split(v2, r2),
            split(v3, r3),
            split(v4, r4),
            split(v5, r5),
        ];
        let [(o0, s0), (o1, s1), (o2, s2), (o3, s3), (o4, s4), (o5, s5)] = parts;
        let views = [o0, o1, o2, o3, o4, o5];
        let privileged = self.config.privileged.then(|| PrivilegedObservation {
            semantic: [s0, s1, s2, s3, s4, s5],
            instance_categories: Arc::clone(&self.runtime.instance_categories),
        });
        Observation {
            step,
            pose: *pose,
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
        self.running = Some(Running {
            pose,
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
        Ok(self.observe(&pose, 0))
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
                let out = self.runtime.motion.execute(&running.pose, polar);
                running.pose = out.pose;
                running.tracker.moved_to(out.pose.position);
                running.collisions += out.collisions;
                Some(MotionSummary { displacement: out.displacement, collisions: out.collisions })
            }
        };
        if running.step >= self.config.max_steps {
            running.done = true;
        }
        let (pose, step, done) = (running.pose, running.step, running.done);
        Ok(StepResult { observation: self.observe(&pose, step), done, motion })
    }
}
