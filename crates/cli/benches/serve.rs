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
//!     Every episode sends the same six observations, taken along a path through the first
//!     built-in house, so that each step sees a new pose. First one episode alone (its
//!     per-step breakdown is printed), then the step rate of 64 episodes stepped at once (one
//!     client thread each) against 64 × the rate of one. On a machine with few cores this is
//!     CPU-bound: each step JPEG-encodes the panorama and a view for the VLM and decodes six
//!     images; the service's CPU time per step is printed.
//!
//! `-- a` or `-- b` runs one part alone; `POOL=<MiB>` sets the service's `--buffer-pool-mib`
//! (e.g. `POOL=0` to compare without buffer reuse).

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs, reason = "benchmark")]

#[path = "../../../tests/common/mod.rs"]
mod common;

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use common::service::{JsonViews, Server, first_builtin_episode, json_step};
use rememnav_geometry::{Action, Environment, Observation, PolarAction, ViewLabel};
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

/// The first built-in episode's target and `n` observations along a path through its house:
/// each step turns to where the next observation's 30° view (the direction the stand-in VLM
/// always answers) looks at the most open floor, then walks 0.5 m, as an agent whose VLM chose
/// sensible directions would. (A path that ignores the answer sends the agent into views with
/// no navigable candidate, and every step takes the all-views fallback.)
fn trajectory(n: usize) -> (String, Vec<Observation>) {
    let sim = SimConfig::default();
    let (runtime, episode, goals) = first_builtin_episode(&sim);
    // Mean depth (no hit: 10 m) of the lower middle of the 30° view, where the floor ahead is.
    let openness = |obs: &Observation| {
        let depth = &obs.view(ViewLabel::Deg30).depth;
        let (w, h) = (depth.width(), depth.height());
        let mut sum = 0.0;
        let mut count = 0.0;
        for row in h * 55 / 100..h * 75 / 100 {
            for &d in &depth.row(row)[(w * 2 / 5) as usize..(w * 3 / 5) as usize] {
                sum += f64::from(if d > 0.0 { d } else { 10.0 });
                count += 1.0;
            }
        }
        sum / count
    };
    let replay = |actions: &[Action]| {
        let mut env =
            SimEnvironment::new(Arc::clone(&runtime), sim.clone(), episode.clone(), &goals)
                .unwrap();
        let mut obs = env.reset().unwrap();
        for action in actions {
            obs = env.step(action).unwrap().observation;
        }
        obs
    };
    let mut actions: Vec<Action> = Vec::new();
    let mut observations = Vec::new();
    while observations.len() < n {
        let (action, obs) = (-5..=5)
            .map(|k| {
                let r = if actions.is_empty() { 0.0 } else { 0.5 };
                let action = Action::Move(PolarAction::new(r, f64::from(k) * 0.3).unwrap());
                let obs = replay(&[actions.as_slice(), &[action]].concat());
                (action, obs)
            })
            .max_by(|a, b| openness(&a.1).total_cmp(&openness(&b.1)))
            .unwrap();
        actions.push(action);
        observations.push(obs);
    }
    (episode.object_category.as_str().to_owned(), observations)
}

fn median(mut v: Vec<f64>) -> f64 {
    rememnav_geometry::percentile(&mut v, 0.5)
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
    // `cargo bench -p rememnav --bench serve -- a` (or `-- b`) runs one part alone (e.g. under
    // a profiler).
    let args: Vec<String> = std::env::args().skip(1).collect();
    let only = |part: &str| args.iter().any(|a| a == part);
    if !only("b") {
        part_a();
    }
    if !only("a") {
        part_b();
    }
}

fn pool_args() -> Vec<&'static str> {
    match std::env::var("POOL") {
        Ok(p) => vec!["--buffer-pool-mib", p.leak()],
        Err(_) => vec![],
    }
}

fn part_a() {
    let server = Server::start(&pool_args(), &[]);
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
        &[
            &["--reasoner", "openai", "--vlm-url", &format!("{url}/v1"), "--tagger", "none"][..],
            &pool_args(),
        ]
        .concat(),
        &[],
    ));
    // Six observations along a path, sent in turn by every episode: each step is at a new pose,
    // as in an episode. (One observation sent over and over would leave the agent no unexplored
    // candidate after the first steps.)
    let (target, trajectory) = trajectory(6);
    let bodies: Vec<(String, Vec<u8>)> =
        trajectory.iter().map(|obs| common::service::multipart_step(obs, false, false)).collect();
    let bodies = Arc::new(bodies);
    let steps = u32::try_from(bodies.len()).unwrap();
    // → steps per second, service CPU ms per step, and the answers' `decision`s.
    let run = |episodes: usize| {
        let paths: Vec<String> = (0..episodes).map(|_| create(&server, &target, None)).collect();
        let cpu = cpu_seconds(server.child.id());
        let begun = Instant::now();
        let handles: Vec<_> = paths
            .into_iter()
            .map(|path| {
                let (server, bodies) = (Arc::clone(&server), Arc::clone(&bodies));
                std::thread::spawn(move || {
                    bodies
                        .iter()
                        .map(|(content_type, body)| {
                            let (status, reply) =
                                server.send("POST", &path, content_type, body, None);
                            assert_eq!(status, 200, "{}", String::from_utf8_lossy(&reply));
                            let reply: Value = serde_json::from_slice(&reply).unwrap();
                            reply["decision"].clone()
                        })
                        .collect::<Vec<Value>>()
                })
            })
            .collect();
        let timings: Vec<Value> = handles.into_iter().flat_map(|h| h.join().unwrap()).collect();
        let n = f64::from(steps) * episodes as f64;
        let rate = n / begun.elapsed().as_secs_f64();
        (rate, (cpu_seconds(server.child.id()) - cpu) / n * 1e3, timings)
    };
    // A warm-up round first, as a service that has been running a while: the first steps of a
    // fresh service allocate its reused buffers (--buffer-pool-mib) and the model connections.
    run(64);
    let (single, single_cpu, decisions) = run(1);
    // A module that did not run is absent from `timings_ms`: 0.
    let column = |key: &str| {
        median(decisions.iter().map(|d| d["timings_ms"][key].as_f64().unwrap_or(0.0)).collect())
    };
    let fallback = decisions
        .iter()
        .filter(|d| d["fallbacks"].as_array().is_some_and(|f| !f.is_empty()))
        .count();
    let service = column("service");
    let model = column("navigate") + column("selection") + column("verification");
    println!(
        "(b) one episode alone, medians per step: {:.1} ms end to end = receiving {:.1} + \
         service {service:.1} (model queries {model:.1}, of which 400 is the stand-in's delay; \
         decode {:.1}; sampling {:.1}; drawing {:.1}) + the rest (client, loopback); {fallback} of \
         {} steps fell back to another view",
        1e3 / single,
        column("receive"),
        column("decode"),
        column("sampling"),
        column("drawing"),
        decisions.len(),
    );
    // Fewer episodes first: while the cores keep up, the rate scales with the episodes.
    for episodes in [8, 16] {
        let (rate, cpu, _) = run(episodes);
        println!(
            "(b) {episodes} episodes: {rate:.1} steps/s = {:.3} × {episodes} × single; service \
             CPU per step {cpu:.1} ms",
            rate / (episodes as f64 * single),
        );
    }
    let (many, many_cpu, _) = run(64);
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    println!(
        "(b) 200 ms VLM stand-in, two calls per step: 1 episode {single:.2} steps/s, 64 episodes \
         {many:.1} steps/s = {:.3} × 64 × single (target ≥ 0.9); service CPU per step \
         {single_cpu:.1} ms alone, {many_cpu:.1} ms with 64 in flight, on {cores} cores: 0.9 × \
         64 × single needs ≈ {:.1} cores at that CPU per step",
        many / (64.0 * single),
        0.9 * 64.0 * single * many_cpu / 1e3,
    );
}
