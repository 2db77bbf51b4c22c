//! MCAP recordings of a real (short) episode: counts per topic, every message decoded with its
//! SDK type and images as images, the checks of `mcap doctor`, the official Python reader and
//! decoders (`read_mcap.py`), determinism and the `.partial` discipline.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]
#![allow(
    clippy::print_stdout,
    clippy::print_stderr,
    reason = "tests print their figures and skips"
)]

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use foxglove::Decode as _;
use foxglove::messages::{CompressedImage, FrameTransforms, Log, RawImage, SceneUpdate};
use rememnav_agent::oracle::{OracleConfig, OracleReasoner, OracleTagger};
use rememnav_agent::recording::{
    DECISION_SCHEMA_NAME, EpisodeRecorder, RecordingMeta, RecordingOptions, RecordingStats,
};
use rememnav_agent::sampling::navigability_mask;
use rememnav_agent::{Agent, AgentConfig, Reasoner, StepRecord, Tagger, run_episode};
use rememnav_geometry::{Camera, CameraIntrinsics, Observation, ViewLabel};
use rememnav_sim::{SceneRuntime, SimConfig, SimEnvironment, builtin};
use serde_json::{Value, json};

const WIDTH: u32 = 96;
const HEIGHT: u32 = 72;

/// A short episode: the observations and records `run_episode` gave, and its meta.
struct Recorded {
    steps: Vec<(Observation, StepRecord)>,
    meta: RecordingMeta,
}

fn episode() -> &'static Recorded {
    static EPISODE: OnceLock<Recorded> = OnceLock::new();
    EPISODE.get_or_init(|| run_short_episode(WIDTH, HEIGHT))
}

/// Six decision steps of the first built-in episode at `width`×`height`.
fn run_short_episode(width: u32, height: u32) -> Recorded {
    {
        let sim_config = SimConfig {
            intrinsics: CameraIntrinsics::new(width, height, 79f64.to_radians()).unwrap(),
            ..SimConfig::default()
        };
        let seed = builtin::SCENE_SEEDS[0];
        let scene = Arc::new(builtin::scene(seed).unwrap());
        let mut config = builtin::episode_config();
        config.per_scene = 2;
        let eps =
            rememnav_sim::generate_episodes(&builtin::scene_id(seed), &scene, &config).unwrap();
        let runtime = Arc::new(SceneRuntime::new(scene, &sim_config).unwrap());
        let episode = eps.episodes[0].clone();
        let goals = eps.goals[&episode.object_category].clone();
        let mut env = SimEnvironment::new(runtime, sim_config, episode.clone(), &goals).unwrap();

        let oracle = OracleConfig::default();
        let reasoner: Arc<dyn Reasoner> = Arc::new(OracleReasoner::new(oracle).unwrap());
        let tagger: Arc<dyn Tagger> = Arc::new(OracleTagger::new(oracle).unwrap());
        let meta = RecordingMeta {
            episode_id: episode.episode_id.clone(),
            scene_id: episode.scene_id.clone(),
            target: episode.object_category.as_str().to_owned(),
            reasoner: reasoner.info(),
            tagger: Some(tagger.info()),
            config: json!({ "max_steps": 6, "width": width, "height": height }),
        };
        let agent_config = AgentConfig { max_steps: 6, ..AgentConfig::default() };
        let mut agent = Agent::new(agent_config, reasoner, Some(tagger)).unwrap();
        let rt = tokio::runtime::Builder::new_current_thread().build().unwrap();
        let mut steps = Vec::new();
        let target = episode.object_category.as_str().to_owned();
        rt.block_on(run_episode(&mut agent, &mut env, &target, 7, |obs, record| {
            steps.push((obs.clone(), record.clone()));
        }))
        .unwrap();
        assert!(!steps.is_empty());
        Recorded { steps, meta }
    }
}

fn record_to(path: &Path, options: RecordingOptions) -> RecordingStats {
    let ep = episode();
    let mut recorder = EpisodeRecorder::create(path, &ep.meta, options).unwrap();
    for (obs, record) in &ep.steps {
        recorder.record_step(obs, record).unwrap();
    }
    recorder.finish(json!({ "success": false, "spl": 0.0, "steps": ep.steps.len() })).unwrap()
}

/// A recording of the episode in a fresh temporary directory (kept alive by the returned guard).
fn recording(options: RecordingOptions) -> (tempfile::TempDir, PathBuf, RecordingStats) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("episode.mcap");
    let stats = record_to(&path, options);
    (dir, path, stats)
}

/// The counts per topic the step records imply.
fn expected_counts(
    steps: &[(Observation, StepRecord)],
    options: RecordingOptions,
) -> BTreeMap<String, u64> {
    let depth = options.depth;
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut add = |topic: String| *counts.entry(topic).or_insert(0) += 1;
    for (_, record) in steps {
        for view in ViewLabel::ALL {
            add(format!("/views/{}/image", view.degrees()));
            if depth {
                add(format!("/views/{}/depth", view.degrees()));
            }
        }
        if record.images.panorama.is_some() {
            add("/panorama".to_owned());
        }
        if record.final_direction.is_some() {
            add("/action/annotated".to_owned());
            if options.navigability {
                add("/action/navigability".to_owned());
            }
        }
        if record.approach.is_some() {
            add("/action/approach".to_owned());
        }
        for topic in ["/tf", "/scene", "/decision"] {
            add(topic.to_owned());
        }
        for _ in 0..=record.fallbacks.len() {
            add("/log".to_owned());
        }
    }
    counts
}

fn decode_image(message: &CompressedImage) -> image::DynamicImage {
    let format = match message.format.as_str() {
        "jpeg" => image::ImageFormat::Jpeg,
        "png" => image::ImageFormat::Png,
        other => panic!("unexpected format {other:?}"),
    };
    image::load_from_memory_with_format(&message.data, format).unwrap()
}

/// The schema and message encodings a topic's channel must have.
fn encodings_of(topic: &str) -> (&'static str, &'static str, &'static str) {
    match topic {
        "/decision" => (DECISION_SCHEMA_NAME, "jsonschema", "json"),
        "/tf" => ("foxglove.FrameTransforms", "protobuf", "protobuf"),
        "/scene" => ("foxglove.SceneUpdate", "protobuf", "protobuf"),
        "/log" => ("foxglove.Log", "protobuf", "protobuf"),
        t if t.ends_with("/depth") || t == "/action/navigability" => {
            ("foxglove.RawImage", "protobuf", "protobuf")
        }
        _ => ("foxglove.CompressedImage", "protobuf", "protobuf"),
    }
}

#[test]
fn message_counts_json_and_images_match_the_step_records() {
    let (_dir, path, stats) = recording(RecordingOptions::default());
    let ep = episode();
    let expected = expected_counts(&ep.steps, RecordingOptions::default());
    assert_eq!(stats.messages_by_topic, expected);
    assert!(!path.with_extension("mcap.partial").exists());

    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(stats.bytes, bytes.len() as u64);
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut decisions = Vec::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let topic = message.channel.topic.clone();
        *counts.entry(topic.clone()).or_insert(0) += 1;
        let schema = message.channel.schema.as_ref().unwrap();
        let (name, schema_encoding, encoding) = encodings_of(&topic);
        assert_eq!(
            (
                schema.name.as_str(),
                schema.encoding.as_str(),
                message.channel.message_encoding.as_str()
            ),
            (name, schema_encoding, encoding),
            "{topic}"
        );
        let step = message.log_time / 1_000_000_000;
        assert_eq!(message.log_time % 1_000_000_000, 0);
        match name {
            "foxglove.CompressedImage" => {
                let msg = CompressedImage::decode(&message.data[..]).unwrap();
                let img = decode_image(&msg);
                let (obs, record) =
                    ep.steps.iter().find(|(_, r)| u64::from(r.step) == step).unwrap();
                let (w, h) = if topic == "/panorama" {
                    let p = record.images.panorama.as_ref().unwrap();
                    (p.width(), p.height())
                } else {
                    (obs.intrinsics.width(), obs.intrinsics.height())
                };
                assert_eq!((img.width(), img.height()), (w, h), "{topic}");
                if topic == "/action/annotated" {
                    let view = record.final_direction.unwrap();
                    assert_eq!(msg.frame_id, format!("camera_{}", view.degrees()));
                }
                assert_eq!(msg.timestamp.unwrap().sec(), step as u32);
            }
            "foxglove.FrameTransforms" => {
                let msg = FrameTransforms::decode(&message.data[..]).unwrap();
                let edges: Vec<(String, String)> = msg
                    .transforms
                    .iter()
                    .map(|t| (t.parent_frame_id.clone(), t.child_frame_id.clone()))
                    .collect();
                let mut expected = vec![("world".to_owned(), "base".to_owned())];
                for view in ViewLabel::ALL {
                    expected.push(("base".to_owned(), format!("camera_{}", view.degrees())));
                }
                assert_eq!(edges, expected, "a tree world → base → camera_α");
            }
            "foxglove.SceneUpdate" => {
                let msg = SceneUpdate::decode(&message.data[..]).unwrap();
                let ids: Vec<&str> = msg.entities.iter().map(|e| e.id.as_str()).collect();
                assert_eq!(ids, ["trajectory", "memory", "trigger", "goal"]);
            }
            "foxglove.Log" => {
                let msg = Log::decode(&message.data[..]).unwrap();
                assert!(msg.message.starts_with(&format!("step {step}")), "{}", msg.message);
            }
            _ => {
                let value: Value = serde_json::from_slice(&message.data).unwrap();
                decisions.push(value);
            }
        }
    }
    assert_eq!(counts, expected);
    // The decision is the serialised step record.
    for ((_, record), decision) in ep.steps.iter().zip(&decisions) {
        assert_eq!(decision, &serde_json::to_value(record).unwrap());
    }

    // Metadata: `episode` and `outcome`.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let names: Vec<String> = summary.metadata_indexes.iter().map(|m| m.name.clone()).collect();
    assert_eq!(names, ["episode", "outcome"]);
    let episode_meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(episode_meta.metadata["episode_id"], ep.meta.episode_id);
    assert_eq!(episode_meta.metadata["target"], ep.meta.target);
    let outcome = mcap::read::metadata(&bytes, &summary.metadata_indexes[1]).unwrap();
    assert_eq!(outcome.metadata["success"], "false");
    let steps_line = ep.steps.len().to_string();
    assert_eq!(outcome.metadata["steps"], steps_line);
    println!(
        "recording: {} steps at {WIDTH}x{HEIGHT}, {} bytes ({} per step), {:?}",
        ep.steps.len(),
        stats.bytes,
        stats.bytes / ep.steps.len() as u64,
        stats.messages_by_topic
    );
}

#[test]
fn depth_and_the_mask_are_recorded_when_asked() {
    let options =
        RecordingOptions { depth: true, navigability: true, ..RecordingOptions::default() };
    let (_dir, path, stats) = recording(options);
    let ep = episode();
    assert_eq!(stats.messages_by_topic, expected_counts(&ep.steps, options));
    let bytes = std::fs::read(&path).unwrap();
    let (mut seen, mut masks) = (0, 0);
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic == "/action/navigability" {
            let msg = RawImage::decode(&message.data[..]).unwrap();
            assert_eq!((msg.encoding.as_str(), msg.width, msg.step), ("mono8", WIDTH, WIDTH));
            let step = message.log_time / 1_000_000_000;
            let (obs, record) = ep.steps.iter().find(|(_, r)| u64::from(r.step) == step).unwrap();
            // The step's own mask, or the same computation on its observation.
            let view = record.final_direction.unwrap();
            let camera = Camera::for_view(obs.intrinsics, &record.pose, &obs.mount, view);
            let tolerance = AgentConfig::default().sampling.floor_tolerance_m;
            let mask = record.images.navigability.as_deref().cloned().unwrap_or_else(|| {
                navigability_mask(&obs.view(view).depth, &camera, record.pose.position.z, tolerance)
                    .unwrap()
            });
            let expected: Vec<u8> = mask.as_slice().iter().map(|&m| u8::from(m) * 255).collect();
            assert_eq!(&msg.data[..], &expected[..]);
            masks += 1;
            continue;
        }
        if !message.channel.topic.ends_with("/depth") {
            continue;
        }
        seen += 1;
        let msg = RawImage::decode(&message.data[..]).unwrap();
        assert_eq!(msg.encoding, "16UC1");
        assert_eq!((msg.width, msg.height, msg.step), (WIDTH, HEIGHT, WIDTH * 2));
        let data = &msg.data;
        assert_eq!(data.len(), (WIDTH * HEIGHT * 2) as usize);
        let step = message.log_time / 1_000_000_000;
        let (obs, _) = ep.steps.iter().find(|(_, r)| u64::from(r.step) == step).unwrap();
        let view = ViewLabel::ALL
            .iter()
            .find(|v| message.channel.topic == format!("/views/{}/depth", v.degrees()))
            .unwrap();
        // Millimetres, rounded: within half a millimetre of the metres observed.
        let depth = obs.view(*view).depth.as_slice();
        for (i, pair) in data.chunks_exact(2).enumerate() {
            let mm = f32::from(u16::from_le_bytes([pair[0], pair[1]]));
            assert!((mm / 1000.0 - depth[i]).abs() <= 0.000_501, "{mm} mm vs {}", depth[i]);
        }
    }
    assert_eq!(seen, 6 * ep.steps.len());
    let moves = ep.steps.iter().filter(|(_, r)| r.final_direction.is_some()).count();
    assert!(moves > 0 && masks == moves, "{masks} masks for {moves} moves");
}

type SchemaMap = HashMap<u16, (String, String, Vec<u8>)>;

fn add_schema(
    schemas: &mut SchemaMap,
    id: u16,
    name: &str,
    encoding: &str,
    data: &[u8],
    problems: &mut Vec<String>,
) {
    if id == 0 {
        problems.push(format!("schema {name:?} uses id 0"));
    }
    if encoding.is_empty() && !data.is_empty() {
        problems.push(format!("schema {id} has no encoding but data"));
    }
    let entry = (name.to_owned(), encoding.to_owned(), data.to_vec());
    if schemas.get(&id).is_some_and(|previous| previous != &entry) {
        problems.push(format!("schema {id} redeclared differently"));
    }
    schemas.insert(id, entry);
}

/// The checks of the Rust `mcap doctor` (conventions.md § 5.3), on the raw records.
#[allow(
    clippy::too_many_lines,
    reason = "one pass over the records, one check after another, as mcap doctor"
)]
fn doctor(bytes: &[u8]) -> Vec<String> {
    use mcap::records::Record;
    let mut problems = Vec::new();
    let mut header_seen = false;
    let mut data_end = false;
    let mut footer = false;
    let mut statistics = Vec::new();
    let mut in_summary = false;
    let mut schemas: SchemaMap = HashMap::new();
    let mut channels: HashMap<u16, (String, u16, String)> = HashMap::new();
    let mut summary_schemas = Vec::new();
    let mut summary_channels = Vec::new();
    let mut chunks: Vec<(u64, u64)> = Vec::new();
    let mut chunk_indexes = Vec::new();
    let mut metadata_count = 0u32;
    let mut message_counts: BTreeMap<u16, u64> = BTreeMap::new();
    let mut last_log_time = 0u64;
    let mut all_times = (u64::MAX, 0u64);

    for record in mcap::read::LinearReader::new(bytes).unwrap() {
        let record = record.unwrap();
        match record {
            Record::Header(h) => {
                header_seen = true;
                if h.library.is_empty() {
                    problems.push("header library is empty".to_owned());
                }
            }
            Record::Schema { header, data } if in_summary => {
                summary_schemas.push((header.id, header.name, header.encoding, data.to_vec()));
            }
            Record::Schema { header, data } => {
                add_schema(
                    &mut schemas,
                    header.id,
                    &header.name,
                    &header.encoding,
                    &data,
                    &mut problems,
                );
            }
            Record::Channel(c) if in_summary => summary_channels.push(c),
            Record::Channel(c) => {
                if c.schema_id != 0 && !schemas.contains_key(&c.schema_id) {
                    problems.push(format!("channel {} names unknown schema {}", c.id, c.schema_id));
                }
                channels.insert(c.id, (c.topic, c.schema_id, c.message_encoding));
            }
            Record::Message { header, .. } => {
                problems.push(format!("message on channel {} outside a chunk", header.channel_id));
            }
            Record::Chunk { header, data } => {
                let (start, end) = (header.message_start_time, header.message_end_time);
                let mut times = (u64::MAX, 0u64);
                for inner in mcap::read::ChunkReader::new(header, &data).unwrap() {
                    match inner.unwrap() {
                        Record::Schema { header, data } => {
                            add_schema(
                                &mut schemas,
                                header.id,
                                &header.name,
                                &header.encoding,
                                &data,
                                &mut problems,
                            );
                        }
                        Record::Channel(c) => {
                            if c.schema_id != 0 && !schemas.contains_key(&c.schema_id) {
                                problems.push(format!("channel {} names unknown schema", c.id));
                            }
                            channels.insert(c.id, (c.topic, c.schema_id, c.message_encoding));
                        }
                        Record::Message { header, .. } => {
                            if !channels.contains_key(&header.channel_id) {
                                problems.push(format!(
                                    "message on channel {} before the channel",
                                    header.channel_id
                                ));
                            }
                            if header.log_time < last_log_time {
                                problems.push(format!("log_time {} decreases", header.log_time));
                            }
                            last_log_time = header.log_time;
                            times = (times.0.min(header.log_time), times.1.max(header.log_time));
                            *message_counts.entry(header.channel_id).or_insert(0) += 1;
                        }
                        other => problems.push(format!("unexpected record in chunk: {other:?}")),
                    }
                }
                if times != (start, end) {
                    problems.push(format!("chunk times {start}..{end} but messages {times:?}"));
                }
                all_times = (all_times.0.min(times.0), all_times.1.max(times.1));
                chunks.push((start, end));
            }
            Record::ChunkIndex(i) => chunk_indexes.push(i),
            Record::Statistics(s) => statistics.push(s),
            Record::Metadata(_) => metadata_count += 1,
            Record::DataEnd(_) => {
                data_end = true;
                in_summary = true;
            }
            Record::Footer(_) => footer = true,
            _ => {}
        }
    }
    if !header_seen {
        problems.push("no header".to_owned());
    }
    if !data_end || !footer {
        problems.push(format!("data end {data_end}, footer {footer}"));
    }
    if statistics.len() > 1 {
        problems.push(format!("{} statistics records", statistics.len()));
    }
    // Summary schemas and channels exist in the data section, identical.
    for (id, name, encoding, data) in summary_schemas {
        if schemas.get(&id) != Some(&(name, encoding, data)) {
            problems.push(format!("summary schema {id} is not the data section's"));
        }
    }
    for c in &summary_channels {
        if channels.get(&c.id) != Some(&(c.topic.clone(), c.schema_id, c.message_encoding.clone()))
        {
            problems.push(format!("summary channel {} is not the data section's", c.id));
        }
    }
    // One valid chunk index per chunk.
    if chunk_indexes.len() != chunks.len() {
        problems.push(format!("{} chunk indexes for {} chunks", chunk_indexes.len(), chunks.len()));
    }
    for (index, &(start, end)) in chunk_indexes.iter().zip(&chunks) {
        if (index.message_start_time, index.message_end_time) != (start, end) {
            problems.push("chunk index times differ from the chunk's".to_owned());
        }
        let at = index.chunk_start_offset as usize;
        if bytes.get(at) != Some(&0x06) {
            problems.push(format!("chunk index offset {at} is not a chunk"));
        }
        if index.compression != "zstd" {
            problems.push(format!("chunk compression {:?}", index.compression));
        }
    }
    // Statistics agree with what the file holds.
    match statistics.first() {
        None => problems.push("no statistics".to_owned()),
        Some(s) => {
            let total: u64 = message_counts.values().sum();
            if s.message_count != total
                || s.channel_message_counts != message_counts
                || s.chunk_count as usize != chunks.len()
                || s.channel_count as usize != summary_channels.len()
                || s.channel_count as usize != channels.len()
                || s.schema_count as usize != schemas.len()
                || s.metadata_count != metadata_count
                || (s.message_start_time, s.message_end_time) != all_times
            {
                problems.push(format!("statistics disagree: {s:?}"));
            }
        }
    }
    problems
}

#[test]
fn recordings_pass_the_doctor_checks() {
    for depth in [false, true] {
        let options =
            RecordingOptions { depth, navigability: depth, ..RecordingOptions::default() };
        let (_dir, path, _) = recording(options);
        let bytes = std::fs::read(&path).unwrap();
        let problems = doctor(&bytes);
        assert!(problems.is_empty(), "depth {depth}: {problems:#?}");
    }
}

#[test]
fn python_mcap_reader_decodes_every_message() {
    let python = std::env::var("REMEMNAV_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    let required = std::env::var("REMEMNAV_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/read_mcap.py");
    let (_dir, path, stats) = recording(RecordingOptions {
        depth: true,
        navigability: true,
        ..RecordingOptions::default()
    });
    let output = match std::process::Command::new(&python).arg(&script).arg(&path).output() {
        Ok(output) => output,
        Err(e) => {
            assert!(!required, "REMEMNAV_REQUIRE_PYTHON=1 but {python:?} cannot run: {e}");
            eprintln!(
                "\n*** SKIPPED python_mcap_reader_decodes_every_message: {python:?}: {e} ***\n"
            );
            return;
        }
    };
    if output.status.code() == Some(3) {
        assert!(!required, "REMEMNAV_REQUIRE_PYTHON=1 but {python:?} has no `mcap` module");
        eprintln!(
            "\n*** SKIPPED python_mcap_reader_decodes_every_message: {python:?} has no `mcap` \
             module (pip install -r python/requirements-test.txt, or run scripts/test) ***\n"
        );
        return;
    }
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    let counts: BTreeMap<String, u64> = serde_json::from_value(report["counts"].clone()).unwrap();
    assert_eq!(counts, stats.messages_by_topic);
    let total: u64 = counts.values().sum();
    assert_eq!(report["statistics_message_count"], total);
    assert_eq!(report["metadata"], json!(["episode", "outcome"]));
    assert_eq!(report["schemas"]["/decision"], json!([DECISION_SCHEMA_NAME, "jsonschema", "json"]));
    assert_eq!(
        report["schemas"]["/tf"],
        json!(["foxglove.FrameTransforms", "protobuf", "protobuf"])
    );
    // Every message decoded with its schema, and images as images, by the Python side.
    assert_eq!(report["decoded"], total);
    assert_eq!(
        report["images"],
        counts
            .iter()
            .filter(|(t, _)| !t.ends_with("/depth")
                && t.as_str() != "/action/navigability"
                && encodings_of(t).0 == "foxglove.CompressedImage")
            .map(|(_, n)| n)
            .sum::<u64>()
    );
    assert_eq!(
        report["frames"],
        json!([
            "base",
            "camera_150",
            "camera_210",
            "camera_270",
            "camera_30",
            "camera_330",
            "camera_90",
            "world"
        ])
    );
    println!("python mcap reader: {report}");
}

#[test]
fn the_same_episode_gives_identical_bytes() {
    let (_a, path_a, _) = recording(RecordingOptions::default());
    let (_b, path_b, _) = recording(RecordingOptions::default());
    assert_eq!(std::fs::read(path_a).unwrap(), std::fs::read(path_b).unwrap());
}

#[test]
fn unfinished_recordings_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dropped.mcap");
    let ep = episode();
    {
        let mut recorder =
            EpisodeRecorder::create(&path, &ep.meta, RecordingOptions::default()).unwrap();
        let (obs, record) = &ep.steps[0];
        recorder.record_step(obs, record).unwrap();
        assert!(dir.path().join("dropped.mcap.partial").exists());
        assert!(!path.exists());
    }
    let left: BTreeSet<_> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(left.is_empty(), "{left:?}");

    // A finished one leaves exactly the final file.
    record_to(&path, RecordingOptions::default());
    let left: Vec<_> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, ["dropped.mcap"]);
}

#[test]
fn steps_out_of_order_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("order.mcap");
    let ep = episode();
    if ep.steps.len() < 2 {
        return;
    }
    let mut recorder =
        EpisodeRecorder::create(&path, &ep.meta, RecordingOptions::default()).unwrap();
    recorder.record_step(&ep.steps[1].0, &ep.steps[1].1).unwrap();
    let err = recorder.record_step(&ep.steps[0].0, &ep.steps[0].1).unwrap_err();
    assert!(err.to_string().contains("order.mcap"), "{err}");
}

/// The file size per step at 640×480 (run with `--ignored`, ideally `--release`).
#[test]
#[ignore = "renders 640x480; a measurement, not a check"]
fn size_per_step_at_640x480() {
    let ep = run_short_episode(640, 480);
    let dir = tempfile::tempdir().unwrap();
    for depth in [false, true] {
        let path = dir.path().join(format!("depth-{depth}.mcap"));
        let options =
            RecordingOptions { depth, navigability: depth, ..RecordingOptions::default() };
        let begin = std::time::Instant::now();
        let mut recorder = EpisodeRecorder::create(&path, &ep.meta, options).unwrap();
        for (obs, record) in &ep.steps {
            recorder.record_step(obs, record).unwrap();
        }
        let stats = recorder.finish(json!({})).unwrap();
        println!(
            "640x480 depth and mask {depth}: {} steps, {} bytes, {} bytes/step, {:.3} s/step to record",
            ep.steps.len(),
            stats.bytes,
            stats.bytes / ep.steps.len() as u64,
            begin.elapsed().as_secs_f64() / ep.steps.len() as f64
        );
        assert!(doctor(&std::fs::read(&path).unwrap()).is_empty());
    }
}
