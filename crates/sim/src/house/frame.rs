//! Cell rectangles, wall sides and the local frames furniture is modelled in.
//!
//! Plan coordinates are voxel columns: cell `(i, j)` is the column of voxels `(i, j, ·)`, spanning
//! `x ∈ [i·s, (i+1)·s)`, `y ∈ [j·s, (j+1)·s)`. Rectangles are half-open in cells.

/// A half-open rectangle of cells `[x0, x1) × [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct Rect {
    pub(crate) x0: i32,
    pub(crate) y0: i32,
    pub(crate) x1: i32,
    pub(crate) y1: i32,
}

impl Rect {
    pub(crate) const fn new(x0: i32, y0: i32, x1: i32, y1: i32) -> Self {
        Self { x0, y0, x1, y1 }
    }

    pub(crate) const fn width(&self) -> i32 {
        self.x1 - self.x0
    }

    pub(crate) const fn height(&self) -> i32 {
        self.y1 - self.y0
    }

    pub(crate) const fn is_empty(&self) -> bool {
        self.x1 <= self.x0 || self.y1 <= self.y0
    }

    /// Grown by `n` cells on every side (shrunk for negative `n`).
    pub(crate) const fn expand(&self, n: i32) -> Self {
        Self { x0: self.x0 - n, y0: self.y0 - n, x1: self.x1 + n, y1: self.y1 + n }
    }

    pub(crate) const fn translate(&self, dx: i32, dy: i32) -> Self {
        Self { x0: self.x0 + dx, y0: self.y0 + dy, x1: self.x1 + dx, y1: self.y1 + dy }
    }

    pub(crate) const fn contains_rect(&self, o: &Rect) -> bool {
        o.x0 >= self.x0 && o.y0 >= self.y0 && o.x1 <= self.x1 && o.y1 <= self.y1
    }

    pub(crate) const fn contains(&self, x: i32, y: i32) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }

    pub(crate) const fn intersects(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    pub(crate) fn intersection(&self, o: &Rect) -> Rect {
        Rect {
            x0: self.x0.max(o.x0),
            y0: self.y0.max(o.y0),
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
        }
    }

    pub(crate) fn union(&self, o: &Rect) -> Rect {
        Rect {
            x0: self.x0.min(o.x0),
            y0: self.y0.min(o.y0),
            x1: self.x1.max(o.x1),
            y1: self.y1.max(o.y1),
        }
    }

    /// Offsets in cells `(dx, dy) ≥ 0` from the centre of cell `(x, y)` to the nearest cell
    /// centre of the rectangle.
    pub(crate) fn gap_to_cell(&self, x: i32, y: i32) -> (i64, i64) {
        let dx = i64::from((self.x0 - x).max(x - (self.x1 - 1)).max(0));
        let dy = i64::from((self.y0 - y).max(y - (self.y1 - 1)).max(0));
        (dx, dy)
    }

    /// Squared distance in cells between the centre of cell `(x, y)` and the nearest cell
    /// centre of the rectangle.
    pub(crate) fn distance2_to_cell(&self, x: i32, y: i32) -> i64 {
        let dx = i64::from((self.x0 - x).max(x - (self.x1 - 1)).max(0));
        let dy = i64::from((self.y0 - y).max(y - (self.y1 - 1)).max(0));
        dx * dx + dy * dy
    }
}

/// A unit axis direction in the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Dir {
    /// +x.
    PosX,
    /// +y.
    PosY,
    /// −x.
    NegX,
    /// −y.
    NegY,
}

impl Dir {
    pub(crate) const fn vector(self) -> (i32, i32) {
        match self {
            Dir::PosX => (1, 0),
            Dir::PosY => (0, 1),
            Dir::NegX => (-1, 0),
            Dir::NegY => (0, -1),
        }
    }

    pub(crate) const fn opposite(self) -> Dir {
        match self {
            Dir::PosX => Dir::NegX,
            Dir::PosY => Dir::NegY,
            Dir::NegX => Dir::PosX,
            Dir::NegY => Dir::PosY,
        }
    }

    /// Rotated by a quarter turn clockwise (seen from above): the local +u axis of a frame
    /// facing `self`.
    pub(crate) const fn clockwise(self) -> Dir {
        match self {
            Dir::PosX => Dir::NegY,
            Dir::PosY => Dir::PosX,
            Dir::NegX => Dir::PosY,
            Dir::NegY => Dir::NegX,
        }
    }
}

/// A wall of a room, named by the compass direction it lies in (north is +y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Side {
    South,
    East,
    North,
    West,
}

impl Side {
    pub(crate) const ALL: [Side; 4] = [Side::South, Side::East, Side::North, Side::West];

    pub(crate) const fn index(self) -> usize {
        match self {
            Side::South => 0,
            Side::East => 1,
            Side::North => 2,
            Side::West => 3,
        }
    }

    /// The direction from this wall into the room.
    pub(crate) const fn inward(self) -> Dir {
        match self {
            Side::South => Dir::PosY,
            Side::East => Dir::NegX,
            Side::North => Dir::NegY,
            Side::West => Dir::PosX,
        }
    }

    pub(crate) const fn opposite(self) -> Side {
        match self {
            Side::South => Side::North,
            Side::East => Side::West,
            Side::North => Side::South,
            Side::West => Side::East,
        }
    }

    /// The walls meeting this one at its start (`u = 0`) and end (`u = length`) corners.
    pub(crate) const fn neighbours(self) -> (Side, Side) {
        match self {
            Side::South => (Side::West, Side::East),
            Side::East => (Side::South, Side::North),
            Side::North => (Side::East, Side::West),
            Side::West => (Side::North, Side::South),
        }
    }
}

/// A local frame for modelling furniture: origin at a cell corner, local +v along `facing`
/// (the way the object's front looks) and local +u a quarter turn clockwise from it, so that an
/// object occupying `u ∈ [0, w)`, `v ∈ [0, d)` stands with its back on the line `v = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Frame {
    /// Origin, in cell-corner coordinates.
    pub(crate) ox: i32,
    pub(crate) oy: i32,
    /// Local +v.
    pub(crate) facing: Dir,
}

impl Frame {
    /// The frame whose footprint `[0, w) × [0, d)` is `rect`, facing `facing`.
    pub(crate) fn for_rect(rect: &Rect, facing: Dir) -> Frame {
        let (ox, oy) = match facing {
            Dir::PosY => (rect.x0, rect.y0),
            Dir::NegY => (rect.x1, rect.y1),
            Dir::PosX => (rect.x0, rect.y1),
            Dir::NegX => (rect.x1, rect.y0),
        };
        Frame { ox, oy, facing }
    }

    /// Footprint width along u and depth along v (cells) of `rect` seen from a frame facing
    /// `facing`.
    pub(crate) fn local_size(rect: &Rect, facing: Dir) -> (i32, i32) {
        match facing {
            Dir::PosY | Dir::NegY => (rect.width(), rect.height()),
            Dir::PosX | Dir::NegX => (rect.height(), rect.width()),
        }
    }

    /// The frame standing against wall `side` of `interior`, `u` cells along the wall from the
    /// wall's start corner and `v` cells out from it.
    pub(crate) fn on_side(interior: &Rect, side: Side, u: i32, v: i32) -> Frame {
        let (cx, cy) = match side {
            Side::South => (interior.x0, interior.y0),
            Side::North => (interior.x1, interior.y1),
            Side::West => (interior.x0, interior.y1),
            Side::East => (interior.x1, interior.y0),
        };
        let facing = side.inward();
        let (ux, uy) = facing.clockwise().vector();
        let (vx, vy) = facing.vector();
        Frame { ox: cx + u * ux + v * vx, oy: cy + u * uy + v * vy, facing }
    }

    /// The plan cell-corner of local corner `(u, v)` (cells).
    pub(crate) fn corner(&self, u: i32, v: i32) -> (i32, i32) {
        let (ux, uy) = self.facing.clockwise().vector();
        let (vx, vy) = self.facing.vector();
        (self.ox + u * ux + v * vx, self.oy + u * uy + v * vy)
    }

    /// The plan rectangle of the local footprint `[0, w) × [0, d)` (cells).
    pub(crate) fn rect(&self, w: i32, d: i32) -> Rect {
        let (ax, ay) = self.corner(0, 0);
        let (bx, by) = self.corner(w, d);
        Rect::new(ax.min(bx), ay.min(by), ax.max(bx), ay.max(by))
    }

    /// World xy (metres) of local `(u, v)` (metres), for voxel size `s`.
    pub(crate) fn world(&self, s: f64, u: f64, v: f64) -> (f64, f64) {
        let (ux, uy) = self.facing.clockwise().vector();
        let (vx, vy) = self.facing.vector();
        (
            f64::from(self.ox) * s + u * f64::from(ux) + v * f64::from(vx),
            f64::from(self.oy) * s + u * f64::from(uy) + v * f64::from(vy),
        )
    }
}

/// Along-wall coordinate conversions for the walls of one room interior.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Walls {
    pub(crate) interior: Rect,
}

impl Walls {
    /// Length of wall `side` in cells.
    pub(crate) fn length(&self, side: Side) -> i32 {
        match side {
            Side::South | Side::North => self.interior.width(),
            Side::East | Side::West => self.interior.height(),
        }
    }

    /// Room depth measured away from wall `side` (cells).
    pub(crate) fn depth(&self, side: Side) -> i32 {
        match side {
            Side::South | Side::North => self.interior.height(),
            Side::East | Side::West => self.interior.width(),
        }
    }

    /// The along-wall range `[u0, u1)` of wall `side` covered by plan coordinates `[a, b)`
    /// (x for south/north walls, y for east/west walls).
    pub(crate) fn along(&self, side: Side, a: i32, b: i32) -> (i32, i32) {
        let r = &self.interior;
        match side {
            Side::South => (a - r.x0, b - r.x0),
            Side::North => (r.x1 - b, r.x1 - a),
            Side::East => (a - r.y0, b - r.y0),
            Side::West => (r.y1 - b, r.y1 - a),
        }
    }

    /// The walls `rect` (inside the interior) stands within `tolerance` cells of, with the
    /// along-wall range it covers on each.
    pub(crate) fn touching(&self, rect: &Rect, tolerance: i32) -> Vec<(Side, i32, i32)> {
        let r = &self.interior;
        let mut out = Vec::new();
        if rect.y0 - r.y0 <= tolerance {
            let (a, b) = self.along(Side::South, rect.x0, rect.x1);
            out.push((Side::South, a, b));
        }
        if r.x1 - rect.x1 <= tolerance {
            let (a, b) = self.along(Side::East, rect.y0, rect.y1);
            out.push((Side::East, a, b));
        }
        if r.y1 - rect.y1 <= tolerance {
            let (a, b) = self.along(Side::North, rect.x0, rect.x1);
            out.push((Side::North, a, b));
        }
        if rect.x0 - r.x0 <= tolerance {
            let (a, b) = self.along(Side::West, rect.y0, rect.y1);
            out.push((Side::West, a, b));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_map_footprints_onto_walls() {
        let interior = Rect::new(10, 20, 50, 80);
        for side in Side::ALL {
            let f = Frame::on_side(&interior, side, 3, 0);
            let r = f.rect(8, 5);
            assert!(interior.contains_rect(&r), "{side:?} {r:?}");
            let walls = Walls { interior };
            let touching = walls.touching(&r, 0);
            assert!(touching.iter().any(|&(s, a, b)| s == side && a == 3 && b == 11), "{side:?}");
            assert_eq!(Frame::for_rect(&r, side.inward()), f);
            assert_eq!(Frame::local_size(&r, side.inward()), (8, 5));
        }
        // A frame on the south wall: u along +x, v along +y.
        let f = Frame::on_side(&interior, Side::South, 2, 1);
        assert_eq!(f.rect(4, 3), Rect::new(12, 21, 16, 24));
        let (x, y) = f.world(0.05, 0.1, 0.0);
        assert!((x - 0.7).abs() < 1e-12 && (y - 1.05).abs() < 1e-12);
    }
}
