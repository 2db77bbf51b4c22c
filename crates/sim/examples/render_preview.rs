//! Renders the synthetic house from a few poses and writes PNGs (RGB, depth, semantics).
//!
//! `cargo run --release -p rememnav-sim --example render_preview -- <out dir>`

use std::sync::Arc;

use rememnav_geometry::{CameraIntrinsics, CameraMount};
use rememnav_sim::render_bench::{free_floor_poses, synthetic_house};
use rememnav_sim::{RenderSettings, Renderer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "target/render-preview".into());
    std::fs::create_dir_all(&out)?;
    let scene = Arc::new(synthetic_house(7));
    let renderer = Renderer::new(Arc::clone(&scene), RenderSettings::default());
    let poses = free_floor_poses(&scene, 4, 3);
    let k = CameraIntrinsics::default();
    for (p, pose) in poses.iter().enumerate() {
        let views = renderer.render_panorama(pose, &CameraMount::default(), k);
        let (w, h) = (k.width(), k.height());
        let mut rgb = image::RgbImage::new(w * 3, h * 2);
        let mut depth = image::GrayImage::new(w * 3, h * 2);
        let mut sem = image::RgbImage::new(w * 3, h * 2);
        for (i, v) in views.iter().enumerate() {
            let (ox, oy) = ((i as u32 % 3) * w, (i as u32 / 3) * h);
            for y in 0..h {
                for x in 0..w {
                    let c = v.rgb.get(x, y).copied().unwrap_or_default();
                    rgb.put_pixel(ox + x, oy + y, image::Rgb(c));
                    let d = v.depth.get(x, y).copied().unwrap_or_default();
                    depth.put_pixel(
                        ox + x,
                        oy + y,
                        image::Luma([(d / 10.0 * 255.0).min(255.0) as u8]),
                    );
                    let s = v.semantic.get(x, y).copied().unwrap_or_default();
                    let hsh = s.wrapping_mul(2_654_435_761);
                    sem.put_pixel(
                        ox + x,
                        oy + y,
                        image::Rgb([(hsh >> 24) as u8, (hsh >> 16) as u8, (hsh >> 8) as u8]),
                    );
                }
            }
        }
        rgb.save(format!("{out}/pose{p}_rgb.png"))?;
        depth.save(format!("{out}/pose{p}_depth.png"))?;
        sem.save(format!("{out}/pose{p}_sem.png"))?;
        eprintln!("pose {p}: {pose:?}");
    }
    Ok(())
}
