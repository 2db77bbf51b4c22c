//! The service's parsers (request bodies, multipart, JSON lifting, image decoding), as the
//! service runs them.

pub use crate::commands::serve_fuzzing::{
    ImageKind, MAX_PART_NAME_BYTES, NamedRanges, STEP_CAMERA_PX, STEP_CATEGORIES, StepSummary,
    create, create_seeds, image, image_seeds, lift_then_parse, multipart, plain_parse, step,
    step_seeds,
};
