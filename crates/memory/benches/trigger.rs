//! Trigger + retrieval (paper Eq. 4–6) on a 640×480 mask, at K = 10 and K = 10,000.
//!
//! `cargo bench -p rememnav-memory --bench trigger`. Targets on the 2-core project machine:
//! ≤ 5 µs at K = 10 and ≤ 2 ms at K = 10,000 (the paper reports 0.6 ms at K = 10).
//!
//! The memory holds nodes scattered around the agent (half of them in front of the selected view,
//! many inside its floor mask), and each iteration does what one decision step does: build the
//! query for the selected view (camera pose) and retrieve the furthest hit over all of M(t−1).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rememnav_geometry::{AgentPose, CameraIntrinsics, CameraMount, ImageMask, Point3, ViewLabel};
use rememnav_memory::{EpisodicMemory, MemoryNode, Trigger, TriggerQuery};

/// A deterministic scatter of `k` nodes within 8 m of the origin (a fixed LCG, no RNG crate).
fn memory_with(k: usize) -> EpisodicMemory {
    let mut memory = EpisodicMemory::new(k).expect("k > 0");
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        state =
            state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for step in 0..k {
        let radius = 0.5 + 7.5 * next();
        let angle = std::f64::consts::TAU * next();
        let node = MemoryNode {
            position: Point3::new(radius * angle.cos(), radius * angle.sin(), 0.0),
            description: format!("a room seen at step {step}"),
            step: step as u32,
        };
        memory.push(node).expect("finite position");
    }
    memory
}

fn bench(c: &mut Criterion) {
    let intrinsics = CameraIntrinsics::default();
    let mount = CameraMount::default();
    // A typical floor mask: the lower 55% of the image is navigable.
    let mask = ImageMask::from_fn(640, 480, |_, row| row >= 216).expect("valid size");
    let pose = AgentPose::new(Point3::origin(), 0.4).expect("finite pose");
    let trigger = Trigger::default();
    let mut group = c.benchmark_group("trigger_retrieve");
    for k in [10usize, 10_000] {
        let memory = memory_with(k);
        let query = TriggerQuery::new(pose, &mount, intrinsics, ViewLabel::Deg30, &mask)
            .expect("mask matches");
        let hits = trigger.hits(memory.iter(), &query).len();
        eprintln!("K = {k}: {hits} of {} nodes trigger", memory.len());
        group.bench_function(format!("K={k}"), |b| {
            b.iter(|| {
                let query = TriggerQuery::new(
                    black_box(pose),
                    &mount,
                    intrinsics,
                    ViewLabel::Deg30,
                    black_box(&mask),
                )
                .expect("mask matches");
                black_box(trigger.retrieve(black_box(&memory).iter(), &query))
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
