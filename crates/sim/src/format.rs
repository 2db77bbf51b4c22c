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
//!     40     …  payload          one zstd frame that declares its content size, nothing after it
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
//! # Decoding untrusted files
//!
//! A scene file is untrusted input. Decoding never panics, and every size in the file is checked
//! before anything is allocated for it:
//!
//! - the file is read up to [`MAX_FILE_BYTES`]; the compressed length must be exactly the bytes
//!   that follow the header;
//! - the payload length is at most [`MAX_PAYLOAD_BYTES`] and at most [`ZSTD_MAX_EXPANSION`] times
//!   the compressed length (no zstd frame expands more), and the zstd frame must declare the same
//!   content size; decompression streams into a buffer that grows only as bytes come out and
//!   stops at the declared size, so a frame that expands further (a zstd bomb) is refused;
//! - the JSON table is at most [`MAX_TABLE_BYTES`]; the grid's voxel size, origin and dims are
//!   checked against [`MIN_VOXEL_SIZE_M`](crate::MIN_VOXEL_SIZE_M),
//!   [`MAX_VOXEL_SIZE_M`](crate::MAX_VOXEL_SIZE_M),
//!   [`MAX_COORDINATE_M`](crate::MAX_COORDINATE_M),
//!   [`MAX_SIDE_CELLS`](crate::MAX_SIDE_CELLS) and [`MAX_CELLS`], and the
//!   runs must cover exactly `nx·ny·nz` cells with values inside the palette, all before the
//!   cells are allocated;
//! - the tables are bounded by [`MAX_PALETTE_ENTRIES`](crate::MAX_PALETTE_ENTRIES),
//!   [`MAX_OBJECTS`](crate::MAX_OBJECTS), [`MAX_ROOMS`](crate::MAX_ROOMS) and
//!   [`MAX_NAME_BYTES`](crate::MAX_NAME_BYTES), and cross-checked as in
//!   [`Scene::from_parts`].
//!
//! Every failure is a [`SceneFileProblem`] that names its cause and position: truncation
//! (section, offset, bytes needed and available), checksum mismatch, decompression failure, or an
//! invalid field (its name, e.g. `table.objects[3].category`, and payload offset).

use std::io::{Read, Write};
use std::path::Path;

use rememnav_geometry::{Point3, Real};
use serde::{Deserialize, Serialize};

use crate::error::{SceneFileProblem, SimError};
use crate::scene::{
    MAX_CELLS, ObjectInfo, RoomInfo, Scene, SceneMeta, Surface, VoxelGrid, check_grid,
};

/// The magic bytes every scene file starts with.
pub const MAGIC: [u8; 8] = *b"RVOX\r\n\x1a\n";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// The conventional file extension.
pub const EXTENSION: &str = "rvox";

const HEADER_LEN: usize = 40;
/// Bytes of one run: a `u16` cell value and a `u32` length.
const RUN_BYTES: u64 = 6;
/// Level of the zstd compression the writer uses.
const ZSTD_LEVEL: i32 = 9;

/// Largest JSON table accepted, bytes.
pub const MAX_TABLE_BYTES: u64 = 64 << 20;
/// Largest decompressed payload accepted: the table and its length, and a full grid of
/// single-cell runs.
pub const MAX_PAYLOAD_BYTES: u64 = 4 + MAX_TABLE_BYTES + RUN_BYTES * MAX_CELLS;
/// Most payload bytes one compressed byte can stand for. Every zstd block regenerates at most
/// 128 KiB and takes at least 4 bytes (an RLE block: a 3-byte header and the repeated byte), so
/// no frame, bomb or not, expands more.
pub const ZSTD_MAX_EXPANSION: u64 = (128 << 10) / 4;
/// Largest scene file read: the header and the largest payload with zstd's worst-case overhead
/// on incompressible data (under 1 %).
pub const MAX_FILE_BYTES: u64 = HEADER_LEN as u64 + MAX_PAYLOAD_BYTES + MAX_PAYLOAD_BYTES / 100;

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

/// The decompressed payload of a scene's file: the JSON table and the run-length encoded cells.
///
/// # Errors
/// [`SimError::InvalidParameter`] when the JSON table would be over [`MAX_TABLE_BYTES`].
pub fn encode_payload(scene: &Scene) -> Result<Vec<u8>, SimError> {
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
    let json_len = u32::try_from(json.len())
        .ok()
        .filter(|&n| u64::from(n) <= MAX_TABLE_BYTES)
        .ok_or_else(|| SimError::InvalidParameter {
            field: "scene",
            reason: format!(
                "its table is {} bytes of JSON, a scene file holds at most {MAX_TABLE_BYTES}",
                json.len()
            ),
        })?;
    let mut payload = Vec::with_capacity(json.len() + 4 + grid.cells().len() / 8);
    payload.extend_from_slice(&json_len.to_le_bytes());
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
/// [`SimError::InvalidParameter`] if the table is over [`MAX_TABLE_BYTES`] or compression fails
/// (it does not for in-memory buffers).
pub fn encode_scene(scene: &Scene) -> Result<Vec<u8>, SimError> {
    file_from_payload(&encode_payload(scene)?)
}

/// The bytes of a scene file holding `payload` (as [`encode_payload`] makes it): the header, the
/// zstd frame and its checksum. For tools that write the payload themselves, and for fuzzing the
/// payload decoder behind a valid header.
///
/// # Errors
/// [`SimError::InvalidParameter`] if compression fails (it does not for in-memory buffers).
pub fn file_from_payload(payload: &[u8]) -> Result<Vec<u8>, SimError> {
    let compressed =
        zstd::bulk::compress(payload, ZSTD_LEVEL).map_err(|e| SimError::InvalidParameter {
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

/// The little-endian `u32` at `at`; the caller has checked that four bytes are there.
fn le_u32(b: &[u8], at: usize) -> u32 {
    let mut x = [0u8; 4];
    x.copy_from_slice(&b[at..at + 4]);
    u32::from_le_bytes(x)
}

/// The little-endian `u64` at `at`; the caller has checked that eight bytes are there.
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

fn field(field: impl Into<String>, offset: u64, reason: impl Into<String>) -> SceneFileProblem {
    SceneFileProblem::Field { field: field.into(), offset, reason: reason.into() }
}

fn decompress_error(reason: impl Into<String>) -> SceneFileProblem {
    SceneFileProblem::Decompress { reason: reason.into() }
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
    let available = (bytes.len() - HEADER_LEN) as u64;
    if available < compressed_len {
        return Err(truncated("payload", HEADER_LEN, compressed_len, bytes.len()));
    }
    if available > compressed_len {
        return Err(field(
            "file",
            HEADER_LEN as u64 + compressed_len,
            format!("{} unexpected bytes after the payload", available - compressed_len),
        ));
    }
    if payload_len > MAX_PAYLOAD_BYTES {
        return Err(field(
            "header.payload_len",
            24,
            format!("{payload_len} bytes exceeds the limit of {MAX_PAYLOAD_BYTES}"),
        ));
    }
    if payload_len > compressed_len.saturating_mul(ZSTD_MAX_EXPANSION) {
        return Err(field(
            "header.payload_len",
            24,
            format!(
                "{payload_len} bytes cannot come out of {compressed_len} compressed bytes (zstd \
                 expands at most {ZSTD_MAX_EXPANSION} times)"
            ),
        ));
    }
    let compressed = &bytes[HEADER_LEN..];
    let found_crc = crc32fast::hash(compressed);
    if found_crc != expected_crc {
        return Err(SceneFileProblem::Checksum { expected: expected_crc, found: found_crc });
    }
    let payload = decompress(compressed, payload_len)?;
    decode_payload(&payload)
}

/// Decompresses the single zstd frame `compressed` that must hold exactly `payload_len` bytes
/// (already checked against the limits), allocating only as bytes come out.
fn decompress(compressed: &[u8], payload_len: u64) -> Result<Vec<u8>, SceneFileProblem> {
    use zstd::zstd_safe::{self, FrameHeaderStatus, FrameType};
    let header = match zstd_safe::get_frame_header(compressed) {
        Ok(FrameHeaderStatus::Complete(header)) => header,
        Ok(FrameHeaderStatus::Incomplete { src_size }) => {
            return Err(decompress_error(format!(
                "the zstd frame header needs {src_size} bytes, the payload has {}",
                compressed.len()
            )));
        }
        Err(code) => {
            return Err(decompress_error(format!(
                "not a zstd frame: {}",
                zstd_safe::get_error_name(code)
            )));
        }
    };
    if header.frameType != FrameType::ZSTD_frame {
        return Err(decompress_error("a skippable zstd frame instead of the payload"));
    }
    if header.frameContentSize != payload_len {
        return Err(decompress_error(
            if header.frameContentSize == zstd_safe::CONTENTSIZE_UNKNOWN {
                "the zstd frame does not declare its content size".to_owned()
            } else {
                format!(
                    "the zstd frame declares {} bytes, header.payload_len says {payload_len}",
                    header.frameContentSize
                )
            },
        ));
    }
    match zstd_safe::find_frame_compressed_size(compressed) {
        Ok(n) if n == compressed.len() => {}
        Ok(n) => {
            return Err(decompress_error(format!(
                "{} bytes after the zstd frame",
                compressed.len().saturating_sub(n)
            )));
        }
        Err(code) => return Err(decompress_error(zstd_safe::get_error_name(code))),
    }
    let decoder = zstd::stream::read::Decoder::with_buffer(compressed)
        .map_err(|e| decompress_error(e.to_string()))?
        .single_frame();
    let payload = read_at_most(decoder, payload_len)
        .map_err(|e| decompress_error(e.to_string()))?
        .ok_or_else(|| {
            decompress_error(format!(
                "payload is more than {payload_len} bytes, as the header says"
            ))
        })?;
    if payload.len() as u64 != payload_len {
        return Err(decompress_error(format!(
            "payload is {} bytes, header says {payload_len}",
            payload.len()
        )));
    }
    Ok(payload)
}

/// Reads `reader` to its end, or `None` when it holds more than `limit` bytes. The buffer never
/// grows past `limit + 1` bytes (a plain `read_to_end` under `take` may double it), and grows
/// only as bytes arrive, so what a hostile stream makes it allocate is what it really delivers.
///
/// # Errors
/// The reader's.
pub(crate) fn read_at_most(reader: impl Read, limit: u64) -> std::io::Result<Option<Vec<u8>>> {
    const CHUNK: usize = 64 << 10;
    let cap = limit.saturating_add(1);
    let mut reader = reader.take(cap);
    let mut out: Vec<u8> = Vec::new();
    let mut chunk = vec![0u8; CHUNK];
    loop {
        let n = match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        let needed = out.len() + n;
        if needed > out.capacity() {
            // Doubling, but never past the cap (which `take` keeps `needed` under).
            let target = (out.capacity().saturating_mul(2).max(needed) as u64).min(cap) as usize;
            out.reserve_exact(target.max(needed) - out.len());
        }
        out.extend_from_slice(&chunk[..n]);
    }
    Ok((out.len() as u64 <= limit).then_some(out))
}

/// Decodes a decompressed payload (see the module docs).
///
/// # Errors
/// [`SceneFileProblem::Field`] naming the field and its payload offset.
pub fn decode_payload(p: &[u8]) -> Result<Scene, SceneFileProblem> {
    if p.len() < 4 {
        return Err(field("table length", 0, "payload shorter than 4 bytes"));
    }
    let json_len = u64::from(le_u32(p, 0));
    let rest = (p.len() - 4) as u64;
    if json_len > MAX_TABLE_BYTES {
        return Err(field(
            "table length",
            0,
            format!("{json_len} bytes exceeds the limit of {MAX_TABLE_BYTES}"),
        ));
    }
    if json_len > rest {
        return Err(field(
            "table",
            4,
            format!("declares {json_len} bytes but the payload has {rest}"),
        ));
    }
    // Both fit in the payload, whose length is a usize.
    let runs_at = 4 + json_len as usize;
    let table = parse_table(&p[4..runs_at])?;
    let table_field = |e: SimError| match e {
        SimError::InvalidParameter { field: name, reason } => {
            field(format!("table.{name}"), 4, reason)
        }
        other => field("table", 4, other.to_string()),
    };
    let [ox, oy, oz] = table.origin;
    let origin = Point3::new(ox, oy, oz);
    // Voxel size, origin and dims are checked before the cells are allocated.
    let total = check_grid(table.voxel_size_m, &origin, table.dims).map_err(table_field)?;
    let cells = decode_runs(&p[runs_at..], runs_at as u64, total, table.palette.len())?;
    let grid = VoxelGrid::from_cells(table.voxel_size_m, origin, table.dims, cells)
        .map_err(table_field)?;
    Scene::from_parts(table.meta, grid, table.palette, table.objects, table.rooms)
        .map_err(table_field)
}

fn parse_table(json: &[u8]) -> Result<Table, SceneFileProblem> {
    let mut de = serde_json::Deserializer::from_slice(json);
    let table: Table = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let name = if path == "." { "table".to_owned() } else { format!("table.{path}") };
        field(name, 4, e.into_inner().to_string())
    })?;
    de.end().map_err(|e| field("table", 4, e.to_string()))?;
    Ok(table)
}

/// The cells of the runs in `runs` (which start at payload offset `at`), which must cover exactly
/// `total` cells with values at most `palette_len`. The runs are checked in a first pass, so
/// that the cells are allocated only for a grid the payload really describes.
fn decode_runs(
    runs: &[u8],
    at: u64,
    total: usize,
    palette_len: usize,
) -> Result<Vec<u16>, SceneFileProblem> {
    let whole = runs.len() - runs.len() % RUN_BYTES as usize;
    if whole != runs.len() {
        return Err(field("cells", at + whole as u64, "ends inside a run"));
    }
    let run_at = |i: usize| at + (i as u64) * RUN_BYTES;
    let mut covered = 0usize;
    for (i, run) in runs.chunks_exact(RUN_BYTES as usize).enumerate() {
        let value = u16::from_le_bytes([run[0], run[1]]);
        let length = le_u32(run, 2) as usize;
        if usize::from(value) > palette_len {
            return Err(field(
                "cells",
                run_at(i),
                format!("cell value {value} refers past the palette of {palette_len} entries"),
            ));
        }
        if length == 0 {
            return Err(field("cells", run_at(i), "a run of 0 cells"));
        }
        match covered.checked_add(length) {
            Some(n) if n <= total => covered = n,
            _ => {
                return Err(field(
                    "cells",
                    run_at(i),
                    format!(
                        "run of {length} cells at cell {covered} overflows the {total}-cell grid"
                    ),
                ));
            }
        }
    }
    if covered != total {
        return Err(field(
            "cells",
            at + runs.len() as u64,
            format!("runs cover {covered} cells, the grid has {total}"),
        ));
    }
    let mut cells = Vec::with_capacity(total);
    for run in runs.chunks_exact(RUN_BYTES as usize) {
        let value = u16::from_le_bytes([run[0], run[1]]);
        cells.extend(std::iter::repeat_n(value, le_u32(run, 2) as usize));
    }
    Ok(cells)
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
    let io = |error| SimError::Io { action: "reading", path: path.to_path_buf(), error };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        let problem =
            field("file", 0, format!("is larger than the limit of {MAX_FILE_BYTES} bytes"));
        return Err(SimError::SceneFile { problem, path: path.to_path_buf() });
    }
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
    fn bounded_reads_stop_one_byte_past_the_limit_and_never_grow_past_it() {
        let ten = [7u8; 10];
        assert_eq!(read_at_most(&ten[..], 10).unwrap().unwrap(), ten);
        assert_eq!(read_at_most(&ten[..], 9).unwrap(), None);
        assert_eq!(read_at_most(&[][..], 0).unwrap().unwrap(), Vec::<u8>::new());
        assert_eq!(read_at_most(&ten[..1], 0).unwrap(), None);
        // 200 KiB under a 150 000-byte limit: refused, and the buffer stopped at 150 001 bytes
        // (doubling from the 64 KiB chunks would have reached 256 KiB).
        let big = vec![1u8; 200 << 10];
        assert_eq!(read_at_most(&big[..], 150_000).unwrap(), None);
        let exact = read_at_most(&big[..150_000], 150_000).unwrap().unwrap();
        assert_eq!(exact.len(), 150_000);
        assert!(exact.capacity() <= 150_001, "{}", exact.capacity());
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
