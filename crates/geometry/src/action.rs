//! Polar actions (paper Eq. 12–13).

use serde::{Deserialize, Serialize};

use crate::error::{GeometryError, finite};
use crate::math::{Point3, Real, Vec3};
use crate::pose::AgentPose;

/// A polar move (r, θ): turn by θ (counter-clockwise positive, relative to the current heading),
/// then move r forward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolarAction {
    /// Distance to move after turning, in metres (≥ 0).
    pub r_m: Real,
    /// Turn before moving, counter-clockwise positive, in radians.
    pub theta_rad: Real,
}

impl PolarAction {
    /// A polar move, validated.
    ///
    /// # Errors
    /// [`GeometryError::NonFinite`] for NaN/infinite values and [`GeometryError::OutOfRange`] for
    /// a negative distance.
    pub fn new(r_m: Real, theta_rad: Real) -> Result<Self, GeometryError> {
        let action = Self { r_m, theta_rad };
        action.validate()?;
        Ok(action)
    }

    /// Checks an action built from public fields (e.g. deserialised from a request).
    ///
    /// # Errors
    /// As [`PolarAction::new`].
    pub fn validate(&self) -> Result<(), GeometryError> {
        finite("r_m", self.r_m)?;
        finite("theta_rad", self.theta_rad)?;
        if self.r_m < 0.0 {
            return Err(GeometryError::OutOfRange {
                field: "r_m",
                expected: "non-negative",
                value: self.r_m,
            });
        }
        Ok(())
    }

    /// The displacement in the body frame: `[r cos θ, r sin θ, 0]`.
    pub fn displacement_in_body(&self) -> Vec3 {
        Vec3::new(self.r_m * self.theta_rad.cos(), self.r_m * self.theta_rad.sin(), 0.0)
    }
}

/// What the agent does at the end of a decision step.
///
/// Serialised as `{"type": "move", "r_m": …, "theta_rad": …}` or `{"type": "stop"}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Action {
    /// Turn and move.
    Move(PolarAction),
    /// End the episode (Habitat's STOP): success is judged where the agent stands.
    Stop,
}

/// Where a polar move ends if nothing blocks it, in the world frame (paper Eq. 13):
/// `g = p + R·[r cos θ, r sin θ, 0]ᵀ`, with `p` and `R` the agent's position and rotation.
pub fn endpoint_in_world(pose: &AgentPose, action: &PolarAction) -> Point3 {
    pose.position + pose.rotation() * action.displacement_in_body()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    #[test]
    fn endpoint_matches_hand_computed_values() {
        // p = (1, 2, 0), ψ = 90°, r = 2, θ = +30° (left): world angle 120°,
        // g = (1 + 2 cos 120°, 2 + 2 sin 120°, 0) = (0, 2 + √3, 0).
        let pose = AgentPose::new(Point3::new(1.0, 2.0, 0.0), PI / 2.0).unwrap();
        let g = endpoint_in_world(&pose, &PolarAction::new(2.0, PI / 6.0).unwrap());
        assert_relative_eq!(g, Point3::new(0.0, 2.0 + 3f64.sqrt(), 0.0), epsilon = 1e-12);
        // r = 0 stays put whatever θ.
        let g = endpoint_in_world(&pose, &PolarAction::new(0.0, 1.0).unwrap());
        assert_relative_eq!(g, pose.position);
    }

    #[test]
    fn action_json_shape() {
        let a = Action::Move(PolarAction::new(1.5, -0.25).unwrap());
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            r#"{"type":"move","r_m":1.5,"theta_rad":-0.25}"#
        );
        assert_eq!(serde_json::to_string(&Action::Stop).unwrap(), r#"{"type":"stop"}"#);
        let back: Action = serde_json::from_str(r#"{"type":"stop"}"#).unwrap();
        assert_eq!(back, Action::Stop);
    }

    #[test]
    fn negative_distance_is_rejected() {
        assert_eq!(
            PolarAction::new(-0.1, 0.0).unwrap_err().to_string(),
            "r_m must be non-negative, got -0.1"
        );
        assert!(PolarAction::new(1.0, f64::NAN).is_err());
    }
}
