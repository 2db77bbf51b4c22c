//! Helpers shared by the end-to-end suites (and, through `#[path]`, by `crates/cli`'s `serve`
//! bench): the program under test, reading a run directory's lines, driving the service
//! (`service`) and a stand-in model server (`stand_in`).

#![allow(dead_code, missing_docs, reason = "shared by test binaries, each uses a different part")]
#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

pub(crate) mod service;
pub(crate) mod stand_in;

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Command;

use serde_json::Value;

/// The path of the `rememnav` program under test. In these suites it is `rememnav-e2e`, the
/// shipped `main.rs` built by this package under another file name (tests/Cargo.toml), since
/// Cargo gives tests the path of their own package's binaries only; in `crates/cli`'s `serve`
/// bench, which compiles this module too, it is that package's `rememnav`. Exactly one of the
/// two is set in either place, so the other is looked up with `option_env!`.
pub(crate) const REMEMNAV: &str =
    match (option_env!("CARGO_BIN_EXE_rememnav-e2e"), option_env!("CARGO_BIN_EXE_rememnav")) {
        (Some(path), _) | (None, Some(path)) => path,
        (None, None) => panic!("built outside a package with a rememnav binary"),
    };

/// The scheduler variables `--shard auto` reads: removed from the runs of tests that use it, so
/// that the environment the tests run in cannot choose the shard.
pub(crate) const SHARD_VARS: [&str; 7] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "JOB_COMPLETION_INDEX",
    "REMEMNAV_SHARD_COUNT",
];

/// A command that runs the `rememnav` program under test, as `rememnav`: clap names the program
/// `rememnav` in `--version`, but its `Usage:` lines take the name from `argv[0]`, which would
/// otherwise be `rememnav-e2e` here.
pub(crate) fn rememnav() -> Command {
    let mut command = Command::new(REMEMNAV);
    command.arg0("rememnav");
    command
}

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

/// utime + stime of process `pid`, in clock ticks; `None` once it is gone (or a zombie).
pub(crate) fn cpu_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesised command name: the state is the 3rd, utime and stime the
    // 14th and 15th.
    let after = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = after.split_whitespace().collect();
    if fields.first() == Some(&"Z") {
        return None;
    }
    Some(fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?)
}
