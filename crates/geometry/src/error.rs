//! Errors of the geometry crate.

/// Invalid input to a geometry constructor or conversion.
///
/// Every variant names the offending field and the value that was given, so a user who passed a
/// bad camera or pose in a config file can find it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A value that must be a finite number was NaN or infinite.
    #[error("{field} must be finite, got {value:?}")]
    NonFinite {
        /// Name of the field, e.g. `"hfov_rad"`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A value was outside its allowed range.
    #[error("{field} must be {expected}, got {value:?}")]
    OutOfRange {
        /// Name of the field, e.g. `"r_m"`.
        field: &'static str,
        /// The allowed range in words, e.g. `"in (0, π) radians"`.
        expected: &'static str,
        /// The value given.
        value: f64,
    },
    /// An image dimension was zero or too large.
    #[error("image size must be between 1×1 and 65536×65536 pixels, got {width}×{height}")]
    ImageSize {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// A buffer's length did not match the image size it was declared with.
    #[error("{what} has {actual} elements, expected {expected} for a {width}×{height} image")]
    BufferLength {
        /// What the buffer is, e.g. `"mask data"`.
        what: &'static str,
        /// Elements found.
        actual: usize,
        /// Elements expected (`width × height`).
        expected: usize,
        /// Declared width.
        width: u32,
        /// Declared height.
        height: u32,
    },
    /// A view angle was not one of the six panorama labels.
    #[error("view angle must be one of 30, 90, 150, 210, 270, 330 degrees, got {degrees:?}")]
    UnknownView {
        /// The angle given, in degrees.
        degrees: i64,
    },
    /// A Habitat quaternion was not usable as a yaw-only rotation.
    #[error("habitat rotation [x, y, z, w] = {quaternion:?} {reason}")]
    HabitatRotation {
        /// The quaternion as given, in Habitat's `[x, y, z, w]` order.
        quaternion: [f64; 4],
        /// Why it was refused.
        reason: &'static str,
    },
}

/// Checks that `value` is finite, naming `field` in the error.
pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, GeometryError> {
    if value.is_finite() { Ok(value) } else { Err(GeometryError::NonFinite { field, value }) }
}
