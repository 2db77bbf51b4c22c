//! What `crate::fuzzing::eval` exposes of the evaluation's readers.

use super::results::{ParsedLines, parse_lines};
use crate::fuzzing::eval::ResultsRead;

pub(crate) fn read_results(reader: impl std::io::BufRead) -> Result<ResultsRead, (usize, String)> {
    let parsed = match parse_lines(reader) {
        Ok(Ok(p)) => p,
        Ok(Err(bad)) => return Err((bad.line, bad.to_string())),
        Err(e) => return Err((0, format!("reading: {e}"))),
    };
    let ParsedLines { lines, kept_bytes, dropped_line } = parsed;
    let lines = lines
        .iter()
        .map(|l| serde_json::to_string(l).unwrap_or_else(|e| format!("unserialisable: {e}")))
        .collect();
    Ok(ResultsRead { lines, kept_bytes, dropped_line })
}

pub(crate) fn reserialize_line(line: &str) -> Result<String, String> {
    let parsed: super::results::EpisodeLine =
        serde_json::from_str(line).map_err(|e| e.to_string())?;
    serde_json::to_string(&parsed).map_err(|e| e.to_string())
}

#[cfg(feature = "cli")]
pub(crate) fn load_config(text: &[u8]) -> Result<(), String> {
    use clap::Parser as _;
    let text = std::str::from_utf8(text).map_err(|e| format!("not UTF-8: {e}"))?;
    let file = super::settings::parse_file(text).map_err(|e| format!("{e:#}"))?.without_paths();
    let cli = crate::cli::Cli::try_parse_from(["rememnav", "eval"]).map_err(|e| e.to_string())?;
    let crate::cli::Command::Eval(args) = cli.command else {
        return Err("`rememnav eval` parsed as another command".into());
    };
    crate::commands::eval_options_with(&args.run, file)
        .and_then(|o| o.settings())
        .map(|_| ())
        .map_err(|e| format!("{e:#}"))
}
