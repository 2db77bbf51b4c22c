//! The targets, one module per area; each module's `TARGETS` lists its own.

pub mod eval;
pub mod files;
pub mod http;
pub mod serve;

use crate::Target;

/// Every group of targets, in the order they run.
pub(crate) const ALL: &[&[Target]] = &[http::TARGETS, serve::TARGETS, files::TARGETS, eval::TARGETS];
