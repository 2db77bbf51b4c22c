//! Polar motion with collision against a walled room with furniture.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use rememnav_geometry::{AgentPose, Point3, PolarAction};
use rememnav_sim::{
    BodyConfig, Category, ColliderKind, Material, MotionModel, NavGrid, NavGridConfig, Scene,
    SceneBuilder, SceneMeta, Texture,
};

const M: Material = Material::new([120, 120, 120], Texture::Paint);

/// A 6 m × 5 m room: floor, 10 cm outer walls, an inner wall with a 1 m doorway, a table and a
/// thin pole.
fn room() -> Scene {
    let meta = SceneMeta { name: "motion".into(), seed: None, generator: "test".into() };
    let mut b = SceneBuilder::new(meta, [6.0, 5.0, 2.5], 0.05).unwrap();
    let floor = b.add_object(Category::Floor, None);
    b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.05), Point3::new(6.0, 5.0, 0.0));
    let wall = b.add_object(Category::Wall, None);
    for (min, max) in [
        ((0.0, 0.0), (6.0, 0.1)),
        ((0.0, 4.9), (6.0, 5.0)),
        ((0.0, 0.0), (0.1, 5.0)),
        ((5.9, 0.0), (6.0, 5.0)),
        ((3.0, 0.0), (3.1, 2.0)),
        ((3.0, 3.0), (3.1, 5.0)),
    ] {
        b.fill_box(wall, M, Point3::new(min.0, min.1, 0.0), Point3::new(max.0, max.1, 2.5));
    }
    let table = b.add_object(Category::Table, None);
    b.fill_box(table, M, Point3::new(1.0, 3.5, 0.7), Point3::new(2.0, 4.3, 0.75));
    b.fill_box(table, M, Point3::new(1.0, 3.5, 0.0), Point3::new(1.05, 3.55, 0.7));
    let pole = b.add_object(Category::Lamp, None);
    b.fill_box(pole, M, Point3::new(4.5, 1.0, 0.0), Point3::new(4.55, 1.05, 1.6));
    b.finish()
}

fn assert_free(scene: &Scene, pose: &AgentPose, context: &str) {
    let p = pose.position;
    // The body (shrunk by 0.1 mm for float noise) must not overlap any voxel in its height band.
    let hit = scene.first_instance_in_cylinder(p.x, p.y, 0.18 - 1e-4, 0.051, 0.879);
    assert_eq!(hit, None, "{context}: body at ({:.4}, {:.4}) overlaps {hit:?}", p.x, p.y);
    assert!(scene.grid().bounds().contains_xy(&p), "{context}: left the scene");
    assert_eq!(p.z, 0.0, "{context}: left the floor");
}

#[test]
fn free_motion_is_exact() {
    let scene = room();
    let model = MotionModel::new(&scene, BodyConfig::default()).unwrap();
    let start = AgentPose::new(Point3::new(1.0, 1.0, 0.0), 0.0).unwrap();
    // Turn left 90° and walk 1.5 m along +Y: nothing in the way.
    let out = model.execute(&start, &PolarAction::new(1.5, std::f64::consts::FRAC_PI_2).unwrap());
    assert!((out.pose.position - Point3::new(1.0, 2.5, 0.0)).norm() < 1e-4, "{:?}", out.pose);
    assert!((out.pose.yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert_eq!(out.collisions, 0);
    assert!((out.displacement.norm() - 1.5).abs() < 1e-4);
}

#[test]
fn a_wall_stops_the_body_at_radius_plus_skin() {
    let scene = room();
    let model = MotionModel::new(&scene, BodyConfig::default()).unwrap();
    // Walk toward the outer wall at y = 0.1 from y = 1.0 (heading −Y).
    let start = AgentPose::new(Point3::new(1.5, 1.0, 0.0), -std::f64::consts::FRAC_PI_2).unwrap();
    let out = model.execute(&start, &PolarAction::new(2.0, 0.0).unwrap());
    // The wall face is at y = 0.1; the body stops 0.18 + 0.01 from it.
    assert!((out.pose.position.y - 0.29).abs() < 0.005, "{:?}", out.pose.position);
    assert!(out.collisions > 0);
    assert!(out.displacement.norm() < 0.72);
}

#[test]
fn sliding_follows_the_wall_and_can_be_switched_off() {
    let scene = room();
    let start = AgentPose::new(Point3::new(1.5, 0.5, 0.0), 0.0).unwrap();
    // 30° into the wall at y = 0.1 (heading −30°), 2 m.
    let action = PolarAction::new(2.0, -std::f64::consts::FRAC_PI_6).unwrap();
    let slide = MotionModel::new(&scene, BodyConfig::default()).unwrap().execute(&start, &action);
    let stop = MotionModel::new(&scene, BodyConfig { allow_slide: false, ..BodyConfig::default() })
        .unwrap()
        .execute(&start, &action);
    assert!(slide.pose.position.x > stop.pose.position.x + 0.5, "{slide:?} vs {stop:?}");
    assert!((slide.pose.position.y - 0.29).abs() < 0.01, "{:?}", slide.pose.position);
    assert!(stop.displacement.norm() < slide.displacement.norm());
}

#[test]
fn the_body_never_ends_up_inside_geometry() {
    let scene = room();
    let grid = NavGrid::from_scene(&scene, &NavGridConfig::default()).unwrap();
    let model = MotionModel::new(&scene, BodyConfig::default()).unwrap();
    // Deterministic random actions, from the workspace's one seeded generator.
    let mut rng = rememnav_geometry::SplitMix64::new(7);
    let mut next = move || rng.unit();
    let mut pose = AgentPose::new(Point3::new(1.0, 1.0, 0.0), 0.0).unwrap();
    let mut collisions = 0;
    for step in 0..3000 {
        let action =
            PolarAction::new(2.0 * next(), (next() - 0.5) * 2.0 * std::f64::consts::PI).unwrap();
        let out = model.execute(&pose, &action);
        collisions += out.collisions;
        assert_free(&scene, &out.pose, &format!("step {step}"));
        assert!(out.displacement.norm() <= action.r_m + 1e-4);
        pose = out.pose;
        // The body also stays on the navigation grid's free space (within a cell of slack).
        assert!(
            grid.nearest_navigable(pose.position.x, pose.position.y, 0.05).is_some(),
            "step {step}"
        );
    }
    assert!(collisions > 100, "the walk should bump into things ({collisions})");
    // Deterministic: the same start and actions give the same pose, bit for bit.
    let a = model.execute(&pose, &PolarAction::new(1.3, 0.7).unwrap());
    let b = model.execute(&pose, &PolarAction::new(1.3, 0.7).unwrap());
    assert_eq!(a, b);
}

#[test]
fn is_free_matches_the_geometry() {
    let scene = room();
    let model = MotionModel::new(&scene, BodyConfig::default()).unwrap();
    assert!(model.is_free(1.5, 1.5));
    assert!(!model.is_free(3.05, 1.0), "inside the inner wall");
    assert!(!model.is_free(1.5, 3.9), "under the table top");
    assert!(model.is_free(3.05, 2.5), "in the doorway");
    assert!(!model.is_free(4.6, 1.0), "against the pole");
}

#[test]
fn voxel_collider_is_also_exact_and_agrees_without_contact() {
    let scene = room();
    let cuboids = MotionModel::new(&scene, BodyConfig::default()).unwrap();
    let voxels =
        MotionModel::with_collider(&scene, BodyConfig::default(), ColliderKind::Voxels).unwrap();
    let mut state = 0x1234_5678_9abc_def1u64;
    let mut next = move || {
        state =
            state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut pa, mut pb) = (
        AgentPose::new(Point3::new(1.0, 1.0, 0.0), 0.0).unwrap(),
        AgentPose::new(Point3::new(1.0, 1.0, 0.0), 0.0).unwrap(),
    );
    let mut free_moves = 0;
    for step in 0..300 {
        let action = PolarAction::new(1.7 * next(), (next() - 0.5) * 6.2).unwrap();
        // From the same pose, a move without contact ends at the same point with either collider.
        let a = cuboids.execute(&pa, &action);
        let b = voxels.execute(&pa, &action);
        if a.collisions == 0 && b.collisions == 0 {
            free_moves += 1;
            assert!((a.pose.position - b.pose.position).norm() < 1e-5, "step {step}");
        }
        // Each collider on its own walk never leaves the body inside geometry. (Sliding along a
        // wall differs: the voxel shape's per-voxel contact normals make it rougher.)
        pb = voxels.execute(&pb, &action).pose;
        assert_free(&scene, &pb, &format!("voxels, step {step}"));
        pa = a.pose;
    }
    assert!(free_moves > 50, "{free_moves}");
}
