//! Targets for the file parsers: `.rvox` scenes (the whole file, and the payload behind a valid
//! header) and episode files (JSON and gzip).

use std::io::Write;

use rememnav_geometry::Point3;
use rememnav_sim::format::{decode_payload, decode_scene, encode_payload, encode_scene};
use rememnav_sim::{
    Aabb, Category, EpisodeConfig, EpisodeProblem, EpisodeSet, Material, RoomType, Scene,
    SceneBuilder, SceneMeta, Texture, generate_episodes,
};

use crate::Target;

/// This module's targets.
pub const TARGETS: &[Target] = &[
    Target {
        name: "rvox",
        about: ".rvox scene files (header, checksum, zstd frame, payload): never a panic; a decoded \
                scene encodes and decodes to itself",
        run: rvox,
        seeds: rvox_seeds,
        max_len: 4096,
        test_cases: 3_000,
    },
    Target {
        name: "rvox_payload",
        about: ".rvox payloads (`{TABLE…} NUL RUNS`, or a raw payload) behind a valid header: \
                never a panic; a decoded scene encodes and decodes to itself",
        run: rvox_payload,
        seeds: rvox_payload_seeds,
        max_len: 8192,
        test_cases: 3_000,
    },
    Target {
        name: "episodes",
        about: "episode files (JSON or gzip): never a panic; gzip is transparent (the JSON and its \
                gzip read the same); a set read writes and reads back to itself",
        run: episodes,
        seeds: episode_seeds,
        max_len: 16 << 10,
        test_cases: 2_000,
    },
];

const M: Material = Material::new([120, 110, 100], Texture::Wood);

/// Small scenes that cover the tables: rooms, objects with and without a room, several
/// surfaces, a non-zero origin. Each encodes to a few hundred bytes.
fn small_scenes() -> Vec<Scene> {
    let meta =
        |name: &str| SceneMeta { name: name.into(), seed: Some(3), generator: "fuzz".into() };
    let mut scenes = Vec::new();
    if let Ok(mut b) = SceneBuilder::new(meta("tiny"), [1.0, 0.5, 0.5], 0.1) {
        let floor = b.add_object(Category::Floor, None);
        b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.1), Point3::new(1.0, 0.5, 0.0));
        let chair = b.add_object(Category::Chair, None);
        b.fill_box(chair, M, Point3::new(0.2, 0.1, 0.0), Point3::new(0.4, 0.3, 0.4));
        scenes.push(b.finish());
    }
    if let Ok(mut b) = SceneBuilder::new(meta("two-rooms"), [2.0, 1.0, 0.6], 0.2) {
        let left = b.add_room(
            RoomType::Bedroom,
            Aabb::from_corners(Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 1.0, 0.6)),
        );
        let right = b.add_room(
            RoomType::Kitchen,
            Aabb::from_corners(Point3::new(1.0, 0.0, 0.0), Point3::new(2.0, 1.0, 0.6)),
        );
        let floor = b.add_object(Category::Floor, None);
        b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.2), Point3::new(2.0, 1.0, 0.0));
        let bed = b.add_object(Category::Bed, Some(left));
        b.fill_box(
            bed,
            Material::new([240, 240, 230], Texture::Fabric),
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.6, 0.6, 0.4),
        );
        let plant = b.add_object(Category::Plant, Some(right));
        b.fill_box(
            plant,
            Material::new([40, 140, 40], Texture::Leaf),
            Point3::new(1.6, 0.6, 0.0),
            Point3::new(1.8, 0.8, 0.6),
        );
        let tv = b.add_object(Category::TvMonitor, Some(right));
        b.fill_voxel(tv, Material::new([10, 10, 10], Texture::Glass), [9, 4, 2]);
        scenes.push(b.finish());
    }
    scenes
}

fn rvox_seeds() -> Vec<Vec<u8>> {
    small_scenes().iter().filter_map(|s| encode_scene(s).ok()).collect()
}

/// `Err` when `scene` does not come back from its file and its payload as it is.
fn round_trip(scene: &Scene) -> Result<(), String> {
    let bytes = encode_scene(scene).map_err(|e| format!("a decoded scene does not encode: {e}"))?;
    match decode_scene(&bytes) {
        Ok(again) if again == *scene => {}
        Ok(_) => return Err("decode(encode(scene)) is another scene".into()),
        Err(e) => return Err(format!("decode(encode(scene)) fails: {e}")),
    }
    let payload =
        encode_payload(scene).map_err(|e| format!("a decoded scene does not encode: {e}"))?;
    match decode_payload(&payload) {
        Ok(again) if again == *scene => Ok(()),
        Ok(_) => Err("decode_payload(encode_payload(scene)) is another scene".into()),
        Err(e) => Err(format!("decode_payload(encode_payload(scene)) fails: {e}")),
    }
}

fn rvox(data: &[u8]) -> Result<(), String> {
    if let Ok(scene) = decode_scene(data) {
        round_trip(&scene)?;
    }
    // The same bytes with the compressed length and the checksum made right, so that mutations
    // of the compressed bytes reach the zstd frame checks and the decompressor.
    if data.len() >= 40 {
        let mut fixed = data.to_vec();
        fixed[16..24].copy_from_slice(&((data.len() - 40) as u64).to_le_bytes());
        let crc = crc32fast::hash(&data[40..]);
        fixed[32..36].copy_from_slice(&crc.to_le_bytes());
        if let Ok(scene) = decode_scene(&fixed) {
            round_trip(&scene)?;
        }
    }
    Ok(())
}

fn rvox_payload_seeds() -> Vec<Vec<u8>> {
    let mut seeds = Vec::new();
    for scene in small_scenes() {
        let Ok(payload) = encode_payload(&scene) else { continue };
        let Some(len) = payload.get(..4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        else {
            continue;
        };
        let runs_at = 4 + len as usize;
        // The split form: the table, a NUL, the runs.
        let mut split = payload[4..runs_at].to_vec();
        split.push(0);
        split.extend_from_slice(&payload[runs_at..]);
        seeds.push(split);
        // And the raw payload, length prefix included.
        seeds.push(payload);
    }
    seeds
}

fn rvox_payload(data: &[u8]) -> Result<(), String> {
    // An input starting like a JSON table is `TABLE NUL RUNS`: a table never holds a raw NUL,
    // so the first NUL ends it, and the length prefix is written here so that mutations of the
    // table do not all break it. Any other input is a raw payload, prefix included.
    let split = if data.first() == Some(&b'{') { data.iter().position(|&b| b == 0) } else { None };
    let payload = match split {
        Some(nul) => {
            let mut p = (nul as u32).to_le_bytes().to_vec();
            p.extend_from_slice(&data[..nul]);
            p.extend_from_slice(&data[nul + 1..]);
            p
        }
        None => data.to_vec(),
    };
    if let Ok(scene) = decode_payload(&payload) {
        round_trip(&scene)?;
    }
    Ok(())
}

fn gzip(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    enc.write_all(bytes).map_err(|e| e.to_string())?;
    enc.finish().map_err(|e| e.to_string())
}

/// Episodes of a small house: two rooms with a bed and a plant, three episodes, a few view
/// points per goal (the generator's output, cut short).
fn episode_sets() -> Vec<EpisodeSet> {
    let meta = SceneMeta { name: "fuzz-rooms".into(), seed: None, generator: "fuzz".into() };
    let Ok(mut b) = SceneBuilder::new(meta, [6.2, 3.2, 2.0], 0.05) else { return Vec::new() };
    let floor = b.add_object(Category::Floor, None);
    b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.05), Point3::new(6.2, 3.2, 0.0));
    let wall = b.add_object(Category::Wall, None);
    for (x0, y0, x1, y1) in [
        (0.0, 0.0, 6.2, 0.1),
        (0.0, 3.1, 6.2, 3.2),
        (0.0, 0.0, 0.1, 3.2),
        (6.1, 0.0, 6.2, 3.2),
        (3.05, 0.0, 3.15, 1.1),
        (3.05, 2.1, 3.15, 3.2),
    ] {
        b.fill_box(wall, M, Point3::new(x0, y0, 0.0), Point3::new(x1, y1, 2.0));
    }
    let bed = b.add_object(Category::Bed, None);
    b.fill_box(bed, M, Point3::new(4.6, 0.1, 0.0), Point3::new(6.1, 1.6, 0.5));
    let plant = b.add_object(Category::Plant, None);
    b.fill_box(plant, M, Point3::new(0.3, 2.5, 0.0), Point3::new(0.6, 2.8, 0.9));
    let scene = b.finish();
    let config = EpisodeConfig { per_scene: 3, seed: 11, ..EpisodeConfig::default() };
    let Ok(mut generated) = generate_episodes("fuzz-rooms", &scene, &config) else {
        return Vec::new();
    };
    for goals in generated.goals.values_mut() {
        for g in goals {
            g.view_points.truncate(3);
        }
    }
    let full = EpisodeSet::from_scenes([generated]);
    let mut one = full.clone();
    one.episodes.truncate(1);
    vec![full, one]
}

fn episode_seeds() -> Vec<Vec<u8>> {
    let mut seeds = Vec::new();
    for set in episode_sets() {
        let Ok(json) = serde_json::to_vec(&set) else { continue };
        if let Ok(pretty) = serde_json::to_vec_pretty(&set) {
            seeds.push(pretty);
        }
        seeds.push(json);
    }
    // One gzip seed, for the gzip header and stream checks; the transparency check compresses
    // every JSON input anyway.
    if let Some(gz) = seeds.last().and_then(|json| gzip(json).ok()) {
        seeds.push(gz);
    }
    seeds
}

fn episodes(data: &[u8]) -> Result<(), String> {
    let read = EpisodeSet::from_bytes(data);
    // Gzip is transparent: the gzip of a JSON document reads as the document does.
    if !data.starts_with(&[0x1f, 0x8b]) {
        let through_gzip = EpisodeSet::from_bytes(&gzip(data)?);
        if through_gzip != read {
            return Err(format!(
                "the gzip of the input reads differently: {:?} vs {:?}",
                through_gzip.as_ref().map(|s| s.episodes.len()),
                read.as_ref().map(|s| s.episodes.len())
            ));
        }
    }
    let Ok(set) = read else { return Ok(()) };
    let json = serde_json::to_vec(&set).map_err(|e| format!("a set read does not write: {e}"))?;
    let again: Result<EpisodeSet, EpisodeProblem> = EpisodeSet::from_bytes(&json);
    match again {
        Ok(again) if again == set => Ok(()),
        Ok(_) => Err("a set read, written and read again changed".into()),
        Err(e) => Err(format!("a set read, written and read again fails: {e}")),
    }
}
