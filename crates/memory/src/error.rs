//! Errors of the memory crate.

/// Invalid input to the memory, the trigger or the goal buffer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MemoryError {
    /// The memory capacity K must be at least 1.
    #[error("memory capacity K must be at least 1, got {capacity}")]
    ZeroCapacity {
        /// The capacity given.
        capacity: usize,
    },
    /// τθ must be a finite angle in (0, π].
    #[error("trigger threshold tau_theta_rad must be in (0, π], got {value:?}")]
    Threshold {
        /// The value given.
        value: f64,
    },
    /// The navigability mask does not have the camera's image size.
    #[error(
        "navigability mask is {mask_width}×{mask_height} but the camera image is {image_width}×{image_height}"
    )]
    MaskSize {
        /// Mask width.
        mask_width: u32,
        /// Mask height.
        mask_height: u32,
        /// Camera image width.
        image_width: u32,
        /// Camera image height.
        image_height: u32,
    },
    /// A position was NaN or infinite.
    #[error("{what} must have finite coordinates, got {position:?}")]
    NonFinitePosition {
        /// What the position is, e.g. `"goal estimate"`.
        what: &'static str,
        /// The coordinates given.
        position: [f64; 3],
    },
}
