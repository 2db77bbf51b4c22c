//! Drawing boxes, discs and single voxels into a [`SceneBuilder`], snapped to the voxel grid.
//!
//! Coordinates are metres; `z` is height above the floor (`z = 0` is the walkable plane, the
//! floor slab is the layer below it). Every box is snapped to voxel boundaries and keeps at
//! least one voxel along each axis, so thin parts (legs, picture frames, screens) never vanish.

use rememnav_geometry::Point3;

use crate::category::Category;
use crate::house::frame::Frame;
use crate::scene::{InstanceId, Material, RoomId, SceneBuilder};

/// A drawing context: the builder, the voxel size and the room new objects stand in.
pub(crate) struct Painter<'a> {
    pub(crate) builder: &'a mut SceneBuilder,
    pub(crate) s: f64,
    pub(crate) room: Option<RoomId>,
}

/// Snaps a span `[lo, hi)` (metres) to whole voxels, at least one.
fn snap(lo: f64, hi: f64, s: f64) -> (i64, i64) {
    let (lo, hi) = if hi < lo { (hi, lo) } else { (lo, hi) };
    let a = (lo / s).round() as i64;
    let b = ((hi / s).round() as i64).max(a + 1);
    (a, b)
}

impl Painter<'_> {
    /// A new object instance in the painter's room.
    pub(crate) fn object(&mut self, category: Category) -> InstanceId {
        self.builder.add_object(category, self.room)
    }

    /// Fills the world box `[x0, x1) × [y0, y1) × [z0, z1)` (metres, snapped).
    pub(crate) fn world_box(
        &mut self,
        id: InstanceId,
        material: Material,
        x: (f64, f64),
        y: (f64, f64),
        z: (f64, f64),
    ) {
        let s = self.s;
        let (i0, i1) = snap(x.0, x.1, s);
        let (j0, j1) = snap(y.0, y.1, s);
        let (k0, k1) = snap(z.0, z.1, s);
        self.builder.fill_box(
            id,
            material,
            Point3::new(i0 as f64 * s, j0 as f64 * s, k0 as f64 * s),
            Point3::new(i1 as f64 * s, j1 as f64 * s, k1 as f64 * s),
        );
    }

    /// Fills the box `[u0, u1) × [v0, v1) × [z0, z1)` of frame `f` (metres).
    pub(crate) fn part(
        &mut self,
        id: InstanceId,
        material: Material,
        f: &Frame,
        lo: [f64; 3],
        hi: [f64; 3],
    ) {
        let (ax, ay) = f.world(self.s, lo[0], lo[1]);
        let (bx, by) = f.world(self.s, hi[0], hi[1]);
        self.world_box(
            id,
            material,
            (ax.min(bx), ax.max(bx)),
            (ay.min(by), ay.max(by)),
            (lo[2], hi[2]),
        );
    }

    /// Empties the local box of frame `f` (metres), e.g. the bowl of a sink set into a counter.
    pub(crate) fn clear_part(&mut self, f: &Frame, lo: [f64; 3], hi: [f64; 3]) {
        let s = self.s;
        let (ax, ay) = f.world(s, lo[0], lo[1]);
        let (bx, by) = f.world(s, hi[0], hi[1]);
        let (i0, i1) = snap(ax.min(bx), ax.max(bx), s);
        let (j0, j1) = snap(ay.min(by), ay.max(by), s);
        let (k0, k1) = snap(lo[2], hi[2], s);
        self.builder.clear_box(
            Point3::new(i0 as f64 * s, j0 as f64 * s, k0 as f64 * s),
            Point3::new(i1 as f64 * s, j1 as f64 * s, k1 as f64 * s),
        );
    }

    /// Fills one voxel: column `(i, j)`, layer `layer` (`layer = 0` is `z ∈ [0, s)`).
    pub(crate) fn voxel(&mut self, id: InstanceId, material: Material, i: i64, j: i64, layer: i64) {
        self.builder.fill_voxel(id, material, [i, j, layer + 1]);
    }

    /// Whether voxel `(i, j, layer)` is occupied.
    pub(crate) fn occupied(&self, i: i64, j: i64, layer: i64) -> bool {
        self.builder.grid().is_occupied(i, j, layer + 1)
    }

    /// Fills the voxels of the local box that are still empty (rugs under furniture).
    pub(crate) fn part_under(
        &mut self,
        id: InstanceId,
        material: Material,
        f: &Frame,
        lo: [f64; 3],
        hi: [f64; 3],
    ) {
        let s = self.s;
        let (ax, ay) = f.world(s, lo[0], lo[1]);
        let (bx, by) = f.world(s, hi[0], hi[1]);
        let (i0, i1) = snap(ax.min(bx), ax.max(bx), s);
        let (j0, j1) = snap(ay.min(by), ay.max(by), s);
        let (k0, k1) = snap(lo[2], hi[2], s);
        for k in k0..k1 {
            for j in j0..j1 {
                for i in i0..i1 {
                    if !self.occupied(i, j, k) {
                        self.voxel(id, material, i, j, k);
                    }
                }
            }
        }
    }

    /// Fills the voxels whose column centre lies within `r` of `(cx, cy)`, from `z0` to `z1`
    /// (world metres): a vertical cylinder, at least the one to four columns nearest the centre.
    pub(crate) fn disc(
        &mut self,
        id: InstanceId,
        material: Material,
        centre: (f64, f64),
        r: f64,
        z: (f64, f64),
    ) {
        let s = self.s;
        let (k0, k1) = snap(z.0, z.1, s);
        // At least the columns around the centre, even when it lies on a column corner.
        let r = r.max(s * 0.75);
        let (j0, j1) = (((centre.1 - r) / s).floor() as i64, ((centre.1 + r) / s).ceil() as i64);
        let (i0, i1) = (((centre.0 - r) / s).floor() as i64, ((centre.0 + r) / s).ceil() as i64);
        for j in j0..j1 {
            let dy = (j as f64 + 0.5) * s - centre.1;
            // The run of columns in this row whose centres are inside the circle.
            let mut run: Option<i64> = None;
            for i in i0..=i1 {
                let dx = (i as f64 + 0.5) * s - centre.0;
                let inside = i < i1 && dx * dx + dy * dy <= r * r;
                match (inside, run) {
                    (true, None) => run = Some(i),
                    (false, Some(start)) => {
                        self.builder.fill_box(
                            id,
                            material,
                            Point3::new(start as f64 * s, j as f64 * s, k0 as f64 * s),
                            Point3::new(i as f64 * s, (j + 1) as f64 * s, k1 as f64 * s),
                        );
                        run = None;
                    }
                    _ => {}
                }
            }
        }
    }
}
