//! Generates houses, writes their top-down maps as PNG files and prints timings and object counts.
//!
//! ```text
//! cargo run --release -p rememnav-sim --example house_gallery -- [OUT_DIR] [FIRST_SEED] [COUNT] [ROOMS]
//! ```
//!
//! `ROOMS` is a room count in 3..=10 or `any` (the seed chooses); the defaults are
//! `target/house-gallery 0 8 any`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use rememnav_sim::{Category, HouseConfig, generate_house, top_down_image};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.first().map_or("target/house-gallery", String::as_str));
    let first: u64 = args.get(1).map_or(Ok(0), |a| a.parse())?;
    let count: u64 = args.get(2).map_or(Ok(8), |a| a.parse())?;
    let rooms: Option<u32> = match args.get(3).map(String::as_str) {
        None | Some("any") => None,
        Some(n) => Some(n.parse()?),
    };
    std::fs::create_dir_all(&out)?;
    let mut totals: BTreeMap<Category, (u64, u64)> = BTreeMap::new();
    let mut slowest = 0.0f64;
    let mut total_s = 0.0;
    for seed in first..first + count {
        let start = Instant::now();
        let scene = generate_house(&HouseConfig { seed, rooms, ..HouseConfig::default() })?;
        let secs = start.elapsed().as_secs_f64();
        slowest = slowest.max(secs);
        total_s += secs;
        let mut counts: BTreeMap<Category, u64> = BTreeMap::new();
        for o in scene.objects() {
            *counts.entry(o.category).or_default() += 1;
        }
        for (&c, &n) in &counts {
            let t = totals.entry(c).or_default();
            t.0 += n;
            t.1 += 1;
        }
        let ppm: f64 = std::env::var("PPM").ok().and_then(|v| v.parse().ok()).unwrap_or(20.0);
        let img = top_down_image(&scene, ppm);
        let png = image::RgbImage::from_raw(img.width(), img.height(), img.as_slice().concat())
            .ok_or("image size mismatch")?;
        let path = out.join(format!("{}.png", scene.meta().name));
        png.save(&path)?;
        let [nx, ny, nz] = scene.grid().dims();
        eprintln!(
            "{}: {} rooms, {} objects, grid {nx}×{ny}×{nz}, {:.1} ms -> {}",
            scene.meta().name,
            scene.rooms().len(),
            scene.objects().len(),
            secs * 1e3,
            path.display()
        );
    }
    eprintln!(
        "generation: mean {:.1} ms, slowest {:.1} ms over {count} houses",
        total_s / count.max(1) as f64 * 1e3,
        slowest * 1e3
    );
    eprintln!("{:<18} {:>8} {:>14}", "category", "objects", "houses with");
    for (c, (n, houses)) in totals {
        eprintln!("{:<18} {n:>8} {houses:>10}/{count}", c.as_str());
    }
    Ok(())
}
