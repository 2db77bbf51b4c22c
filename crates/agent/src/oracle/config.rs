//! [`OracleConfig`] and [`OracleNoise`]: the seed and the documented noise model of the oracle
//! backends.

use rememnav_geometry::Real;
use serde::{Deserialize, Serialize};

use crate::error::AgentError;

/// How far the oracle's answers are from the ground truth of the privileged semantic channel.
///
/// Pixel thresholds are fractions of the image area, so that 160×120 and 640×480 renders
/// behave alike. Rates are probabilities in `[0, 1]`; each draw is a pure function of the
/// seed, the [`crate::QueryContext`], the query and a per-draw salt (see `oracle::noise`).
///
/// Perception is shared: navigate, correct, verify and the arrow choice at one step read the
/// same latent uniform for "is the target in view *i* overlooked" and "does look-alike *j* in
/// view *i* pass for the target", so one query's error makes another's more likely (verify
/// reuses the latent with [`lookalike_correlation`](Self::lookalike_correlation) /
/// [`miss_correlation`](Self::miss_correlation), else draws its own). `docs/oracle.md` gives
/// the conditional probabilities.
///
/// [`Default`] is the "look-alike" model: the panoramic query sometimes misses a visible target
/// and often claims a look-alike (a sofa for a bed, a picture for a TV), while single-view
/// verification is more reliable (the paper's premise) but partly fooled by the same
/// look-alikes. [`OracleNoise::none`] is a perfect oracle, [`OracleNoise::hard`] a harsher one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OracleNoise {
    /// A category counts as visible in a view when it covers at least this fraction of the
    /// image (targets and look-alikes for navigate, verify and the arrow choice; context
    /// categories for the priors and descriptions). Default 0.002 (614 px at 640×480).
    pub min_target_fraction: Real,
    /// The tagger reports a category when it covers at least this fraction of the view.
    /// Default 0.005.
    pub tag_min_fraction: Real,
    /// Probability that the tagger drops a category it would report. Default 0.15.
    pub tag_miss_rate: Real,
    /// Probability, times the similarity weight, that the tagger also reports a target
    /// category for a view that shows only its look-alike ("bed" on a view with a sofa).
    /// Default 0.1.
    pub tag_confusion_rate: Real,
    /// Probability that navigate overlooks the target in a view where it is visible (drawn per
    /// view). Default 0.15.
    pub target_miss_rate: Real,
    /// Probability that navigate claims the target in a view that shows only a look-alike,
    /// multiplied by the look-alike's similarity weight (1 for each target's closest look-alike:
    /// sofa for bed, picture for `tv_monitor`, sink for toilet, lamp for plant, stool and
    /// seating for chair, seating for sofa; less for the others).
    /// Applies when the target was noticed in no view. Default 0.4.
    pub lookalike_rate: Real,
    /// Semantic grounding: when the request's tags of a view include the target's tag, the
    /// target miss rate of that view is multiplied by this factor. Default 0.4.
    pub grounded_miss_factor: Real,
    /// Semantic grounding: when the tags of a view include a look-alike's tag but not the
    /// target's, the look-alike rate of that view is multiplied by this factor. Default 0.5.
    pub grounded_lookalike_factor: Real,
    /// Semantic grounding misleads: when the tags of a view include the target's tag (rightly
    /// or not), its look-alike rate is multiplied by this factor (≥ 1, the product capped at
    /// 1). Default 2.
    pub misled_lookalike_factor: Real,
    /// Probability that verify rejects a target that is visible in the view. Default 0.05.
    pub verify_miss_rate: Real,
    /// Probability (times the similarity weight) that verify accepts a view that shows only a
    /// look-alike, before conditioning on navigate. Default 0.1: lower than
    /// [`lookalike_rate`](Self::lookalike_rate).
    pub verify_lookalike_rate: Real,
    /// ρ: probability that verify judges a look-alike with navigate's latent uniform for that
    /// (view, look-alike) rather than an independent one. 0: independent errors; 1: verify is
    /// fooled only by look-alikes at least as deceptive as one that fooled navigate.
    /// Default 0.5.
    pub lookalike_correlation: Real,
    /// The same for a visible target: probability that verify reuses navigate's latent
    /// "overlooked" uniform of the view. Default 0.5.
    pub miss_correlation: Real,
    /// Temperature of the softmax over the direction scores (prior + room + free space, each
    /// roughly in `[0, 2]`) when no target is claimed; 0 takes the best score. Default 0.5.
    pub direction_temperature: Real,
    /// Probability that the correction query keeps the initial (revisiting) direction anyway.
    /// Default 0.2.
    pub correction_keep_rate: Real,
    /// Probability that the correction keeps the initial direction when the retrieved
    /// description `d_i*` mentions the target (the agent saw it there before); drawn instead
    /// of [`correction_keep_rate`](Self::correction_keep_rate). Default 0.6.
    pub correction_recall_keep_rate: Real,
    /// Standard deviation of the Gaussian bearing noise of arrow selection (radians): added to
    /// the target's bearing when approaching, to each arrow's bearing when exploring.
    /// Default 0.1 (about 6°).
    pub select_noise_rad: Real,
}

impl Default for OracleNoise {
    fn default() -> Self {
        Self {
            min_target_fraction: 0.002,
            tag_min_fraction: 0.005,
            tag_miss_rate: 0.15,
            tag_confusion_rate: 0.1,
            target_miss_rate: 0.15,
            lookalike_rate: 0.4,
            grounded_miss_factor: 0.4,
            grounded_lookalike_factor: 0.5,
            misled_lookalike_factor: 2.0,
            verify_miss_rate: 0.05,
            verify_lookalike_rate: 0.1,
            lookalike_correlation: 0.5,
            miss_correlation: 0.5,
            direction_temperature: 0.5,
            correction_keep_rate: 0.2,
            correction_recall_keep_rate: 0.6,
            select_noise_rad: 0.1,
        }
    }
}

impl OracleNoise {
    /// A perfect oracle: every error rate 0, the best-scoring direction, exact bearings; the
    /// correction always keeps a direction whose `d_i*` mentions the target
    /// (`correction_recall_keep_rate` 1). The visibility thresholds, grounding factors and
    /// correlations keep their defaults (they change nothing when every rate is 0).
    pub fn none() -> Self {
        Self {
            tag_miss_rate: 0.0,
            tag_confusion_rate: 0.0,
            target_miss_rate: 0.0,
            lookalike_rate: 0.0,
            verify_miss_rate: 0.0,
            verify_lookalike_rate: 0.0,
            direction_temperature: 0.0,
            correction_keep_rate: 0.0,
            correction_recall_keep_rate: 1.0,
            select_noise_rad: 0.0,
            ..Self::default()
        }
    }

    /// A harsher model than [`Default`]: more misses and look-alike claims in the panorama and
    /// in verification, more strongly correlated, more dropped and wrong tags, a hotter
    /// direction softmax and noisier bearings.
    pub fn hard() -> Self {
        Self {
            tag_miss_rate: 0.25,
            tag_confusion_rate: 0.25,
            target_miss_rate: 0.3,
            lookalike_rate: 0.6,
            verify_miss_rate: 0.1,
            verify_lookalike_rate: 0.2,
            lookalike_correlation: 0.8,
            miss_correlation: 0.8,
            direction_temperature: 1.0,
            correction_keep_rate: 0.3,
            correction_recall_keep_rate: 0.5,
            select_noise_rad: 0.2,
            ..Self::default()
        }
    }
}

/// Settings of the oracle reasoner and tagger. Serialisable; results record it through
/// [`crate::BackendInfo::settings`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OracleConfig {
    /// Seed of every noise draw (combined with the episode seed and the step).
    pub seed: u64,
    /// Floor tolerance of the navigability mask used for the free-space score (metres), as
    /// [`crate::SamplingConfig::floor_tolerance_m`]. Default 0.2.
    pub floor_tolerance_m: Real,
    /// The correction query also avoids the two views next to the initial direction (when at
    /// least one other view remains). Default false.
    pub correction_avoids_neighbours: bool,
    /// The correction counts as explored (and avoids) every view whose heading is within this
    /// angle of the bearing of the retrieved node `p_i*` (radians, in `(0, π]`). Default 40°,
    /// the paper's trigger threshold τθ.
    pub explored_half_angle_rad: Real,
    /// The noise model.
    pub noise: OracleNoise,
}

impl Default for OracleConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            floor_tolerance_m: 0.2,
            correction_avoids_neighbours: false,
            explored_half_angle_rad: 40f64.to_radians(),
            noise: OracleNoise::default(),
        }
    }
}

impl OracleConfig {
    /// A perfect oracle ([`OracleNoise::none`]) with the given seed.
    pub fn perfect(seed: u64) -> Self {
        Self { seed, noise: OracleNoise::none(), ..Self::default() }
    }

    /// The default ("look-alike") noise model with the given seed.
    pub fn with_seed(seed: u64) -> Self {
        Self { seed, ..Self::default() }
    }

    /// `BackendInfo` of both oracles: kind and model `"oracle"`, this configuration as settings.
    pub(crate) fn backend_info(&self) -> crate::BackendInfo {
        crate::BackendInfo {
            kind: "oracle".into(),
            model: "oracle".into(),
            settings: serde_json::to_value(self).unwrap_or(serde_json::Value::Null),
        }
    }

    /// Checks every field; the error names the field and what was expected.
    ///
    /// # Errors
    /// [`AgentError::Config`] for the first invalid field.
    pub fn validate(&self) -> Result<(), AgentError> {
        let bad = |field: &'static str, expected: &'static str, value: Real| {
            Err(AgentError::Config { field, expected, value: format!("{value:?}") })
        };
        let rate = |field: &'static str, v: Real| {
            if v.is_finite() && (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                bad(field, "in [0, 1]", v)
            }
        };
        let fraction = |field: &'static str, v: Real| {
            if v.is_finite() && v > 0.0 && v <= 1.0 {
                Ok(())
            } else {
                bad(field, "a fraction of the image in (0, 1]", v)
            }
        };
        let non_negative = |field: &'static str, v: Real| {
            if v.is_finite() && v >= 0.0 { Ok(()) } else { bad(field, "a finite number ≥ 0", v) }
        };
        if !(self.floor_tolerance_m.is_finite() && self.floor_tolerance_m > 0.0) {
            return bad("floor_tolerance_m", "a finite number > 0", self.floor_tolerance_m);
        }
        let angle = self.explored_half_angle_rad;
        if !(angle.is_finite() && angle > 0.0 && angle <= std::f64::consts::PI) {
            return bad("explored_half_angle_rad", "an angle in (0, π] radians", angle);
        }
        let n = &self.noise;
        fraction("noise.min_target_fraction", n.min_target_fraction)?;
        fraction("noise.tag_min_fraction", n.tag_min_fraction)?;
        rate("noise.tag_miss_rate", n.tag_miss_rate)?;
        rate("noise.tag_confusion_rate", n.tag_confusion_rate)?;
        rate("noise.target_miss_rate", n.target_miss_rate)?;
        rate("noise.lookalike_rate", n.lookalike_rate)?;
        rate("noise.grounded_miss_factor", n.grounded_miss_factor)?;
        rate("noise.grounded_lookalike_factor", n.grounded_lookalike_factor)?;
        if !(n.misled_lookalike_factor.is_finite() && n.misled_lookalike_factor >= 1.0) {
            return bad(
                "noise.misled_lookalike_factor",
                "a finite number ≥ 1",
                n.misled_lookalike_factor,
            );
        }
        rate("noise.verify_miss_rate", n.verify_miss_rate)?;
        rate("noise.verify_lookalike_rate", n.verify_lookalike_rate)?;
        rate("noise.lookalike_correlation", n.lookalike_correlation)?;
        rate("noise.miss_correlation", n.miss_correlation)?;
        non_negative("noise.direction_temperature", n.direction_temperature)?;
        rate("noise.correction_keep_rate", n.correction_keep_rate)?;
        rate("noise.correction_recall_keep_rate", n.correction_recall_keep_rate)?;
        non_negative("noise.select_noise_rad", n.select_noise_rad)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_verification_is_more_reliable_than_the_panorama() {
        let c = OracleConfig::default();
        c.validate().unwrap();
        assert!(c.noise.verify_lookalike_rate < c.noise.lookalike_rate);
        assert!(c.noise.verify_miss_rate < c.noise.target_miss_rate);
        OracleConfig::perfect(3).validate().unwrap();
        assert_eq!(OracleConfig::perfect(3).noise.lookalike_rate, 0.0);
    }

    #[test]
    fn partial_json_fills_defaults_and_unknown_fields_are_refused() {
        let c: OracleConfig =
            serde_json::from_str(r#"{"seed":7,"noise":{"lookalike_rate":0.9}}"#).unwrap();
        assert_eq!(c.seed, 7);
        assert_eq!(c.noise.lookalike_rate, 0.9);
        assert_eq!(c.noise.target_miss_rate, OracleNoise::default().target_miss_rate);
        let err = serde_json::from_str::<OracleConfig>(r#"{"noise":{"lookalike":0.9}}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("lookalike"), "{err}");
        let back: OracleConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }

    type Edit = fn(&mut OracleNoise);

    #[test]
    fn validation_names_the_field() {
        let mut c = OracleConfig::default();
        c.noise.verify_lookalike_rate = 1.5;
        let err = c.validate().unwrap_err().to_string();
        assert!(err.contains("noise.verify_lookalike_rate") && err.contains("1.5"), "{err}");
        let mut c = OracleConfig::default();
        c.noise.min_target_fraction = 0.0;
        assert!(c.validate().unwrap_err().to_string().contains("noise.min_target_fraction"));
        let c = OracleConfig { floor_tolerance_m: -1.0, ..OracleConfig::default() };
        assert!(c.validate().unwrap_err().to_string().contains("floor_tolerance_m"));
        let c = OracleConfig { explored_half_angle_rad: 0.0, ..OracleConfig::default() };
        assert!(c.validate().unwrap_err().to_string().contains("explored_half_angle_rad"));
        let fields: [(&str, Edit); 6] = [
            ("noise.tag_confusion_rate", |n| n.tag_confusion_rate = -0.1),
            ("noise.misled_lookalike_factor", |n| n.misled_lookalike_factor = 0.5),
            ("noise.lookalike_correlation", |n| n.lookalike_correlation = 1.1),
            ("noise.miss_correlation", |n| n.miss_correlation = Real::NAN),
            ("noise.correction_recall_keep_rate", |n| n.correction_recall_keep_rate = 2.0),
            ("noise.select_noise_rad", |n| n.select_noise_rad = -1.0),
        ];
        for (field, edit) in fields {
            let mut c = OracleConfig::default();
            edit(&mut c.noise);
            let err = c.validate().unwrap_err().to_string();
            assert!(err.contains(field), "{field}: {err}");
        }
    }

    #[test]
    fn hard_is_harder_than_default_on_every_error() {
        let (d, h) = (OracleNoise::default(), OracleNoise::hard());
        OracleConfig { noise: h, ..OracleConfig::default() }.validate().unwrap();
        let pairs = [
            (d.tag_miss_rate, h.tag_miss_rate),
            (d.tag_confusion_rate, h.tag_confusion_rate),
            (d.target_miss_rate, h.target_miss_rate),
            (d.lookalike_rate, h.lookalike_rate),
            (d.verify_miss_rate, h.verify_miss_rate),
            (d.verify_lookalike_rate, h.verify_lookalike_rate),
            (d.lookalike_correlation, h.lookalike_correlation),
            (d.miss_correlation, h.miss_correlation),
            (d.direction_temperature, h.direction_temperature),
            (d.select_noise_rad, h.select_noise_rad),
        ];
        for (i, (default, hard)) in pairs.into_iter().enumerate() {
            assert!(hard > default, "pair {i}: {hard} vs {default}");
        }
        assert!(
            h.verify_lookalike_rate < h.lookalike_rate && h.verify_miss_rate < h.target_miss_rate
        );
    }
}
