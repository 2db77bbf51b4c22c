//! Renders what an agent would see of one object of a generated house: a quick flat-shaded
//! voxel ray cast (no textures), for checking by eye that furniture is recognisable.
//!
//! ```text
//! cargo run --release -p rememnav-sim --example house_view -- SEED ROOMS CATEGORY [OUT.png] [NTH]
//! ```
//!
//! The camera stands at a navigable spot 1.5–2.5 m from the `NTH` object (default 0) of
//! `CATEGORY` that can see it, 0.88 m high, looks at it, 640×480 with a 79° horizontal field of
//! view.

use rememnav_sim::{
    Category, HouseConfig, NavGrid, NavGridConfig, Scene, ViewPointConfig, generate_house,
    view_points,
};

const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = args.first().ok_or("usage: SEED ROOMS CATEGORY [OUT.png] [NTH]")?.parse()?;
    let rooms: u32 = args.get(1).ok_or("missing ROOMS")?.parse()?;
    let category: Category = args.get(2).ok_or("missing CATEGORY")?.parse()?;
    let out = args.get(3).map_or("target/house-view.png", String::as_str);
    let nth: usize = args.get(4).map_or(Ok(0), |a| a.parse())?;
    let scene =
        generate_house(&HouseConfig { seed, rooms: Some(rooms), ..HouseConfig::default() })?;
    let object = scene.objects_of(category).nth(nth).ok_or("no such object")?;
    let grid = NavGrid::from_scene(&scene, &NavGridConfig::default())?;
    let config = ViewPointConfig { max_distance_m: 2.5, ..ViewPointConfig::default() };
    let c = object.aabb.center();
    let points = view_points(&scene, &grid, object, &config);
    let distance = |p: &(f64, f64)| (p.0 - c.x).hypot(p.1 - c.y);
    let best = points
        .iter()
        .min_by(|a, b| (distance(a) - 2.0).abs().total_cmp(&(distance(b) - 2.0).abs()))
        .ok_or("no view point")?;
    let eye = [best.0, best.1, 0.88];
    let target = [c.x, c.y, c.z];
    let pixels = render(&scene, eye, target);
    image::RgbImage::from_raw(WIDTH, HEIGHT, pixels).ok_or("size")?.save(out)?;
    eprintln!("{} {:?} seen from ({:.2}, {:.2}) -> {out}", category, object.id, eye[0], eye[1]);
    Ok(())
}

fn render(scene: &Scene, eye: [f64; 3], target: [f64; 3]) -> Vec<u8> {
    let d = [target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]];
    let yaw = d[1].atan2(d[0]);
    let pitch = d[2].atan2(d[0].hypot(d[1])).clamp(-0.6, 0.3);
    let fwd = [yaw.cos() * pitch.cos(), yaw.sin() * pitch.cos(), pitch.sin()];
    let right = [yaw.sin(), -yaw.cos(), 0.0];
    let up = [
        right[1] * fwd[2] - right[2] * fwd[1],
        right[2] * fwd[0] - right[0] * fwd[2],
        right[0] * fwd[1] - right[1] * fwd[0],
    ];
    let f = (f64::from(WIDTH) / 2.0) / (79f64.to_radians() / 2.0).tan();
    let mut out = Vec::with_capacity((WIDTH * HEIGHT * 3) as usize);
    for row in 0..HEIGHT {
        for col in 0..WIDTH {
            let x = (f64::from(col) + 0.5 - f64::from(WIDTH) / 2.0) / f;
            let y = (f64::from(row) + 0.5 - f64::from(HEIGHT) / 2.0) / f;
            let dir: [f64; 3] = std::array::from_fn(|a| fwd[a] + x * right[a] - y * up[a]);
            out.extend_from_slice(&cast(scene, eye, dir));
        }
    }
    out
}

/// Amanatides–Woo voxel traversal; flat shading by the face that was entered.
fn cast(scene: &Scene, eye: [f64; 3], dir: [f64; 3]) -> [u8; 3] {
    let grid = scene.grid();
    let s = grid.voxel_size_m();
    let o = grid.origin();
    let origin = [o.x, o.y, o.z];
    let start: [f64; 3] = std::array::from_fn(|a| (eye[a] - origin[a]) / s);
    let mut cell = start.map(|v| v.floor() as i64);
    let mut step = [0i64; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for a in 0..3 {
        if dir[a] > 0.0 {
            step[a] = 1;
            t_max[a] = ((cell[a] + 1) as f64 - start[a]) / dir[a];
            t_delta[a] = 1.0 / dir[a];
        } else if dir[a] < 0.0 {
            step[a] = -1;
            t_max[a] = (start[a] - cell[a] as f64) / -dir[a];
            t_delta[a] = -1.0 / dir[a];
        }
    }
    for _ in 0..2000 {
        let a = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
            0
        } else if t_max[1] <= t_max[2] {
            1
        } else {
            2
        };
        cell[a] += step[a];
        let t = t_max[a] * s;
        t_max[a] += t_delta[a];
        if let Some(surface) = scene.surface_at(cell[0], cell[1], cell[2]) {
            let shade = match (a, step[a]) {
                (2, -1) => 1.0,
                (2, _) => 0.55,
                (0, _) => 0.8,
                _ => 0.9,
            };
            let fog = (1.0 - t / 12.0).clamp(0.6, 1.0);
            return surface.material.color.map(|c| (f64::from(c) * shade * fog) as u8);
        }
        if t > 15.0 {
            break;
        }
    }
    [20, 20, 30]
}
