//! The navigability mask of one view from its depth image (VLMnav § navigability, WMNav).

use rememnav_geometry::{Camera, DepthImage, ImageMask, Real};

use crate::error::AgentError;

/// `Mask_nav` of a view: a pixel is navigable (floor) when its depth is a hit (> 0) and the
/// world height of its unprojected point is within `tolerance_m` of `floor_z_m`.
///
/// Choice: VLMnav compares with `floor − 0.04 m` (a Habitat navmesh offset); our floor is exactly
/// the agent's base height, so the band is centred on it: heights in
/// `(floor − tolerance, floor + tolerance)`.
///
/// # Errors
/// [`AgentError::Observation`] (step 0) when the depth image does not have the camera's size;
/// callers that know the step rewrap it.
pub fn navigability_mask(
    depth: &DepthImage,
    camera: &Camera,
    floor_z_m: Real,
    tolerance_m: Real,
) -> Result<ImageMask, AgentError> {
    let test = FloorTest::new(depth, camera, floor_z_m, tolerance_m)?;
    let (w, h) = (test.width, test.height);
    let mut mask = ImageMask::filled(w, h, false)?;
    let out = mask.as_mut_slice();
    let rows = depth.as_slice().chunks_exact(w as usize);
    for (row, (depths, flags)) in rows.zip(out.chunks_exact_mut(w as usize)).enumerate() {
        let row_term = test.row_term(row as u32);
        for ((&d, flag), &col) in depths.iter().zip(flags.iter_mut()).zip(&test.column_term) {
            *flag = test.floor_at(d, col + row_term);
        }
    }
    Ok(mask)
}

/// The navigability test of [`navigability_mask`] for single pixels, for callers that need only
/// a few of them (the rays of a view sample about one pixel in ten).
#[derive(Debug, Clone)]
pub struct FloorTest<'a> {
    depth: &'a DepthImage,
    column_term: Vec<Real>,
    r21: Real,
    r22: Real,
    cy: Real,
    fy: Real,
    centre_z: Real,
    floor_z_m: Real,
    tolerance_m: Real,
    width: u32,
    height: u32,
}

impl<'a> FloorTest<'a> {
    /// The test for `depth` seen by `camera`, floor at `floor_z_m` ± `tolerance_m`.
    ///
    /// # Errors
    /// As [`navigability_mask`].
    pub fn new(
        depth: &'a DepthImage,
        camera: &Camera,
        floor_z_m: Real,
        tolerance_m: Real,
    ) -> Result<Self, AgentError> {
        let intrinsics = camera.intrinsics();
        let (w, h) = (intrinsics.width(), intrinsics.height());
        if depth.width() != w || depth.height() != h {
            return Err(AgentError::Observation {
                step: 0,
                message: format!(
                    "depth image is {}×{} but the camera is {w}×{h}",
                    depth.width(),
                    depth.height()
                ),
            });
        }
        // Point in world = c + R·(x, y, z) with x = (u − cx)·d/fx, y = (v − cy)·d/fy, z = d, so
        // its height is c_z + d·(R₂₀·(u − cx)/fx + R₂₁·(v − cy)/fy + R₂₂): one term per column,
        // one per row.
        let world_from_camera = camera.world_from_camera();
        let r = world_from_camera.rotation.to_rotation_matrix();
        let r = r.matrix();
        let column_term = (0..w)
            .map(|c| r[(2, 0)] * (Real::from(c) + 0.5 - intrinsics.cx()) / intrinsics.fx())
            .collect();
        Ok(Self {
            depth,
            column_term,
            r21: r[(2, 1)],
            r22: r[(2, 2)],
            cy: intrinsics.cy(),
            fy: intrinsics.fy(),
            centre_z: world_from_camera.translation.vector.z,
            floor_z_m,
            tolerance_m,
            width: w,
            height: h,
        })
    }

    fn row_term(&self, row: u32) -> Real {
        self.r21 * (Real::from(row) + 0.5 - self.cy) / self.fy + self.r22
    }

    fn floor_at(&self, d: f32, direction_z: Real) -> bool {
        d > 0.0
            && d.is_finite()
            && (self.centre_z + Real::from(d) * direction_z - self.floor_z_m).abs()
                < self.tolerance_m
    }

    /// Whether pixel `(column, row)` is navigable (false outside the image).
    pub fn is_floor(&self, column: u32, row: u32) -> bool {
        match (self.depth.get(column, row), self.column_term.get(column as usize)) {
            (Some(&d), Some(&col)) if row < self.height => {
                self.floor_at(d, col + self.row_term(row))
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use rememnav_geometry::{AgentPose, CameraIntrinsics, CameraMount, Point3, ViewLabel};

    use super::*;
    use crate::sampling::test_scenes::floor_and_wall_depth;

    #[test]
    fn flat_floor_with_a_wall_gives_the_floor_rows_only() {
        // Camera 0.88 m up, tilted −0.25 rad, a wall 3 m ahead (along the view's axis).
        let intrinsics = CameraIntrinsics::new(64, 48, 79f64.to_radians()).unwrap();
        let pose = AgentPose::new(Point3::origin(), 30f64.to_radians()).unwrap();
        let mount = CameraMount::default();
        let camera = Camera::for_view(intrinsics, &pose, &mount, ViewLabel::Deg30);
        let depth = floor_and_wall_depth(&camera, 3.0);
        let mask = navigability_mask(&depth, &camera, 0.0, 0.2).unwrap();
        // Floor rows are navigable, and so is the wall up to the 0.2 m tolerance: the boundary
        // is the row where the point 0.2 m up the wall 3 m ahead projects.
        let band_top = camera.project(&Point3::new(3.0, 0.0, 0.2)).unwrap().pixel.v;
        for row in 0..48 {
            let centre = Real::from(row) + 0.5;
            if (centre - band_top).abs() > 1.0 {
                assert_eq!(mask.get(32, row), centre > band_top, "row {row} (band top {band_top})");
            }
        }
        // Up the wall, within 0.2 m of the floor, still counts as floor (the tolerance band):
        // the row of the point 0.1 m up the wall is navigable, the row of 0.3 m is not.
        let low = camera.project(&Point3::new(3.0, 0.0, 0.1)).unwrap().pixel;
        let high = camera.project(&Point3::new(3.0, 0.0, 0.3)).unwrap().pixel;
        assert!(mask.get(32, low.v as u32));
        assert!(!mask.get(32, high.v as u32));
    }

    #[test]
    fn the_single_pixel_test_agrees_with_the_mask() {
        let intrinsics = CameraIntrinsics::new(64, 48, 79f64.to_radians()).unwrap();
        let pose = AgentPose::new(Point3::new(1.0, -2.0, 0.0), 0.4).unwrap();
        let camera =
            Camera::for_view(intrinsics, &pose, &CameraMount::default(), ViewLabel::Deg150);
        let depth = floor_and_wall_depth(&camera, 2.5);
        let mask = navigability_mask(&depth, &camera, 0.0, 0.2).unwrap();
        let test = FloorTest::new(&depth, &camera, 0.0, 0.2).unwrap();
        for row in 0..48 {
            for col in 0..64 {
                assert_eq!(test.is_floor(col, row), mask.get(col, row), "({col}, {row})");
            }
        }
        assert!(!test.is_floor(64, 0) && !test.is_floor(0, 48));
        assert!(mask.count_set() > 0 && mask.count_set() < 64 * 48);
    }

    #[test]
    fn no_hit_is_not_navigable_and_size_mismatch_is_an_error() {
        let intrinsics = CameraIntrinsics::new(8, 6, 79f64.to_radians()).unwrap();
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        let camera = Camera::for_view(intrinsics, &pose, &CameraMount::default(), ViewLabel::Deg30);
        let depth = DepthImage::filled(8, 6, 0.0).unwrap();
        assert_eq!(navigability_mask(&depth, &camera, 0.0, 0.2).unwrap().count_set(), 0);
        let wrong = DepthImage::filled(4, 6, 1.0).unwrap();
        let err = navigability_mask(&wrong, &camera, 0.0, 0.2).unwrap_err().to_string();
        assert!(err.contains("4×6") && err.contains("8×6"), "{err}");
    }
}
