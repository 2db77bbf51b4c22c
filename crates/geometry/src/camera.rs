//! Pinhole cameras: intrinsics, the mount on the body, and projection (paper Eq. 4).

use serde::{Deserialize, Serialize};

use crate::error::{GeometryError, finite};
use crate::math::{
    Isometry3, Matrix3, Point3, Real, Rotation3, Translation3, UnitQuaternion, Vec3,
};
use crate::pose::AgentPose;
use crate::view::ViewLabel;

/// Default image width of every view (paper §Implementation).
pub const DEFAULT_WIDTH: u32 = 640;
/// Default image height of every view.
pub const DEFAULT_HEIGHT: u32 = 480;
/// Default horizontal field of view, 79° (paper §Implementation).
pub const DEFAULT_HFOV_DEG: Real = 79.0;
/// Default camera height above the floor, 0.88 m.
pub const DEFAULT_CAMERA_HEIGHT_M: Real = 0.88;
/// Default camera tilt, −0.25 rad (pitched down).
pub const DEFAULT_CAMERA_TILT_RAD: Real = -0.25;

/// Largest accepted image side, in pixels.
const MAX_IMAGE_SIDE: u32 = 65_536;

/// A pinhole camera's intrinsics: square pixels, principal point at the image centre,
/// `fx = fy = (W/2) / tan(HFOV/2)`.
///
/// Pixel coordinates are continuous: `(0, 0)` is the top-left corner of the top-left pixel,
/// `u` grows to the right and `v` downwards, and the pixel with column `i` and row `j` covers
/// `[i, i+1) × [j, j+1)` (its centre is `(i + 0.5, j + 0.5)`). The principal point is therefore
/// `(W/2, H/2)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawIntrinsics", into = "RawIntrinsics")]
pub struct CameraIntrinsics {
    width: u32,
    height: u32,
    hfov_rad: Real,
    focal_px: Real,
}

/// The serialised form of [`CameraIntrinsics`], validated on the way in.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIntrinsics {
    width: u32,
    height: u32,
    hfov_rad: Real,
}

impl TryFrom<RawIntrinsics> for CameraIntrinsics {
    type Error = GeometryError;
    fn try_from(raw: RawIntrinsics) -> Result<Self, Self::Error> {
        CameraIntrinsics::new(raw.width, raw.height, raw.hfov_rad)
    }
}

impl From<CameraIntrinsics> for RawIntrinsics {
    fn from(k: CameraIntrinsics) -> Self {
        RawIntrinsics { width: k.width, height: k.height, hfov_rad: k.hfov_rad }
    }
}

impl Default for CameraIntrinsics {
    /// 640×480 at 79° HFOV, the paper's camera.
    fn default() -> Self {
        Self::from_validated(DEFAULT_WIDTH, DEFAULT_HEIGHT, DEFAULT_HFOV_DEG.to_radians())
    }
}

impl CameraIntrinsics {
    /// Intrinsics for a `width × height` image with horizontal field of view `hfov_rad`.
    ///
    /// # Errors
    /// [`GeometryError::ImageSize`] for a zero or oversized image;
    /// [`GeometryError::OutOfRange`] unless `0 < hfov_rad < π`.
    pub fn new(width: u32, height: u32, hfov_rad: Real) -> Result<Self, GeometryError> {
        if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
            return Err(GeometryError::ImageSize { width, height });
        }
        finite("hfov_rad", hfov_rad)?;
        if !(hfov_rad > 0.0 && hfov_rad < std::f64::consts::PI) {
            return Err(GeometryError::OutOfRange {
                field: "hfov_rad",
                expected: "in (0, π) radians",
                value: hfov_rad,
            });
        }
        Ok(Self::from_validated(width, height, hfov_rad))
    }

    fn from_validated(width: u32, height: u32, hfov_rad: Real) -> Self {
        let focal_px = (Real::from(width) / 2.0) / (hfov_rad / 2.0).tan();
        Self { width, height, hfov_rad, focal_px }
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of pixels, `width × height`.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Horizontal field of view in radians.
    pub fn hfov_rad(&self) -> Real {
        self.hfov_rad
    }

    /// Vertical field of view implied by the square pixels: `2·atan((H/2) / fy)`.
    pub fn vfov_rad(&self) -> Real {
        2.0 * ((Real::from(self.height) / 2.0) / self.focal_px).atan()
    }

    /// Horizontal focal length in pixels, `(W/2) / tan(HFOV/2)`.
    pub fn fx(&self) -> Real {
        self.focal_px
    }

    /// Vertical focal length in pixels (equal to [`fx`](Self::fx): square pixels).
    pub fn fy(&self) -> Real {
        self.focal_px
    }

    /// Principal point column, `W/2`.
    pub fn cx(&self) -> Real {
        Real::from(self.width) / 2.0
    }

    /// Principal point row, `H/2`.
    pub fn cy(&self) -> Real {
        Real::from(self.height) / 2.0
    }

    /// The intrinsic matrix **K** of the paper's Eq. 4.
    pub fn k_matrix(&self) -> Matrix3 {
        Matrix3::new(self.fx(), 0.0, self.cx(), 0.0, self.fy(), self.cy(), 0.0, 0.0, 1.0)
    }

    /// Projects a point in the camera's optical frame (+Z forward, +X right, +Y down).
    ///
    /// `λ [u v 1]ᵀ = K p`. Returns `None` when λ (the z coordinate) is not strictly positive, i.e.
    /// the point is on or behind the image plane, or when the result is not finite. The pixel may
    /// lie outside the image; see [`Projection::pixel_index`].
    pub fn project_from_camera(&self, point_in_camera: &Point3) -> Option<Projection> {
        let depth = point_in_camera.z;
        if depth.is_nan() || depth <= 0.0 {
            return None;
        }
        let u = self.cx() + self.fx() * point_in_camera.x / depth;
        let v = self.cy() + self.fy() * point_in_camera.y / depth;
        (u.is_finite() && v.is_finite()).then_some(Projection { pixel: Pixel { u, v }, depth })
    }

    /// The point in the optical frame seen at `pixel` with z-depth `z_depth_m` (the inverse of
    /// [`project_from_camera`](Self::project_from_camera) for positive depths).
    pub fn unproject_to_camera(&self, pixel: Pixel, z_depth_m: Real) -> Point3 {
        Point3::new(
            (pixel.u - self.cx()) * z_depth_m / self.fx(),
            (pixel.v - self.cy()) * z_depth_m / self.fy(),
            z_depth_m,
        )
    }

    /// Whether a continuous pixel position lies inside the image.
    pub fn contains(&self, pixel: Pixel) -> bool {
        pixel.u >= 0.0
            && pixel.v >= 0.0
            && pixel.u < Real::from(self.width)
            && pixel.v < Real::from(self.height)
    }
}

/// A continuous pixel position (see [`CameraIntrinsics`] for the convention).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pixel {
    /// Column coordinate, growing to the right.
    pub u: Real,
    /// Row coordinate, growing downwards.
    pub v: Real,
}

impl Pixel {
    /// A pixel position.
    pub const fn new(u: Real, v: Real) -> Self {
        Self { u, v }
    }

    /// The centre of the pixel at `column`, `row`.
    pub fn center_of(column: u32, row: u32) -> Self {
        Self { u: Real::from(column) + 0.5, v: Real::from(row) + 0.5 }
    }
}

/// Result of projecting a point: where it lands and how far along the optical axis it is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Projection {
    /// Continuous pixel position (may be outside the image).
    pub pixel: Pixel,
    /// λ of the paper's Eq. 4: the z coordinate in the optical frame, in metres, always > 0.
    pub depth: Real,
}

impl Projection {
    /// `(column, row)` of the pixel containing this projection, or `None` if it is outside the
    /// image described by `intrinsics`.
    pub fn pixel_index(&self, intrinsics: &CameraIntrinsics) -> Option<(u32, u32)> {
        intrinsics
            .contains(self.pixel)
            .then(|| (self.pixel.u.floor() as u32, self.pixel.v.floor() as u32))
    }
}

/// Where a camera sits on the body: a height above the floor and a downward pitch.
///
/// All six views share the mount; they differ only by yaw (see [`ViewLabel`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraMount {
    /// Height of the optical centre above the floor (metres).
    pub height_m: Real,
    /// Pitch of the optical axis; negative looks down (radians).
    pub tilt_rad: Real,
}

impl Default for CameraMount {
    /// 0.88 m high, tilted −0.25 rad, the paper's mount.
    fn default() -> Self {
        Self { height_m: DEFAULT_CAMERA_HEIGHT_M, tilt_rad: DEFAULT_CAMERA_TILT_RAD }
    }
}

impl CameraMount {
    /// A mount, validated.
    ///
    /// # Errors
    /// [`GeometryError::NonFinite`] for NaN/infinite values; [`GeometryError::OutOfRange`] unless
    /// the height is positive and the tilt is within `(−π/2, π/2)`.
    pub fn new(height_m: Real, tilt_rad: Real) -> Result<Self, GeometryError> {
        let mount = Self { height_m, tilt_rad };
        mount.validate()?;
        Ok(mount)
    }

    /// Checks a mount built from public fields (e.g. deserialised).
    ///
    /// # Errors
    /// As [`CameraMount::new`].
    pub fn validate(&self) -> Result<(), GeometryError> {
        finite("height_m", self.height_m)?;
        finite("tilt_rad", self.tilt_rad)?;
        if self.height_m <= 0.0 {
            return Err(GeometryError::OutOfRange {
                field: "height_m",
                expected: "positive",
                value: self.height_m,
            });
        }
        if self.tilt_rad.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(GeometryError::OutOfRange {
                field: "tilt_rad",
                expected: "in (−π/2, π/2)",
                value: self.tilt_rad,
            });
        }
        Ok(())
    }

    /// `body_from_camera` for view α: maps a point in that view's optical frame to the body frame.
    pub fn body_from_camera(&self, view: ViewLabel) -> Isometry3 {
        // Optical axes expressed in a camera "link" frame that has +X forward, +Y left, +Z up:
        // optical +X (right) = −Y, optical +Y (down) = −Z, optical +Z (forward) = +X.
        let link_from_optical = Rotation3::from_matrix_unchecked(Matrix3::new(
            0.0, 0.0, 1.0, //
            -1.0, 0.0, 0.0, //
            0.0, -1.0, 0.0,
        ));
        // A negative tilt pitches the nose down: rotation about +Y by −tilt.
        let pitch = Rotation3::from_axis_angle(&Vec3::y_axis(), -self.tilt_rad);
        // View α is α clockwise from the heading: rotation about +Z by −α.
        let yaw = Rotation3::from_axis_angle(&Vec3::z_axis(), -view.alpha_rad());
        let rotation = UnitQuaternion::from_rotation_matrix(&(yaw * pitch * link_from_optical));
        Isometry3::from_parts(Translation3::new(0.0, 0.0, self.height_m), rotation)
    }
}

/// `world_from_camera` for view α of an agent at `pose`: maps a point in that view's optical frame
/// to the world frame.
pub fn world_from_camera(pose: &AgentPose, mount: &CameraMount, view: ViewLabel) -> Isometry3 {
    pose.world_from_body() * mount.body_from_camera(view)
}

/// `camera_from_world` for view α of an agent at `pose` (**T**_{w→t} of the paper's Eq. 4).
pub fn camera_from_world(pose: &AgentPose, mount: &CameraMount, view: ViewLabel) -> Isometry3 {
    world_from_camera(pose, mount, view).inverse()
}

/// A posed pinhole camera: intrinsics plus where the camera is in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::struct_field_names, reason = "transforms are named by what they map")]
pub struct Camera {
    intrinsics: CameraIntrinsics,
    world_from_camera: Isometry3,
    camera_from_world: Isometry3,
}

impl Camera {
    /// A camera with the given intrinsics and pose.
    pub fn new(intrinsics: CameraIntrinsics, world_from_camera: Isometry3) -> Self {
        Self { intrinsics, world_from_camera, camera_from_world: world_from_camera.inverse() }
    }

    /// The camera of view α of an agent at `pose`.
    pub fn for_view(
        intrinsics: CameraIntrinsics,
        pose: &AgentPose,
        mount: &CameraMount,
        view: ViewLabel,
    ) -> Self {
        Self::new(intrinsics, world_from_camera(pose, mount, view))
    }

    /// The intrinsics.
    pub fn intrinsics(&self) -> &CameraIntrinsics {
        &self.intrinsics
    }

    /// Maps optical-frame points to the world.
    pub fn world_from_camera(&self) -> &Isometry3 {
        &self.world_from_camera
    }

    /// Maps world points to the optical frame.
    pub fn camera_from_world(&self) -> &Isometry3 {
        &self.camera_from_world
    }

    /// Position of the optical centre in the world.
    pub fn center_in_world(&self) -> Point3 {
        Point3::from(self.world_from_camera.translation.vector)
    }

    /// Projects a world point (paper Eq. 4); `None` when λ ≤ 0 (on or behind the image plane).
    pub fn project(&self, point_in_world: &Point3) -> Option<Projection> {
        self.intrinsics.project_from_camera(&(self.camera_from_world * point_in_world))
    }

    /// The world point seen at `pixel` with z-depth `z_depth_m` (depth along the optical axis, as
    /// a Habitat depth sensor reports it).
    pub fn unproject(&self, pixel: Pixel, z_depth_m: Real) -> Point3 {
        self.world_from_camera * self.intrinsics.unproject_to_camera(pixel, z_depth_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    #[test]
    fn default_focal_length_is_388_2_px() {
        // fx = 320 / tan(39.5°) = 320 / 0.824336… = 388.19104…
        let k = CameraIntrinsics::default();
        assert_relative_eq!(k.fx(), 388.191_04, epsilon = 1e-4);
        assert_eq!(k.fx(), k.fy());
        assert_eq!((k.cx(), k.cy()), (320.0, 240.0));
        // vfov = 2·atan(240 / 388.19104) = 63.4530°
        assert_relative_eq!(k.vfov_rad().to_degrees(), 63.453_05, epsilon = 1e-4);
    }

    #[test]
    fn bad_intrinsics_are_rejected() {
        assert!(matches!(CameraIntrinsics::new(0, 480, 1.0), Err(GeometryError::ImageSize { .. })));
        let err = CameraIntrinsics::new(640, 480, PI).unwrap_err();
        assert_eq!(err.to_string(), format!("hfov_rad must be in (0, π) radians, got {PI:?}"));
        let err = serde_json::from_str::<CameraIntrinsics>(
            r#"{"width": 640, "height": 480, "hfov_rad": -1.0}"#,
        )
        .unwrap_err();
        assert!(err.to_string().contains("hfov_rad must be in (0, π)"), "{err}");
    }

    #[test]
    fn intrinsics_serde_round_trip() {
        let k = CameraIntrinsics::new(320, 240, 1.2).unwrap();
        let json = serde_json::to_string(&k).unwrap();
        assert_eq!(json, r#"{"width":320,"height":240,"hfov_rad":1.2}"#);
        assert_eq!(serde_json::from_str::<CameraIntrinsics>(&json).unwrap(), k);
    }

    #[test]
    fn optical_frame_is_z_forward_x_right_y_down() {
        // Agent at the origin facing +X; view 30 looks 30° to the right of +X, i.e. yaw −30°.
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        let mount = CameraMount::new(1.0, 0.0).unwrap();
        let t = world_from_camera(&pose, &mount, ViewLabel::Deg30);
        let forward = t.rotation * Vec3::z();
        let right = t.rotation * Vec3::x();
        let down = t.rotation * Vec3::y();
        let yaw = -PI / 6.0;
        assert_relative_eq!(forward, Vec3::new(yaw.cos(), yaw.sin(), 0.0), epsilon = 1e-12);
        // Right of a camera looking along yaw is yaw − 90°.
        let r = yaw - PI / 2.0;
        assert_relative_eq!(right, Vec3::new(r.cos(), r.sin(), 0.0), epsilon = 1e-12);
        assert_relative_eq!(down, -Vec3::z(), epsilon = 1e-12);
        assert_relative_eq!(t.translation.vector, Vec3::new(0.0, 0.0, 1.0), epsilon = 1e-12);
    }

    #[test]
    fn negative_tilt_looks_down() {
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        let t = world_from_camera(&pose, &CameraMount::default(), ViewLabel::Deg330);
        let forward = t.rotation * Vec3::z();
        assert_relative_eq!(forward.z, -(0.25f64.sin()), epsilon = 1e-12);
    }

    #[test]
    fn point_behind_camera_does_not_project() {
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        let cam = Camera::for_view(
            CameraIntrinsics::default(),
            &pose,
            &CameraMount::default(),
            ViewLabel::Deg90,
        );
        // View 90 looks along −Y; a point at +Y is behind it.
        assert_eq!(cam.project(&Point3::new(0.0, 3.0, 0.88)), None);
        // A point in the image plane through the optical centre (λ = 0) does not project either.
        let on_plane = cam.world_from_camera() * Point3::new(1.0, 0.0, 0.0);
        assert_eq!(cam.project(&on_plane), None);
    }

    #[test]
    fn pixel_index_uses_half_open_pixel_cells() {
        let k = CameraIntrinsics::new(4, 2, 1.0).unwrap();
        let at = |u, v| Projection { pixel: Pixel::new(u, v), depth: 1.0 }.pixel_index(&k);
        assert_eq!(at(0.0, 0.0), Some((0, 0)));
        assert_eq!(at(3.999, 1.999), Some((3, 1)));
        assert_eq!(at(4.0, 1.0), None);
        assert_eq!(at(-0.001, 1.0), None);
        assert_eq!(Pixel::center_of(2, 1), Pixel::new(2.5, 1.5));
    }

    #[test]
    fn mount_validation_names_the_field() {
        assert_eq!(
            CameraMount::new(-1.0, 0.0).unwrap_err().to_string(),
            "height_m must be positive, got -1.0"
        );
        assert!(CameraMount::new(0.88, 2.0).is_err());
    }
}
