//! Noise models of the simulated robot: actuation noise on polar moves, odometry drift of the
//! pose the agent is given, and depth-sensor noise.
//!
//! All three are off by default (every parameter zero), seeded by [`NoiseConfig::seed`] and the
//! episode id, and deterministic: the same configuration and episode give the same noise after
//! every reset. Each model draws from its own stream ([`EpisodeNoise`]), so turning one on does
//! not shift the draws of the others.
//!
//! - **Actuation** ([`ActuationNoise`]): the executed move is drawn around the commanded one,
//!   `r' = max(0, r + σ_r·g)` (only for `r > 0`: a pure turn does not creep) and
//!   `θ' = wrap(θ + σ_θ·g)`, then the body turns by a further heading slip `σ_slip·g` after the
//!   move. The motion model executes `(r', θ')`, so collisions apply to the executed move.
//! - **Odometry** ([`OdometryDrift`]): the true relative motion of a step, in the frame of the
//!   body before it — planar translation `Δp` of length `d` and turn `Δψ` — is measured as
//!   `Δp + σ_xy·√d·(g₁, g₂)` and `Δψ + σ_ψ·√|Δψ|·g₃ + b·d`, and composed onto the believed pose.
//!   A random walk: after a path of length `D` with no turning the believed position is off by
//!   `σ_xy·√D` per axis (standard deviation). Metrics, geodesics and success use the true pose.
//! - **Depth** ([`DepthNoise`]): every valid depth pixel (`> 0`) is dropped (set to 0, "no return")
//!   with probability `dropout_fraction`, otherwise perturbed by `σ(z) = std_m_at_1m · z²` (the
//!   quadratic growth of structured-light and stereo sensors) and clamped at 0. Colour and the
//!   semantic channel are untouched.
//!
//! `g` is a draw of the crate's `Rng::standard_normal` (`rng.rs`): an additions-only
//! approximation of a standard normal (mean 0, variance 1, tails cut at ±6), so the noise is the
//! same bit for bit on every IEEE-754 platform.

use rememnav_geometry::{AgentPose, DepthImage, Point3, PolarAction, Real, fnv1a, wrap_angle};
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::rng::Rng;

/// Stream ids of the three models, under the episode's seed.
const ACTUATION_STREAM: u64 = 1;
const ODOMETRY_STREAM: u64 = 2;
const DEPTH_STREAM: u64 = 3;

/// The noise models of the simulator, all off by default.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseConfig {
    /// Seed of every noise stream; each episode mixes in its id.
    pub seed: u64,
    /// Noise on the executed polar moves.
    pub actuation: ActuationNoise,
    /// Drift of the pose the agent is given.
    pub odometry: OdometryDrift,
    /// Noise and dropout in the rendered depth.
    pub depth: DepthNoise,
}

/// Noise on the executed polar moves (all standard deviations; zero = off).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActuationNoise {
    /// Standard deviation of the executed distance around the commanded one, in metres.
    pub r_std_m: Real,
    /// Standard deviation of the executed turn around the commanded one, in radians.
    pub theta_std_rad: Real,
    /// Standard deviation of an extra turn after the move (heading slip), in radians.
    pub heading_slip_std_rad: Real,
}

/// Drift of the pose the agent is given (zero = off: the agent is given the true pose).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OdometryDrift {
    /// Random-walk rate of the position error: after a straight path of length `d` metres, each
    /// axis of the error has standard deviation `xy_std_m_per_sqrt_m · √d` metres.
    pub xy_std_m_per_sqrt_m: Real,
    /// Random-walk rate of the heading error: after turning `a` radians, its standard deviation
    /// is `yaw_std_rad_per_sqrt_rad · √a` radians.
    pub yaw_std_rad_per_sqrt_rad: Real,
    /// A constant heading bias per metre travelled, in radians per metre (signed:
    /// counter-clockwise positive).
    pub yaw_bias_rad_per_m: Real,
}

/// Noise and dropout in the rendered depth (zero = off).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthNoise {
    /// Standard deviation of the depth error at 1 m, in metres; at depth `z` it is
    /// `std_m_at_1m · z²`.
    pub std_m_at_1m: Real,
    /// Fraction of valid pixels dropped to 0 ("no return"), in `[0, 1)`.
    pub dropout_fraction: Real,
}

impl NoiseConfig {
    /// The largest standard deviation of a distance [`NoiseConfig::validate`] accepts (metres:
    /// `actuation.r_std_m`, `depth.std_m_at_1m`, and per √m for `odometry.xy_std_m_per_sqrt_m`).
    pub const MAX_STD_M: Real = 1.0;
    /// The largest standard deviation of an angle [`NoiseConfig::validate`] accepts (radians:
    /// `actuation.theta_std_rad`, `actuation.heading_slip_std_rad`, and per √rad for
    /// `odometry.yaw_std_rad_per_sqrt_rad`).
    pub const MAX_STD_RAD: Real = 1.0;
    /// The largest heading bias [`NoiseConfig::validate`] accepts, either sign (radians per metre).
    pub const MAX_YAW_BIAS_RAD_PER_M: Real = 1.0;

    /// Checks every field; the error names it (`noise.actuation.r_std_m`, …):
    ///
    /// - the standard deviations of distances in `[0, `[`Self::MAX_STD_M`]`]`, of angles in
    ///   `[0, `[`Self::MAX_STD_RAD`]`]`;
    /// - `odometry.yaw_bias_rad_per_m` in `[−1, 1]` ([`Self::MAX_YAW_BIAS_RAD_PER_M`]);
    /// - `depth.dropout_fraction` in `[0, 1)`;
    /// - `seed`: any.
    ///
    /// [`crate::SimConfig::validate`] calls it.
    ///
    /// # Errors
    /// [`SimError::Config`] for the first field out of its bounds.
    pub fn validate(&self) -> Result<(), SimError> {
        const METRES: &str = "a standard deviation in [0, 1] metres";
        const RADIANS: &str = "a standard deviation in [0, 1] radians";
        let bad = |field, expected, value: Real| {
            Err(SimError::Config { field, expected, value: format!("{value:?}") })
        };
        let std_m = |v: Real| v.is_finite() && (0.0..=Self::MAX_STD_M).contains(&v);
        let std_rad = |v: Real| v.is_finite() && (0.0..=Self::MAX_STD_RAD).contains(&v);
        let a = &self.actuation;
        if !std_m(a.r_std_m) {
            return bad("noise.actuation.r_std_m", METRES, a.r_std_m);
        }
        if !std_rad(a.theta_std_rad) {
            return bad("noise.actuation.theta_std_rad", RADIANS, a.theta_std_rad);
        }
        if !std_rad(a.heading_slip_std_rad) {
            return bad("noise.actuation.heading_slip_std_rad", RADIANS, a.heading_slip_std_rad);
        }
        let o = &self.odometry;
        if !std_m(o.xy_std_m_per_sqrt_m) {
            return bad(
                "noise.odometry.xy_std_m_per_sqrt_m",
                "a random-walk rate in [0, 1] metres per √metre",
                o.xy_std_m_per_sqrt_m,
            );
        }
        if !std_rad(o.yaw_std_rad_per_sqrt_rad) {
            return bad(
                "noise.odometry.yaw_std_rad_per_sqrt_rad",
                "a random-walk rate in [0, 1] radians per √radian",
                o.yaw_std_rad_per_sqrt_rad,
            );
        }
        let b = o.yaw_bias_rad_per_m;
        if !(b.is_finite() && b.abs() <= Self::MAX_YAW_BIAS_RAD_PER_M) {
            return bad(
                "noise.odometry.yaw_bias_rad_per_m",
                "a bias in [−1, 1] radians per metre",
                b,
            );
        }
        let d = &self.depth;
        if !std_m(d.std_m_at_1m) {
            return bad("noise.depth.std_m_at_1m", METRES, d.std_m_at_1m);
        }
        let f = d.dropout_fraction;
        if !(f.is_finite() && (0.0..1.0).contains(&f)) {
            return bad("noise.depth.dropout_fraction", "a fraction in [0, 1)", f);
        }
        Ok(())
    }

    /// Whether any model is on.
    pub fn is_active(&self) -> bool {
        self.actuation.is_active() || self.odometry_active() || self.depth.is_active()
    }

    /// Whether odometry drifts, i.e. whether the pose in the observations (the believed pose)
    /// can differ from the true pose ([`crate::SimEnvironment::true_pose`]).
    pub fn odometry_active(&self) -> bool {
        self.odometry.is_active()
    }
}

impl ActuationNoise {
    /// Whether any parameter is non-zero.
    pub fn is_active(&self) -> bool {
        self.r_std_m != 0.0 || self.theta_std_rad != 0.0 || self.heading_slip_std_rad != 0.0
    }
}

impl OdometryDrift {
    /// Whether any parameter is non-zero.
    pub fn is_active(&self) -> bool {
        self.xy_std_m_per_sqrt_m != 0.0
            || self.yaw_std_rad_per_sqrt_rad != 0.0
            || self.yaw_bias_rad_per_m != 0.0
    }
}

impl DepthNoise {
    /// Whether any parameter is non-zero.
    pub fn is_active(&self) -> bool {
        self.std_m_at_1m != 0.0 || self.dropout_fraction != 0.0
    }

    /// The standard deviation of the depth error at depth `z_m` (metres).
    pub fn std_m_at(&self, z_m: Real) -> Real {
        self.std_m_at_1m * z_m * z_m
    }
}

/// A move as the motion model is to execute it, with the heading slip that follows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExecutedMove {
    /// The executed polar action (`r ≥ 0`, `θ` in `(−π, π]` when noise was added).
    pub action: PolarAction,
    /// The extra turn after the move, in radians (0 without slip).
    pub heading_slip_rad: Real,
}

/// The noise state of one episode: a stream per model, restarted at each reset.
#[derive(Debug, Clone)]
pub struct EpisodeNoise {
    config: NoiseConfig,
    actuation: Rng,
    odometry: Rng,
    depth: DepthNoiser,
}

/// The depth noise of one episode: stateless, each (step, view) draws from its own stream.
#[derive(Debug, Clone, Copy)]
pub struct DepthNoiser {
    config: DepthNoise,
    seed: u64,
}

impl EpisodeNoise {
    /// The noise of the episode `episode_id` under `config`, from the start of its streams.
    pub fn new(config: &NoiseConfig, episode_id: &str) -> Self {
        let episode_seed = Rng::stream(config.seed, fnv1a(episode_id.as_bytes())).next_u64();
        Self {
            config: *config,
            actuation: Rng::stream(episode_seed, ACTUATION_STREAM),
            odometry: Rng::stream(episode_seed, ODOMETRY_STREAM),
            depth: DepthNoiser {
                config: config.depth,
                seed: Rng::stream(episode_seed, DEPTH_STREAM).next_u64(),
            },
        }
    }

    /// The configuration.
    pub fn config(&self) -> &NoiseConfig {
        &self.config
    }

    /// The depth noise of the episode.
    pub fn depth(&self) -> DepthNoiser {
        self.depth
    }

    /// The move to execute for the commanded `action` (validated by the caller). Without
    /// actuation noise it is `action` itself, untouched, and nothing is drawn; with it, three
    /// normals are drawn per move whichever parameters are non-zero, so one parameter's draws
    /// do not depend on the others.
    pub fn actuate(&mut self, action: &PolarAction) -> ExecutedMove {
        let a = self.config.actuation;
        if !a.is_active() {
            return ExecutedMove { action: *action, heading_slip_rad: 0.0 };
        }
        let (g_r, g_theta, g_slip) = (
            self.actuation.standard_normal(),
            self.actuation.standard_normal(),
            self.actuation.standard_normal(),
        );
        let r_m = if action.r_m > 0.0 { (action.r_m + a.r_std_m * g_r).max(0.0) } else { 0.0 };
        let theta_rad = wrap_angle(action.theta_rad + a.theta_std_rad * g_theta);
        ExecutedMove {
            action: PolarAction { r_m, theta_rad },
            heading_slip_rad: a.heading_slip_std_rad * g_slip,
        }
    }

    /// The believed pose after a step that took the body from `true_before` to `true_after`,
    /// when it was believed to be at `believed_before`. Without odometry drift it is
    /// `true_after` itself and nothing is drawn; with it, three normals are drawn per step.
    pub fn odometry(
        &mut self,
        believed_before: &AgentPose,
        true_before: &AgentPose,
        true_after: &AgentPose,
    ) -> AgentPose {
        let o = self.config.odometry;
        if !o.is_active() {
            return *true_after;
        }
        let (g_x, g_y, g_yaw) = (
            self.odometry.standard_normal(),
            self.odometry.standard_normal(),
            self.odometry.standard_normal(),
        );
        // The true relative motion in the frame of the body before the step.
        let delta_in_world = true_after.position - true_before.position;
        let (sin_b, cos_b) = true_before.yaw_rad.sin_cos();
        let dx = cos_b * delta_in_world.x + sin_b * delta_in_world.y;
        let dy = -sin_b * delta_in_world.x + cos_b * delta_in_world.y;
        let turn = wrap_angle(true_after.yaw_rad - true_before.yaw_rad);
        let distance = dx.hypot(dy);
        // As measured.
        let xy_std = o.xy_std_m_per_sqrt_m * distance.sqrt();
        let (mx, my) = (dx + xy_std * g_x, dy + xy_std * g_y);
        let measured_turn = turn
            + o.yaw_std_rad_per_sqrt_rad * turn.abs().sqrt() * g_yaw
            + o.yaw_bias_rad_per_m * distance;
        // Composed onto the believed pose.
        let (sin_p, cos_p) = believed_before.yaw_rad.sin_cos();
        let p = believed_before.position;
        AgentPose {
            position: Point3::new(
                p.x + cos_p * mx - sin_p * my,
                p.y + sin_p * mx + cos_p * my,
                p.z,
            ),
            yaw_rad: wrap_angle(believed_before.yaw_rad + measured_turn),
        }
    }
}

impl DepthNoiser {
    /// Adds noise and dropout, in place, to the depth image of view `view` (its index in
    /// [`rememnav_geometry::ViewLabel::ALL`]) at step `step`. Pixels without a return (0, or
    /// not finite) are left as they are; a noisy value is clamped at 0 (which reads as no
    /// return). The same (episode, step, view) always gives the same image.
    pub fn apply(&self, depth: &mut DepthImage, step: u32, view: usize) {
        let c = self.config;
        if !c.is_active() {
            return;
        }
        let mut rng = Rng::stream(self.seed, u64::from(step) * 8 + view as u64);
        for z in depth.as_mut_slice() {
            if !(z.is_finite() && *z > 0.0) {
                continue;
            }
            if c.dropout_fraction > 0.0 && rng.chance(c.dropout_fraction) {
                *z = 0.0;
                continue;
            }
            if c.std_m_at_1m > 0.0 {
                let zm = Real::from(*z);
                *z = (zm + c.std_m_at(zm) * rng.standard_normal()).max(0.0) as f32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean and sample standard deviation.
    fn mean_std(xs: &[Real]) -> (Real, Real) {
        let n = xs.len() as Real;
        let mean = xs.iter().sum::<Real>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (n - 1.0);
        (mean, var.sqrt())
    }

    /// Asserts that `xs` has mean `mean` and standard deviation `std` within 5 standard errors
    /// (`std/√n` for the mean, `std/√(2n)` for the standard deviation of a normal sample).
    fn assert_moments(what: &str, xs: &[Real], mean: Real, std: Real) {
        let n = xs.len() as Real;
        let (m, s) = mean_std(xs);
        assert!((m - mean).abs() <= 5.0 * std / n.sqrt(), "{what}: mean {m}, expected {mean}");
        assert!((s - std).abs() <= 5.0 * std / (2.0 * n).sqrt(), "{what}: std {s}, expected {std}");
    }

    fn refused_field(c: &NoiseConfig) -> &'static str {
        match c.validate() {
            Err(SimError::Config { field, .. }) => field,
            other => panic!("{c:?}: not refused as a config error: {other:?}"),
        }
    }

    #[test]
    fn validate_bounds_every_field_and_names_it() {
        type Edit = fn(&mut NoiseConfig, Real);
        NoiseConfig::default().validate().unwrap();
        assert!(!NoiseConfig::default().is_active());
        let fields: [(&str, Edit, Real); 8] = [
            ("noise.actuation.r_std_m", |c, v| c.actuation.r_std_m = v, 1.0),
            ("noise.actuation.theta_std_rad", |c, v| c.actuation.theta_std_rad = v, 1.0),
            (
                "noise.actuation.heading_slip_std_rad",
                |c, v| c.actuation.heading_slip_std_rad = v,
                1.0,
            ),
            ("noise.odometry.xy_std_m_per_sqrt_m", |c, v| c.odometry.xy_std_m_per_sqrt_m = v, 1.0),
            (
                "noise.odometry.yaw_std_rad_per_sqrt_rad",
                |c, v| c.odometry.yaw_std_rad_per_sqrt_rad = v,
                1.0,
            ),
            ("noise.odometry.yaw_bias_rad_per_m", |c, v| c.odometry.yaw_bias_rad_per_m = v, 1.0),
            ("noise.depth.std_m_at_1m", |c, v| c.depth.std_m_at_1m = v, 1.0),
            ("noise.depth.dropout_fraction", |c, v| c.depth.dropout_fraction = v, 0.999),
        ];
        for (field, edit, max) in fields {
            let at = |v| {
                let mut c = NoiseConfig::default();
                edit(&mut c, v);
                c
            };
            for ok in [0.0, 0.01, max] {
                at(ok).validate().unwrap_or_else(|e| panic!("{field} = {ok}: {e}"));
                assert_eq!(at(ok).is_active(), ok != 0.0, "{field}");
            }
            // The smallest value above the bound that is refused.
            let above = if max < 1.0 { 1.0 } else { max + 1e-6 };
            for bad in [above, 1.5, Real::NAN, Real::INFINITY, Real::NEG_INFINITY] {
                assert_eq!(refused_field(&at(bad)), field, "{field} = {bad}");
            }
            if field == "noise.odometry.yaw_bias_rad_per_m" {
                at(-1.0).validate().unwrap();
                assert_eq!(refused_field(&at(-1.000_001)), field);
            } else {
                assert_eq!(refused_field(&at(-0.01)), field);
            }
        }
        let mut c = NoiseConfig::default();
        c.depth.dropout_fraction = 1.0;
        let text = c.validate().unwrap_err().to_string();
        assert_eq!(
            text,
            "sim config field `noise.depth.dropout_fraction` must be a fraction in [0, 1), got 1.0"
        );
    }

    #[test]
    fn tables_default_to_off_and_refuse_unknown_fields() {
        let c: NoiseConfig = serde_json::from_str("{}").unwrap();
        assert_eq!(c, NoiseConfig::default());
        let c: NoiseConfig =
            serde_json::from_str(r#"{"seed": 3, "depth": {"dropout_fraction": 0.1}}"#).unwrap();
        assert_eq!((c.seed, c.depth.dropout_fraction, c.depth.std_m_at_1m), (3, 0.1, 0.0));
        assert!(!c.actuation.is_active() && !c.odometry_active() && c.is_active());
        assert!(serde_json::from_str::<NoiseConfig>(r#"{"actuaton": {}}"#).is_err());
        assert!(serde_json::from_str::<NoiseConfig>(r#"{"actuation": {"r_std": 1}}"#).is_err());
    }

    #[test]
    fn without_noise_the_commanded_move_and_the_true_pose_pass_through_untouched() {
        let mut noise = EpisodeNoise::new(&NoiseConfig { seed: 5, ..NoiseConfig::default() }, "e");
        let before = (noise.actuation.clone(), noise.odometry.clone());
        // θ outside (−π, π] stays as commanded: the motion model wraps it as it always did.
        let action = PolarAction { r_m: 0.25, theta_rad: 4.0 };
        assert_eq!(noise.actuate(&action), ExecutedMove { action, heading_slip_rad: 0.0 });
        let a = AgentPose { position: Point3::new(1.0, 2.0, 0.0), yaw_rad: 0.5 };
        let b = AgentPose { position: Point3::new(1.5, 2.1, 0.0), yaw_rad: -0.7 };
        let believed = AgentPose { position: Point3::new(9.0, 9.0, 0.0), yaw_rad: 3.0 };
        assert_eq!(noise.odometry(&believed, &a, &b), b);
        assert_eq!((&noise.actuation, &noise.odometry), (&before.0, &before.1), "nothing drawn");
        let mut depth = DepthImage::from_vec(2, 1, vec![0.0, 1.5]).unwrap();
        noise.depth().apply(&mut depth, 3, 1);
        assert_eq!(depth.as_slice(), &[0.0, 1.5]);
    }

    #[test]
    fn executed_moves_have_the_configured_mean_and_spread() {
        let actuation =
            ActuationNoise { r_std_m: 0.05, theta_std_rad: 0.1, heading_slip_std_rad: 0.02 };
        let mut config = NoiseConfig { actuation, ..NoiseConfig::default() };
        let mut noise = EpisodeNoise::new(&config, "episode-7");
        let command = PolarAction { r_m: 1.0, theta_rad: 0.3 };
        let n = 20_000;
        let (mut dr, mut dtheta, mut slip) = (vec![], vec![], vec![]);
        for _ in 0..n {
            let m = noise.actuate(&command);
            dr.push(m.action.r_m - command.r_m);
            dtheta.push(wrap_angle(m.action.theta_rad - command.theta_rad));
            slip.push(m.heading_slip_rad);
        }
        assert_moments("r", &dr, 0.0, 0.05);
        assert_moments("theta", &dtheta, 0.0, 0.1);
        assert_moments("slip", &slip, 0.0, 0.02);
        // A pure turn does not creep; a short move is clamped at 0, never negative.
        let turn = noise.actuate(&PolarAction { r_m: 0.0, theta_rad: 1.0 });
        assert_eq!(turn.action.r_m, 0.0);
        config.actuation.r_std_m = 1.0;
        let mut noise = EpisodeNoise::new(&config, "episode-7");
        let short = PolarAction { r_m: 0.01, theta_rad: 0.0 };
        assert!((0..1000).all(|_| noise.actuate(&short).action.r_m >= 0.0));
    }

    /// The believed−true position errors (x and y, world frame) and heading errors after
    /// `steps` steps of `forward_m` metres each after turning `turn_rad`, for `episodes`
    /// episodes.
    fn drift(
        config: &NoiseConfig,
        episodes: usize,
        steps: usize,
        forward_m: Real,
        turn_rad: Real,
    ) -> (Vec<Real>, Vec<Real>) {
        let (mut xy, mut yaw) = (vec![], vec![]);
        for e in 0..episodes {
            let mut noise = EpisodeNoise::new(config, &format!("episode-{e}"));
            let mut truth = AgentPose { position: Point3::new(0.0, 0.0, 0.0), yaw_rad: 0.2 };
            let mut believed = truth;
            for _ in 0..steps {
                let heading = wrap_angle(truth.yaw_rad + turn_rad);
                let (s, c) = heading.sin_cos();
                let p = truth.position;
                let next = AgentPose {
                    position: Point3::new(p.x + forward_m * c, p.y + forward_m * s, 0.0),
                    yaw_rad: heading,
                };
                believed = noise.odometry(&believed, &truth, &next);
                truth = next;
            }
            let error = believed.position - truth.position;
            xy.extend([error.x, error.y]);
            yaw.push(wrap_angle(believed.yaw_rad - truth.yaw_rad));
        }
        (xy, yaw)
    }

    #[test]
    fn the_position_error_is_a_random_walk_in_the_distance_travelled() {
        let mut config = NoiseConfig::default();
        config.odometry.xy_std_m_per_sqrt_m = 0.05;
        // 25 steps of 0.4 m: 10 m, so each axis of the error has std 0.05·√10; turning 0.5 rad
        // each step checks that the noise is rotated into the world isotropically.
        for turn in [0.0, 0.5] {
            let (xy, yaw) = drift(&config, 2000, 25, 0.4, turn);
            assert_moments("position error", &xy, 0.0, 0.05 * 10f64.sqrt());
            assert!(yaw.iter().all(|e| e.abs() < 1e-9), "no heading drift configured");
        }
        // Four times the distance, twice the error.
        let (xy, _) = drift(&config, 2000, 100, 0.4, 0.0);
        assert_moments("position error at 40 m", &xy, 0.0, 0.05 * 40f64.sqrt());
    }

    #[test]
    fn the_heading_error_is_a_random_walk_in_the_angle_turned_plus_the_bias() {
        let mut config = NoiseConfig::default();
        config.odometry.yaw_std_rad_per_sqrt_rad = 0.1;
        // 20 turns of 0.5 rad without moving: 10 rad, std 0.1·√10.
        let (xy, yaw) = drift(&config, 2000, 20, 0.0, 0.5);
        assert_moments("heading error", &yaw, 0.0, 0.1 * 10f64.sqrt());
        assert!(xy.iter().all(|e| e.abs() < 1e-9), "no position drift without moving");
        // The bias alone: 10 steps of 0.3 m straight ahead turn the belief 0.01·3 rad, and the
        // position error follows from it (hand-computed: the believed path bends left).
        let mut config = NoiseConfig::default();
        config.odometry.yaw_bias_rad_per_m = 0.01;
        let (_, yaw) = drift(&config, 3, 10, 0.3, 0.0);
        for e in yaw {
            assert!((e - 0.03).abs() < 1e-12, "{e}");
        }
        let (xy, _) = drift(&config, 1, 1, 0.3, 0.0);
        // One step: the measured motion is exact, only the heading after it is biased.
        assert!(xy.iter().all(|e| e.abs() < 1e-12), "{xy:?}");
    }

    #[test]
    fn the_streams_are_per_episode_reproducible_and_independent() {
        let mut both = NoiseConfig::default();
        both.odometry.xy_std_m_per_sqrt_m = 0.05;
        let odometry_only = both;
        both.actuation.r_std_m = 0.1;
        let a = drift(&odometry_only, 3, 5, 0.4, 0.1);
        assert_eq!(a, drift(&odometry_only, 3, 5, 0.4, 0.1), "reproducible");
        assert_eq!(a, drift(&both, 3, 5, 0.4, 0.1), "actuation draws do not shift odometry's");
        let reseeded = NoiseConfig { seed: 1, ..odometry_only };
        assert_ne!(a, drift(&reseeded, 3, 5, 0.4, 0.1), "the seed matters");
        let cmd = PolarAction { r_m: 1.0, theta_rad: 0.0 };
        let first = |id: &str| EpisodeNoise::new(&both, id).actuate(&cmd);
        assert_eq!(first("a"), first("a"));
        assert_ne!(first("a"), first("b"), "each episode has its own noise");
    }

    #[test]
    fn depth_noise_grows_quadratically_and_drops_the_configured_fraction() {
        let depth = DepthNoise { std_m_at_1m: 0.01, dropout_fraction: 0.1 };
        let config = NoiseConfig { depth, ..NoiseConfig::default() };
        let noiser = EpisodeNoise::new(&config, "d").depth();
        // 100 × 100 pixels at 2 m and a band without a return.
        let (w, h) = (100u32, 100u32);
        let mut pixels = vec![2.0f32; (w * h) as usize];
        pixels[..500].fill(0.0);
        let clean = DepthImage::from_vec(w, h, pixels).unwrap();
        let (mut dropped, mut valid, mut errors) = (0usize, 0usize, vec![]);
        for step in 0..5 {
            for view in 0..6 {
                let mut img = clean.clone();
                noiser.apply(&mut img, step, view);
                let mut again = clean.clone();
                noiser.apply(&mut again, step, view);
                assert_eq!(img, again, "same (episode, step, view), same image");
                assert!(img.as_slice()[..500].iter().all(|&z| z == 0.0), "no return stays");
                for &z in &img.as_slice()[500..] {
                    valid += 1;
                    if z == 0.0 {
                        dropped += 1;
                    } else {
                        errors.push(Real::from(z) - 2.0);
                    }
                }
            }
        }
        let p = dropped as Real / valid as Real;
        let se = (0.1 * 0.9 / valid as Real).sqrt();
        assert!((p - 0.1).abs() < 5.0 * se, "dropout {p}");
        // σ(2 m) = 0.01 · 2² = 0.04 m (the f32 rounding of the image is far below it).
        assert_moments("depth error at 2 m", &errors, 0.0, 0.04);
        let mut a = clean.clone();
        let mut b = clean.clone();
        noiser.apply(&mut a, 0, 0);
        noiser.apply(&mut b, 0, 1);
        assert_ne!(a, b, "each view draws its own noise");
    }
}
