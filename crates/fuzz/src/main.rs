//! `rememnav-fuzz [TARGET…] [--cases N] [--seed S] [--max-secs T] [--threads J] [--list]`: runs
//! fuzz targets (all by default) and prints cases, failures and time per target. Exits 1 when
//! any target failed. `scripts/fuzz` runs it in the `fuzz` profile.

#![allow(clippy::print_stdout)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Duration;

use rememnav_fuzz::{Report, Target, fuzz};

struct Options {
    targets: Vec<&'static Target>,
    cases: u64,
    seed: u64,
    max_secs: f64,
    threads: usize,
    crash_dir: PathBuf,
}

const USAGE: &str = "usage: rememnav-fuzz [TARGET…] [--cases N] [--seed S] [--max-secs T] [--threads J] [--crash-dir DIR] [--list]";

fn parse() -> Result<Option<Options>, String> {
    let mut options = Options {
        targets: Vec::new(),
        cases: 1_000_000,
        seed: 0x5eed,
        max_secs: 900.0,
        threads: std::thread::available_parallelism().map_or(1, usize::from),
        crash_dir: PathBuf::from("target/fuzz-crashes"),
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value =
            |flag: &str| args.next().ok_or_else(|| format!("{flag} needs a value\n{USAGE}"));
        match arg.as_str() {
            "--list" => {
                for t in rememnav_fuzz::all() {
                    println!("{:<24} {}", t.name, t.about);
                }
                return Ok(None);
            }
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(None);
            }
            "--cases" => options.cases = number(&value("--cases")?, "--cases")?,
            "--seed" => options.seed = number(&value("--seed")?, "--seed")?,
            "--threads" => {
                options.threads = number::<usize>(&value("--threads")?, "--threads")?.max(1);
            }
            "--max-secs" => {
                let v: f64 = number(&value("--max-secs")?, "--max-secs")?;
                if !(v.is_finite() && v > 0.0 && v < 1e7) {
                    return Err(format!(
                        "--max-secs expects a positive number of seconds, got {v}"
                    ));
                }
                options.max_secs = v;
            }
            "--crash-dir" => options.crash_dir = PathBuf::from(value("--crash-dir")?),
            name if !name.starts_with('-') => match rememnav_fuzz::find(name) {
                Some(t) => options.targets.push(t),
                None => return Err(format!("unknown target {name:?}; --list shows them")),
            },
            other => return Err(format!("unknown option {other:?}\n{USAGE}")),
        }
    }
    if options.targets.is_empty() {
        options.targets = rememnav_fuzz::all();
    }
    Ok(Some(options))
}

fn number<T: std::str::FromStr>(text: &str, flag: &str) -> Result<T, String> {
    text.parse().map_err(|_| format!("{flag} expects a number, got {text:?}"))
}

fn main() -> ExitCode {
    let options = match parse() {
        Ok(Some(o)) => o,
        Ok(None) => return ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rememnav-fuzz: {e}");
            return ExitCode::from(2);
        }
    };
    let queue = Mutex::new(options.targets.clone().into_iter());
    let reports = Mutex::new(Vec::<Report>::new());
    println!("{:<24} {:>10} {:>9} {:>9} {:>11}", "target", "cases", "failures", "secs", "cases/s");
    std::thread::scope(|scope| {
        for _ in 0..options.threads.min(options.targets.len()) {
            scope.spawn(|| {
                loop {
                    let next =
                        queue.lock().unwrap_or_else(std::sync::PoisonError::into_inner).next();
                    let Some(target) = next else { break };
                    let report = fuzz(
                        target,
                        options.cases,
                        options.seed,
                        Duration::from_secs_f64(options.max_secs),
                        Some(&options.crash_dir),
                    );
                    let secs = report.elapsed.as_secs_f64();
                    println!(
                        "{:<24} {:>10} {:>9} {:>9.1} {:>11.0}{}",
                        report.target,
                        report.cases,
                        report.failures,
                        secs,
                        report.cases as f64 / secs.max(1e-9),
                        if report.timed_out { "  (time limit)" } else { "" }
                    );
                    reports.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(report);
                }
            });
        }
    });
    let reports = reports.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
    let total_cases: u64 = reports.iter().map(|r| r.cases).sum();
    let failed: Vec<&Report> = reports.iter().filter(|r| r.failures > 0).collect();
    for report in &failed {
        for failure in report.first_failures.iter().take(3) {
            let shown = String::from_utf8_lossy(&failure.input[..failure.input.len().min(200)])
                .into_owned();
            println!(
                "{}: {}\n  input ({} bytes): {shown:?}",
                report.target,
                failure.message,
                failure.input.len()
            );
        }
    }
    println!(
        "{} targets, {total_cases} cases, {} failing targets; failing inputs in {}",
        reports.len(),
        failed.len(),
        options.crash_dir.display()
    );
    if failed.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}
