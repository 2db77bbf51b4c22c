//! The floor plan: which rooms, where, and the doorways and windows between them.
//!
//! Rooms are axis-aligned rectangles of voxel columns laid around a *hub*: a hallway when the
//! house has one, otherwise the living room. Rooms line up in two rows along the hub's long
//! sides (north and south), one room may close the hub's east end, and with a hallway the
//! living room closes its west end:
//!
//! ```text
//!              +--------+------+---------+
//!   +--------+ | bed    | bath | office  |  +-------+
//!   |        | +--D-----+--D---+----D----+  |       |
//!   | living D          hallway           D | bed   |
//!   |        | +---D----+---D--------+------+  |       |
//!   +--------+ | dining D kitchen    |         +-------+
//!              +--------+------------+
//! ```
//!
//! Every room of a row shares its hub-side wall with the hub, so a door to the hub always fits
//! (rows never run past a hallway, which is as long as its longer row); rows around a living-room
//! hub may run past its end, and such rooms get a door to their row neighbour instead, which is
//! connected to the hub by induction. These *required* doors form a spanning tree of the room
//! adjacency graph, so every room is reachable. Extra doors are then added between adjacent
//! rooms with a probability that depends on the pair (kitchen–dining often, bedroom–bathroom
//! sometimes as an en-suite, bedroom–kitchen never).
//!
//! Walls are centred on the rectangles' edges: a plan rectangle includes half of each of its
//! walls, and neighbouring rooms share an edge.

use crate::category::RoomType;
use crate::house::frame::Rect;
use crate::rng::Rng;

/// Interior size ranges (metres) of each room type: `(short side, long side)`.
const fn size_ranges(t: RoomType) -> ((f64, f64), (f64, f64)) {
    match t {
        RoomType::LivingRoom => ((4.0, 6.0), (5.0, 7.0)),
        RoomType::Bedroom => ((3.0, 4.5), (3.5, 5.0)),
        RoomType::Bathroom => ((1.8, 3.0), (2.2, 3.5)),
        RoomType::Kitchen => ((2.6, 4.0), (3.0, 5.0)),
        RoomType::DiningRoom => ((3.0, 4.2), (3.4, 5.0)),
        RoomType::Office => ((2.6, 3.6), (3.0, 4.2)),
        RoomType::Hallway => ((1.2, 1.8), (2.0, 12.0)),
    }
}

/// Order in which room types are listed (and numbered) in a scene.
const fn type_rank(t: RoomType) -> u8 {
    match t {
        RoomType::LivingRoom => 0,
        RoomType::Hallway => 1,
        RoomType::Kitchen => 2,
        RoomType::DiningRoom => 3,
        RoomType::Bedroom => 4,
        RoomType::Bathroom => 5,
        RoomType::Office => 6,
    }
}

/// Largest house footprint side (metres), walls included.
pub(crate) const MAX_FOOTPRINT_M: f64 = 30.0;

/// Clear width of a doorway is at least this (metres).
pub(crate) const MIN_DOOR_WIDTH_M: f64 = 0.9;

/// A room of the plan.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PlanRoom {
    pub(crate) room_type: RoomType,
    /// The plan rectangle, walls centred on its edges.
    pub(crate) rect: Rect,
}

/// An opening in a straight wall, between two rooms (a doorway) or to the outside (a window).
///
/// The wall is the line `x = line` (`vertical`) or `y = line`; the opening spans `[a, b)` along it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Opening {
    pub(crate) vertical: bool,
    pub(crate) line: i32,
    pub(crate) a: i32,
    pub(crate) b: i32,
}

/// A doorway between rooms `rooms.0` and `rooms.1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PlanDoor {
    pub(crate) rooms: (usize, usize),
    pub(crate) opening: Opening,
}

/// A window of room `room` in an exterior wall, glazed from `z0` to `z1` (cells above the floor).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PlanWindow {
    pub(crate) room: usize,
    pub(crate) opening: Opening,
    pub(crate) z0: i32,
    pub(crate) z1: i32,
}

/// The whole floor plan in voxel columns.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    pub(crate) rooms: Vec<PlanRoom>,
    pub(crate) doors: Vec<PlanDoor>,
    pub(crate) windows: Vec<PlanWindow>,
    /// Half the wall thickness (cells); walls are `2 · half_wall` voxels thick.
    pub(crate) half_wall: i32,
    /// Ceiling height (cells above the floor).
    pub(crate) ceiling: i32,
    /// Doorway height (cells).
    pub(crate) door_height: i32,
    /// Grid size (cells).
    pub(crate) nx: i32,
    pub(crate) ny: i32,
    /// Per column: `0` outside, `r + 1` inside the plan rectangle of room `r`.
    pub(crate) labels: Vec<u16>,
}

impl Plan {
    /// The label of column `(x, y)` (`0` outside the grid).
    pub(crate) fn label(&self, x: i32, y: i32) -> u16 {
        if x < 0 || y < 0 || x >= self.nx || y >= self.ny {
            return 0;
        }
        self.labels[(x + self.nx * y) as usize]
    }

    /// The interior of room `r`: its plan rectangle less the walls.
    pub(crate) fn interior(&self, r: usize) -> Rect {
        self.rooms[r].rect.expand(-self.half_wall)
    }
}

/// Converts metres to a whole number of cells (rounded).
pub(crate) fn cells(m: f64, s: f64) -> i32 {
    (m / s).round() as i32
}

/// Converts metres to a whole number of cells, rounded up (for minimum clearances).
pub(crate) fn cells_up(m: f64, s: f64) -> i32 {
    (m / s - 1e-9).ceil() as i32
}

/// The rooms of a house of `n` rooms, in id order (living room first).
pub(crate) fn room_program(n: u32, rng: &mut Rng) -> Vec<RoomType> {
    let mut rooms = vec![RoomType::LivingRoom, RoomType::Bedroom, RoomType::Bathroom];
    if n >= 4 {
        rooms.push(RoomType::Kitchen);
    }
    if n >= 6 || (n == 5 && rng.chance(0.5)) {
        rooms.push(RoomType::Hallway);
    }
    // Extras, each with a cap on how many a house may have in all.
    let mut pool = vec![
        RoomType::DiningRoom,
        RoomType::Office,
        RoomType::Bedroom,
        RoomType::Bedroom,
        RoomType::Bedroom,
        RoomType::Bathroom,
    ];
    while rooms.len() < n as usize && !pool.is_empty() {
        // Weighted towards the front of the pool: dining rooms and offices are common extras.
        let i = (rng.below(pool.len() as u64) as usize).min(rng.below(pool.len() as u64) as usize);
        rooms.push(pool.remove(i));
    }
    rooms.sort_by_key(|&t| type_rank(t));
    rooms
}

/// Interior dimensions `(short, long)` (metres) of a room of type `t`; `scale ∈ [0, 1]` narrows
/// the ranges towards their minimum (used when a house would not fit the footprint).
fn room_dims(t: RoomType, rng: &mut Rng, scale: f64) -> (f64, f64) {
    let ((a0, a1), (b0, b1)) = size_ranges(t);
    let a = rng.uniform(a0, a0 + (a1 - a0) * scale);
    let b = rng.uniform(b0.max(a), b0.max(a) + (b1 - b0.max(a)).max(0.0) * scale);
    (a, b)
}

/// [`room_dims`] scaled down to at most `max_area` (m²), so that the living room stays the
/// largest room (the cap, 95 % of at least 20 m², keeps every type above its minimum size).
fn capped_dims(t: RoomType, rng: &mut Rng, scale: f64, max_area: f64) -> (f64, f64) {
    let (a, b) = room_dims(t, rng, scale);
    if a * b > max_area {
        let f = (max_area / (a * b)).sqrt();
        (a * f, b * f)
    } else {
        (a, b)
    }
}

/// A room's plan size `(along x, along y)` in cells from interior dimensions, walls added.
fn plan_size(dims: (f64, f64), swap: bool, s: f64, h: i32) -> (i32, i32) {
    let (a, b) = if swap { (dims.1, dims.0) } else { dims };
    (cells(a, s) + 2 * h, cells(b, s) + 2 * h)
}

/// Everything decided about the rooms before doors and windows.
struct Draft {
    rects: Vec<Rect>,
    /// Doors that must exist (a spanning tree over the rooms).
    links: Vec<(usize, usize)>,
}

/// Lays out the program around a hallway (`hall` is its index in `program`).
fn draft_with_hallway(
    program: &[RoomType],
    hall: usize,
    rng: &mut Rng,
    s: f64,
    h: i32,
    scale: f64,
) -> Draft {
    let mut rects = vec![Rect::new(0, 0, 0, 0); program.len()];
    let mut links = Vec::new();
    let hall_w = cells(rng.uniform(1.2, 1.2 + 0.6 * scale), s) + 2 * h;
    let living = room_dims(RoomType::LivingRoom, rng, scale);
    let (wl, dl) = plan_size(living, rng.chance(0.5), s, h);
    rects[0] = Rect::new(0, 0, wl, dl);
    let margin = cells(1.0, s);
    let yh = rng.range_i32(margin, dl - hall_w - margin);
    links.push((0, hall));

    let others: Vec<usize> = (1..program.len()).filter(|&i| i != hall).collect();
    let east = pick_end_room(program, &others, rng, 3);
    let mut rest: Vec<usize> = others.iter().copied().filter(|&i| Some(i) != east).collect();
    let sizes: Vec<(i32, i32)> = (0..program.len())
        .map(|i| {
            let dims = capped_dims(program[i], rng, scale, 0.95 * living.0 * living.1);
            plan_size(dims, rng.chance(0.5), s, h)
        })
        .collect();
    let rows = split_rows(program, &mut rest, &sizes, rng);

    let mut row_len = [0i32; 2];
    for (r, row) in rows.iter().enumerate() {
        let mut x = wl;
        for &i in row {
            let (w, d) = sizes[i];
            rects[i] = if r == 0 {
                Rect::new(x, yh + hall_w, x + w, yh + hall_w + d)
            } else {
                Rect::new(x, yh - d, x + w, yh)
            };
            x += w;
            links.push((i, hall));
        }
        row_len[r] = x - wl;
    }
    let len = row_len[0].max(row_len[1]).max(cells(2.0, s));
    rects[hall] = Rect::new(wl, yh, wl + len, yh + hall_w);
    if let Some(e) = east {
        let (w, d) = sizes[e];
        let (w, d) = if d < hall_w + 2 * h + cells(1.0, s) { (d, w) } else { (w, d) };
        let y0 = rng.range_i32(yh + hall_w - d, yh);
        rects[e] = Rect::new(wl + len, y0, wl + len + w, y0 + d);
        links.push((e, hall));
    }
    Draft { rects, links }
}

/// Lays out the program around the living room (no hallway).
fn draft_around_living(program: &[RoomType], rng: &mut Rng, s: f64, h: i32, scale: f64) -> Draft {
    let mut rects = vec![Rect::new(0, 0, 0, 0); program.len()];
    let mut links = Vec::new();
    let living = room_dims(RoomType::LivingRoom, rng, scale);
    let (wl, dl) = plan_size(living, rng.chance(0.5), s, h);
    rects[0] = Rect::new(0, 0, wl, dl);
    let others: Vec<usize> = (1..program.len()).collect();
    let east = pick_end_room(program, &others, rng, 2);
    let mut rest: Vec<usize> = others.iter().copied().filter(|&i| Some(i) != east).collect();
    let sizes: Vec<(i32, i32)> = (0..program.len())
        .map(|i| {
            let dims = capped_dims(program[i], rng, scale, 0.95 * living.0 * living.1);
            plan_size(dims, rng.chance(0.5), s, h)
        })
        .collect();
    let rows = split_rows(program, &mut rest, &sizes, rng);
    let need = door_span_cells(s, h);
    for (r, row) in rows.iter().enumerate() {
        let total: i32 = row.iter().map(|&i| sizes[i].0).sum();
        let mut x = if total < wl { rng.range_i32(0, wl - total) } else { 0 };
        let mut prev = None;
        for &i in row {
            let (w, d) = sizes[i];
            rects[i] =
                if r == 0 { Rect::new(x, dl, x + w, dl + d) } else { Rect::new(x, -d, x + w, 0) };
            let overlap = (x + w).min(wl) - x.max(0);
            match prev {
                Some(p) if overlap < need => links.push((i, p)),
                _ => links.push((i, 0)),
            }
            prev = Some(i);
            x += w;
        }
    }
    if let Some(e) = east {
        let (w, d) = sizes[e];
        // The end room must stay within the living room's y-range, clear of both rows.
        let (w, d) = if d > dl { (d, w) } else { (w, d) };
        let (w, d) = if d > dl { (w, dl) } else { (w, d) };
        let y0 = rng.range_i32(0, dl - d);
        rects[e] = Rect::new(wl, y0, wl + w, y0 + d);
        links.push((e, 0));
    }
    Draft { rects, links }
}

/// Maybe chooses a room to close the hub's east end (a bedroom or office preferred).
fn pick_end_room(
    program: &[RoomType],
    others: &[usize],
    rng: &mut Rng,
    min_others: usize,
) -> Option<usize> {
    if others.len() < min_others || !rng.chance(0.55) {
        return None;
    }
    let preferred: Vec<usize> = others
        .iter()
        .copied()
        .filter(|&i| matches!(program[i], RoomType::Bedroom | RoomType::Office))
        .collect();
    rng.pick(&preferred).copied()
}

/// Splits rooms into the north (`0`) and south (`1`) rows: dining room and kitchen first (next
/// to the living room), then the rest, each to the shorter row.
fn split_rows(
    program: &[RoomType],
    rest: &mut [usize],
    sizes: &[(i32, i32)],
    rng: &mut Rng,
) -> [Vec<usize>; 2] {
    rng.shuffle(rest);
    let mut rows: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    let first = rng.below(2) as usize;
    let find = |t| rest.iter().copied().find(|&i| program[i] == t);
    let dining = find(RoomType::DiningRoom);
    let kitchen = find(RoomType::Kitchen);
    match (dining, kitchen) {
        (Some(d), Some(k)) => {
            rows[first].push(d);
            if rng.chance(0.6) {
                rows[first].push(k);
            } else {
                rows[1 - first].push(k);
            }
        }
        (Some(i), None) | (None, Some(i)) => rows[first].push(i),
        (None, None) => {}
    }
    for &i in rest.iter() {
        if Some(i) == dining || Some(i) == kitchen {
            continue;
        }
        let len = |r: &Vec<usize>| r.iter().map(|&j| sizes[j].0).sum::<i32>();
        let r = usize::from(len(&rows[1]) < len(&rows[0]));
        rows[r].push(i);
    }
    rows
}

/// Shortest shared wall (cells) that fits a doorway with its frame and a little wall either side.
fn door_span_cells(s: f64, h: i32) -> i32 {
    cells_up(MIN_DOOR_WIDTH_M, s) + 2 * (h + 1)
}

/// The wall shared by two plan rectangles: `(vertical, line, a, b)` if they touch along a
/// segment of positive length.
fn shared_wall(p: &Rect, q: &Rect) -> Option<(bool, i32, i32, i32)> {
    let (vertical, line) = if p.x1 == q.x0 {
        (true, p.x1)
    } else if q.x1 == p.x0 {
        (true, p.x0)
    } else if p.y1 == q.y0 {
        (false, p.y1)
    } else if q.y1 == p.y0 {
        (false, p.y0)
    } else {
        return None;
    };
    let (a, b) =
        if vertical { (p.y0.max(q.y0), p.y1.min(q.y1)) } else { (p.x0.max(q.x0), p.x1.min(q.x1)) };
    (b > a).then_some((vertical, line, a, b))
}

/// A doorway in the wall shared by `p` and `q`, if it fits.
fn place_door(p: &Rect, q: &Rect, rng: &mut Rng, s: f64, h: i32) -> Option<Opening> {
    let (vertical, line, a, b) = shared_wall(p, q)?;
    let min_w = cells_up(MIN_DOOR_WIDTH_M, s);
    let width = cells_up(rng.uniform(MIN_DOOR_WIDTH_M, 1.0), s).max(min_w);
    // Leave the perpendicular walls, the frame's jambs and (when there is room) 10 cm of wall.
    for (margin, w) in [(cells(0.1, s), width), (0, width), (0, min_w)] {
        let lo = a + h + 1 + margin;
        let hi = b - h - 1 - margin - w;
        if hi < lo {
            continue;
        }
        // Doors sit near a corner more often than not, leaving wall for furniture.
        let near = cells(0.35, s).min(hi - lo);
        let start = match rng.below(4) {
            0 => rng.range_i32(lo, hi),
            1 => rng.range_i32(lo, lo + near),
            2 => rng.range_i32(hi - near, hi),
            _ => lo + (hi - lo) / 2,
        };
        return Some(Opening { vertical, line, a: start, b: start + w });
    }
    None
}

/// Probability of an extra door between two adjacent rooms that are not linked yet.
fn extra_door_chance(a: RoomType, b: RoomType) -> f64 {
    use RoomType::{Bathroom, Bedroom, DiningRoom, Hallway, Kitchen, LivingRoom, Office};
    let (a, b) = if type_rank(a) <= type_rank(b) { (a, b) } else { (b, a) };
    match (a, b) {
        (Kitchen, DiningRoom) => 0.9,
        (LivingRoom, DiningRoom) => 0.7,
        (LivingRoom, Kitchen) => 0.5,
        (LivingRoom | Hallway, Office) | (Hallway, _) => 0.3,
        (Bedroom, Bathroom) => 0.35,
        (LivingRoom, Bedroom) | (DiningRoom | Bedroom, Office) => 0.1,
        _ => 0.0,
    }
}

/// Plans a house: rooms, doors and windows, translated into a grid with a margin.
pub(crate) fn plan_house(program: &[RoomType], seed_rng: &Rng, s: f64) -> Plan {
    const ATTEMPTS: u32 = 6;
    let h = ((0.05 / s).round() as i32).max(1);
    let hall = program.iter().position(|&t| t == RoomType::Hallway);
    let margin = cells(0.2, s) + h;
    let limit = cells(MAX_FOOTPRINT_M, s) - 2 * margin;
    // Shrink the size ranges until the footprint fits; the last try uses minimum sizes, which
    // always fit (10 rooms at minimum size span about 20 m × 12 m).
    let mut attempt = 0;
    loop {
        let mut rng = Rng::stream(seed_rng.clone().next_u64(), u64::from(attempt));
        let scale = 1.0 - f64::from(attempt) / f64::from(ATTEMPTS - 1);
        let draft = match hall {
            Some(hall) => draft_with_hallway(program, hall, &mut rng, s, h, scale),
            None => draft_around_living(program, &mut rng, s, h, scale),
        };
        let bbox = draft.rects.iter().fold(draft.rects[0], |acc, r| acc.union(r));
        if attempt + 1 >= ATTEMPTS || (bbox.width() <= limit && bbox.height() <= limit) {
            return finish_plan(program, &draft, bbox, margin, &mut rng, s, h);
        }
        attempt += 1;
    }
}

/// Translates a draft into the grid (with `margin` cells around `bbox`) and adds doors and
/// windows.
fn finish_plan(
    program: &[RoomType],
    draft: &Draft,
    bbox: Rect,
    margin: i32,
    rng: &mut Rng,
    s: f64,
    h: i32,
) -> Plan {
    let rects: Vec<Rect> =
        draft.rects.iter().map(|r| r.translate(margin - bbox.x0, margin - bbox.y0)).collect();
    let nx = bbox.width() + 2 * margin;
    let ny = bbox.height() + 2 * margin;
    let mut labels = vec![0u16; (nx * ny) as usize];
    for (r, rect) in rects.iter().enumerate() {
        for y in rect.y0..rect.y1 {
            for x in rect.x0..rect.x1 {
                labels[(x + nx * y) as usize] = r as u16 + 1;
            }
        }
    }
    let ceiling = cells(rng.uniform(2.5, 2.8), s);
    let door_height = cells(2.1, s).max(cells_up(2.0, s)).min(ceiling - 2);
    let rooms: Vec<PlanRoom> = program
        .iter()
        .zip(&rects)
        .map(|(&room_type, &rect)| PlanRoom { room_type, rect })
        .collect();
    let mut plan = Plan {
        rooms,
        doors: Vec::new(),
        windows: Vec::new(),
        half_wall: h,
        ceiling,
        door_height,
        nx,
        ny,
        labels,
    };
    add_doors(&mut plan, &draft.links, rng, s);
    add_windows(&mut plan, rng, s);
    plan
}

fn add_doors(plan: &mut Plan, links: &[(usize, usize)], rng: &mut Rng, s: f64) {
    let h = plan.half_wall;
    let mut linked = std::collections::BTreeSet::new();
    for &(a, b) in links {
        let key = (a.min(b), a.max(b));
        if !linked.insert(key) {
            continue;
        }
        // Required doors always fit (the draft checked the shared wall); if rounding ever made
        // one not fit, the connectivity tests would catch it.
        if let Some(opening) = place_door(&plan.rooms[a].rect, &plan.rooms[b].rect, rng, s, h) {
            plan.doors.push(PlanDoor { rooms: key, opening });
        }
    }
    let n = plan.rooms.len();
    let mut doors = vec![0usize; n];
    for d in &plan.doors {
        doors[d.rooms.0] += 1;
        doors[d.rooms.1] += 1;
    }
    // Small rooms (bathrooms, narrow rooms) keep at most two doorways, so that the doorway
    // clearance zones leave room for their furniture.
    let small = |plan: &Plan, r: usize| {
        let i = plan.interior(r);
        plan.rooms[r].room_type == RoomType::Bathroom
            || f64::from(i.width().min(i.height())) * s < 2.6
    };
    for a in 0..n {
        for b in a + 1..n {
            if linked.contains(&(a, b)) {
                continue;
            }
            if (small(plan, a) && doors[a] >= 2) || (small(plan, b) && doors[b] >= 2) {
                continue;
            }
            let p = extra_door_chance(plan.rooms[a].room_type, plan.rooms[b].room_type);
            if p <= 0.0 || !rng.chance(p) {
                continue;
            }
            if let Some(opening) = place_door(&plan.rooms[a].rect, &plan.rooms[b].rect, rng, s, h) {
                linked.insert((a, b));
                doors[a] += 1;
                doors[b] += 1;
                plan.doors.push(PlanDoor { rooms: (a, b), opening });
            }
        }
    }
}

/// Windows in exterior walls: at most one per wall, up to three per room.
fn add_windows(plan: &mut Plan, rng: &mut Rng, s: f64) {
    let h = plan.half_wall;
    let corner = cells(0.35, s) + h;
    for r in 0..plan.rooms.len() {
        let (p, max, z0, z1) = match plan.rooms[r].room_type {
            RoomType::Hallway => (0.3, 1, 0.9, 2.1),
            RoomType::Bathroom => (0.6, 1, 1.4, 2.0),
            RoomType::LivingRoom => (0.8, 3, 0.9, 2.1),
            _ => (0.7, 2, 0.9, 2.1),
        };
        let rect = plan.rooms[r].rect;
        let mut count = 0;
        for side in 0..4 {
            if count >= max || !rng.chance(p) {
                continue;
            }
            // The wall line, the row of columns just outside it, and the span along it.
            let (vertical, line, outside, a, b) = match side {
                0 => (false, rect.y0, rect.y0 - 1, rect.x0, rect.x1),
                1 => (true, rect.x1, rect.x1, rect.y0, rect.y1),
                2 => (false, rect.y1, rect.y1, rect.x0, rect.x1),
                _ => (true, rect.x0, rect.x0 - 1, rect.y0, rect.y1),
            };
            let exterior = |t: i32| {
                let (x, y) = if vertical { (outside, t) } else { (t, outside) };
                plan.label(x, y) == 0
            };
            // The longest exterior run along this wall.
            let (mut best, mut run_start) = ((0, 0), None);
            for t in a..=b {
                let ext = t < b && exterior(t);
                match (ext, run_start) {
                    (true, None) => run_start = Some(t),
                    (false, Some(t0)) => {
                        if t - t0 > best.1 - best.0 {
                            best = (t0, t);
                        }
                        run_start = None;
                    }
                    _ => {}
                }
            }
            let (lo, hi) = (best.0 + corner, best.1 - corner);
            let width = cells(rng.uniform(0.8, 1.6), s).min(hi - lo);
            if width < cells(0.6, s) {
                continue;
            }
            let start = lo
                + (hi - lo - width) / 2
                + rng.range_i32(-(hi - lo - width) / 2, (hi - lo - width) / 2);
            plan.windows.push(PlanWindow {
                room: r,
                opening: Opening { vertical, line, a: start, b: start + width },
                z0: cells(z0, s),
                z1: cells(z1, s).min(plan.ceiling - 2),
            });
            count += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn programs_have_the_required_rooms() {
        for n in 3..=10 {
            for seed in 0..50 {
                let p = room_program(n, &mut Rng::new(seed));
                assert_eq!(p.len(), n as usize, "{p:?}");
                assert_eq!(p[0], RoomType::LivingRoom);
                assert!(p.contains(&RoomType::Bedroom) && p.contains(&RoomType::Bathroom));
                if n >= 6 {
                    assert!(p.contains(&RoomType::Hallway));
                } else if n <= 4 {
                    assert!(!p.contains(&RoomType::Hallway));
                }
            }
        }
    }

    #[test]
    fn rooms_do_not_overlap_and_doors_lie_on_shared_walls() {
        for n in 3..=10 {
            for seed in 0..40 {
                let program = room_program(n, &mut Rng::new(seed));
                let plan = plan_house(&program, &Rng::new(seed), 0.05);
                for (i, a) in plan.rooms.iter().enumerate() {
                    for b in &plan.rooms[i + 1..] {
                        assert!(!a.rect.intersects(&b.rect), "{a:?} {b:?}");
                    }
                }
                assert!(f64::from(plan.nx) * 0.05 <= MAX_FOOTPRINT_M + 1e-9);
                assert!(f64::from(plan.ny) * 0.05 <= MAX_FOOTPRINT_M + 1e-9);
                for d in &plan.doors {
                    assert!(d.opening.b - d.opening.a >= 18);
                    let wall =
                        shared_wall(&plan.rooms[d.rooms.0].rect, &plan.rooms[d.rooms.1].rect);
                    let (vertical, line, a, b) = wall.expect("doors join rooms sharing a wall");
                    assert_eq!((vertical, line), (d.opening.vertical, d.opening.line));
                    assert!(d.opening.a >= a && d.opening.b <= b);
                }
            }
        }
    }
}
