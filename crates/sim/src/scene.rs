//! Voxel scenes: the grid, the surfaces its voxels are made of, and the object and room tables.

use std::collections::BTreeMap;

use rememnav_geometry::{Point3, Real};
use serde::{Deserialize, Serialize};

use crate::category::{Category, RoomType};
use crate::error::SimError;

/// Default voxel edge length, 5 cm.
pub const DEFAULT_VOXEL_SIZE_M: Real = 0.05;

/// Most cells a grid may have (a 30 m × 30 m × 3 m house at 5 cm is 21.6 M cells).
pub const MAX_CELLS: u64 = 1 << 28;

/// Most cells along one axis.
pub const MAX_SIDE_CELLS: u32 = 8192;

/// Smallest voxel edge accepted, 1 mm.
pub const MIN_VOXEL_SIZE_M: Real = 1e-3;

/// Largest voxel edge accepted, 10 m.
pub const MAX_VOXEL_SIZE_M: Real = 10.0;

/// Largest magnitude of any coordinate of a scene (grid origin, object and room boxes), 1000 km:
/// far beyond any building, small enough that sums of coordinates stay exact to the millimetre.
pub const MAX_COORDINATE_M: Real = 1e6;

/// Most palette entries: cell values are `u16` and `0` means empty.
pub const MAX_PALETTE_ENTRIES: usize = 65_534;

/// Most object instances in a scene.
pub const MAX_OBJECTS: usize = 65_535;

/// Most rooms in a scene.
pub const MAX_ROOMS: usize = 4_096;

/// Longest scene name or generator string, bytes.
pub const MAX_NAME_BYTES: usize = 1_024;

/// The id of an object instance; `InstanceId(0)` means "nothing" (no hit) in semantic images.
///
/// Ids of a scene are `1..=objects().len()`, in the order of [`Scene::objects`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct InstanceId(pub u32);

impl InstanceId {
    /// The "no instance" id used for pixels that hit nothing.
    pub const NONE: InstanceId = InstanceId(0);
}

/// The id of a room; ids of a scene are `0..rooms().len()`, in the order of [`Scene::rooms`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct RoomId(pub u16);

/// An axis-aligned box in the world frame (metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Minimum corner.
    pub min: Point3,
    /// Maximum corner.
    pub max: Point3,
}

impl Aabb {
    /// A box from two corners (any order per axis).
    pub fn from_corners(a: Point3, b: Point3) -> Self {
        Self { min: a.inf(&b), max: a.sup(&b) }
    }

    /// The centre.
    pub fn center(&self) -> Point3 {
        nalgebra_center(&self.min, &self.max)
    }

    /// Edge lengths.
    pub fn size(&self) -> [Real; 3] {
        [self.max.x - self.min.x, self.max.y - self.min.y, self.max.z - self.min.z]
    }

    /// Whether `p` lies inside the box's xy footprint (min inclusive, max exclusive).
    pub fn contains_xy(&self, p: &Point3) -> bool {
        p.x >= self.min.x && p.x < self.max.x && p.y >= self.min.y && p.y < self.max.y
    }

    /// Whether `p` lies inside the box (min inclusive, max exclusive).
    pub fn contains(&self, p: &Point3) -> bool {
        self.contains_xy(p) && p.z >= self.min.z && p.z < self.max.z
    }

    /// The smallest box containing both.
    #[must_use]
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.inf(&other.min), max: self.max.sup(&other.max) }
    }
}

fn nalgebra_center(a: &Point3, b: &Point3) -> Point3 {
    Point3::from((a.coords + b.coords) / 2.0)
}

/// How a surface's colour varies from voxel to voxel, and how it reflects light.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Texture {
    /// Painted plaster: very subtle variation.
    Paint,
    /// Wood grain: streaks along one axis.
    Wood,
    /// Upholstery and bedding: soft noise.
    Fabric,
    /// Floor or wall tiles: a grout grid.
    Tile,
    /// Stone or concrete: coarse noise.
    Stone,
    /// Leaves: strong dark/light noise.
    Leaf,
    /// A glossy screen or glass.
    Glass,
    /// Brushed metal.
    Metal,
    /// Glazed ceramic (toilets, sinks, bathtubs).
    Ceramic,
}

impl Texture {
    /// Every texture.
    pub const ALL: [Texture; 9] = [
        Texture::Paint,
        Texture::Wood,
        Texture::Fabric,
        Texture::Tile,
        Texture::Stone,
        Texture::Leaf,
        Texture::Glass,
        Texture::Metal,
        Texture::Ceramic,
    ];
}

/// A material: base colour (sRGB) and texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Material {
    /// Base colour, sRGB 0–255.
    pub color: [u8; 3],
    /// Texture.
    pub texture: Texture,
}

impl Material {
    /// A material.
    pub const fn new(color: [u8; 3], texture: Texture) -> Self {
        Self { color, texture }
    }
}

/// What an occupied voxel is made of: which object instance, with which material.
///
/// A scene keeps a palette of surfaces and each voxel stores an index into it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Surface {
    /// The object instance the voxel belongs to.
    pub instance: InstanceId,
    /// Its material.
    pub material: Material,
}

/// One row of the object table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectInfo {
    /// Instance id (as in semantic images).
    pub id: InstanceId,
    /// Category.
    pub category: Category,
    /// The room the object stands in, if any (walls between rooms have none).
    pub room: Option<RoomId>,
    /// Bounding box of the object's voxels (metres).
    pub aabb: Aabb,
    /// Number of voxels.
    pub voxel_count: u32,
}

/// One row of the room table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoomInfo {
    /// Room id.
    pub id: RoomId,
    /// What the room is.
    pub room_type: RoomType,
    /// The room's interior: floor footprint (inside the walls) from floor to ceiling.
    pub aabb: Aabb,
}

/// Where a scene came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneMeta {
    /// A short name, e.g. `"house-0042"`.
    pub name: String,
    /// The generator seed, when the scene was generated.
    pub seed: Option<u64>,
    /// The generator and its version, e.g. `"rememnav-house/1"`, or what built the scene.
    pub generator: String,
}

/// A dense voxel grid of palette indices (`0` = empty, `n` = palette entry `n − 1`).
///
/// Voxel `(i, j, k)` spans `[origin + (i, j, k)·s, origin + (i+1, j+1, k+1)·s)` with `s` the voxel
/// size; `i` runs along world +X, `j` along +Y, `k` along +Z. Cells are stored x-fastest:
/// `index = i + nx·(j + ny·k)`.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelGrid {
    voxel_size_m: Real,
    origin: Point3,
    dims: [u32; 3],
    cells: Vec<u16>,
}

impl VoxelGrid {
    /// An empty grid.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a voxel size outside
    /// [`MIN_VOXEL_SIZE_M`]`..=`[`MAX_VOXEL_SIZE_M`], an origin that is not finite or beyond
    /// [`MAX_COORDINATE_M`], or a grid with a zero side, more than [`MAX_SIDE_CELLS`] along an
    /// axis or more than [`MAX_CELLS`] cells.
    pub fn new(voxel_size_m: Real, origin: Point3, dims: [u32; 3]) -> Result<Self, SimError> {
        let len = check_grid(voxel_size_m, &origin, dims)?;
        Ok(Self { voxel_size_m, origin, dims, cells: vec![0; len] })
    }

    /// A grid from its cells (x-fastest), as read from a file.
    ///
    /// # Errors
    /// As [`VoxelGrid::new`], and when `cells` does not have `nx·ny·nz` entries.
    pub fn from_cells(
        voxel_size_m: Real,
        origin: Point3,
        dims: [u32; 3],
        cells: Vec<u16>,
    ) -> Result<Self, SimError> {
        let len = check_grid(voxel_size_m, &origin, dims)?;
        if cells.len() != len {
            return Err(SimError::InvalidParameter {
                field: "cells",
                reason: format!("has {} entries, expected {len} for dims {dims:?}", cells.len()),
            });
        }
        Ok(Self { voxel_size_m, origin, dims, cells })
    }

    /// Voxel edge length (metres).
    pub fn voxel_size_m(&self) -> Real {
        self.voxel_size_m
    }

    /// World position of the minimum corner of voxel `(0, 0, 0)`.
    pub fn origin(&self) -> Point3 {
        self.origin
    }

    /// Number of voxels along x, y, z.
    pub fn dims(&self) -> [u32; 3] {
        self.dims
    }

    /// The world box covered by the grid.
    pub fn bounds(&self) -> Aabb {
        let s = self.voxel_size_m;
        let [nx, ny, nz] = self.dims;
        Aabb {
            min: self.origin,
            max: self.origin
                + rememnav_geometry::Vec3::new(
                    Real::from(nx) * s,
                    Real::from(ny) * s,
                    Real::from(nz) * s,
                ),
        }
    }

    /// All cells, x-fastest.
    pub fn cells(&self) -> &[u16] {
        &self.cells
    }

    /// Linear index of voxel `(i, j, k)`, or `None` outside the grid.
    pub fn linear_index(&self, i: i64, j: i64, k: i64) -> Option<usize> {
        let [nx, ny, nz] = self.dims.map(i64::from);
        (i >= 0 && j >= 0 && k >= 0 && i < nx && j < ny && k < nz)
            .then(|| (i + nx * (j + ny * k)) as usize)
    }

    /// The palette index stored at voxel `(i, j, k)` (`0` = empty, also outside the grid).
    pub fn get(&self, i: i64, j: i64, k: i64) -> u16 {
        self.linear_index(i, j, k).map_or(0, |idx| self.cells[idx])
    }

    /// Whether voxel `(i, j, k)` is occupied.
    pub fn is_occupied(&self, i: i64, j: i64, k: i64) -> bool {
        self.get(i, j, k) != 0
    }

    /// Stores a palette index at voxel `(i, j, k)`; ignored outside the grid.
    pub fn set(&mut self, i: i64, j: i64, k: i64, value: u16) {
        if let Some(idx) = self.linear_index(i, j, k) {
            self.cells[idx] = value;
        }
    }

    /// The voxel containing world point `p` (it may be outside the grid).
    pub fn voxel_of(&self, p: &Point3) -> [i64; 3] {
        let s = self.voxel_size_m;
        [
            ((p.x - self.origin.x) / s).floor() as i64,
            ((p.y - self.origin.y) / s).floor() as i64,
            ((p.z - self.origin.z) / s).floor() as i64,
        ]
    }

    /// World position of the centre of voxel `(i, j, k)`.
    pub fn voxel_center(&self, i: i64, j: i64, k: i64) -> Point3 {
        let s = self.voxel_size_m;
        Point3::new(
            self.origin.x + (i as Real + 0.5) * s,
            self.origin.y + (j as Real + 0.5) * s,
            self.origin.z + (k as Real + 0.5) * s,
        )
    }

    /// Index range along each axis of the voxels whose centres lie in `[min, max)`, clamped to
    /// the grid: `[(i0, i1), (j0, j1), (k0, k1)]`, upper bounds exclusive.
    pub fn index_range(&self, min: &Point3, max: &Point3) -> [(i64, i64); 3] {
        let s = self.voxel_size_m;
        let axis = |lo: Real, hi: Real, o: Real, n: u32| {
            let a = ((lo - o) / s - 0.5).ceil().max(0.0) as i64;
            let b = ((hi - o) / s - 0.5).ceil().min(Real::from(n)) as i64;
            (a, b.max(a))
        };
        [
            axis(min.x, max.x, self.origin.x, self.dims[0]),
            axis(min.y, max.y, self.origin.y, self.dims[1]),
            axis(min.z, max.z, self.origin.z, self.dims[2]),
        ]
    }

    /// Number of occupied voxels.
    pub fn occupied_count(&self) -> usize {
        self.cells.iter().filter(|&&c| c != 0).count()
    }
}

fn within_coordinate_range(p: &Point3) -> bool {
    [p.x, p.y, p.z].iter().all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE_M)
}

pub(crate) fn check_grid(
    voxel_size_m: Real,
    origin: &Point3,
    dims: [u32; 3],
) -> Result<usize, SimError> {
    if !(MIN_VOXEL_SIZE_M..=MAX_VOXEL_SIZE_M).contains(&voxel_size_m) {
        return Err(SimError::InvalidParameter {
            field: "voxel_size_m",
            reason: format!(
                "must be {MIN_VOXEL_SIZE_M}..={MAX_VOXEL_SIZE_M} metres, got {voxel_size_m:?}"
            ),
        });
    }
    if !within_coordinate_range(origin) {
        return Err(SimError::InvalidParameter {
            field: "origin",
            reason: format!(
                "must be finite and within ±{MAX_COORDINATE_M} m, got {:?}",
                [origin.x, origin.y, origin.z]
            ),
        });
    }
    // Three u32 sides can overflow a u64 product, so the product is checked too.
    let total = dims.iter().try_fold(1u64, |acc, &d| acc.checked_mul(u64::from(d)));
    match total {
        Some(total)
            if dims.iter().all(|&d| (1..=MAX_SIDE_CELLS).contains(&d)) && total <= MAX_CELLS =>
        {
            usize::try_from(total).map_err(|_| dims_error(dims))
        }
        _ => Err(dims_error(dims)),
    }
}

fn dims_error(dims: [u32; 3]) -> SimError {
    SimError::InvalidParameter {
        field: "dims",
        reason: format!(
            "must be 1..={MAX_SIDE_CELLS} voxels per axis and at most {MAX_CELLS} in all, got {dims:?}"
        ),
    }
}

/// A voxel house: the grid, its surface palette, and the object and room tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    meta: SceneMeta,
    grid: VoxelGrid,
    palette: Vec<Surface>,
    objects: Vec<ObjectInfo>,
    rooms: Vec<RoomInfo>,
}

impl Scene {
    /// A scene from its parts, checked for consistency (as after loading a file).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] when a cell refers past the palette, a surface refers to an
    /// unknown instance, object ids are not `1..=n` in order, room ids are not `0..n` in order,
    /// an object names an unknown room, a box is not finite or beyond [`MAX_COORDINATE_M`], an
    /// object claims more voxels than the grid has, or a table or name is over its limit
    /// ([`MAX_PALETTE_ENTRIES`], [`MAX_OBJECTS`], [`MAX_ROOMS`], [`MAX_NAME_BYTES`]).
    pub fn from_parts(
        meta: SceneMeta,
        grid: VoxelGrid,
        palette: Vec<Surface>,
        objects: Vec<ObjectInfo>,
        rooms: Vec<RoomInfo>,
    ) -> Result<Self, SimError> {
        let invalid = |field, reason: String| SimError::InvalidParameter { field, reason };
        for (field, text) in [("meta.name", &meta.name), ("meta.generator", &meta.generator)] {
            if text.len() > MAX_NAME_BYTES {
                return Err(invalid(
                    field,
                    format!("is {} bytes long, at most {MAX_NAME_BYTES}", text.len()),
                ));
            }
        }
        for (field, len, max) in [
            ("palette", palette.len(), MAX_PALETTE_ENTRIES),
            ("objects", objects.len(), MAX_OBJECTS),
            ("rooms", rooms.len(), MAX_ROOMS),
        ] {
            if len > max {
                return Err(invalid(field, format!("has {len} entries, at most {max}")));
            }
        }
        if let Some(bad) = grid.cells.iter().find(|&&c| usize::from(c) > palette.len()) {
            return Err(invalid(
                "cells",
                format!("refer to palette entry {bad} but the palette has {}", palette.len()),
            ));
        }
        let cell_count = grid.cells.len();
        for (i, o) in objects.iter().enumerate() {
            if o.id.0 as usize != i + 1 {
                return Err(invalid(
                    "objects",
                    format!("object {i} has id {}, expected {}", o.id.0, i + 1),
                ));
            }
            if !(within_coordinate_range(&o.aabb.min) && within_coordinate_range(&o.aabb.max)) {
                return Err(invalid(
                    "objects",
                    format!(
                        "object {} has box {:?}, not finite and within ±{MAX_COORDINATE_M} m",
                        o.id.0, o.aabb
                    ),
                ));
            }
            if o.voxel_count as usize > cell_count {
                return Err(invalid(
                    "objects",
                    format!(
                        "object {} claims {} voxels but the grid has {cell_count}",
                        o.id.0, o.voxel_count
                    ),
                ));
            }
            if let Some(room) = o.room
                && usize::from(room.0) >= rooms.len()
            {
                return Err(invalid(
                    "objects",
                    format!(
                        "object {} is in room {} but there are {} rooms",
                        o.id.0,
                        room.0,
                        rooms.len()
                    ),
                ));
            }
        }
        for (i, r) in rooms.iter().enumerate() {
            if usize::from(r.id.0) != i {
                return Err(invalid("rooms", format!("room {i} has id {}, expected {i}", r.id.0)));
            }
            if !(within_coordinate_range(&r.aabb.min) && within_coordinate_range(&r.aabb.max)) {
                return Err(invalid(
                    "rooms",
                    format!(
                        "room {i} has box {:?}, not finite and within ±{MAX_COORDINATE_M} m",
                        r.aabb
                    ),
                ));
            }
        }
        if let Some(s) =
            palette.iter().find(|s| s.instance.0 == 0 || s.instance.0 as usize > objects.len())
        {
            return Err(invalid(
                "palette",
                format!(
                    "a surface refers to instance {} but there are {} objects",
                    s.instance.0,
                    objects.len()
                ),
            ));
        }
        Ok(Self { meta, grid, palette, objects, rooms })
    }

    /// Where the scene came from.
    pub fn meta(&self) -> &SceneMeta {
        &self.meta
    }

    /// The voxel grid.
    pub fn grid(&self) -> &VoxelGrid {
        &self.grid
    }

    /// The surface palette; a cell value `n > 0` means `palette()[n − 1]`.
    pub fn palette(&self) -> &[Surface] {
        &self.palette
    }

    /// The surface a cell value refers to (`None` for `0`, empty).
    pub fn surface(&self, cell: u16) -> Option<&Surface> {
        usize::from(cell).checked_sub(1).and_then(|i| self.palette.get(i))
    }

    /// The surface of voxel `(i, j, k)`, if occupied.
    pub fn surface_at(&self, i: i64, j: i64, k: i64) -> Option<&Surface> {
        self.surface(self.grid.get(i, j, k))
    }

    /// The object table, ordered by id (`objects()[n − 1].id == InstanceId(n)`).
    pub fn objects(&self) -> &[ObjectInfo] {
        &self.objects
    }

    /// The object with this id.
    pub fn object(&self, id: InstanceId) -> Option<&ObjectInfo> {
        (id.0 as usize).checked_sub(1).and_then(|i| self.objects.get(i))
    }

    /// The room table, ordered by id.
    pub fn rooms(&self) -> &[RoomInfo] {
        &self.rooms
    }

    /// The room with this id.
    pub fn room(&self, id: RoomId) -> Option<&RoomInfo> {
        self.rooms.get(usize::from(id.0))
    }

    /// The room whose floor footprint contains `p` (xy only).
    pub fn room_at(&self, p: &Point3) -> Option<&RoomInfo> {
        self.rooms.iter().find(|r| r.aabb.contains_xy(p))
    }

    /// The first object (in voxel order) with a voxel whose centre lies inside the vertical
    /// cylinder of `radius_m` around `(x, y)` between heights `z_min` and `z_max`, or `None` when
    /// that space is free. Used to tell a user that a pose is inside a wall or furniture.
    pub fn first_instance_in_cylinder(
        &self,
        x: Real,
        y: Real,
        radius_m: Real,
        z_min: Real,
        z_max: Real,
    ) -> Option<InstanceId> {
        let r = radius_m.max(0.0);
        let [(i0, i1), (j0, j1), (k0, k1)] = self
            .grid
            .index_range(&Point3::new(x - r, y - r, z_min), &Point3::new(x + r, y + r, z_max));
        for k in k0..k1 {
            for j in j0..j1 {
                for i in i0..i1 {
                    let c = self.grid.voxel_center(i, j, k);
                    if (c.x - x).hypot(c.y - y) <= r
                        && let Some(surface) = self.surface_at(i, j, k)
                    {
                        return Some(surface.instance);
                    }
                }
            }
        }
        None
    }

    /// Objects of a category, in id order.
    pub fn objects_of(&self, category: Category) -> impl Iterator<Item = &ObjectInfo> {
        self.objects.iter().filter(move |o| o.category == category)
    }
}

/// Builds a [`Scene`] voxel by voxel: rooms, objects and boxes of material.
///
/// The grid covers `x ∈ [0, size_x)`, `y ∈ [0, size_y)` and `z ∈ [−s, size_z)` with `s` the voxel
/// size, so that a one-voxel floor slab can sit just below `z = 0` and the walkable floor is the
/// plane `z = 0`.
///
/// Boxes are filled by voxel centre: a voxel belongs to a box `[min, max)` when its centre does.
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    meta: SceneMeta,
    grid: VoxelGrid,
    palette: Vec<Surface>,
    palette_index: BTreeMap<Surface, u16>,
    objects: Vec<(Category, Option<RoomId>)>,
    rooms: Vec<RoomInfo>,
}

impl SceneBuilder {
    /// A builder for a scene of `size_m = [x, y, z]` metres at `voxel_size_m`.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a non-positive size or voxel size, or a grid over the
    /// limits of [`VoxelGrid::new`].
    pub fn new(meta: SceneMeta, size_m: [Real; 3], voxel_size_m: Real) -> Result<Self, SimError> {
        if size_m.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(SimError::InvalidParameter {
                field: "size_m",
                reason: format!("must be positive and finite, got {size_m:?}"),
            });
        }
        if !(voxel_size_m.is_finite() && voxel_size_m > 0.0) {
            return Err(SimError::InvalidParameter {
                field: "voxel_size_m",
                reason: format!("must be a positive number of metres, got {voxel_size_m:?}"),
            });
        }
        let cells = |m: Real| (m / voxel_size_m).round().max(1.0).min(Real::from(u32::MAX)) as u32;
        let dims = [cells(size_m[0]), cells(size_m[1]), cells(size_m[2]).saturating_add(1)];
        let grid = VoxelGrid::new(voxel_size_m, Point3::new(0.0, 0.0, -voxel_size_m), dims)?;
        Ok(Self {
            meta,
            grid,
            palette: Vec::new(),
            palette_index: BTreeMap::new(),
            objects: Vec::new(),
            rooms: Vec::new(),
        })
    }

    /// The grid being built.
    pub fn grid(&self) -> &VoxelGrid {
        &self.grid
    }

    /// Adds a room with the given interior box and returns its id.
    pub fn add_room(&mut self, room_type: RoomType, aabb: Aabb) -> RoomId {
        let id = RoomId(self.rooms.len() as u16);
        self.rooms.push(RoomInfo { id, room_type, aabb });
        id
    }

    /// The rooms added so far.
    pub fn rooms(&self) -> &[RoomInfo] {
        &self.rooms
    }

    /// Adds an object instance (it gets voxels through [`fill_box`](Self::fill_box)) and returns
    /// its id.
    pub fn add_object(&mut self, category: Category, room: Option<RoomId>) -> InstanceId {
        self.objects.push((category, room));
        InstanceId(self.objects.len() as u32)
    }

    fn palette_entry(&mut self, surface: Surface) -> u16 {
        if let Some(&i) = self.palette_index.get(&surface) {
            return i;
        }
        self.palette.push(surface);
        // The palette is compacted in `finish`; u16::MAX entries would need 65535 distinct
        // (instance, material) pairs, far beyond a house.
        let i = self.palette.len().min(usize::from(u16::MAX)) as u16;
        self.palette_index.insert(surface, i);
        i
    }

    /// Fills every voxel whose centre lies in `[min, max)` with `material` of `instance`
    /// (overwriting what was there). Returns the number of voxels written.
    pub fn fill_box(
        &mut self,
        instance: InstanceId,
        material: Material,
        min: Point3,
        max: Point3,
    ) -> usize {
        let value = self.palette_entry(Surface { instance, material });
        self.write_box(&min, &max, value)
    }

    /// Empties every voxel whose centre lies in `[min, max)` (doorways, windows). Returns the
    /// number of voxels that were occupied.
    pub fn clear_box(&mut self, min: Point3, max: Point3) -> usize {
        self.write_box(&min, &max, 0)
    }

    /// Fills one voxel.
    pub fn fill_voxel(&mut self, instance: InstanceId, material: Material, ijk: [i64; 3]) {
        let value = self.palette_entry(Surface { instance, material });
        self.grid.set(ijk[0], ijk[1], ijk[2], value);
    }

    /// Whether any voxel with its centre in `[min, max)` is occupied.
    pub fn is_box_occupied(&self, min: Point3, max: Point3) -> bool {
        let [(i0, i1), (j0, j1), (k0, k1)] = self.grid.index_range(&min, &max);
        (k0..k1).any(|k| (j0..j1).any(|j| (i0..i1).any(|i| self.grid.is_occupied(i, j, k))))
    }

    fn write_box(&mut self, min: &Point3, max: &Point3, value: u16) -> usize {
        let [(i0, i1), (j0, j1), (k0, k1)] = self.grid.index_range(min, max);
        let mut count = 0;
        for k in k0..k1 {
            for j in j0..j1 {
                for i in i0..i1 {
                    if let Some(idx) = self.grid.linear_index(i, j, k) {
                        if value == 0 {
                            count += usize::from(self.grid.cells[idx] != 0);
                        } else {
                            count += 1;
                        }
                        self.grid.cells[idx] = value;
                    }
                }
            }
        }
        count
    }

    /// The finished scene: unused palette entries and objects left without voxels are dropped
    /// (ids are renumbered `1..=n` in creation order), and each object's box and voxel count are
    /// computed from the grid.
    pub fn finish(self) -> Scene {
        let SceneBuilder { meta, mut grid, palette, objects, rooms, .. } = self;
        let mut used = vec![false; palette.len() + 1];
        for &c in &grid.cells {
            used[usize::from(c)] = true;
        }
        // Objects that still own a voxel, renumbered in creation order.
        let mut object_used = vec![false; objects.len() + 1];
        for (i, s) in palette.iter().enumerate() {
            if used[i + 1] {
                object_used[s.instance.0 as usize] = true;
            }
        }
        let mut new_id = vec![0u32; objects.len() + 1];
        let mut next = 0u32;
        for (old, slot) in new_id.iter_mut().enumerate().skip(1) {
            if object_used[old] {
                next += 1;
                *slot = next;
            }
        }
        let mut new_cell = vec![0u16; palette.len() + 1];
        let mut new_palette = Vec::new();
        for (i, s) in palette.iter().enumerate() {
            if used[i + 1] {
                new_palette.push(Surface {
                    instance: InstanceId(new_id[s.instance.0 as usize]),
                    material: s.material,
                });
                new_cell[i + 1] = new_palette.len() as u16;
            }
        }
        for c in &mut grid.cells {
            *c = new_cell[usize::from(*c)];
        }
        // Per-object bounds and counts from the grid.
        let mut bounds: Vec<Option<([i64; 3], [i64; 3])>> = vec![None; next as usize];
        let mut counts = vec![0u32; next as usize];
        let [nx, ny, nz] = grid.dims.map(i64::from);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let c = grid.cells[(i + nx * (j + ny * k)) as usize];
                    if c == 0 {
                        continue;
                    }
                    let o = new_palette[usize::from(c) - 1].instance.0 as usize - 1;
                    counts[o] += 1;
                    let b = bounds[o].get_or_insert(([i, j, k], [i, j, k]));
                    for (axis, v) in [i, j, k].into_iter().enumerate() {
                        b.0[axis] = b.0[axis].min(v);
                        b.1[axis] = b.1[axis].max(v);
                    }
                }
            }
        }
        let s = grid.voxel_size_m;
        let corner = |ijk: [i64; 3]| {
            Point3::new(
                grid.origin.x + ijk[0] as Real * s,
                grid.origin.y + ijk[1] as Real * s,
                grid.origin.z + ijk[2] as Real * s,
            )
        };
        let mut table = Vec::with_capacity(next as usize);
        for (old, &(category, room)) in objects.iter().enumerate() {
            let id = new_id[old + 1];
            if id == 0 {
                continue;
            }
            let o = id as usize - 1;
            let (lo, hi) = bounds[o].unwrap_or(([0; 3], [0; 3]));
            table.push(ObjectInfo {
                id: InstanceId(id),
                category,
                room,
                aabb: Aabb { min: corner(lo), max: corner([hi[0] + 1, hi[1] + 1, hi[2] + 1]) },
                voxel_count: counts[o],
            });
        }
        Scene { meta, grid, palette: new_palette, objects: table, rooms }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta() -> SceneMeta {
        SceneMeta { name: "test".into(), seed: None, generator: "unit-test".into() }
    }

    const RED: Material = Material::new([200, 30, 30], Texture::Paint);

    #[test]
    fn fill_box_uses_voxel_centres() {
        let mut b = SceneBuilder::new(meta(), [1.0, 1.0, 1.0], 0.1).unwrap();
        assert_eq!(b.grid().dims(), [10, 10, 11]);
        let chair = b.add_object(Category::Chair, None);
        // [0.2, 0.5) holds centres 0.25, 0.35, 0.45 → 3 voxels per axis; z [0, 0.3) → 3 layers.
        let n = b.fill_box(chair, RED, Point3::new(0.2, 0.2, 0.0), Point3::new(0.5, 0.5, 0.3));
        assert_eq!(n, 27);
        let scene = b.finish();
        let o = scene.object(InstanceId(1)).unwrap();
        assert_eq!(o.voxel_count, 27);
        assert!((o.aabb.min - Point3::new(0.2, 0.2, 0.0)).norm() < 1e-9, "{:?}", o.aabb);
        assert!((o.aabb.max - Point3::new(0.5, 0.5, 0.3)).norm() < 1e-9, "{:?}", o.aabb);
        // z = 0 is the top of the (empty) floor layer k = 0; the chair's lowest voxel is k = 1.
        assert_eq!(scene.grid().voxel_of(&Point3::new(0.25, 0.25, 0.05)), [2, 2, 1]);
        assert_eq!(scene.surface_at(2, 2, 1).unwrap().instance, InstanceId(1));
    }

    #[test]
    fn finish_drops_empty_objects_and_unused_surfaces() {
        let mut b = SceneBuilder::new(meta(), [1.0, 1.0, 1.0], 0.1).unwrap();
        let a = b.add_object(Category::Picture, None);
        let bed = b.add_object(Category::Bed, None);
        b.fill_box(a, RED, Point3::new(0.0, 0.0, 0.0), Point3::new(0.1, 0.1, 0.1));
        b.clear_box(Point3::new(0.0, 0.0, 0.0), Point3::new(0.1, 0.1, 0.1));
        b.fill_box(bed, RED, Point3::new(0.5, 0.5, 0.0), Point3::new(0.7, 0.7, 0.1));
        let scene = b.finish();
        assert_eq!(scene.objects().len(), 1);
        assert_eq!(scene.objects()[0].category, Category::Bed);
        assert_eq!(scene.objects()[0].id, InstanceId(1));
        assert_eq!(scene.palette().len(), 1);
        assert_eq!(scene.palette()[0].instance, InstanceId(1));
    }

    #[test]
    fn cylinder_query_finds_the_wall() {
        let mut b = SceneBuilder::new(meta(), [2.0, 2.0, 1.0], 0.05).unwrap();
        let wall = b.add_object(Category::Wall, None);
        b.fill_box(wall, RED, Point3::new(1.0, 0.0, 0.0), Point3::new(1.1, 2.0, 1.0));
        let scene = b.finish();
        assert_eq!(
            scene.first_instance_in_cylinder(1.05, 1.0, 0.18, 0.05, 0.88),
            Some(InstanceId(1))
        );
        // 0.18 m radius from x = 0.8 reaches 0.98 < 1.0: free.
        assert_eq!(scene.first_instance_in_cylinder(0.8, 1.0, 0.18, 0.05, 0.88), None);
        // From x = 0.85 the disk reaches the first wall voxel centre at 1.025.
        assert_eq!(
            scene.first_instance_in_cylinder(0.85, 1.0, 0.18, 0.05, 0.88),
            Some(InstanceId(1))
        );
    }

    #[test]
    fn bad_sizes_are_rejected() {
        assert!(SceneBuilder::new(meta(), [0.0, 1.0, 1.0], 0.05).is_err());
        assert!(SceneBuilder::new(meta(), [1.0, 1.0, 1.0], -0.05).is_err());
        assert!(SceneBuilder::new(meta(), [1000.0, 1000.0, 3.0], 0.05).is_err());
        // 30 m × 30 m × 3 m at 5 cm is allowed.
        assert!(SceneBuilder::new(meta(), [30.0, 30.0, 3.0], 0.05).is_ok());
    }
}
