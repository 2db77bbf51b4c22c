//! Known values and round trips for the camera model and the Habitat conversion.

#![allow(clippy::unwrap_used, reason = "test helpers: a failed unwrap is a failed test")]

use approx::assert_relative_eq;
use proptest::prelude::*;
use rememnav_geometry::habitat::{
    habitat_from_world_position, habitat_rotation_from_yaw, world_from_habitat_position,
    yaw_from_habitat_rotation,
};
use rememnav_geometry::{
    AgentPose, Camera, CameraIntrinsics, CameraMount, Point3, PolarAction, ViewLabel,
    camera_from_world, endpoint_in_world, world_from_camera, wrap_angle,
};

/// A floor point straight ahead of view α, `d` metres from the agent's base.
fn floor_ahead(pose: &AgentPose, view: ViewLabel, d: f64) -> Point3 {
    let yaw = view.camera_yaw(pose.yaw_rad);
    pose.position + rememnav_geometry::Vec3::new(d * yaw.cos(), d * yaw.sin(), 0.0)
}

#[test]
fn floor_point_rows_for_the_default_mount() {
    // Camera 0.88 m above the floor, pitched down β = 0.25 rad, f = 388.19104 px, cy = 240.
    // A floor point d metres ahead is (d, 0, −0.88) from the optical centre in a level frame.
    // In the optical frame:  z = d cos β + 0.88 sin β,  y = −d sin β + 0.88 cos β,
    // and its row is v = 240 + f · y / z. With cos β = 0.968912, sin β = 0.247404:
    //   d = 1: z = 1.186628, y =  0.605239 → v = 240 + 388.19104 ·  0.510050 = 437.9966
    //   d = 2: z = 2.155540, y =  0.357835 → v = 240 + 388.19104 ·  0.166007 = 304.4425
    //   d = 5: z = 5.062278, y = −0.384377 → v = 240 + 388.19104 · −0.075930 = 210.5248
    // Every point is on the centre column u = 320.
    let pose = AgentPose::new(Point3::new(2.0, -1.0, 0.0), 0.7).unwrap();
    for view in ViewLabel::ALL {
        let camera =
            Camera::for_view(CameraIntrinsics::default(), &pose, &CameraMount::default(), view);
        for (d, depth, row) in
            [(1.0, 1.186_628, 437.996_6), (2.0, 2.155_540, 304.442_5), (5.0, 5.062_278, 210.524_8)]
        {
            let p = camera.project(&floor_ahead(&pose, view, d)).expect("in front");
            assert_relative_eq!(p.pixel.u, 320.0, epsilon = 1e-9);
            assert_relative_eq!(p.pixel.v, row, epsilon = 1e-3);
            assert_relative_eq!(p.depth, depth, epsilon = 1e-6);
        }
    }
}

#[test]
fn points_behind_or_beside_the_camera_do_not_project() {
    let pose = AgentPose::new(Point3::origin(), 0.0).unwrap();
    let camera = Camera::for_view(
        CameraIntrinsics::default(),
        &pose,
        &CameraMount::default(),
        ViewLabel::Deg30,
    );
    // 3 m behind view 30 (i.e. toward view 210).
    assert!(camera.project(&floor_ahead(&pose, ViewLabel::Deg210, 3.0)).is_none());
    // Toward view 90, 60° off view 30's axis: in front (λ > 0) but outside the 79° image.
    let p = camera.project(&floor_ahead(&pose, ViewLabel::Deg90, 3.0)).expect("λ > 0");
    assert!(p.pixel_index(camera.intrinsics()).is_none(), "{p:?}");
}

#[test]
fn camera_from_world_inverts_world_from_camera() {
    let pose = AgentPose::new(Point3::new(1.0, 2.0, 0.0), -2.0).unwrap();
    let mount = CameraMount::default();
    let p = Point3::new(0.3, -0.4, 1.1);
    let round = camera_from_world(&pose, &mount, ViewLabel::Deg150)
        * (world_from_camera(&pose, &mount, ViewLabel::Deg150) * p);
    assert_relative_eq!(round, p, epsilon = 1e-12);
}

#[test]
fn goal_endpoint_is_the_polar_move_in_world() {
    // Eq. 13 with p = (0, 0, 0), ψ = −90° (facing −Y), r = 1, θ = 90° (left): g = (1, 0, 0).
    let pose = AgentPose::new(Point3::origin(), -std::f64::consts::FRAC_PI_2).unwrap();
    let g = endpoint_in_world(&pose, &PolarAction::new(1.0, std::f64::consts::FRAC_PI_2).unwrap());
    assert_relative_eq!(g, Point3::new(1.0, 0.0, 0.0), epsilon = 1e-12);
}

fn any_pose() -> impl Strategy<Value = AgentPose> {
    (-15.0..15.0f64, -15.0..15.0f64, -1.0..3.0f64, -10.0..10.0f64)
        .prop_map(|(x, y, z, yaw)| AgentPose::new(Point3::new(x, y, z), yaw).unwrap())
}

fn any_view() -> impl Strategy<Value = ViewLabel> {
    (0..6usize).prop_map(|i| ViewLabel::ALL[i])
}

fn any_mount() -> impl Strategy<Value = CameraMount> {
    (0.2..2.0f64, -1.2..1.2f64).prop_map(|(h, t)| CameraMount::new(h, t).unwrap())
}

proptest! {
    #[test]
    fn project_then_unproject_is_identity(
        pose in any_pose(), view in any_view(), mount in any_mount(),
        dx in -20.0..20.0f64, dy in -20.0..20.0f64, dz in -5.0..5.0f64,
    ) {
        let camera = Camera::for_view(CameraIntrinsics::default(), &pose, &mount, view);
        let p = pose.position + rememnav_geometry::Vec3::new(dx, dy, dz);
        if let Some(proj) = camera.project(&p) {
            prop_assume!(proj.depth > 1e-3);
            let back = camera.unproject(proj.pixel, proj.depth);
            prop_assert!((back - p).norm() < 1e-9 * (1.0 + (p - camera.center_in_world()).norm()),
                "{p:?} → {proj:?} → {back:?}");
        } else {
            // λ ≤ 0: the point is on or behind the image plane.
            let in_camera = camera.camera_from_world() * p;
            prop_assert!(in_camera.z <= 0.0);
        }
    }

    #[test]
    fn unproject_then_project_is_identity(
        pose in any_pose(), view in any_view(), mount in any_mount(),
        u in 0.0..640.0f64, v in 0.0..480.0f64, depth in 0.01..40.0f64,
    ) {
        let camera = Camera::for_view(CameraIntrinsics::default(), &pose, &mount, view);
        let pixel = rememnav_geometry::Pixel::new(u, v);
        let proj = camera.project(&camera.unproject(pixel, depth)).expect("positive depth");
        prop_assert!((proj.pixel.u - u).abs() < 1e-7 && (proj.pixel.v - v).abs() < 1e-7);
        prop_assert!((proj.depth - depth).abs() < 1e-9 * depth.max(1.0));
    }

    #[test]
    fn camera_optical_axis_has_view_yaw_and_mount_pitch(
        pose in any_pose(), view in any_view(), mount in any_mount(),
    ) {
        let t = world_from_camera(&pose, &mount, view);
        let axis = t.rotation * rememnav_geometry::Vec3::z();
        let yaw = axis.y.atan2(axis.x);
        prop_assert!(wrap_angle(yaw - view.camera_yaw(pose.yaw_rad)).abs() < 1e-9);
        prop_assert!((axis.z - mount.tilt_rad.sin()).abs() < 1e-12);
        let centre = t.translation.vector;
        prop_assert!((centre.z - pose.position.z - mount.height_m).abs() < 1e-12);
    }

    #[test]
    fn habitat_round_trips(
        x in -50.0..50.0f64, y in -50.0..50.0f64, z in -5.0..5.0f64, yaw in -10.0..10.0f64,
    ) {
        let p = Point3::new(x, y, z);
        prop_assert_eq!(world_from_habitat_position(habitat_from_world_position(&p)), p);
        let back = yaw_from_habitat_rotation(habitat_rotation_from_yaw(yaw)).unwrap();
        prop_assert!(wrap_angle(back - yaw).abs() < 1e-9);
        let pose = AgentPose::new(p, yaw).unwrap();
        let (hp, hq) = pose.to_habitat();
        let again = AgentPose::from_habitat(hp, hq).unwrap();
        prop_assert!((again.position - pose.position).norm() < 1e-12);
        prop_assert!(wrap_angle(again.yaw_rad - pose.yaw_rad).abs() < 1e-9);
    }

    #[test]
    fn endpoint_distance_and_bearing(pose in any_pose(), r in 0.0..5.0f64, theta in -4.0..4.0f64) {
        let g = endpoint_in_world(&pose, &PolarAction::new(r, theta).unwrap());
        prop_assert!((pose.planar_distance_to(&g) - r).abs() < 1e-9);
        prop_assert!((g.z - pose.position.z).abs() < 1e-12);
        if r > 1e-6 {
            prop_assert!(wrap_angle(pose.bearing_to(&g) - pose.yaw_rad - theta).abs() < 1e-9);
        }
    }
}
