//! Conversions to and from Habitat's frame, in one place.
//!
//! Habitat (habitat-sim / habitat-lab) is Y-up with −Z forward and +X to the right of an agent at
//! identity rotation; quaternions are stored `[x, y, z, w]`. rememnav is Z-up (REP-103). The
//! proper rotation between them is
//!
//! ```text
//!   ours      habitat             habitat     ours
//!   x  =  −z_h                    x_h  =  −y
//!   y  =  −x_h                    y_h  =   z
//!   z  =   y_h                    z_h  =  −x
//! ```
//!
//! so Habitat's forward (−Z) is our +X at yaw 0, and a rotation by φ about Habitat's +Y is a
//! rotation by the same φ about our +Z (both counter-clockwise seen from above).

use crate::error::GeometryError;
use crate::math::{Point3, Real, UnitQuaternion, Vec3};
use crate::pose::{AgentPose, wrap_angle};

/// Largest tilt (radians) that [`yaw_from_habitat_rotation`] treats as float noise on a yaw-only
/// rotation. Episode files store yaw-only rotations with about 1e-7 of rounding.
pub const YAW_ONLY_TOLERANCE_RAD: Real = 1e-3;

/// A Habitat-frame position `[x, y, z]` (Y up) as a rememnav world point (Z up).
pub fn world_from_habitat_position(position: [Real; 3]) -> Point3 {
    let [x, y, z] = position;
    Point3::new(-z, -x, y)
}

/// A rememnav world point (Z up) as a Habitat-frame position `[x, y, z]` (Y up).
pub fn habitat_from_world_position(point_in_world: &Point3) -> [Real; 3] {
    [-point_in_world.y, point_in_world.z, -point_in_world.x]
}

/// The Habitat quaternion `[x, y, z, w]` of an agent with yaw `yaw_rad` (about Y up).
pub fn habitat_rotation_from_yaw(yaw_rad: Real) -> [Real; 4] {
    let half = yaw_rad / 2.0;
    [0.0, half.sin(), 0.0, half.cos()]
}

fn unit_quaternion(rotation: [Real; 4]) -> Result<UnitQuaternion, GeometryError> {
    let [x, y, z, w] = rotation;
    let refuse = |reason| GeometryError::HabitatRotation { quaternion: rotation, reason };
    if !rotation.iter().all(|c| c.is_finite()) {
        return Err(refuse("has a non-finite component"));
    }
    let q = nalgebra::Quaternion::new(w, x, y, z);
    if q.norm() < 1e-9 {
        return Err(refuse("has zero norm"));
    }
    Ok(UnitQuaternion::from_quaternion(q))
}

/// The yaw of a Habitat agent rotation `[x, y, z, w]` that turns about Y only (as in ObjectNav
/// episode files). The quaternion is normalised first.
///
/// # Errors
/// [`GeometryError::HabitatRotation`] for a non-finite or zero quaternion, or one that tilts the
/// up axis by more than [`YAW_ONLY_TOLERANCE_RAD`] (use [`yaw_from_habitat_rotation_projected`]
/// for a robot whose base is not level).
pub fn yaw_from_habitat_rotation(rotation: [Real; 4]) -> Result<Real, GeometryError> {
    let q = unit_quaternion(rotation)?;
    let up = q * Vec3::y();
    if up.y.clamp(-1.0, 1.0).acos() > YAW_ONLY_TOLERANCE_RAD {
        return Err(GeometryError::HabitatRotation {
            quaternion: rotation,
            reason: "is not a rotation about Y (up) only",
        });
    }
    Ok(heading_of(&q))
}

/// The heading of a Habitat rotation `[x, y, z, w]` of any kind: the yaw of its forward axis (−Z)
/// projected onto the floor.
///
/// # Errors
/// [`GeometryError::HabitatRotation`] for a non-finite or zero quaternion, or one whose forward
/// axis is vertical (no heading).
pub fn yaw_from_habitat_rotation_projected(rotation: [Real; 4]) -> Result<Real, GeometryError> {
    let q = unit_quaternion(rotation)?;
    let forward = q * -Vec3::z();
    if forward.x.hypot(forward.z) < 1e-9 {
        return Err(GeometryError::HabitatRotation {
            quaternion: rotation,
            reason: "points its forward axis straight up or down",
        });
    }
    Ok(heading_of(&q))
}

fn heading_of(q: &UnitQuaternion) -> Real {
    // Habitat forward −Z mapped to our frame: x = −z_h, y = −x_h.
    let forward = q * -Vec3::z();
    wrap_angle((-forward.x).atan2(-forward.z))
}

impl AgentPose {
    /// A pose from a Habitat agent state: floor position `[x, y, z]` (Y up) and a yaw-only
    /// rotation `[x, y, z, w]`.
    ///
    /// # Errors
    /// As [`yaw_from_habitat_rotation`], and [`GeometryError::NonFinite`] for a bad position.
    pub fn from_habitat(position: [Real; 3], rotation: [Real; 4]) -> Result<Self, GeometryError> {
        AgentPose::new(world_from_habitat_position(position), yaw_from_habitat_rotation(rotation)?)
    }

    /// This pose as a Habitat agent state: `(position [x, y, z], rotation [x, y, z, w])`.
    pub fn to_habitat(&self) -> ([Real; 3], [Real; 4]) {
        (habitat_from_world_position(&self.position), habitat_rotation_from_yaw(self.yaw_rad))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    #[test]
    fn habitat_axes_map_to_ours() {
        // Habitat forward (−Z) is our +X, Habitat right (+X) is our −Y (right), Habitat up is +Z.
        assert_eq!(world_from_habitat_position([0.0, 0.0, -1.0]), Point3::new(1.0, 0.0, 0.0));
        assert_eq!(world_from_habitat_position([1.0, 0.0, 0.0]), Point3::new(0.0, -1.0, 0.0));
        assert_eq!(world_from_habitat_position([0.0, 1.0, 0.0]), Point3::new(0.0, 0.0, 1.0));
        assert_eq!(habitat_from_world_position(&Point3::new(1.0, 2.0, 3.0)), [-2.0, 3.0, -1.0]);
    }

    #[test]
    fn identity_rotation_is_yaw_zero_and_quarter_turn_is_left() {
        assert_relative_eq!(yaw_from_habitat_rotation([0.0, 0.0, 0.0, 1.0]).unwrap(), 0.0);
        // 90° about Habitat +Y: forward −Z turns to −X (Habitat left) = our +Y, yaw +90°.
        let s = (PI / 4.0).sin();
        let q = [0.0, s, 0.0, s];
        assert_relative_eq!(yaw_from_habitat_rotation(q).unwrap(), PI / 2.0, epsilon = 1e-12);
        assert_relative_eq!(habitat_rotation_from_yaw(PI / 2.0)[1], s, epsilon = 1e-12);
    }

    #[test]
    fn non_yaw_rotations_are_refused_or_projected() {
        // 30° roll about Habitat −Z (forward) on top of zero yaw.
        let half = (PI / 6.0) / 2.0;
        let q = [0.0, 0.0, half.sin(), half.cos()];
        let err = yaw_from_habitat_rotation(q).unwrap_err();
        assert!(err.to_string().contains("is not a rotation about Y (up) only"), "{err}");
        assert_relative_eq!(yaw_from_habitat_rotation_projected(q).unwrap(), 0.0, epsilon = 1e-12);
        assert!(yaw_from_habitat_rotation([0.0, 0.0, 0.0, 0.0]).is_err());
        assert!(yaw_from_habitat_rotation([f64::NAN, 0.0, 0.0, 1.0]).is_err());
        // Pitch 90° about Habitat +X: forward points up, there is no heading.
        let s = (PI / 4.0).sin();
        assert!(yaw_from_habitat_rotation_projected([s, 0.0, 0.0, s]).is_err());
    }

    #[test]
    fn unnormalised_quaternions_are_accepted() {
        let q = [0.0, 2.0 * (0.3f64).sin(), 0.0, 2.0 * (0.3f64).cos()];
        assert_relative_eq!(yaw_from_habitat_rotation(q).unwrap(), 0.6, epsilon = 1e-12);
    }
}
