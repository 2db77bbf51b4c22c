//! Entry points for `rememnav-fuzz` (crates/fuzz): the parsers of the service and the
//! evaluation that face the network or a file, reachable from outside the crate. Not a stable
//! API.

pub mod eval;
#[cfg(feature = "cli")]
pub mod serve;

/// The file name an episode or scene id becomes under a run directory.
pub fn file_name_for_id(id: &str, extension: &str) -> String {
    crate::paths::file_name_for_id(id, extension)
}
