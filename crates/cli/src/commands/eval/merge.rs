//! `rememnav eval merge DIR…`: the shards of one run (`--shard I/N`) combined into one run
//! directory whose `episodes.jsonl` and `summary.json` equal the unsharded run's.
//!
//! The shards' configurations must agree on everything but the shard itself, the episodes it
//! selected and the `run` section (concurrency, outputs); every shard `1..=N` must be there
//! exactly once. The merged `config.json` is the shards' with the shard removed and the selection
//! count of the whole run, so it also equals the unsharded run's.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde_json::Value;

use super::print_stdout;
use crate::cli::EvalMergeArgs;
use crate::eval::Shard;
use crate::eval::lock::{LOCK_FILE, RunLock, lock_run_dirs};
use crate::eval::manifest::{RunManifest, Scope};
use crate::eval::results::{Durability, EpisodeLine, read_lines, sort_lines, summarize};
use crate::eval::{CONFIG_FILE, EPISODES_FILE, SUMMARY_FILE, write_json};

/// A shard's run directory, read.
struct ShardDir {
    shard: Shard,
    selected: usize,
    manifest: RunManifest,
    lines: Vec<EpisodeLine>,
}

fn read_shard(dir: &Path) -> anyhow::Result<ShardDir> {
    let path = dir.join(CONFIG_FILE);
    if !path.is_file() {
        bail!("{} is not a run directory: it has no {CONFIG_FILE}", dir.display());
    }
    let manifest = RunManifest::read(&path)?;
    let Some(shard) = manifest.episodes.shard else {
        bail!("{} is not a shard: its run had no --shard ({})", dir.display(), path.display());
    };
    let selected = manifest.episodes.selected;
    // The latest line of each episode counts, as when a run is resumed.
    let mut latest: BTreeMap<String, EpisodeLine> = BTreeMap::new();
    for line in read_lines(&dir.join(EPISODES_FILE))? {
        latest.insert(line.episode_id.clone(), line);
    }
    Ok(ShardDir { shard, selected, manifest, lines: latest.into_values().collect() })
}

/// Creates and locks the merged run directory `out`, which must be empty and none of the shards
/// (`shards`: their canonical paths). Locked before the emptiness check, so that two merges into
/// one directory cannot both find it empty.
fn lock_empty_out(out: &Path, shards: &BTreeSet<PathBuf>) -> anyhow::Result<RunLock> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    if std::fs::canonicalize(out).is_ok_and(|c| shards.contains(&c)) {
        bail!("the merged run directory {} is one of the shards", out.display());
    }
    let lock = RunLock::acquire(out, "eval merge")?;
    let mut entries =
        std::fs::read_dir(out).with_context(|| format!("reading {}", out.display()))?;
    if entries.any(|e| e.map_or(true, |e| e.file_name() != LOCK_FILE)) {
        bail!("the merged run directory {} exists and is not empty", out.display());
    }
    Ok(lock)
}

pub(super) fn run(args: &EvalMergeArgs) -> anyhow::Result<()> {
    let (mut locks, locked) = lock_run_dirs(&args.dirs, "eval merge")?;
    let shards: Vec<ShardDir> =
        args.dirs.iter().map(|d| read_shard(d)).collect::<anyhow::Result<_>>()?;
    let first = &shards[0];
    let count = first.shard.count;
    let reference = first.manifest.clone();
    let mut seen: BTreeMap<usize, &Path> = BTreeMap::new();
    for (s, dir) in shards.iter().zip(&args.dirs) {
        if s.shard.count != count {
            bail!(
                "{} is shard {}/{} but {} is shard {}/{}: they are not shards of one run",
                dir.display(),
                s.shard.index,
                s.shard.count,
                args.dirs[0].display(),
                first.shard.index,
                count
            );
        }
        let differing = reference.differences(&s.manifest, Scope::Shards);
        if !differing.is_empty() {
            bail!(
                "{} was run with another configuration than {} (differing keys: {})",
                dir.display(),
                args.dirs[0].display(),
                differing.join(", ")
            );
        }
        if let Some(other) = seen.insert(s.shard.index, dir) {
            bail!(
                "shard {}/{count} is given twice: {} and {}",
                s.shard.index,
                other.display(),
                dir.display()
            );
        }
    }
    let missing: Vec<String> =
        (1..=count).filter(|i| !seen.contains_key(i)).map(|i| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        bail!("shards {} are missing; merge needs every shard of the run", missing.join(", "));
    }
    let selected: usize = shards.iter().map(|s| s.selected).sum();
    let mut lines: Vec<EpisodeLine> = shards.into_iter().flat_map(|s| s.lines).collect();
    sort_lines(&mut lines);
    for pair in lines.windows(2) {
        if pair[0].episode_id == pair[1].episode_id {
            bail!("episode {:?} is in more than one shard", pair[0].episode_id);
        }
    }

    let out = &args.out;
    locks.push(lock_empty_out(out, &locked)?);
    let mut config = reference;
    config.episodes.shard = None;
    config.episodes.selected = selected;
    write_json(&out.join(CONFIG_FILE), &config, Durability::Flushed)?;
    let mut text = String::new();
    for line in &lines {
        text.push_str(&serde_json::to_string(line)?);
        text.push('\n');
    }
    rememnav_sim::format::write_atomically(&out.join(EPISODES_FILE), text.as_bytes())?;
    let mut summary = summarize(&lines, selected);
    summary.protocol = Some(config.to_string());
    for dir in &args.dirs {
        let shard_summary = std::fs::read_to_string(dir.join(SUMMARY_FILE))
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok());
        let models = shard_summary
            .as_ref()
            .and_then(|s| s.get("served_models"))
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default();
        for m in models.iter().filter_map(Value::as_str) {
            if !summary.served_models.iter().any(|x| x == m) {
                summary.served_models.push(m.to_owned());
            }
        }
    }
    write_json(&out.join(SUMMARY_FILE), &summary, Durability::Flushed)?;
    if args.json {
        print_stdout(&format!("{}\n", serde_json::to_string_pretty(&summary)?))?;
    } else {
        print_stdout(&summary.table())?;
    }
    if !summary.complete {
        bail!(
            "merged {} of {selected} episodes: some shards did not finish (resume them, then \
             merge again into a new directory)",
            summary.episodes
        );
    }
    tracing::info!("merged {count} shards into {}", out.display());
    Ok(())
}
