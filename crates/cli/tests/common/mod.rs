//! Helpers shared by the `eval` test binaries: reading a run directory's lines.

#![allow(dead_code, missing_docs, reason = "shared by test binaries, each uses a different part")]
#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

pub(crate) mod service;
pub(crate) mod stand_in;

use std::path::Path;

use serde_json::Value;

/// The lines of `dir/episodes.jsonl`, in file order.
pub(crate) fn lines(dir: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap();
    text.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// Lines sorted by episode order, without the wall-clock fields.
pub(crate) fn comparable(mut lines: Vec<Value>) -> Vec<Value> {
    for l in &mut lines {
        let o = l.as_object_mut().unwrap();
        for k in ["wall_s", "timings_s", "step_timings_ms"] {
            o.remove(k);
        }
    }
    lines.sort_by_key(|l| l["index"].as_u64().unwrap());
    lines
}
