//! Running targets: [`fuzz`] (many generated cases), [`replay`] (kept inputs), [`run_one`].

use std::cell::{Cell, RefCell};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::Once;
use std::time::{Duration, Instant};

use rememnav_geometry::fnv1a;

use crate::{Mutator, Target};

/// One failing input.
#[derive(Debug, Clone)]
pub struct Failure {
    /// The input.
    pub input: Vec<u8>,
    /// The broken property, or `panic: <message> at <location>`.
    pub message: String,
}

/// What a run of one target did.
#[derive(Debug, Clone)]
pub struct Report {
    /// The target's name.
    pub target: &'static str,
    /// Cases run.
    pub cases: u64,
    /// Failing cases (at most the first 16 are kept).
    pub failures: u64,
    /// The first failures.
    pub first_failures: Vec<Failure>,
    /// Wall time.
    pub elapsed: Duration,
    /// Whether the time limit ended the run before its case count.
    pub timed_out: bool,
}

thread_local! {
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
    static CAPTURING: Cell<bool> = const { Cell::new(false) };
}

/// Installs, once, a panic hook that records the message for [`run_one`] instead of printing it
/// while a target runs on this thread (a fuzz run panics on purpose, often); every other panic
/// goes to the hook that was there before.
fn quiet_panics() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !CAPTURING.with(Cell::get) {
                previous(info);
                return;
            }
            let message = info
                .payload()
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| info.payload().downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(no message)".into());
            let location = info
                .location()
                .map(|l| format!(" at {}:{}", l.file(), l.line()))
                .unwrap_or_default();
            LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("panic: {message}{location}")));
        }));
    });
}

/// Runs `target` on `data`.
///
/// # Errors
/// The broken property, or `panic: <message> at <location>` when the target panicked.
pub fn run_one(target: &Target, data: &[u8]) -> Result<(), String> {
    quiet_panics();
    CAPTURING.with(|c| c.set(true));
    let outcome = catch_unwind(AssertUnwindSafe(|| (target.run)(data)));
    CAPTURING.with(|c| c.set(false));
    match outcome {
        Ok(result) => result,
        Err(_) => Err(LAST_PANIC
            .with(|p| p.borrow_mut().take())
            .unwrap_or_else(|| "panic: (no message)".into())),
    }
}

/// Runs up to `cases` generated inputs through `target` (seeded by `seed`), stopping early after
/// `max_time`. Failing inputs are written under `crash_dir/<target>/` when it is given.
pub fn fuzz(
    target: &'static Target,
    cases: u64,
    seed: u64,
    max_time: Duration,
    crash_dir: Option<&Path>,
) -> Report {
    let seeds = (target.seeds)();
    let mut mutator = Mutator::new(seed ^ fnv1a(target.name.as_bytes()));
    let start = Instant::now();
    let mut report = Report {
        target: target.name,
        cases: 0,
        failures: 0,
        first_failures: Vec::new(),
        elapsed: Duration::ZERO,
        timed_out: false,
    };
    // Every seed runs once first, as it is.
    let mut pending = seeds.clone().into_iter();
    while report.cases < cases {
        if report.cases.is_multiple_of(64) && start.elapsed() > max_time {
            report.timed_out = true;
            break;
        }
        let input = pending.next().unwrap_or_else(|| mutator.input(&seeds, target.max_len));
        report.cases += 1;
        if let Err(message) = run_one(target, &input) {
            report.failures += 1;
            if let Some(dir) = crash_dir {
                // Best effort: a crash directory that cannot be written must not stop the run.
                let _ = save(dir, target.name, &input);
            }
            if report.first_failures.len() < 16 {
                report.first_failures.push(Failure { input, message });
            }
        }
    }
    report.elapsed = start.elapsed();
    report
}

/// Runs every file under `dir` (the kept inputs of one target) through `target`; returns the
/// files that fail, with their messages. A missing directory has no inputs.
///
/// # Errors
/// When `dir` exists but cannot be read.
pub fn replay(target: &Target, dir: &Path) -> std::io::Result<Vec<(PathBuf, String)>> {
    let mut failures = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(failures),
        Err(e) => return Err(e),
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for path in paths.into_iter().filter(|p| p.is_file()) {
        let data = std::fs::read(&path)?;
        if let Err(message) = run_one(target, &data) {
            failures.push((path, message));
        }
    }
    Ok(failures)
}

fn save(dir: &Path, target: &str, input: &[u8]) -> std::io::Result<PathBuf> {
    let dir = dir.join(target);
    std::fs::create_dir_all(&dir)?;
    let path = dir.join(format!("{:016x}.bin", fnv1a(input)));
    std::fs::write(&path, input)?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fails_on_a_bang(data: &[u8]) -> Result<(), String> {
        if data.contains(&b'!') {
            return Err("a bang".into());
        }
        assert!(!data.contains(&b'?'), "a question");
        Ok(())
    }

    static PICKY: Target = Target {
        name: "picky",
        about: "test target",
        run: fails_on_a_bang,
        seeds: || vec![b"abc".to_vec()],
        max_len: 32,
        test_cases: 10,
    };

    #[test]
    fn panics_and_errors_are_failures_with_messages() {
        assert_eq!(run_one(&PICKY, b"abc"), Ok(()));
        assert_eq!(run_one(&PICKY, b"a!"), Err("a bang".into()));
        let panic = run_one(&PICKY, b"a?").unwrap_err();
        assert!(panic.starts_with("panic: a question at "), "{panic}");
        let report = fuzz(&PICKY, 20_000, 1, Duration::from_mins(1), None);
        assert_eq!(report.cases, 20_000);
        assert!(report.failures > 0 && !report.first_failures.is_empty());
    }
}
