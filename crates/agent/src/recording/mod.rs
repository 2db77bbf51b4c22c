//! Per-episode MCAP recordings for Foxglove: camera views, the annotated action view, the
//! panorama, transforms, a 3D scene (trajectory, memory, trigger hits, goal estimates), the
//! decision of every step and a log line per step (feature `recording`, on by default).
//!
//! Messages are written through the Foxglove SDK (`foxglove` crate): the Foxglove messages typed,
//! in the SDK's encoding (protobuf, with their schemas in the file; images as raw JPEG bytes),
//! on a context of the recording's own, with the SDK's MCAP writer (zstd chunks). The step
//! record is our own message, `rememnav.Decision`: JSON with the JSON Schema
//! `recording/schemas/Decision.json`. Step t is logged at t seconds after time 0; nothing reads
//! the wall clock, so the same records give the same bytes.
//!
//! | topic | schema | per step |
//! |---|---|---|
//! | `/views/<α>/image` | `foxglove.CompressedImage` (JPEG, frame `camera_<α>`) | 6 |
//! | `/views/<α>/depth` | `foxglove.RawImage` (`16UC1`, millimetres), with [`RecordingOptions::depth`] | 6 |
//! | `/panorama` | `foxglove.CompressedImage` (JPEG, frame `panorama`) | when sent |
//! | `/action/annotated` | `foxglove.CompressedImage` (JPEG, chosen arrow highlighted) | non-stop steps |
//! | `/action/navigability` | `foxglove.RawImage` (`mono8`, the final view's mask), with [`RecordingOptions::navigability`] | non-stop steps |
//! | `/action/approach` | `foxglove.CompressedImage` (the declined approach arrows) | when present |
//! | `/tf` | `foxglove.FrameTransforms` (`world`→`base`, `base`→`camera_<α>`) | 1 |
//! | `/scene` | `foxglove.SceneUpdate` (entities in `world`) | 1 |
//! | `/decision` | `rememnav.Decision` (the serialised [`crate::StepRecord`]) | 1 |
//! | `/log` | `foxglove.Log` (INFO summary, WARNING per fallback) | 1 + fallbacks |
//!
//! Metadata records: `episode` (the [`RecordingMeta`]) at creation, `outcome` at
//! [`EpisodeRecorder::finish`].

mod error;
#[cfg(feature = "live")]
mod live;
mod messages;
mod recorder;
mod schemas;

pub use error::RecordingError;
#[cfg(feature = "live")]
pub use live::{LiveEpisode, LiveOptions, LiveView};
pub use recorder::{EpisodeRecorder, RecordingMeta, RecordingOptions, RecordingStats};
pub use schemas::{DECISION_SCHEMA, DECISION_SCHEMA_NAME};

#[cfg(test)]
mod tests;
