//! The evaluation's file readers (results lines, run files).

use std::io::Cursor;

use crate::eval::fuzzing as inner;

/// `episodes.jsonl` as a resume reads it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResultsRead {
    /// Each result, serialised again as the run writes it.
    pub lines: Vec<String>,
    /// Bytes kept once a damaged last line is cut off.
    pub kept_bytes: u64,
    /// The number of the damaged last line that is dropped, if any.
    pub dropped_line: Option<usize>,
}

/// Reads `bytes` as `episodes.jsonl` on resume.
///
/// # Errors
/// The reader's message for a bad line before the last (it names the line's number), with the
/// line number itself.
pub fn read_results(bytes: &[u8]) -> Result<ResultsRead, (usize, String)> {
    inner::read_results(Cursor::new(bytes))
}

/// One result line parsed and serialised again (`Err`: it is not a result).
///
/// # Errors
/// Why the line is not an episode result.
pub fn reserialize_line(line: &str) -> Result<String, String> {
    inner::reserialize_line(line)
}

/// Loads `text` as a `--config` file and resolves it with no flags, as `rememnav eval --config`
/// does, leaving out the keys that name files (they would make a fuzzer read arbitrary paths).
///
/// # Errors
/// The loader's error chain.
#[cfg(feature = "cli")]
pub fn load_config(text: &[u8]) -> Result<(), String> {
    inner::load_config(text)
}

/// Parses `bytes` as a run manifest (`config.json`) as resume, merge, compare and replay read it;
/// a manifest that parses is serialised and parsed again, and must come back equal.
///
/// # Errors
/// The parser's message (it names the field), or a round trip that changed the manifest.
pub fn round_trip_manifest(bytes: &[u8]) -> Result<(), String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8: {e}"))?;
    let manifest = crate::RunManifest::parse(text).map_err(|e| format!("{e:#}"))?;
    let again = serde_json::to_string_pretty(&manifest).map_err(|e| e.to_string())?;
    match crate::RunManifest::parse(&again) {
        Ok(back) if back == manifest => Ok(()),
        Ok(_) => Err(format!("the manifest changed in a round trip: {again}")),
        Err(e) => Err(format!("the manifest written does not parse: {e:#}: {again}")),
    }
}
