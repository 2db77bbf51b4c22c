//! The HTTP backends' client cost and concurrency, against an in-process stand-in server.
//!
//! (a) Client overhead per decision step: tiling the panorama, encoding the images sent
//!     (panorama + one 640×480 view, JPEG), building and sending the two requests (navigate,
//!     select-action) and parsing the answers, against a stand-in that answers at once (so the
//!     figure also holds the loopback round trips and the stand-in's own JSON parsing).
//! (b) Step rate with 32 episodes in flight vs 1, against a stand-in that answers each request
//!     after 200 ms (a step = navigate + select-action = two requests), and the ratio to 32×.
//!
//! `cargo bench -p rememnav-agent --bench http_backends`

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs, reason = "benchmark")]

#[path = "../tests/common/mod.rs"]
mod common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{Reply, StandIn, sensible};
use rememnav_agent::openai::{OpenAiConfig, OpenAiReasoner};
use rememnav_agent::sampling::Candidate;
use rememnav_agent::{
    ActionMode, HttpPolicy, NavigateRequest, QueryContext, Reasoner, SelectActionRequest, ViewTags,
};
use rememnav_geometry::{LazyRgbImage, Observation, Pixel, PolarAction, ViewLabel, draw};

struct Inputs {
    obs: Observation,
    tags: Vec<ViewTags>,
    candidates: Vec<Candidate>,
}

/// One decision step's client work: tile, navigate, select.
async fn step(reasoner: &OpenAiReasoner, inputs: &Inputs, step: u32) {
    let obs = &inputs.obs;
    let panorama = LazyRgbImage::ready(
        draw::tile_panorama(obs.views.each_ref().map(|v| v.rgb.get()), draw::PANORAMA_GAP_PX, true)
            .unwrap(),
    );
    let context = QueryContext { episode_seed: 0, step };
    let nav = NavigateRequest {
        context,
        observation: obs,
        panorama: &panorama,
        tags: Some(&inputs.tags),
        target: "bed",
    };
    let answer = reasoner.navigate(&nav).await.unwrap();
    let select = SelectActionRequest {
        context,
        observation: obs,
        view: answer.direction,
        annotated: &obs.view(answer.direction).rgb,
        candidates: &inputs.candidates,
        target: "bed",
        mode: ActionMode::Explore,
    };
    reasoner.select_action(&select).await.unwrap();
}

fn reasoner(url: &str) -> OpenAiReasoner {
    let config = OpenAiConfig {
        base_url: format!("{url}/v1"),
        http: HttpPolicy { max_concurrency: 64, ..HttpPolicy::default() },
        ..OpenAiConfig::default()
    };
    OpenAiReasoner::with_api_key(config, None).unwrap()
}

fn main() {
    let runtime =
        tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let obs = common::observation_at(640, 480);
    let inputs = Arc::new(Inputs {
        tags: ViewLabel::ALL
            .map(|view| ViewTags { view, tags: vec!["door".into(), "lamp".into()], usage: None })
            .to_vec(),
        candidates: (1..=6)
            .map(|number| Candidate {
                number,
                action: PolarAction { r_m: 1.5, theta_rad: 0.1 * f64::from(number) },
                free_distance_m: 2.0,
                explored: false,
                end_pixel: Pixel { u: 90.0 * f64::from(number), v: 400.0 },
            })
            .collect(),
        obs,
    });

    // (a) Client overhead.
    let (overhead_ms, min_ms) = runtime.block_on(async {
        let server = StandIn::start_with(sensible, false).await;
        let r = reasoner(&server.url());
        for i in 0..5 {
            step(&r, &inputs, i).await;
        }
        let n = 60;
        let mut times = Vec::with_capacity(n);
        for i in 0..n {
            let begin = Instant::now();
            step(&r, &inputs, i as u32).await;
            times.push(begin.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        (times[n / 2], times[0])
    });
    println!(
        "client overhead per decision step (tile + JPEG panorama and view + 2 requests + parse, \
         640×480 views): median {overhead_ms:.2} ms, min {min_ms:.2} ms (limit 15 ms)"
    );

    // (b) Concurrency against a 200 ms server.
    let (single, many) = runtime.block_on(async {
        let server = StandIn::start_with(
            |request| Reply::After(Duration::from_millis(200), Box::new(sensible(request))),
            false,
        )
        .await;
        let r = Arc::new(reasoner(&server.url()));
        let steps = 5u32;
        let run = |episodes: u32| {
            let r = Arc::clone(&r);
            let inputs = Arc::clone(&inputs);
            async move {
                let begin = Instant::now();
                let tasks: Vec<_> = (0..episodes)
                    .map(|_| {
                        let r = Arc::clone(&r);
                        let inputs = Arc::clone(&inputs);
                        tokio::spawn(async move {
                            for s in 0..steps {
                                step(&r, &inputs, s).await;
                            }
                        })
                    })
                    .collect();
                for t in tasks {
                    t.await.unwrap();
                }
                f64::from(episodes * steps) / begin.elapsed().as_secs_f64()
            }
        };
        let single = run(1).await;
        let many = run(32).await;
        (single, many)
    });
    let ratio = many / (32.0 * single);
    println!(
        "step rate, 200 ms server: 1 episode {single:.3} steps/s, 32 episodes {many:.2} steps/s \
         = {ratio:.3} × 32 × single (target ≥ 0.9)"
    );
}
