//! PLY export of a scene's surfaces as a coloured triangle mesh.
//!
//! The mesh is made of the same greedy-merged quads as the renderer uses ([`crate::mesh`], here
//! without the renderer's chunk limit), two triangles per quad, so it describes exactly the
//! exposed voxel faces and stays small (a wall is two triangles, not thousands).
//!
//! Format: **binary little-endian PLY 1.0** (about a third of the size of ASCII and faster to
//! load), with the standard elements every reader understands (`MeshLab`, Blender, `Open3D`,
//! trimesh):
//!
//! ```text
//! ply
//! format binary_little_endian 1.0
//! comment rememnav scene <name>: greedy-meshed voxel faces, metres, world frame Z up
//! element vertex <V>
//! property float x
//! property float y
//! property float z
//! property uchar red
//! property uchar green
//! property uchar blue
//! element face <F>
//! property list uchar int vertex_indices
//! end_header
//! ```
//!
//! Each quad has its own four vertices, coloured with the material's base colour (so colours do
//! not bleed between quads), and two counter-clockwise triangles (outward normals). Coordinates
//! are world metres (`f32`).

use std::io::Write;

use crate::error::SimError;
use crate::mesh::greedy_mesh;
use crate::scene::Scene;

/// What [`write_ply`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlyStats {
    /// Merged quads exported.
    pub quads: usize,
    /// Vertices (four per quad).
    pub vertices: usize,
    /// Triangles (two per quad).
    pub faces: usize,
    /// Bytes written, header included.
    pub bytes: usize,
}

/// Writes the scene's exposed voxel faces as a binary little-endian PLY triangle mesh with
/// per-vertex colours: the greedy-merged quads of [`crate::mesh::greedy_mesh`], four vertices
/// coloured with the material's base colour and two counter-clockwise triangles each.
///
/// # Errors
/// [`SimError::Write`] when `out` fails; [`SimError::InvalidParameter`] when the mesh has more
/// vertices than a PLY `int` index can address.
pub fn write_ply(scene: &Scene, out: &mut impl Write) -> Result<PlyStats, SimError> {
    let grid = scene.grid();
    let quads = greedy_mesh(grid);
    let vertices = quads.len() * 4;
    let faces = quads.len() * 2;
    if i32::try_from(vertices).is_err() {
        return Err(SimError::InvalidParameter {
            field: "scene",
            reason: format!("needs {vertices} PLY vertices, more than an int index addresses"),
        });
    }
    let name: String = scene.meta().name.chars().filter(|c| !c.is_control()).collect();
    let header = format!(
        "ply\nformat binary_little_endian 1.0\n\
         comment rememnav scene {name}: greedy-meshed voxel faces, metres, world frame Z up\n\
         element vertex {vertices}\n\
         property float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face {faces}\n\
         property list uchar int vertex_indices\n\
         end_header\n"
    );
    let mut body = Vec::with_capacity(vertices * 15 + faces * 13);
    let s = grid.voxel_size_m();
    let o = grid.origin();
    for q in &quads {
        let color = scene.surface(q.cell).map_or([128; 3], |s| s.material.color);
        for c in q.corners() {
            for (axis, origin) in [o.x, o.y, o.z].into_iter().enumerate() {
                body.extend_from_slice(&((origin + f64::from(c[axis]) * s) as f32).to_le_bytes());
            }
            body.extend_from_slice(&color);
        }
    }
    for i in 0..quads.len() {
        let b = (i * 4) as i32;
        for tri in [[b, b + 1, b + 2], [b, b + 2, b + 3]] {
            body.push(3);
            for v in tri {
                body.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    let write = |out: &mut dyn Write, bytes: &[u8]| {
        out.write_all(bytes).map_err(|source| SimError::Write { what: "PLY mesh", source })
    };
    write(out, header.as_bytes())?;
    write(out, &body)?;
    out.flush().map_err(|source| SimError::Write { what: "PLY mesh", source })?;
    Ok(PlyStats { quads: quads.len(), vertices, faces, bytes: header.len() + body.len() })
}
