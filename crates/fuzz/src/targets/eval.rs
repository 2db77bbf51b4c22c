//! Targets for the eval parsers.

use crate::Target;

/// This module's targets.
pub const TARGETS: &[Target] = &[];
