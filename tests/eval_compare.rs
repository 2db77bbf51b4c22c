//! End-to-end runs of `rememnav eval compare` and `rememnav eval ablations`: identical runs
//! differ by exactly zero, a module switch may differ, other protocols and episode sets are
//! refused naming the difference, and the ablations write four resumable runs and
//! `ablations.json`. Small runs (3–4 episodes at 96×72, 8 steps).

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::Path;
use std::process::Output;

mod common;

use serde_json::Value;

const SMALL: [&str; 8] =
    ["--resolution", "96x72", "--max-steps", "8", "--no-record", "--no-maps", "--quiet", "--json"];

fn rememnav(args: &[&str]) -> Output {
    common::rememnav().args(args).env("NO_COLOR", "1").output().unwrap()
}

fn eval(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["eval"];
    args.extend(SMALL);
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(extra);
    rememnav(&args)
}

fn ok(o: &Output) -> Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn refused(o: &Output) -> String {
    assert!(!o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn compare(a: &Path, b: &Path, json: bool) -> Output {
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    if json {
        rememnav(&["eval", "compare", a, b, "--json"])
    } else {
        rememnav(&["eval", "compare", a, b])
    }
}

#[test]
fn identical_runs_differ_by_exactly_zero_and_a_module_switch_may_differ() {
    let dir = tempfile::tempdir().unwrap();
    let (a, a2, b) = (dir.path().join("a"), dir.path().join("a2"), dir.path().join("b"));
    let summary = ok(&eval(&a, &["--limit", "4"]));
    for key in ["sr_ci95", "spl_ci95", "soft_spl_ci95"] {
        let [lo, hi] = [summary[key][0].as_f64().unwrap(), summary[key][1].as_f64().unwrap()];
        let point = summary[key.trim_end_matches("_ci95")].as_f64().unwrap();
        assert!(0.0 <= lo && lo <= point && point <= hi && hi <= 1.0, "{key}: {summary}");
        assert!(summary["per_category"][0][key].is_array(), "{key}: {summary}");
    }
    ok(&eval(&a2, &["--limit", "4"]));
    ok(&eval(&b, &["--limit", "4", "--no-verification"]));

    for other in [&a, &a2] {
        let c = ok(&compare(&a, other, true));
        assert_eq!(c["overall"]["episodes"], 4);
        assert_eq!(c["excluded"], 0);
        for key in ["sr", "spl", "soft_spl"] {
            assert_eq!(c["overall"]["diff"][key], 0.0, "{key}: {c}");
            assert_eq!(c["overall"]["diff"][format!("{key}_ci95")], serde_json::json!([0.0, 0.0]));
        }
        assert_eq!(c["overall"]["mcnemar_p"], 1.0);
        for row in c["per_category"].as_array().unwrap() {
            assert_eq!(row["diff"]["sr"], 0.0);
            assert_eq!(row["mcnemar_p"], 1.0);
        }
    }

    let c = ok(&compare(&a, &b, true));
    assert_eq!(c["overall"]["episodes"], 4);
    let row = &c["overall"];
    let [sa, sb] = [row["a"]["sr"].as_f64().unwrap(), row["b"]["sr"].as_f64().unwrap()];
    assert!((row["diff"]["sr"].as_f64().unwrap() - (sb - sa)).abs() < 1e-12, "{c}");
    let (only_a, only_b) =
        (row["only_a_success"].as_u64().unwrap(), row["only_b_success"].as_u64().unwrap());
    assert!(
        (row["diff"]["sr"].as_f64().unwrap() * 4.0 - (only_b as f64 - only_a as f64)).abs() < 1e-12
    );
    let p = row["mcnemar_p"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&p));
    // The same comparison twice: the same bytes (seeded bootstrap).
    assert_eq!(compare(&a, &b, true).stdout, compare(&a, &b, true).stdout);

    let table = compare(&a, &b, false);
    assert!(table.status.success(), "{}", String::from_utf8_lossy(&table.stderr));
    let text = String::from_utf8(table.stdout).unwrap();
    assert!(text.contains("paired episodes 4; excluded 0"), "{text}");
    assert!(text.contains("ΔSR [95% CI]") && text.lines().any(|l| l.starts_with("all ")), "{text}");
}

#[test]
fn runs_of_other_protocols_or_episode_sets_are_refused_naming_the_difference() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    ok(&eval(&p("a"), &["--limit", "4"]));
    ok(&eval(&p("fewer"), &["--limit", "3"]));
    ok(&eval(&p("far"), &["--limit", "4", "--success-distance", "1.5"]));

    let err = refused(&compare(&p("a"), &p("fewer"), false));
    assert!(err.contains("the episode sets differ"), "{err}");
    assert!(err.contains("episodes only in A: 1 (\""), "{err}");
    assert!(err.contains("only in B: 0"), "{err}");

    let err = refused(&compare(&p("a"), &p("far"), false));
    assert!(err.contains("different protocols"), "{err}");
    assert!(err.contains("protocol.success_distance_m: 1.0 in A, 1.5 in B"), "{err}");

    let err = refused(&compare(&p("a"), &p("missing"), false));
    assert!(err.contains("is not a run directory"), "{err}");
}

#[test]
fn ablations_write_four_runs_and_a_report_and_resume_without_rerunning() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ablations");
    let mut args = vec!["eval", "ablations"];
    args.extend(SMALL);
    args.extend(["--limit", "3", "--out", out.to_str().unwrap()]);
    let report = ok(&rememnav(&args));
    let names = ["full", "no-semantic-grounding", "no-memory-correction", "no-target-verification"];
    let variants = report["variants"].as_array().unwrap();
    assert_eq!(variants.iter().map(|v| v["variant"].as_str().unwrap()).collect::<Vec<_>>(), names);
    assert_eq!(variants[0]["label"], "Full ReMemNav");
    assert!(variants[0]["vs_full"].is_null());
    for v in &variants[1..] {
        assert_eq!(v["vs_full"]["episodes"], 3, "{v}");
        assert!(v["sr_ci95"].is_array() && v["vs_full"]["diff"]["spl_ci95"].is_array(), "{v}");
    }
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("ablations.json")).unwrap())
            .unwrap();
    assert_eq!(file, report);
    let modules = |name: &str| {
        let text = std::fs::read_to_string(out.join(name).join("config.json")).unwrap();
        serde_json::from_str::<Value>(&text).unwrap()["agent"]["modules"].clone()
    };
    assert_eq!(modules("full")["target_verification"], true);
    assert_eq!(modules("no-target-verification")["target_verification"], false);
    assert_eq!(modules("no-memory-correction")["memory_correction"], false);
    assert_eq!(modules("no-semantic-grounding")["semantic_grounding"], false);
    let lines: Vec<String> = names
        .iter()
        .map(|n| std::fs::read_to_string(out.join(n).join("episodes.jsonl")).unwrap())
        .collect();
    assert!(lines.iter().all(|l| l.lines().count() == 3));

    // Again: every run resumes with nothing to do, and the report is the same.
    let again = ok(&rememnav(&args));
    assert_eq!(again, report);
    for (n, before) in names.iter().zip(&lines) {
        assert_eq!(&std::fs::read_to_string(out.join(n).join("episodes.jsonl")).unwrap(), before);
    }

    // A module switch among the options contradicts the variants.
    args.push("--no-verification");
    let err = refused(&rememnav(&args));
    assert!(err.contains("--no-verification contradicts eval ablations"), "{err}");
}
