//! End-to-end runs of the `rememnav` binary.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::Path;
use std::process::Output;

mod common;

use common::SHARD_VARS;

fn rememnav(args: &[&str]) -> Output {
    common::rememnav().args(args).env("NO_COLOR", "1").output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn generate(dir: &Path, seed: &str, rooms: &str) -> String {
    let scene = dir.join(format!("house-{seed}.rvox"));
    let s = scene.to_str().unwrap().to_owned();
    let o = rememnav(&["scenes", "generate", "--seed", seed, "--rooms", rooms, "--out", &s]);
    assert!(o.status.success(), "{}", stderr(&o));
    s
}

#[test]
fn generate_info_export_and_render_all_views() {
    let dir = tempfile::tempdir().unwrap();
    let scene = generate(dir.path(), "3", "4");

    // The same seed gives the same file, bit for bit.
    let again = dir.path().join("again.rvox");
    let o = rememnav(&[
        "scenes",
        "generate",
        "--seed",
        "3",
        "--rooms",
        "4",
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert_eq!(std::fs::read(&scene).unwrap(), std::fs::read(&again).unwrap());

    let o = rememnav(&["scenes", "info", "--scene", &scene]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info = String::from_utf8(o.stdout).unwrap();
    assert!(info.contains("rooms (4)"), "{info}");
    assert!(info.contains("living_room"), "{info}");

    let ply = dir.path().join("house.ply");
    let o = rememnav(&["scenes", "export-mesh", "--scene", &scene, "--out", ply.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read(&ply).unwrap().starts_with(b"ply\n"));

    // A free spot: the centre of the first room.
    let room_line = info.lines().find(|l| l.contains("living_room")).unwrap();
    let nums: Vec<f64> = room_line
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|t| t.parse().ok())
        .collect();
    // id, x0, x1, y0, y1, area
    let (x, y) = (f64::midpoint(nums[1], nums[2]), f64::midpoint(nums[3], nums[4]));
    let out = dir.path().join("views");
    let o = rememnav(&[
        "render",
        "--scene",
        &scene,
        "--x",
        &x.to_string(),
        "--y",
        &y.to_string(),
        "--yaw",
        "-0.5",
        "--width",
        "160",
        "--height",
        "120",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for a in [30, 90, 150, 210, 270, 330] {
        for f in
            ["rgb_{}.png", "depth_{}.npy", "depth_{}.png", "semantic_{}.npy", "semantic_{}.png"]
        {
            let name = f.replace("{}", &a.to_string());
            assert!(out.join(&name).is_file(), "missing {name}");
        }
    }
    let npy = std::fs::read(out.join("depth_30.npy")).unwrap();
    let header_len = u16::from_le_bytes([npy[8], npy[9]]) as usize;
    assert_eq!(npy.len(), 10 + header_len + 160 * 120 * 4);
    let pano = image::open(out.join("panorama.png")).unwrap();
    // 3·160 + 2·10 gap by 2·120 + 10.
    assert_eq!((pano.width(), pano.height()), (500, 250));
}

#[test]
fn render_one_view_and_warn_inside_a_wall() {
    let dir = tempfile::tempdir().unwrap();
    let scene = generate(dir.path(), "5", "3");
    let out = dir.path().join("one");
    // The centre of the first wall between two rooms ("room -") lies inside that wall.
    let o = rememnav(&["scenes", "info", "--scene", &scene]);
    let info = String::from_utf8(o.stdout).unwrap();
    let wall = info.lines().find(|l| l.contains(" wall ") && l.contains("room   -")).unwrap();
    let centre = wall.split("centre (").nth(1).unwrap().split(')').next().unwrap();
    let xy: Vec<String> = centre.split(',').map(|t| t.trim().to_owned()).collect();
    let args = ["--yaw", "0", "--view", "90", "--width", "64", "--height", "48"];
    let mut cmd = vec!["render", "--scene", &scene, "--x", &xy[0], "--y", &xy[1]];
    cmd.extend(args);
    let out_s = out.to_str().unwrap().to_owned();
    cmd.extend(["--out", &out_s]);
    let o = rememnav(&cmd);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("is inside"), "{}", stderr(&o));
    assert!(out.join("rgb_90.png").is_file());
    assert!(!out.join("rgb_30.png").exists());
    assert!(!out.join("panorama.png").exists());
    // Outside the house: no floor under the pose.
    let o = rememnav(&[
        "render", "--scene", &scene, "--x", "-3", "--y", "1", "--yaw", "0", "--view", "30",
        "--width", "32", "--height", "24", "--out", &out_s,
    ]);
    assert!(o.status.success());
    assert!(stderr(&o).contains("outside the scene's footprint"), "{}", stderr(&o));
}

#[test]
fn bad_input_gets_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.rvox");
    let o = rememnav(&["scenes", "info", "--scene", missing.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.starts_with("error: reading failed:") && e.trim_end().ends_with("nope.rvox"), "{e}");

    let corrupt = dir.path().join("corrupt.rvox");
    std::fs::write(&corrupt, b"RVOX\r\n\x1a\n\x07\x00\x00\x00").unwrap();
    let o = rememnav(&["scenes", "info", "--scene", corrupt.to_str().unwrap()]);
    assert!(stderr(&o).contains("format version 7 is not supported"), "{}", stderr(&o));

    let scene = generate(dir.path(), "1", "3");
    let o = rememnav(&[
        "render", "--scene", &scene, "--x", "nan", "--y", "1", "--yaw", "0", "--out", "x",
    ]);
    assert!(stderr(&o).contains("--x must be a finite number, got NaN"), "{}", stderr(&o));
    let o = rememnav(&[
        "render", "--scene", &scene, "--x", "one", "--y", "1", "--yaw", "0", "--out", "x",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("invalid value 'one' for '--x"), "{}", stderr(&o));
    let o = rememnav(&[
        "render",
        "--scene",
        &scene,
        "--x",
        "1",
        "--y",
        "1",
        "--yaw",
        "0",
        "--hfov-deg",
        "200",
        "--out",
        "x",
    ]);
    assert!(stderr(&o).contains("hfov_rad must be in (0, π)"), "{}", stderr(&o));
    let o = rememnav(&["scenes", "generate", "--seed", "1", "--rooms", "11", "--out", "x.rvox"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("rooms"), "{}", stderr(&o));
}

/// The suites run the shipped program under the file name `rememnav-e2e` (tests/Cargo.toml);
/// it still calls itself `rememnav`, as users see it.
#[test]
fn the_program_calls_itself_rememnav() {
    let o = rememnav(&["--version"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let version = String::from_utf8(o.stdout).unwrap();
    assert_eq!(version, concat!("rememnav ", env!("CARGO_PKG_VERSION"), "\n"));
    let o = rememnav(&["--help"]);
    let help = String::from_utf8(o.stdout).unwrap();
    assert!(help.contains("\nUsage: rememnav [OPTIONS] <COMMAND>\n"), "{help}");
    let o = rememnav(&["no-such-command"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("\nUsage: rememnav [OPTIONS] <COMMAND>\n"), "{}", stderr(&o));
}

#[test]
fn episodes_navgrid_and_map() {
    let dir = tempfile::tempdir().unwrap();
    let scene = generate(dir.path(), "9", "4");
    let episodes = dir.path().join("eps.json.gz");
    let o = rememnav(&[
        "episodes",
        "generate",
        "--scenes",
        &scene,
        "--per-scene",
        "4",
        "--seed",
        "1",
        "--out",
        episodes.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("wrote 4 episodes over 1 scenes"), "{}", stderr(&o));
    assert_eq!(&std::fs::read(&episodes).unwrap()[..2], &[0x1f, 0x8b], "gzip");

    let grid = dir.path().join("grid.npy");
    let o =
        rememnav(&["scenes", "export-navgrid", "--scene", &scene, "--out", grid.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let npy = std::fs::read(&grid).unwrap();
    let header_len = u16::from_le_bytes([npy[8], npy[9]]) as usize;
    let header = std::str::from_utf8(&npy[10..10 + header_len]).unwrap();
    assert!(header.contains("'descr': '|u1'"), "{header}");
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("grid.json")).unwrap()).unwrap();
    assert_eq!(sidecar["index_order"], "yx");
    assert_eq!(sidecar["cell_size_m"], 0.05);
    let [h, w] = [sidecar["shape"][0].as_u64().unwrap(), sidecar["shape"][1].as_u64().unwrap()];
    assert_eq!(npy.len() as u64, 10 + header_len as u64 + h * w);
    let ones: u64 = npy[10 + header_len..].iter().map(|&b| u64::from(b)).sum();
    assert_eq!(ones, sidecar["navigable_cells"].as_u64().unwrap());

    let id = "house-9-000";
    let map = dir.path().join("map.png");
    let o = rememnav(&[
        "map",
        "--scene",
        &scene,
        "--episode",
        episodes.to_str().unwrap(),
        "--id",
        id,
        "--out",
        map.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(image::open(&map).unwrap().width() > 100);
    let o = rememnav(&[
        "map",
        "--scene",
        &scene,
        "--episode",
        episodes.to_str().unwrap(),
        "--id",
        "nope",
        "--out",
        map.to_str().unwrap(),
    ]);
    assert!(stderr(&o).contains("no episode with id \"nope\""), "{}", stderr(&o));
}

#[test]
fn a_hostile_config_file_is_refused_naming_the_key_or_the_bound() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let out = out.to_str().unwrap();
    let eval = |config: &str| {
        rememnav(&["eval", "--quiet", "--limit", "1", "--out", out, "--config", config])
    };
    // A device that never ends is read only up to the bound, then refused.
    #[cfg(unix)]
    {
        let o = eval("/dev/zero");
        assert!(!o.status.success());
        assert!(stderr(&o).contains("larger than 1048576 bytes"), "{}", stderr(&o));
    }
    for (text, wanted) in [
        ("max-steps = -1\n", "key `max-steps`"),
        ("[openai.http]\nmax_concurrency = \"many\"\n", "key `openai.http.max_concurrency`"),
        ("concurrency = 99999\n", "--concurrency"),
        ("max-requests = 0\n", "--max-requests"),
        ("fsync = 1\n", "key `fsync`"),
    ] {
        let file = dir.path().join("c.toml");
        std::fs::write(&file, text).unwrap();
        let o = eval(file.to_str().unwrap());
        assert!(!o.status.success(), "{text}");
        assert!(stderr(&o).contains(wanted), "{text}: {}", stderr(&o));
    }
    assert!(!dir.path().join("run").exists(), "a refused configuration writes nothing");
}

/// `rememnav eval` of the first 4 built-in episodes, small and short, into `out`, with only the
/// scheduler variables `env` set.
fn eval_with_env(out: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut command = common::rememnav();
    command
        .args(["eval", "--limit", "4", "--resolution", "96x72", "--max-steps", "3"])
        .args(["--no-record", "--no-maps", "--json", "--out", out.to_str().unwrap()])
        .args(args)
        .env("NO_COLOR", "1");
    for var in SHARD_VARS {
        command.env_remove(var);
    }
    command.envs(env.iter().copied()).output().unwrap()
}

/// The run directory's recorded shard and the selection positions of its episodes.
fn shard_and_positions(out: &Path) -> (serde_json::Value, Vec<u64>) {
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    let mut positions: Vec<u64> =
        common::lines(out).iter().map(|l| l["index"].as_u64().unwrap()).collect();
    positions.sort_unstable();
    (config["episodes"]["shard"].clone(), positions)
}

#[test]
fn shard_auto_takes_the_shard_of_a_slurm_array_task() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("task1");
    let env = [("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_COUNT", "2")];
    let o = eval_with_env(&out, &["--shard", "auto"], &env);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--shard auto: shard 2/2 from the SLURM array job"),
        "{}",
        stderr(&o)
    );
    // Task 1 of 0..=1 is shard 2 of 2: positions 1 and 3 of the 4 episodes.
    let (shard, positions) = shard_and_positions(&out);
    assert_eq!(shard, serde_json::json!({ "index": 2, "count": 2 }));
    assert_eq!(positions, [1, 3]);
}

#[test]
fn shard_auto_takes_the_shard_of_a_kubernetes_indexed_job_pod() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pod0");
    let config = dir.path().join("shard.toml");
    std::fs::write(&config, "shard = \"auto\"\n").unwrap();
    let args = ["--config", config.to_str().unwrap(), "--shard-count", "3"];
    let o = eval_with_env(&out, &args, &[("JOB_COMPLETION_INDEX", "0")]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("shard 1/3 from the Kubernetes Indexed Job"), "{}", stderr(&o));
    // Index 0 of 3 is shard 1 of 3: positions 0 and 3 of the 4 episodes.
    let (shard, positions) = shard_and_positions(&out);
    assert_eq!(shard, serde_json::json!({ "index": 1, "count": 3 }));
    assert_eq!(positions, [0, 3]);
}

#[test]
fn shard_auto_without_a_scheduler_is_an_error_naming_the_variables() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let failed = |args: &[&str], env: &[(&str, &str)]| {
        let o = eval_with_env(&out, args, env);
        assert!(!o.status.success(), "{args:?} {env:?}");
        stderr(&o)
    };
    let e = failed(&["--shard", "auto"], &[]);
    assert!(e.contains("--shard auto found no scheduler in the environment"), "{e}");
    for var in &SHARD_VARS[..6] {
        assert!(e.contains(var), "{var}: {e}");
    }
    let both = [("SLURM_ARRAY_TASK_ID", "0"), ("JOB_COMPLETION_INDEX", "0")];
    let e = failed(&["--shard", "auto", "--shard-count", "2"], &both);
    assert!(e.contains("ambiguous"), "{e}");
    let e = failed(&["--shard", "auto"], &[("JOB_COMPLETION_INDEX", "x".repeat(500).as_str())]);
    assert!(e.contains("JOB_COMPLETION_INDEX=\"xxxx") && e.len() < 400, "{e}");
    let e = failed(&["--shard", "1/2", "--shard-count", "2"], &[]);
    assert!(e.contains("--shard-count only applies with --shard auto"), "{e}");
    let config = dir.path().join("count.toml");
    std::fs::write(&config, "shard-count = 2\n").unwrap();
    let e = failed(&["--config", config.to_str().unwrap()], &[]);
    assert!(e.contains("--shard-count only applies with --shard auto"), "{e}");
    assert!(!out.exists(), "a refused shard writes nothing");
}
