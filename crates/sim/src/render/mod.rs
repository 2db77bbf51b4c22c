//! The RGB-D-semantic renderer: a software rasteriser over greedy-meshed voxel faces.
//!
//! # What it computes
//!
//! Each pixel shows what the ray through its **centre** hits first: the colour of that voxel
//! face, its z-depth along the optical axis (metres, `f32`) and the instance id of its object.
//! The images equal a per-pixel-centre ray cast against the voxels (the integration tests compare
//! with parry's `Voxels` and `TriMesh` ray casts, see [`crate::parry_bridge`]): depth to well
//! under a millimetre and the same instance on all but a handful of pixels that sit exactly on an
//! edge. Pixels beyond [`RenderSettings::max_depth_m`] keep their colour and instance but get
//! depth 0; pixels that hit nothing are the background colour, depth 0, instance 0.
//!
//! # How
//!
//! Per-pixel ray casting tops out at ~3 Mrays/s per core on the project machine, an order of
//! magnitude short of a 6 × 640×480 panorama in 25 ms, so the renderer rasterises instead:
//!
//! 1. **Mesh once** ([`Renderer::new`]): [`crate::mesh::greedy_mesh_chunked`] merges coplanar,
//!    adjacent exposed faces of one palette entry and direction into rectangles, cut at 32-voxel
//!    chunk boundaries; quads are grouped by (chunk, direction).
//! 2. **Cull per view**: a (chunk, direction) group is skipped when the camera is behind all its
//!    planes (back faces) or its box is outside the frustum; then each quad is back-face and
//!    frustum tested.
//! 3. **Rasterise** (`raster.rs`): homogeneous edge functions test each pixel centre's ray
//!    against the quad exactly (no near-plane clipping needed; the floor under the camera is
//!    drawn correctly), with a top-left rule for ties. For each row the covered span is found
//!    from the edge equations and corrected by exact tests at its ends, so the inner loop only
//!    evaluates `1/z = a·x + b·y + c` (exact from the quad's plane) and keeps the nearest
//!    `(1/z, quad id)` per pixel. All inner loops are `f32`; per-quad set-up is `f64`.
//! 4. **Shade in a deferred pass** (`shade.rs`): from the quad id and `1/z` of each pixel, a
//!    vectorised pass writes the depth and finds the voxel behind the hit; colour is computed once
//!    per voxel face (flat-shaded voxels): face lighting, procedural per-voxel texture (a hash of
//!    the voxel coordinates, faded out below two pixels per voxel so that nothing aliases) and a
//!    mild distance falloff, reused along runs of pixels and from the row above.
//!
//! Measured on the 2-core project VM (`cargo bench -p rememnav-sim --bench render`, 15 m × 12 m
//! house, 40 pieces of furniture): a panorama takes 15–18 ms median on two threads (100–120
//! Mpx/s) and 35–42 ms on one, 20–25× a parry `TriMesh` ray cast of the same pixels.
//!
//! **Parallelism**: [`Renderer::render_panorama`] renders the six views on
//! [`RenderSettings::threads`] `std::thread::scope` threads (no thread pool dependency), each
//! view on one thread. A view is a pure function of the scene and the camera, so the images are
//! bit-identical whatever the thread count.
//!
//! **Camera inside geometry**: a camera whose centre is in an occupied voxel sees that voxel at
//! distance 0 (as a solid ray cast does): depth 0, its instance everywhere, a dark colour.

mod raster;
mod renderer;
mod shade;

pub(crate) use renderer::image;
pub use renderer::{DEFAULT_MAX_DEPTH_M, LazyViewRender, RenderSettings, Renderer, ViewRender};
