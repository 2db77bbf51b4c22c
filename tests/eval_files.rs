//! `rememnav eval --episodes FILE` with hostile episode files, against the real binary: a NaN
//! start and a gzip bomb are refused before any episode runs, naming the field or the limit; a
//! start inside a wall or outside the scene is an `error` line (`error_kind: setup`) naming the
//! episode, not a navigation failure, while the file's other episodes run.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::io::Write;
use std::path::Path;
use std::process::Output;

mod common;

use rememnav_sim::{Category, EpisodeConfig, EpisodeSet, builtin, generate_episodes};
use serde_json::Value;

const SMALL: [&str; 7] =
    ["--resolution", "96x72", "--max-steps", "8", "--no-record", "--quiet", "--json"];

fn rememnav(args: &[&str]) -> Output {
    common::rememnav().args(args).env("NO_COLOR", "1").output().unwrap()
}

fn eval(out: &Path, episodes: &Path) -> Output {
    let mut args = vec!["eval"];
    args.extend(SMALL);
    args.extend(["--out", out.to_str().unwrap(), "--episodes", episodes.to_str().unwrap()]);
    rememnav(&args)
}

/// Three episodes of built-in house 1, from the episode generator.
fn generated_episodes() -> Value {
    let scene = builtin::scene(1).unwrap();
    let config = EpisodeConfig { per_scene: 3, ..builtin::episode_config() };
    let episodes = generate_episodes(&builtin::scene_id(1), &scene, &config).unwrap();
    serde_json::to_value(EpisodeSet::from_scenes([episodes])).unwrap()
}

/// A floor point of built-in house 1 whose body-sized disk is in a wall, at least 0.5 m from the
/// scene's edge.
fn point_in_a_wall() -> [f64; 3] {
    let scene = builtin::scene(1).unwrap();
    let b = scene.grid().bounds();
    let step = 0.05;
    let nx = ((b.max.x - b.min.x) / step) as usize;
    let ny = ((b.max.y - b.min.y) / step) as usize;
    for j in 10..ny - 10 {
        for i in 10..nx - 10 {
            let (x, y) = (b.min.x + i as f64 * step, b.min.y + j as f64 * step);
            let hit = scene.first_instance_in_cylinder(x, y, 0.04, 0.1, 0.8);
            if hit.and_then(|id| scene.object(id)).is_some_and(|o| o.category == Category::Wall) {
                return [x, y, 0.0];
            }
        }
    }
    panic!("house 1 has no wall away from its edge");
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn starts_inside_a_wall_or_outside_the_scene_are_error_lines_naming_the_episode() {
    let dir = tempfile::tempdir().unwrap();
    let mut set = generated_episodes();
    let wall = point_in_a_wall();
    let outside = [1000.0, 2.0, 0.0];
    set["episodes"][1]["start_position"] = serde_json::json!(wall);
    set["episodes"][2]["start_position"] = serde_json::json!(outside);
    let ids: Vec<String> =
        (0..3).map(|i| set["episodes"][i]["episode_id"].as_str().unwrap().to_owned()).collect();
    let path = dir.path().join("bad-starts.json");
    std::fs::write(&path, serde_json::to_vec(&set).unwrap()).unwrap();

    let out = dir.path().join("run");
    let o = eval(&out, &path);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    let lines: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 3);
    let line = |id: &str| lines.iter().find(|l| l["episode_id"] == id).unwrap();
    // The first episode is untouched and runs.
    let first = line(&ids[0]);
    assert!(first["error"].is_null(), "{first}");
    assert_ne!(first["stop_reason"], "error");
    for (id, position, what) in [
        (&ids[1], wall, "is inside an obstacle: the body meets wall"),
        (&ids[2], outside, "is outside the scene"),
    ] {
        let l = line(id);
        assert_eq!(l["stop_reason"], "error", "{l}");
        assert_eq!(l["error_kind"], "setup", "{l}");
        assert_eq!(l["steps"], 0, "{l}");
        let error = l["error"].as_str().unwrap();
        let expected = format!("episode {id:?}: start_position {position:?} {what}");
        assert!(error.starts_with(&expected), "{error} does not start with {expected}");
    }
}

#[test]
fn a_nan_start_is_refused_before_any_episode_runs_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let set = generated_episodes();
    // As Python's json module writes a NaN.
    let x = set["episodes"][0]["start_position"][0].as_f64().unwrap();
    let text = serde_json::to_string(&set).unwrap();
    let at = text.find("\"start_position\":[").unwrap() + "\"start_position\":[".len();
    let written = &text[at..at + text[at..].find(',').unwrap()];
    assert_eq!(written.parse::<f64>().unwrap(), x);
    let text = format!("{}NaN{}", &text[..at], &text[at + written.len()..]);
    let path = dir.path().join("nan.json");
    std::fs::write(&path, text).unwrap();

    let out = dir.path().join("run");
    let o = eval(&out, &path);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains(
            "episode file is not a valid episode set: episodes[0].start_position[0]: expected value"
        ) && err.contains("nan.json"),
        "{err}"
    );
    assert!(!out.join("episodes.jsonl").exists(), "an episode ran");
}

/// A gzip file of 10 GB of zeros, written as it is compressed (each 1 MiB chunk deflated with a
/// full flush, which resets the compressor, so every chunk after the first has the same bytes).
fn write_gzip_bomb(path: &Path) {
    use flate2::{Compress, Compression, FlushCompress};
    let chunk = vec![0u8; 1 << 20];
    let mut deflate = Compress::new(Compression::best(), false);
    let mut compress = || {
        let mut out = Vec::with_capacity(1 << 16);
        deflate.compress_vec(&chunk, &mut out, FlushCompress::Full).unwrap();
        out
    };
    let first = compress();
    let repeated = compress();
    let mut file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    file.write_all(&[0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 255]).unwrap();
    file.write_all(&first).unwrap();
    for _ in 1..10 << 10 {
        file.write_all(&repeated).unwrap();
    }
    file.write_all(&[0x03, 0x00, 0, 0, 0, 0, 0, 0, 0, 0]).unwrap();
    file.flush().unwrap();
}

#[test]
fn a_gzip_bomb_is_refused_naming_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bomb.json.gz");
    write_gzip_bomb(&path);
    let out = dir.path().join("run");
    let o = eval(&out, &path);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("episode file: decompressed gzip stream exceeds the limit of 268435456 bytes")
            && err.contains("bomb.json.gz"),
        "{err}"
    );
}
