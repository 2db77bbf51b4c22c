//! `rememnav eval`: the agent on an episode set, with resumable per-episode results, a summary
//! and maps in a run directory; `eval merge`, `eval compare` and `eval ablations` on top.

mod ablations;
mod budget;
mod compare;
pub(crate) mod fuzzing;
mod hook;
mod lock;
mod maps;
mod merge;
mod prices;
mod progress;
mod results;
mod runner;
mod settings;
mod source;
mod stats;

pub(crate) use settings::{BackendSettings, FileConfig, load_backend_file};

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::Ordering;

use anyhow::{Context, bail};
use rememnav_agent::{Agent, Reasoner, Tagger};

use crate::cli::EvalArgs;
use results::{Durability, EpisodeLine, LineWriter, read_lines, resume_lines, summarize, table};
use settings::{EvalSettings, differing_keys};

/// The run directory's files.
pub(super) const CONFIG_FILE: &str = "config.json";
pub(super) const EPISODES_FILE: &str = "episodes.jsonl";
pub(super) const SUMMARY_FILE: &str = "summary.json";
const ANSWERS_FILE: &str = "answers.jsonl";

/// Episodes in a row failing on a backend server before the run stops.
const MAX_BACKEND_FAILURES_IN_A_ROW: usize = 5;

/// `runs/eval-<UTC time>`, made unique with a suffix if it exists.
fn fresh_run_dir() -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let stamp = format!(
        "eval-{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    );
    let base = Path::new("runs").join(&stamp);
    let mut dir = base.clone();
    let mut n = 2;
    while dir.exists() {
        dir = Path::new("runs").join(format!("{stamp}-{n}"));
        n += 1;
    }
    dir
}

/// Writes `value` as pretty JSON to `path` by atomic rename: a reader (or a crash) sees the old
/// file or the new one, never a mix. With [`Durability::Synced`] the directory is synced too, so
/// that the rename itself survives a power loss.
fn write_json(
    path: &Path,
    value: &impl serde::Serialize,
    durability: Durability,
) -> anyhow::Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value)?;
    bytes.push(b'\n');
    rememnav_sim::format::write_atomically(path, &bytes)?;
    if durability == Durability::Synced {
        sync_parent(path)?;
    }
    Ok(())
}

/// Syncs the directory holding `path` (its entries: a rename or a new file).
fn sync_parent(path: &Path) -> anyhow::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    // Directories open read-only and sync on Unix; elsewhere renames are made durable by the
    // file system itself and opening a directory fails, which is not an error here.
    #[cfg(unix)]
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .with_context(|| format!("syncing the directory {}", dir.display()))?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// The model ids an HTTP reasoner's server reported (its info's `served_models`).
fn served_models(info: &rememnav_agent::BackendInfo) -> Vec<String> {
    info.settings
        .get("served_models")
        .and_then(serde_json::Value::as_array)
        .map(|a| a.iter().filter_map(|v| v.as_str().map(str::to_owned)).collect())
        .unwrap_or_default()
}

/// The episode set of the selection (before any shard): its name, a content hash and its count.
fn episode_set(
    settings: &EvalSettings,
    selection: &source::Selection,
) -> anyhow::Result<serde_json::Value> {
    let name = match &settings.source {
        settings::EpisodeSource::Builtin => "builtin".to_owned(),
        settings::EpisodeSource::File { path, .. } => path
            .file_name()
            .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned()),
    };
    let mut text = String::new();
    for e in &selection.episodes {
        text.push_str(&serde_json::to_string(&e.episode)?);
        text.push('\n');
    }
    Ok(serde_json::json!({
        "name": name,
        "hash": rememnav_agent::openai::prompts::text_hash(&text),
        "count": selection.episodes.len(),
    }))
}

/// Takes the run directory's lock, then writes `config.json` for a fresh run or checks that a
/// resumed run's matches; returns the lock (held for the run) and whether the run resumes.
fn prepare_run_dir(
    out: &Path,
    config: &serde_json::Value,
    durability: Durability,
) -> anyhow::Result<(lock::RunLock, bool)> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the run directory {}", out.display()))?;
    let held = lock::RunLock::acquire(out, "eval")?;
    let config_path = out.join(CONFIG_FILE);
    if config_path.exists() {
        let text = std::fs::read_to_string(&config_path)
            .with_context(|| format!("reading {}", config_path.display()))?;
        let old: serde_json::Value = serde_json::from_str(&text)
            .with_context(|| format!("{} is not JSON", config_path.display()))?;
        let differing = differing_keys(&old, config);
        if !differing.is_empty() {
            bail!(
                "the run directory holds a run with a different configuration (differing keys: \
                 {}); use another --out or the same options as that run: {}",
                differing.join(", "),
                config_path.display()
            );
        }
        let (was, now) = (old.pointer("/versions/build"), config.pointer("/versions/build"));
        if was != now {
            tracing::warn!(
                "resuming a run started by another build ({} now, {} then): its episodes mix \
                 results of both",
                now.map_or_else(|| "?".to_owned(), ToString::to_string),
                was.map_or_else(|| "?".to_owned(), ToString::to_string)
            );
        }
        // Keep the old file, but record this invocation's run settings next to it.
        return Ok((held, true));
    }
    if out.join(EPISODES_FILE).exists() {
        bail!(
            "{} has episode results but no {CONFIG_FILE}; refusing to mix runs: {}",
            EPISODES_FILE,
            out.display()
        );
    }
    write_json(&config_path, config, durability)?;
    Ok((held, false))
}

pub(super) fn print_stdout(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes()).context("writing to stdout")?;
    out.flush().context("writing to stdout")?;
    Ok(())
}

/// `rememnav eval`: runs, writes the run directory and prints the summary on stdout.
pub(crate) fn run(args: &EvalArgs, quiet: bool) -> anyhow::Result<()> {
    run_and_print(args, quiet, true)
}

/// The evaluation for a library caller (the Python wheel): the run directory is written as by
/// `rememnav eval`, nothing is printed on stdout, and progress goes to stderr unless `quiet`.
pub(crate) fn run_silently(args: &EvalArgs, quiet: bool) -> anyhow::Result<()> {
    run_and_print(args, quiet, false)
}

#[allow(clippy::too_many_lines, reason = "the run's steps in order; each is a call")]
fn run_and_print(args: &EvalArgs, quiet: bool, print: bool) -> anyhow::Result<()> {
    match &args.action {
        Some(crate::cli::EvalAction::Merge(merge_args)) => return merge::run(merge_args),
        Some(crate::cli::EvalAction::Compare(compare_args)) => return compare::run(compare_args),
        Some(crate::cli::EvalAction::Ablations(ablations_args)) => {
            return ablations::run(ablations_args, quiet);
        }
        None => {}
    }
    let settings = EvalSettings::resolve(args, quiet)?;
    let gate = budget::gate(&settings)?;
    let (reasoner, tagger) = budget::build_backends(
        &settings.backends,
        settings.agent.modules.semantic_grounding,
        gate.as_ref(),
    )?;
    // Replay: every query is answered from the recording; the backends above answer only what
    // is missing, with `--replay-missing live`.
    let mut replay: Option<Arc<rememnav_agent::replay::Replay>> = None;
    let (reasoner, tagger) = match &settings.replay {
        None => (reasoner, tagger),
        Some((dir, missing)) => {
            let entries = rememnav_agent::replay::AnswerLog::read(&dir.join(ANSWERS_FILE))
                .map_err(|e| anyhow::anyhow!("--replay: {e}"))?;
            let recorded: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(dir.join(CONFIG_FILE)).with_context(|| {
                    format!("--replay: reading {}", dir.join(CONFIG_FILE).display())
                })?,
            )
            .with_context(|| {
                format!("--replay: {} is not JSON", dir.join(CONFIG_FILE).display())
            })?;
            let info: rememnav_agent::BackendInfo =
                serde_json::from_value(recorded["reasoner"]["info"].clone()).with_context(
                    || format!("--replay: reasoner.info in {}", dir.join(CONFIG_FILE).display()),
                )?;
            tracing::info!("replaying {} recorded exchanges from {}", entries.len(), dir.display());
            let policy = match missing {
                crate::cli::ReplayMissingChoice::Fail => {
                    rememnav_agent::replay::MissingPolicy::Fail
                }
                crate::cli::ReplayMissingChoice::Live => {
                    rememnav_agent::replay::MissingPolicy::Live
                }
            };
            let r = Arc::new(rememnav_agent::replay::Replay::new(
                entries,
                info,
                policy,
                Some(reasoner),
                tagger.clone(),
            ));
            replay = Some(Arc::clone(&r));
            let t: Option<Arc<dyn Tagger>> = tagger.map(|_| Arc::clone(&r) as Arc<dyn Tagger>);
            (r as Arc<dyn Reasoner>, t)
        }
    };
    // Every worker makes its own agent; one here checks the configuration before any work.
    Agent::new(settings.agent, Arc::clone(&reasoner), tagger.clone())?;

    let mut selection = source::select(&settings)?;
    let episode_set = episode_set(&settings, &selection)?;
    if let Some(shard) = settings.shard {
        selection.episodes.retain(|e| shard.keeps(e.index));
        if selection.episodes.is_empty() {
            bail!(
                "shard {}/{} of this selection is empty (it has fewer episodes than shards)",
                shard.index,
                shard.count
            );
        }
    }
    let total = selection.episodes.len();
    if let Some(from) = &args.estimate_from {
        let text =
            prices::estimate(&read_lines(&from.join(EPISODES_FILE))?, from, &settings, total)?;
        return print_stdout(&text);
    }
    let tagger_info = tagger.as_ref().map(|t| t.info());
    let config = settings.resolved(total, &episode_set, &reasoner.info(), tagger_info.as_ref());
    let out = settings.out.clone().unwrap_or_else(fresh_run_dir);
    let durability = settings.durability;
    let (_lock, resumed) = prepare_run_dir(&out, &config, durability)?;

    // Record: every exchange, appended to answers.jsonl as it happens.
    let (reasoner, tagger) = if settings.record_answers {
        let path = out.join(ANSWERS_FILE);
        let log = Arc::new(
            rememnav_agent::replay::AnswerLog::open(&path)
                .with_context(|| format!("opening {}", path.display()))?,
        );
        let r = rememnav_agent::replay::Recorder::reasoner(reasoner, Arc::clone(&log));
        let t = tagger.map(|t| {
            Arc::new(rememnav_agent::replay::Recorder::tagger(t, Arc::clone(&log)))
                as Arc<dyn Tagger>
        });
        (Arc::new(r) as Arc<dyn Reasoner>, t)
    } else {
        (reasoner, tagger)
    };
    let lines_path = out.join(EPISODES_FILE);
    let selected: BTreeSet<&str> =
        selection.episodes.iter().map(|e| e.episode.episode_id.as_str()).collect();
    // The latest line of each episode counts. An episode whose latest line is an error (a
    // server that was down, a bug, a budget that ran out) has no result yet: it runs again.
    let mut latest: BTreeMap<String, EpisodeLine> = BTreeMap::new();
    for line in resume_lines(&lines_path)? {
        if !selected.contains(line.episode_id.as_str()) {
            bail!(
                "{} has episode {:?}, which this run does not select: {}",
                EPISODES_FILE,
                line.episode_id,
                lines_path.display()
            );
        }
        latest.insert(line.episode_id.clone(), line);
    }
    let retried = latest.values().filter(|l| l.error.is_some()).count();
    let mut lines: Vec<EpisodeLine> = latest.into_values().filter(|l| l.error.is_none()).collect();
    let done: BTreeSet<String> = lines.iter().map(|l| l.episode_id.clone()).collect();
    if retried > 0 {
        tracing::info!("{retried} episodes that ended in an error run again");
    }
    let todo: Vec<&source::EvalEpisode> =
        selection.episodes.iter().filter(|e| !done.contains(&e.episode.episode_id)).collect();

    let maps_dir = settings.maps_on(total).then(|| out.join("maps"));
    if let Some(dir) = &maps_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let recordings_dir = settings.record_on(total).then(|| out.join("recordings"));
    if resumed {
        tracing::info!(
            "resuming {}: {} of {total} episodes done, {} to run",
            out.display(),
            lines.len(),
            todo.len()
        );
    } else {
        tracing::info!("run directory: {}", out.display());
    }

    let stop = progress::interrupt_flag();
    let successes = lines.iter().filter(|l| l.success).count();
    let mut progress = progress::Progress::new(total, lines.len(), successes, !settings.quiet);
    let shared = runner::Shared {
        agent: settings.agent,
        sim: settings.sim.clone(),
        seed: settings.seed,
        reasoner,
        tagger,
        scenes: &selection.scenes,
        maps_dir,
        recordings_dir,
        run_config: &config,
        stop: &stop,
        price: settings.price,
        gate: gate.clone(),
    };
    let mut writer = LineWriter::open(&lines_path, durability)?;
    let mut write_error = None;
    let mut backend_failures = 0usize;
    let mut gave_up: Option<String> = None;

    if !todo.is_empty() {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::scope(|scope| {
            let (shared, todo) = (&shared, &todo);
            scope.spawn(move || runner::run_workers(shared, todo, settings.concurrency, &tx));
            for line in rx {
                if let Some(err) = &line.error {
                    tracing::warn!("{}: {err}", line.episode_id);
                }
                // A server that is down fails every episode: stop after a few in a row instead
                // of burning through the episode set.
                if line.error_kind.is_some_and(results::ErrorKind::is_backend) {
                    backend_failures += 1;
                    if backend_failures >= MAX_BACKEND_FAILURES_IN_A_ROW && gave_up.is_none() {
                        stop.store(true, Ordering::SeqCst);
                        gave_up.clone_from(&line.error);
                    }
                } else {
                    backend_failures = 0;
                }
                if let Err(e) = writer.append(&line) {
                    stop.store(true, Ordering::SeqCst);
                    write_error.get_or_insert(e);
                    continue;
                }
                // An episode the budget cut short has not finished: it is kept for the
                // summary's count, not scored, and runs again on resume.
                if line.stop_reason != results::StopReason::Budget {
                    progress.advance(line.success);
                }
                lines.push(line);
            }
        });
        progress.finish();
    }
    if let Some(e) = write_error {
        return Err(e);
    }

    if let Some(replay) = &replay {
        let missing = replay.missing();
        if !missing.is_empty() {
            tracing::warn!(
                "{} queries were not in the recording (first: {}); the code, prompts or options \
                 differ from the recorded run's",
                missing.len(),
                missing[0]
            );
        }
    }
    let mut summary = summarize(&lines, total);
    summary.protocol = Some(settings::protocol_stamp(&config));
    summary.served_models = served_models(&shared.reasoner.info());
    write_json(&out.join(SUMMARY_FILE), &summary, durability)?;
    if print {
        if settings.json {
            print_stdout(&format!("{}\n", serde_json::to_string_pretty(&summary)?))?;
        } else {
            print_stdout(&table(&summary))?;
        }
    }
    if let Some(err) = gave_up {
        bail!(
            "stopped after {MAX_BACKEND_FAILURES_IN_A_ROW} episodes in a row failed on a model \
             server (last: {err}); results so far are in {}; fix the server and resume with the \
             same options and --out {} (failed episodes run again)",
            out.display(),
            out.display()
        );
    }
    if let Some(gate) = gate.as_ref().filter(|g| g.exhausted() || g.refusals() > 0)
        && !summary.complete
    {
        bail!(
            "stopped at the request budget: {} model-server requests sent, ${:.4} estimated \
             (--max-requests {}, --max-usd {}) after {} of {total} episodes, {} more cut short \
             (not scored); resume with the same options, a larger budget and --out {}",
            gate.requests(),
            gate.spent_usd(),
            settings.max_requests.map_or_else(|| "-".to_owned(), |n| n.to_string()),
            settings.max_usd.map_or_else(|| "-".to_owned(), |x| x.to_string()),
            summary.episodes,
            summary.budget_cut,
            out.display()
        );
    }
    if !summary.complete {
        bail!(
            "interrupted after {} of {total} episodes (results so far are in {}); resume with \
             the same options and --out {}",
            summary.episodes,
            out.display(),
            out.display()
        );
    }
    tracing::info!("wrote {}", out.join(SUMMARY_FILE).display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_files_are_replaced_whole_keeping_their_mode_and_leaving_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(SUMMARY_FILE);
        write_json(&path, &serde_json::json!({"episodes": 1}), Durability::Synced).unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        }
        write_json(&path, &serde_json::json!({"episodes": 2}), Durability::Flushed).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "{\n  \"episodes\": 2\n}\n");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o640);
        }
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, [SUMMARY_FILE]);
        // A directory that does not exist: an error naming the file, nothing written.
        let missing = dir.path().join("gone").join(CONFIG_FILE);
        let err = format!("{:#}", write_json(&missing, &1, Durability::Flushed).unwrap_err());
        assert!(err.contains("gone/config.json"), "{err}");
    }
}
