//! [`RecordingError`].

use std::path::PathBuf;

/// Why a recording could not be written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// Creating, writing or renaming the file failed.
    #[error("cannot write recording: {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The Foxglove SDK's MCAP writer or a channel failed.
    #[error("the MCAP writer failed for recording {}: {message}", path.display())]
    Sdk {
        /// The file.
        path: PathBuf,
        /// The SDK's error, as it words it.
        message: String,
    },
    /// An image is larger than JPEG allows (65535 pixels a side).
    #[error("the {what} image is {width}×{height}, too large for JPEG: {}", path.display())]
    ImageSize {
        /// Which image.
        what: String,
        /// The file.
        path: PathBuf,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
    /// A message could not be serialised.
    #[error("cannot serialise the {what:?} message for recording: {}", path.display())]
    Json {
        /// Which message.
        what: String,
        /// The file.
        path: PathBuf,
        /// The serialiser's error.
        #[source]
        source: serde_json::Error,
    },
    /// Steps must be recorded in order (log times may not decrease).
    #[error("step {step} recorded after step {previous} in recording: {}", path.display())]
    StepOrder {
        /// The step given.
        step: u32,
        /// The last step recorded.
        previous: u32,
        /// The file.
        path: PathBuf,
    },
}
