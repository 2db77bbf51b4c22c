//! Targets for the files parsers.

use crate::Target;

/// This module's targets.
pub const TARGETS: &[Target] = &[];
