//! The renderer benchmark (`cargo bench -p rememnav-sim --bench render`, `rememnav bench render`)
//! and the fixed house-like scene it and the tests use.
//!
//! [`run_render_benchmark`] renders panoramas from a list of poses with every core and with one
//! thread, then casts the same pixel-centre rays (of the first few poses) through parry's
//! `Voxels` and `TriMesh` shapes, and reports the figures side by side ([`RenderBenchReport`]'s
//! `Display`). It reads the wall clock; nothing else in the simulator does.

mod fixture;
mod run;

pub use fixture::{free_floor_poses, synthetic_house};
pub use run::{ParryThroughput, RenderBenchOptions, RenderBenchReport, run_render_benchmark};
