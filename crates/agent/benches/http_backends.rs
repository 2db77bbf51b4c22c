//! The HTTP backends' client cost and concurrency, against an in-process stand-in server.
//!
//! Both parts run the stand-in in `sensible_raw` mode (`tests/common`): it reads each body as
//! bytes, finds the schema name by a substring search in the body's last 64 KiB and answers a
//! pre-serialised completion, so it parses no megabyte of JSON and its own work is next to
//! nothing. It runs on its own single-threaded Tokio runtime on its own thread (like a server
//! process), but on the same machine and cores as the client.
//!
//! (a) Client overhead per decision step (a step = tile the panorama, `navigate` with it,
//!     `select_action` with one 640×480 view; default `OpenAiConfig`: JPEG quality 85,
//!     panorama 1940×970 sent as drawn), against a stand-in that answers at once. Printed:
//!     * the end-to-end step time (median and min of 60 steps, after 5 warm-up steps): the
//!       client's whole work *plus* two loopback HTTP round trips and the stand-in's (tiny)
//!       work, so it is an upper bound of the client's overhead;
//!     * its parts measured alone in the same process, median of 60: tiling, JPEG encoding of
//!       the panorama and of the view in one pass on one thread (the agent's own encoder,
//!       `src/jpeg`, compiled into this bench: the CPU work; the client itself splits an image
//!       of ≥ 512 K pixels — here the panorama — into strips encoded on up to 4 threads when no
//!       other encoding is running, as here, so its wall time is shorter),
//!       base64 of both. The rest of the step (request building, HTTP on loopback, response
//!       parsing, the stand-in) is roughly the difference, less what the strips save;
//!     * for comparison, jpeg-encoder 0.7.1 (the encoder the agent used before) on the same
//!       panorama at the same quality, one thread, median of 60.
//! (b) Step rate with 32 episodes in flight vs 1, against the stand-in answering each request
//!     after 200 ms (each step = navigate + select-action = two requests, 10 steps per
//!     episode, all episodes started at once), and the ratio to 32 × the single rate. Episodes
//!     run as `rememnav eval` runs them: one thread per episode, `block_on` on a shared 2-worker
//!     runtime that drives the connections.
//!
//! `cargo bench -p rememnav-agent --bench http_backends`

#![allow(
    clippy::unwrap_used,
    clippy::print_stdout,
    clippy::too_many_lines,
    missing_docs,
    reason = "benchmark"
)]

#[path = "../tests/common/mod.rs"]
mod common;
// The agent's encoder is crate-private; the bench compiles its own copy of the module (its
// unit tests come along, unused).
#[path = "../src/jpeg/mod.rs"]
#[allow(dead_code, unused_imports, reason = "only `encode` is benchmarked")]
mod jpeg;

use std::sync::Arc;
use std::time::{Duration, Instant};

use base64::Engine;
use common::{Reply, StandIn, sensible_raw};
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

/// A raw-mode stand-in on its own thread and single-threaded runtime; answers after `delay`.
fn stand_in(delay: Duration) -> String {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        runtime.block_on(async move {
            let server = StandIn::start_raw(move |body| {
                let reply = sensible_raw(body);
                if delay.is_zero() { reply } else { Reply::After(delay, Box::new(reply)) }
            })
            .await;
            tx.send(server.url()).unwrap();
            std::future::pending::<()>().await;
        });
    });
    rx.recv().unwrap()
}

/// CPU seconds (user + system) this process has used so far, from `/proc/self/stat` (0 where
/// there is none).
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    // Fields after the command name (which is in parentheses and may hold spaces).
    let Some(rest) = stat.rsplit_once(')').map(|(_, rest)| rest) else { return 0.0 };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|f| f.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the line, 12 and 13 after the name; 100 Hz.
    (ticks(11) + ticks(12)) / 100.0
}

fn median(mut times: Vec<f64>) -> (f64, f64) {
    (rememnav_geometry::percentile(&mut times, 0.5), rememnav_geometry::percentile(&mut times, 0.0))
}

/// Milliseconds of `f`, median over `n` runs.
fn time_ms(n: usize, mut f: impl FnMut()) -> f64 {
    median(
        (0..n)
            .map(|_| {
                let begin = Instant::now();
                f();
                begin.elapsed().as_secs_f64() * 1e3
            })
            .collect(),
    )
    .0
}

/// The agent's JPEG of `rgb`, one thread.
fn ours(rgb: &rememnav_geometry::RgbImage, quality: u8) -> Vec<u8> {
    let mut out = Vec::with_capacity(rgb.as_slice().len() / 2);
    jpeg::encode(&mut out, rgb.as_slice().as_flattened(), rgb.width(), rgb.height(), quality, 1)
        .unwrap();
    out
}

/// jpeg-encoder's JPEG of `rgb`.
fn jpeg_encoder(rgb: &rememnav_geometry::RgbImage, quality: u8) -> Vec<u8> {
    let mut out = Vec::with_capacity(rgb.as_slice().len() / 2);
    jpeg_encoder::Encoder::new(&mut out, quality)
        .encode(
            rgb.as_slice().as_flattened(),
            u16::try_from(rgb.width()).unwrap(),
            u16::try_from(rgb.height()).unwrap(),
            jpeg_encoder::ColorType::Rgb,
        )
        .unwrap();
    out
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

    // (a) Client overhead, end to end against an instant stand-in ...
    let url = stand_in(Duration::ZERO);
    let (overhead_ms, min_ms) = runtime.block_on(async {
        let r = reasoner(&url);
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
        median(times)
    });
    // ... and its parts alone.
    let quality = OpenAiConfig::default().jpeg_quality;
    let views = inputs.obs.views.each_ref().map(|v| v.rgb.get());
    let panorama = draw::tile_panorama(views, draw::PANORAMA_GAP_PX, true).unwrap();
    let view = inputs.obs.views[0].rgb.get();
    let tile_ms = time_ms(60, || {
        std::hint::black_box(draw::tile_panorama(views, draw::PANORAMA_GAP_PX, true).unwrap());
    });
    let pano_ms = time_ms(60, || {
        std::hint::black_box(ours(&panorama, quality));
    });
    let view_ms = time_ms(60, || {
        std::hint::black_box(ours(view, quality));
    });
    let reference_ms = time_ms(60, || {
        std::hint::black_box(jpeg_encoder(&panorama, quality));
    });
    let (pano_jpeg, view_jpeg) = (ours(&panorama, quality), ours(view, quality));
    let reference_kb = jpeg_encoder(&panorama, quality).len() / 1000;
    let base64_ms = time_ms(60, || {
        let b64 = base64::engine::general_purpose::STANDARD;
        std::hint::black_box((b64.encode(&pano_jpeg), b64.encode(&view_jpeg)));
    });
    let parts = tile_ms + pano_ms + view_ms + base64_ms;
    println!(
        "(a) client overhead per decision step ({}×{} panorama, {}×{} view, JPEG q{quality}): \
         median {overhead_ms:.2} ms, min {min_ms:.2} ms end to end against an instant \
         non-parsing stand-in (limit 15 ms)",
        panorama.width(),
        panorama.height(),
        view.width(),
        view.height(),
    );
    println!(
        "    parts alone, one thread (medians): tile {tile_ms:.2} ms + JPEG panorama {pano_ms:.2} \
         ms ({} KB) + JPEG view {view_ms:.2} ms ({} KB) + base64 {base64_ms:.2} ms = \
         {parts:.2} ms; step − parts = {:.2} ms (the client encodes the panorama in strips on \
         {} threads)",
        pano_jpeg.len() / 1000,
        view_jpeg.len() / 1000,
        overhead_ms - parts,
        std::thread::available_parallelism().map_or(1, std::num::NonZero::get).min(4),
    );
    println!(
        "    JPEG panorama, one thread: ours {pano_ms:.2} ms ({} KB), jpeg-encoder 0.7.1 \
         {reference_ms:.2} ms ({reference_kb} KB): {:.2}× faster",
        pano_jpeg.len() / 1000,
        reference_ms / pano_ms,
    );

    // (b) Concurrency against a 200 ms server.
    let url = stand_in(Duration::from_millis(200));
    // As `rememnav eval` runs them: one OS thread per episode in flight, each driving its episode
    // with `block_on` on the shared runtime, whose two workers drive every connection and timer
    // (CPU work of one episode, such as JPEG encoding, never stalls another's I/O).
    let r = Arc::new(runtime.block_on(async { reasoner(&url) }));
    let steps = 10u32;
    let run = |episodes: u32| {
        let (begin, cpu) = (Instant::now(), cpu_seconds());
        std::thread::scope(|scope| {
            for _ in 0..episodes {
                let (r, inputs, handle) = (Arc::clone(&r), Arc::clone(&inputs), runtime.handle());
                scope.spawn(move || {
                    handle.block_on(async {
                        for s in 0..steps {
                            step(&r, &inputs, s).await;
                        }
                    });
                });
            }
        });
        let n = f64::from(episodes * steps);
        (n / begin.elapsed().as_secs_f64(), (cpu_seconds() - cpu) / n * 1e3)
    };
    let (single, single_cpu) = run(1);
    let (many, many_cpu) = run(32);
    let ratio = many / (32.0 * single);
    println!(
        "(b) step rate, 200 ms server: 1 episode {single:.3} steps/s, 32 episodes {many:.2} steps/s \
         = {ratio:.3} × 32 × single (target ≥ 0.9); CPU per step (client and stand-in) \
         {single_cpu:.1} ms alone, {many_cpu:.1} ms with 32 in flight"
    );
}
