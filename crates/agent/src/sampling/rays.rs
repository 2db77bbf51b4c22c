//! Free distance along fan-shaped floor rays of one view (VLMnav § 1.4).
//!
//! Every ray is a vertical half-plane through the agent at one bearing. The camera sits straight
//! above the agent, so the ray's image is a straight line through the projection of the agent's
//! floor point (below the frame for a camera that looks down) and walking up that line in the
//! image walks outward along the floor in that direction. The first place where the navigability
//! mask stops being floor is the obstacle boundary; its unprojected point gives the free
//! distance.
//!
//! Choices (compare with `shared/reference/vlm-navigators.md` § 1.4):
//!
//! * **Bearings.** `ray_count` bearings β evenly spaced over ±`ray_span_factor`·HFOV/2 around
//!   the view's heading, CCW positive; the agent-relative angle is `θ = wrap(β − α)` (views are
//!   measured clockwise). A single ray (`ray_count = 1`) looks along the view's heading.
//! * **Skipped rays.** A ray is skipped (not returned) when its floor point 2 m out is on or
//!   behind the image plane, projects at or below the bottom row (`v ≥ H − 1`), when its image
//!   line does not cross the image rectangle in exactly two points, or when the sampled segment
//!   has fewer than 5 samples (WMNav's guard against VLMnav's undefined `i` for `n ≤ 4`).
//! * **Start of the line.** The projection of the agent's floor point. When that point is on or
//!   (nearly) behind the image plane (a camera that looks level or up: its depth is below 1 % of
//!   the 2 m point's depth), the floor point on the ray whose depth is 1 % of the 2 m point's
//!   stands in for it: it lies on the same image line, on the agent's side.
//! * **Crossing order.** The two crossings are ordered along the line from the start pixel
//!   outward (VLMnav orders them bottom, left, right, top, which is the same for a camera looking
//!   down); a part of the line behind the start pixel is never sampled.
//! * **Window.** VLMnav walks `i = 0..n−5`, leaving the last full window `n−4` untested; we test
//!   every full window `i = 0..=n−4`. The boundary is the first `i` with at most 2 of the samples
//!   `i..i+3` navigable, else the last sample; the first sample not navigable or a boundary index
//!   below 5 gives `r = 0` with no boundary pixel.
//! * **Distance.** The boundary sample's pixel centre is unprojected with that pixel's depth and
//!   `r` is the horizontal distance from the agent's position. A boundary pixel without a depth
//!   (0: no hit within range, e.g. open floor fading out at the sensor's maximum range) steps back
//!   towards the agent to the nearest sample that has one; when none has, `r = 0`.
//! * **Inputs.** A depth image or mask whose size differs from the camera's gives no rays.

use rememnav_geometry::{AgentPose, Camera, DepthImage, ImageMask, Pixel, Point3, Real, ViewLabel};
use rememnav_geometry::{Vec3, wrap_angle};
use serde::{Deserialize, Serialize};

use crate::config::SamplingConfig;

/// Distance along each ray of the floor point whose projection defines the ray's image line
/// (metres, as VLMnav).
const PROBE_DISTANCE_M: Real = 2.0;

/// Fewest samples a ray's segment needs (WMNav's guard).
const MIN_SAMPLES: usize = 5;

/// A boundary index below this gives `r = 0` (VLMnav).
const MIN_BOUNDARY_INDEX: usize = 5;

/// Fraction of the probe point's depth below which the agent's floor point is considered to lie
/// on the image plane and is replaced by a point of the ray in front of the camera.
const NEAR_DEPTH_FRACTION: Real = 0.01;

/// One traced ray of a view.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FreeRay {
    /// Direction relative to the agent's heading, counter-clockwise positive, in `(−π, π]`: the
    /// θ of a [`rememnav_geometry::PolarAction`] along this ray.
    pub theta_rad: Real,
    /// Horizontal free distance from the agent to the obstacle boundary (metres, ≥ 0, finite).
    pub free_distance_m: Real,
    /// Centre of the pixel whose depth gave the distance; `None` when the ray got `r = 0`
    /// without a measurement (first sample not floor, boundary too close, no depth).
    pub boundary_pixel: Option<Pixel>,
}

/// Traces `config.ray_count` floor rays of `view` through its navigability `mask` and `depth`
/// image, in bearing order (right to left, i.e. θ increasing before wrapping). Rays that cannot
/// be traced are left out (see the module docs).
pub fn cast_rays(
    depth: &DepthImage,
    mask: &ImageMask,
    camera: &Camera,
    pose: &AgentPose,
    view: ViewLabel,
    config: &SamplingConfig,
) -> Vec<FreeRay> {
    if !mask.matches(camera.intrinsics()) {
        return Vec::new();
    }
    cast_rays_with(depth, |c, r| mask.get(c, r), camera, pose, view, config)
}

/// As [`cast_rays`], with the navigability of a pixel `(column, row)` given by `is_floor`, so
/// that only the pixels the rays sample are tested (see [`crate::sampling::FloorTest`]).
pub fn cast_rays_with(
    depth: &DepthImage,
    is_floor: impl Fn(u32, u32) -> bool,
    camera: &Camera,
    pose: &AgentPose,
    view: ViewLabel,
    config: &SamplingConfig,
) -> Vec<FreeRay> {
    let intrinsics = camera.intrinsics();
    let (w, h) = (intrinsics.width(), intrinsics.height());
    if depth.width() != w || depth.height() != h {
        return Vec::new();
    }
    let view_yaw = view.camera_yaw(pose.yaw_rad);
    let half_span = config.ray_span_factor * intrinsics.hfov_rad() / 2.0;
    let n = config.ray_count;
    let mut rays = Vec::with_capacity(n);
    for k in 0..n {
        let beta =
            if n == 1 { 0.0 } else { -half_span + 2.0 * half_span * k as Real / (n - 1) as Real };
        if !beta.is_finite() {
            continue;
        }
        let theta_rad = wrap_angle(beta - view.alpha_rad());
        let yaw = view_yaw + beta;
        let direction = Vec3::new(yaw.cos(), yaw.sin(), 0.0);
        if let Some(ray) = trace(depth, &is_floor, camera, pose, direction, theta_rad) {
            rays.push(ray);
        }
    }
    rays
}

/// The pixel where the image line of the floor ray from `origin` through `far` starts (the
/// agent's side), given that `far` is in front of the camera; see the module docs.
pub(crate) fn ray_start_pixel(camera: &Camera, origin: &Point3, far: &Point3) -> Option<Pixel> {
    let near = camera.camera_from_world() * origin;
    let far = camera.camera_from_world() * far;
    if far.z.is_nan() || far.z <= 0.0 {
        return None;
    }
    let target = NEAR_DEPTH_FRACTION * far.z;
    let start = if near.z >= target {
        near
    } else {
        // Depth is linear along the segment: find the point whose depth is `target`.
        let s = (target - near.z) / (far.z - near.z);
        near + (far - near) * s
    };
    camera.intrinsics().project_from_camera(&start).map(|p| p.pixel)
}

/// Parameters `s` along `a + s·(b − a)` of the points where the infinite line through `a` and `b`
/// crosses the border of the `w × h` rectangle, in increasing order; `None` unless exactly two.
fn rectangle_crossings(a: Pixel, b: Pixel, w: Real, h: Real) -> Option<(Real, Real)> {
    let (du, dv) = (b.u - a.u, b.v - a.v);
    let mut found: Vec<(Real, Pixel)> = Vec::with_capacity(4);
    let mut add = |s: Real| {
        let p = Pixel::new(a.u + s * du, a.v + s * dv);
        let inside =
            s.is_finite() && (-1e-9..=w + 1e-9).contains(&p.u) && (-1e-9..=h + 1e-9).contains(&p.v);
        let fresh = found.iter().all(|(_, q)| (q.u - p.u).abs() > 1e-6 || (q.v - p.v).abs() > 1e-6);
        if inside && fresh {
            found.push((s, p));
        }
    };
    if du != 0.0 {
        add((0.0 - a.u) / du);
        add((w - a.u) / du);
    }
    if dv != 0.0 {
        add((0.0 - a.v) / dv);
        add((h - a.v) / dv);
    }
    if found.len() != 2 {
        return None;
    }
    let (s0, s1) = (found[0].0, found[1].0);
    Some(if s0 <= s1 { (s0, s1) } else { (s1, s0) })
}

fn trace(
    depth: &DepthImage,
    is_floor: &impl Fn(u32, u32) -> bool,
    camera: &Camera,
    pose: &AgentPose,
    direction: Vec3,
    theta_rad: Real,
) -> Option<FreeRay> {
    let intrinsics = camera.intrinsics();
    let (w, h) = (intrinsics.width(), intrinsics.height());
    let (wf, hf) = (Real::from(w), Real::from(h));
    let far = pose.position + direction * PROBE_DISTANCE_M;
    let end = camera.project(&far)?.pixel;
    if end.v >= hf - 1.0 {
        return None;
    }
    let start = ray_start_pixel(camera, &pose.position, &far)?;
    let (s0, s1) = rectangle_crossings(start, end, wf, hf)?;
    let s0 = s0.max(0.0);
    if s1 <= s0 {
        return None;
    }
    let at = |s: Real| Pixel::new(start.u + s * (end.u - start.u), start.v + s * (end.v - start.v));
    let (c0, c1) = (at(s0), at(s1));
    let longer_axis = (c1.u - c0.u).abs().max((c1.v - c0.v).abs());
    if !longer_axis.is_finite() {
        return None;
    }
    let n = longer_axis.floor() as usize + 1;
    if n < MIN_SAMPLES {
        return None;
    }
    let samples: Vec<(u32, u32)> = (0..n)
        .map(|k| {
            let f = k as Real / (n - 1) as Real;
            let u = c0.u + f * (c1.u - c0.u);
            let v = c0.v + f * (c1.v - c0.v);
            (u.floor().clamp(0.0, wf - 1.0) as u32, v.floor().clamp(0.0, hf - 1.0) as u32)
        })
        .collect();
    let navigable: Vec<bool> = samples.iter().map(|&(c, r)| is_floor(c, r)).collect();
    let blocked = FreeRay { theta_rad, free_distance_m: 0.0, boundary_pixel: None };
    if !navigable[0] {
        return Some(blocked);
    }
    let boundary = navigable
        .windows(4)
        .position(|window| window.iter().filter(|&&f| f).count() <= 2)
        .unwrap_or(n - 1);
    if boundary < MIN_BOUNDARY_INDEX {
        return Some(blocked);
    }
    let depth_at = |k: usize| {
        let (c, r) = samples[k];
        depth.get(c, r).map_or(0.0, |&d| Real::from(d))
    };
    let Some(k) = (0..=boundary).rev().find(|&k| {
        let d = depth_at(k);
        d.is_finite() && d > 0.0
    }) else {
        return Some(blocked);
    };
    let (c, r) = samples[k];
    let pixel = Pixel::center_of(c, r);
    let point = camera.unproject(pixel, depth_at(k));
    let free_distance_m = (point.x - pose.position.x).hypot(point.y - pose.position.y);
    if !free_distance_m.is_finite() {
        return Some(blocked);
    }
    Some(FreeRay { theta_rad, free_distance_m, boundary_pixel: Some(pixel) })
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use proptest::prelude::*;
    use rememnav_geometry::{CameraIntrinsics, CameraMount};

    use super::*;
    use crate::sampling::navigability_mask;
    use crate::sampling::test_scenes::floor_and_wall_depth;

    fn scene(
        w: u32,
        h: u32,
        mount: CameraMount,
        pose: &AgentPose,
        view: ViewLabel,
        wall_m: Real,
    ) -> (Camera, DepthImage, ImageMask) {
        let intrinsics = CameraIntrinsics::new(w, h, 79f64.to_radians()).unwrap();
        let camera = Camera::for_view(intrinsics, pose, &mount, view);
        let depth = floor_and_wall_depth(&camera, wall_m);
        let mask = navigability_mask(&depth, &camera, pose.position.z, 0.2).unwrap();
        (camera, depth, mask)
    }

    /// A wall D metres ahead of the view: the ray at bearing β meets it at D / cos β.
    ///
    /// Tolerance: the boundary sample lies on the wall (the 0.2 m floor band up the wall is ~5
    /// rows tall here and the window stops 2 samples before its top), and the depth image is
    /// exact at pixel centres, so the unprojected point is on the wall plane. Only its bearing is
    /// off: the pixel centre is within 0.5 px of the ray's line in each axis, and the fan's lines
    /// lean at most ~0.2 px per row at the wall, so the bearing error is below 0.6 px / fx and
    /// `|Δr| ≤ D/cos(|β| + δ) − D/cos β` with `δ = 0.6/fx` (≈ D·sin|β|/cos²β·δ: ≤ 2 cm at
    /// β = 39.5° on a 160-px image, 0.05 mm at β = 0).
    #[test]
    fn free_distance_to_a_wall_is_d_over_cos_beta() {
        let wall_m = 3.0;
        // The helper's wall is `wall_m` from the world origin along the view axis: stand there.
        let pose = AgentPose::new(Point3::origin(), 0.3).unwrap();
        let view = ViewLabel::Deg90;
        let (camera, depth, mask) = scene(160, 120, CameraMount::default(), &pose, view, wall_m);
        let config = SamplingConfig { ray_count: 61, ..SamplingConfig::default() };
        let rays = cast_rays(&depth, &mask, &camera, &pose, view, &config);
        assert!(rays.len() >= 40, "{} rays", rays.len());
        let fx = camera.intrinsics().fx();
        let mut checked = 0;
        for ray in &rays {
            let beta = wrap_angle(ray.theta_rad + view.alpha_rad());
            let expected = wall_m / beta.cos();
            // Only rays whose wall foot (and the band above it) is in the image reach the wall.
            let yaw = view.camera_yaw(pose.yaw_rad) + beta;
            let foot = Point3::new(expected * yaw.cos(), expected * yaw.sin(), 0.1);
            let u = camera.project(&foot).unwrap().pixel.u;
            if !(2.0..158.0).contains(&u) {
                continue;
            }
            let tolerance = wall_m / (beta.abs() + 0.6 / fx).cos() - expected + 1e-6;
            let err = (ray.free_distance_m - expected).abs();
            assert!(
                err <= tolerance,
                "β {:.1}°: r {} vs {expected} (tol {tolerance})",
                beta.to_degrees(),
                ray.free_distance_m
            );
            checked += 1;
        }
        assert!(checked >= 35, "only {checked} rays reached the wall");
    }

    #[test]
    fn theta_is_relative_to_the_agent_heading_ccw_positive() {
        let pose = AgentPose::new(Point3::origin(), 1.0).unwrap();
        let config = SamplingConfig { ray_count: 61, ..SamplingConfig::default() };
        for view in ViewLabel::ALL {
            let (camera, depth, mask) = scene(64, 48, CameraMount::default(), &pose, view, 2.5);
            let rays = cast_rays(&depth, &mask, &camera, &pose, view, &config);
            // The centre ray (β = 0) looks along the view: θ = −α (view 90 is the right: −90°).
            let centre = rays
                .iter()
                .find(|r| (wrap_angle(r.theta_rad + view.alpha_rad())).abs() < 1e-9)
                .unwrap();
            assert!((wrap_angle(centre.theta_rad + view.alpha_rad())).abs() < 1e-9);
            assert!(
                centre.theta_rad > -std::f64::consts::PI
                    && centre.theta_rad <= std::f64::consts::PI
            );
            // Bearing order: consecutive θ grow (modulo the wrap) by the ray spacing.
            let step = 1.5 * 79f64.to_radians() / 60.0;
            for pair in rays.windows(2) {
                let d = wrap_angle(pair[1].theta_rad - pair[0].theta_rad);
                assert!((d - step).abs() < 1e-9, "{view}: {d} vs {step}");
            }
        }
        let view = ViewLabel::Deg90;
        let (camera, depth, mask) = scene(64, 48, CameraMount::default(), &pose, view, 2.5);
        let rays = cast_rays(&depth, &mask, &camera, &pose, view, &config);
        let centre = rays
            .iter()
            .min_by(|a, b| {
                (a.theta_rad + FRAC_PI_2).abs().total_cmp(&(b.theta_rad + FRAC_PI_2).abs())
            })
            .unwrap();
        assert!((centre.theta_rad + FRAC_PI_2).abs() < 1e-9, "{}", centre.theta_rad);
        assert!((centre.free_distance_m - 2.5).abs() < 0.05, "{}", centre.free_distance_m);
    }

    #[test]
    fn open_floor_rays_reach_the_top_edge() {
        // Looking steeply down, the image's top edge sees the floor 2.4 m out (inside the
        // 10 m range): with no wall, every ray that crosses the top edge runs to it.
        let mount = CameraMount::new(0.88, -0.9).unwrap();
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        let view = ViewLabel::Deg30;
        let (camera, depth, mask) = scene(64, 48, mount, &pose, view, Real::INFINITY);
        let rays = cast_rays(&depth, &mask, &camera, &pose, view, &SamplingConfig::default());
        let to_top: Vec<&FreeRay> =
            rays.iter().filter(|r| r.boundary_pixel.is_some_and(|p| p.v < 1.0)).collect();
        assert!(to_top.len() >= 20, "{} of {} rays reach the top", to_top.len(), rays.len());
        for ray in &to_top {
            let p = ray.boundary_pixel.unwrap();
            let d = Real::from(*depth.get(p.u as u32, p.v as u32).unwrap());
            let point = camera.unproject(p, d);
            assert!(point.z.abs() < 1e-6, "the top-edge boundary is floor");
            assert!((ray.free_distance_m - point.x.hypot(point.y)).abs() < 1e-9);
            assert!(ray.free_distance_m > 2.0);
        }
    }

    #[test]
    fn open_floor_with_the_default_camera_stops_at_the_depth_range() {
        // The sensor returns 0 beyond 10 m: the boundary is where floor depth runs out, and the
        // distance comes from the last sample with a depth.
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        let view = ViewLabel::Deg330;
        let (camera, depth, mask) =
            scene(160, 120, CameraMount::default(), &pose, view, Real::INFINITY);
        let rays = cast_rays(&depth, &mask, &camera, &pose, view, &SamplingConfig::default());
        let centre = rays.iter().find(|r| (r.theta_rad - 30f64.to_radians()).abs() < 0.03).unwrap();
        assert!(centre.free_distance_m > 5.0 && centre.free_distance_m <= 10.0, "{centre:?}");
    }

    #[test]
    fn blocked_start_gives_zero_and_size_mismatch_gives_nothing() {
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        let view = ViewLabel::Deg30;
        let (camera, depth, _) = scene(64, 48, CameraMount::default(), &pose, view, 2.0);
        let nothing = ImageMask::filled(64, 48, false).unwrap();
        let rays = cast_rays(&depth, &nothing, &camera, &pose, view, &SamplingConfig::default());
        assert!(!rays.is_empty());
        assert!(rays.iter().all(|r| r.free_distance_m == 0.0 && r.boundary_pixel.is_none()));
        let small = ImageMask::filled(32, 48, true).unwrap();
        assert!(
            cast_rays(&depth, &small, &camera, &pose, view, &SamplingConfig::default()).is_empty()
        );
    }

    #[test]
    fn a_level_camera_still_traces_rays() {
        // Tilt 0: the agent's floor point lies on the image plane; the stand-in start is used.
        let mount = CameraMount::new(0.88, 0.0).unwrap();
        let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
        let view = ViewLabel::Deg30;
        let (camera, depth, mask) = scene(64, 48, mount, &pose, view, 3.0);
        let rays = cast_rays(&depth, &mask, &camera, &pose, view, &SamplingConfig::default());
        let centre = rays.iter().find(|r| (r.theta_rad + 30f64.to_radians()).abs() < 0.03).unwrap();
        assert!((centre.free_distance_m - 3.0).abs() < 0.1, "{centre:?}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn never_panics_and_distances_are_finite(
            w in 1u32..48, h in 1u32..40, hfov_deg in 20.0..170.0f64,
            tilt in -1.5..1.5f64, height in 0.05..3.0f64,
            x in -50.0..50.0f64, y in -50.0..50.0f64, yaw in -7.0..7.0f64,
            view in 0usize..6, wall in 0.1..20.0f64, rays in 1usize..80,
            noise in proptest::collection::vec(any::<bool>(), 64),
        ) {
            let intrinsics = CameraIntrinsics::new(w, h, hfov_deg.to_radians()).unwrap();
            let pose = AgentPose::new(Point3::new(x, y, 0.0), yaw).unwrap();
            let view = ViewLabel::ALL[view];
            let mount = CameraMount::new(height, tilt).unwrap();
            let camera = Camera::for_view(intrinsics, &pose, &mount, view);
            let depth = floor_and_wall_depth(&camera, wall);
            let mut mask = navigability_mask(&depth, &camera, 0.0, 0.2).unwrap();
            for (k, flag) in mask.as_mut_slice().iter_mut().enumerate() {
                if noise[k % noise.len()] && k % 7 == 0 { *flag = !*flag; }
            }
            let config = SamplingConfig { ray_count: rays, ..SamplingConfig::default() };
            let out = cast_rays(&depth, &mask, &camera, &pose, view, &config);
            prop_assert!(out.len() <= rays);
            for ray in out {
                prop_assert!(ray.free_distance_m.is_finite() && ray.free_distance_m >= 0.0);
                let pi = std::f64::consts::PI;
                prop_assert!(ray.theta_rad > -pi && ray.theta_rad <= pi);
            }
        }
    }
}
