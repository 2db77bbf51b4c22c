//! Every kept crash (`regressions/<target>/`) still passes, and every target survives a small
//! count of generated cases (the count is the target's `test_cases`, scaled by
//! `REMEMNAV_FUZZ_SCALE`, a fraction, when set).

use std::path::Path;
use std::time::Duration;

#[test]
fn kept_crashes_stay_fixed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("regressions");
    let mut failures = Vec::new();
    for target in rememnav_fuzz::all() {
        for (path, message) in
            rememnav_fuzz::replay(target, &root.join(target.name)).expect("readable regressions")
        {
            failures.push(format!("{}: {message}", path.display()));
        }
    }
    // A directory under regressions/ must name a target, or its inputs would never run.
    for entry in std::fs::read_dir(&root).expect("regressions/ exists") {
        let name = entry.expect("entry").file_name().to_string_lossy().into_owned();
        if !name.starts_with('.')
            && !std::path::Path::new(&name)
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("md"))
        {
            assert!(rememnav_fuzz::find(&name).is_some(), "regressions/{name} names no target");
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn every_target_survives_a_short_run() {
    let scale: f64 =
        std::env::var("REMEMNAV_FUZZ_SCALE").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let mut failed = Vec::new();
    for target in rememnav_fuzz::all() {
        let cases = ((target.test_cases as f64 * scale).ceil() as u64).max(1);
        let report = rememnav_fuzz::fuzz(target, cases, 0x7e57, Duration::from_mins(2), None);
        for failure in &report.first_failures {
            failed.push(format!(
                "{}: {} (input {:?})",
                target.name,
                failure.message,
                String::from_utf8_lossy(&failure.input[..failure.input.len().min(300)])
            ));
        }
    }
    assert!(failed.is_empty(), "{failed:#?}");
}

#[test]
fn names_are_unique_and_every_target_has_seeds() {
    let all = rememnav_fuzz::all();
    let mut names: Vec<&str> = all.iter().map(|t| t.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), all.len());
    for t in all {
        assert!(!(t.seeds)().is_empty(), "{} has no seeds", t.name);
    }
}
