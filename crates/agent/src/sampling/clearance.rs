//! Clipping rays at overhanging obstacles: an addition to VLMnav/WMNav's navigability.
//!
//! The reference's mask calls a pixel free when its point lies on the floor, so the floor seen
//! under a table or between a chair's legs is free space, and a ray walks under the furniture
//! to the floor's far boundary. The body (a cylinder of `body_radius_m` × `body_height_m`)
//! cannot follow it: in the simulator the move stops at once, and an approach arrow under a
//! chair puts the goal estimate on its far side, out of reach, so the agent pushes against the
//! chair until the step limit. [`clip_rays_to_obstacles`] therefore shortens each ray to the
//! first obstacle point (a depth point higher than the floor band but lower than the body) that
//! lies inside the corridor the body sweeps along the ray. It is on by default
//! ([`crate::SamplingConfig::clip_to_obstacles`]); switch it off to reproduce the reference.

use rememnav_geometry::{AgentPose, Camera, DepthImage, Real, wrap_angle};

use crate::config::SamplingConfig;
use crate::sampling::FreeRay;

/// Bearing bins of the obstacle histogram (per full turn).
const BINS: usize = 720;

/// Pixels are sampled on a grid with this stride in both directions.
const STRIDE: usize = 3;

/// Shortens each ray of `rays` (traced in the view of `camera`) to the nearest obstacle point in
/// its body corridor, when that is nearer than its floor boundary.
///
/// Obstacle points are depth points whose height above the agent's floor is at least
/// `floor_tolerance_m` and below `body_height_m`; they are binned by bearing (0.5°), keeping
/// the nearest per bin. A bin at bearing φ and planar distance ρ blocks a ray at θ when its
/// lateral offset `ρ·sin|φ − θ|` is below `body_radius_m` and it is ahead (`cos > 0`); the ray
/// then ends where the body's front would touch it, `ρ·cos|φ − θ| − √(radius² − offset²)`.
pub fn clip_rays_to_obstacles(
    rays: &mut [FreeRay],
    depth: &DepthImage,
    camera: &Camera,
    pose: &AgentPose,
    config: &SamplingConfig,
) {
    let k = camera.intrinsics();
    let (w, h) = (k.width() as usize, k.height() as usize);
    if rays.is_empty() || depth.width() as usize != w || depth.height() as usize != h {
        return;
    }
    let world_from_camera = camera.world_from_camera();
    let r = world_from_camera.rotation.to_rotation_matrix();
    let r = r.matrix();
    let c = world_from_camera.translation.vector;
    let floor_z = pose.position.z;
    let mut nearest = [Real::INFINITY; BINS];
    let bin_of = |phi: Real| {
        let turn = std::f64::consts::TAU;
        (((phi.rem_euclid(turn)) / turn * BINS as Real) as usize).min(BINS - 1)
    };
    for row in (0..h).step_by(STRIDE) {
        let b = (row as Real + 0.5 - k.cy()) / k.fy();
        let depths = depth.row(row as u32);
        for col in (0..w).step_by(STRIDE) {
            let d = Real::from(depths[col]);
            if !(d > 0.0 && d.is_finite()) {
                continue;
            }
            let a = (col as Real + 0.5 - k.cx()) / k.fx();
            let z = c.z + d * (r[(2, 0)] * a + r[(2, 1)] * b + r[(2, 2)]);
            let height = z - floor_z;
            if height < config.floor_tolerance_m || height >= config.body_height_m {
                continue;
            }
            let x = c.x + d * (r[(0, 0)] * a + r[(0, 1)] * b + r[(0, 2)]) - pose.position.x;
            let y = c.y + d * (r[(1, 0)] * a + r[(1, 1)] * b + r[(1, 2)]) - pose.position.y;
            let rho = (x * x + y * y).sqrt();
            let bin = bin_of(y.atan2(x) - pose.yaw_rad);
            if rho < nearest[bin] {
                nearest[bin] = rho;
            }
        }
    }
    let radius = config.body_radius_m;
    let bin_width = std::f64::consts::TAU / BINS as Real;
    for ray in rays.iter_mut() {
        let mut free = ray.free_distance_m;
        for (bin, &rho) in nearest.iter().enumerate() {
            if !rho.is_finite() || rho - radius >= free {
                continue;
            }
            let phi = (bin as Real + 0.5) * bin_width;
            let delta = wrap_angle(phi - ray.theta_rad).abs();
            let (lateral, along) = (rho * delta.sin(), rho * delta.cos());
            if along > 0.0 && lateral < radius {
                let touch = along - (radius * radius - lateral * lateral).sqrt();
                free = free.min(touch.max(0.0));
            }
        }
        ray.free_distance_m = free;
    }
}

#[cfg(test)]
mod tests {
    use rememnav_geometry::{CameraIntrinsics, CameraMount, Point3, Vec3, ViewLabel};

    use super::*;
    use crate::sampling::navigability_mask;
    use crate::sampling::rays::cast_rays;
    use crate::sampling::test_scenes::floor_and_wall_depth;

    /// Open floor with a "table top" 0.7 m high spanning 2–3 m ahead of view 30's camera: the
    /// floor under it is visible, so the reference's rays run under it.
    fn table_scene() -> (Camera, AgentPose, DepthImage) {
        let intrinsics = CameraIntrinsics::new(160, 120, 79f64.to_radians()).unwrap();
        let pose = AgentPose::new(Point3::origin(), 30f64.to_radians()).unwrap();
        let camera = Camera::for_view(intrinsics, &pose, &CameraMount::default(), ViewLabel::Deg30);
        let mut depth = floor_and_wall_depth(&camera, 6.0);
        let centre = camera.center_in_world();
        for row in 0..120 {
            for col in 0..160 {
                let dir = camera.world_from_camera().rotation
                    * Vec3::new(
                        (Real::from(col) + 0.5 - intrinsics.cx()) / intrinsics.fx(),
                        (Real::from(row) + 0.5 - intrinsics.cy()) / intrinsics.fy(),
                        1.0,
                    );
                // Hit of the table top plane z = 0.7 (a thin slab from x = 2 to 3 m).
                let t = (0.7 - centre.z) / dir.z;
                let p = centre + dir * t;
                let current = Real::from(*depth.get(col, row).unwrap());
                if t > 0.0
                    && (2.0..3.0).contains(&p.x)
                    && p.y.abs() < 2.0
                    && (current == 0.0 || t < current)
                {
                    *depth.get_mut(col, row).unwrap() = t as f32;
                }
            }
        }
        (camera, pose, depth)
    }

    #[test]
    fn rays_under_a_table_stop_in_front_of_it() {
        let (camera, pose, depth) = table_scene();
        let config = SamplingConfig::default();
        let mask = navigability_mask(&depth, &camera, 0.0, config.floor_tolerance_m).unwrap();
        let mut rays = cast_rays(&depth, &mask, &camera, &pose, ViewLabel::Deg30, &config);
        // The ray nearest the view's axis (θ = −30°, world +X).
        let centre = (0..rays.len())
            .min_by(|&a, &b| {
                let off = |i: usize| (rays[i].theta_rad + 30f64.to_radians()).abs();
                off(a).total_cmp(&off(b))
            })
            .unwrap();
        assert!((rays[centre].theta_rad + 30f64.to_radians()).abs() < 0.02);
        // The floor under the top is seen (the camera looks under it), so the reference ray runs
        // to the wall 6 m away.
        assert!(rays[centre].free_distance_m > 5.5, "{:?}", rays[centre]);
        let before = rays.clone();
        clip_rays_to_obstacles(&mut rays, &depth, &camera, &pose, &config);
        // Clipped where the body's front touches the top's near edge, 2 m − 0.18 m = 1.82 m.
        // The top is seen almost edge-on (1 px ≈ 0.23 m of depth at 2 m) and sampled every 3
        // rows, so the nearest sampled point may lie up to ~0.5 m behind the edge.
        let free = rays[centre].free_distance_m;
        assert!((1.75..2.35).contains(&free), "{free}");
        // Rays that pass beside the top (|y| < 2 m at x = 2 m: more than 45° off the axis, plus
        // the body's radius) keep their length.
        for (ray, old) in rays.iter().zip(&before) {
            if (ray.theta_rad + 30f64.to_radians()).abs() > 52f64.to_radians() {
                assert_eq!(ray, old);
            }
        }
    }

    #[test]
    fn an_open_floor_is_not_clipped() {
        let intrinsics = CameraIntrinsics::new(96, 72, 79f64.to_radians()).unwrap();
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        let camera = Camera::for_view(intrinsics, &pose, &CameraMount::default(), ViewLabel::Deg90);
        let depth = floor_and_wall_depth(&camera, Real::INFINITY);
        let config = SamplingConfig::default();
        let mask = navigability_mask(&depth, &camera, 0.0, config.floor_tolerance_m).unwrap();
        let rays = cast_rays(&depth, &mask, &camera, &pose, ViewLabel::Deg90, &config);
        let mut clipped = rays.clone();
        clip_rays_to_obstacles(&mut clipped, &depth, &camera, &pose, &config);
        assert_eq!(rays, clipped);
    }
}
