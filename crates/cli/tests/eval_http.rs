//! `rememnav eval --reasoner openai --tagger ram` against a stand-in server in this process (a
//! plain-`std` HTTP/1.1 server on a loopback port that answers like a chat-completions server and
//! a RAM service): usage counts in the results, the API key nowhere in the run directory, a
//! server that is down stopping the run with a categorised error, and failed episodes running
//! again on resume.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::net::TcpListener;
use std::path::Path;
use std::process::{Command, Output};
use std::sync::atomic::Ordering;

mod common;

use common::stand_in::{serve_on, stand_in};
use common::{comparable, lines};
use serde_json::{Value, json};

const KEY: &str = "sk-rememnav-test-7d1e0c";

fn eval(out: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rememnav"))
        .arg("eval")
        .args(["--resolution", "96x72", "--no-record", "--no-maps", "--quiet", "--json"])
        .args(["--out", out.to_str().unwrap()])
        .args(args)
        .env("NO_COLOR", "1")
        .env("RN_TEST_KEY", KEY)
        .output()
        .unwrap()
}

/// Every file under `dir`, as bytes.
fn files(dir: &Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            out.extend(files(&path));
        } else {
            out.push((path.clone(), std::fs::read(&path).unwrap()));
        }
    }
    out
}

#[test]
fn a_vlm_run_counts_requests_and_tokens_and_never_writes_the_key() {
    let (url, seen) = stand_in();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let vlm = format!("{url}/v1");
    let o = eval(
        &out,
        &[
            "--reasoner",
            "openai",
            "--vlm-url",
            &vlm,
            "--vlm-model",
            "stand-in-vl",
            "--api-key-env",
            "RN_TEST_KEY",
            "--tagger",
            "ram",
            "--ram-url",
            &url,
            "--limit",
            "2",
            "--max-steps",
            "3",
            "--concurrency",
            "2",
        ],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(!stderr.contains(KEY) && !String::from_utf8_lossy(&o.stdout).contains(KEY));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    let lines = lines(&out);
    assert_eq!(lines.len(), 2);
    let (chat, tag) = (seen.chat.load(Ordering::SeqCst) as u64, seen.tag.load(Ordering::SeqCst));
    let mut requests = 0;
    for l in &lines {
        assert!(l["error"].is_null(), "{l}");
        let s = &l["stats"];
        let steps = l["steps"].as_u64().unwrap();
        assert!(steps >= 1);
        // Navigate and select-action at least, every step; six tagged views per step.
        assert!(s["vlm_requests"].as_u64().unwrap() >= 2 * steps, "{s}");
        assert_eq!(s["tag_requests"].as_u64().unwrap(), 6 * steps, "{s}");
        assert_eq!(s["prompt_tokens"].as_u64().unwrap(), 700 * s["vlm_requests"].as_u64().unwrap());
        assert_eq!(s["retries"].as_u64().unwrap(), 0);
        requests += s["vlm_requests"].as_u64().unwrap();
    }
    // Every request the server saw is counted, and the totals add up.
    assert_eq!(requests, chat);
    assert_eq!(summary["totals"]["vlm_requests"].as_u64().unwrap(), chat);
    assert_eq!(summary["totals"]["tag_requests"].as_u64().unwrap(), tag as u64);
    // The model id the server answered with (`model` of its responses) is in the summary.
    assert_eq!(summary["served_models"], json!(["stand-in"]));
    // The key went to the server, as a bearer token on the VLM requests only.
    let auth = seen.authorization.lock().unwrap().clone();
    assert_eq!(auth.len() as u64, chat, "RAM has no key configured");
    assert!(auth.iter().all(|a| a == &format!("Bearer {KEY}")));
    // The configuration names the backend, never the key.
    let config: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["reasoner"]["info"]["kind"], "openai");
    assert_eq!(config["reasoner"]["info"]["model"], "stand-in-vl");
    assert_eq!(config["reasoner"]["info"]["settings"]["api_key_env"], "RN_TEST_KEY");
    assert_eq!(config["tagger"]["choice"], "ram");
    let hashes = config["reasoner"]["prompt_hashes"].as_object().unwrap();
    assert!(hashes.contains_key("navigate") && hashes.contains_key("schemas"), "{hashes:?}");
    for (path, bytes) in files(&out) {
        let text = String::from_utf8_lossy(&bytes);
        assert!(!text.contains(KEY), "{} holds the API key", path.display());
    }
}

#[test]
fn a_server_that_is_down_stops_the_run_and_resume_runs_the_failed_episodes_again() {
    // A port nobody listens on.
    let free = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let config = dir.path().join("fast.toml");
    // No retries, so that the test is quick; the run configuration is the same on resume.
    std::fs::write(&config, "[openai.http]\nmax_retries = 0\nconnect_timeout_secs = 2\n").unwrap();
    let common = |url: &str| -> Vec<String> {
        [
            "--config",
            config.to_str().unwrap(),
            "--reasoner",
            "openai",
            "--vlm-url",
            &format!("{url}/v1"),
            "--tagger",
            "none",
            "--limit",
            "8",
            "--max-steps",
            "2",
            "--concurrency",
            "1",
        ]
        .map(str::to_owned)
        .to_vec()
    };
    let down = format!("http://{free}");
    let args = common(&down);
    let o = eval(&out, &args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("episodes in a row failed on a model server"), "{stderr}");
    assert!(stderr.contains(&free.to_string()), "the error names the server: {stderr}");
    let failed = lines(&out);
    assert!((5..8).contains(&failed.len()), "stopped early: {}", failed.len());
    for l in &failed {
        assert_eq!(l["stop_reason"], "error");
        assert_eq!(l["error_kind"], "backend_transient", "{l}");
        assert!(l["error"].as_str().unwrap().contains("navigate"), "{l}");
    }

    // The same run, resumed once the server is up, on the same address: the failed episodes
    // run again and the summary counts each episode once.
    let listener = TcpListener::bind(free);
    let Ok(listener) = listener else {
        // The port was taken meanwhile; nothing more can be checked here.
        return;
    };
    let seen = serve_on(listener);
    let o = eval(&out, &args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["episodes"], 8);
    assert_eq!(summary["failure_modes"]["error"], 0, "{summary}");
    assert!(seen.chat.load(Ordering::SeqCst) > 0);
}

#[test]
fn backend_flags_without_their_backend_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = eval(&dir.path().join("run"), &["--vlm-url", "http://localhost:1/v1"]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("--vlm-url only applies with --reasoner openai"), "{stderr}");
    let o = eval(&dir.path().join("run2"), &["--ram-url", "http://localhost:1"]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--ram-url only applies with --tagger ram")
    );
    let o = eval(&dir.path().join("run3"), &["--reasoner", "openai", "--vlm-url", "localhost"]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("base_url"), "the error names the field: {stderr}");
}

#[test]
fn a_recorded_run_replays_bit_for_bit_with_no_server_and_changes_are_reported() {
    let (url, seen) = stand_in();
    let dir = tempfile::tempdir().unwrap();
    let (recorded, replayed, tampered) =
        (dir.path().join("rec"), dir.path().join("rep"), dir.path().join("tam"));
    let run = |out: &Path, vlm: &str, ram: &str, extra: &[&str]| {
        let vlm = format!("{vlm}/v1");
        let base = [
            "--reasoner",
            "openai",
            "--vlm-url",
            &vlm,
            "--tagger",
            "ram",
            "--ram-url",
            ram,
            "--limit",
            "2",
            "--max-steps",
            "3",
            "--concurrency",
            "2",
        ];
        eval(out, &[&base[..], extra].concat())
    };
    let o = run(&recorded, &url, &url, &["--record-answers"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log = std::fs::read_to_string(recorded.join("answers.jsonl")).unwrap();
    let chat = seen.chat.load(Ordering::SeqCst);
    assert!(log.lines().count() >= 4, "{log}");

    // The server is gone: every answer comes from the recording.
    let gone =
        format!("http://{}", TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap());
    let o = run(&replayed, &gone, &gone, &["--replay", recorded.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(comparable(lines(&replayed)), comparable(lines(&recorded)));
    assert_eq!(seen.chat.load(Ordering::SeqCst), chat, "no request reached a server");

    // A changed prompt (here: its recorded hash) is reported with what differs.
    let mut edited = String::new();
    for l in log.lines() {
        let mut v: Value = serde_json::from_str(l).unwrap();
        if v["kind"] == "navigate" {
            v["request"]["prompt"] = "0000000000000000".into();
        }
        edited.push_str(&v.to_string());
        edited.push('\n');
    }
    let changed = dir.path().join("changed");
    std::fs::create_dir_all(&changed).unwrap();
    std::fs::write(changed.join("answers.jsonl"), edited).unwrap();
    std::fs::copy(recorded.join("config.json"), changed.join("config.json")).unwrap();
    let o = run(&tampered, &gone, &gone, &["--replay", changed.to_str().unwrap()]);
    assert!(!o.status.success() || lines(&tampered).iter().all(|l| l["stop_reason"] == "error"));
    let l = &lines(&tampered)[0];
    assert_eq!(l["stop_reason"], "error");
    let err = l["error"].as_str().unwrap();
    assert!(
        err.contains("not recorded") && err.contains("prompt: \"0000000000000000\" →"),
        "{err}"
    );
}

#[test]
fn costs_come_from_the_dated_price_table_and_unknown_models_cost_unknown() {
    let (url, _seen) = stand_in();
    let dir = tempfile::tempdir().unwrap();
    let vlm = format!("{url}/v1");
    let run = |out: &str, model: &str, extra: &[&str]| {
        let base = [
            "--reasoner",
            "openai",
            "--vlm-url",
            &vlm,
            "--vlm-model",
            model,
            "--tagger",
            "none",
            "--limit",
            "2",
            "--max-steps",
            "2",
        ];
        eval(&dir.path().join(out), &[&base[..], extra].concat())
    };
    let o = run("priced", "gpt-4.1-mini", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut total = 0.0;
    for l in lines(&dir.path().join("priced")) {
        let n = l["stats"]["vlm_requests"].as_f64().unwrap();
        // The stand-in reports 700 prompt and 30 completion tokens per request: at $0.40 and
        // $1.60 per million that is $0.000328 a request.
        let expected = n * (700.0 * 0.40 + 30.0 * 1.60) / 1e6;
        assert!((l["cost_usd"].as_f64().unwrap() - expected).abs() < 1e-12, "{l}");
        total += expected;
    }
    assert!((summary["totals"]["cost_usd"].as_f64().unwrap() - total).abs() < 1e-12);

    // An estimate for 10 episodes from this 2-episode pilot: 5× its requests and cost.
    let pilot = dir.path().join("priced");
    let est = Command::new(env!("CARGO_BIN_EXE_rememnav"))
        .args(["eval", "--reasoner", "openai", "--vlm-url", &vlm, "--vlm-model", "gpt-4.1-mini"])
        .args(["--tagger", "none", "--limit", "10", "--max-steps", "2", "--estimate"])
        .args(["--estimate-from", pilot.to_str().unwrap()])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&est.stdout);
    assert!(est.status.success(), "{}", String::from_utf8_lossy(&est.stderr));
    assert!(text.starts_with("estimate for 10 episodes from 2 pilot episodes"), "{text}");
    let requests = summary["totals"]["vlm_requests"].as_f64().unwrap();
    let row = text.lines().find(|l| l.starts_with("VLM requests")).unwrap();
    let expected: f64 = row.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!((expected - 5.0 * requests).abs() < 0.51, "{row}");
    assert!(text.contains("cost (USD)") && text.contains(&format!("{:.2}", 5.0 * total)), "{text}");
    assert!(!dir.path().join("runs").exists(), "an estimate writes no run directory");

    let o = run("local", "Qwen/Qwen3-VL-4B-Instruct", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(summary["totals"]["cost_usd"].is_null(), "unknown, never zero: {summary}");

    let o = run("budget", "Qwen/Qwen3-VL-4B-Instruct", &["--max-usd", "1"]);
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("--max-usd needs a price") && stderr.contains("--prices"), "{stderr}");
}
