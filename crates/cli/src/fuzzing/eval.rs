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

/// Decodes `bytes` as a chunk result (what a worker of a distributed run sends the driver); one
/// that decodes is encoded and decoded again, and must come back equal.
///
/// # Errors
/// The decoder's message, or one starting `round trip:` when the round trip changed the result.
pub fn round_trip_chunk_result(bytes: &[u8]) -> Result<(), String> {
    let result = crate::eval::ChunkResult::decode(bytes).map_err(|e| format!("{e:#}"))?;
    let again =
        result.encode().map_err(|e| format!("round trip: the result does not encode: {e:#}"))?;
    match crate::eval::ChunkResult::decode(&again) {
        Ok(back) if back == result => Ok(()),
        Ok(_) => Err("round trip: the chunk result changed".to_owned()),
        Err(e) => Err(format!("round trip: the chunk result written does not decode: {e:#}")),
    }
}

/// A chunk result of `lines` (result lines' JSON) and a file, encoded: a seed.
///
/// # Errors
/// A line that is not a result.
pub fn chunk_result_bytes(lines: &[&str], file: &[u8]) -> Result<Vec<u8>, String> {
    let lines: Vec<crate::eval::EpisodeLine> = lines
        .iter()
        .map(|l| serde_json::from_str(l).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let files = lines
        .first()
        .map(|l| crate::eval::EpisodeFile {
            episode_id: l.episode_id.clone(),
            kind: crate::eval::FileKind::Map,
            bytes: file.to_vec(),
        })
        .into_iter()
        .collect();
    let result = crate::eval::ChunkResult {
        lines,
        files,
        budget: Some(crate::eval::BudgetUse {
            requests: 3,
            usd: 0.01,
            refusals: 1,
            exhausted: false,
        }),
        served_models: vec!["stand-in".to_owned()],
    };
    result.encode().map_err(|e| e.to_string())
}

/// Parses `bytes` as evaluation options' JSON (what the driver of a distributed run sends its
/// workers); options that parse are written and parsed again, and must come back equal.
///
/// # Errors
/// The parser's message (it names the field), or one starting `round trip:` when the round
/// trip changed the options.
pub fn round_trip_options(bytes: &[u8]) -> Result<(), String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8: {e}"))?;
    let options = crate::EvalOptions::from_json(text).map_err(|e| format!("{e:#}"))?;
    let again =
        options.to_json().map_err(|e| format!("round trip: the options do not encode: {e:#}"))?;
    match crate::EvalOptions::from_json(&again) {
        Ok(back) if back == options => Ok(()),
        Ok(_) => Err(format!("round trip: the options changed: {again}")),
        Err(e) => Err(format!("round trip: the options written do not parse: {e:#}: {again}")),
    }
}

/// `rememnav eval`'s options with no flags, as JSON: a seed.
#[must_use]
pub fn default_options_json() -> String {
    crate::EvalOptions::default().to_json().unwrap_or_default()
}
