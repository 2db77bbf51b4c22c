//! Renderer throughput: panoramas (6 × 640×480, RGB + depth + semantics) on the synthetic house,
//! against a parry ray cast of the same pixel-centre rays.
//!
//! `cargo bench -p rememnav-sim --bench render`. Prints `panorama_ms` (median) with every core
//! and with one thread, megapixels per second, and parry `Voxels`/`TriMesh` Mrays/s with the
//! ratio. Targets on the 2-core project machine: panorama ≤ 25 ms (≥ 70 Mpx/s) and ≥ 10× a parry
//! `TriMesh` ray cast.
//!
//! `REMEMNAV_BENCH_QUICK=1` skips the criterion pass (the report alone).

use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use rememnav_geometry::{CameraIntrinsics, CameraMount};
use rememnav_sim::render_bench::{
    RenderBenchOptions, free_floor_poses, run_render_benchmark, synthetic_house,
};
use rememnav_sim::{RenderSettings, Renderer};

fn bench(c: &mut Criterion) {
    let scene = Arc::new(synthetic_house(7));
    let poses = free_floor_poses(&scene, 20, 1);
    let report = run_render_benchmark(Arc::clone(&scene), &poses, &RenderBenchOptions::default());
    eprintln!("\n{report}");
    if std::env::var_os("REMEMNAV_BENCH_QUICK").is_some() {
        return;
    }
    let renderer = Renderer::new(Arc::clone(&scene), RenderSettings::default());
    let mount = CameraMount::default();
    let k = CameraIntrinsics::default();
    let mut i = 0;
    c.bench_function("panorama_6x640x480", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            black_box(renderer.render_panorama(&poses[i], &mount, k))
        });
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
