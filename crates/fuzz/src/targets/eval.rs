//! Targets for the evaluation's files: `episodes.jsonl` as a resume reads it, the `--config`
//! TOML file, the run manifest `config.json`; and what the driver and workers of a distributed
//! run send each other (options' JSON, chunk results).

use rememnav::fuzzing::eval::{
    chunk_result_bytes, default_options_json, load_config, read_results, reserialize_line,
    round_trip_chunk_result, round_trip_manifest, round_trip_options,
};

use crate::Target;

/// This module's targets.
pub const TARGETS: &[Target] = &[
    Target {
        name: "eval_results",
        about: "episodes.jsonl as resume reads it: Ok or a line-numbered error, a cut last line dropped, results round-trip",
        run: results,
        seeds: results_seeds,
        max_len: 16 << 10,
        test_cases: 8_000,
    },
    Target {
        name: "eval_config",
        about: "the --config TOML file, loaded and resolved: Ok or an error naming the key, line or flag",
        run: config,
        seeds: config_seeds,
        max_len: 4 << 10,
        test_cases: 10_000,
    },
    Target {
        name: "eval_manifest",
        about: "config.json as resume, merge, compare and replay read it: Ok and an equal round trip, or an error naming the field",
        run: manifest,
        seeds: manifest_seeds,
        max_len: 16 << 10,
        test_cases: 4_000,
    },
    Target {
        name: "eval_chunk_result",
        about: "a chunk result as the driver of a distributed run decodes it: Ok and an equal round trip, or an error",
        run: chunk_result,
        seeds: chunk_result_seeds,
        max_len: 16 << 10,
        test_cases: 4_000,
    },
    Target {
        name: "eval_options",
        about: "evaluation options' JSON as a worker of a distributed run reads it: Ok and an equal round trip, or an error naming the field",
        run: options,
        seeds: options_seeds,
        max_len: 8 << 10,
        test_cases: 4_000,
    },
];

fn chunk_result_seeds() -> Vec<Vec<u8>> {
    let mut seeds = Vec::new();
    if let Ok(bytes) = chunk_result_bytes(&LINES, b"\x89PNG\r\n") {
        // Whole, cut inside the files, and with a header length off by one.
        seeds.push(bytes[..bytes.len() - 3].to_vec());
        let mut off = bytes.clone();
        off[8] = off[8].wrapping_add(1);
        seeds.push(off);
        seeds.push(bytes);
    }
    if let Ok(bytes) = chunk_result_bytes(&[], b"") {
        seeds.push(bytes);
    }
    seeds.push(b"RMNCHK1\n".to_vec());
    seeds
}

fn chunk_result(data: &[u8]) -> Result<(), String> {
    // Bytes that decode must come back equal; anything else is refused (with any message).
    match round_trip_chunk_result(data) {
        Err(m) if m.starts_with("round trip:") => Err(m),
        Ok(()) | Err(_) => Ok(()),
    }
}

fn options_seeds() -> Vec<Vec<u8>> {
    let default = default_options_json();
    vec![
        default.clone().into_bytes(),
        default.replace("\"limit\":null", "\"limit\":5").into_bytes(),
        default
            .replace(
                "\"episodes\":\"builtin\"",
                "\"episodes\":{\"file\":{\"path\":\"e.json\",\"scene_dir\":null}}",
            )
            .into_bytes(),
        default.replace("\"max_steps\"", "\"max_stepz\"").into_bytes(),
        b"{}".to_vec(),
    ]
}

fn options(data: &[u8]) -> Result<(), String> {
    match round_trip_options(data) {
        Ok(()) => Ok(()),
        Err(m) if m.starts_with("round trip:") => Err(m),
        // An error names the field or says it is no JSON or UTF-8.
        Err(m) if m.contains('`') || m.starts_with("not UTF-8") || m.contains("bytes; at most") => {
            Ok(())
        }
        Err(m) => Err(format!("error naming no field: {m}")),
    }
}

/// A manifest written by `rememnav eval --limit 1 --resolution 96x72 --max-steps 3`.
const MANIFEST: &str = include_str!("eval_seeds/manifest.json");

fn manifest_seeds() -> Vec<Vec<u8>> {
    vec![
        MANIFEST.as_bytes().to_vec(),
        MANIFEST
            .replace(
                "\"kind\": \"builtin\"",
                "\"kind\": \"file\", \"path\": \"e.json\", \"scene_dir\": \".\"",
            )
            .into_bytes(),
        MANIFEST.replace("\"shard\": null", "\"shard\": {\"index\": 2, \"count\": 3}").into_bytes(),
        MANIFEST.replace("\"max_steps\": 3", "\"max_stepz\": 3").into_bytes(),
        b"{}".to_vec(),
    ]
}

fn manifest(data: &[u8]) -> Result<(), String> {
    match round_trip_manifest(data) {
        Ok(()) => Ok(()),
        // A manifest that parsed must come back equal.
        Err(m) if m.starts_with("the manifest") => Err(m),
        // An error names the field (`agent.max_steps`) or says it is no JSON or UTF-8.
        Err(m) if m.contains('`') || m.starts_with("not UTF-8") || m.contains("line ") => Ok(()),
        Err(m) => Err(format!("error naming no field: {m}")),
    }
}

/// Lines written by real `rememnav eval` runs (oracle, 96×72, 8 steps): a success and a
/// false-positive stop; and two error lines of a run whose VLM server was down, relabelled as
/// an episode a budget cut short and one that panicked.
const LINES: [&str; 4] = [
    include_str!("eval_seeds/success.json"),
    include_str!("eval_seeds/false_positive.json"),
    include_str!("eval_seeds/budget.json"),
    include_str!("eval_seeds/internal.json"),
];

fn results_seeds() -> Vec<Vec<u8>> {
    let lines: Vec<&str> = LINES.iter().map(|l| l.trim_end()).collect();
    let whole = format!("{}\n", lines.join("\n"));
    let mut seeds = vec![
        whole.clone().into_bytes(),
        format!("{}\n", lines[0]).into_bytes(),
        // Cut inside the last line, and inside a multi-byte character of it.
        whole.as_bytes()[..whole.len() - 40].to_vec(),
        format!("{}\n{}", lines[0], lines[1].replace("\"builtin-01\"", "\"maison-\u{e9}\""))
            .into_bytes(),
        // A bad line in the middle.
        format!("{}\n{{\"episode_id\": 3}}\n{}\n", lines[0], lines[1]).into_bytes(),
        Vec::new(),
    ];
    let mut cut =
        format!("{}\n{}", lines[0], lines[1].replace("\"builtin-01\"", "\"maison-\u{e9}\""))
            .into_bytes();
    if let Some(at) = cut.iter().rposition(|&b| b == 0xc3) {
        cut.truncate(at + 1);
    }
    seeds.push(cut);
    seeds
}

fn results(data: &[u8]) -> Result<(), String> {
    let newlines = data.iter().fold(0, |n, &b| n + usize::from(b == b'\n'));
    let read = match read_results(data) {
        Ok(read) => read,
        Err((line, message)) => {
            // A bad line is one that another line follows: it is complete.
            if line == 0 || line > newlines || !message.contains(&format!("line {line} ")) {
                return Err(format!("error not naming a complete line (line {line}): {message}"));
            }
            return Ok(());
        }
    };
    let kept = usize::try_from(read.kept_bytes).map_err(|e| e.to_string())?;
    if kept > data.len() || (kept > 0 && data[kept - 1] != b'\n') {
        return Err(format!("kept {kept} of {} bytes, not at a line end", data.len()));
    }
    if read.dropped_line.is_none() && data[kept..].iter().any(|b| !b.is_ascii_whitespace()) {
        return Err(format!("bytes after the kept {kept} are not blank, yet nothing was dropped"));
    }
    // What a resume leaves in the file reads back the same, with nothing left to drop.
    match read_results(&data[..kept]) {
        Ok(again) if again.lines == read.lines && again.dropped_line.is_none() => {}
        other => return Err(format!("the kept bytes read differently: {other:?}")),
    }
    // Every result round-trips through the writer's format.
    for line in &read.lines {
        match reserialize_line(line) {
            Ok(again) if &again == line => {}
            other => return Err(format!("{line} round-tripped to {other:?}")),
        }
    }
    let rewritten: String = read.lines.iter().flat_map(|l| [l.as_str(), "\n"]).collect();
    match read_results(rewritten.as_bytes()) {
        Ok(again) if again.lines == read.lines && again.dropped_line.is_none() => Ok(()),
        other => Err(format!("the rewritten file reads differently: {other:?}")),
    }
}

fn config_seeds() -> Vec<Vec<u8>> {
    [
        "limit = 5\ncategories = [\"chair\", \"bed\"]\nmax-steps = 20\nconcurrency = 4\nseed = 7\n",
        "reasoner = \"openai\"\nvlm-url = \"http://localhost:8000/v1\"\nvlm-model = \"gpt-4.1-mini\"\n\
         api-key-env = \"OPENAI_API_KEY\"\ntagger = \"ram\"\nram-url = \"http://localhost:8001\"\n\
         max-requests = 500\nmax-usd = 1.5\nfsync = true\n\n[openai]\ntemperature = 0.0\n\
         max_tokens = 300\n\n[openai.http]\nmax_retries = 3\nrequest_timeout_secs = 60.0\n\
         max_concurrency = 16\n\n[ram]\nthreshold = 0.7\nmax_tags_per_view = 10\n",
        "no-memory = true\nno-verification = true\nmemory-capacity = 10\ntau-theta-deg = 40.0\n\
         success-distance = 1.0\nresolution = \"320x240\"\nshard = \"2/8\"\nno-record = true\n\
         maps = true\noracle-noise = \"none\"\n",
        "structured-output = \"json-object\"\nreasoner = \"openai\"\ntemperature = 0.2\n\
         tagger = \"none\"\nrecord-answers = true\nreplay-missing = \"live\"\n",
        "odometry-drift = 0.05\nactuation-noise = \"r_std_m=0.05,theta_std_rad=0.02\"\n\
         depth-noise = \"std_m_at_1m=0.01,dropout_fraction=0.1\"\nnoise-seed = 3\n\n[noise]\n\
         seed = 1\n[noise.odometry]\nyaw_bias_rad_per_m = 0.01\n[noise.actuation]\n\
         heading_slip_std_rad = 0.02\n[noise.depth]\nstd_m_at_1m = 0.005\n",
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect()
}

fn config(data: &[u8]) -> Result<(), String> {
    let Err(message) = load_config(data) else { return Ok(()) };
    // An error says where: a TOML position, a key, or the flag that is also the key.
    let located = message.contains("line ")
        || message.contains('`')
        || message.contains("--")
        || message.starts_with("not UTF-8");
    if located { Ok(()) } else { Err(format!("error naming no key, line or flag: {message}")) }
}
