//! The trigger (Eq. 5) and retrieval (Eq. 6) on hand-computed scenes.
//!
//! Unless a test says otherwise: the agent stands at the origin with heading ψ = 30°, so the
//! selected view 30 looks along world +X (yaw ψ − α = 0). Camera: 640×480, 79° HFOV
//! (f = 388.19104 px), 0.88 m high, tilted −0.25 rad.

#![allow(clippy::unwrap_used, reason = "test helpers: a failed unwrap is a failed test")]

use approx::assert_relative_eq;
use proptest::prelude::*;
use rememnav_geometry::{
    AgentPose, CameraIntrinsics, CameraMount, ImageMask, Point3, ViewLabel, wrap_angle,
};
use rememnav_memory::{EpisodicMemory, MemoryError, MemoryNode, Trigger, TriggerQuery};

fn node(x: f64, y: f64, step: u32) -> MemoryNode {
    MemoryNode { position: Point3::new(x, y, 0.0), description: format!("node {step}"), step }
}

fn memory(nodes: impl IntoIterator<Item = MemoryNode>) -> EpisodicMemory {
    let mut m = EpisodicMemory::default();
    for n in nodes {
        m.push(n).unwrap();
    }
    m
}

fn pose() -> AgentPose {
    AgentPose::new(Point3::origin(), 30f64.to_radians()).unwrap()
}

fn all_navigable() -> ImageMask {
    ImageMask::for_camera(&CameraIntrinsics::default(), true)
}

fn query(pose: AgentPose, mask: &ImageMask) -> TriggerQuery<'_> {
    TriggerQuery::new(
        pose,
        &CameraMount::default(),
        CameraIntrinsics::default(),
        ViewLabel::Deg30,
        mask,
    )
    .unwrap()
}

#[test]
fn node_three_metres_ahead_on_navigable_floor_is_a_hit() {
    // p = (3, 0, 0). Optical frame: z = 3 cos 0.25 + 0.88 sin 0.25 = 3.124453,
    // y = −3 sin 0.25 + 0.88 cos 0.25 = 0.110431, so (u, v) = (320, 240 + f·y/z) = (320, 253.7203).
    let mask = all_navigable();
    let m = memory([node(3.0, 0.0, 0)]);
    let hits = Trigger::default().hits(m.iter(), &query(pose(), &mask));
    assert_eq!(hits.len(), 1);
    let hit = hits[0];
    assert_eq!((hit.index, hit.step), (0, 0));
    assert_relative_eq!(hit.pixel.u, 320.0, epsilon = 1e-9);
    assert_relative_eq!(hit.pixel.v, 253.720_3, epsilon = 1e-3);
    assert_relative_eq!(hit.depth_m, 3.124_453, epsilon = 1e-6);
    assert_relative_eq!(hit.delta_theta_rad, 0.0, epsilon = 1e-12);
    assert_relative_eq!(hit.distance_m, 3.0, epsilon = 1e-12);
}

#[test]
fn same_node_with_the_mask_false_at_its_pixel_is_not_a_hit() {
    // The node lands in pixel (320, 253); clear just that pixel.
    let mut mask = all_navigable();
    mask.set(320, 253, false);
    let m = memory([node(3.0, 0.0, 0)]);
    assert!(Trigger::default().hits(m.iter(), &query(pose(), &mask)).is_empty());
    // Clearing a neighbouring pixel instead keeps the hit.
    let mut mask = all_navigable();
    mask.set(320, 254, false);
    assert_eq!(Trigger::default().hits(m.iter(), &query(pose(), &mask)).len(), 1);
}

#[test]
fn node_behind_the_camera_is_not_a_hit() {
    // (−3, 0, 0) is straight behind view 30's camera: λ = −3 cos 0.25 + 0.88 sin 0.25 < 0.
    let mask = all_navigable();
    let m = memory([node(-3.0, 0.0, 0)]);
    assert!(Trigger::default().hits(m.iter(), &query(pose(), &mask)).is_empty());
}

#[test]
fn node_inside_a_wide_image_but_45_degrees_off_is_not_a_hit() {
    // With a 110° camera (f = 320 / tan 55° = 224.07 px), the floor point (2, −2, 0), 45° right of
    // the heading, is in front (z = 2.155540) and inside the image:
    //   u = 320 + 224.07 · 2 / 2.155540 = 527.90,  v = 240 + 224.07 · 0.357835 / 2.155540 = 277.20.
    // |Δθ| = 45° ≥ τθ = 40°, so it does not trigger; at 35° it does.
    let wide = CameraIntrinsics::new(640, 480, 110f64.to_radians()).unwrap();
    let mask = ImageMask::for_camera(&wide, true);
    let q =
        TriggerQuery::new(pose(), &CameraMount::default(), wide, ViewLabel::Deg30, &mask).unwrap();
    let camera = q.camera();
    let p = camera.project(&Point3::new(2.0, -2.0, 0.0)).unwrap();
    assert_relative_eq!(p.pixel.u, 527.90, epsilon = 0.01);
    assert_relative_eq!(p.pixel.v, 277.20, epsilon = 0.01);
    assert!(p.pixel_index(&wide).is_some(), "inside the image");
    let m = memory([node(2.0, -2.0, 0)]);
    assert!(Trigger::default().hits(m.iter(), &q).is_empty());

    let a = 35f64.to_radians();
    let m = memory([node(3.0 * a.cos(), -3.0 * a.sin(), 0)]);
    let hits = Trigger::default().hits(m.iter(), &q);
    assert_eq!(hits.len(), 1);
    assert_relative_eq!(hits[0].delta_theta_rad, -a, epsilon = 1e-12);
}

#[test]
fn several_hits_retrieve_the_furthest() {
    let mask = all_navigable();
    let m = memory([node(2.0, 0.0, 0), node(6.0, 0.5, 1), node(4.0, -0.5, 2), node(-5.0, 0.0, 3)]);
    let trigger = Trigger::default();
    let q = query(pose(), &mask);
    let hits = trigger.hits(m.iter(), &q);
    assert_eq!(hits.iter().map(|h| h.index).collect::<Vec<_>>(), vec![0, 1, 2]);
    let best = trigger.retrieve(m.iter(), &q).unwrap();
    // ‖(6, 0.5)‖ = 6.0208 > ‖(4, −0.5)‖ = 4.0311 > 2.
    assert_eq!(best.index, 1);
    assert_relative_eq!(best.distance_m, 6.020_797, epsilon = 1e-6);
    assert_eq!(m.get(best.index).unwrap().description, "node 1");
}

#[test]
fn equally_far_hits_retrieve_the_oldest() {
    let mask = all_navigable();
    let m = memory([node(4.0, 0.5, 0), node(4.0, -0.5, 1)]);
    let best = Trigger::default().retrieve(m.iter(), &query(pose(), &mask)).unwrap();
    assert_eq!(best.index, 0);
}

#[test]
fn no_hit_means_no_retrieval() {
    let mask = all_navigable();
    let empty = EpisodicMemory::default();
    assert_eq!(Trigger::default().retrieve(empty.iter(), &query(pose(), &mask)), None);
}

#[test]
fn eviction_order_at_capacity_changes_what_can_be_retrieved() {
    // K = 3: the far node pushed first is evicted after three more pushes.
    let mask = all_navigable();
    let mut m = EpisodicMemory::new(3).unwrap();
    m.push(node(8.0, 0.0, 0)).unwrap();
    m.push(node(2.0, 0.0, 1)).unwrap();
    m.push(node(3.0, 0.0, 2)).unwrap();
    let q = query(pose(), &mask);
    assert_eq!(Trigger::default().retrieve(m.iter(), &q).unwrap().step, 0);
    let evicted = m.push(node(-1.0, 0.0, 3)).unwrap().unwrap();
    assert_eq!(evicted.step, 0);
    let best = Trigger::default().retrieve(m.iter(), &q).unwrap();
    assert_eq!((best.index, best.step), (1, 2), "index is within the current M(t−1)");
}

#[test]
fn the_current_node_never_matches_itself() {
    // Step 5 stores its node at the agent's own position before the trigger is (wrongly) asked.
    // history_before(5) is M(t−1) and excludes it; and even if it were passed, a node under the
    // agent projects below the image (λ = 0.88 sin 0.25 > 0, v = 240 + f·cot 0.25 ≫ 480).
    let mask = all_navigable();
    let mut m = memory([node(3.0, 0.0, 4)]);
    m.push(MemoryNode { position: Point3::origin(), description: "here".into(), step: 5 }).unwrap();
    let q = query(pose(), &mask);
    let hits = Trigger::default().hits(m.history_before(5), &q);
    assert_eq!(hits.iter().map(|h| h.step).collect::<Vec<_>>(), vec![4]);
    let all = Trigger::default().hits(m.iter(), &q);
    assert_eq!(all.iter().map(|h| h.step).collect::<Vec<_>>(), vec![4]);
}

#[test]
fn mismatched_mask_and_bad_threshold_are_errors() {
    let small = ImageMask::filled(320, 240, true).unwrap();
    let err = TriggerQuery::new(
        pose(),
        &CameraMount::default(),
        CameraIntrinsics::default(),
        ViewLabel::Deg30,
        &small,
    )
    .unwrap_err();
    assert!(matches!(err, MemoryError::MaskSize { .. }));
    assert_eq!(err.to_string(), "navigability mask is 320×240 but the camera image is 640×480");
    assert!(Trigger::new(0.0).is_err());
    assert!(Trigger::new(f64::NAN).is_err());
    assert!(Trigger::new(4.0).is_err());
}

proptest! {
    /// Every reported hit satisfies Eq. 5 by recomputation, and retrieve is the max of hits.
    #[test]
    fn hits_satisfy_equation_five(
        x in -5.0..5.0f64, y in -5.0..5.0f64, yaw in -4.0..4.0f64, view in 0..6usize,
        nodes in proptest::collection::vec((-8.0..8.0f64, -8.0..8.0f64), 0..30),
        stripe in 0..480u32,
    ) {
        let pose = AgentPose::new(Point3::new(x, y, 0.0), yaw).unwrap();
        let view = ViewLabel::ALL[view];
        let intrinsics = CameraIntrinsics::default();
        // A mask with the rows below `stripe` navigable.
        let mask = ImageMask::from_fn(640, 480, |_, row| row >= stripe).unwrap();
        let q = TriggerQuery::new(pose, &CameraMount::default(), intrinsics, view, &mask).unwrap();
        let m = memory(nodes.iter().enumerate().map(|(i, &(nx, ny))| node(nx, ny, i as u32)).take(10));
        let trigger = Trigger::default();
        let hits = trigger.hits(m.iter(), &q);
        for hit in &hits {
            let n = m.get(hit.index).unwrap();
            let p = q.camera().project(&n.position).unwrap();
            prop_assert!(p.depth > 0.0);
            let (c, r) = p.pixel_index(&intrinsics).unwrap();
            prop_assert!(mask.get(c, r));
            let bearing = (n.position.y - y).atan2(n.position.x - x);
            prop_assert!(wrap_angle(bearing - view.camera_yaw(pose.yaw_rad)).abs() < trigger.tau_theta_rad);
        }
        // Eq. 6 by brute force: the largest distance among the hits, the lowest index on ties.
        let best = trigger.retrieve(m.iter(), &q);
        match best {
            None => prop_assert!(hits.is_empty()),
            Some(best) => {
                prop_assert!(hits.contains(&best));
                for h in &hits {
                    prop_assert!(h.distance_m <= best.distance_m);
                    if h.distance_m == best.distance_m {
                        prop_assert!(h.index >= best.index);
                    }
                }
            }
        }
    }
}
