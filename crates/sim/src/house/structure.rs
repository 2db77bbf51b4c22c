//! The shell of the house: floor and ceiling slabs, walls, doorways with frames, windows.
//!
//! * **Floor and ceiling.** Each room has a floor instance (the voxel layer just below `z = 0`)
//!   and a ceiling instance (the layer just above the ceiling height) over its plan rectangle.
//! * **Walls.** A column is wall when another room (or the outside) lies within half a wall
//!   thickness of it; each column keeps the paint of the room it belongs to, so the two faces of
//!   a shared wall can differ. One wall instance per pair of regions: walls between two rooms
//!   have no room (`room: None`), exterior walls belong to the room they enclose. Exterior walls
//!   run through the floor and ceiling layers, so the house is closed.
//! * **Doorways** are cleared from the floor to the door height; a one-voxel frame
//!   ([`Category::Door`], no room) surrounds the opening without narrowing it.
//! * **Windows** ([`Category::Window`], the room they light) replace wall voxels by glass in a
//!   painted frame; they are not openings, so the outside stays unreachable.

use std::collections::BTreeMap;

use rememnav_geometry::Point3;

use crate::category::Category;
use crate::house::layout::{Opening, Plan};
use crate::house::palette::{self, RoomStyle};
use crate::rng::Rng;
use crate::scene::{InstanceId, Material, RoomId, SceneBuilder};

/// Builds the shell of `plan` into `b`; `styles` holds each room's surfaces.
pub(crate) fn build_shell(
    b: &mut SceneBuilder,
    plan: &Plan,
    room_ids: &[RoomId],
    styles: &[RoomStyle],
    rng: &mut Rng,
) {
    let s = b.grid().voxel_size_m();
    let top = f64::from(plan.ceiling) * s;
    for (r, room) in plan.rooms.iter().enumerate() {
        let rect = room.rect;
        let (x0, y0) = (f64::from(rect.x0) * s, f64::from(rect.y0) * s);
        let (x1, y1) = (f64::from(rect.x1) * s, f64::from(rect.y1) * s);
        let floor = b.add_object(Category::Floor, Some(room_ids[r]));
        b.fill_box(floor, styles[r].floor, Point3::new(x0, y0, -s), Point3::new(x1, y1, 0.0));
        let ceiling = b.add_object(Category::Ceiling, Some(room_ids[r]));
        b.fill_box(
            ceiling,
            styles[r].ceiling,
            Point3::new(x0, y0, top),
            Point3::new(x1, y1, top + s),
        );
    }
    build_walls(b, plan, room_ids, styles);
    let frame = palette::choose(palette::DOOR_FRAMES, rng, 4);
    for door in &plan.doors {
        cut_doorway(b, plan, &door.opening, frame);
    }
    for window in &plan.windows {
        let id = b.add_object(Category::Window, Some(room_ids[window.room]));
        glaze(b, plan, &window.opening, (window.z0, window.z1), id);
    }
}

/// The label of the wall a column belongs to: the smallest other label within `h` columns.
fn wall_partner(plan: &Plan, x: i32, y: i32, own: u16) -> Option<u16> {
    let h = plan.half_wall;
    let mut best: Option<u16> = None;
    for dy in -h..=h {
        for dx in -h..=h {
            let l = plan.label(x + dx, y + dy);
            if l != own && best.is_none_or(|b| l < b) {
                best = Some(l);
            }
        }
    }
    best
}

fn build_walls(b: &mut SceneBuilder, plan: &Plan, room_ids: &[RoomId], styles: &[RoomStyle]) {
    let s = b.grid().voxel_size_m();
    // First pass: which wall (pair of labels) each column belongs to.
    let mut walls: Vec<Option<(u16, u16)>> = vec![None; plan.labels.len()];
    let mut pairs = BTreeMap::new();
    for y in 0..plan.ny {
        for x in 0..plan.nx {
            let own = plan.label(x, y);
            if let Some(other) = wall_partner(plan, x, y, own) {
                pairs.insert((own.min(other), own.max(other)), InstanceId::NONE);
                walls[(x + plan.nx * y) as usize] = Some((own, other));
            }
        }
    }
    for (&(a, b_label), id) in &mut pairs {
        // Exterior walls belong to the room they enclose; walls between rooms to none.
        let room = if a == 0 { Some(room_ids[usize::from(b_label) - 1]) } else { None };
        *id = b.add_object(Category::Wall, room);
    }
    // Second pass: fill runs of equal surface along x.
    let height = f64::from(plan.ceiling) * s;
    for y in 0..plan.ny {
        let mut x = 0;
        while x < plan.nx {
            let Some((own, other)) = walls[(x + plan.nx * y) as usize] else {
                x += 1;
                continue;
            };
            let mut end = x + 1;
            while end < plan.nx && walls[(end + plan.nx * y) as usize] == Some((own, other)) {
                end += 1;
            }
            let id = pairs[&(own.min(other), own.max(other))];
            let (material, z0, z1) = if own == 0 {
                (palette::EXTERIOR, -s, height + s)
            } else {
                (styles[usize::from(own) - 1].wall, 0.0, height)
            };
            b.fill_box(
                id,
                material,
                Point3::new(f64::from(x) * s, f64::from(y) * s, z0),
                Point3::new(f64::from(end) * s, f64::from(y + 1) * s, z1),
            );
            x = end;
        }
    }
}

/// World box of the columns `[across0, across1) × [along0, along1)` of an opening's wall.
fn wall_box(
    o: &Opening,
    across: (i32, i32),
    along: (i32, i32),
    z: (i32, i32),
    s: f64,
) -> (Point3, Point3) {
    let (x, y) = if o.vertical { (across, along) } else { (along, across) };
    (
        Point3::new(f64::from(x.0) * s, f64::from(y.0) * s, f64::from(z.0) * s),
        Point3::new(f64::from(x.1) * s, f64::from(y.1) * s, f64::from(z.1) * s),
    )
}

fn cut_doorway(b: &mut SceneBuilder, plan: &Plan, o: &Opening, frame: Material) {
    let s = b.grid().voxel_size_m();
    let h = plan.half_wall;
    let band = (o.line - h, o.line + h);
    let dh = plan.door_height;
    let (lo, hi) = wall_box(o, band, (o.a, o.b), (0, dh), s);
    b.clear_box(lo, hi);
    let id = b.add_object(Category::Door, None);
    // Jambs and lintel, one voxel proud of both wall faces.
    let outer = (band.0 - 1, band.1 + 1);
    for along in [(o.a - 1, o.a), (o.b, o.b + 1)] {
        let (lo, hi) = wall_box(o, outer, along, (0, dh + 1), s);
        b.fill_box(id, frame, lo, hi);
    }
    let (lo, hi) = wall_box(o, outer, (o.a - 1, o.b + 1), (dh, dh + 1), s);
    b.fill_box(id, frame, lo, hi);
}

fn glaze(b: &mut SceneBuilder, plan: &Plan, o: &Opening, z: (i32, i32), id: InstanceId) {
    let s = b.grid().voxel_size_m();
    let h = plan.half_wall;
    let band = (o.line - h, o.line + h);
    let (lo, hi) = wall_box(o, band, (o.a, o.b), z, s);
    b.fill_box(id, palette::WHITE_PAINT, lo, hi);
    let (lo, hi) = wall_box(o, band, (o.a + 1, o.b - 1), (z.0 + 1, z.1 - 1), s);
    b.fill_box(id, palette::GLASS, lo, hi);
    // A mullion in wide windows.
    if o.b - o.a > (1.2 / s) as i32 {
        let mid = i32::midpoint(o.a, o.b);
        let (lo, hi) = wall_box(o, band, (mid, mid + 1), z, s);
        b.fill_box(id, palette::WHITE_PAINT, lo, hi);
    }
}
