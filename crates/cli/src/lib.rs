//! The `rememnav` command line as a library: argument parsing, the subcommands and [`main`].
//! The `rememnav` binary is a thin `main` over it (and chooses the global allocator); the
//! Python wheel and the agent service reuse the evaluation from here.

mod cli;
mod commands;
mod output;

use std::process::ExitCode;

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
