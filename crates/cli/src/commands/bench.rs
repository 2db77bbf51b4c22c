//! `rememnav bench …`: hot-path measurements that print their figures.

use std::io::Write as _;
use std::sync::Arc;

use anyhow::Context;

use rememnav_sim::render_bench::{RenderBenchOptions, free_floor_poses, run_render_benchmark};
use rememnav_sim::{HouseConfig, generate_house, load_scene};

use crate::cli::BenchRenderArgs;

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
