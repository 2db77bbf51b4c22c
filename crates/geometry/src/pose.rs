//! The agent's pose on the floor and the body frame.

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

use crate::error::{GeometryError, finite};
use crate::math::{Isometry3, Point3, Real, Translation3, UnitQuaternion, Vec3};

/// Wraps an angle to `(−π, π]`.
///
/// ```
/// # use rememnav_geometry::wrap_angle;
/// use std::f64::consts::PI;
/// assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
/// assert_eq!(wrap_angle(-PI), PI);
/// ```
pub fn wrap_angle(angle_rad: Real) -> Real {
    let wrapped = (angle_rad + PI).rem_euclid(TAU) - PI;
    // rem_euclid maps to [−π, π); the convention here is (−π, π].
    if wrapped <= -PI { wrapped + TAU } else { wrapped }
}

/// Where the agent stands: the base of its body on the floor, and its heading.
///
/// `yaw_rad` is measured counter-clockwise from world +X about world +Z. The body frame has its
/// origin at `position`, +X forward (along the heading), +Y to the left, +Z up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AgentPose {
    /// Base of the agent on the floor, in the world frame (metres).
    pub position: Point3,
    /// Heading, counter-clockwise from world +X (radians).
    pub yaw_rad: Real,
}

impl AgentPose {
    /// A pose from a floor position and a yaw; the yaw is wrapped to `(−π, π]`.
    ///
    /// # Errors
    /// [`GeometryError::NonFinite`] if any coordinate or the yaw is NaN or infinite.
    pub fn new(position: Point3, yaw_rad: Real) -> Result<Self, GeometryError> {
        finite("position.x", position.x)?;
        finite("position.y", position.y)?;
        finite("position.z", position.z)?;
        finite("yaw_rad", yaw_rad)?;
        Ok(Self { position, yaw_rad: wrap_angle(yaw_rad) })
    }

    /// The rotation of the body in the world: a yaw about +Z.
    pub fn rotation(&self) -> UnitQuaternion {
        UnitQuaternion::from_axis_angle(&Vec3::z_axis(), self.yaw_rad)
    }

    /// `world_from_body`: maps a point in the body frame (+X forward, +Y left, +Z up, origin on the
    /// floor under the agent) to the world frame.
    pub fn world_from_body(&self) -> Isometry3 {
        Isometry3::from_parts(Translation3::from(self.position.coords), self.rotation())
    }

    /// Unit vector of the heading in the world (horizontal).
    pub fn forward(&self) -> Vec3 {
        Vec3::new(self.yaw_rad.cos(), self.yaw_rad.sin(), 0.0)
    }

    /// Bearing of `point_in_world` seen from this pose's position, counter-clockwise from world
    /// +X, in `(−π, π]`. Uses the planar (xy) offset only; `0` when the point is straight above
    /// or below the position.
    pub fn bearing_to(&self, point_in_world: &Point3) -> Real {
        let d = point_in_world - self.position;
        d.y.atan2(d.x)
    }

    /// Planar (xy) distance from this pose's position to `point_in_world`.
    pub fn planar_distance_to(&self, point_in_world: &Point3) -> Real {
        let d = point_in_world - self.position;
        d.x.hypot(d.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert_relative_eq!(wrap_angle(0.0), 0.0);
        assert_relative_eq!(wrap_angle(PI), PI);
        assert_relative_eq!(wrap_angle(-PI), PI);
        assert_relative_eq!(wrap_angle(TAU + 0.5), 0.5, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(-TAU - 0.5), -0.5, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(3.0 * PI), PI, epsilon = 1e-12);
    }

    #[test]
    fn body_x_is_forward_and_y_is_left() {
        // Facing +Y (yaw 90°): body forward is world +Y, body left is world −X.
        let pose = AgentPose::new(Point3::new(1.0, 2.0, 0.0), PI / 2.0).unwrap();
        let world_from_body = pose.world_from_body();
        let ahead = world_from_body * Point3::new(1.0, 0.0, 0.0);
        let left = world_from_body * Point3::new(0.0, 1.0, 0.0);
        let up = world_from_body * Point3::new(0.0, 0.0, 1.0);
        assert_relative_eq!(ahead, Point3::new(1.0, 3.0, 0.0), epsilon = 1e-12);
        assert_relative_eq!(left, Point3::new(0.0, 2.0, 0.0), epsilon = 1e-12);
        assert_relative_eq!(up, Point3::new(1.0, 2.0, 1.0), epsilon = 1e-12);
        assert_relative_eq!(pose.forward(), Vec3::new(0.0, 1.0, 0.0), epsilon = 1e-12);
    }

    #[test]
    fn bearing_and_planar_distance() {
        let pose = AgentPose::new(Point3::new(1.0, 1.0, 0.0), 0.3).unwrap();
        assert_relative_eq!(pose.bearing_to(&Point3::new(1.0, 3.0, 0.5)), PI / 2.0);
        assert_relative_eq!(pose.planar_distance_to(&Point3::new(4.0, 5.0, 9.0)), 5.0);
    }

    #[test]
    fn non_finite_pose_is_rejected_with_the_field_name() {
        let err = AgentPose::new(Point3::new(0.0, f64::NAN, 0.0), 0.0).unwrap_err();
        assert_eq!(err.to_string(), "position.y must be finite, got NaN");
        let err = AgentPose::new(Point3::origin(), f64::INFINITY).unwrap_err();
        assert_eq!(err.to_string(), "yaw_rad must be finite, got inf");
    }
}
