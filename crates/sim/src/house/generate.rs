//! The generator's entry point: plan, shell, furniture.

use std::fmt::Write as _;

use rememnav_geometry::Point3;

use crate::error::SimError;
use crate::house::config::{GENERATOR_VERSION, HouseConfig, MAX_ROOMS, MIN_ROOMS};
use crate::house::layout::{plan_house, room_program};
use crate::house::paint::Painter;
use crate::house::palette::room_style;
use crate::house::placer::{Placer, obstacle_columns};
use crate::house::room::{Room, furnish};
use crate::house::structure::build_shell;
use crate::rng::Rng;
use crate::scene::{Aabb, DEFAULT_VOXEL_SIZE_M, RoomId, Scene, SceneBuilder, SceneMeta};

/// Independent random streams, so that a change in one stage leaves the others' numbers alone.
const STREAM_ROOM_COUNT: u64 = 1;
const STREAM_PROGRAM: u64 = 2;
const STREAM_LAYOUT: u64 = 3;
const STREAM_SHELL: u64 = 4;
const STREAM_STYLE: u64 = 0x100;
const STREAM_FURNITURE: u64 = 0x200;

/// The number of rooms a configuration asks for (drawn from the seed when not given).
fn room_count(config: &HouseConfig) -> u32 {
    config.rooms.unwrap_or_else(|| {
        let span = u64::from(MAX_ROOMS - MIN_ROOMS + 1);
        MIN_ROOMS + Rng::stream(config.seed, STREAM_ROOM_COUNT).below(span) as u32
    })
}

/// Generates a furnished single-floor house.
///
/// The same configuration always gives the same scene, bit for bit (no clocks, no hash-map
/// iteration, a hand-written RNG). The scene is named `house-{seed}-{rooms}r` (with the voxel
/// size in millimetres appended when it is not 50), its [`SceneMeta::generator`] is
/// `"rememnav-house/{GENERATOR_VERSION}"`. A configuration with `rooms: None` gives the same
/// scene as one naming the room count the seed chose.
///
/// # Errors
/// [`SimError::InvalidParameter`] for a room count outside `3..=10` or a voxel size outside
/// `[0.025, 0.1]` m.
///
/// # Example
///
/// ```
/// use rememnav_sim::{Category, HouseConfig, generate_house};
///
/// let scene = generate_house(&HouseConfig { seed: 7, rooms: Some(4), ..HouseConfig::default() })?;
/// assert_eq!(scene.rooms().len(), 4);
/// assert!(scene.objects_of(Category::Bed).count() >= 1);
/// assert_eq!(scene.meta().generator, "rememnav-house/1");
/// # Ok::<(), rememnav_sim::SimError>(())
/// ```
pub fn generate_house(config: &HouseConfig) -> Result<Scene, SimError> {
    config.validate()?;
    let seed = config.seed;
    let s = config.voxel_size_m;
    let rooms = room_count(config);
    let program = room_program(rooms, &mut Rng::stream(seed, STREAM_PROGRAM));
    let plan = plan_house(&program, &Rng::stream(seed, STREAM_LAYOUT), s);

    let mut name = format!("house-{seed}-{rooms}r");
    if s != DEFAULT_VOXEL_SIZE_M {
        let _ = write!(name, "-{}mm", (s * 1000.0).round());
    }
    let meta = SceneMeta {
        name,
        seed: Some(seed),
        generator: format!("rememnav-house/{GENERATOR_VERSION}"),
    };
    let height = f64::from(plan.ceiling) * s;
    let size = [f64::from(plan.nx) * s, f64::from(plan.ny) * s, height + s];
    let mut b = SceneBuilder::new(meta, size, s)?;
    let room_ids: Vec<RoomId> = plan
        .rooms
        .iter()
        .enumerate()
        .map(|(r, room)| {
            let i = plan.interior(r);
            let aabb = Aabb {
                min: Point3::new(f64::from(i.x0) * s, f64::from(i.y0) * s, 0.0),
                max: Point3::new(f64::from(i.x1) * s, f64::from(i.y1) * s, height),
            };
            b.add_room(room.room_type, aabb)
        })
        .collect();
    let styles: Vec<_> = plan
        .rooms
        .iter()
        .enumerate()
        .map(|(r, room)| {
            room_style(room.room_type, &mut Rng::stream(seed, STREAM_STYLE + r as u64))
        })
        .collect();
    build_shell(&mut b, &plan, &room_ids, &styles, &mut Rng::stream(seed, STREAM_SHELL));
    let columns = obstacle_columns(b.grid());
    for (r, room) in plan.rooms.iter().enumerate() {
        let pl = Placer::new(&columns, &plan, r);
        let mut furnishing = Room {
            p: Painter { builder: &mut b, s, room: Some(room_ids[r]) },
            pl,
            rng: Rng::stream(seed, STREAM_FURNITURE + r as u64),
            ceiling: height,
        };
        furnish(&mut furnishing, room.room_type);
    }
    Ok(b.finish())
}
