//! The fixed house-like test scene of the benchmark and the tests, and poses on its free floor.

use rememnav_geometry::{AgentPose, Point3};

use crate::category::{Category, RoomType};
use crate::scene::{
    Aabb, DEFAULT_VOXEL_SIZE_M, InstanceId, Material, RoomId, Scene, SceneBuilder, SceneMeta,
    Texture,
};

/// A small deterministic generator (64-bit LCG), so that fixtures need no RNG crate.
#[derive(Debug, Clone)]
struct Lcg(u64);

impl Lcg {
    fn next_f64(&mut self) -> f64 {
        self.0 =
            self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

const fn mat(color: [u8; 3], texture: Texture) -> Material {
    Material::new(color, texture)
}

/// Builds the fixed test house into `b`: rooms, walls with doors and windows, floors, ceiling
/// and furniture.
struct HouseWriter {
    b: SceneBuilder,
    rng: Lcg,
}

fn p(x: f64, y: f64, z: f64) -> Point3 {
    Point3::new(x, y, z)
}

impl HouseWriter {
    fn boxed(&mut self, id: InstanceId, m: Material, min: [f64; 3], max: [f64; 3]) {
        self.b.fill_box(id, m, p(min[0], min[1], min[2]), p(max[0], max[1], max[2]));
    }

    /// A piece of furniture of footprint `w × d` at `(x, y)` (min corner), if the floor there is
    /// free; `parts` are boxes relative to the min corner. Returns whether it was placed.
    fn furniture(
        &mut self,
        category: Category,
        room: RoomId,
        at: [f64; 2],
        size: [f64; 2],
        parts: &[(Material, [f64; 3], [f64; 3])],
    ) -> bool {
        let [x, y] = at;
        let height = parts.iter().map(|(_, _, hi)| hi[2]).fold(0.0, f64::max);
        if self.b.is_box_occupied(p(x, y, 0.0), p(x + size[0], y + size[1], height.max(0.05))) {
            return false;
        }
        let id = self.b.add_object(category, Some(room));
        for (m, lo, hi) in parts {
            self.boxed(id, *m, [x + lo[0], y + lo[1], lo[2]], [x + hi[0], y + hi[1], hi[2]]);
        }
        true
    }
}

/// Legs of a `w × d` piece `h` high, one voxel thick.
fn legs(m: Material, w: f64, d: f64, h: f64) -> [(Material, [f64; 3], [f64; 3]); 4] {
    let t = DEFAULT_VOXEL_SIZE_M;
    [
        (m, [0.0, 0.0, 0.0], [t, t, h]),
        (m, [w - t, 0.0, 0.0], [w, t, h]),
        (m, [0.0, d - t, 0.0], [t, d, h]),
        (m, [w - t, d - t, 0.0], [w, d, h]),
    ]
}

/// A fixed house-like scene for tests and benchmarks (not the procedural house generator):
/// 15 m × 12 m × 2.75 m at 5 cm, six rooms in a 3 × 2 layout behind 20 cm outer and 10 cm inner
/// walls with door gaps, two windows, a floor slab just below `z = 0` (wood, tile or carpet by
/// room), a ceiling, and about 45 pieces of furniture of every texture, including one-voxel
/// legs, chair backs, pictures and rugs. `seed` jitters the furniture.
pub fn synthetic_house(seed: u64) -> Scene {
    let meta = SceneMeta {
        name: format!("synthetic-house-{seed}"),
        seed: Some(seed),
        generator: "rememnav-sim render_bench::synthetic_house".into(),
    };
    let b = SceneBuilder::new(meta, [15.0, 12.0, 2.75], DEFAULT_VOXEL_SIZE_M)
        .unwrap_or_else(|_| unreachable!("a 15 m × 12 m × 2.75 m grid is within the limits"));
    let mut h = HouseWriter { b, rng: Lcg(seed ^ 0x5eed_0f40_17e5) };
    let (x0, x1, x2, x3) = (0.2, 6.0, 10.5, 14.8);
    let (y0, y1, y2) = (0.2, 5.5, 11.8);
    let (wall_in, ceil_z, top) = (0.1, 2.65, 2.75);
    let rooms = [
        (RoomType::LivingRoom, [x0, y0], [x1, y1]),
        (RoomType::DiningRoom, [x1 + wall_in, y0], [x2, y1]),
        (RoomType::Kitchen, [x2 + wall_in, y0], [x3, y1]),
        (RoomType::Bedroom, [x0, y1 + wall_in], [x1, y2]),
        (RoomType::Office, [x1 + wall_in, y1 + wall_in], [x2, y2]),
        (RoomType::Bathroom, [x2 + wall_in, y1 + wall_in], [x3, y2]),
    ];
    let floors = [
        mat([150, 105, 68], Texture::Wood),
        mat([128, 92, 60], Texture::Wood),
        mat([205, 205, 198], Texture::Tile),
        mat([120, 130, 150], Texture::Fabric),
        mat([160, 120, 80], Texture::Wood),
        mat([225, 228, 232], Texture::Tile),
    ];
    let room_ids: Vec<RoomId> = rooms
        .iter()
        .map(|(t, lo, hi)| {
            h.b.add_room(*t, Aabb::from_corners(p(lo[0], lo[1], 0.0), p(hi[0], hi[1], ceil_z)))
        })
        .collect();
    // Floors (one object per room, under the room and its walls) and the ceiling.
    for (i, (_, lo, hi)) in rooms.iter().enumerate() {
        let id = h.b.add_object(Category::Floor, Some(room_ids[i]));
        let (ax, ay) = (
            if lo[0] < 1.0 { 0.0 } else { lo[0] - wall_in },
            if lo[1] < 1.0 { 0.0 } else { lo[1] - wall_in },
        );
        let (bx, by) =
            (if hi[0] > 14.0 { 15.0 } else { hi[0] }, if hi[1] > 11.0 { 12.0 } else { hi[1] });
        h.boxed(id, floors[i], [ax, ay, -0.05], [bx, by, 0.0]);
    }
    let ceiling = h.b.add_object(Category::Ceiling, None);
    h.boxed(ceiling, mat([236, 234, 228], Texture::Paint), [0.0, 0.0, ceil_z], [15.0, 12.0, top]);
    // Walls.
    let outer = mat([214, 206, 190], Texture::Paint);
    let inner = mat([196, 200, 188], Texture::Paint);
    let wall = h.b.add_object(Category::Wall, None);
    h.boxed(wall, outer, [0.0, 0.0, 0.0], [15.0, y0, ceil_z]);
    h.boxed(wall, outer, [0.0, y2, 0.0], [15.0, 12.0, ceil_z]);
    h.boxed(wall, outer, [0.0, 0.0, 0.0], [x0, 12.0, ceil_z]);
    h.boxed(wall, outer, [x3, 0.0, 0.0], [15.0, 12.0, ceil_z]);
    let walls_in = h.b.add_object(Category::Wall, None);
    h.boxed(walls_in, inner, [x1, y0, 0.0], [x1 + wall_in, y2, ceil_z]);
    h.boxed(walls_in, inner, [x2, y0, 0.0], [x2 + wall_in, y2, ceil_z]);
    h.boxed(walls_in, inner, [x0, y1, 0.0], [x3, y1 + wall_in, ceil_z]);
    // Door gaps 0.9 m × 2.1 m (with a one-voxel wooden frame), one per wall segment.
    let frame = mat([110, 80, 55], Texture::Wood);
    let doors: [([f64; 2], [f64; 2]); 7] = [
        ([x1, 2.0], [x1 + wall_in, 2.9]),
        ([x2, 3.2], [x2 + wall_in, 4.1]),
        ([x1, 8.0], [x1 + wall_in, 8.9]),
        ([x2, 7.1], [x2 + wall_in, 8.0]),
        ([3.5, y1], [4.4, y1 + wall_in]),
        ([8.2, y1], [9.1, y1 + wall_in]),
        ([12.0, y1], [12.9, y1 + wall_in]),
    ];
    for (lo, hi) in doors {
        let id = h.b.add_object(Category::Door, None);
        h.boxed(id, frame, [lo[0], lo[1], 0.0], [hi[0], hi[1], 2.2]);
        h.b.clear_box(p(lo[0], lo[1], 0.0), p(hi[0], hi[1], 2.1));
        let (lx, ly) = (
            if hi[0] - lo[0] < 0.2 { lo[0] } else { lo[0] + 0.05 },
            if hi[1] - lo[1] < 0.2 { lo[1] } else { lo[1] + 0.05 },
        );
        let (ux, uy) = (
            if hi[0] - lo[0] < 0.2 { hi[0] } else { hi[0] - 0.05 },
            if hi[1] - lo[1] < 0.2 { hi[1] } else { hi[1] - 0.05 },
        );
        h.b.clear_box(p(lx, ly, 0.0), p(ux, uy, 2.15));
    }
    // Windows: a hole through the outer wall with a one-voxel glass pane in the middle.
    let glass = mat([120, 150, 170], Texture::Glass);
    for (lo, hi, pane) in [
        ([2.0, 0.0], [4.0, y0], ([2.0, 0.1], [4.0, 0.15])),
        ([7.0, y2], [9.5, 12.0], ([7.0, 11.9], [9.5, 11.95])),
    ] {
        h.b.clear_box(p(lo[0], lo[1], 0.9), p(hi[0], hi[1], 2.1));
        let id = h.b.add_object(Category::Window, None);
        h.boxed(id, glass, [pane.0[0], pane.0[1], 0.9], [pane.1[0], pane.1[1], 2.1]);
    }
    furnish(&mut h, &rooms, &room_ids);
    h.b.finish()
}

/// Furniture of every room, jittered by the writer's generator.
#[allow(clippy::too_many_lines, reason = "a flat list of hand-placed furniture reads best")]
fn furnish(h: &mut HouseWriter, rooms: &[(RoomType, [f64; 2], [f64; 2]); 6], ids: &[RoomId]) {
    let wood = mat([140, 98, 62], Texture::Wood);
    let dark_wood = mat([92, 64, 44], Texture::Wood);
    let light_wood = mat([190, 160, 120], Texture::Wood);
    let sofa_fabric = mat([70, 95, 140], Texture::Fabric);
    let red_fabric = mat([150, 60, 55], Texture::Fabric);
    let bedding = mat([230, 228, 220], Texture::Fabric);
    let blanket = mat([110, 140, 100], Texture::Fabric);
    let leaf = mat([60, 120, 50], Texture::Leaf);
    let pot = mat([170, 90, 60], Texture::Ceramic);
    let ceramic = mat([240, 240, 240], Texture::Ceramic);
    let screen = mat([25, 28, 32], Texture::Glass);
    let metal = mat([170, 172, 176], Texture::Metal);
    let stone = mat([120, 118, 112], Texture::Stone);
    let rug = mat([160, 70, 60], Texture::Fabric);
    let t = DEFAULT_VOXEL_SIZE_M;
    for (r, (kind, lo, hi)) in rooms.iter().enumerate() {
        let room = ids[r];
        let j = |h: &mut HouseWriter| h.rng.range(-0.2, 0.2);
        let (lx, ly, ux, uy) = (lo[0], lo[1], hi[0], hi[1]);
        let mut pictures = vec![];
        match kind {
            RoomType::LivingRoom => {
                let dx = j(h);
                h.furniture(
                    Category::Rug,
                    room,
                    [1.8 + dx, 1.6],
                    [2.2, 1.6],
                    &[(rug, [0.0; 3], [2.2, 1.6, t])],
                );
                let mut sofa = vec![
                    (sofa_fabric, [0.0, 0.0, 0.0], [2.0, 0.9, 0.42]),
                    (sofa_fabric, [0.0, 0.7, 0.42], [2.0, 0.9, 0.85]),
                ];
                sofa.push((sofa_fabric, [0.0, 0.0, 0.42], [0.2, 0.7, 0.62]));
                sofa.push((sofa_fabric, [1.8, 0.0, 0.42], [2.0, 0.7, 0.62]));
                h.furniture(Category::Sofa, room, [1.9 + dx, uy - 1.1], [2.0, 0.9], &sofa);
                let mut table = vec![(light_wood, [0.0, 0.0, 0.35], [1.2, 0.6, 0.4])];
                table.extend(legs(light_wood, 1.2, 0.6, 0.35));
                h.furniture(Category::Table, room, [2.3 + dx, 2.0], [1.2, 0.6], &table);
                h.furniture(
                    Category::Cabinet,
                    room,
                    [1.9 + dx, ly + 0.05],
                    [1.6, 0.45],
                    &[(dark_wood, [0.0; 3], [1.6, 0.45, 0.5])],
                );
                h.furniture(
                    Category::TvMonitor,
                    room,
                    [2.2 + dx, ly + 0.2],
                    [1.0, 0.05],
                    &[(screen, [0.0, 0.0, 0.5], [1.0, 0.05, 1.1])],
                );
                h.furniture(
                    Category::Plant,
                    room,
                    [lx + 0.2, ly + 0.2],
                    [0.6, 0.6],
                    &[
                        (pot, [0.15, 0.15, 0.0], [0.45, 0.45, 0.35]),
                        (leaf, [0.0, 0.0, 0.35], [0.6, 0.6, 1.1]),
                    ],
                );
                let cy = 2.6 + j(h);
                h.furniture(
                    Category::Chair,
                    room,
                    [lx + 0.4, cy],
                    [0.8, 0.8],
                    &[
                        (red_fabric, [0.0; 3], [0.8, 0.8, 0.4]),
                        (red_fabric, [0.0, 0.0, 0.4], [0.2, 0.8, 0.85]),
                    ],
                );
                h.furniture(
                    Category::Shelving,
                    room,
                    [ux - 0.4, 1.0],
                    [0.35, 1.2],
                    &shelf(wood, 0.35, 1.2, 1.9),
                );
                h.furniture(
                    Category::Lamp,
                    room,
                    [ux - 0.6, uy - 0.6],
                    [0.4, 0.4],
                    &[
                        (metal, [0.15, 0.15, 0.0], [0.2, 0.2, 1.5]),
                        (bedding, [0.0, 0.0, 1.5], [0.4, 0.4, 1.8]),
                        (metal, [0.05, 0.05, 0.0], [0.3, 0.3, t]),
                    ],
                );
                pictures.push(([lx, 3.0], true));
            }
            RoomType::DiningRoom => {
                let (cx, cy) = (lx + 1.5 + j(h), ly + 1.8 + j(h));
                let mut table = vec![(wood, [0.0, 0.0, 0.7], [1.6, 0.9, 0.75])];
                table.extend(legs(wood, 1.6, 0.9, 0.7));
                h.furniture(Category::Table, room, [cx, cy], [1.6, 0.9], &table);
                for (dx, dy, back) in
                    [(0.2, -0.55, 0), (0.95, -0.55, 0), (0.2, 1.0, 1), (0.95, 1.0, 1)]
                {
                    h.furniture(
                        Category::Chair,
                        room,
                        [cx + dx, cy + dy],
                        [0.45, 0.45],
                        &chair(dark_wood, back),
                    );
                }
                h.furniture(
                    Category::Cabinet,
                    room,
                    [ux - 0.5, ly + 0.4],
                    [0.45, 1.4],
                    &[(dark_wood, [0.0; 3], [0.45, 1.4, 0.9])],
                );
                h.furniture(
                    Category::Plant,
                    room,
                    [ux - 0.7, uy - 0.7],
                    [0.5, 0.5],
                    &[
                        (pot, [0.1, 0.1, 0.0], [0.4, 0.4, 0.3]),
                        (leaf, [0.0, 0.0, 0.3], [0.5, 0.5, 1.3]),
                    ],
                );
                pictures.push(([ux, 2.0], false));
            }
            RoomType::Kitchen => {
                let counter = [
                    (wood, [0.0, 0.0, 0.0], [3.0, 0.6, 0.86]),
                    (stone, [0.0, 0.0, 0.86], [3.0, 0.6, 0.9]),
                ];
                h.furniture(Category::Counter, room, [lx + 0.3, uy - 0.6], [3.0, 0.6], &counter);
                h.furniture(
                    Category::Refrigerator,
                    room,
                    [ux - 0.75, ly + 0.1],
                    [0.7, 0.7],
                    &[(metal, [0.0; 3], [0.7, 0.7, 1.8])],
                );
                h.furniture(
                    Category::Stove,
                    room,
                    [ux - 1.45, ly + 0.1],
                    [0.6, 0.6],
                    &[
                        (metal, [0.0; 3], [0.6, 0.6, 0.9]),
                        (screen, [0.05, 0.05, 0.9], [0.55, 0.55, 0.9 + t]),
                    ],
                );
                h.furniture(
                    Category::Sink,
                    room,
                    [lx + 1.2, uy - 0.55],
                    [0.5, 0.4],
                    &[(ceramic, [0.0, 0.0, 0.9], [0.5, 0.4, 1.0])],
                );
                let mut table = vec![(light_wood, [0.0, 0.0, 0.7], [1.0, 1.0, 0.75])];
                table.extend(legs(light_wood, 1.0, 1.0, 0.7));
                let (tx, ty) = (lx + 1.3 + j(h), ly + 1.6 + j(h));
                h.furniture(Category::Table, room, [tx, ty], [1.0, 1.0], &table);
                for dx in [0.0, 0.55] {
                    let mut stool = vec![(metal, [0.0, 0.0, 0.6], [0.35, 0.35, 0.65])];
                    stool.extend(legs(metal, 0.35, 0.35, 0.6));
                    h.furniture(Category::Stool, room, [tx + dx, ty - 0.6], [0.35, 0.35], &stool);
                }
            }
            RoomType::Bedroom => {
                let bx = lx + 1.5 + j(h);
                let bed = [
                    (dark_wood, [0.0, 0.0, 0.0], [1.6, 2.0, 0.35]),
                    (bedding, [0.05, 0.05, 0.35], [1.55, 1.95, 0.55]),
                    (blanket, [0.05, 0.05, 0.55], [1.55, 1.3, 0.6]),
                    (bedding, [0.15, 1.5, 0.55], [1.45, 1.85, 0.7]),
                    (dark_wood, [0.0, 1.95, 0.0], [1.6, 2.0, 1.0]),
                ];
                h.furniture(Category::Bed, room, [bx, uy - 2.0], [1.6, 2.0], &bed);
                h.furniture(
                    Category::Nightstand,
                    room,
                    [bx - 0.55, uy - 0.45],
                    [0.45, 0.4],
                    &[(wood, [0.0; 3], [0.45, 0.4, 0.5])],
                );
                h.furniture(
                    Category::Lamp,
                    room,
                    [bx - 0.45, uy - 0.35],
                    [0.25, 0.25],
                    &[
                        (metal, [0.1, 0.1, 0.5], [0.15, 0.15, 0.75]),
                        (bedding, [0.0, 0.0, 0.75], [0.25, 0.25, 0.95]),
                    ],
                );
                h.furniture(
                    Category::Nightstand,
                    room,
                    [bx + 1.7, uy - 0.45],
                    [0.45, 0.4],
                    &[(wood, [0.0; 3], [0.45, 0.4, 0.5])],
                );
                h.furniture(
                    Category::ChestOfDrawers,
                    room,
                    [ux - 0.55, ly + 1.0],
                    [0.5, 1.2],
                    &[(light_wood, [0.0; 3], [0.5, 1.2, 0.9])],
                );
                h.furniture(
                    Category::Cabinet,
                    room,
                    [lx + 0.1, ly + 0.6],
                    [0.6, 1.6],
                    &[(wood, [0.0; 3], [0.6, 1.6, 2.1])],
                );
                h.furniture(
                    Category::Rug,
                    room,
                    [bx - 0.3, uy - 3.3],
                    [2.2, 1.2],
                    &[(mat([200, 180, 140], Texture::Fabric), [0.0; 3], [2.2, 1.2, t])],
                );
                pictures.push(([ux, 8.5], false));
            }
            RoomType::Office => {
                let mut desk = vec![(light_wood, [0.0, 0.0, 0.72], [1.4, 0.7, 0.76])];
                desk.extend(legs(metal, 1.4, 0.7, 0.72));
                let dx = lx + 0.8 + j(h);
                h.furniture(Category::Desk, room, [dx, uy - 0.75], [1.4, 0.7], &desk);
                h.furniture(
                    Category::TvMonitor,
                    room,
                    [dx + 0.4, uy - 0.3],
                    [0.6, 0.05],
                    &[
                        (screen, [0.0, 0.0, 0.9], [0.6, 0.05, 1.25]),
                        (metal, [0.25, 0.0, 0.76], [0.35, 0.05, 0.9]),
                    ],
                );
                h.furniture(
                    Category::Chair,
                    room,
                    [dx + 0.45, uy - 1.35],
                    [0.45, 0.45],
                    &chair(metal, 0),
                );
                h.furniture(
                    Category::Shelving,
                    room,
                    [ux - 0.4, ly + 0.8],
                    [0.35, 1.6],
                    &shelf(dark_wood, 0.35, 1.6, 2.0),
                );
                h.furniture(
                    Category::Plant,
                    room,
                    [lx + 0.2, ly + 0.3],
                    [0.4, 0.4],
                    &[
                        (pot, [0.1, 0.1, 0.0], [0.3, 0.3, 0.25]),
                        (leaf, [0.0, 0.0, 0.25], [0.4, 0.4, 0.8]),
                    ],
                );
                h.furniture(
                    Category::Seating,
                    room,
                    [lx + 1.2, ly + 0.3],
                    [1.2, 0.45],
                    &[(red_fabric, [0.0; 3], [1.2, 0.45, 0.45])],
                );
                pictures.push(([lx, 7.5], true));
            }
            RoomType::Bathroom | RoomType::Hallway => {
                h.furniture(
                    Category::Toilet,
                    room,
                    [ux - 0.75, uy - 0.8],
                    [0.4, 0.7],
                    &[
                        (ceramic, [0.0, 0.0, 0.0], [0.4, 0.55, 0.42]),
                        (ceramic, [0.0, 0.5, 0.42], [0.4, 0.7, 0.8]),
                    ],
                );
                h.furniture(
                    Category::Bathtub,
                    room,
                    [lx + 0.05, uy - 0.8],
                    [1.7, 0.75],
                    &[(ceramic, [0.0; 3], [1.7, 0.75, 0.55])],
                );
                h.furniture(
                    Category::Sink,
                    room,
                    [ux - 0.55, ly + 1.0],
                    [0.5, 0.6],
                    &[
                        (light_wood, [0.0; 3], [0.5, 0.6, 0.8]),
                        (ceramic, [0.0, 0.0, 0.8], [0.5, 0.6, 0.9]),
                    ],
                );
                h.furniture(
                    Category::Towel,
                    room,
                    [ux - 0.05, ly + 2.2],
                    [0.05, 0.5],
                    &[(mat([90, 160, 170], Texture::Fabric), [0.0, 0.0, 0.9], [t, 0.5, 1.5])],
                );
                h.furniture(
                    Category::Shower,
                    room,
                    [ux - 1.05, ly + 0.05],
                    [1.0, 0.9],
                    &[
                        (glass_pane(), [0.0, 0.85, 0.0], [1.0, 0.9, 2.0]),
                        (ceramic, [0.0, 0.0, 0.0], [1.0, 0.85, t]),
                    ],
                );
            }
        }
        for ([x, y], on_low_x) in pictures {
            let color = [[180, 60, 50], [50, 110, 160], [200, 170, 60]][r % 3];
            let id = h.b.add_object(Category::Picture, Some(room));
            let (a, b) = if on_low_x { (x, x + t) } else { (x - t, x) };
            h.boxed(id, mat(color, Texture::Paint), [a, y, 1.3], [b, y + 0.8, 1.85]);
        }
    }
}

fn glass_pane() -> Material {
    mat([150, 180, 190], Texture::Glass)
}

/// A chair 0.45 m wide: seat at 0.45 m, one-voxel legs and a one-voxel back at the `back` side
/// (0 = +y side, 1 = −y side).
fn chair(m: Material, back: u8) -> Vec<(Material, [f64; 3], [f64; 3])> {
    let t = DEFAULT_VOXEL_SIZE_M;
    let mut parts = vec![(m, [0.0, 0.0, 0.42], [0.45, 0.45, 0.47])];
    parts.extend(legs(m, 0.45, 0.45, 0.42));
    let (y0, y1) = if back == 0 { (0.45 - t, 0.45) } else { (0.0, t) };
    parts.push((m, [0.0, y0, 0.47], [0.45, y1, 0.9]));
    parts
}

/// Open shelving `w × d × h`: sides, a back and boards every 0.4 m.
fn shelf(m: Material, w: f64, d: f64, h: f64) -> Vec<(Material, [f64; 3], [f64; 3])> {
    let t = DEFAULT_VOXEL_SIZE_M;
    let mut parts = vec![
        (m, [0.0, 0.0, 0.0], [w, t, h]),
        (m, [0.0, d - t, 0.0], [w, d, h]),
        (m, [w - t, 0.0, 0.0], [w, d, h]),
    ];
    let mut z = 0.0;
    while z < h {
        parts.push((m, [0.0, 0.0, z], [w, d, z + t]));
        z += 0.4;
    }
    parts
}

/// `count` poses spread over the free floor of `scene` (deterministic in `seed`): positions
/// inside rooms with 30 cm of clearance from 0 to 1.2 m height, headings uniform.
pub fn free_floor_poses(scene: &Scene, count: usize, seed: u64) -> Vec<AgentPose> {
    let mut rng = Lcg(seed ^ 0x00f1_00f1_ab1e);
    let b = scene.grid().bounds();
    let mut poses = Vec::with_capacity(count);
    let grid = scene.grid();
    for _ in 0..count.saturating_mul(200) {
        if poses.len() == count {
            break;
        }
        let x = rng.range(b.min.x, b.max.x);
        let y = rng.range(b.min.y, b.max.y);
        let yaw = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
        let at = p(x, y, 0.0);
        if scene.room_at(&at).is_none() {
            continue;
        }
        let [(i0, i1), (j0, j1), (k0, k1)] =
            grid.index_range(&p(x - 0.3, y - 0.3, 0.0), &p(x + 0.3, y + 0.3, 1.2));
        let blocked =
            (k0..k1).any(|k| (j0..j1).any(|j| (i0..i1).any(|i| grid.is_occupied(i, j, k))));
        if !blocked && let Ok(pose) = AgentPose::new(at, yaw) {
            poses.push(pose);
        }
    }
    poses
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_synthetic_house_is_house_sized_and_furnished() {
        let scene = synthetic_house(7);
        let furniture = scene.objects().iter().filter(|o| !o.category.is_structure()).count();
        eprintln!("{furniture} pieces of furniture, {} objects", scene.objects().len());
        assert!((30..=60).contains(&furniture), "{furniture} pieces of furniture");
        assert_eq!(scene.rooms().len(), 6);
        let b = scene.grid().bounds();
        assert!((b.max.x - b.min.x - 15.0).abs() < 1e-9 && (b.max.y - b.min.y - 12.0).abs() < 1e-9);
        // Thin objects: pictures are one voxel thick.
        assert!(scene.objects_of(Category::Picture).all(|o| {
            let [x, y, _] = o.aabb.size();
            x.min(y) < DEFAULT_VOXEL_SIZE_M + 1e-9
        }));
        let poses = free_floor_poses(&scene, 20, 1);
        assert_eq!(poses.len(), 20);
        assert_eq!(poses, free_floor_poses(&scene, 20, 1));
        assert_eq!(synthetic_house(7), scene);
    }
}
