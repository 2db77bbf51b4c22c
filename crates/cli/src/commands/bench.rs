//! `rememnav bench …`: hot-path measurements that print their figures.

use std::fmt::Write as _;
use std::io::Write as _;
use std::sync::Arc;

use anyhow::Context;

use rememnav_sim::render_bench::{RenderBenchOptions, free_floor_poses, run_render_benchmark};

use crate::sources::SceneSource;
use rememnav_geometry::PolarAction;
use rememnav_sim::{
    BodyConfig, ColliderKind, DistanceField, HouseConfig, MotionModel, NavGrid, NavGridConfig,
    builtin, generate_house, load_scene,
};

use crate::cli::{BenchNavigationArgs, BenchRenderArgs};

pub(crate) fn render(args: &BenchRenderArgs) -> anyhow::Result<()> {
    let scene = match &args.scene {
        Some(path) => load_scene(path)?,
        None => generate_house(&HouseConfig {
            seed: args.seed,
            rooms: Some(args.rooms),
            ..HouseConfig::default()
        })?,
    };
    let scene = Arc::new(scene);
    let poses = free_floor_poses(&scene, args.poses.max(1), 3);
    anyhow::ensure!(!poses.is_empty(), "the scene has no free floor to place a camera on");
    tracing::info!("rendering panoramas from {} poses in {}", poses.len(), scene.meta().name);
    let report = run_render_benchmark(scene, &poses, &RenderBenchOptions::default());
    writeln!(std::io::stdout().lock(), "{report}").context("writing to stdout")?;
    Ok(())
}

/// Median and 90th percentile of `samples` (seconds), in milliseconds.
fn median_p90_ms(samples: &mut [f64]) -> (f64, f64) {
    samples.sort_by(f64::total_cmp);
    let at = |q: f64| rememnav_geometry::percentile_sorted(samples, q) * 1e3;
    (at(0.5), at(0.9))
}

fn time_it(n: usize, mut f: impl FnMut(usize)) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = std::time::Instant::now();
            f(i);
            t.elapsed().as_secs_f64()
        })
        .collect()
}

pub(crate) fn navigation(args: &BenchNavigationArgs) -> anyhow::Result<()> {
    let scene = generate_house(&HouseConfig {
        seed: args.seed,
        rooms: Some(args.rooms),
        ..HouseConfig::default()
    })?;
    let b = scene.grid().bounds();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "house {}: {:.1} m × {:.1} m, {} objects",
        scene.meta().name,
        b.max.x - b.min.x,
        b.max.y - b.min.y,
        scene.objects().len()
    );
    let poses = free_floor_poses(&scene, 200, 5);
    anyhow::ensure!(!poses.is_empty(), "the house has no free floor");
    for kind in [ColliderKind::Cuboids, ColliderKind::Voxels] {
        let motion = MotionModel::with_collider(&scene, BodyConfig::default(), kind)?;
        let mut s = time_it(poses.len() * 5, |i| {
            let action = PolarAction { r_m: 1.7, theta_rad: (i as f64) * 0.37 };
            std::hint::black_box(motion.execute(&poses[i % poses.len()], &action));
        });
        let (median, p90) = median_p90_ms(&mut s);
        let _ = writeln!(
            out,
            "polar_step_ms (1.7 m, {kind:?} collider, {} parts) median {median:.3} p90 {p90:.3}",
            motion.collider_parts()
        );
    }
    let grid = NavGrid::from_scene(&scene, &NavGridConfig::default())?;
    let mut s = time_it(20, |i| {
        let p = poses[i % poses.len()].position;
        std::hint::black_box(DistanceField::compute(&grid, &[(p.x, p.y)]));
    });
    let (median, _) = median_p90_ms(&mut s);
    let _ = writeln!(
        out,
        "geodesic_field_ms (this house, {}×{} cells) median {median:.2}",
        grid.width(),
        grid.height()
    );
    let open = NavGrid::from_mask([0.0, 0.0], 0.05, 400, 400, vec![true; 400 * 400])?;
    let mut s = time_it(10, |_| {
        std::hint::black_box(DistanceField::compute(&open, &[(3.1, 4.2)]));
    });
    let (median, _) = median_p90_ms(&mut s);
    let _ = writeln!(
        out,
        "geodesic_field_ms (20 m × 20 m, 400×400 cells, all navigable) median {median:.2}"
    );
    if !args.skip_episodes {
        let sources: Vec<_> =
            builtin::SCENE_SEEDS.iter().map(|&s| SceneSource::Builtin(s)).collect();
        let t = std::time::Instant::now();
        let scenes = super::episodes::generate_for(&sources, &builtin::episode_config())?;
        let n: usize = scenes.iter().map(|s| s.episodes.len()).sum();
        let _ = writeln!(
            out,
            "builtin_episodes_s ({n} episodes over {} houses, generation included) {:.2}",
            sources.len(),
            t.elapsed().as_secs_f64()
        );
    }
    std::io::stdout().lock().write_all(out.as_bytes()).context("writing to stdout")?;
    Ok(())
}
