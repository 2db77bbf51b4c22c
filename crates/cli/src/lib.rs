//! The `rememnav` command line as a library: argument parsing, the subcommands and [`main`].
//! The `rememnav` binary is a thin `main` over it (and chooses the global allocator); the
//! Python wheel and the agent service reuse the evaluation from here.

mod cli;
mod commands;
#[doc(hidden)]
pub mod fuzzing;
mod output;
mod paths;

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;

/// Parses the process's arguments, sets up logging to stderr and runs the command; the error,
/// if any, is printed as `error: …` and gives a failing exit code.
pub fn main() -> ExitCode {
    let args = cli::Cli::parse();
    let level = match (args.quiet, args.verbose) {
        (true, _) => tracing::Level::ERROR,
        (false, 0) => tracing::Level::INFO,
        (false, 1) => tracing::Level::DEBUG,
        (false, _) => tracing::Level::TRACE,
    };
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_max_level(level)
        .with_target(false)
        .without_time()
        .with_ansi(
            std::env::var_os("NO_COLOR").is_none()
                && std::io::IsTerminal::is_terminal(&std::io::stderr()),
        )
        .init();
    match commands::run(args.command, args.quiet) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Runs `rememnav eval` with `args`, the words after `eval` (`["--limit", "5", "--out", DIR]`),
/// exactly as the command line does (run directory, resumption, `summary.json`) but with no
/// table on stdout (progress still goes to stderr unless `--quiet`), and returns the
/// `summary.json` it wrote.
/// This is the library entry point of the Python wheel's `evaluate`.
///
/// # Errors
/// When the words do not parse as `rememnav eval` options, when `--out` is missing (the summary
/// is read back from the run directory), and whenever `rememnav eval` would fail.
pub fn evaluate(args: &[String]) -> anyhow::Result<serde_json::Value> {
    let words = ["rememnav", "eval"].into_iter().map(str::to_owned).chain(args.iter().cloned());
    let cli = cli::Cli::try_parse_from(words)
        .map_err(|e| anyhow::anyhow!("{}", e.to_string().trim_end()))?;
    let cli::Command::Eval(eval) = cli.command else {
        anyhow::bail!("not an eval command: {args:?}");
    };
    let Some(out) = eval.out.clone() else {
        anyhow::bail!("evaluate needs --out DIR (the summary is read from DIR/summary.json)");
    };
    commands::evaluate_silently(&eval, cli.quiet)?;
    let path = out.join("summary.json");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
}
