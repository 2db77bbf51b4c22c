//! `rememnav eval --reasoner openai --tagger ram` against a stand-in server in this process (a
//! plain-`std` HTTP/1.1 server on a loopback port that answers like a chat-completions server and
//! a RAM service): usage counts in the results, the API key nowhere in the run directory, a
//! server that is down stopping the run with a categorised error, and failed episodes running
//! again on resume.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::net::TcpListener;
use std::path::Path;
use std::process::Output;
use std::sync::atomic::Ordering;

mod common;

use common::stand_in::{serve_on, stand_in};
use common::{comparable, lines};
use serde_json::{Value, json};

const KEY: &str = "sk-rememnav-test-7d1e0c";

fn eval(out: &Path, args: &[&str]) -> Output {
    common::rememnav()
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
    let est = common::rememnav()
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

/// How the hostile stand-in answers every request.
#[derive(Clone, Copy, Debug)]
enum Hostile {
    /// 429 with `Retry-After: 1e300`.
    HugeRetryAfter,
    /// Valid answers whose `usage` holds `u64::MAX`, negative, fractional and string counts.
    AbsurdUsage,
    /// `Content-Length: 100000000`, then a little of it.
    AnnouncedHundredMegabytes,
    /// 100 MB of a chunked body (no length announced), as long as the client reads.
    ChunkedHundredMegabytes,
    /// A chunked body that trickles forever.
    Endless,
    /// A million nested lists.
    DeeplyNested,
    /// `choices` an object, `content` a number.
    WrongTypes,
    /// Invalid UTF-8 inside the answer text.
    InvalidUtf8,
}

/// A valid answer to the query named by the request's schema, with `usage`.
fn hostile_answer(request: &Value, usage: &Value) -> String {
    let content = match request.pointer("/response_format/json_schema/name").and_then(Value::as_str)
    {
        Some("arrow_choice") => json!({"rationale": "open floor", "action": 1}),
        Some("target_verification") => json!({"rationale": "unsure", "verified": false}),
        Some("corrected_direction") => json!({"rationale": "new area", "direction": 90}),
        _ => json!({"description": "a hall", "rationale": "the door", "target_visible": false,
                    "direction": 30}),
    };
    json!({"model": "hostile", "choices": [{"finish_reason": "stop",
        "message": {"role": "assistant", "content": content.to_string()}}], "usage": usage})
    .to_string()
}

/// Reads one request (head and `Content-Length` body); `None` at the end of the connection.
fn read_request(reader: &mut impl std::io::BufRead) -> Option<Value> {
    let mut length = 0usize;
    let mut first = true;
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).ok()? == 0 {
            return None;
        }
        let line = line.trim_end();
        if line.is_empty() && !first {
            break;
        }
        first = false;
        if let Some((name, value)) = line.split_once(':')
            && name.eq_ignore_ascii_case("content-length")
        {
            length = value.trim().parse().ok()?;
        }
    }
    let mut body = vec![0; length];
    reader.read_exact(&mut body).ok()?;
    Some(serde_json::from_slice(&body).unwrap_or(Value::Null))
}

/// Answers every request of one connection as `how` says.
fn hostile_connection(
    stream: std::net::TcpStream,
    how: Hostile,
    requests: &std::sync::atomic::AtomicUsize,
) {
    use std::io::Write;
    let mut reader = std::io::BufReader::new(stream.try_clone().unwrap());
    let mut out = stream;
    while let Some(request) = read_request(&mut reader) {
        let n = requests.fetch_add(1, Ordering::SeqCst);
        let head = |status: &str, extra: &str| format!("HTTP/1.1 {status}\r\n{extra}\r\n");
        let json_reply = |body: &[u8]| {
            let mut reply = head(
                "200 OK",
                &format!("content-type: application/json\r\ncontent-length: {}\r\n", body.len()),
            )
            .into_bytes();
            reply.extend_from_slice(body);
            reply
        };
        let sent = match how {
            Hostile::HugeRetryAfter => out
                .write_all(
                    head("429 Too Many Requests", "retry-after: 1e300\r\ncontent-length: 2\r\n")
                        .as_bytes(),
                )
                .and_then(|()| out.write_all(b"{}")),
            Hostile::AbsurdUsage => {
                let usage = match n % 3 {
                    0 => json!({"prompt_tokens": u64::MAX, "completion_tokens": -5}),
                    1 => json!({"prompt_tokens": 1.5, "completion_tokens": "many"}),
                    _ => json!({"prompt_tokens": "700", "completion_tokens": 30.0}),
                };
                out.write_all(&json_reply(hostile_answer(&request, &usage).as_bytes()))
            }
            Hostile::AnnouncedHundredMegabytes => out
                .write_all(
                    head(
                        "200 OK",
                        "content-type: application/json\r\ncontent-length: 100000000\r\n",
                    )
                    .as_bytes(),
                )
                .and_then(|()| out.write_all(&vec![b' '; 65_536])),
            Hostile::ChunkedHundredMegabytes | Hostile::Endless => {
                let (chunk, pause) = match how {
                    Hostile::Endless => (vec![b' '; 1], std::time::Duration::from_millis(50)),
                    _ => (vec![b' '; 1 << 20], std::time::Duration::ZERO),
                };
                let mut result = out.write_all(
                    head(
                        "200 OK",
                        "content-type: application/json\r\ntransfer-encoding: chunked\r\n",
                    )
                    .as_bytes(),
                );
                let mut sent = 0usize;
                while result.is_ok() && (matches!(how, Hostile::Endless) || sent < 100_000_000) {
                    result = out
                        .write_all(format!("{:x}\r\n", chunk.len()).as_bytes())
                        .and_then(|()| out.write_all(&chunk))
                        .and_then(|()| out.write_all(b"\r\n"));
                    sent += chunk.len();
                    std::thread::sleep(pause);
                }
                // The client hung up (as it should) or 100 MB went out.
                return;
            }
            Hostile::DeeplyNested => {
                let depth = 1_000_000;
                let body = format!("{{\"choices\": {}{}}}", "[".repeat(depth), "]".repeat(depth));
                out.write_all(&json_reply(body.as_bytes()))
            }
            Hostile::WrongTypes => {
                let body = if n.is_multiple_of(2) {
                    json!({"choices": {"a": 1}, "usage": 7})
                } else {
                    json!({"choices": [{"message": {"content": 42}}]})
                };
                out.write_all(&json_reply(body.to_string().as_bytes()))
            }
            Hostile::InvalidUtf8 => {
                let mut body = br#"{"choices": [{"message": {"content": "{\"direction\": 30, \"rationale\": \""#.to_vec();
                body.extend_from_slice(&[0xff, 0xfe, 0xc3]);
                body.extend_from_slice(br#"\"}"}}]}"#);
                out.write_all(&json_reply(&body))
            }
        };
        if sent.is_err() {
            return;
        }
    }
}

/// A hostile stand-in on a free port: its base URL and the count of requests it got.
fn hostile(how: Hostile) -> (String, std::sync::Arc<std::sync::atomic::AtomicUsize>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let requests = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let counter = std::sync::Arc::clone(&requests);
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let counter = std::sync::Arc::clone(&counter);
            std::thread::spawn(move || hostile_connection(stream, how, &counter));
        }
    });
    (url, requests)
}

/// `rememnav eval` with `args`, and the most resident memory it held (kB, sampled from
/// `/proc` while it runs; 0 where there is no `/proc`).
fn eval_watched(out: &Path, args: &[&str]) -> (Output, u64) {
    let child = common::rememnav()
        .arg("eval")
        .args(["--resolution", "96x72", "--no-record", "--no-maps", "--quiet", "--json"])
        .args(["--out", out.to_str().unwrap()])
        .args(args)
        .env("NO_COLOR", "1")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status_path = format!("/proc/{}/status", child.id());
    let peak = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watcher = {
        let (peak, done) = (std::sync::Arc::clone(&peak), std::sync::Arc::clone(&done));
        std::thread::spawn(move || {
            while !done.load(Ordering::SeqCst) {
                let rss = std::fs::read_to_string(&status_path).ok().and_then(|s| {
                    s.lines()
                        .find(|l| l.starts_with("VmRSS:"))
                        .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
                });
                if let Some(kb) = rss {
                    peak.fetch_max(kb, Ordering::SeqCst);
                }
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
        })
    };
    let output = child.wait_with_output().unwrap();
    done.store(true, Ordering::SeqCst);
    watcher.join().unwrap();
    (output, peak.load(Ordering::SeqCst))
}

#[test]
fn a_hostile_model_server_gives_categorised_lines_never_a_panic_and_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("hostile.toml");
    // One retry, short waits and a short timeout, so that every case ends within seconds.
    std::fs::write(
        &config,
        "[openai.http]\nmax_retries = 1\ninitial_backoff_secs = 0.01\nmax_backoff_secs = 0.05\n\
         request_timeout_secs = 2\nconnect_timeout_secs = 2\n",
    )
    .unwrap();
    // Each case: the error kind of its episode line (`None`: it succeeds) and what the error
    // says.
    let cases = [
        (Hostile::HugeRetryAfter, Some(("backend_transient", "exceeds http.max_retry_after_secs"))),
        (Hostile::AbsurdUsage, None),
        (Hostile::AnnouncedHundredMegabytes, Some(("backend", "http.max_response_bytes"))),
        (Hostile::ChunkedHundredMegabytes, Some(("backend", "http.max_response_bytes"))),
        (Hostile::Endless, Some(("backend_transient", "http.request_timeout_secs"))),
        (Hostile::DeeplyNested, Some(("backend", "recursion limit"))),
        (Hostile::WrongTypes, Some(("backend", "not a chat completion"))),
        (Hostile::InvalidUtf8, Some(("backend", "not a chat completion"))),
    ];
    for (i, (how, expected)) in cases.into_iter().enumerate() {
        let (url, requests) = hostile(how);
        let out = dir.path().join(format!("run{i}"));
        let vlm = format!("{url}/v1");
        let (o, peak_kb) = eval_watched(
            &out,
            &[
                "--config",
                config.to_str().unwrap(),
                "--reasoner",
                "openai",
                "--vlm-url",
                &vlm,
                "--vlm-model",
                "gpt-4.1-mini",
                "--tagger",
                "none",
                "--limit",
                "1",
                "--max-steps",
                "2",
                "--concurrency",
                "1",
            ],
        );
        let stderr = String::from_utf8_lossy(&o.stderr);
        eprintln!("{how:?}: {peak_kb} kB resident at the peak");
        assert_ne!(o.status.code(), Some(101), "{how:?} panicked: {stderr}");
        assert!(!stderr.contains("panicked"), "{how:?}: {stderr}");
        assert!(requests.load(Ordering::SeqCst) >= 1, "{how:?}");
        // A whole 100 MB body held in memory would put the process above 128 MiB on its own;
        // the response cap (16 MiB by default) keeps it near what a normal run takes.
        assert!(peak_kb < 128 * 1024, "{how:?}: {peak_kb} kB resident at the peak");
        let lines = lines(&out);
        assert_eq!(lines.len(), 1, "{how:?}: {lines:?}");
        let l = &lines[0];
        match expected {
            Some((kind, says)) => {
                assert_eq!(l["stop_reason"], "error", "{how:?}: {l}");
                assert_eq!(l["error_kind"], kind, "{how:?}: {l}");
                let error = l["error"].as_str().unwrap();
                assert!(error.contains(says), "{how:?}: {error}");
            }
            None => {
                assert!(l["error"].is_null(), "{how:?}: {l}");
                let stats = &l["stats"];
                // Per three requests: u64::MAX and -5, 1.5 and "many" are unusable; "700" and
                // 30.0 are counted.
                assert!(stats["unusable_token_counts"].as_u64().unwrap() >= 2, "{stats}");
                assert!(l["cost_usd"].is_null(), "a cost from unusable counts: {l}");
                let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
                assert!(summary["totals"]["cost_usd"].is_null(), "{summary}");
            }
        }
    }
}

#[test]
fn out_of_range_durations_and_sizes_in_the_config_file_name_their_key() {
    let dir = tempfile::tempdir().unwrap();
    for (toml, key) in [
        ("[openai.http]\nrequest_timeout_secs = 1e300\n", "`openai.http.request_timeout_secs`"),
        ("[openai.http]\nmax_concurrency = 100000\n", "`openai.http.max_concurrency`"),
        ("[openai.http]\nmax_response_bytes = 0\n", "`openai.http.max_response_bytes`"),
        ("[ram.http]\nmax_retry_after_secs = 1e12\n", "`ram.http.max_retry_after_secs`"),
        ("[openai]\nmax_tokens = 4000000000\n", "`openai.max_tokens`"),
    ] {
        let config = dir.path().join("bad.toml");
        std::fs::write(&config, toml).unwrap();
        let o = eval(
            &dir.path().join("run"),
            &["--config", config.to_str().unwrap(), "--reasoner", "openai", "--tagger", "ram"],
        );
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && o.status.code() != Some(101), "{toml}: {stderr}");
        assert!(stderr.contains(key) && !stderr.contains("panicked"), "{toml}: {stderr}");
    }
    let o = eval(
        &dir.path().join("run"),
        &["--reasoner", "openai", "--vlm-url", "ftp://user:pw@h/v1", "--tagger", "none"],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("`openai.base_url` (or --vlm-url)") && !stderr.contains("pw"),
        "{stderr}"
    );
}
