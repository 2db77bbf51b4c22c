//! [`AgentConfig`]: every knob of the decision loop, with the paper's defaults.

use rememnav_geometry::Real;
use rememnav_memory::{DEFAULT_CAPACITY, DEFAULT_STOP_DISTANCE_M, DEFAULT_TAU_THETA_DEG};
use serde::{Deserialize, Serialize};

use crate::error::AgentError;

/// The three modules the paper ablates (Table "Module-Wise Ablation"). All on by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModuleSwitches {
    /// Tag each view (RAM) and send "Angle α: tag, tag" lines with the panorama (step 3).
    pub semantic_grounding: bool,
    /// Run the geometric trigger on 𝓜ₜ₋₁ and ask the correction query on a hit (step 6).
    pub memory_correction: bool,
    /// Verify a claimed target on its single view before approaching it (step 5). When off,
    /// `target_visible` alone starts the approach (f̃ = f).
    pub target_verification: bool,
}

impl Default for ModuleSwitches {
    fn default() -> Self {
        Self { semantic_grounding: true, memory_correction: true, target_verification: true }
    }
}

/// How the depth image of the final view becomes numbered candidate moves (VLMnav/WMNav's
/// navigability mask, ray tracing and action proposer; see [`crate::sampling`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplingConfig {
    /// A pixel is floor when the height of its unprojected point is within this distance of the
    /// agent's floor height (metres). VLMnav/WMNav: 0.2 m.
    pub floor_tolerance_m: Real,
    /// Rays cast per view. VLMnav/WMNav: 60.
    pub ray_count: usize,
    /// Rays span ±`ray_span_factor`·HFOV/2 around the view's heading. VLMnav/WMNav: 1.5.
    pub ray_span_factor: Real,
    /// An exploration arrow is this fraction of the free distance along its ray. 0.66.
    pub clip_fraction: Real,
    /// Exploration arrows are at most this long (metres). 1.7 m.
    pub max_arrow_m: Real,
    /// Exploration arrows are kept only when (after clipping) longer than this (metres). 0.75 m.
    pub min_arrow_m: Real,
    /// Minimum angular spacing between exploration arrows (radians). WMNav computes
    /// `HFOV_deg / 360` and compares it with radians; for its 79° camera that is 0.2194 rad
    /// (12.6°), which we keep as an explicit radian value.
    pub spacing_rad: Real,
    /// Explored arrows are added only when further than `explore_bias · spacing_rad` from every
    /// chosen arrow (VLMnav/WMNav: 4); 0 disables the explored/unexplored distinction.
    pub explore_bias: Real,
    /// The point tested for explored-ness lies at this fraction of a ray's free distance (0.8);
    /// explored strokes reach `min(explored_probe_fraction · r, max_arrow_m)` along each ray.
    pub explored_probe_fraction: Real,
    /// Cell size of the top-down explored map (metres). VLMnav: 0.01 m (100 px/m); we use 0.05 m.
    pub explored_cell_m: Real,
    /// Half-width of the explored stroke painted along each ray (metres). VLMnav: 0.3 m.
    pub explored_stroke_half_width_m: Real,
    /// Arrow ends must lie inside the image minus this fraction of its width and height at
    /// each border. 0.04.
    pub edge_margin_fraction: Real,
    /// Approach arrows (no clipping, no cap) are spaced by more than this fraction of
    /// `spacing_rad`. WMNav: 0.45.
    pub goal_spacing_fraction: Real,
    /// Forward move (metres) when no candidate exists in any view. VLMnav's default: 0.2 m.
    pub fallback_move_m: Real,
    /// Shorten rays at obstacles lower than the body that the floor mask sees under (tables,
    /// chairs): see [`crate::sampling::clip_rays_to_obstacles`]. Neither the paper nor
    /// VLMnav/WMNav has it: `false` (the default) reproduces them.
    pub clip_to_obstacles: bool,
    /// Radius of the agent's body for that clipping (metres). The paper's agent: 0.18 m.
    pub body_radius_m: Real,
    /// Height of the agent's body for that clipping (metres). The paper's agent: 0.88 m.
    pub body_height_m: Real,
}

impl Default for SamplingConfig {
    fn default() -> Self {
        Self {
            floor_tolerance_m: 0.2,
            ray_count: 60,
            ray_span_factor: 1.5,
            clip_fraction: 0.66,
            max_arrow_m: 1.7,
            min_arrow_m: 0.75,
            spacing_rad: 79.0 / 360.0,
            explore_bias: 4.0,
            explored_probe_fraction: 0.8,
            explored_cell_m: 0.05,
            explored_stroke_half_width_m: 0.3,
            edge_margin_fraction: 0.04,
            goal_spacing_fraction: 0.45,
            fallback_move_m: 0.2,
            clip_to_obstacles: false,
            body_radius_m: 0.18,
            body_height_m: 0.88,
        }
    }
}

/// Everything the ReMemNav loop needs besides its backends. Serialisable; every run records it.
///
/// Defaults are the paper's (`../shared/DESIGN.md` § Parameters): K = 10, τθ = 40°,
/// `d_stop` = 0.8 m, 40 steps, and VLMnav/WMNav's sampling constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentConfig {
    /// Memory capacity K (Eq. 3).
    pub memory_capacity: usize,
    /// Trigger threshold τθ (Eq. 5), radians.
    pub tau_theta_rad: Real,
    /// Internal stop distance `d_stop` (Eq. 15), planar metres to the goal-buffer mean.
    pub stop_distance_m: Real,
    /// Decision steps before the loop gives up.
    pub max_steps: u32,
    /// Which modules run.
    pub modules: ModuleSwitches,
    /// Action sampling.
    pub sampling: SamplingConfig,
    /// The correction query also says how many steps ago and how far away the retrieved place
    /// is, and quotes the initial rationale (never after a rejected claim). Not in Eq. 7, whose
    /// inputs are the panorama, 𝒮ₜ, c and `d_{i*}`: `false` (the default) is the paper's query.
    pub correction_context: bool,
    /// When goal estimates are discarded (`docs/paper-fidelity.md` § Goal buffer).
    pub goal_buffer: GoalBufferPolicy,
}

/// When the goal buffer 𝒢 forgets its estimates. The paper keeps every estimate of an episode
/// and says nothing about discarding them; then an estimate from a claim the agent has since
/// abandoned (a look-alike it walked up to, a target it lost sight of) can stop it anywhere near
/// that old spot. Both rules are on by default; switching both off is the paper's literal
/// reading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoalBufferPolicy {
    /// Clear 𝒢 at a step whose decision is not a verified claim (f̃ = 0: the target is not
    /// claimed, or its claim is rejected). A verified claim whose approach finds no arrow near
    /// the target keeps 𝒢. Default true.
    pub clear_when_abandoned: bool,
    /// Clear 𝒢 before adding an estimate farther than this (planar metres) from its mean: the
    /// agent is approaching another object. 0 switches the rule off. Default 2.0 m.
    pub restart_distance_m: Real,
}

impl Default for GoalBufferPolicy {
    fn default() -> Self {
        Self { clear_when_abandoned: true, restart_distance_m: 2.0 }
    }
}

impl Default for AgentConfig {
    fn default() -> Self {
        Self {
            memory_capacity: DEFAULT_CAPACITY,
            tau_theta_rad: DEFAULT_TAU_THETA_DEG.to_radians(),
            stop_distance_m: DEFAULT_STOP_DISTANCE_M,
            max_steps: 40,
            modules: ModuleSwitches::default(),
            sampling: SamplingConfig::default(),
            correction_context: false,
            goal_buffer: GoalBufferPolicy::default(),
        }
    }
}

impl AgentConfig {
    /// The largest memory capacity K that [`AgentConfig::validate`] accepts (the smallest is 1).
    pub const MAX_MEMORY_CAPACITY: usize = 10_000;
    /// The most decision steps that [`AgentConfig::validate`] accepts (the fewest is 1). Equal
    /// to `rememnav_sim::SimConfig::MAX_STEPS`, the simulator's episode step limit (a unit test
    /// checks it; this crate depends on the simulator only for its tests).
    pub const MAX_STEPS: u32 = 100_000;
    /// The largest trigger threshold τθ that [`AgentConfig::validate`] accepts (radians, π:
    /// 180°); it must be above 0.
    pub const MAX_TAU_THETA_RAD: Real = std::f64::consts::PI;

    /// What [`AgentError::Config`] says is expected of `memory_capacity`.
    const MEMORY_CAPACITY_EXPECTED: &str = "1 to 10000";
    /// What [`AgentError::Config`] says is expected of `max_steps`.
    const MAX_STEPS_EXPECTED: &str = "1 to 100000";

    /// Checks every field; the error names the field and what was expected. These are the
    /// bounds of the agent's options everywhere (the CLI, the service, the Python wheel):
    /// `memory_capacity` 1 to [`Self::MAX_MEMORY_CAPACITY`], `max_steps` 1 to
    /// [`Self::MAX_STEPS`], `tau_theta_rad` in (0, [`Self::MAX_TAU_THETA_RAD`]].
    ///
    /// # Errors
    /// [`AgentError::Config`] for the first invalid field.
    pub fn validate(&self) -> Result<(), AgentError> {
        let bad = |field: &'static str, expected: &'static str, value: String| {
            Err(AgentError::Config { field, expected, value })
        };
        let positive = |field: &'static str, v: Real| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                bad(field, "a finite number > 0", format!("{v:?}"))
            }
        };
        let fraction = |field: &'static str, v: Real| {
            if v.is_finite() && v > 0.0 && v <= 1.0 {
                Ok(())
            } else {
                bad(field, "a number in (0, 1]", format!("{v:?}"))
            }
        };
        if !(1..=Self::MAX_MEMORY_CAPACITY).contains(&self.memory_capacity) {
            return bad(
                "memory_capacity",
                Self::MEMORY_CAPACITY_EXPECTED,
                self.memory_capacity.to_string(),
            );
        }
        if !(self.tau_theta_rad.is_finite()
            && self.tau_theta_rad > 0.0
            && self.tau_theta_rad <= Self::MAX_TAU_THETA_RAD)
        {
            return bad(
                "tau_theta_rad",
                "an angle in (0, π] radians",
                format!("{:?}", self.tau_theta_rad),
            );
        }
        positive("stop_distance_m", self.stop_distance_m)?;
        if !(1..=Self::MAX_STEPS).contains(&self.max_steps) {
            return bad("max_steps", Self::MAX_STEPS_EXPECTED, self.max_steps.to_string());
        }
        let s = &self.sampling;
        positive("sampling.floor_tolerance_m", s.floor_tolerance_m)?;
        if s.ray_count < 2 || s.ray_count > 10_000 {
            return bad("sampling.ray_count", "between 2 and 10000", s.ray_count.to_string());
        }
        positive("sampling.ray_span_factor", s.ray_span_factor)?;
        fraction("sampling.clip_fraction", s.clip_fraction)?;
        positive("sampling.max_arrow_m", s.max_arrow_m)?;
        if !(s.min_arrow_m.is_finite() && s.min_arrow_m >= 0.0 && s.min_arrow_m < s.max_arrow_m) {
            return bad(
                "sampling.min_arrow_m",
                "a number ≥ 0 and below sampling.max_arrow_m",
                format!("{:?}", s.min_arrow_m),
            );
        }
        positive("sampling.spacing_rad", s.spacing_rad)?;
        if !(s.explore_bias.is_finite() && s.explore_bias >= 0.0) {
            return bad(
                "sampling.explore_bias",
                "a finite number ≥ 0",
                format!("{:?}", s.explore_bias),
            );
        }
        fraction("sampling.explored_probe_fraction", s.explored_probe_fraction)?;
        positive("sampling.explored_cell_m", s.explored_cell_m)?;
        positive("sampling.explored_stroke_half_width_m", s.explored_stroke_half_width_m)?;
        if !(s.edge_margin_fraction.is_finite() && (0.0..0.5).contains(&s.edge_margin_fraction)) {
            return bad(
                "sampling.edge_margin_fraction",
                "a number in [0, 0.5)",
                format!("{:?}", s.edge_margin_fraction),
            );
        }
        fraction("sampling.goal_spacing_fraction", s.goal_spacing_fraction)?;
        positive("sampling.fallback_move_m", s.fallback_move_m)?;
        positive("sampling.body_radius_m", s.body_radius_m)?;
        let g = &self.goal_buffer;
        if !(g.restart_distance_m.is_finite() && g.restart_distance_m >= 0.0) {
            return bad(
                "goal_buffer.restart_distance_m",
                "a finite number ≥ 0 (0 switches the rule off)",
                format!("{:?}", g.restart_distance_m),
            );
        }
        if !(s.body_height_m.is_finite() && s.body_height_m > s.floor_tolerance_m) {
            return bad(
                "sampling.body_height_m",
                "a number above sampling.floor_tolerance_m",
                format!("{:?}", s.body_height_m),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let c = AgentConfig::default();
        assert_eq!(c.memory_capacity, 10);
        assert!((c.tau_theta_rad.to_degrees() - 40.0).abs() < 1e-12);
        assert_eq!(c.stop_distance_m, 0.8);
        assert_eq!(c.max_steps, 40);
        assert_eq!(c.sampling.ray_count, 60);
        assert!((c.sampling.spacing_rad - 0.219_444).abs() < 1e-6);
        assert!(c.modules.semantic_grounding && c.modules.memory_correction);
        assert!(c.modules.target_verification);
        // Neither the paper nor VLMnav/WMNav clips rays at low obstacles; Eq. 7 has no extra
        // context; the goal-buffer rules are our documented interpretation.
        assert!(!c.sampling.clip_to_obstacles && !c.correction_context);
        assert_eq!(
            c.goal_buffer,
            GoalBufferPolicy { clear_when_abandoned: true, restart_distance_m: 2.0 }
        );
        c.validate().unwrap();
        let bad = AgentConfig {
            goal_buffer: GoalBufferPolicy { restart_distance_m: -1.0, ..c.goal_buffer },
            ..c
        };
        let err = bad.validate().unwrap_err().to_string();
        assert!(err.contains("goal_buffer.restart_distance_m"), "{err}");
    }

    #[test]
    fn partial_json_fills_defaults_and_unknown_fields_are_refused() {
        let c: AgentConfig =
            serde_json::from_str(r#"{"modules":{"target_verification":false}}"#).unwrap();
        assert!(!c.modules.target_verification);
        assert!(c.modules.memory_correction);
        assert_eq!(c.memory_capacity, 10);
        let err = serde_json::from_str::<AgentConfig>(r#"{"memory_capacty":3}"#).unwrap_err();
        assert!(err.to_string().contains("memory_capacty"), "{err}");
    }

    #[test]
    fn validation_names_the_field() {
        let mut c = AgentConfig::default();
        c.sampling.clip_fraction = 1.5;
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains("sampling.clip_fraction") && err.contains("1.5"), "{err}");
        let c = AgentConfig { memory_capacity: 0, ..AgentConfig::default() };
        assert!(c.validate().unwrap_err().to_string().contains("memory_capacity"));
    }

    /// The error of `c`'s validation: its field, what it expected and the value, and its text.
    fn refusal(c: AgentConfig) -> (&'static str, &'static str, String, String) {
        let err = c.validate().unwrap_err();
        let text = err.to_string();
        match err {
            AgentError::Config { field, expected, value } => (field, expected, value, text),
            other => panic!("not a config error: {other}"),
        }
    }

    #[test]
    fn memory_capacity_is_1_to_10000() {
        assert_eq!(AgentConfig::MAX_MEMORY_CAPACITY, 10_000);
        let d = AgentConfig::default();
        for k in [1, 10_000] {
            AgentConfig { memory_capacity: k, ..d }.validate().unwrap();
        }
        for k in [0, 10_001] {
            let (field, expected, value, text) = refusal(AgentConfig { memory_capacity: k, ..d });
            assert_eq!((field, expected, value), ("memory_capacity", "1 to 10000", k.to_string()));
            assert_eq!(
                text,
                format!("agent config field `memory_capacity` must be 1 to 10000, got {k}")
            );
        }
        // The message is built from the constant.
        let (_, expected, _, _) = refusal(AgentConfig { memory_capacity: 0, ..d });
        assert_eq!(expected, format!("1 to {}", AgentConfig::MAX_MEMORY_CAPACITY));
    }

    #[test]
    fn max_steps_is_1_to_100000() {
        assert_eq!(AgentConfig::MAX_STEPS, 100_000);
        let d = AgentConfig::default();
        for n in [1, 100_000] {
            AgentConfig { max_steps: n, ..d }.validate().unwrap();
        }
        for n in [0, 100_001, u32::MAX] {
            let (field, expected, value, text) = refusal(AgentConfig { max_steps: n, ..d });
            assert_eq!((field, expected, value), ("max_steps", "1 to 100000", n.to_string()));
            assert_eq!(
                text,
                format!("agent config field `max_steps` must be 1 to 100000, got {n}")
            );
        }
        let (_, expected, _, _) = refusal(AgentConfig { max_steps: 0, ..d });
        assert_eq!(expected, format!("1 to {}", AgentConfig::MAX_STEPS));
    }

    #[test]
    fn the_agents_step_limit_is_the_simulators() {
        assert_eq!(AgentConfig::MAX_STEPS, rememnav_sim::SimConfig::MAX_STEPS);
    }

    #[test]
    fn tau_theta_is_in_0_to_pi() {
        assert_eq!(AgentConfig::MAX_TAU_THETA_RAD, std::f64::consts::PI);
        let d = AgentConfig::default();
        for t in [1e-9, std::f64::consts::PI] {
            AgentConfig { tau_theta_rad: t, ..d }.validate().unwrap();
        }
        for t in [0.0, -0.1, std::f64::consts::PI + 1e-9, Real::NAN, Real::INFINITY] {
            let (field, expected, _, text) = refusal(AgentConfig { tau_theta_rad: t, ..d });
            assert_eq!((field, expected), ("tau_theta_rad", "an angle in (0, π] radians"), "{t}");
            assert!(text.contains("tau_theta_rad"), "{text}");
        }
    }

    #[test]
    fn round_trips_through_json() {
        let c = AgentConfig::default();
        let back: AgentConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }
}
