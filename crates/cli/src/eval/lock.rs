//! One evaluation per run directory: [`RunLock`], an operating-system lock on `eval.lock` in the
//! directory, holding the holder's process id.
//!
//! The lock belongs to the open file, so the operating system releases it when the holder exits
//! in any way (a crash or `kill -9` included): a lock left by a dead process is simply free, and
//! the next run takes it over. A holder that ends normally empties the file; the file itself
//! stays (removing it would race with a run that has just opened it).

use std::collections::BTreeSet;
use std::fs::{File, TryLockError};
use std::io::{Read as _, Seek as _, Write as _};
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};

/// The lock file in a run directory.
pub(crate) const LOCK_FILE: &str = "eval.lock";

/// The most bytes of a lock file read for the holder's pid.
const MAX_LOCK_FILE_BYTES: u64 = 64;

/// The held lock of a run directory; released (and the file emptied) when dropped.
#[derive(Debug)]
pub(crate) struct RunLock {
    /// Holds the lock while open.
    file: File,
}

/// The pid a lock file names, if it holds one.
fn holder(file: &mut File) -> Option<u32> {
    let mut text = String::new();
    file.rewind().ok()?;
    file.take(MAX_LOCK_FILE_BYTES).read_to_string(&mut text).ok()?;
    text.trim().parse().ok()
}

impl RunLock {
    /// Takes the lock of the run directory `dir` (which exists), for `what` (`eval`, `eval merge`
    /// in messages).
    ///
    /// # Errors
    /// When another process holds it (naming that process's pid), or the lock file cannot be
    /// opened, locked or written.
    pub(crate) fn acquire(dir: &Path, what: &str) -> anyhow::Result<Self> {
        let path = dir.join(LOCK_FILE);
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .with_context(|| format!("opening the lock file {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let pid = holder(&mut file).map_or_else(|| "unknown".to_owned(), |p| p.to_string());
                bail!(
                    "another rememnav process (pid {pid}) is using the run directory {}; wait \
                     for it to finish or give {what} another --out (lock file {})",
                    dir.display(),
                    path.display()
                );
            }
            Err(TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("locking {}", path.display()));
            }
        }
        // A holder that ends normally empties the file; a pid left in it ended without.
        if let Some(old) = holder(&mut file) {
            tracing::info!(
                "taking over {} from pid {old}, which ended without releasing it",
                path.display()
            );
        }
        let pid = format!("{}\n", std::process::id());
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(pid.as_bytes()))
            .and_then(|()| file.flush())
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(Self { file })
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Best effort: a pid left behind only makes the next run say it takes the lock over.
        let _ = self.file.set_len(0);
    }
}

/// Locks each run directory of `dirs` once (one given twice is locked once), so that a run still
/// being evaluated, whose lines are not final, is refused; `what` names the command in messages.
/// Returns the locks and the directories' canonical paths.
///
/// # Errors
/// A directory without `config.json`, one that cannot be resolved, or one locked by a live
/// process.
pub(crate) fn lock_run_dirs<P: AsRef<Path>>(
    dirs: &[P],
    what: &str,
) -> anyhow::Result<(Vec<RunLock>, BTreeSet<PathBuf>)> {
    let mut locks = Vec::with_capacity(dirs.len() + 1);
    let mut locked = BTreeSet::new();
    for dir in dirs {
        let dir = dir.as_ref();
        if !dir.join(super::CONFIG_FILE).is_file() {
            bail!("{} is not a run directory: it has no {}", dir.display(), super::CONFIG_FILE);
        }
        let canonical =
            std::fs::canonicalize(dir).with_context(|| format!("reading {}", dir.display()))?;
        if locked.insert(canonical) {
            locks.push(RunLock::acquire(dir, what)?);
        }
    }
    Ok((locks, locked))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_lock_is_refused_naming_the_pid_and_a_released_one_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(LOCK_FILE);
        let first = RunLock::acquire(dir.path(), "eval").unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, format!("{}\n", std::process::id()));
        // A second open file description conflicts with the first, even in one process.
        let err = RunLock::acquire(dir.path(), "eval").unwrap_err().to_string();
        assert!(err.contains(&format!("pid {}", std::process::id())), "{err}");
        assert!(err.contains("eval.lock") && err.contains("--out"), "{err}");
        drop(first);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "", "released, the file is emptied");
        // A stale pid in a released lock file is taken over.
        std::fs::write(dir.path().join(LOCK_FILE), "4194304999\n").unwrap();
        let _again = RunLock::acquire(dir.path(), "eval").unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.trim(), std::process::id().to_string());
    }
}
