//! The targets, one module per area; each module's `TARGETS` lists its own.

// A target is a `fn(&[u8]) -> Result<(), String>` even when it only checks that nothing panics.
#![allow(clippy::unnecessary_wraps)]

pub mod eval;
pub mod files;
pub mod http;
pub mod serve;

use crate::Target;

/// Every group of targets, in the order they run.
pub(crate) const ALL: &[&[Target]] =
    &[http::TARGETS, serve::TARGETS, files::TARGETS, eval::TARGETS];
