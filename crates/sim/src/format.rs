//! The scene file format (`.rvox`), version 1.
//!
//! A scene file is a small fixed header followed by one zstd-compressed payload:
//!
//! ```text
//! offset  size  field
//!      0     8  magic            b"RVOX\r\n\x1a\n" (catches text-mode transfers, like PNG's)
//!      8     4  format version   u32 little-endian, currently 1
//!     12     4  flags            u32, must be 0 (reserved)
//!     16     8  compressed len   u64, bytes of payload that follow the header
//!     24     8  payload len      u64, bytes once decompressed
//!     32     4  payload CRC-32   u32, of the compressed bytes (IEEE, as zlib's crc32)
//!     36     4  reserved         u32, must be 0
//!     40     …  payload          zstd frame, nothing after it
//! ```
//!
//! The decompressed payload is
//!
//! ```text
//!   u32 LE  n, the length of the JSON table
//!   n bytes UTF-8 JSON: {"meta", "voxel_size_m", "origin", "dims", "palette", "objects", "rooms"}
//!   runs    (u16 LE cell value, u32 LE run length) pairs covering nx·ny·nz cells, x-fastest
//! ```
//!
//! The JSON table keeps the object and room tables readable with any zstd + JSON tool; the cells
//! are run-length encoded (a house is mostly air) before compression. A reader refuses any other
//! version with [`SceneFileProblem::UnsupportedVersion`]; a version bump is needed for any change
//! an older reader would misread.
//!
//! Every decoding failure names its cause and position: truncation (section, offset, bytes needed
//! and available), checksum mismatch, decompression failure, or an invalid field (name and payload
//! offset). Decoding never panics and never allocates more than the header-declared payload size,
//! which is itself bounded.

use std::io::Write;
use std::path::Path;

use rememnav_geometry::{Point3, Real};
use serde::{Deserialize, Serialize};

use crate::error::{SceneFileProblem, SimError};
use crate::scene::{MAX_CELLS, ObjectInfo, RoomInfo, Scene, SceneMeta, Surface, VoxelGrid};

/// The magic bytes every scene file starts with.
pub const MAGIC: [u8; 8] = *b"RVOX\r\n\x1a\n";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// The conventional file extension.
pub const EXTENSION: &str = "rvox";

const HEADER_LEN: usize = 40;
/// Largest accepted decompressed payload: a full grid of single-voxel runs plus the tables.
const MAX_PAYLOAD: u64 = MAX_CELLS * 6 + (64 << 20);

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    meta: SceneMeta,
    voxel_size_m: Real,
    origin: [Real; 3],
    dims: [u32; 3],
    palette: Vec<Surface>,
    objects: Vec<ObjectInfo>,
    rooms: Vec<RoomInfo>,
}

fn encode_payload(scene: &Scene) -> Result<Vec<u8>, SimError> {
    let grid = scene.grid();
    let origin = grid.origin();
    let table = Table {
        meta: scene.meta().clone(),
        voxel_size_m: grid.voxel_size_m(),
        origin: [origin.x, origin.y, origin.z],
        dims: grid.dims(),
        palette: scene.palette().to_vec(),
        objects: scene.objects().to_vec(),
        rooms: scene.rooms().to_vec(),
    };
    let json = serde_json::to_vec(&table).map_err(|e| SimError::InvalidParameter {
        field: "scene",
        reason: format!("cannot be encoded as JSON: {e}"),
    })?;
    let mut payload = Vec::with_capacity(json.len() + 4 + grid.cells().len() / 8);
    payload.extend_from_slice(&(json.len() as u32).to_le_bytes());
    payload.extend_from_slice(&json);
    let mut cells = grid.cells().iter().copied();
    if let Some(first) = cells.next() {
        let (mut value, mut run) = (first, 1u32);
        for c in cells {
            if c == value && run < u32::MAX {
                run += 1;
            } else {
                payload.extend_from_slice(&value.to_le_bytes());
                payload.extend_from_slice(&run.to_le_bytes());
                (value, run) = (c, 1);
            }
        }
        payload.extend_from_slice(&value.to_le_bytes());
        payload.extend_from_slice(&run.to_le_bytes());
    }
    Ok(payload)
}

/// Encodes a scene as the bytes of a scene file.
///
/// # Errors
/// [`SimError::InvalidParameter`] if compression fails (it does not for in-memory buffers).
pub fn encode_scene(scene: &Scene) -> Result<Vec<u8>, SimError> {
    let payload = encode_payload(scene)?;
    let compressed = zstd::bulk::compress(&payload, 9).map_err(|e| SimError::InvalidParameter {
        field: "scene",
        reason: format!("zstd compression failed: {e}"),
    })?;
    let mut out = Vec::with_capacity(HEADER_LEN + compressed.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&compressed).to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&compressed);
    Ok(out)
}

fn le_u32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn le_u64(b: &[u8], at: usize) -> u64 {
    let mut x = [0u8; 8];
    x.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(x)
}

fn truncated(section: &'static str, offset: usize, needed: u64, len: usize) -> SceneFileProblem {
    SceneFileProblem::Truncated {
        section,
        offset: offset as u64,
        needed,
        available: len.saturating_sub(offset) as u64,
    }
}

fn field(field: impl Into<String>, offset: usize, reason: impl Into<String>) -> SceneFileProblem {
    SceneFileProblem::Field { field: field.into(), offset: offset as u64, reason: reason.into() }
}

/// Decodes the bytes of a scene file.
///
/// # Errors
/// A [`SceneFileProblem`] that says what is wrong and where.
pub fn decode_scene(bytes: &[u8]) -> Result<Scene, SceneFileProblem> {
    let magic_len = bytes.len().min(MAGIC.len());
    if bytes[..magic_len] != MAGIC[..magic_len] {
        return Err(SceneFileProblem::BadMagic {
            expected: String::from_utf8_lossy(&MAGIC).escape_debug().to_string(),
            found: String::from_utf8_lossy(&bytes[..magic_len]).escape_debug().to_string(),
        });
    }
    if bytes.len() < 12 {
        return Err(truncated("header", 0, HEADER_LEN as u64, bytes.len()));
    }
    let version = le_u32(bytes, 8);
    if version != FORMAT_VERSION {
        return Err(SceneFileProblem::UnsupportedVersion {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(truncated("header", 0, HEADER_LEN as u64, bytes.len()));
    }
    let flags = le_u32(bytes, 12);
    if flags != 0 {
        return Err(field("header.flags", 12, format!("must be 0, got {flags:#x}")));
    }
    if le_u32(bytes, 36) != 0 {
        return Err(field("header.reserved", 36, "must be 0"));
    }
    let compressed_len = le_u64(bytes, 16);
    let payload_len = le_u64(bytes, 24);
    let expected_crc = le_u32(bytes, 32);
    if payload_len > MAX_PAYLOAD {
        return Err(field(
            "header.payload_len",
            24,
            format!("{payload_len} bytes exceeds the limit of {MAX_PAYLOAD}"),
        ));
    }
    let available = (bytes.len() - HEADER_LEN) as u64;
    if available < compressed_len {
        return Err(truncated("payload", HEADER_LEN, compressed_len, bytes.len()));
    }
    if available > compressed_len {
        return Err(field(
            "file",
            HEADER_LEN + compressed_len as usize,
            format!("{} unexpected bytes after the payload", available - compressed_len),
        ));
    }
    let compressed = &bytes[HEADER_LEN..];
    let found_crc = crc32fast::hash(compressed);
    if found_crc != expected_crc {
        return Err(SceneFileProblem::Checksum { expected: expected_crc, found: found_crc });
    }
    let payload = zstd::bulk::decompress(compressed, payload_len as usize)
        .map_err(|e| SceneFileProblem::Decompress { reason: e.to_string() })?;
    if payload.len() as u64 != payload_len {
        return Err(SceneFileProblem::Decompress {
            reason: format!("payload is {} bytes, header says {payload_len}", payload.len()),
        });
    }
    decode_payload(&payload)
}

fn decode_payload(p: &[u8]) -> Result<Scene, SceneFileProblem> {
    if p.len() < 4 {
        return Err(field("table length", 0, "payload shorter than 4 bytes"));
    }
    let json_len = le_u32(p, 0) as usize;
    let json = p.get(4..4 + json_len).ok_or_else(|| {
        field("table", 4, format!("declares {json_len} bytes but the payload has {}", p.len() - 4))
    })?;
    let table: Table =
        serde_json::from_slice(json).map_err(|e| field("table", 4, e.to_string()))?;
    let [nx, ny, nz] = table.dims;
    let total = u64::from(nx) * u64::from(ny) * u64::from(nz);
    if total == 0 || total > MAX_CELLS {
        return Err(field("table.dims", 4, format!("{:?} is not a valid grid size", table.dims)));
    }
    let mut cells = Vec::with_capacity(total as usize);
    let mut at = 4 + json_len;
    while at < p.len() {
        if p.len() - at < 6 {
            return Err(field("cells", at, "ends inside a run"));
        }
        let value = u16::from_le_bytes([p[at], p[at + 1]]);
        let run = u64::from(le_u32(p, at + 2));
        if run == 0 || cells.len() as u64 + run > total {
            return Err(field(
                "cells",
                at,
                format!(
                    "run of {run} cells at cell {} overflows the {total}-cell grid",
                    cells.len()
                ),
            ));
        }
        cells.resize(cells.len() + run as usize, value);
        at += 6;
    }
    if cells.len() as u64 != total {
        return Err(field(
            "cells",
            at,
            format!("runs cover {} cells, the grid has {total}", cells.len()),
        ));
    }
    let [ox, oy, oz] = table.origin;
    let grid =
        VoxelGrid::from_cells(table.voxel_size_m, Point3::new(ox, oy, oz), table.dims, cells)
            .map_err(|e| field("table", 4, e.to_string()))?;
    Scene::from_parts(table.meta, grid, table.palette, table.objects, table.rooms)
        .map_err(|e| field("table", 4, e.to_string()))
}

/// Writes a scene file, atomically: the bytes go to a temporary file beside `path` that is
/// renamed over it only once complete, so a crash never leaves a half-written scene.
///
/// # Errors
/// [`SimError::Io`] naming the file when it cannot be written.
pub fn save_scene(scene: &Scene, path: &Path) -> Result<(), SimError> {
    let bytes = encode_scene(scene)?;
    write_atomically(path, &bytes)
}

/// Writes `bytes` to `path` by atomic rename: a temporary file in the same directory
/// (`tempfile`, removed again on any failure), written and synced to disk, then renamed over
/// `path`. A reader or a crash sees the old file or the new one, never a mix. The directory is
/// not synced: a power loss right after may keep the old file.
///
/// # Errors
/// [`SimError::Io`] naming the file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    let io = |action, error| SimError::Io { action, path: path.to_path_buf(), error };
    let Some(file_name) = path.file_name() else {
        let error = std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path");
        return Err(io("writing", error));
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut prefix = std::ffi::OsString::from(".");
    prefix.push(file_name);
    prefix.push(".");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    // A temporary file is private to its owner; the file it becomes gets the permissions of
    // the file it replaces, or those of a plain new file (both under the umask, as `open` is).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        let mode = std::fs::metadata(path).map_or(0o666, |m| m.permissions().mode() & 0o7777);
        builder.permissions(std::fs::Permissions::from_mode(mode));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(|e| io("creating a temporary file for", e))?;
    tmp.write_all(bytes).and_then(|()| tmp.as_file().sync_all()).map_err(|e| io("writing", e))?;
    tmp.persist(path).map_err(|e| io("renaming a temporary file onto", e.error))?;
    Ok(())
}

/// Reads a scene file.
///
/// # Errors
/// [`SimError::Io`] when the file cannot be read, [`SimError::SceneFile`] (with the path and
/// the [`SceneFileProblem`]) when its contents are not a valid scene.
pub fn load_scene(path: &Path) -> Result<Scene, SimError> {
    let bytes = std::fs::read(path).map_err(|error| SimError::Io {
        action: "reading",
        path: path.to_path_buf(),
        error,
    })?;
    decode_scene(&bytes)
        .map_err(|problem| SimError::SceneFile { problem, path: path.to_path_buf() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::category::{Category, RoomType};
    use crate::scene::{Aabb, Material, SceneBuilder, Texture};

    fn scene() -> Scene {
        let meta = SceneMeta { name: "unit".into(), seed: Some(7), generator: "test".into() };
        let mut b = SceneBuilder::new(meta, [2.0, 1.5, 1.0], 0.05).unwrap();
        let room = b.add_room(
            RoomType::Bedroom,
            Aabb::from_corners(Point3::new(0.0, 0.0, 0.0), Point3::new(2.0, 1.5, 1.0)),
        );
        let floor = b.add_object(Category::Floor, Some(room));
        let bed = b.add_object(Category::Bed, Some(room));
        b.fill_box(
            floor,
            Material::new([150, 120, 90], Texture::Wood),
            Point3::new(0.0, 0.0, -0.05),
            Point3::new(2.0, 1.5, 0.0),
        );
        b.fill_box(
            bed,
            Material::new([240, 240, 230], Texture::Fabric),
            Point3::new(0.5, 0.2, 0.0),
            Point3::new(1.5, 1.2, 0.45),
        );
        b.finish()
    }

    #[test]
    fn round_trip_is_exact() {
        let s = scene();
        let bytes = encode_scene(&s).unwrap();
        assert_eq!(&bytes[..8], &MAGIC);
        assert_eq!(decode_scene(&bytes).unwrap(), s);
        // Deterministic bytes.
        assert_eq!(encode_scene(&s).unwrap(), bytes);
    }

    #[test]
    fn every_truncation_is_reported_without_panicking() {
        let bytes = encode_scene(&scene()).unwrap();
        for cut in 0..bytes.len() {
            let err = decode_scene(&bytes[..cut]).unwrap_err();
            let expected = matches!(err, SceneFileProblem::Truncated { .. })
                || (cut < MAGIC.len() && matches!(err, SceneFileProblem::BadMagic { .. }));
            assert!(expected, "cut at {cut}: unexpected {err}");
        }
        let err = decode_scene(&bytes[..bytes.len() - 3]).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "truncated: payload needs {} bytes at offset 40 but the file has {}",
                bytes.len() - 40,
                bytes.len() - 43
            )
        );
    }

    #[test]
    fn corruption_version_and_magic_are_named() {
        let bytes = encode_scene(&scene()).unwrap();
        let mut corrupt = bytes.clone();
        let last = corrupt.len() - 5;
        corrupt[last] ^= 0x40;
        assert!(matches!(decode_scene(&corrupt), Err(SceneFileProblem::Checksum { .. })));
        let mut v2 = bytes.clone();
        v2[8] = 2;
        assert_eq!(
            decode_scene(&v2).unwrap_err().to_string(),
            "format version 2 is not supported (this build reads version 1)"
        );
        let err = decode_scene(b"PK\x03\x04 not a scene").unwrap_err();
        assert!(err.to_string().starts_with("not a rememnav scene"), "{err}");
        let mut trailing = bytes;
        trailing.push(0);
        assert!(decode_scene(&trailing).unwrap_err().to_string().contains("unexpected bytes"));
    }

    proptest::proptest! {
        #[test]
        fn corrupted_files_never_panic(
            flips in proptest::collection::vec((0usize..10_000, 0u8..=255), 1..8),
            garbage in proptest::collection::vec(0u8..=255, 0..200),
        ) {
            let mut bytes = encode_scene(&scene()).unwrap();
            for (at, x) in flips {
                let i = at % bytes.len();
                bytes[i] ^= x;
            }
            let _ = decode_scene(&bytes);
            let _ = decode_scene(&garbage);
            let mut with_magic = MAGIC.to_vec();
            with_magic.extend_from_slice(&garbage);
            let _ = decode_scene(&with_magic);
        }

        #[test]
        fn corrupted_payloads_never_panic(
            flips in proptest::collection::vec((0usize..100_000, 0u8..=255), 1..8),
            cut in 0usize..100_000,
        ) {
            let mut payload = encode_payload(&scene()).unwrap();
            for (at, x) in flips {
                let i = at % payload.len();
                payload[i] ^= x;
            }
            let _ = decode_payload(&payload);
            let _ = decode_payload(&payload[..cut % payload.len()]);
        }
    }

    #[test]
    fn save_and_load_name_the_file() {
        let dir = std::env::temp_dir().join(format!("rememnav-format-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.rvox");
        save_scene(&scene(), &path).unwrap();
        assert_eq!(load_scene(&path).unwrap(), scene());
        let missing = dir.join("missing.rvox");
        let err = load_scene(&missing).unwrap_err().to_string();
        assert!(err.starts_with("reading failed: ") && err.ends_with("missing.rvox"), "{err}");
        std::fs::write(&path, b"RVOX\r\n\x1a\n\x01\x00").unwrap();
        let err = load_scene(&path).unwrap_err().to_string();
        assert!(err.starts_with("truncated: header") && err.ends_with("a.rvox"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
