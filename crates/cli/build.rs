//! Records the git revision the binary was built from, for run manifests (`config.json`).

#![allow(clippy::print_stdout, reason = "build scripts talk to cargo on stdout")]

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

fn main() {
    let revision = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".to_owned());
    // Tracked files changed since that revision (untracked files do not count).
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
        .map_or("unknown", |s| if s.is_empty() { "false" } else { "true" });
    println!("cargo:rustc-env=REMEMNAV_GIT_REVISION={revision}");
    println!("cargo:rustc-env=REMEMNAV_GIT_DIRTY={dirty}");
    // Rebuild when HEAD moves or the index changes.
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        println!("cargo:rerun-if-changed={dir}/index");
    }
}
