//! Hand-made depth images for the sampling tests: an infinite flat floor, optionally closed by a
//! vertical wall facing the camera.

use rememnav_geometry::{Camera, DepthImage, Real, Vec3};

/// Farthest depth returned (beyond it the pixel is a miss, depth 0), as the simulator's default.
pub(crate) const MAX_DEPTH_M: Real = 10.0;

/// z-depth of a floor at z = 0 and a wall: the vertical plane whose horizontal distance from the
/// camera centre, along the camera's horizontal heading, is `wall_m` (`Real::INFINITY` for no
/// wall).
pub(crate) fn floor_and_wall_depth(camera: &Camera, wall_m: Real) -> DepthImage {
    let k = camera.intrinsics();
    let world_from_camera = camera.world_from_camera();
    let centre = camera.center_in_world();
    let axis = world_from_camera.rotation * Vec3::z();
    let heading = Vec3::new(axis.x, axis.y, 0.0).normalize();
    let mut data = Vec::with_capacity(k.pixel_count());
    for row in 0..k.height() {
        for col in 0..k.width() {
            let ray_in_camera = Vec3::new(
                (Real::from(col) + 0.5 - k.cx()) / k.fx(),
                (Real::from(row) + 0.5 - k.cy()) / k.fy(),
                1.0,
            );
            // Unit z-depth along this ray: t is the z-depth of the hit.
            let ray = world_from_camera.rotation * ray_in_camera;
            let floor_t = if ray.z < 0.0 { -centre.z / ray.z } else { Real::INFINITY };
            let along = heading.dot(&ray);
            let wall_t =
                if along > 0.0 && wall_m.is_finite() { wall_m / along } else { Real::INFINITY };
            let t = floor_t.min(wall_t);
            data.push(if t.is_finite() && t > 0.0 && t <= MAX_DEPTH_M { t as f32 } else { 0.0 });
        }
    }
    DepthImage::from_vec(k.width(), k.height(), data).expect("sizes come from the intrinsics")
}
