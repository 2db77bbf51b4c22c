//! Errors of the simulator crate.

use std::path::PathBuf;

/// Everything that can go wrong in `rememnav-sim`.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A name (category, room type, …) that is not known.
    #[error("unknown {kind} {name:?}, expected one of {expected}")]
    UnknownName {
        /// What kind of name, e.g. `"Category"`.
        kind: &'static str,
        /// The name given.
        name: String,
        /// The accepted names, comma-separated.
        expected: String,
    },
    /// A scene or builder parameter out of range.
    #[error("invalid scene parameter {field}: {reason}")]
    InvalidParameter {
        /// The parameter, e.g. `"voxel_size_m"`.
        field: &'static str,
        /// What was wrong, with the value.
        reason: String,
    },
    /// A scene file could not be read as a scene (see [`crate::format`]).
    #[error("{problem}: {path}")]
    SceneFile {
        /// The problem, saying where in the file.
        problem: SceneFileProblem,
        /// The file.
        path: PathBuf,
    },
    /// A file could not be read or written.
    #[error("{action} failed: {error}: {path}")]
    Io {
        /// What was being done, e.g. `"reading"`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The OS error (part of the message, so not repeated as a source in error chains).
        error: std::io::Error,
    },
    /// Writing to a caller-supplied stream (not a named file) failed.
    #[error("writing {what} failed: {source}")]
    Write {
        /// What was being written, e.g. `"PLY mesh"`.
        what: &'static str,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Invalid geometry input (camera, pose).
    #[error(transparent)]
    Geometry(#[from] rememnav_geometry::GeometryError),
}

/// Why a scene file could not be decoded. Each variant says where.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SceneFileProblem {
    /// The file does not start with the scene magic bytes.
    #[error(
        "not a rememnav scene (expected magic bytes {expected:?} at offset 0, found {found:?})"
    )]
    BadMagic {
        /// The expected magic.
        expected: String,
        /// What the file starts with.
        found: String,
    },
    /// The file was written by a format version this build cannot read.
    #[error("format version {found} is not supported (this build reads version {supported})")]
    UnsupportedVersion {
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        supported: u32,
    },
    /// The file ends before a section is complete.
    #[error(
        "truncated: {section} needs {needed} bytes at offset {offset} but the file has {available}"
    )]
    Truncated {
        /// The section being read.
        section: &'static str,
        /// Byte offset of the section.
        offset: u64,
        /// Bytes needed.
        needed: u64,
        /// Bytes available from the offset.
        available: u64,
    },
    /// The payload's checksum does not match the header.
    #[error("corrupt: payload checksum is {found:#010x}, header says {expected:#010x}")]
    Checksum {
        /// CRC-32 stored in the header.
        expected: u32,
        /// CRC-32 of the bytes read.
        found: u32,
    },
    /// The payload could not be decompressed.
    #[error("corrupt: payload does not decompress ({reason})")]
    Decompress {
        /// The decompressor's message.
        reason: String,
    },
    /// A field of the decoded payload is invalid.
    #[error("corrupt: {field} at payload offset {offset}: {reason}")]
    Field {
        /// The field, e.g. `"objects[3].category"`.
        field: String,
        /// Offset in the decompressed payload.
        offset: u64,
        /// What is wrong.
        reason: String,
    },
}
