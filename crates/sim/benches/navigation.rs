//! Navigation hot paths (issue targets on the 2-core machine):
//! one polar action step of 1.7 m (≤ 2 ms), one geodesic distance field of a 20 m × 20 m house
//! (≤ 50 ms), view points + fields of a house, and the episodes of one built-in house.
//!
//! `cargo bench -p rememnav-sim --bench navigation`. The whole built-in set (1,000 episodes) is
//! timed by `rememnav bench episodes`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rememnav_geometry::{AgentPose, PolarAction};
use rememnav_sim::render_bench::free_floor_poses;
use rememnav_sim::{
    BodyConfig, ColliderKind, DistanceField, HouseConfig, MotionModel, NavGrid, NavGridConfig,
    builtin, generate_house,
};

fn bench(c: &mut Criterion) {
    // The largest built-in-like house: 10 rooms.
    let scene = generate_house(&HouseConfig { seed: 7, rooms: Some(10), ..HouseConfig::default() })
        .expect("house");
    let b = scene.grid().bounds();
    eprintln!(
        "house: {:.1} m × {:.1} m, {} objects",
        b.max.x - b.min.x,
        b.max.y - b.min.y,
        scene.objects().len()
    );
    let motion = MotionModel::new(&scene, BodyConfig::default()).expect("motion model");
    eprintln!("static collider: {} cuboids", motion.collider_parts());
    let poses = free_floor_poses(&scene, 64, 3);
    let mut group = c.benchmark_group("navigation");
    let mut i = 0usize;
    group.bench_function("polar_step_1.7m", |bench| {
        bench.iter(|| {
            i = (i + 1) % poses.len();
            let pose: &AgentPose = &poses[i];
            let action = PolarAction { r_m: 1.7, theta_rad: (i as f64) * 0.37 };
            black_box(motion.execute(black_box(pose), &action))
        });
    });
    let voxel_motion =
        MotionModel::with_collider(&scene, BodyConfig::default(), ColliderKind::Voxels)
            .expect("motion model");
    group.bench_function("polar_step_1.7m_voxels", |bench| {
        bench.iter(|| {
            i = (i + 1) % poses.len();
            let action = PolarAction { r_m: 1.7, theta_rad: (i as f64) * 0.37 };
            black_box(voxel_motion.execute(black_box(&poses[i]), &action))
        });
    });
    let grid = NavGrid::from_scene(&scene, &NavGridConfig::default()).expect("grid");
    eprintln!(
        "nav grid: {}×{} cells, {} navigable",
        grid.width(),
        grid.height(),
        grid.navigable_count()
    );
    group.bench_function("nav_grid", |bench| {
        bench.iter(|| black_box(NavGrid::from_scene(black_box(&scene), &NavGridConfig::default())));
    });
    let src = poses[0].position;
    group.bench_function("geodesic_field", |bench| {
        bench.iter(|| black_box(DistanceField::compute(black_box(&grid), &[(src.x, src.y)])));
    });
    // The reference size: a 20 m × 20 m floor at 5 cm, every cell navigable (worst case).
    let open = NavGrid::from_mask([0.0, 0.0], 0.05, 400, 400, vec![true; 400 * 400]).expect("grid");
    group.bench_function("geodesic_field_20x20m_open", |bench| {
        bench.iter(|| black_box(DistanceField::compute(black_box(&open), &[(3.1, 4.2)])));
    });
    group.sample_size(10);
    let seed = builtin::SCENE_SEEDS[0];
    let house = builtin::scene(seed).expect("built-in house");
    group.bench_function("episodes_of_one_builtin_house", |bench| {
        bench.iter(|| black_box(builtin::episodes_of(seed, black_box(&house))));
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
