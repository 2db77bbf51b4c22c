//! End-to-end runs of `rememnav eval`: files and stable keys, summary against lines, maps,
//! resume equality, refused configuration changes, flag errors and determinism across
//! concurrency. Small runs (3–4 episodes at 96×72, 8 steps).

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::Path;
use std::process::{Command, Output};

mod common;

use common::{comparable, lines};
use serde_json::Value;

const SMALL: [&str; 7] =
    ["--resolution", "96x72", "--max-steps", "8", "--no-record", "--quiet", "--json"];

fn eval(out: &Path, extra: &[&str]) -> Output {
    common::rememnav()
        .arg("eval")
        .args(SMALL)
        .args(["--out", out.to_str().unwrap()])
        .args(extra)
        .env("NO_COLOR", "1")
        .output()
        .unwrap()
}

fn ok(o: &Output) -> Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn without_latency(mut summary: Value) -> Value {
    summary.as_object_mut().unwrap().remove("latency_ms");
    summary
}

#[test]
fn a_small_run_writes_config_lines_summary_and_maps() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let summary = ok(&eval(&out, &["--limit", "3"]));

    let config = read_json(&out.join("config.json"));
    assert_eq!(config["agent"]["max_steps"], 8);
    assert_eq!(config["sim"]["width"], 96);
    assert_eq!(config["reasoner"]["info"]["kind"], "oracle");
    assert_eq!(config["episodes"]["selected"], 3);
    assert!(config["versions"]["rememnav"].is_string());

    let lines = lines(&out);
    assert_eq!(lines.len(), 3);
    for l in &lines {
        for key in [
            "episode_id",
            "scene_id",
            "object_category",
            "success",
            "spl",
            "soft_spl",
            "distance_to_goal",
            "path_length",
            "geodesic_distance",
            "steps",
            "stop_reason",
            "stats",
            "timings_s",
        ] {
            assert!(l.get(key).is_some(), "missing {key} in {l}");
        }
        assert!(l["steps"].as_u64().unwrap() <= 8);
        let reason = l["stop_reason"].as_str().unwrap();
        assert!(
            ["success", "false_positive_stop", "timeout", "stuck"].contains(&reason),
            "{reason}"
        );
        assert_eq!(l["success"].as_bool().unwrap(), reason == "success");
        let id = l["episode_id"].as_str().unwrap();
        assert!(out.join("maps").join(format!("{id}.png")).is_file(), "map of {id}");
    }

    // The summary on stdout is the file, and its numbers are the lines'.
    assert_eq!(summary, read_json(&out.join("summary.json")));
    for key in ["episodes", "sr", "spl", "soft_spl", "dtg", "per_category", "latency_ms"] {
        assert!(summary.get(key).is_some(), "missing {key} in the summary");
    }
    assert_eq!(summary["episodes"], 3);
    let n = lines.len() as f64;
    let mean = |k: &str| lines.iter().map(|l| l[k].as_f64().unwrap()).sum::<f64>() / n;
    let sr = lines.iter().filter(|l| l["success"] == true).count() as f64 / n;
    assert!((summary["sr"].as_f64().unwrap() - sr).abs() < 1e-12);
    assert!((summary["spl"].as_f64().unwrap() - mean("spl")).abs() < 1e-12);
    assert!((summary["soft_spl"].as_f64().unwrap() - mean("soft_spl")).abs() < 1e-12);
    let rows: u64 = summary["per_category"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["episodes"].as_u64().unwrap())
        .sum();
    assert_eq!(rows, 3);
    let modes: u64 =
        summary["failure_modes"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(modes, 3);
    assert!(summary["latency_ms"]["decision"]["p95"].as_f64().unwrap() > 0.0);
}

#[test]
fn an_interrupted_and_resumed_run_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let summary = ok(&eval(&whole, &["--limit", "4"]));

    let resumed = dir.path().join("resumed");
    ok(&eval(&resumed, &["--limit", "4"]));
    // Lose two finished episodes and cut the last kept line short, as a crash would.
    let text = std::fs::read_to_string(resumed.join("episodes.jsonl")).unwrap();
    let kept: Vec<&str> = text.lines().take(2).collect();
    let cut = format!("{}\n{}", kept[0], &kept[1][..kept[1].len() / 2]);
    std::fs::write(resumed.join("episodes.jsonl"), cut).unwrap();
    let again = ok(&eval(&resumed, &["--limit", "4", "--concurrency", "1"]));

    assert_eq!(without_latency(again), without_latency(summary));
    assert_eq!(comparable(lines(&resumed)), comparable(lines(&whole)));
}

#[test]
fn a_different_configuration_is_refused_naming_the_keys() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    ok(&eval(&out, &["--limit", "1", "--no-maps"]));
    let o = eval(&out, &["--limit", "1", "--no-maps", "--memory-capacity", "3", "--seed", "5"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("agent.memory_capacity") && err.contains("seed"), "{err}");
    // Concurrency and output switches are not part of the configuration.
    ok(&eval(&out, &["--limit", "1", "--concurrency", "2", "--maps"]));
}

#[test]
fn bad_values_name_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let cases: [(&[&str], &str); 5] = [
        (&["--resolution", "96by72"], "--resolution"),
        (&["--limit", "0"], "--limit"),
        (&["--categories", "chair,unicorn"], "\"unicorn\""),
        (&["--tau-theta-deg", "400"], "--tau-theta-deg"),
        (&["--reasoner", "gpt"], "--reasoner"),
    ];
    for (args, expected) in cases {
        let o = eval(&out, args);
        assert!(!o.status.success(), "{args:?} was accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let config = dir.path().join("eval.toml");
    std::fs::write(&config, "max_steps = 8\n").unwrap();
    let o = eval(&out, &["--config", config.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("max_steps"), "{err}");
}

#[test]
fn results_do_not_depend_on_concurrency_and_the_config_file_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    let config = dir.path().join("eval.toml");
    std::fs::write(&config, "limit = 3\nno-maps = true\n").unwrap();
    let c = config.to_str().unwrap();
    let s1 = ok(&eval(&one, &["--config", c, "--concurrency", "1"]));
    let s2 = ok(&eval(&two, &["--config", c, "--concurrency", "2"]));
    assert_eq!(s1["episodes"], 3);
    assert!(!one.join("maps").exists());
    assert_eq!(without_latency(s1), without_latency(s2));
    assert_eq!(comparable(lines(&one)), comparable(lines(&two)));
}

#[test]
fn recordings_are_valid_mcap_files_with_one_decision_per_step() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let output = common::rememnav()
        .args(["eval", "--resolution", "96x72", "--max-steps", "8", "--quiet", "--json"])
        .args(["--limit", "1", "--record", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let summary = ok(&output);
    assert_eq!(summary["episodes"], 1);
    let line = &lines(&out)[0];
    let id = line["episode_id"].as_str().unwrap();
    let path = out.join("recordings").join(format!("{id}.mcap"));
    let bytes = std::fs::read(&path).unwrap();
    let names: Vec<String> = std::fs::read_dir(out.join("recordings"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec![format!("{id}.mcap")], "no partial file is left");
    let mut decisions = 0;
    let mut views = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        match message.channel.topic.as_str() {
            "/decision" => decisions += 1,
            t if t.starts_with("/views/") && t.ends_with("/image") => views += 1,
            _ => {}
        }
    }
    let steps = line["steps"].as_u64().unwrap();
    assert_eq!(decisions, steps);
    assert_eq!(views, 6 * steps);
    // The outcome metadata carries the result line.
    let summary_record = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(summary_record.stats.is_some());
}

#[test]
fn a_drifting_run_records_the_believed_poses_and_the_true_path() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let output = common::rememnav()
        .args(["eval", "--resolution", "96x72", "--max-steps", "8", "--quiet", "--json"])
        .args(["--limit", "1", "--record", "--odometry-drift", "0.3"])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let summary = ok(&output);
    assert!(summary["protocol"].as_str().unwrap().contains("odometry-drift"), "{summary}");
    let line = &lines(&out)[0];
    let id = line["episode_id"].as_str().unwrap();
    let bytes = std::fs::read(out.join("recordings").join(format!("{id}.mcap"))).unwrap();
    let mut believed: Vec<Value> = Vec::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic == "/decision" {
            let record: Value = serde_json::from_slice(&message.data).unwrap();
            assert_eq!(record["pose_source"], "odometry", "{record}");
            believed.push(record["pose"]["position"].clone());
        }
    }
    // The outcome metadata carries the true path: one position per observation.
    let outcome = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .find_map(|r| match r.unwrap() {
            mcap::records::Record::Metadata(m) if m.name == "outcome" => Some(m.metadata),
            _ => None,
        })
        .unwrap();
    let truth: Vec<Value> = serde_json::from_str(&outcome["true_path"]).unwrap();
    let steps = line["steps"].as_u64().unwrap() as usize;
    assert!(steps >= 2, "an episode that moves: {line}");
    assert_eq!(truth.len(), steps + 1);
    assert_eq!(believed.len(), steps);
    assert_eq!(truth[0], believed[0], "both start at the episode's start");
    assert!(
        truth[1..steps].iter().zip(&believed[1..]).all(|(t, b)| t != b),
        "after the first move the belief has drifted: {truth:?} {believed:?}"
    );
}

#[test]
fn ctrl_c_writes_the_finished_episodes_and_the_run_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let child = common::rememnav()
        .arg("eval")
        .args(SMALL)
        .args(["--limit", "40", "--concurrency", "1", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first finished episode, then interrupt as a terminal's Ctrl-C would.
    let results = out.join("episodes.jsonl");
    let deadline = std::time::Instant::now() + std::time::Duration::from_mins(2);
    while std::fs::read_to_string(&results).map_or(true, |t| t.lines().count() < 1) {
        assert!(std::time::Instant::now() < deadline, "no episode finished in time");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // The shell's built-in `kill`: no procps needed.
    let killed =
        Command::new("sh").args(["-c", &format!("kill -INT {}", child.id())]).status().unwrap();
    assert!(killed.success());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--out"), "the message says how to resume: {stderr}");
    let done = lines(&out);
    assert!(!done.is_empty() && done.len() < 40, "{} lines", done.len());
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["complete"], false);
    assert_eq!(summary["episodes"].as_u64().unwrap() as usize, done.len());
    // Resuming finishes the rest; every episode appears once.
    let resumed = ok(&eval(&out, &["--limit", "40", "--concurrency", "1"]));
    assert_eq!(resumed["episodes"], 40);
    let mut ids: Vec<String> =
        lines(&out).iter().map(|l| l["episode_id"].as_str().unwrap().to_owned()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), 40);
}

#[test]
fn merged_shards_equal_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let (s1, s2, merged) =
        (dir.path().join("s1"), dir.path().join("s2"), dir.path().join("merged"));
    let base = ["--limit", "4", "--no-maps"];
    let all = ok(&eval(&whole, &base));
    let a = ok(&eval(&s1, &[&base[..], &["--shard", "1/2", "--concurrency", "1"]].concat()));
    let b = ok(&eval(&s2, &[&base[..], &["--shard", "2/2"]].concat()));
    assert_eq!((a["episodes"].as_u64(), b["episodes"].as_u64()), (Some(2), Some(2)));
    let merge = |out: &Path, dirs: &[&Path]| {
        common::rememnav()
            .args(["eval", "merge", "--json", "--out", out.to_str().unwrap()])
            .args(dirs.iter().map(|d| d.to_str().unwrap()))
            .output()
            .unwrap()
    };
    let m = ok(&merge(&merged, &[&s2, &s1]));
    assert_eq!(without_latency(m), without_latency(all.clone()));
    assert_eq!(comparable(lines(&merged)), comparable(lines(&whole)));
    let mut config = read_json(&merged.join("config.json"));
    let mut expected = read_json(&whole.join("config.json"));
    // The manifest: build, protocol, episode set with a content hash shared by the shards.
    assert_eq!(expected["protocol"]["success_distance_m"], 1.0);
    assert_eq!(expected["protocol"]["max_steps"], 8);
    assert!(expected["versions"]["build"]["git_revision"].is_string());
    let set = &expected["episodes"]["set"];
    assert_eq!((set["name"].as_str(), set["count"].as_u64()), (Some("builtin"), Some(4)));
    assert_eq!(set["hash"].as_str().unwrap().len(), 16);
    assert_eq!(read_json(&s1.join("config.json"))["episodes"]["set"], *set);
    assert!(all["protocol"].as_str().unwrap().starts_with("protocol: 4 episodes of builtin ("));
    config.as_object_mut().unwrap().remove("run");
    expected.as_object_mut().unwrap().remove("run");
    assert_eq!(config, expected);

    // Every shard exactly once, of one run.
    let err = |o: Output| {
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let e = err(merge(&dir.path().join("m2"), &[&s1]));
    assert!(e.contains("shards 2/2 are missing"), "{e}");
    let e = err(merge(&dir.path().join("m3"), &[&s1, &s1]));
    assert!(e.contains("given twice"), "{e}");
    let e = err(merge(&dir.path().join("m4"), &[&s1, &whole]));
    assert!(e.contains("is not a shard"), "{e}");
    let e = err(merge(&merged, &[&s1, &s2]));
    assert!(e.contains("not empty"), "{e}");
}

/// An episode file of the first `n` built-in episodes with the given ids.
fn episode_file(dir: &Path, ids: &[&str]) -> std::path::PathBuf {
    let path = dir.join("episodes.json");
    let o = common::rememnav()
        .args(["episodes", "generate", "--scenes", "builtin", "--per-scene", "1", "--out"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut set = read_json(&path);
    let episodes = set["episodes"].as_array_mut().unwrap();
    episodes.truncate(ids.len());
    for (e, id) in episodes.iter_mut().zip(ids) {
        e["episode_id"] = Value::from(*id);
    }
    std::fs::write(&path, serde_json::to_vec(&set).unwrap()).unwrap();
    path
}

/// Every path under `dir`, relative to it, sorted.
fn tree(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().flatten() {
            let path = entry.path();
            out.push(path.strip_prefix(dir).unwrap().display().to_string());
            if path.is_dir() {
                stack.push(path);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn path_like_episode_ids_write_nothing_outside_the_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    let parent = dir.path().join("parent");
    std::fs::create_dir(&parent).unwrap();
    let ids = ["../escape", "a/b", "/abs", "..\\win"];
    let episodes = episode_file(dir.path(), &ids);
    let out = parent.join("run");
    let o = common::rememnav()
        .arg("eval")
        .args([
            "--resolution",
            "96x72",
            "--max-steps",
            "3",
            "--quiet",
            "--json",
            "--record",
            "--maps",
        ])
        .args(["--episodes", episodes.to_str().unwrap(), "--out", out.to_str().unwrap()])
        // Relative to the working directory too: `../escape` must not land next to it.
        .current_dir(&parent)
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    ok(&o);
    // The parent holds the run directory only; the temporary root the episode file and it.
    assert_eq!(
        tree(&parent).iter().filter(|p| !p.starts_with("run")).count(),
        0,
        "{:?}",
        tree(&parent)
    );
    let mut root: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    root.sort();
    assert_eq!(root, ["episodes.json", "parent"]);
    assert!(!Path::new("/abs.png").exists() && !Path::new("/abs.mcap").exists());
    // One map and one recording per episode, each a plain name inside its folder.
    let inside = tree(&out);
    for (folder, ext) in [("maps", "png"), ("recordings", "mcap")] {
        let names: Vec<&String> =
            inside.iter().filter(|p| p.starts_with(&format!("{folder}/"))).collect();
        assert_eq!(names.len(), ids.len(), "{inside:?}");
        for name in names {
            let file = &name[folder.len() + 1..];
            assert!(
                !file.contains(['/', '\\']) && !file.starts_with('.') && file.ends_with(ext),
                "{name}"
            );
        }
    }
    let lines = lines(&out);
    let mut seen: Vec<&str> = lines.iter().map(|l| l["episode_id"].as_str().unwrap()).collect();
    seen.sort_unstable();
    let mut want = ids.to_vec();
    want.sort_unstable();
    assert_eq!(seen, want, "the ids are kept as they are in the results");
}

#[test]
fn a_line_cut_inside_a_character_is_dropped_and_a_bad_line_in_the_middle_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let ids = ["chambre-é", "salle-ü", "cuisine-ß"];
    let episodes = episode_file(dir.path(), &ids);
    let run = |out: &Path| {
        eval(out, &["--episodes", episodes.to_str().unwrap(), "--concurrency", "1", "--no-maps"])
    };
    let whole = dir.path().join("whole");
    let summary = ok(&run(&whole));
    let text = std::fs::read(whole.join("episodes.jsonl")).unwrap();

    // Cut inside the two bytes of the last line's id character, as a crash mid-write would.
    let cut = dir.path().join("cut");
    std::fs::create_dir(&cut).unwrap();
    std::fs::copy(whole.join("config.json"), cut.join("config.json")).unwrap();
    let last_start = text[..text.len() - 1].iter().rposition(|&b| b == b'\n').unwrap() + 1;
    let lead = last_start + text[last_start..].iter().position(|&b| b >= 0xc0).unwrap();
    std::fs::write(cut.join("episodes.jsonl"), &text[..=lead]).unwrap();
    let again = ok(&run(&cut));
    assert_eq!(without_latency(again), without_latency(summary));
    assert_eq!(comparable(lines(&cut)), comparable(lines(&whole)));
    let rewritten = std::fs::read(cut.join("episodes.jsonl")).unwrap();
    assert_eq!(memchr::memchr_iter(b'\n', &rewritten).count(), 3, "the cut line is gone");

    // A complete line that is not a result, with a line after it: an error, the file kept.
    let bad = dir.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    std::fs::copy(whole.join("config.json"), bad.join("config.json")).unwrap();
    let first_end = text.iter().position(|&b| b == b'\n').unwrap() + 1;
    let mut damaged = text[..first_end].to_vec();
    damaged.extend_from_slice(b"{\"episode_id\": \"half\"}\n");
    damaged.extend_from_slice(&text[first_end..]);
    std::fs::write(bad.join("episodes.jsonl"), &damaged).unwrap();
    let o = run(&bad);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("line 2 is not an episode result") && err.contains("episodes.jsonl"),
        "{err}"
    );
    assert_eq!(std::fs::read(bad.join("episodes.jsonl")).unwrap(), damaged, "nothing is deleted");
}

#[test]
fn fsync_is_a_flag_and_a_config_key_and_not_part_of_the_configuration() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    ok(&eval(&out, &["--limit", "1", "--fsync"]));
    assert_eq!(read_json(&out.join("config.json"))["run"]["fsync"], true);
    // Resuming without it is the same configuration: durability is how, not what, is run.
    ok(&eval(&out, &["--limit", "1"]));
    let file = dir.path().join("c.toml");
    std::fs::write(&file, "fsync = true\nlimit = 2\n").unwrap();
    let other = dir.path().join("other");
    let summary = ok(&eval(&other, &["--config", file.to_str().unwrap()]));
    assert_eq!(summary["episodes"], 2);
    assert_eq!(read_json(&other.join("config.json"))["run"]["fsync"], true);
    std::fs::write(&file, "fsync = \"always\"\n").unwrap();
    let o = eval(&out, &["--config", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("key `fsync`") && err.contains("line 1"), "{err}");
}

#[test]
fn a_second_eval_on_a_run_directory_is_refused_naming_the_first_and_a_dead_ones_lock_is_taken_over()
{
    let (url, seen) = common::stand_in::stand_in();
    // Slow answers keep the first run busy while the second one tries.
    seen.delay_ms.store(200, std::sync::atomic::Ordering::SeqCst);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let vlm = format!("{url}/v1");
    let args = [
        "--reasoner",
        "openai",
        "--vlm-url",
        &vlm,
        "--tagger",
        "none",
        "--limit",
        "2",
        "--concurrency",
        "1",
    ];
    let mut first = common::rememnav()
        .arg("eval")
        .args(SMALL)
        .args(["--out", out.to_str().unwrap()])
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = first.id().to_string();
    let lock = out.join("eval.lock");
    let started = std::time::Instant::now();
    while std::fs::read_to_string(&lock).map_or(true, |t| t.trim() != pid) {
        assert!(started.elapsed().as_secs() < 60, "the first run never took the lock");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let o = eval(&out, &args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains(&format!("pid {pid}")), "{err}");
    assert!(err.contains("eval.lock"), "{err}");
    // `eval merge` neither reads a directory in use nor writes into one.
    let o = common::rememnav()
        .args([
            "eval",
            "merge",
            out.to_str().unwrap(),
            "--out",
            dir.path().join("m").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains(&format!("pid {pid}")), "{err}");

    // Killed, the first run leaves its pid in the lock file but no lock: the next run takes
    // it over and finishes the run.
    first.kill().unwrap();
    first.wait().unwrap();
    assert_eq!(std::fs::read_to_string(&lock).unwrap().trim(), pid);
    seen.delay_ms.store(0, std::sync::atomic::Ordering::SeqCst);
    let summary = ok(&eval(&out, &args));
    assert_eq!(summary["episodes"], 2);
    assert_eq!(
        std::fs::read_to_string(&lock).unwrap(),
        "",
        "the finished run emptied the lock file"
    );
}

#[test]
fn the_agent_table_of_the_config_file_reaches_every_switch_and_the_flags_switch_modules_off() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("eval.toml");
    std::fs::write(
        &file,
        "[agent]\ncorrection_context = true\n[agent.sampling]\nclip_to_obstacles = true\n\
         [agent.goal_buffer]\nclear_when_abandoned = false\nrestart_distance_m = 0.0\n",
    )
    .unwrap();
    let out = dir.path().join("run");
    ok(&eval(&out, &["--limit", "1", "--no-memory", "--config", file.to_str().unwrap()]));
    let agent = &read_json(&out.join("config.json"))["agent"];
    assert_eq!(agent["correction_context"], true);
    assert_eq!(agent["sampling"]["clip_to_obstacles"], true);
    assert_eq!(agent["goal_buffer"]["clear_when_abandoned"], false);
    assert_eq!(agent["modules"]["memory_correction"], false);
    assert_eq!(agent["modules"]["target_verification"], true);
    // The paper's defaults without the table; an unknown agent key is refused naming it.
    let plain = dir.path().join("plain");
    ok(&eval(&plain, &["--limit", "1"]));
    let agent = &read_json(&plain.join("config.json"))["agent"];
    assert_eq!(agent["correction_context"], false);
    assert_eq!(agent["sampling"]["clip_to_obstacles"], false);
    std::fs::write(&file, "[agent.sampling]\nclip_to_obstacle = true\n").unwrap();
    let o = eval(&dir.path().join("bad"), &["--limit", "1", "--config", file.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("clip_to_obstacle"));
}
