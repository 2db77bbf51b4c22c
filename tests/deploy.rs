//! The deploy recipes, as far as a machine without a scheduler or a container runtime can check
//! them: the SLURM scripts run (each array task by hand, then the merge, against an unsharded
//! run; the submit script against a stand-in `sbatch`), the Kubernetes manifests parse and agree
//! with themselves and the image, and the Dockerfile builds what the workspace has.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde::Deserialize as _;
use serde_json::Value;
use serde_norway::Value as Yaml;

mod common;

use common::SHARD_VARS;

/// The repository's root.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn read(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `bash SCRIPT ARGS…` with the program under test as `REMEMNAV`, `RUN_ROOT` and only the
/// scheduler variables in `env`.
fn script(path: &str, args: &[&str], run_root: &Path, env: &[(&str, &str)]) -> Output {
    let mut command = Command::new("bash");
    command
        .arg(root().join(path))
        .args(args)
        .env("REMEMNAV", common::REMEMNAV)
        .env("RUN_ROOT", run_root)
        .env("NO_COLOR", "1")
        .env_remove("MERGED");
    for var in SHARD_VARS {
        command.env_remove(var);
    }
    command.envs(env.iter().copied()).output().unwrap()
}

/// A small, short evaluation of the first 6 built-in episodes.
const SMALL: [&str; 10] = [
    "--limit",
    "6",
    "--max-steps",
    "3",
    "--resolution",
    "96x72",
    "--no-record",
    "--no-maps",
    "--quiet",
    "--concurrency=2",
];

/// What a sharded and an unsharded run must agree on for each episode, in episode order.
fn outcomes(dir: &Path) -> Vec<(u64, String, bool, f64)> {
    let mut lines: Vec<(u64, String, bool, f64)> = common::lines(dir)
        .iter()
        .map(|l| {
            (
                l["index"].as_u64().unwrap(),
                l["episode_id"].as_str().unwrap().to_owned(),
                l["success"].as_bool().unwrap(),
                l["spl"].as_f64().unwrap(),
            )
        })
        .collect();
    lines.sort_by_key(|l| l.0);
    lines
}

#[test]
fn the_slurm_array_script_and_its_merge_give_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let run_root = dir.path().join("run");
    // Tasks 0, 1 and 2 of `--array=0-2`, one after another, as SLURM would start them.
    for id in ["0", "1", "2"] {
        let env = [("SLURM_ARRAY_TASK_ID", id), ("SLURM_ARRAY_TASK_COUNT", "3")];
        let o = script("deploy/slurm/eval-array.sbatch", &SMALL, &run_root, &env);
        assert!(o.status.success(), "task {id}: {}", stderr(&o));
    }
    // Task ID ran shard ID+1 of 3 into shard-ID: the positions ID and ID+3 of the 6 episodes.
    for id in 0..3_u64 {
        let shard = run_root.join(format!("shard-{id}"));
        let config = read_json(&shard.join("config.json"));
        assert_eq!(config["episodes"]["shard"], serde_json::json!({ "index": id + 1, "count": 3 }));
        let positions: Vec<u64> = outcomes(&shard).iter().map(|o| o.0).collect();
        assert_eq!(positions, [id, id + 3]);
    }

    // The merge, as docs/distributed.md says: the merge script with the same RUN_ROOT.
    let o = script("deploy/slurm/eval-merge.sbatch", &["--json"], &run_root, &[]);
    assert!(o.status.success(), "merge: {}", stderr(&o));
    let merged: Value = serde_json::from_slice(&o.stdout).unwrap();
    let merged_dir = run_root.join("merged");
    assert_eq!(read_json(&merged_dir.join("summary.json"))["sr"], merged["sr"]);

    let whole = dir.path().join("whole");
    let o = common::rememnav()
        .arg("eval")
        .args(SMALL)
        .args(["--json", "--out", whole.to_str().unwrap()])
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let unsharded: Value = serde_json::from_slice(&o.stdout).unwrap();

    let expected = outcomes(&whole);
    assert_eq!(expected.iter().map(|o| o.0).collect::<Vec<_>>(), [0, 1, 2, 3, 4, 5]);
    assert_eq!(outcomes(&merged_dir), expected);
    assert_eq!(merged["episodes"], 6);
    assert_eq!(merged["sr"], unsharded["sr"]);
    assert_eq!(merged["spl"], unsharded["spl"]);
    // SR is the share of the lines' successes.
    let successes = expected.iter().filter(|o| o.2).count();
    assert_eq!(unsharded["sr"].as_f64().unwrap(), successes as f64 / 6.0);

    // A second merge into the same directory is refused, and so is a task without its id.
    let o = script("deploy/slurm/eval-merge.sbatch", &[], &run_root, &[]);
    assert!(!o.status.success() && stderr(&o).contains("not empty"), "{}", stderr(&o));
    let o = script("deploy/slurm/eval-array.sbatch", &SMALL, &run_root, &[]);
    assert!(!o.status.success() && stderr(&o).contains("SLURM_ARRAY_TASK_ID"), "{}", stderr(&o));
    let o = script("deploy/slurm/eval-merge.sbatch", &[], &dir.path().join("empty"), &[]);
    assert!(!o.status.success() && stderr(&o).contains("no shard directories"), "{}", stderr(&o));
}

#[test]
fn the_slurm_submit_script_makes_the_merge_wait_for_the_array() {
    let dir = tempfile::tempdir().unwrap();
    // A stand-in `sbatch`: logs its arguments and answers `--parsable` with job 4241, 4242, ….
    let log = dir.path().join("sbatch.log");
    let sbatch = dir.path().join("sbatch");
    std::fs::write(
        &sbatch,
        "#!/usr/bin/env bash\nprintf '%s\\n' \"$*\" >> \"$SBATCH_LOG\"\n\
         n=$(wc -l < \"$SBATCH_LOG\")\necho \"$((4240 + n));cluster-a\"\n",
    )
    .unwrap();
    let mut permissions = std::fs::metadata(&sbatch).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut permissions, 0o755);
    std::fs::set_permissions(&sbatch, permissions).unwrap();
    let o = Command::new("bash")
        .arg(root().join("deploy/slurm/submit.sh"))
        .args(["--limit", "6"])
        .env("SBATCH", &sbatch)
        .env("SBATCH_LOG", &log)
        .env("SBATCH_ARRAY", "0-2")
        .env("RUN_ROOT", dir.path().join("run"))
        .env_remove("MERGED")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let slurm = root().join("deploy/slurm");
    let calls = std::fs::read_to_string(&log).unwrap();
    let calls: Vec<&str> = calls.lines().collect();
    assert_eq!(
        calls,
        [
            format!(
                "--parsable --export=ALL --array=0-2 {}/eval-array.sbatch --limit 6",
                slurm.display()
            ),
            format!(
                "--parsable --export=ALL --dependency=afterok:4241 {}/eval-merge.sbatch",
                slurm.display()
            ),
        ]
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("shards: job 4241; merge: job 4242"), "{stdout}");
    // The array script's own size is the default.
    assert!(read("deploy/slurm/eval-array.sbatch").contains("\n#SBATCH --array=0-7\n"));
}

/// The YAML documents of `path`.
fn documents(path: &str) -> Vec<Yaml> {
    serde_norway::Deserializer::from_str(&read(path))
        .map(|d| Yaml::deserialize(d).unwrap_or_else(|e| panic!("{path}: {e}")))
        .collect()
}

/// The document of kind `kind`.
fn of_kind<'a>(docs: &'a [Yaml], kind: &str) -> &'a Yaml {
    let mut found = docs.iter().filter(|d| d["kind"].as_str() == Some(kind));
    let doc = found.next().unwrap_or_else(|| panic!("no {kind}"));
    assert!(found.next().is_none(), "two {kind}s");
    doc
}

fn strings(value: &Yaml) -> Vec<&str> {
    value.as_sequence().unwrap().iter().map(|v| v.as_str().unwrap()).collect()
}

/// The value after `flag` in `args`.
fn after<'a>(args: &[&'a str], flag: &str) -> &'a str {
    let at = args.iter().position(|a| *a == flag).unwrap_or_else(|| panic!("no {flag}"));
    args[at + 1]
}

/// Every mapping key anywhere in `value`, with the path of keys to it.
fn keys(value: &Yaml, path: &str, out: &mut Vec<String>) {
    match value {
        Yaml::Mapping(m) => {
            for (k, v) in m {
                let k = k.as_str().unwrap_or("?");
                let here = format!("{path}.{k}");
                out.push(here.clone());
                keys(v, &here, out);
            }
        }
        Yaml::Sequence(s) => s.iter().for_each(|v| keys(v, &format!("{path}[]"), out)),
        _ => {}
    }
}

/// The uid the Dockerfile's runtime user has.
fn image_uid() -> u64 {
    let dockerfile = read("Dockerfile");
    let at = dockerfile.find("--uid ").unwrap() + "--uid ".len();
    dockerfile[at..].split_whitespace().next().unwrap().parse().unwrap()
}

#[test]
fn the_kubernetes_indexed_job_runs_every_shard_once_and_the_merge_reads_them() {
    let docs = documents("deploy/k8s/eval-indexed-job.yaml");
    let claim = of_kind(&docs, "PersistentVolumeClaim");
    assert_eq!(strings(&claim["spec"]["accessModes"]), ["ReadWriteMany"]);
    let job = of_kind(&docs, "Job");
    let spec = &job["spec"];
    assert_eq!(spec["completionMode"].as_str(), Some("Indexed"));
    let completions = spec["completions"].as_u64().unwrap();
    assert_eq!(spec["parallelism"].as_u64(), Some(completions));
    let pod = &spec["template"]["spec"];
    let containers = pod["containers"].as_sequence().unwrap();
    assert_eq!(containers.len(), 1);
    let container = &containers[0];
    // The image's entrypoint is `rememnav`, so the arguments start with the subcommand.
    assert!(container.get("command").is_none());
    let args = strings(&container["args"]);
    assert_eq!(args[0], "eval");
    assert_eq!(after(&args, "--shard"), "auto");
    assert_eq!(after(&args, "--shard-count").parse::<u64>().unwrap(), completions);
    let out = after(&args, "--out");
    let (out_root, index) = out.rsplit_once('/').unwrap();
    assert_eq!(index, "shard-$(JOB_COMPLETION_INDEX)");
    // `$(JOB_COMPLETION_INDEX)` is expanded only for a variable in the container's env.
    let env = container["env"].as_sequence().unwrap();
    let var = |name: &str| env.iter().find(|e| e["name"].as_str() == Some(name));
    let index_var = var("JOB_COMPLETION_INDEX").unwrap();
    assert_eq!(
        index_var["valueFrom"]["fieldRef"]["fieldPath"].as_str(),
        Some("metadata.annotations['batch.kubernetes.io/job-completion-index']")
    );
    // The API key from a Secret, by key; no variable that looks secret has a literal value.
    let key = var("OPENAI_API_KEY").unwrap();
    assert!(key.get("value").is_none());
    let secret = &key["valueFrom"]["secretKeyRef"];
    assert!(secret["name"].is_string() && secret["key"].is_string(), "{secret:?}");
    for e in env {
        let name = e["name"].as_str().unwrap();
        let secretive = ["KEY", "TOKEN", "SECRET", "PASSWORD"].iter().any(|s| name.contains(s));
        if secretive {
            assert!(e["valueFrom"]["secretKeyRef"].is_mapping(), "{name} is not from a Secret");
        }
    }
    // Secrets are read only through `env[].valueFrom.secretKeyRef`: no envFrom, no mounted
    // Secret, and no argument that carries a key.
    let mut all = Vec::new();
    for doc in &docs {
        keys(doc, "", &mut all);
    }
    for k in &all {
        let leaf = k.rsplit('.').next().unwrap();
        assert!(!["envFrom", "secret", "secretRef"].contains(&leaf), "{k}");
        if leaf == "secretKeyRef" {
            assert!(k.ends_with(".env[].valueFrom.secretKeyRef"), "{k}");
        }
    }
    assert!(!args.iter().any(|a| a.contains("api-key") || a.starts_with("sk-")), "{args:?}");
    // The shards go to the claim, written as the image's user.
    let mounts = container["volumeMounts"].as_sequence().unwrap();
    let runs = mounts.iter().find(|m| m["mountPath"].as_str() == Some("/runs")).unwrap();
    assert!(out_root.starts_with("/runs/"), "{out_root}");
    let volume =
        pod["volumes"].as_sequence().unwrap().iter().find(|v| v["name"] == runs["name"]).unwrap();
    let claim_name = claim["metadata"]["name"].as_str().unwrap();
    assert_eq!(volume["persistentVolumeClaim"]["claimName"].as_str(), Some(claim_name));
    assert_eq!(pod["securityContext"]["runAsUser"].as_u64(), Some(image_uid()));
    assert_eq!(pod["securityContext"]["fsGroup"].as_u64(), Some(image_uid()));

    // The merge: every completion index's shard directory exactly once, from the same claim.
    let merge_docs = documents("deploy/k8s/eval-merge-job.yaml");
    let merge = of_kind(&merge_docs, "Job");
    assert!(merge["spec"].get("completionMode").is_none());
    let merge_pod = &merge["spec"]["template"]["spec"];
    let merge_container = &merge_pod["containers"][0];
    assert_eq!(merge_container["image"], container["image"]);
    let merge_args = strings(&merge_container["args"]);
    assert_eq!(merge_args[..2], ["eval", "merge"]);
    assert_eq!(after(&merge_args, "--out"), format!("{out_root}/merged"));
    let shards: Vec<&str> =
        merge_args[2..].iter().filter(|a| a.contains("/shard-")).copied().collect();
    let expected: Vec<String> = (0..completions).map(|i| format!("{out_root}/shard-{i}")).collect();
    assert_eq!(shards, expected);
    let merge_volume = &merge_pod["volumes"][0];
    assert_eq!(merge_volume["persistentVolumeClaim"]["claimName"].as_str(), Some(claim_name));
    assert_eq!(merge_pod["securityContext"]["runAsUser"].as_u64(), Some(image_uid()));
}

/// The Dockerfile's instructions, continuation lines joined, comments dropped.
fn instructions(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('#') || (line.is_empty() && current.is_empty()) {
            continue;
        }
        match line.strip_suffix('\\') {
            Some(part) => current.push_str(part),
            None => {
                current.push_str(line);
                out.push(std::mem::take(&mut current));
            }
        }
    }
    out
}

#[test]
fn the_dockerfile_builds_the_shipped_binary_from_the_workspace() {
    let dockerfile = read("Dockerfile");
    let steps = instructions(&dockerfile);
    let with =
        |prefix: &str| -> Vec<&String> { steps.iter().filter(|s| s.starts_with(prefix)).collect() };
    // The builder's Rust is the workspace's rust-version.
    let manifest = read("Cargo.toml");
    let rust_version = manifest
        .lines()
        .find_map(|l| l.strip_prefix("rust-version = \""))
        .and_then(|v| v.strip_suffix('"'))
        .unwrap();
    assert!(steps.contains(&format!("ARG RUST_VERSION={rust_version}")), "{steps:?}");
    let from = with("FROM ");
    assert_eq!(
        from.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        [
            "FROM rust:${RUST_VERSION}-slim-bookworm AS builder",
            "FROM debian:bookworm-slim AS runtime"
        ]
    );
    // The build: the binary of the `rememnav` package, with the lock file; its `cli` feature is
    // a default one, so no feature flag is needed.
    let build = with("RUN ").into_iter().find(|s| s.contains("cargo build")).unwrap();
    for word in ["--release", "--locked", "-p rememnav", "--bin rememnav"] {
        assert!(build.contains(word), "{word}: {build}");
    }
    let cli = read("crates/cli/Cargo.toml");
    assert!(cli.contains("default = [\"cli\"]") && cli.contains("required-features = [\"cli\"]"));
    assert!(build.contains("cp target/release/rememnav /usr/local/bin/rememnav"), "{build}");
    // What it copies from the build context exists; what the runtime copies, the builder made.
    for copy in with("COPY ") {
        let words: Vec<&str> = copy.split_whitespace().skip(1).collect();
        match words.first().and_then(|w| w.strip_prefix("--from=")) {
            Some(stage) => {
                assert_eq!(stage, "builder");
                assert_eq!(words[1..], ["/usr/local/bin/rememnav", "/usr/local/bin/rememnav"]);
            }
            None => {
                for source in &words[..words.len() - 1] {
                    assert!(root().join(source).exists(), "COPY {source}");
                }
            }
        }
    }
    // `.dockerignore` leaves the build outputs out and none of what Cargo reads.
    let ignore = read(".dockerignore");
    let patterns: Vec<&str> = ignore
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| l.trim_end_matches('/'))
        .collect();
    assert!(patterns.contains(&"target"), "{patterns:?}");
    let needed = [
        "Cargo.toml",
        "Cargo.lock",
        "crates",
        "crates/cli/build.rs",
        "tests",
        "python",
        "python/Cargo.toml",
    ];
    for path in needed {
        assert!(root().join(path).exists(), "{path}");
        for pattern in &patterns {
            let hit = *pattern == path
                || path.starts_with(&format!("{pattern}/"))
                || pattern.starts_with('!');
            assert!(!hit, ".dockerignore's {pattern:?} leaves out {path}");
        }
    }
    // A non-root user, the run directory, the program as the entrypoint.
    assert!(steps.contains(&format!("USER {0}:{0}", image_uid())), "{steps:?}");
    assert_ne!(image_uid(), 0);
    assert!(steps.contains(&"WORKDIR /runs".to_owned()), "{steps:?}");
    assert!(steps.contains(&"ENTRYPOINT [\"rememnav\"]".to_owned()), "{steps:?}");
    assert!(with("RUN ").iter().any(|s| s.contains("ca-certificates")));
}
