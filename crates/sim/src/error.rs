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
    /// A [`crate::SimConfig`] field is out of its bounds ([`crate::SimConfig::validate`]).
    #[error("sim config field `{field}` must be {expected}, got {value}")]
    Config {
        /// Dotted field path, e.g. `"body.radius_m"`.
        field: &'static str,
        /// What is expected, e.g. `"1 to 100000"`.
        expected: &'static str,
        /// The value given.
        value: String,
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
    /// An episode file could not be read as episodes (see [`crate::episodes`]).
    #[error("{problem}: {path}")]
    EpisodeFile {
        /// The problem, naming the episode and field where there is one.
        problem: EpisodeProblem,
        /// The file.
        path: PathBuf,
    },
    /// An episode set (not read from a file) fails its checks.
    #[error(transparent)]
    Episodes(#[from] EpisodeProblem),
    /// An episode whose start its scene does not allow: outside the scene, off the floor plane,
    /// inside an obstacle or not on navigable floor. The episode cannot run; this is not a
    /// navigation failure.
    #[error("episode {episode_id:?}: start_position {position:?} {reason}")]
    EpisodeStart {
        /// The episode.
        episode_id: String,
        /// Its start position `[x, y, z]` (world frame, metres).
        position: [f64; 3],
        /// What is wrong with it, with the scene's extent where that helps.
        reason: String,
    },
}

/// Why an episode file or set is not valid. Each variant says where.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EpisodeProblem {
    /// The file, or its decompressed gzip stream, is larger than the limit
    /// ([`crate::episodes::MAX_EPISODE_FILE_BYTES`]).
    #[error("episode file: {what} exceeds the limit of {limit_bytes} bytes")]
    TooLarge {
        /// `"file"` or `"decompressed gzip stream"`.
        what: &'static str,
        /// The limit.
        limit_bytes: u64,
    },
    /// The gzip stream is corrupt or ends early.
    #[error("episode file: gzip stream does not decompress ({reason})")]
    Gzip {
        /// The decompressor's message.
        reason: String,
    },
    /// The document is not JSON of the episode set's shape.
    #[error("episode file is not a valid episode set: {path}: {reason}")]
    Json {
        /// Where in the document, e.g. `episodes[3].start_position[0]` (`.` for the whole).
        path: String,
        /// The parser's message, with line and column.
        reason: String,
    },
    /// A field of the set outside the episodes (`format`, `goals_by_category[…]`, …).
    #[error("episode file: {field} {reason}")]
    Field {
        /// The field.
        field: String,
        /// What is wrong, with the value.
        reason: String,
    },
    /// A field of one episode.
    #[error("episode {index} ({episode_id}): {field} {reason}")]
    Episode {
        /// Position of the episode in the file.
        index: usize,
        /// Its id, debug-quoted and cut to a readable length.
        episode_id: String,
        /// The field, e.g. `start_position`.
        field: &'static str,
        /// What is wrong, with the value.
        reason: String,
    },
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
