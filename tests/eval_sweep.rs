//! End-to-end runs of `rememnav eval sweep`: a 2 × 2 grid writes one run directory per cell and
//! `sweep.json`, `sweep.csv`, `sweep.png`, `sweep.svg`; a rerun resumes (an interrupted cell
//! finishes, finished cells are not run again); a bad parameter is refused before anything
//! runs; noisy cells record their noise. Small runs (3 episodes at 96×72, 8 steps).

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::Path;
use std::process::Output;

mod common;

use serde_json::Value;

const SMALL: [&str; 8] =
    ["--resolution", "96x72", "--max-steps", "8", "--no-record", "--no-maps", "--quiet", "--json"];

fn sweep(out: &Path, params: &[&str]) -> Output {
    let mut args = vec!["eval", "sweep", "--limit", "3", "--out", out.to_str().unwrap()];
    args.extend(SMALL);
    for p in params {
        args.extend(["--param", p]);
    }
    common::rememnav().args(&args).env("NO_COLOR", "1").output().unwrap()
}

fn ok(o: &Output) -> Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

const CELLS: [&str; 4] = [
    "memory_capacity=1__odometry_drift=0",
    "memory_capacity=1__odometry_drift=0.3",
    "memory_capacity=5__odometry_drift=0",
    "memory_capacity=5__odometry_drift=0.3",
];

#[test]
fn a_sweep_writes_every_cell_and_its_report_and_resumes_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let params = ["memory_capacity=1,5", "odometry_drift=0,0.3"];
    let report = ok(&sweep(&out, &params));
    assert_eq!(report["params"], serde_json::json!(["memory_capacity", "odometry_drift"]));
    assert_eq!(report["complete"], true);
    assert!(report["produced_by"].as_str().unwrap().starts_with("reasoner oracle"), "{report}");
    let rows = report["rows"].as_array().unwrap();
    let cells: Vec<&str> = rows.iter().map(|r| r["cell"].as_str().unwrap()).collect();
    assert_eq!(cells, CELLS);
    for row in rows {
        assert_eq!(row["episodes"], 3, "{row}");
        assert_eq!(row["errors"], 0, "{row}");
        let run = Path::new(row["run_dir"].as_str().unwrap());
        assert_eq!(run, out.join(row["cell"].as_str().unwrap()));
        let summary = read_json(&run.join("summary.json"));
        assert_eq!(row["sr"], summary["sr"]);
        assert_eq!(row["spl_ci95"], summary["spl_ci95"]);
        assert_eq!(common::lines(run).len(), 3);
    }
    assert_eq!(rows[1]["values"][1], serde_json::json!({"name": "odometry_drift", "value": 0.3}));
    // The cell's manifest records its options: K and the drift, which the protocol stamp names.
    let config = read_json(&out.join(CELLS[3]).join("config.json"));
    assert_eq!(config["agent"]["memory_capacity"], 5);
    assert_eq!(config["sim"]["noise"]["odometry"]["xy_std_m_per_sqrt_m"], 0.3);
    assert_eq!(config["sim"]["noise"]["odometry"]["yaw_std_rad_per_sqrt_rad"], 0.3);
    let clean = read_json(&out.join(CELLS[2]).join("config.json"));
    assert_eq!(clean["sim"]["noise"]["odometry"]["xy_std_m_per_sqrt_m"], 0.0);
    let stamp = read_json(&out.join(CELLS[3]).join("summary.json"))["protocol"].clone();
    assert!(stamp.as_str().unwrap().contains("odometry-drift xy_std_m_per_sqrt_m=0.3"), "{stamp}");

    // The report files: JSON as printed, CSV with a row per cell, pictures that decode.
    assert_eq!(read_json(&out.join("sweep.json")), report);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let csv: Vec<&str> = csv.lines().collect();
    assert!(csv[0].starts_with("memory_capacity,odometry_drift,episodes,errors,sr,sr_lo,sr_hi"));
    assert_eq!(csv.len(), 5);
    assert!(csv[2].starts_with("1,0.3,3,0,"), "{}", csv[2]);
    let png = image::open(out.join("sweep.png")).unwrap();
    assert!(png.width() > 1000 && png.height() > 400);
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("odometry_drift=0.3"));

    // Interrupted in its last cell: one episode's line and the summary lost. The rerun runs
    // only that episode; the finished cells are left as they were.
    let last = out.join(CELLS[3]);
    let before: Vec<String> = CELLS
        .iter()
        .map(|c| std::fs::read_to_string(out.join(c).join("episodes.jsonl")).unwrap())
        .collect();
    let kept: Vec<&str> = before[3].lines().take(2).collect();
    std::fs::write(last.join("episodes.jsonl"), format!("{}\n", kept.join("\n"))).unwrap();
    std::fs::remove_file(last.join("summary.json")).unwrap();
    let again = ok(&sweep(&out, &params));
    assert_eq!(again, report, "the resumed sweep reports the same numbers");
    for (c, text) in CELLS[..3].iter().zip(&before) {
        let now = std::fs::read_to_string(out.join(c).join("episodes.jsonl")).unwrap();
        assert_eq!(&now, text, "{c} ran again");
    }
    assert_eq!(
        common::comparable(common::lines(&last)),
        common::comparable(before[3].lines().map(|l| serde_json::from_str(l).unwrap()).collect())
    );
}

#[test]
fn bad_parameters_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    for (params, expected) in [
        (&["memory=1,2"][..], "not a sweepable option"),
        (&["memory_capacity=1,0"][..], "the sweep cell memory_capacity=0: --memory-capacity"),
        (&["odometry_drift=0,5"][..], "the sweep cell odometry_drift=5: --odometry-drift"),
        (&["tau_theta_deg=abc"][..], "\"abc\" is not a number"),
        (&["agent.sampling.ray_count=10", "agent.sampling.ray_count=20"][..], "give it once"),
    ] {
        let out = dir.path().join("refused");
        let o = sweep(&out, params);
        assert!(!o.status.success(), "{params:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expected), "{params:?}: {err}");
        assert!(!out.exists(), "{params:?}: nothing is written before the plan is checked");
    }
}

#[test]
fn a_cell_equal_to_another_runs_once_and_shares_its_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    // 0.02 twice: once as a level, once as the field the level sets.
    let report = ok(&sweep(&out, &["depth_noise=0.01,0.02", "noise.depth.std_m_at_1m=0.02"]));
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["run_dir"], rows[1]["run_dir"]);
    let dirs = std::fs::read_dir(&out).unwrap().filter(|e| e.as_ref().unwrap().path().is_dir());
    assert_eq!(dirs.count(), 1, "one run directory");
}
