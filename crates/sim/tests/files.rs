//! Scene and episode files are untrusted input: hand-made hostile `.rvox` files (a header
//! claiming 2^40 voxels, zstd bombs, every truncation), hostile episode files (a 10 GB gzip bomb,
//! a NaN start, ids and counts out of range) and starts that the scene does not allow (inside a
//! wall, outside the scene), through the library's public API. `files_memory.rs` checks how much
//! memory the decoders take for such files.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::io::Write;
use std::sync::Arc;

mod hostile;

use hostile::{hand_made_file, payload_with_dims, tiny, write_gzip_bomb};

use rememnav_geometry::Point3;
use rememnav_sim::episodes::{MAX_EPISODE_FILE_BYTES, MAX_ID_BYTES};
use rememnav_sim::format::{
    MAGIC, MAX_PAYLOAD_BYTES, ZSTD_MAX_EXPANSION, decode_payload, decode_scene, encode_payload,
    encode_scene, file_from_payload,
};
use rememnav_sim::{
    Category, EpisodeConfig, EpisodeProblem, EpisodeSet, Material, Scene, SceneBuilder,
    SceneFileProblem, SceneMeta, SceneRuntime, SimConfig, SimEnvironment, SimError, Texture,
    generate_episodes,
};

const M: Material = Material::new([90, 90, 90], Texture::Paint);

/// Two 4 m × 4 m rooms joined by a 1 m doorway (walls 10 cm thick), a bed in the right room and
/// a plant in the left; the grid covers x 0..8.2 m, y 0..4.2 m.
fn two_rooms() -> Scene {
    let meta = SceneMeta { name: "two-rooms".into(), seed: None, generator: "test".into() };
    let mut b = SceneBuilder::new(meta, [8.2, 4.2, 2.5], 0.05).unwrap();
    let floor = b.add_object(Category::Floor, None);
    b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.05), Point3::new(8.2, 4.2, 0.0));
    let wall = b.add_object(Category::Wall, None);
    for (x0, y0, x1, y1) in [
        (0.0, 0.0, 8.2, 0.1),
        (0.0, 4.1, 8.2, 4.2),
        (0.0, 0.0, 0.1, 4.2),
        (8.1, 0.0, 8.2, 4.2),
        (4.05, 0.0, 4.15, 1.6),
        (4.05, 2.6, 4.15, 4.2),
    ] {
        b.fill_box(wall, M, Point3::new(x0, y0, 0.0), Point3::new(x1, y1, 2.5));
    }
    let bed = b.add_object(Category::Bed, None);
    b.fill_box(bed, M, Point3::new(6.5, 0.1, 0.0), Point3::new(8.1, 2.1, 0.5));
    let plant = b.add_object(Category::Plant, None);
    b.fill_box(plant, M, Point3::new(0.3, 3.5, 0.0), Point3::new(0.6, 3.8, 0.9));
    b.finish()
}

fn field_of(problem: &SceneFileProblem) -> &str {
    match problem {
        SceneFileProblem::Field { field, .. } => field,
        other => panic!("expected a field problem, got {other}"),
    }
}

#[test]
fn a_header_claiming_2_pow_40_voxels_in_a_100_byte_file_is_refused_before_allocating() {
    // The header claims a payload of 2^40 single-voxel runs behind 60 bytes of "compressed" data.
    let file = hand_made_file(6 << 40, &[0u8; 60]);
    assert_eq!(file.len(), 100);
    let problem = decode_scene(&file).unwrap_err();
    assert_eq!(field_of(&problem), "header.payload_len");
    assert_eq!(
        problem.to_string(),
        format!(
            "corrupt: header.payload_len at payload offset 24: 6597069766656 bytes exceeds the \
             limit of {MAX_PAYLOAD_BYTES}"
        )
    );

    // Under the absolute limit but more than 60 bytes can expand to: 60 × 32768 = 1966080.
    let file = hand_made_file(60 * ZSTD_MAX_EXPANSION + 1, &[0u8; 60]);
    let problem = decode_scene(&file).unwrap_err();
    assert_eq!(field_of(&problem), "header.payload_len");
    assert!(problem.to_string().contains("1966081 bytes cannot come out of 60 compressed bytes"));

    // A payload whose table claims 2^14 × 2^14 × 2^12 = 2^40 voxels, all in one run.
    let payload = payload_with_dims(&tiny(), [1 << 14, 1 << 14, 1 << 12], &[(0, u32::MAX)]);
    let file = file_from_payload(&payload).unwrap();
    let problem = decode_scene(&file).unwrap_err();
    assert_eq!(field_of(&problem), "table.dims", "{problem}");
    assert!(problem.to_string().contains("[16384, 16384, 4096]"), "{problem}");

    // Sides that overflow a u64 product are refused, not wrapped.
    let payload = payload_with_dims(&tiny(), [u64::from(u32::MAX); 3], &[(0, 1)]);
    let problem = decode_payload(&payload).unwrap_err();
    assert_eq!(field_of(&problem), "table.dims");
    // A side over u32 is a type error, reported with its path.
    let payload = payload_with_dims(&tiny(), [1 << 33, 1, 1], &[(0, 1)]);
    let problem = decode_payload(&payload).unwrap_err();
    assert_eq!(field_of(&problem), "table.dims[0]", "{problem}");
}

#[test]
fn the_cells_are_allocated_only_for_runs_that_cover_the_grid() {
    // 8192 × 8192 × 4 = 2^28 cells (the most allowed: 512 MiB of cells), but the runs cover 10.
    let payload = payload_with_dims(&tiny(), [8192, 8192, 4], &[(0, 10)]);
    let problem = decode_payload(&payload).unwrap_err();
    assert_eq!(
        problem.to_string(),
        format!(
            "corrupt: cells at payload offset {}: runs cover 10 cells, the grid has 268435456",
            payload.len()
        )
    );
    // Runs that overflow the grid, a run of zero cells, a value past the palette, a cut run.
    let scene = tiny();
    let [nx, ny, nz] = scene.grid().dims();
    let total = u64::from(nx * ny * nz);
    let dims = [u64::from(nx), u64::from(ny), u64::from(nz)];
    let cases: [(&[(u16, u32)], &str); 3] = [
        (&[(0, 5), (0, u32::MAX)], "run of 4294967295 cells at cell 5 overflows the 300-cell grid"),
        (&[(0, 0)], "a run of 0 cells"),
        (&[(3, total as u32)], "cell value 3 refers past the palette of 2 entries"),
    ];
    for (runs, expected) in cases {
        let problem = decode_payload(&payload_with_dims(&scene, dims, runs)).unwrap_err();
        assert!(problem.to_string().ends_with(expected), "{problem}");
    }
    let mut cut = payload_with_dims(&scene, dims, &[(0, total as u32)]);
    cut.pop();
    assert!(decode_payload(&cut).unwrap_err().to_string().ends_with("ends inside a run"));
}

#[test]
fn zstd_bombs_are_refused_without_decompressing_them() {
    // 64 MiB of zeros: zstd makes a few kilobytes of it.
    let zeros = vec![0u8; 64 << 20];
    let bomb = zstd::bulk::compress(&zeros, 3).unwrap();
    drop(zeros);
    assert!(bomb.len() < 64 << 10, "{}", bomb.len());

    // The header claims 1000 bytes; the frame says 64 MiB.
    let file = hand_made_file(1000, &bomb);
    assert_eq!(
        decode_scene(&file).unwrap_err().to_string(),
        "corrupt: payload does not decompress (the zstd frame declares 67108864 bytes, \
         header.payload_len says 1000)"
    );

    // A frame that does not declare its size (a streaming compressor's).
    let mut encoder = zstd::stream::write::Encoder::new(Vec::new(), 3).unwrap();
    encoder.write_all(&[0u8; 4096]).unwrap();
    let unsized_frame = encoder.finish().unwrap();
    let problem = decode_scene(&hand_made_file(4096, &unsized_frame)).unwrap_err();
    assert!(problem.to_string().contains("does not declare its content size"), "{problem}");

    // A frame whose declared size is forged down to 1000: decompression stops right after the
    // declared size instead of filling 64 MiB.
    let forged = forge_content_size(&bomb, 1000);
    let problem = decode_scene(&hand_made_file(1000, &forged)).unwrap_err();
    assert!(matches!(problem, SceneFileProblem::Decompress { .. }), "{problem}");

    // Two frames, or bytes after the frame.
    let payload = encode_payload(&tiny()).unwrap();
    let frame = zstd::bulk::compress(&payload, 3).unwrap();
    let mut two = frame.clone();
    two.extend_from_slice(&frame);
    let problem = decode_scene(&hand_made_file(payload.len() as u64, &two)).unwrap_err();
    assert!(problem.to_string().contains("bytes after the zstd frame"), "{problem}");
    // The frame itself decodes: the hand-made header is right.
    assert_eq!(decode_scene(&hand_made_file(payload.len() as u64, &frame)).unwrap(), tiny());
}

/// `frame` (a zstd frame whose header has a 4-byte content size field) with that field set
/// to `size`.
fn forge_content_size(frame: &[u8], size: u32) -> Vec<u8> {
    let descriptor = frame[4];
    let fcs_flag = descriptor >> 6;
    let single_segment = descriptor & 0x20 != 0;
    let dict_id_flag = descriptor & 0x03;
    assert_eq!(fcs_flag, 2, "a 4-byte content size field");
    let dict_id_len = [0usize, 1, 2, 4][usize::from(dict_id_flag)];
    let at = 5 + usize::from(!single_segment) + dict_id_len;
    let mut forged = frame.to_vec();
    forged[at..at + 4].copy_from_slice(&size.to_le_bytes());
    forged
}

#[test]
fn a_small_valid_file_cut_at_every_length_is_an_error_naming_the_cut() {
    let bytes = encode_scene(&tiny()).unwrap();
    assert!(bytes.len() < 400, "{}", bytes.len());
    assert_eq!(decode_scene(&bytes).unwrap(), tiny());
    for cut in 0..bytes.len() {
        let problem = decode_scene(&bytes[..cut]).unwrap_err();
        let expected = match problem {
            SceneFileProblem::BadMagic { .. } => cut < MAGIC.len(),
            SceneFileProblem::Truncated { section, offset, needed, available } => {
                if cut < 40 {
                    (section, offset, needed, available) == ("header", 0, 40, cut as u64)
                } else {
                    let compressed = (bytes.len() - 40) as u64;
                    (section, offset, needed, available)
                        == ("payload", 40, compressed, cut as u64 - 40)
                }
            }
            _ => false,
        };
        assert!(expected, "cut at {cut}: {problem}");
    }
    // The payload cut at every length: a field error, never a panic.
    let payload = encode_payload(&tiny()).unwrap();
    for cut in 0..payload.len() {
        let problem = decode_payload(&payload[..cut]).unwrap_err();
        assert!(matches!(problem, SceneFileProblem::Field { .. }), "cut at {cut}: {problem}");
    }
}

#[test]
fn scene_tables_over_their_limits_name_the_field() {
    let scene = tiny();
    let payload = encode_payload(&scene).unwrap();
    let json_len = u32::from_le_bytes(payload[..4].try_into().unwrap()) as usize;
    let runs = &payload[4 + json_len..];
    let with_table = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut table: serde_json::Value =
            serde_json::from_slice(&payload[4..4 + json_len]).unwrap();
        edit(&mut table);
        let json = serde_json::to_vec(&table).unwrap();
        let mut out = (json.len() as u32).to_le_bytes().to_vec();
        out.extend_from_slice(&json);
        out.extend_from_slice(runs);
        decode_payload(&out).unwrap_err()
    };
    let long_name = "n".repeat(1025);
    let problem = with_table(&|t| t["meta"]["name"] = serde_json::json!(long_name));
    assert_eq!(
        problem.to_string(),
        "corrupt: table.meta.name at payload offset 4: is 1025 bytes long, at most 1024"
    );
    let problem = with_table(&|t| t["voxel_size_m"] = serde_json::json!(1e-9));
    assert_eq!(field_of(&problem), "table.voxel_size_m");
    let problem = with_table(&|t| t["origin"] = serde_json::json!([0.0, 1e7, 0.0]));
    assert_eq!(field_of(&problem), "table.origin");
    let problem = with_table(&|t| t["objects"][0]["category"] = serde_json::json!("dragon"));
    assert_eq!(field_of(&problem), "table.objects[0].category", "{problem}");
    // 10 × 5 × 6 cells.
    let problem = with_table(&|t| t["objects"][1]["voxel_count"] = serde_json::json!(301));
    assert!(problem.to_string().contains("object 2 claims 301 voxels but the grid has 300"));
    // 4097 rooms: one over the limit.
    let room = serde_json::json!({"id": 0, "room_type": "bedroom",
        "aabb": {"min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0]}});
    let problem = with_table(&|t| {
        t["rooms"] = (0..4097)
            .map(|i| {
                let mut r = room.clone();
                r["id"] = serde_json::json!(i);
                r
            })
            .collect();
    });
    assert_eq!(
        problem.to_string(),
        "corrupt: table.rooms at payload offset 4: has 4097 entries, at most 4096"
    );
    // Trailing characters after the table.
    let mut out = ((json_len + 1) as u32).to_le_bytes().to_vec();
    out.extend_from_slice(&payload[4..4 + json_len]);
    out.push(b'x');
    out.extend_from_slice(runs);
    assert_eq!(field_of(&decode_payload(&out).unwrap_err()), "table");
}

#[test]
fn load_scene_names_the_file_of_a_hostile_scene() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bomb.rvox");
    std::fs::write(&path, hand_made_file(6 << 40, &[0u8; 60])).unwrap();
    let err = rememnav_sim::load_scene(&path).unwrap_err();
    assert!(matches!(err, SimError::SceneFile { .. }), "{err}");
    let text = err.to_string();
    assert!(text.contains("header.payload_len") && text.ends_with("bomb.rvox"), "{text}");
}

#[test]
fn a_10_gb_gzip_bomb_is_refused_naming_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bomb.json.gz");
    write_gzip_bomb(&path, 10);
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size < 64 << 20, "the bomb file is {size} bytes");
    let err = EpisodeSet::load(&path).unwrap_err();
    assert!(
        matches!(
            &err,
            SimError::EpisodeFile {
                problem: EpisodeProblem::TooLarge { what: "decompressed gzip stream", .. },
                ..
            }
        ),
        "{err}"
    );
    let text = err.to_string();
    assert_eq!(MAX_EPISODE_FILE_BYTES, 268_435_456);
    assert!(
        text.starts_with(
            "episode file: decompressed gzip stream exceeds the limit of 268435456 bytes: "
        ) && text.ends_with("bomb.json.gz"),
        "{text}"
    );

    // The same stream under a smaller limit, through the in-memory reader.
    let small = std::fs::read(&path).unwrap()[..4096].to_vec();
    let problem = EpisodeSet::from_bytes_with_limit(&small, 100_000).unwrap_err();
    assert_eq!(
        problem.to_string(),
        "episode file: decompressed gzip stream exceeds the limit of 100000 bytes"
    );
}

fn small_set() -> (Scene, EpisodeSet) {
    let scene = two_rooms();
    let config = EpisodeConfig { per_scene: 3, seed: 7, ..EpisodeConfig::default() };
    let episodes = generate_episodes("two-rooms", &scene, &config).unwrap();
    (scene, EpisodeSet::from_scenes([episodes]))
}

fn problem_of(set: &EpisodeSet) -> String {
    match set.validate().unwrap_err() {
        SimError::Episodes(problem) => problem.to_string(),
        other => panic!("expected an episode problem, got {other}"),
    }
}

#[test]
fn a_nan_start_is_refused_naming_the_episode_and_field() {
    let (_, set) = small_set();
    let mut bad = set.clone();
    bad.episodes[1].start_position[0] = f64::NAN;
    assert_eq!(
        problem_of(&bad),
        "episode 1 (\"two-rooms-001\"): start_position [NaN, 1.0, 0.0] must be finite and \
         within ±1000000 m"
            .replace("1.0", &format!("{:?}", set.episodes[1].start_position[1]))
    );
    // In a file, as Python's json module writes NaN: the parser names the path.
    let mut text = serde_json::to_string(&set).unwrap();
    let key = "\"start_position\":[";
    let at = text.match_indices(key).nth(1).map(|(i, _)| i + key.len()).unwrap();
    let comma = at + text[at..].find(',').unwrap();
    text.replace_range(at..comma, "NaN");
    let problem = EpisodeSet::from_bytes(text.as_bytes()).unwrap_err();
    let EpisodeProblem::Json { path, .. } = &problem else { panic!("{problem}") };
    assert_eq!(path, "episodes[1].start_position[0]");
    assert!(
        problem.to_string().starts_with(
            "episode file is not a valid episode set: episodes[1].start_position[0]: "
        )
    );
}

/// An edit of an episode set.
type Edit = Box<dyn Fn(&mut EpisodeSet)>;

#[test]
fn every_episode_field_is_range_checked() {
    let (_, set) = small_set();
    let id = "\"two-rooms-000\"";
    // Each edit, and what the error says after `episode 0 ("two-rooms-000"): ` (or, for an edit
    // of the id, anywhere).
    let cases: Vec<(Edit, String)> = vec![
        (Box::new(|s| s.episodes[0].start_position[2] = 0.5), "start_position".to_owned() + " ["),
        (Box::new(|s| s.episodes[0].start_yaw_rad = 7.0), "start_yaw_rad 7.0 must be".into()),
        (
            Box::new(|s| s.episodes[0].info.euclidean_distance = -1.0),
            "info.euclidean_distance -1.0 must be finite and ≥ 0".into(),
        ),
        (
            Box::new(|s| s.episodes[0].episode_id = "x".repeat(MAX_ID_BYTES + 1)),
            "episode_id is 257 bytes long, at most 256".into(),
        ),
        (Box::new(|s| s.episodes[0].episode_id = "a\nb".into()), "contains a control".into()),
        (Box::new(|s| s.episodes[0].episode_id = String::new()), "episode_id is empty".into()),
        (
            Box::new(|s| s.episodes[0].scene_id = "../../etc/passwd".into()),
            "scene_id \"../../etc/passwd\" is not a file name".into(),
        ),
        (
            Box::new(|s| {
                let other = s.episodes[1].episode_id.clone();
                s.episodes[0].episode_id = other;
            }),
            "episode_id is not unique".into(),
        ),
    ];
    for (edit, expected) in cases {
        let mut bad = set.clone();
        edit(&mut bad);
        let problem = problem_of(&bad);
        assert!(problem.contains(&expected), "{problem} does not contain {expected}");
        if bad.episodes[0].episode_id == set.episodes[0].episode_id {
            assert!(problem.starts_with(&format!("episode 0 ({id}): ")), "{problem}");
        }
    }
    // A hostile id is quoted only in part.
    let mut bad = set.clone();
    bad.episodes[2].episode_id = format!("{}\u{7}", "y".repeat(200));
    let problem = problem_of(&bad);
    assert!(problem.starts_with(&format!("episode 2 (\"{}\"… (201 bytes))", "y".repeat(64))));
    // Goals: a view point out of range names its key and index.
    let mut bad = set.clone();
    let key = bad.goals_by_category.keys().next().unwrap().clone();
    bad.goals_by_category.get_mut(&key).unwrap()[0].view_points[0] = [f64::INFINITY, 0.0, 0.0];
    let problem = problem_of(&bad);
    assert!(
        problem.starts_with(&format!("episode file: goals_by_category[{key:?}][0].view_points[0]")),
        "{problem}"
    );
    // The file round-trips as it is.
    let bytes = serde_json::to_vec(&set).unwrap();
    assert_eq!(EpisodeSet::from_bytes(&bytes).unwrap(), set);
}

/// A point inside the wall between the two rooms, and one outside the scene.
const IN_WALL: [f64; 3] = [4.1, 0.8, 0.0];
const OUTSIDE: [f64; 3] = [12.0, 2.0, 0.0];

#[test]
fn a_start_inside_a_wall_or_outside_the_scene_is_an_error_naming_the_episode() {
    let (scene, set) = small_set();
    let runtime = Arc::new(SceneRuntime::new(Arc::new(scene), &SimConfig::default()).unwrap());
    let start_at = |position: [f64; 3]| {
        let mut e = set.episodes[0].clone();
        e.start_position = position;
        let goals = set.goals_of(&e).unwrap().to_vec();
        SimEnvironment::new(Arc::clone(&runtime), SimConfig::default(), e, &goals).unwrap_err()
    };
    // Both pass the file's checks: only the scene tells.
    let mut in_file = set.clone();
    in_file.episodes[0].start_position = IN_WALL;
    in_file.episodes[1].start_position = OUTSIDE;
    in_file.validate().unwrap();

    let err = start_at(IN_WALL);
    assert!(matches!(err, SimError::EpisodeStart { .. }), "{err}");
    assert_eq!(
        err.to_string(),
        "episode \"two-rooms-000\": start_position [4.1, 0.8, 0.0] is inside an obstacle: the \
         body meets wall (instance 2)"
    );
    assert_eq!(
        start_at(OUTSIDE).to_string(),
        "episode \"two-rooms-000\": start_position [12.0, 2.0, 0.0] is outside the scene: the \
         body (radius 0.18 m) must lie within x 0.000..8.200 m, y 0.000..4.200 m"
    );
    // The body hanging over the scene's edge is outside too (0.1 m from the edge, radius 0.18).
    let err = start_at([0.1, 2.0, 0.0]).to_string();
    assert!(err.contains("is outside the scene"), "{err}");
    // Above the floor plane.
    let [x, y, _] = set.episodes[0].start_position;
    let err = start_at([x, y, 1.0]).to_string();
    assert!(err.ends_with("is not on the floor plane z = 0 (|z| at most 0.05 m)"), "{err}");
    // Too close to the wall to be navigable, though the body fits: 0.1 m wall face at x 4.05,
    // the body's edge at 4.05 − 0.005.
    let err = start_at([4.05 - 0.185, 0.8, 0.0]).to_string();
    assert!(
        err.contains("is not on navigable floor") || err.contains("inside an obstacle"),
        "{err}"
    );
    // The generated starts are fine.
    for e in &set.episodes {
        runtime.check_start(e).unwrap();
    }
}
