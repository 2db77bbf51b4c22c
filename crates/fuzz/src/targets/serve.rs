//! Targets for the serve parsers.

use crate::Target;

/// This module's targets.
pub const TARGETS: &[Target] = &[];
