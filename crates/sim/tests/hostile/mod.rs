//! Hostile files shared by the file tests: hand-made scene headers, payloads with forged dims,
//! gzip bombs.

#![allow(dead_code, reason = "shared by test binaries, each uses a different part")]
#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::io::Write;

use rememnav_geometry::Point3;
use rememnav_sim::format::{MAGIC, encode_payload};
use rememnav_sim::{Category, Material, Scene, SceneBuilder, SceneMeta, Texture};

const M: Material = Material::new([90, 90, 90], Texture::Paint);

/// A 1 m × 0.5 m × 0.5 m scene at 10 cm with a floor and one chair: a file of a few hundred bytes.
pub(crate) fn tiny() -> Scene {
    let meta = SceneMeta { name: "tiny".into(), seed: Some(1), generator: "test".into() };
    let mut b = SceneBuilder::new(meta, [1.0, 0.5, 0.5], 0.1).unwrap();
    let floor = b.add_object(Category::Floor, None);
    b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.1), Point3::new(1.0, 0.5, 0.0));
    let chair = b.add_object(Category::Chair, None);
    b.fill_box(chair, M, Point3::new(0.2, 0.1, 0.0), Point3::new(0.4, 0.3, 0.4));
    b.finish()
}

/// A scene file whose header says `compressed` follows and holds `payload_len` bytes, with a
/// correct checksum (so that the decoder gets past it).
pub(crate) fn hand_made_file(payload_len: u64, compressed: &[u8]) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    out.extend_from_slice(&1u32.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&(compressed.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload_len.to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(compressed).to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(compressed);
    out
}

/// A payload: the JSON table of `scene` with its dims replaced, and `runs`.
pub(crate) fn payload_with_dims(scene: &Scene, dims: [u64; 3], runs: &[(u16, u32)]) -> Vec<u8> {
    let payload = encode_payload(scene).unwrap();
    let json_len = u32::from_le_bytes(payload[..4].try_into().unwrap()) as usize;
    let mut table: serde_json::Value = serde_json::from_slice(&payload[4..4 + json_len]).unwrap();
    table["dims"] = serde_json::json!(dims);
    let json = serde_json::to_vec(&table).unwrap();
    let mut out = (json.len() as u32).to_le_bytes().to_vec();
    out.extend_from_slice(&json);
    for &(value, run) in runs {
        out.extend_from_slice(&value.to_le_bytes());
        out.extend_from_slice(&run.to_le_bytes());
    }
    out
}

/// A gzip file of `gigabytes` GB of zeros, written as it is compressed: each 1 MiB of zeros is
/// deflated with a full flush (which resets the compressor), so every chunk after the first
/// compresses to the same bytes, which are repeated.
pub(crate) fn write_gzip_bomb(path: &std::path::Path, gigabytes: u64) {
    use flate2::{Compress, Compression, FlushCompress};
    let chunk = vec![0u8; 1 << 20];
    let mut deflate = Compress::new(Compression::best(), false);
    let mut compress = |flush| {
        let mut out = Vec::with_capacity(1 << 16);
        deflate.compress_vec(&chunk, &mut out, flush).unwrap();
        assert_eq!(deflate.total_in() % (1 << 20), 0, "the chunk went in whole");
        out
    };
    let first = compress(FlushCompress::Full);
    let repeated = compress(FlushCompress::Full);
    let mut file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    // Gzip header: magic, deflate, no flags, no time, no extra flags, unknown OS.
    file.write_all(&[0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 255]).unwrap();
    file.write_all(&first).unwrap();
    for _ in 1..gigabytes << 10 {
        file.write_all(&repeated).unwrap();
    }
    // A final empty block and a trailer the reader never gets to.
    file.write_all(&[0x03, 0x00]).unwrap();
    file.write_all(&[0; 8]).unwrap();
    file.flush().unwrap();
}
