//! The `rememnav` library: the evaluation ([`EvalOptions`] → [`Evaluation`] → [`EvalReport`],
//! see [`eval`]) and, with the default `cli` feature, the command line (argument parsing, the
//! subcommands, the agent service and [`main`]). The `rememnav` binary is a thin `main` over it
//! (and chooses the global allocator); the Python wheel uses the evaluation without the `cli`
//! feature, so it links neither clap, axum, the tracing subscriber nor mimalloc.
//!
//! # Features
//!
//! * `cli` (default): [`main`], the `rememnav` command line and `rememnav serve`.

#[cfg(feature = "cli")]
mod cli;
#[cfg(feature = "cli")]
mod commands;
// Without the command line, its helpers here (the `--config` file, `eval compare`/`merge`, the
// summary table) are unused.
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub mod eval;
#[doc(hidden)]
pub mod fuzzing;
// Maps are PNGs; the rest of its writers serve the command line.
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
mod output;
mod paths;
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
mod sources;

pub use eval::{
    CancelToken, EvalEvent, EvalOptions, EvalReport, Evaluation, RunManifest, StopCause,
};

#[cfg(feature = "cli")]
use std::process::ExitCode;

/// Parses the process's arguments, sets up logging to stderr and runs the command; the error,
/// if any, is printed as `error: …` and gives a failing exit code.
#[cfg(feature = "cli")]
pub fn main() -> ExitCode {
    let args = cli::Cli::parse_with_option_help();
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
