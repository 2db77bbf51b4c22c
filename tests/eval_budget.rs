//! Budgets as hard caps, through the real binary against the in-process stand-in server:
//! `--max-requests N` never lets more than N requests reach the servers, even with every
//! episode in flight; `--max-usd X` stops sending once the answers' tokens cost X (only the
//! requests already in flight add to it); episodes cut short are not scored and run again on
//! resume.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::path::Path;
use std::process::Output;
use std::sync::atomic::Ordering;

mod common;

use common::lines;
use common::stand_in::stand_in;
use serde_json::Value;

fn eval(out: &Path, args: &[&str]) -> Output {
    common::rememnav()
        .arg("eval")
        .args(["--resolution", "96x72", "--no-record", "--no-maps", "--quiet", "--json"])
        .args(["--out", out.to_str().unwrap()])
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .unwrap()
}

fn summary(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The latest line of each episode.
fn latest(out: &Path) -> std::collections::BTreeMap<String, Value> {
    lines(out).into_iter().map(|l| (l["episode_id"].as_str().unwrap().to_owned(), l)).collect()
}

#[test]
fn a_request_budget_is_a_hard_cap_with_every_episode_in_flight() {
    let (url, seen) = stand_in();
    // Slow answers keep all ten episodes in flight when the cap is reached.
    seen.delay_ms.store(20, Ordering::SeqCst);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let vlm = format!("{url}/v1");
    let args = [
        "--reasoner",
        "openai",
        "--vlm-url",
        &vlm,
        "--tagger",
        "ram",
        "--ram-url",
        &url,
        "--limit",
        "10",
        "--max-steps",
        "3",
    ];
    let o = eval(&out, &[&args[..], &["--max-requests", "25"]].concat());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{stderr}");
    assert!(stderr.contains("stopped at the request budget: 25 model-server requests"), "{stderr}");
    let sent = seen.chat.load(Ordering::SeqCst) + seen.tag.load(Ordering::SeqCst);
    // The gate counts a request when it admits it, so even the ones in flight stay inside.
    assert!(sent <= 25, "{sent} requests reached the servers with --max-requests 25");
    assert!(sent >= 20, "the budget was used: {sent}");

    let lines = lines(&out);
    let cut: Vec<&Value> = lines.iter().filter(|l| l["stop_reason"] == "budget").collect();
    assert!(!cut.is_empty(), "episodes in flight were cut short");
    for l in &cut {
        assert_eq!(l["error_kind"], "budget");
        assert!(l["error"].as_str().unwrap().contains("max_requests = 25"), "{l}");
    }
    let s = summary(&out);
    assert_eq!(s["budget_cut"], cut.len());
    assert_eq!(s["episodes"], lines.len() - cut.len(), "cut episodes are not scored");
    assert_eq!(s["complete"], false);
    let modes: u64 =
        s["failure_modes"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(modes, s["episodes"].as_u64().unwrap());

    // A larger budget finishes the run: the cut and the unstarted episodes run, the others not.
    seen.delay_ms.store(0, Ordering::SeqCst);
    let scored_before: Vec<String> = lines
        .iter()
        .filter(|l| l["stop_reason"] != "budget")
        .map(|l| l["episode_id"].as_str().unwrap().to_owned())
        .collect();
    let o = eval(&out, &[&args[..], &["--max-requests", "100000"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((s["episodes"].as_u64(), s["budget_cut"].as_u64()), (Some(10), Some(0)));
    let latest = latest(&out);
    assert_eq!(latest.len(), 10);
    assert!(latest.values().all(|l| l["error"].is_null()), "{latest:?}");
    let all = self::lines(&out);
    for id in &scored_before {
        assert_eq!(
            all.iter().filter(|l| l["episode_id"] == id.as_str()).count(),
            1,
            "{id} ran once"
        );
    }
}

#[test]
fn a_cost_budget_stops_sending_within_the_requests_in_flight() {
    let (url, seen) = stand_in();
    seen.delay_ms.store(10, Ordering::SeqCst);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let vlm = format!("{url}/v1");
    // gpt-4.1-mini's built-in price: $0.40 and $1.60 per million tokens. Each stand-in answer
    // reports 700 prompt and 30 completion tokens: 700 × 0.40e-6 + 30 × 1.60e-6 = $0.000328.
    // $0.003 is spent at the tenth answer (0.00328), so at most ten answers plus the four
    // requests in flight at that moment (--concurrency 4, one request per episode at a time).
    let o = eval(
        &out,
        &[
            "--reasoner",
            "openai",
            "--vlm-url",
            &vlm,
            "--vlm-model",
            "gpt-4.1-mini",
            "--tagger",
            "none",
            "--limit",
            "8",
            "--max-steps",
            "4",
            "--concurrency",
            "4",
            "--max-usd",
            "0.003",
        ],
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{stderr}");
    assert!(stderr.contains("stopped at the request budget"), "{stderr}");
    let chat = seen.chat.load(Ordering::SeqCst);
    assert!((10..=14).contains(&chat), "{chat} chat requests for a $0.003 budget");
    let s = summary(&out);
    assert!(s["budget_cut"].as_u64().unwrap() >= 1, "{s}");
}

#[test]
fn a_one_request_budget_cuts_the_episode_and_the_run_resumes() {
    let (url, seen) = stand_in();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let vlm = format!("{url}/v1");
    let args = ["--reasoner", "openai", "--vlm-url", &vlm, "--tagger", "none", "--limit", "3"];
    let budget = [&args[..], &["--max-steps", "2", "--concurrency", "1", "--max-requests", "1"]];
    let o = eval(&out, &budget.concat());
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("stopped at the request budget: 1 model-server requests"), "{stderr}");
    assert!(stderr.contains("1 more cut short"), "{stderr}");
    assert_eq!(seen.chat.load(Ordering::SeqCst), 1);
    let first = lines(&out);
    assert_eq!(first.len(), 1, "one episode, cut by the budget; no other starts");
    assert_eq!(first[0]["stop_reason"], "budget");

    let o = eval(&out, &[&args[..], &["--max-steps", "2"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["episodes"], 3);
    // The scored episodes' requests: all but the one the cut episode sent before its rerun.
    assert_eq!(
        s["totals"]["vlm_requests"].as_u64().unwrap(),
        seen.chat.load(Ordering::SeqCst) as u64 - 1
    );
}
