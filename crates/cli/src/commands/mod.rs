//! One module per subcommand.

mod bench;
mod bench_agent;
mod episodes;
pub(crate) mod eval;
mod map;
mod render;
mod scenes;
mod serve;

use crate::cli::{BenchCommand, Command, EpisodesCommand, ScenesCommand};

/// Runs a parsed command.
pub(crate) fn run(command: Command, quiet: bool) -> anyhow::Result<()> {
    match command {
        Command::Scenes(ScenesCommand::Generate(args)) => scenes::generate(&args),
        Command::Scenes(ScenesCommand::Info(args)) => scenes::info(&args),
        Command::Scenes(ScenesCommand::ExportMesh(args)) => scenes::export_mesh(&args),
        Command::Scenes(ScenesCommand::ExportNavgrid(args)) => scenes::export_navgrid(&args),
        Command::Episodes(EpisodesCommand::Generate(args)) => episodes::generate(&args),
        Command::Map(args) => map::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Bench(BenchCommand::Render(args)) => bench::render(&args),
        Command::Bench(BenchCommand::Navigation(args)) => bench::navigation(&args),
        Command::Bench(BenchCommand::Decision(args)) => bench_agent::decision(&args),
        Command::Bench(BenchCommand::Eval(args)) => bench_agent::eval(&args),
        Command::Eval(args) => eval::run(&args, quiet),
        Command::Serve(args) => serve::run(&args, quiet),
    }
}

/// The service's parsers, for `crate::fuzzing::serve`.
pub(crate) use serve::fuzzing as serve_fuzzing;

/// `rememnav eval`'s flags over its config file, for `crate::fuzzing::eval`.
pub(crate) use eval::args::options_with as eval_options_with;
