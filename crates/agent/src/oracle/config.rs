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
/// [`Default`] is the "look-alike" model: the panoramic query sometimes misses a visible target
/// and often claims a look-alike (a sofa for a bed, a picture for a TV), while single-view
/// verification is much more reliable (the paper's premise). [`OracleNoise::none`] is a perfect
/// oracle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OracleNoise {
    /// A category counts as visible in a view when it covers at least this fraction of the
    /// image (targets and look-alikes for navigate, verify and the approach arrows; context
    /// categories for the priors and descriptions). Default 0.002 (614 px at 640×480).
    pub min_target_fraction: Real,
    /// The tagger reports a category when it covers at least this fraction of the view.
    /// Default 0.005.
    pub tag_min_fraction: Real,
    /// Probability that the tagger drops a category it would report. Default 0.15.
    pub tag_miss_rate: Real,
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
    /// Probability that verify rejects a target that is visible in the view. Default 0.05.
    pub verify_miss_rate: Real,
    /// Probability (times the similarity weight) that verify accepts a view that shows only a
    /// look-alike. Default 0.1: lower than [`lookalike_rate`](Self::lookalike_rate).
    pub verify_lookalike_rate: Real,
    /// Temperature of the softmax over the direction scores (prior + room + free space, each
    /// roughly in `[0, 2]`) when no target is claimed; 0 takes the best score. Default 0.5.
    pub direction_temperature: Real,
    /// Probability that the correction query keeps the initial (revisiting) direction anyway.
    /// Default 0.2.
    pub correction_keep_rate: Real,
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
            target_miss_rate: 0.15,
            lookalike_rate: 0.4,
            grounded_miss_factor: 0.4,
            grounded_lookalike_factor: 0.5,
            verify_miss_rate: 0.05,
            verify_lookalike_rate: 0.1,
            direction_temperature: 0.5,
            correction_keep_rate: 0.2,
            select_noise_rad: 0.1,
        }
    }
}

impl OracleNoise {
    /// A perfect oracle: every rate 0, the best-scoring direction, exact bearings. The
    /// visibility thresholds and grounding factors keep their defaults.
    pub fn none() -> Self {
        Self {
            tag_miss_rate: 0.0,
            target_miss_rate: 0.0,
            lookalike_rate: 0.0,
            verify_miss_rate: 0.0,
            verify_lookalike_rate: 0.0,
            direction_temperature: 0.0,
            correction_keep_rate: 0.0,
            select_noise_rad: 0.0,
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
    /// The noise model.
    pub noise: OracleNoise,
}

impl Default for OracleConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            floor_tolerance_m: 0.2,
            correction_avoids_neighbours: false,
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
        let n = &self.noise;
        fraction("noise.min_target_fraction", n.min_target_fraction)?;
        fraction("noise.tag_min_fraction", n.tag_min_fraction)?;
        rate("noise.tag_miss_rate", n.tag_miss_rate)?;
        rate("noise.target_miss_rate", n.target_miss_rate)?;
        rate("noise.lookalike_rate", n.lookalike_rate)?;
        rate("noise.grounded_miss_factor", n.grounded_miss_factor)?;
        rate("noise.grounded_lookalike_factor", n.grounded_lookalike_factor)?;
        rate("noise.verify_miss_rate", n.verify_miss_rate)?;
        rate("noise.verify_lookalike_rate", n.verify_lookalike_rate)?;
        non_negative("noise.direction_temperature", n.direction_temperature)?;
        rate("noise.correction_keep_rate", n.correction_keep_rate)?;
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
    }
}
