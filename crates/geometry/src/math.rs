//! The only place that names the math library's types.
//!
//! Every other module and crate writes `Vec3`, `Point3`, `Isometry3`… from here. When the
//! simulator talks to parry/rapier (which use glam through `glamx`), it converts at one boundary
//! in `rememnav-sim`, never elsewhere.

/// Scalar type of every pose, point and transform in the public API.
///
/// `f64`: poses accumulate over hundreds of steps and geodesic ground truth is compared at the
/// centimetre level; images (depth) stay `f32`.
pub type Real = f64;

/// A 2-D vector (e.g. a planar offset).
pub type Vec2 = nalgebra::Vector2<Real>;
/// A 3-D vector (a direction or a displacement).
pub type Vec3 = nalgebra::Vector3<Real>;
/// A 3-D point (a position in some frame; the variable name says which).
pub type Point3 = nalgebra::Point3<Real>;
/// A 3×3 rotation matrix.
pub type Rotation3 = nalgebra::Rotation3<Real>;
/// A unit quaternion.
pub type UnitQuaternion = nalgebra::UnitQuaternion<Real>;
/// A rigid transform (rotation then translation). Named by what it maps: `world_from_camera`.
pub type Isometry3 = nalgebra::Isometry3<Real>;
/// A translation.
pub type Translation3 = nalgebra::Translation3<Real>;
/// A 3×3 matrix (e.g. the intrinsic matrix **K**).
pub type Matrix3 = nalgebra::Matrix3<Real>;
