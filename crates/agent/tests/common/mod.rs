//! In-process stand-ins for a chat-completions server and a RAM service, scripted per test,
//! and a simulator observation to send. Shared by `tests/openai.rs`, `tests/ram.rs` and the
//! `http_backends` benchmark.

#![allow(
    dead_code,
    unreachable_pub,
    missing_docs,
    reason = "shared by test binaries, each uses a different part"
)]
#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use axum::body::Bytes;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use base64::Engine;
use rememnav_geometry::{CameraIntrinsics, Environment, Observation};
use rememnav_sim::{SceneRuntime, SimConfig, SimEnvironment, builtin};
use serde_json::{Value, json};

/// What the stand-in answers.
#[derive(Debug, Clone)]
pub enum Reply {
    /// A status and a JSON body.
    Json(u16, Value),
    /// A status, extra headers and a raw body.
    Raw(u16, Vec<(&'static str, String)>, String),
    /// Wait, then reply.
    After(Duration, Box<Reply>),
    /// Never answer (the connection stays open).
    Hang,
}

/// A chat completion with `content` and `finish_reason`.
pub fn completion(content: &str, finish_reason: &str) -> Reply {
    Reply::Json(
        200,
        json!({
            "id": "chatcmpl-1", "object": "chat.completion", "created": 1, "model": "stand-in",
            "choices": [{"index": 0, "logprobs": null, "finish_reason": finish_reason,
                "message": {"role": "assistant", "content": content, "refusal": null}}],
            "usage": {"prompt_tokens": 1000, "completion_tokens": 50, "total_tokens": 1050},
        }),
    )
}

/// A sensible answer to any of the four queries, from the schema name or the prompt text.
pub fn sensible(request: &Value) -> Reply {
    let name = request.pointer("/response_format/json_schema/name").and_then(Value::as_str);
    // The prompt text only when there is no schema name (the body holds megabytes of images).
    let kind = name.unwrap_or_else(|| {
        let text = request.pointer("/messages/1/content").map(Value::to_string).unwrap_or_default();
        if text.contains("red arrow") {
            "arrow_choice"
        } else if text.contains("really shows") {
            "target_verification"
        } else if text.contains("already been there") {
            "corrected_direction"
        } else {
            "navigate_decision"
        }
    });
    let answer = match kind {
        "arrow_choice" => json!({"rationale": "open floor", "action": 1}),
        "target_verification" => json!({"rationale": "not sure", "verified": false}),
        "corrected_direction" => json!({"rationale": "unexplored", "direction": 90}),
        _ => json!({"description": "a room with a door", "rationale": "the door",
                    "target_visible": false, "direction": 30}),
    };
    completion(&answer.to_string(), "stop")
}

/// A request as the stand-in saw it.
#[derive(Debug, Clone)]
pub struct Seen {
    pub path: String,
    /// The query string, without `?`.
    pub query: Option<String>,
    pub headers: HeaderMap,
    pub body: Value,
    pub raw_body: String,
    pub at: std::time::Instant,
}

type Responder = dyn Fn(&Value) -> Reply + Send + Sync;
type RawResponder = dyn Fn(&[u8]) -> Reply + Send + Sync;

/// How the fallback reply is chosen.
enum Fallback {
    /// From the body parsed as JSON (what the tests use).
    Parsed(Box<Responder>),
    /// From the raw bytes, never parsed (the benchmark: a stand-in that costs next to nothing).
    Raw(Box<RawResponder>),
}

struct Inner {
    queue: Mutex<VecDeque<Reply>>,
    seen: Mutex<Vec<Seen>>,
    fallback: Fallback,
    record: bool,
}

/// The schema names of the four queries, as the request bodies carry them.
const SCHEMA_NAMES: [&str; 4] =
    ["arrow_choice", "target_verification", "corrected_direction", "navigate_decision"];

/// The pre-serialised sensible answer to each of [`SCHEMA_NAMES`].
fn canned_replies() -> &'static [String; 4] {
    static REPLIES: OnceLock<[String; 4]> = OnceLock::new();
    REPLIES.get_or_init(|| {
        SCHEMA_NAMES.map(|name| {
            let request = json!({"response_format": {"json_schema": {"name": name}}});
            match sensible(&request) {
                Reply::Json(_, body) => body.to_string(),
                _ => unreachable!("sensible answers JSON"),
            }
        })
    })
}

/// [`sensible`] without parsing the body: the schema name is found by a substring search in
/// the last 64 KiB of the body (`response_format` comes after the messages), and the answer is
/// a pre-serialised string. For the benchmark, whose requests always carry a schema name;
/// without one it answers as to navigate.
pub fn sensible_raw(body: &[u8]) -> Reply {
    let tail = &body[body.len().saturating_sub(64 * 1024)..];
    let contains = |needle: &str| {
        let quoted = format!("\"{needle}\"");
        tail.windows(quoted.len()).any(|w| w == quoted.as_bytes())
    };
    let index = SCHEMA_NAMES.iter().position(|name| contains(name)).unwrap_or(3);
    Reply::Raw(
        200,
        vec![("content-type", "application/json".to_owned())],
        canned_replies()[index].clone(),
    )
}

/// A scripted HTTP server on 127.0.0.1 (a random port), serving every path.
#[derive(Clone)]
pub struct StandIn {
    inner: Arc<Inner>,
    pub addr: std::net::SocketAddr,
}

impl StandIn {
    /// Starts on the current runtime; queued replies first, then `fallback`.
    pub async fn start(fallback: impl Fn(&Value) -> Reply + Send + Sync + 'static) -> Self {
        Self::start_with(fallback, true).await
    }

    /// As [`StandIn::start`]; `record: false` keeps no request (for the benchmark).
    pub async fn start_with(
        fallback: impl Fn(&Value) -> Reply + Send + Sync + 'static,
        record: bool,
    ) -> Self {
        Self::start_inner(Fallback::Parsed(Box::new(fallback)), record).await
    }

    /// A stand-in that never parses a body: `fallback` sees the raw bytes, nothing is
    /// recorded (for the benchmark, so that the server's own work is next to nothing).
    pub async fn start_raw(fallback: impl Fn(&[u8]) -> Reply + Send + Sync + 'static) -> Self {
        Self::start_inner(Fallback::Raw(Box::new(fallback)), false).await
    }

    async fn start_inner(fallback: Fallback, record: bool) -> Self {
        let inner = Arc::new(Inner {
            queue: Mutex::new(VecDeque::new()),
            seen: Mutex::new(Vec::new()),
            fallback,
            record,
        });
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let app = axum::Router::new().fallback(handle).with_state(Arc::clone(&inner));
        tokio::spawn(async move { axum::serve(listener, app).await });
        Self { inner, addr }
    }

    pub fn url(&self) -> String {
        format!("http://{}", self.addr)
    }

    pub fn push(&self, reply: Reply) {
        self.inner.queue.lock().unwrap().push_back(reply);
    }

    pub fn seen(&self) -> Vec<Seen> {
        self.inner.seen.lock().unwrap().clone()
    }
}

async fn handle(
    State(inner): State<Arc<Inner>>,
    uri: axum::http::Uri,
    headers: HeaderMap,
    body: Bytes,
) -> Response {
    let parsed: Value = match (&inner.fallback, inner.record) {
        (Fallback::Raw(_), false) => Value::Null,
        _ => serde_json::from_slice(&body).unwrap_or(Value::Null),
    };
    let queued = inner.queue.lock().unwrap().pop_front();
    let reply = queued.unwrap_or_else(|| match &inner.fallback {
        Fallback::Parsed(fallback) => fallback(&parsed),
        Fallback::Raw(fallback) => fallback(&body),
    });
    if inner.record {
        inner.seen.lock().unwrap().push(Seen {
            path: uri.path().to_owned(),
            query: uri.query().map(str::to_owned),
            headers,
            body: parsed,
            raw_body: String::from_utf8_lossy(&body).into_owned(),
            at: std::time::Instant::now(),
        });
    }
    respond(reply).await
}

async fn respond(mut reply: Reply) -> Response {
    loop {
        match reply {
            Reply::After(d, next) => {
                tokio::time::sleep(d).await;
                reply = *next;
            }
            Reply::Hang => {
                tokio::time::sleep(Duration::from_hours(1)).await;
            }
            Reply::Json(status, body) => {
                return (StatusCode::from_u16(status).unwrap(), axum::Json(body)).into_response();
            }
            Reply::Raw(status, headers, body) => {
                let mut response = (StatusCode::from_u16(status).unwrap(), body).into_response();
                for (name, value) in headers {
                    response.headers_mut().insert(name, value.parse().unwrap());
                }
                return response;
            }
        }
    }
}

/// A port with nothing listening.
pub fn closed_port() -> u16 {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.local_addr().unwrap().port()
}

/// The decoded image of a data URL: (format, width, height).
pub fn decode_data_url(url: &str) -> (image::ImageFormat, u32, u32) {
    let (head, b64) = url.split_once(";base64,").unwrap();
    assert!(head.starts_with("data:image/"), "{head}");
    let bytes = base64::engine::general_purpose::STANDARD.decode(b64).unwrap();
    let format = image::guess_format(&bytes).unwrap();
    let img = image::load_from_memory(&bytes).unwrap();
    (format, img.width(), img.height())
}

pub fn sim_config() -> SimConfig {
    SimConfig {
        intrinsics: CameraIntrinsics::new(160, 120, 79f64.to_radians()).unwrap(),
        ..SimConfig::default()
    }
}

/// An environment on the first built-in episode of the first house (the scene built once).
pub fn environment() -> (SimEnvironment, String) {
    static CASE: OnceLock<(
        Arc<SceneRuntime>,
        rememnav_sim::Episode,
        Vec<rememnav_sim::GoalObject>,
    )> = OnceLock::new();
    let (runtime, episode, goals) = CASE.get_or_init(|| {
        let seed = builtin::SCENE_SEEDS[0];
        let scene = Arc::new(builtin::scene(seed).unwrap());
        let mut config = builtin::episode_config();
        config.per_scene = 2;
        let eps =
            rememnav_sim::generate_episodes(&builtin::scene_id(seed), &scene, &config).unwrap();
        let runtime = Arc::new(SceneRuntime::new(scene, &sim_config()).unwrap());
        let episode = eps.episodes[0].clone();
        let goals = eps.goals[&episode.object_category].clone();
        (runtime, episode, goals)
    });
    let env =
        SimEnvironment::new(Arc::clone(runtime), sim_config(), episode.clone(), goals).unwrap();
    (env, episode.object_category.as_str().to_owned())
}

/// The first observation of [`environment`], without the privileged channel (what a real
/// robot has).
pub fn observation() -> Observation {
    let (mut env, _) = environment();
    let mut obs = env.reset().unwrap();
    obs.privileged = None;
    obs
}

/// The first observation of the first built-in episode at `width`×`height` (built afresh, for
/// the benchmark at the paper's 640×480), without the privileged channel.
pub fn observation_at(width: u32, height: u32) -> Observation {
    let config = SimConfig {
        intrinsics: CameraIntrinsics::new(width, height, 79f64.to_radians()).unwrap(),
        ..SimConfig::default()
    };
    let seed = builtin::SCENE_SEEDS[0];
    let scene = Arc::new(builtin::scene(seed).unwrap());
    let mut episodes = builtin::episode_config();
    episodes.per_scene = 1;
    let eps = rememnav_sim::generate_episodes(&builtin::scene_id(seed), &scene, &episodes).unwrap();
    let runtime = Arc::new(SceneRuntime::new(scene, &config).unwrap());
    let episode = eps.episodes[0].clone();
    let goals = eps.goals[&episode.object_category].clone();
    let mut env = SimEnvironment::new(runtime, config, episode, &goals).unwrap();
    let mut obs = env.reset().unwrap();
    obs.privileged = None;
    obs
}
