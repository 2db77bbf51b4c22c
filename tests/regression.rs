//! The behaviour-pinning regression suite: per-episode outcomes (success, steps, stop reason,
//! SPL to 1e-6) of 30 built-in episodes with the oracle backends, for the full agent and each
//! of the paper's ablations, checked against `tests/data/regression.json`.
//!
//! A change that alters any outcome fails here, naming each episode that changed. If the change
//! is meant, re-pin deliberately and say why in the commit:
//!
//! ```text
//! REMEMNAV_REPIN=1 cargo test -p rememnav-tests --test regression
//! ```

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

mod common;

/// The fixed selection and protocol: every 34th built-in episode (positions 0, 34, …, 986 of the
/// 1,000: 30 episodes over the 20 houses), 160×120 views, the paper's 40 steps, seed 0, the
/// default oracle noise.
const PROTOCOL: [&str; 8] =
    ["--shard", "1/34", "--resolution", "160x120", "--seed", "0", "--oracle-noise", "default"];

/// The paper's Table 4 rows and their flags.
const VARIANTS: [(&str, &[&str]); 4] = [
    ("full", &[]),
    ("no-semantic-grounding", &["--no-grounding"]),
    ("no-memory-correction", &["--no-memory"]),
    ("no-target-verification", &["--no-verification"]),
];

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Outcome {
    episode_id: String,
    success: bool,
    steps: u64,
    stop_reason: String,
    spl: f64,
}

#[derive(Debug, Serialize, Deserialize)]
struct Pinned {
    /// How to re-pin, for whoever opens the file.
    note: String,
    /// The flags every variant ran with.
    protocol: Vec<String>,
    /// Per variant, the outcomes by episode id.
    variants: BTreeMap<String, Vec<Outcome>>,
}

fn pinned_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/regression.json")
}

fn run(out: &Path, flags: &[&str]) -> Vec<Outcome> {
    let output = common::rememnav()
        .arg("eval")
        .args(PROTOCOL)
        .args(["--no-record", "--no-maps", "--quiet", "--json"])
        .args(["--out", out.to_str().unwrap()])
        .args(flags)
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let mut outcomes: Vec<Outcome> = common::lines(out)
        .iter()
        .map(|l: &Value| Outcome {
            episode_id: l["episode_id"].as_str().unwrap().to_owned(),
            success: l["success"].as_bool().unwrap(),
            steps: l["steps"].as_u64().unwrap(),
            stop_reason: l["stop_reason"].as_str().unwrap().to_owned(),
            spl: l["spl"].as_f64().unwrap(),
        })
        .collect();
    outcomes.sort_by(|a, b| a.episode_id.cmp(&b.episode_id));
    outcomes
}

fn same(a: &Outcome, b: &Outcome) -> bool {
    a.episode_id == b.episode_id
        && a.success == b.success
        && a.steps == b.steps
        && a.stop_reason == b.stop_reason
        && (a.spl - b.spl).abs() <= 1e-6
}

fn show(o: &Outcome) -> String {
    format!("success {} steps {} {} SPL {:.6}", o.success, o.steps, o.stop_reason, o.spl)
}

fn rate(outcomes: &[Outcome]) -> String {
    let n = outcomes.len().max(1) as f64;
    let sr = outcomes.iter().filter(|o| o.success).count() as f64 / n;
    let spl = outcomes.iter().map(|o| o.spl).sum::<f64>() / n;
    format!("SR {sr:.3} SPL {spl:.3}")
}

#[test]
fn thirty_builtin_episodes_keep_their_outcomes_for_the_full_agent_and_each_ablation() {
    let dir = tempfile::tempdir().unwrap();
    let measured: BTreeMap<String, Vec<Outcome>> = VARIANTS
        .iter()
        .map(|(name, flags)| ((*name).to_owned(), run(&dir.path().join(name), flags)))
        .collect();
    for (name, outcomes) in &measured {
        assert_eq!(outcomes.len(), 30, "{name}: the selection is 30 episodes");
        println!("{name:<24} {}", rate(outcomes));
    }
    if std::env::var_os("REMEMNAV_REPIN").is_some() {
        let pinned = Pinned {
            note: "Written by REMEMNAV_REPIN=1 cargo test -p rememnav-tests --test regression; \
                   re-pin only for a change that is meant to alter behaviour, and say why in \
                   the commit."
                .into(),
            protocol: PROTOCOL.iter().map(|s| (*s).to_owned()).collect(),
            variants: measured,
        };
        let text = serde_json::to_string_pretty(&pinned).unwrap() + "\n";
        std::fs::write(pinned_path(), text).unwrap();
        return;
    }
    let text = std::fs::read_to_string(pinned_path()).unwrap();
    let pinned: Pinned = serde_json::from_str(&text).unwrap();
    assert_eq!(pinned.protocol, PROTOCOL, "the pinned protocol differs: re-pin deliberately");
    let mut changes = Vec::new();
    for (name, outcomes) in &measured {
        let Some(expected) = pinned.variants.get(name) else {
            changes.push(format!("{name}: not pinned"));
            continue;
        };
        if expected.len() != outcomes.len() {
            changes.push(format!("{name}: {} pinned, {} measured", expected.len(), outcomes.len()));
        }
        for (e, m) in expected.iter().zip(outcomes) {
            if !same(e, m) {
                changes.push(format!(
                    "{name} {}: pinned {} → now {}",
                    e.episode_id,
                    show(e),
                    show(m)
                ));
            }
        }
        if changes.iter().any(|c| c.starts_with(name.as_str())) {
            changes.push(format!("{name}: pinned {} → now {}", rate(expected), rate(outcomes)));
        }
    }
    assert!(
        changes.is_empty(),
        "{} outcome(s) changed (re-pin with REMEMNAV_REPIN=1 if meant, and say why in the \
         commit):\n{}",
        changes.len(),
        changes.join("\n")
    );
}
