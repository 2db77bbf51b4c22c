//! Top-down maps of a scene, coloured by category: for checking layouts by eye and as the
//! background of trajectory plots.
//!
//! Each pixel shows the highest voxel of its column below 1.4 m (the scene is cut there, like an
//! architectural floor plan): walls dark grey, floors a light tint per room type, doorways as a
//! gap in the wall between two orange jambs, windows light blue, furniture in a colour per category (the six goal categories in strong colours:
//! bed blue, sofa red, chair orange, toilet cyan, tv purple, plant green). Lower surfaces are
//! drawn a little darker, so that a pillow stands out on a bed. Outside the house is white.
//!
//! The image has north (+y) up and east (+x) right: pixel `(column, row)` covers world
//! `x ∈ [x_min + column/ppm, …)`, `y ∈ (y_max − (row+1)/ppm, y_max − row/ppm]`; use
//! [`top_down_pixel`] to draw a world point onto it.

use rememnav_geometry::{Point3, RgbImage};

use crate::category::{Category, RoomType};
use crate::scene::Scene;

/// The map shows the scene cut at this height, like an architectural floor plan: doorways are
/// gaps in the walls, windows show, wall cabinets and pendant lamps do not hide what is below.
const CUT_HEIGHT_M: f64 = 1.4;

/// Scale used when `pixels_per_m` is not a positive finite number.
const FALLBACK_PIXELS_PER_M: f64 = 20.0;
/// Largest scale, keeping a 30 m house under 6000 pixels a side.
const MAX_PIXELS_PER_M: f64 = 200.0;

/// Largest image side (pixels).
const MAX_SIDE_PX: f64 = 16_384.0;

fn scale(scene: &Scene, pixels_per_m: f64) -> f64 {
    let ppm = if pixels_per_m.is_finite() && pixels_per_m > 0.0 {
        pixels_per_m.min(MAX_PIXELS_PER_M)
    } else {
        FALLBACK_PIXELS_PER_M
    };
    let [w, h, _] = scene.grid().bounds().size();
    ppm.min(MAX_SIDE_PX / w.max(h).max(1e-9))
}

/// The map colour of a category (floors use [`floor_color`]).
pub(crate) const fn category_color(c: Category) -> [u8; 3] {
    match c {
        Category::Wall => [52, 52, 58],
        Category::Floor => [232, 228, 220],
        Category::Ceiling => [250, 250, 250],
        Category::Door => [236, 140, 36],
        Category::Window => [120, 186, 236],
        Category::Chair => [244, 150, 24],
        Category::Bed => [36, 86, 204],
        Category::Plant => [28, 150, 40],
        Category::Toilet => [16, 196, 206],
        Category::TvMonitor => [136, 36, 166],
        Category::Sofa => [206, 36, 40],
        Category::Table => [140, 92, 52],
        Category::Picture => [230, 196, 56],
        Category::Cabinet => [160, 128, 96],
        Category::Cushion => [246, 110, 140],
        Category::ChestOfDrawers => [178, 112, 70],
        Category::Sink => [110, 160, 210],
        Category::Stool => [206, 176, 90],
        Category::Towel => [250, 196, 230],
        Category::Shower => [166, 224, 244],
        Category::Bathtub => [186, 222, 248],
        Category::Counter => [112, 112, 116],
        Category::Fireplace => [112, 60, 50],
        Category::Seating => [196, 120, 60],
        Category::Clothes => [255, 140, 206],
        Category::Shelving => [120, 80, 48],
        Category::Nightstand => [166, 136, 104],
        Category::Lamp => [252, 232, 96],
        Category::Refrigerator => [206, 208, 218],
        Category::Desk => [152, 102, 60],
        Category::Stove => [60, 60, 64],
        Category::Rug => [210, 176, 156],
    }
}

/// The map colour of a room type's floor.
pub(crate) const fn floor_color(t: RoomType) -> [u8; 3] {
    match t {
        RoomType::LivingRoom => [238, 228, 202],
        RoomType::Bedroom => [218, 228, 246],
        RoomType::Bathroom => [206, 240, 240],
        RoomType::Kitchen => [246, 230, 212],
        RoomType::DiningRoom => [242, 218, 224],
        RoomType::Office => [224, 242, 212],
        RoomType::Hallway => [226, 226, 226],
    }
}

/// A top-down map of `scene` at `pixels_per_m` pixels per metre (at most 200 and at most
/// 16 384 pixels a side; 20 when it is not a positive number), coloured by category.
///
/// Each pixel shows the highest voxel of its column below 1.4 m (the scene is cut there, like an
/// architectural floor plan): walls dark grey, floors a light tint per room type, doorways as a
/// gap in the wall between two orange jambs, windows light blue, furniture in a colour per
/// category (the six goal categories in strong colours: bed blue, sofa red, chair orange, toilet
/// cyan, tv purple, plant green), lower furniture a little darker. Outside is white.
///
/// North (+y) is up and east (+x) right; [`top_down_pixel`] maps world points onto the image.
pub fn top_down_image(scene: &Scene, pixels_per_m: f64) -> RgbImage {
    let ppm = scale(scene, pixels_per_m);
    let grid = scene.grid();
    let [nx, ny, nz] = grid.dims().map(i64::from);
    let s = grid.voxel_size_m();
    // The colour of every palette entry at every height, then of every column from its highest
    // voxel below the cut.
    let cut = grid.voxel_of(&Point3::new(0.0, 0.0, CUT_HEIGHT_M))[2].clamp(0, nz - 1);
    let colors: Vec<Option<[u8; 3]>> = scene
        .palette()
        .iter()
        .map(|surface| {
            let object = scene.object(surface.instance)?;
            match (object.category, object.room.and_then(|r| scene.room(r))) {
                (Category::Ceiling, _) => None,
                (Category::Floor, Some(room)) => Some(floor_color(room.room_type)),
                (c, _) => Some(category_color(c)),
            }
        })
        .collect();
    let structure: Vec<bool> = scene
        .palette()
        .iter()
        .map(|s| scene.object(s.instance).is_none_or(|o| o.category.is_structure()))
        .collect();
    let cells = grid.cells();
    let layer = (nx * ny) as usize;
    let mut columns = vec![[255u8; 3]; layer];
    for (c, column) in columns.iter_mut().enumerate() {
        for k in (0..=cut).rev() {
            let cell = usize::from(cells[c + layer * k as usize]);
            let Some(&Some(base)) = cell.checked_sub(1).and_then(|p| colors.get(p)) else {
                continue;
            };
            // Darken lower furniture a little (70 % on the floor, 100 % at 2 m).
            let z = grid.origin().z + (k as f64 + 0.5) * s;
            let shade = (0.7 + 0.15 * z).clamp(0.7, 1.0);
            *column = if structure[cell - 1] {
                base
            } else {
                base.map(|v| (f64::from(v) * shade).round() as u8)
            };
            break;
        }
    }
    let bounds = grid.bounds();
    let width = ((bounds.size()[0] * ppm).ceil() as u32).max(1);
    let height = ((bounds.size()[1] * ppm).ceil() as u32).max(1);
    let mut pixels = Vec::with_capacity(width as usize * height as usize);
    for row in 0..height {
        let y = bounds.max.y - (f64::from(row) + 0.5) / ppm;
        let j = ((y - bounds.min.y) / s).floor() as i64;
        for col in 0..width {
            let x = bounds.min.x + (f64::from(col) + 0.5) / ppm;
            let i = ((x - bounds.min.x) / s).floor() as i64;
            let inside = i >= 0 && j >= 0 && i < nx && j < ny;
            pixels.push(if inside { columns[(i + nx * j) as usize] } else { [255, 255, 255] });
        }
    }
    // The scale keeps both sides within 16 384 pixels, so the buffer is always valid; the
    // fallback is never taken.
    RgbImage::from_vec(width, height, pixels)
        .or_else(|_| RgbImage::filled(1, 1, [255, 255, 255]))
        .unwrap_or_else(|_| unreachable!("a 1×1 image is always valid"))
}

/// Where world point `p` lands on [`top_down_image`]`(scene, pixels_per_m)`, in continuous pixel
/// coordinates `(column, row)` (the top-left corner of the image is `(0, 0)`).
pub fn top_down_pixel(scene: &Scene, pixels_per_m: f64, p: &Point3) -> (f64, f64) {
    let ppm = scale(scene, pixels_per_m);
    let bounds = scene.grid().bounds();
    ((p.x - bounds.min.x) * ppm, (bounds.max.y - p.y) * ppm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Material, SceneBuilder, SceneMeta, Texture};

    #[test]
    fn walls_and_furniture_show_from_above() {
        let meta = SceneMeta { name: "t".into(), seed: None, generator: "test".into() };
        let mut b = SceneBuilder::new(meta, [1.0, 1.0, 1.0], 0.1).unwrap();
        let wall = b.add_object(Category::Wall, None);
        let bed = b.add_object(Category::Bed, None);
        let ceiling = b.add_object(Category::Ceiling, None);
        let m = Material::new([1, 2, 3], Texture::Paint);
        b.fill_box(wall, m, Point3::new(0.0, 0.0, 0.0), Point3::new(0.1, 1.0, 1.0));
        b.fill_box(bed, m, Point3::new(0.5, 0.5, 0.0), Point3::new(0.7, 0.7, 0.5));
        b.fill_box(ceiling, m, Point3::new(0.0, 0.0, 0.9), Point3::new(1.0, 1.0, 1.0));
        let scene = b.finish();
        let img = top_down_image(&scene, 10.0);
        assert_eq!((img.width(), img.height()), (10, 10));
        assert_eq!(*img.get(0, 5).unwrap(), category_color(Category::Wall));
        // The bed at x = 0.5..0.7, y = 0.5..0.7 is in columns 5–6, rows 3–4 (north up).
        let (col, row) = top_down_pixel(&scene, 10.0, &Point3::new(0.55, 0.65, 0.0));
        assert_eq!((col.floor(), row.floor()), (5.0, 3.0));
        assert_ne!(*img.get(5, 3).unwrap(), [255, 255, 255]);
        // The ceiling (above the cut) is not drawn: the rest is outside (white).
        assert_eq!(*img.get(8, 8).unwrap(), [255, 255, 255]);
    }
}
