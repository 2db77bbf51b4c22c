//! Renders panoramas in a loop, for profilers: `cargo run --release -p rememnav-sim --example
//! render_profile -- [threads] [passes]`. Prints the best pass's mean panorama time.

use std::sync::Arc;

use rememnav_geometry::{CameraIntrinsics, CameraMount};
use rememnav_sim::render_bench::{free_floor_poses, synthetic_house};
use rememnav_sim::{RenderSettings, Renderer};

fn main() {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>().unwrap_or(1));
    let threads = args.next().unwrap_or(1);
    let passes = args.next().unwrap_or(5);
    let scene = Arc::new(synthetic_house(7));
    let renderer =
        Renderer::new(Arc::clone(&scene), RenderSettings { threads, ..RenderSettings::default() });
    let poses = free_floor_poses(&scene, 20, 1);
    let k = CameraIntrinsics::default();
    let mut best = f64::INFINITY;
    for _ in 0..passes {
        let t = std::time::Instant::now();
        for pose in &poses {
            std::hint::black_box(renderer.render_panorama(pose, &CameraMount::default(), k));
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / poses.len() as f64;
        best = best.min(ms);
    }
    eprintln!("{best:.2} ms per panorama ({threads} threads, best of {passes} passes)");
}
