//! Per-episode MCAP recordings for Foxglove: camera views, the annotated action view, the
//! panorama, transforms, a 3D scene (trajectory, memory, trigger hits, goal estimates), the
//! decision of every step and a log line per step (feature `recording`, on by default).
//!
//! Every message is JSON (`json` message encoding) with a JSON Schema (`jsonschema` schema
//! encoding): the official Foxglove schemas (`foxglove.CompressedImage`, `foxglove.RawImage`,
//! `foxglove.FrameTransforms`, `foxglove.SceneUpdate`, `foxglove.Log`, copied under
//! `recording/schemas/`) and `rememnav.Decision` for the step record. Step t is logged at t
//! seconds after time 0; nothing reads the wall clock, so the same records give the same bytes.
//!
//! | topic | schema | per step |
//! |---|---|---|
//! | `/views/<α>/image` | `foxglove.CompressedImage` (JPEG, frame `camera_<α>`) | 6 |
//! | `/views/<α>/depth` | `foxglove.RawImage` (`32FC1`, metres), with [`RecordingOptions::depth`] | 6 |
//! | `/panorama` | `foxglove.CompressedImage` (JPEG, frame `panorama`) | when sent |
//! | `/action/annotated` | `foxglove.CompressedImage` (JPEG, chosen arrow highlighted) | non-stop steps |
//! | `/action/approach` | `foxglove.CompressedImage` (the declined approach arrows) | when present |
//! | `/tf` | `foxglove.FrameTransforms` (`world`→`base`, `base`→`camera_<α>`) | 1 |
//! | `/scene` | `foxglove.SceneUpdate` (entities in `world`) | 1 |
//! | `/decision` | `rememnav.Decision` (the serialised [`crate::StepRecord`]) | 1 |
//! | `/log` | `foxglove.Log` (INFO summary, WARNING per fallback) | 1 + fallbacks |
//!
//! Metadata records: `episode` (the [`RecordingMeta`]) at creation, `outcome` at
//! [`EpisodeRecorder::finish`].

mod error;
mod messages;
mod recorder;
mod schemas;

pub use error::RecordingError;
pub use recorder::{EpisodeRecorder, RecordingMeta, RecordingOptions, RecordingStats};
pub use schemas::{DECISION_SCHEMA, DECISION_SCHEMA_NAME};

#[cfg(test)]
mod tests;
