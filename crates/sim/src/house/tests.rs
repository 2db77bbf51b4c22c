//! Tests of the whole generator: determinism, pinned fingerprints, configuration errors, the
//! room program, and reachability measured on the finished voxels.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::*;
use crate::category::{Category, HM3D_GOAL_CATEGORIES, RoomType};
use crate::error::SimError;
use crate::scene::{Aabb, Scene};

fn house(seed: u64, rooms: Option<u32>) -> Scene {
    generate_house(&HouseConfig { seed, rooms, ..HouseConfig::default() }).unwrap()
}

/// A cheap fingerprint: occupied voxels, object count per category, FNV-1a of the cells.
fn fingerprint(scene: &Scene) -> String {
    let occupied = scene.grid().cells().iter().filter(|&&c| c != 0).count();
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for o in scene.objects() {
        *counts.entry(o.category.as_str()).or_default() += 1;
    }
    let mut hash = rememnav_geometry::FNV1A_OFFSET;
    for &c in scene.grid().cells() {
        hash = rememnav_geometry::fnv1a_continue(hash, &c.to_le_bytes());
    }
    for s in scene.palette() {
        hash = rememnav_geometry::fnv1a_continue(hash, &s.material.color);
    }
    let counts: Vec<String> = counts.iter().map(|(c, n)| format!("{c}:{n}")).collect();
    format!("voxels {occupied} hash {hash:016x} {}", counts.join(" "))
}

#[test]
fn same_config_same_scene_bit_for_bit() {
    let a = house(11, Some(3));
    assert!(a == house(11, Some(3)), "seed 11 differs between runs");
    // `rooms: None` is the same as naming the count the seed chose (and another run).
    let chosen = house(13, None);
    assert!(chosen == house(13, Some(chosen.rooms().len() as u32)));
    assert_ne!(fingerprint(&a), fingerprint(&chosen));
}

/// Pinned outputs. A deliberate change of the generator's output bumps `GENERATOR_VERSION`
/// and replaces these strings with the ones the failure message prints.
#[test]
fn fingerprints_are_pinned() {
    let pins: [(u64, u32, &str); 3] = [
        (
            1,
            3,
            "voxels 191283 hash a632148771b4c034 bathtub:1 bed:1 cabinet:4 ceiling:3 chest_of_drawers:1 cushion:1 door:2 floor:3 lamp:2 nightstand:2 picture:4 plant:2 rug:2 shelving:1 sink:1 sofa:1 table:1 toilet:1 towel:1 tv_monitor:2 wall:5 window:5",
        ),
        (
            2,
            5,
            "voxels 316434 hash f683ff89b5759cd4 bathtub:1 bed:1 cabinet:8 ceiling:5 chair:2 chest_of_drawers:2 counter:2 cushion:4 desk:2 door:5 floor:5 lamp:3 nightstand:2 picture:4 plant:6 refrigerator:1 rug:1 shelving:2 sink:2 sofa:2 stove:2 table:1 toilet:1 towel:1 tv_monitor:3 wall:10 window:8",
        ),
        (
            3,
            8,
            "voxels 455387 hash ddcd1964f7e8408d bathtub:1 bed:2 cabinet:5 ceiling:8 chair:7 chest_of_drawers:1 clothes:1 counter:2 cushion:4 desk:1 door:9 fireplace:1 floor:8 lamp:6 nightstand:4 picture:10 plant:6 refrigerator:1 rug:4 shelving:3 sink:2 sofa:2 stool:2 stove:1 table:2 toilet:1 towel:2 tv_monitor:2 wall:21 window:13",
        ),
    ];
    let mut report = String::new();
    for (seed, rooms, expected) in pins {
        let scene = house(seed, Some(rooms));
        assert_eq!(scene.meta().generator, format!("rememnav-house/{GENERATOR_VERSION}"));
        let got = fingerprint(&scene);
        if got != expected {
            let _ = writeln!(report, "(seed {seed}, {rooms} rooms): {got}");
        }
    }
    assert!(report.is_empty(), "fingerprints changed (bump GENERATOR_VERSION):\n{report}");
}

#[test]
fn bad_configs_are_errors() {
    for rooms in [0, 1, 2, 11, 100] {
        let err = generate_house(&HouseConfig { rooms: Some(rooms), ..HouseConfig::default() });
        assert!(matches!(err, Err(SimError::InvalidParameter { field: "rooms", .. })), "{rooms}");
    }
    for voxel_size_m in [0.0, -0.05, 0.01, 0.2, f64::NAN, f64::INFINITY] {
        let err = generate_house(&HouseConfig { voxel_size_m, ..HouseConfig::default() });
        assert!(matches!(err, Err(SimError::InvalidParameter { field: "voxel_size_m", .. })));
    }
    let msg = generate_house(&HouseConfig { rooms: Some(11), ..HouseConfig::default() })
        .unwrap_err()
        .to_string();
    assert_eq!(msg, "invalid scene parameter rooms: must be in 3..=10, got 11");
}

#[test]
fn other_voxel_sizes_work() {
    for voxel_size_m in [0.1, 0.04] {
        let scene = generate_house(&HouseConfig { seed: 5, rooms: Some(3), voxel_size_m }).unwrap();
        assert_eq!(scene.rooms().len(), 3);
        assert_eq!(scene.grid().voxel_size_m(), voxel_size_m);
        assert!(scene.objects_of(Category::Bed).count() >= 1);
        assert!(scene.meta().name.ends_with("mm"), "{}", scene.meta().name);
    }
}

/// The free floor of a finished scene, measured on its voxels: a column is blocked when any
/// voxel centre in it lies in `z ∈ (0.05, 0.9]`, and a cell is free when no blocked column lies
/// within 0.18 m of its centre (measured to the column's footprint square).
struct FreeSpace {
    nx: i64,
    ny: i64,
    s: f64,
    free: Vec<bool>,
}

impl FreeSpace {
    fn of(scene: &Scene) -> FreeSpace {
        let grid = scene.grid();
        let [nx, ny, nz] = grid.dims().map(i64::from);
        let s = grid.voxel_size_m();
        let cells = grid.cells();
        let mut blocked = vec![false; (nx * ny) as usize];
        for k in 0..nz {
            let zc = grid.voxel_center(0, 0, k).z;
            if zc <= 0.05 + 1e-9 || zc > 0.9 + 1e-9 {
                continue;
            }
            let layer = &cells[(nx * ny * k) as usize..(nx * ny * (k + 1)) as usize];
            for (b, &c) in blocked.iter_mut().zip(layer) {
                *b |= c != 0;
            }
        }
        // Free when no blocked column's footprint square is within 0.18 m of the cell centre
        // (as the navigation grid measures it): per row, the distance to the nearest blocked
        // column; then the rows within reach.
        let r = 0.18 / s;
        let reach = (r + 0.5).floor() as i64;
        let far = i64::MAX / 4;
        let mut row_dist = vec![far; (nx * ny) as usize];
        for j in 0..ny {
            let row = (nx * j) as usize;
            let mut last = -far;
            for i in 0..nx {
                if blocked[row + i as usize] {
                    last = i;
                }
                row_dist[row + i as usize] = i - last;
            }
            let mut next = far;
            for i in (0..nx).rev() {
                if blocked[row + i as usize] {
                    next = i;
                }
                let d = &mut row_dist[row + i as usize];
                *d = (*d).min(next - i);
            }
        }
        let gap = |d: i64| (d.abs() as f64 - 0.5).max(0.0);
        let mut free = vec![true; (nx * ny) as usize];
        for j in 0..ny {
            for i in 0..nx {
                for dy in -reach..=reach {
                    let y = j + dy;
                    if y < 0 || y >= ny {
                        continue;
                    }
                    let dx = row_dist[(i + nx * y) as usize];
                    if dx <= reach && gap(dx).hypot(gap(dy)) <= r + 1e-9 {
                        free[(i + nx * j) as usize] = false;
                        break;
                    }
                }
            }
        }
        FreeSpace { nx, ny, s, free }
    }

    /// Cells whose centre lies in the xy footprint of `aabb` grown by `margin` metres.
    fn cells_near(&self, aabb: &Aabb, margin: f64) -> impl Iterator<Item = (i64, i64)> + '_ {
        let s = self.s;
        let i0 = (((aabb.min.x - margin) / s).floor() as i64).max(0);
        let i1 = (((aabb.max.x + margin) / s).ceil() as i64).min(self.nx);
        let j0 = (((aabb.min.y - margin) / s).floor() as i64).max(0);
        let j1 = (((aabb.max.y + margin) / s).ceil() as i64).min(self.ny);
        let aabb = *aabb;
        (j0..j1).flat_map(move |j| (i0..i1).map(move |i| (i, j))).filter(move |&(i, j)| {
            let (x, y) = ((i as f64 + 0.5) * s, (j as f64 + 0.5) * s);
            let dx = (aabb.min.x - x).max(x - aabb.max.x).max(0.0);
            let dy = (aabb.min.y - y).max(y - aabb.max.y).max(0.0);
            dx.hypot(dy) <= margin
        })
    }

    /// Flood fill (4-neighbour) over free cells from `start`.
    fn flood(&self, start: (i64, i64)) -> Vec<bool> {
        let mut seen = vec![false; self.free.len()];
        let idx = |(i, j): (i64, i64)| (i + self.nx * j) as usize;
        let mut stack = vec![start];
        seen[idx(start)] = true;
        while let Some((i, j)) = stack.pop() {
            for n in [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)] {
                if n.0 >= 0 && n.1 >= 0 && n.0 < self.nx && n.1 < self.ny {
                    let k = idx(n);
                    if self.free[k] && !seen[k] {
                        seen[k] = true;
                        stack.push(n);
                    }
                }
            }
        }
        seen
    }
}

/// Asserts (a) every doorway is reached from the first one, (b) every room has reached free
/// floor, (c) every goal object has a reached cell within 1.0 m of its box, (d) nothing outside
/// the rooms and doorways is reached (the house is closed).
fn check_reachability(scene: &Scene) {
    let name = &scene.meta().name;
    let fs = FreeSpace::of(scene);
    let doors: Vec<_> = scene.objects_of(Category::Door).collect();
    assert!(!doors.is_empty() || scene.rooms().len() == 1, "{name}: no doorways");
    let start = fs
        .cells_near(&doors[0].aabb, 0.0)
        .find(|&(i, j)| fs.free[(i + fs.nx * j) as usize])
        .unwrap_or_else(|| panic!("{name}: doorway {:?} has no free cell", doors[0].id));
    let seen = fs.flood(start);
    let reached = |(i, j): (i64, i64)| seen[(i + fs.nx * j) as usize];
    for d in &doors {
        assert!(
            fs.cells_near(&d.aabb, 0.0).any(reached),
            "{name}: doorway {:?} unreachable",
            d.aabb
        );
    }
    for room in scene.rooms() {
        assert!(
            fs.cells_near(&room.aabb, 0.0).any(reached),
            "{name}: room {:?} ({}) unreachable",
            room.id,
            room.room_type
        );
    }
    for o in scene.objects().iter().filter(|o| HM3D_GOAL_CATEGORIES.contains(&o.category)) {
        assert!(
            fs.cells_near(&o.aabb, 1.0).any(reached),
            "{name}: {} {:?} at {:?} not approachable",
            o.category,
            o.id,
            o.aabb
        );
    }
    // Closed: every reached cell is inside a room or a doorway.
    let s = fs.s;
    for j in 0..fs.ny {
        for i in 0..fs.nx {
            if !reached((i, j)) {
                continue;
            }
            let p = rememnav_geometry::Point3::new((i as f64 + 0.5) * s, (j as f64 + 0.5) * s, 0.0);
            let inside = scene.rooms().iter().any(|r| r.aabb.contains_xy(&p))
                || doors.iter().any(|d| d.aabb.contains_xy(&p));
            assert!(inside, "{name}: reached ({i}, {j}) outside the house");
        }
    }
}

/// Cross-check with the simulator's own navigation grid and ObjectNav view points: one
/// navigable component holds every doorway, and every goal object has a view point in it (a
/// navigable spot within 1 m from which the camera sees it).
fn check_with_nav_grid(scene: &Scene) {
    let name = &scene.meta().name;
    let grid = crate::NavGrid::from_scene(scene, &crate::NavGridConfig::default()).unwrap();
    let component = |aabb: &Aabb| {
        let c = aabb.center();
        let (cx, cy) = grid.cell_of(c.x, c.y);
        grid.component(cx, cy)
    };
    let doors: Vec<_> = scene.objects_of(Category::Door).collect();
    let main = component(&doors[0].aabb).unwrap_or_else(|| panic!("{name}: doorway not navigable"));
    for d in &doors {
        assert_eq!(component(&d.aabb), Some(main), "{name}: doorway {:?} cut off", d.aabb);
    }
    let config = crate::ViewPointConfig::default();
    for o in scene.objects().iter().filter(|o| HM3D_GOAL_CATEGORIES.contains(&o.category)) {
        let points = crate::view_points(scene, &grid, o, &config);
        let reachable = points.iter().any(|&(x, y)| {
            let (cx, cy) = grid.cell_of(x, y);
            grid.component(cx, cy) == Some(main)
        });
        assert!(reachable, "{name}: {} {:?} has no reachable view point", o.category, o.id);
    }
}

/// Each bedroom has a bed, each bathroom a toilet, the living room a sofa and a tv.
fn check_goal_rules(scene: &Scene) {
    let name = &scene.meta().name;
    for room in scene.rooms() {
        let has = |c: Category| scene.objects_of(c).any(|o| o.room == Some(room.id));
        match room.room_type {
            RoomType::Bedroom => {
                assert!(has(Category::Bed), "{name}: bedroom {:?} has no bed", room.id);
            }
            RoomType::Bathroom => {
                assert!(has(Category::Toilet), "{name}: bathroom {:?} has no toilet", room.id);
            }
            RoomType::LivingRoom => {
                assert!(has(Category::Sofa), "{name}: living room has no sofa");
                assert!(has(Category::TvMonitor), "{name}: living room has no tv");
            }
            _ => {}
        }
    }
}

/// Objects stand in the room they name; walls and doors follow the documented rule.
fn check_object_rooms(scene: &Scene) {
    let name = &scene.meta().name;
    for o in scene.objects() {
        match o.category {
            Category::Door => assert_eq!(o.room, None, "{name}: door {:?}", o.id),
            Category::Wall => {}
            _ => {
                let room = o.room.and_then(|r| scene.room(r));
                let room =
                    room.unwrap_or_else(|| panic!("{name}: {} {:?} has no room", o.category, o.id));
                if !o.category.is_structure() {
                    let c = o.aabb.center();
                    assert!(
                        room.aabb.contains_xy(&c),
                        "{name}: {} {:?} outside its room",
                        o.category,
                        o.id
                    );
                }
            }
        }
    }
}

/// Interior sizes within the documented ranges (a little slack for rounding to voxels), ceilings
/// 2.5–2.8 m, the footprint within 30 m × 30 m, and the living room the largest room.
fn check_plausible_sizes(scene: &Scene) {
    let name = &scene.meta().name;
    let bounds = scene.grid().bounds();
    assert!(bounds.size()[0] <= 30.0 + 1e-9 && bounds.size()[1] <= 30.0 + 1e-9, "{name}");
    let rooms = scene.rooms();
    let living: Vec<_> = rooms.iter().filter(|r| r.room_type == RoomType::LivingRoom).collect();
    assert_eq!(living.len(), 1, "{name}");
    let [lw, ld, _] = living[0].aabb.size();
    for r in rooms {
        let [w, d, h] = r.aabb.size();
        let (short, long) = (w.min(d), w.max(d));
        assert!((2.5 - 1e-9..=2.8 + 1e-9).contains(&h), "{name}: ceiling {h}");
        let ok = match r.room_type {
            RoomType::Bedroom => short >= 2.9 && long <= 5.1,
            RoomType::Bathroom => short >= 1.75 && long <= 3.6,
            RoomType::Hallway => (1.15..=1.85).contains(&short),
            RoomType::LivingRoom => short >= 3.95 && long <= 7.1,
            _ => short >= 2.5 && long <= 5.1,
        };
        assert!(ok, "{name}: {} is {w:.2} × {d:.2}", r.room_type);
        if r.room_type != RoomType::LivingRoom && r.room_type != RoomType::Hallway {
            assert!(w * d <= lw * ld, "{name}: {} larger than the living room", r.room_type);
        }
    }
}

/// Every object that is not hung on a wall or from the ceiling has a voxel in its lowest layer
/// resting on a voxel of another object (the floor or furniture).
fn check_nothing_floats(scene: &Scene) {
    let hung =
        [Category::Picture, Category::Towel, Category::Cabinet, Category::Stove, Category::Lamp];
    let grid = scene.grid();
    let [nx, ny, nz] = grid.dims().map(|d| d as usize);
    let layer = nx * ny;
    let cells = grid.cells();
    let palette = scene.palette();
    let lowest: Vec<usize> = scene
        .objects()
        .iter()
        .map(|o| ((o.aabb.min.z - grid.origin().z) / grid.voxel_size_m()).round() as usize)
        .collect();
    let mut supported = vec![false; scene.objects().len() + 1];
    for k in 1..nz {
        for c in 0..layer {
            let (a, b) = (cells[c + layer * k], cells[c + layer * (k - 1)]);
            if a == 0 || b == 0 {
                continue;
            }
            let (ia, ib) =
                (palette[usize::from(a) - 1].instance, palette[usize::from(b) - 1].instance);
            if ia != ib && lowest[ia.0 as usize - 1] == k {
                supported[ia.0 as usize] = true;
            }
        }
    }
    for o in scene.objects() {
        if o.category.is_structure() || hung.contains(&o.category) {
            continue;
        }
        assert!(
            supported[o.id.0 as usize],
            "{}: {} {:?} floats at {:?}",
            scene.meta().name,
            o.category,
            o.id,
            o.aabb
        );
    }
    check_single_pieces(scene);
}

/// Objects that are one piece are one 26-connected set of voxels (no part floats off).
fn check_single_pieces(scene: &Scene) {
    let single = [
        Category::Plant,
        Category::Chair,
        Category::Bed,
        Category::Sofa,
        Category::Toilet,
        Category::TvMonitor,
        Category::Table,
        Category::Lamp,
        Category::Stool,
        Category::Nightstand,
        Category::Refrigerator,
    ];
    let grid = scene.grid();
    let half = rememnav_geometry::Vec3::repeat(grid.voxel_size_m() / 2.0);
    let [nx, ny, _] = grid.dims().map(i64::from);
    let cells = grid.cells();
    let palette = scene.palette();
    for o in scene.objects().iter().filter(|o| single.contains(&o.category)) {
        // The object's voxels within its box, flood-filled from the first one.
        let g0 = grid.voxel_of(&(o.aabb.min + half));
        let g1 = grid.voxel_of(&(o.aabb.max - half));
        let size = [g1[0] - g0[0] + 1, g1[1] - g0[1] + 1, g1[2] - g0[2] + 1];
        let local = |i: i64, j: i64, k: i64| (i + size[0] * (j + size[1] * k)) as usize;
        let mut mine = vec![false; (size[0] * size[1] * size[2]) as usize];
        for k in 0..size[2] {
            for j in 0..size[1] {
                for i in 0..size[0] {
                    let c = cells[(g0[0] + i + nx * (g0[1] + j + ny * (g0[2] + k))) as usize];
                    mine[local(i, j, k)] = c != 0 && palette[usize::from(c) - 1].instance == o.id;
                }
            }
        }
        let total = mine.iter().filter(|&&m| m).count();
        let first = mine.iter().position(|&m| m).unwrap();
        let mut seen = vec![false; mine.len()];
        seen[first] = true;
        let f = first as i64;
        let mut stack = vec![[f % size[0], f / size[0] % size[1], f / (size[0] * size[1])]];
        let mut count = 1;
        while let Some(v) = stack.pop() {
            for d in 0..27i64 {
                let n = [v[0] + d % 3 - 1, v[1] + d / 3 % 3 - 1, v[2] + d / 9 - 1];
                if (0..3).any(|a| n[a] < 0 || n[a] >= size[a]) {
                    continue;
                }
                let x = local(n[0], n[1], n[2]);
                if mine[x] && !seen[x] {
                    seen[x] = true;
                    count += 1;
                    stack.push(n);
                }
            }
        }
        let name = &scene.meta().name;
        assert_eq!(count, total, "{name}: {} {:?} is in pieces", o.category, o.id);
    }
}

/// The generator's invariants on 24 houses, three of every room count, measured on the voxels of
/// the finished scenes: reachability of doorways, rooms and goals, a closed shell, the room rules
/// for goal objects, object rooms, plausible sizes, no floating furniture; and the category
/// coverage over all of them. Houses are generated on two threads to keep a debug run short
/// (a debug build generates a house in about 0.3 s); [`many_seeds_never_panic`] runs the same
/// checks on 400 or more houses in a release build.
#[test]
fn invariants_hold_over_many_houses() {
    let configs: Vec<(u64, u32)> = (0..24u64).map(|i| (i * 7 + 100, 3 + (i % 8) as u32)).collect();
    let counts = std::thread::scope(|scope| {
        let workers: Vec<_> = configs
            .chunks(configs.len().div_ceil(2))
            .map(|chunk| {
                scope.spawn(move || {
                    let mut seen: BTreeMap<Category, usize> = BTreeMap::new();
                    for (n, &(seed, rooms)) in chunk.iter().enumerate() {
                        let scene = house(seed, Some(rooms));
                        assert_eq!(scene.rooms().len(), rooms as usize);
                        check_reachability(&scene);
                        check_goal_rules(&scene);
                        check_object_rooms(&scene);
                        check_plausible_sizes(&scene);
                        // The costlier checks on a few houses (all of them in the release survey).
                        if n % 8 == 0 {
                            check_nothing_floats(&scene);
                        }
                        if n % 16 == 0 {
                            check_with_nav_grid(&scene);
                        }
                        for o in scene.objects() {
                            *seen.entry(o.category).or_default() += 1;
                        }
                    }
                    seen
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().expect("a worker panicked")).collect::<Vec<_>>()
    });
    let mut seen: BTreeMap<Category, usize> = BTreeMap::new();
    for c in counts {
        for (k, v) in c {
            *seen.entry(k).or_default() += v;
        }
    }
    for c in HM3D_GOAL_CATEGORIES {
        assert!(seen.contains_key(&c), "{c} never appears");
    }
    let others =
        seen.keys().filter(|c| !c.is_structure() && !HM3D_GOAL_CATEGORIES.contains(c)).count();
    assert!(others >= 10, "only {others} other categories: {seen:?}");
}

/// No panic and a valid house for many seeds at every room count. Slow in a debug build, so
/// ignored by default: `cargo test --release -p rememnav-sim -- --ignored many_seeds` (400
/// houses; set `HOUSE_SEEDS` for more).
#[test]
#[ignore = "slow in debug builds; run with --release"]
fn many_seeds_never_panic() {
    let mut failures = Vec::new();
    let n: u64 = std::env::var("HOUSE_SEEDS").ok().and_then(|v| v.parse().ok()).unwrap_or(400);
    for seed in 0..n {
        let rooms = 3 + (seed % 8) as u32;
        // Every tenth house at another voxel size.
        let voxel_size_m = match seed % 30 {
            0 => 0.1,
            10 => 0.04,
            20 => 0.025,
            _ => 0.05,
        };
        let seed = seed.wrapping_mul(rememnav_geometry::SPLITMIX64_GAMMA);
        let result = std::panic::catch_unwind(|| {
            let config = HouseConfig { seed, rooms: Some(rooms), voxel_size_m };
            let scene = generate_house(&config).unwrap();
            check_reachability(&scene);
            check_goal_rules(&scene);
            check_object_rooms(&scene);
            check_plausible_sizes(&scene);
            check_with_nav_grid(&scene);
        });
        if let Err(e) = result {
            let msg = e.downcast_ref::<String>().cloned().unwrap_or_default();
            failures.push(format!("seed {seed} rooms {rooms}: {msg}"));
        }
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}
