//! `rememnav serve`'s overhead and concurrency (`cargo bench -p rememnav --bench serve`).
//!
//! The release binary runs on a free loopback port; this process is the client, on the same
//! cores. Step bodies are encoded once before timing (the client's own encoding is not the
//! service's cost).
//!
//! (a) Service overhead per step, no model time: the oracle reasoner and tagger (no HTTP), six
//!     640×480 views (as JSON with base64: colour as PNG or JPEG q90, depth as float32 or 16-bit
//!     PNG millimetres, instance ids as uint32; and as multipart raw arrays), one episode
//!     stepped in turn. Printed: the end-to-end request time (median of 60, after 5 warm-up
//!     steps; it includes the client's upload on the same cores), and from the answers'
//!     `timings_ms`: `service` (what the 20 ms limit covers: decode six images, run the step,
//!     build the answer) = `decode` (JSON, base64, images) + `decision` + the answer, and
//!     `receive` (reading the body off the loopback connection).
//! (b) Concurrency: the VLM reasoner against a stand-in chat server answering every request
//!     after 200 ms (`--tagger none`: two VLM calls per step), views as multipart raw arrays.
//!     The step rate of 64
//!     episodes stepped at once (one client thread each, 6 steps) against 64 × the rate of one.
//!     On a machine with few cores this is CPU-bound: each step JPEG-encodes the panorama and a
//!     view for the VLM and decodes six images; the CPU time per step is printed.

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs, reason = "benchmark")]

#[path = "../tests/common/mod.rs"]
mod common;

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use common::service::{JsonViews, Server, first_builtin_episode, json_step};
use rememnav_geometry::{Environment, Observation};
use rememnav_sim::{SimConfig, SimEnvironment};
use serde_json::{Value, json};

/// The first observation of the first built-in episode (640×480) as a JSON step body, the
/// episode's target and instance categories, and the observation.
fn first_step(encoding: JsonViews) -> (Value, String, Vec<String>, Observation) {
    let sim = SimConfig::default();
    let (runtime, episode, goals) = first_builtin_episode(&sim);
    let mut env = SimEnvironment::new(runtime, sim, episode.clone(), &goals).unwrap();
    let obs = env.reset().unwrap();
    let categories = obs.privileged.as_ref().unwrap().instance_categories.as_ref().clone();
    let body = json_step(&obs, encoding, false);
    (body, episode.object_category.as_str().to_owned(), categories, obs)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// CPU seconds of process `pid` (user + system) from `/proc/<pid>/stat`; 0 where there is none.
fn cpu_seconds(pid: u32) -> f64 {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else { return 0.0 };
    let Some((_, rest)) = stat.rsplit_once(')') else { return 0.0 };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

/// Creates an episode; returns its step path.
fn create(server: &Server, target: &str, categories: Option<&[String]>) -> String {
    let mut body = json!({"target": target, "config": {"max_steps": 100_000}});
    if let Some(c) = categories {
        body["instance_categories"] = json!(c);
    }
    let (status, created) = server.call("POST", "/v1/episodes", Some(&body), None);
    assert_eq!(status, 201, "{created}");
    format!("/v1/episodes/{}/step", created["episode_id"].as_str().unwrap())
}

/// Medians of: end-to-end ms, and the answers' `receive`, `decode`, `decision` and `service` ms.
fn overhead(
    server: &Server,
    (content_type, body): (&str, &[u8]),
    target: &str,
    categories: &[String],
) -> [f64; 5] {
    let mut path = create(server, target, Some(categories));
    let mut columns: [Vec<f64>; 5] = Default::default();
    for i in 0..65 {
        let begun = Instant::now();
        let (status, reply) = server.send("POST", &path, content_type, body, None);
        let ms = begun.elapsed().as_secs_f64() * 1e3;
        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&reply));
        let reply: Value = serde_json::from_slice(&reply).unwrap();
        if i >= 5 {
            columns[0].push(ms);
            for (column, key) in
                columns[1..].iter_mut().zip(["receive", "decode", "decision", "service"])
            {
                column.push(reply["decision"]["timings_ms"][key].as_f64().unwrap());
            }
        }
        if reply["done"].as_bool().unwrap() {
            path = create(server, target, Some(categories));
        }
    }
    columns.map(median)
}

fn main() {
    // `cargo bench -p rememnav --bench serve -- b` runs part (b) alone (e.g. under a profiler).
    let only_b = std::env::args().skip(1).any(|a| a == "b");
    if !only_b {
        part_a();
    }
    part_b();
}

fn part_a() {
    let server = Server::start(&[], &[]);
    for (jpeg, png_depth) in [(false, false), (true, false), (true, true)] {
        let (body, target, categories, _) =
            first_step(JsonViews { jpeg, png_depth, semantics: true });
        let body = body.to_string().into_bytes();
        let [total, receive, decode, decision, service] =
            overhead(&server, ("application/json", &body), &target, &categories);
        println!(
            "(a) service overhead per step, oracle, six 640×480 views as JSON ({} colour, {} \
             depth, base64; {:.1} MB): medians: service {service:.1} ms (decode {decode:.1} + \
             decision {decision:.1} + answer; limit 20 ms), receiving the body {receive:.1} ms, \
             {total:.1} ms end to end",
            if jpeg { "JPEG" } else { "PNG" },
            if png_depth { "16-bit PNG" } else { "float32" },
            body.len() as f64 / 1e6,
        );
    }
    let (_, target, categories, obs) =
        first_step(JsonViews { jpeg: false, png_depth: false, semantics: true });
    let (content_type, body) = common::service::multipart_step(&obs, true, false);
    let [total, receive, decode, decision, service] =
        overhead(&server, (&content_type, &body), &target, &categories);
    println!(
        "(a) service overhead per step, oracle, six 640×480 views as multipart raw arrays (RGB8, \
         float32 depth, uint32 ids; {:.1} MB): medians: service {service:.1} ms (decode \
         {decode:.1} + decision {decision:.1} + answer; limit 20 ms), receiving the body \
         {receive:.1} ms, {total:.1} ms end to end",
        body.len() as f64 / 1e6,
    );
}

fn part_b() {
    let (url, seen) = common::stand_in::stand_in();
    seen.delay_ms.store(200, Ordering::SeqCst);
    let server = Arc::new(Server::start(
        &["--reasoner", "openai", "--vlm-url", &format!("{url}/v1"), "--tagger", "none"],
        &[],
    ));
    let (_, target, _, obs) =
        first_step(JsonViews { jpeg: false, png_depth: false, semantics: false });
    let (content_type, body) = common::service::multipart_step(&obs, false, false);
    let (content_type, body) = (Arc::new(content_type), Arc::new(body));
    let steps = 6u32;
    let run = |episodes: usize| {
        let paths: Vec<String> = (0..episodes).map(|_| create(&server, &target, None)).collect();
        let cpu = cpu_seconds(server.child.id());
        let begun = Instant::now();
        let handles: Vec<_> = paths
            .into_iter()
            .map(|path| {
                let (server, body, content_type) =
                    (Arc::clone(&server), Arc::clone(&body), Arc::clone(&content_type));
                std::thread::spawn(move || {
                    for _ in 0..steps {
                        let (status, reply) =
                            server.send("POST", &path, &content_type, &body, None);
                        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&reply));
                    }
                })
            })
            .collect();
        for h in handles {
            h.join().unwrap();
        }
        let n = f64::from(steps) * episodes as f64;
        let rate = n / begun.elapsed().as_secs_f64();
        (rate, (cpu_seconds(server.child.id()) - cpu) / n * 1e3)
    };
    let (single, single_cpu) = run(1);
    let (many, many_cpu) = run(64);
    println!(
        "(b) 200 ms VLM stand-in, two calls per step: 1 episode {single:.2} steps/s, 64 episodes \
         {many:.1} steps/s = {:.3} × 64 × single (target ≥ 0.9); service CPU per step {single_cpu:.1} \
         ms alone, {many_cpu:.1} ms with 64 in flight, on {} cores",
        many / (64.0 * single),
        std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
    );
}
