//! `rememnav serve` end to end: the binary on a free loopback port, driven over HTTP by a
//! simulator in this process. The oracle reasoner reaches the same actions as the in-process
//! loop; bad requests get their status codes and named fields; auth on and off; concurrent
//! episodes; a step while one runs; backend failures as 502/504; SIGTERM finishes recordings.
//! And clients that misbehave: stalled and half-sent requests, idle connections, the
//! connection cap, file descriptors nearly exhausted, SIGTERM with a stalled client, image
//! bombs and the decoding budget, poses that overflow, oversized fields, the bearer scheme in
//! any case, and a `/metrics` label set that random paths cannot grow.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod common;
#[path = "common/contract.rs"]
mod contract;

use common::service::{JsonViews, Server, b64, first_builtin_episode, json_step};

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::Ordering;
use std::sync::{Arc, OnceLock};
use std::time::Duration;
use std::time::Instant;

use rememnav_agent::oracle::{OracleConfig, OracleReasoner, OracleTagger};
use rememnav_agent::{Agent, AgentConfig, run_episode};
use rememnav_geometry::{Action, CameraIntrinsics, Environment, Observation};
use rememnav_sim::{SceneRuntime, SimConfig, SimEnvironment};
use serde_json::{Value, json};

const TOKEN: &str = "serve-test-token-4b1f";

/// Starts the service with every answer checked against the `OpenAPI` document.
fn start(args: &[&str], env: &[(&str, &str)]) -> Server {
    common::service::ANSWER_CHECK.get_or_init(|| contract::check);
    Server::start(args, env)
}

/// [`start`] with at most `max_fds` open file descriptors.
fn start_with_fd_limit(max_fds: u32, args: &[&str]) -> Server {
    common::service::ANSWER_CHECK.get_or_init(|| contract::check);
    Server::start_with_fd_limit(max_fds, args)
}

fn sim_config() -> SimConfig {
    SimConfig {
        intrinsics: CameraIntrinsics::new(160, 120, 79f64.to_radians()).unwrap(),
        max_steps: 12,
        ..SimConfig::default()
    }
}

/// A fresh environment on the first built-in episode of the first house (the scene built once).
fn environment() -> (SimEnvironment, String) {
    type Case = (Arc<SceneRuntime>, rememnav_sim::Episode, Vec<rememnav_sim::GoalObject>);
    static CASE: OnceLock<Case> = OnceLock::new();
    let (runtime, episode, goals) = CASE.get_or_init(|| first_builtin_episode(&sim_config()));
    let env =
        SimEnvironment::new(Arc::clone(runtime), sim_config(), episode.clone(), goals).unwrap();
    (env, episode.object_category.as_str().to_owned())
}

/// What a step body's views are to a plain `serde_json` parse (for comparing error messages).
#[derive(Debug, serde::Deserialize)]
struct Probe {
    #[allow(dead_code, reason = "only the error matters")]
    views: Vec<ProbeView>,
}

#[derive(Debug, serde::Deserialize)]
struct ProbeView {
    #[allow(dead_code, reason = "only the error matters")]
    label: i64,
}

/// The wire form of `obs`: PNG colour, float32 depth, the step number, and the instance ids
/// when `semantics`.
fn step_body(obs: &Observation, semantics: bool) -> Value {
    json_step(obs, JsonViews { jpeg: false, png_depth: false, semantics }, true)
}

/// Creates an episode for `obs`'s house (the test camera and `obs`'s instance categories, for the
/// oracle) with `target` and the fields of `extra`; returns its id.
fn create_episode(
    server: &Server,
    target: &str,
    obs: &Observation,
    extra: &Value,
    token: Option<&str>,
) -> String {
    let categories = obs.privileged.as_ref().unwrap().instance_categories.as_ref().clone();
    let mut body = json!({"target": target, "camera": camera(), "instance_categories": categories});
    for (key, value) in extra.as_object().unwrap() {
        body[key] = value.clone();
    }
    let (status, created) = server.call("POST", "/v1/episodes", Some(&body), token);
    assert_eq!(status, 201, "{created}");
    created["episode_id"].as_str().unwrap().to_owned()
}

fn camera() -> Value {
    let c = sim_config();
    json!({"width_px": 160, "height_px": 120, "hfov_rad": c.intrinsics.hfov_rad()})
}

/// The in-process loop's actions on the test episode with the oracle (seed 0, episode seed 7).
fn in_process_actions(max_steps: u32) -> Vec<Action> {
    let oracle = OracleConfig::with_seed(0);
    let config = AgentConfig { max_steps, ..AgentConfig::default() };
    let mut agent = Agent::new(
        config,
        Arc::new(OracleReasoner::new(oracle).unwrap()),
        Some(Arc::new(OracleTagger::new(oracle).unwrap())),
    )
    .unwrap();
    let (mut env, target) = environment();
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let run = runtime.block_on(run_episode(&mut agent, &mut env, &target, 7, |_, _| {})).unwrap();
    run.records.iter().map(|r| r.action).collect()
}

fn action_of(reply: &Value) -> Action {
    match reply["action"]["type"].as_str().unwrap() {
        "stop" => Action::Stop,
        "move" => Action::Move(rememnav_geometry::PolarAction {
            r_m: reply["action"]["r_m"].as_f64().unwrap(),
            theta_rad: reply["action"]["theta_rad"].as_f64().unwrap(),
        }),
        other => panic!("action type {other}"),
    }
}

/// Drives the test episode through `server`; returns the actions and the episode id.
fn drive(
    server: &Server,
    max_steps: u32,
    record: bool,
    token: Option<&str>,
) -> (Vec<Action>, String) {
    let (mut env, target) = environment();
    let mut obs = env.reset().unwrap();
    let extra = json!({"episode_seed": 7, "config": {"max_steps": max_steps}, "record": record});
    let id = create_episode(server, &target, &obs, &extra, token);
    let mut actions = Vec::new();
    loop {
        let (status, reply) = server.call(
            "POST",
            &format!("/v1/episodes/{id}/step"),
            Some(&step_body(&obs, true)),
            token,
        );
        assert_eq!(status, 200, "{reply}");
        assert_eq!(reply["step"], obs.step);
        let action = action_of(&reply);
        actions.push(action);
        if reply["done"].as_bool().unwrap() {
            break;
        }
        let result = env.step(&action).unwrap();
        obs = result.observation;
        if result.done {
            break;
        }
    }
    (actions, id)
}

#[test]
fn an_episode_over_http_takes_the_in_process_loops_actions_and_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let record_dir = dir.path().join("rec");
    let server = start(&["--record-dir", record_dir.to_str().unwrap()], &[]);
    let expected = in_process_actions(12);
    let (actions, id) = drive(&server, 12, true, None);
    assert_eq!(actions, expected, "the service's actions differ from the in-process loop's");
    assert!(actions.len() >= 2, "a one-step episode proves little: {actions:?}");
    // The state shows the steps, the memory and the goal buffer.
    let (status, state) = server.call("GET", &format!("/v1/episodes/{id}"), None, None);
    assert_eq!(status, 200, "{state}");
    assert_eq!(state["steps"], actions.len());
    assert_eq!(state["done"], true);
    assert!(state["memory"]["len"].as_u64().unwrap() >= 1, "{state}");
    assert_eq!(
        state["memory"]["nodes"].as_array().unwrap().len() as u64,
        state["memory"]["len"].as_u64().unwrap()
    );
    // The episode is over: another step is a conflict; a retry of the last step repeats it.
    let (mut env, _) = environment();
    let obs = env.reset().unwrap();
    let mut body = step_body(&obs, true);
    body["step"] = json!(actions.len() + 3);
    let (status, err) = server.call("POST", &format!("/v1/episodes/{id}/step"), Some(&body), None);
    assert_eq!((status, err["error"]["code"].as_str()), (409, Some("episode_over")), "{err}");
    // The recording was finished when the episode ended (no partial file left).
    let files: Vec<String> = std::fs::read_dir(&record_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files, vec![format!("{id}.mcap")]);
    let bytes = std::fs::read(record_dir.join(format!("{id}.mcap"))).unwrap();
    assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
    assert_eq!(&bytes[bytes.len() - 8..], b"\x89MCAP0\r\n", "the recording is not finished");
    // Metrics count the steps.
    let (status, text) = server.raw("GET", "/metrics", b"", None);
    let text = String::from_utf8(text).unwrap();
    assert_eq!(status, 200);
    assert!(text.contains(&format!("rememnav_steps_total {}\n", actions.len())), "{text}");
    assert!(
        text.contains("route=\"/v1/episodes/{id}/step\",method=\"POST\",status=\"200\""),
        "{text}"
    );
    // Deleting ends it; the id is then unknown.
    assert_eq!(server.call("DELETE", &format!("/v1/episodes/{id}"), None, None).0, 200);
    assert_eq!(server.call("GET", &format!("/v1/episodes/{id}"), None, None).0, 404);
}

#[test]
fn a_multipart_step_with_raw_arrays_decides_as_the_json_one() {
    let server = start(&[], &[]);
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let create = || {
        let id = create_episode(&server, &target, &obs, &json!({"episode_seed": 3}), None);
        format!("/v1/episodes/{id}/step")
    };
    let (json_path, multipart_path) = (create(), create());
    let (status, from_json) = server.call("POST", &json_path, Some(&step_body(&obs, true)), None);
    assert_eq!(status, 200, "{from_json}");
    let (content_type, body) = common::service::multipart_step(&obs, true, true);
    let (status, bytes) = server.send("POST", &multipart_path, &content_type, &body, None);
    let from_multipart: Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(status, 200, "{from_multipart}");
    assert_eq!(from_multipart["action"], from_json["action"]);
    assert_eq!(
        from_multipart["decision"]["final_direction"],
        from_json["decision"]["final_direction"]
    );
    // A reference to a part that is not there names the field; no `request` part is refused.
    let (content_type, body) = common::service::multipart(&[(
        "request",
        br#"{"pose": {"x": 0, "y": 0, "z": 0, "yaw_rad": 0}, "views": [{"label": 30, "rgb": {"data": {"part": "nope"}}, "depth": {"encoding": "f32le", "data": "AAAA"}, "semantics": "AAAA"}, {"label": 90, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}, "semantics": "AAAA"}, {"label": 150, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}, "semantics": "AAAA"}, {"label": 210, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}, "semantics": "AAAA"}, {"label": 270, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}, "semantics": "AAAA"}, {"label": 330, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}, "semantics": "AAAA"}]}"#,
    )]);
    let (status, err) = server.send("POST", &multipart_path, &content_type, &body, None);
    let err: Value = serde_json::from_slice(&err).unwrap();
    assert_eq!((status, err["error"]["field"].as_str()), (400, Some("views[0].rgb.data")), "{err}");
    let (content_type, body) = common::service::multipart(&[("rgb_30", b"xyz")]);
    let (status, err) = server.send("POST", &multipart_path, &content_type, &body, None);
    let err: Value = serde_json::from_slice(&err).unwrap();
    assert_eq!((status, err["error"]["field"].as_str()), (400, Some("request")), "{err}");
}

#[test]
fn a_retried_step_gets_the_same_answer_and_a_skipped_one_is_refused() {
    let server = start(&[], &[]);
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let id = create_episode(&server, &target, &obs, &json!({}), None);
    let path = format!("/v1/episodes/{id}/step");
    let body = step_body(&obs, true);
    let (s1, first) = server.call("POST", &path, Some(&body), None);
    let (s2, again) = server.call("POST", &path, Some(&body), None);
    assert_eq!((s1, s2), (200, 200));
    assert_eq!(first, again, "a retry of step 0 must repeat its answer");
    let mut skipped = body.clone();
    skipped["step"] = json!(5);
    let (status, err) = server.call("POST", &path, Some(&skipped), None);
    assert_eq!(
        (status, err["error"]["code"].as_str(), err["error"]["field"].as_str()),
        (409, Some("step_mismatch"), Some("step")),
        "{err}"
    );
}

/// A bad request: method, path, body, expected status, code and field.
type Case<'a> = (&'a str, &'a str, Value, u16, &'a str, Option<&'a str>);

#[test]
#[allow(clippy::too_many_lines, reason = "one table of bad requests")]
fn bad_requests_get_4xx_with_the_field_named() {
    let server =
        start(&["--max-body-mib", "2", "--max-image-side", "200", "--max-episodes", "3"], &[]);
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let id = create_episode(&server, &target, &obs, &json!({}), None);
    let step = format!("/v1/episodes/{id}/step");
    let good = step_body(&obs, true);
    let with = |f: &dyn Fn(&mut Value)| {
        let mut b = good.clone();
        f(&mut b);
        b
    };
    let cases: Vec<Case<'_>> = vec![
        ("POST", "/v1/episodes", json!({}), 400, "invalid_field", None),
        ("POST", "/v1/episodes", json!({"target": ""}), 400, "invalid_field", Some("target")),
        ("POST", "/v1/episodes", json!({"target": "bed", "colour": 1}), 400, "invalid_field", None),
        (
            "POST",
            "/v1/episodes",
            json!({"target": "bed", "config": {"memory_capacity": 0}}),
            400,
            "invalid_field",
            Some("config.memory_capacity"),
        ),
        (
            "POST",
            "/v1/episodes",
            json!({"target": "bed", "config": {"modules": {"memory_correction": "yes"}}}),
            400,
            "invalid_field",
            Some("config.modules.memory_correction"),
        ),
        (
            "POST",
            "/v1/episodes",
            json!({"target": "bed", "camera": {"width_px": 4000}}),
            413,
            "image_too_large",
            Some("camera.width_px"),
        ),
        (
            "POST",
            "/v1/episodes",
            json!({"target": "bed", "camera": {"width_px": 160, "height_px": 120, "hfov_rad": -1.0}}),
            400,
            "invalid_field",
            Some("camera.hfov_rad"),
        ),
        (
            "POST",
            "/v1/episodes",
            json!({"target": "bed", "record": true}),
            400,
            "invalid_field",
            Some("record"),
        ),
        (
            "POST",
            "/v1/episodes",
            json!({"target": "bed", "instance_categories": ["bed"]}),
            400,
            "invalid_field",
            Some("instance_categories"),
        ),
        ("POST", "/v1/episodes/nope/step", good.clone(), 404, "unknown_episode", None),
        ("GET", "/v1/episodes/nope", Value::Null, 404, "unknown_episode", None),
        ("DELETE", "/v1/episodes/nope", Value::Null, 404, "unknown_episode", None),
        ("GET", "/v2/whatever", Value::Null, 404, "no_route", None),
        ("PUT", "/v1/episodes", json!({}), 405, "method_not_allowed", None),
        (
            "POST",
            &step,
            with(&|b| b["views"].as_array_mut().unwrap().truncate(5)),
            400,
            "invalid_field",
            Some("views"),
        ),
        (
            "POST",
            &step,
            with(&|b| b["views"][1]["label"] = json!(45)),
            400,
            "invalid_field",
            Some("views[1].label"),
        ),
        (
            "POST",
            &step,
            with(&|b| b["views"][2]["label"] = json!(30)),
            400,
            "invalid_field",
            Some("views[2].label"),
        ),
        (
            "POST",
            &step,
            with(&|b| b["views"][3]["rgb"]["data"] = json!("%%%")),
            400,
            "invalid_field",
            Some("views[3].rgb.data"),
        ),
        (
            "POST",
            &step,
            with(&|b| b["views"][0]["depth"]["data"] = json!(b64(&[0u8; 12]))),
            400,
            "invalid_field",
            Some("views[0].depth.data"),
        ),
        (
            "POST",
            &step,
            with(&|b| b["views"][0]["depth"]["encoding"] = json!("f16")),
            400,
            "invalid_field",
            Some("views[0].depth.encoding"),
        ),
        (
            "POST",
            &step,
            with(&|b| b["views"][4]["semantics"] = json!(b64(&[0u8; 4]))),
            400,
            "invalid_field",
            Some("views[4].semantics"),
        ),
        (
            "POST",
            &step,
            with(&|b| b["pose"] = json!({"x": 1.0, "y": 2.0, "z": 0.0})),
            400,
            "invalid_field",
            Some("pose.yaw_rad"),
        ),
        (
            "POST",
            &step,
            with(
                &|b| b["pose"] = json!({"frame": "habitat", "position": [0.0, 0.0, 0.0], "rotation": [0.5, 0.5, 0.5, 0.5]}),
            ),
            400,
            "invalid_field",
            Some("pose.rotation"),
        ),
        (
            "POST",
            &step,
            with(&|b| b["pose"] = json!({"frame": "habitat", "x": 1.0})),
            400,
            "invalid_field",
            Some("pose"),
        ),
    ];
    let strip = |all: bool| {
        with(&|b: &mut Value| {
            let views = b["views"].as_array_mut().unwrap();
            let n = if all { views.len() } else { 1 };
            for v in views.iter_mut().take(n) {
                v.as_object_mut().unwrap().remove("semantics");
            }
        })
    };
    let mut cases = cases;
    cases.push(("POST", &step, strip(true), 400, "invalid_field", Some("views[0].semantics")));
    cases.push(("POST", &step, strip(false), 400, "invalid_field", Some("views")));
    for (method, path, mut body, status, code, field) in cases {
        // Episodes get the test camera unless the case is about the camera (the service's
        // default 640×480 is beyond this server's --max-image-side).
        if path == "/v1/episodes" && body.get("target").is_some() && body.get("camera").is_none() {
            body["camera"] = camera();
        }
        let (got, err) = if body.is_null() {
            server.call(method, path, None, None)
        } else {
            server.call(method, path, Some(&body), None)
        };
        assert_eq!(got, status, "{method} {path}: {err}");
        assert_eq!(err["error"]["code"].as_str(), Some(code), "{method} {path}: {err}");
        if let Some(field) = field {
            assert_eq!(err["error"]["field"].as_str(), Some(field), "{method} {path}: {err}");
        }
        assert!(err["error"]["message"].as_str().is_some_and(|m| !m.is_empty()), "{err}");
    }
    // A number beyond f64 (JSON cannot say infinity otherwise).
    let overflow = with(&|b| b["pose"]["yaw_rad"] = json!(12345.678))
        .to_string()
        .replace("12345.678", "1e999");
    let (status, err) = server.raw("POST", &step, overflow.as_bytes(), None);
    let err: Value = serde_json::from_slice(&err).unwrap();
    assert_eq!((status, err["error"]["field"].as_str()), (400, Some("pose.yaw_rad")), "{err}");
    // Malformed JSON and an oversized body.
    let (status, err) = server.raw("POST", &step, b"{\"pose\": ", None);
    let err: Value = serde_json::from_slice(&err).unwrap();
    assert_eq!((status, err["error"]["code"].as_str()), (400, Some("invalid_json")), "{err}");
    // Errors after long (lifted) base64 strings are serde_json's for the body as sent: the
    // same message and position as a plain parse of that text.
    let text = with(&|b| b["views"][5]["label"] = json!("x")).to_string();
    let cut = &text[..text.rfind("\"data\":\"").unwrap() + 5000];
    for body in [text.as_str(), cut] {
        let expected = serde_json::from_str::<Probe>(body).unwrap_err().to_string();
        let (status, err) = server.raw("POST", &step, body.as_bytes(), None);
        let err: Value = serde_json::from_slice(&err).unwrap();
        assert_eq!(status, 400, "{err}");
        assert_eq!(err["error"]["message"].as_str(), Some(expected.as_str()), "{err}");
    }
    let big = vec![b' '; 3 << 20];
    let (status, err) = server.raw("POST", &step, &big, None);
    assert_eq!(status, 413, "{}", String::from_utf8_lossy(&err));
    // The good request still works after all that, and the episode limit holds.
    assert_eq!(server.call("POST", &step, Some(&good), None).0, 200);
    for _ in 0..2 {
        assert_eq!(
            server
                .call(
                    "POST",
                    "/v1/episodes",
                    Some(&json!({"target": "bed", "camera": camera()})),
                    None
                )
                .0,
            201
        );
    }
    let (status, err) = server.call(
        "POST",
        "/v1/episodes",
        Some(&json!({"target": "bed", "camera": camera()})),
        None,
    );
    assert_eq!((status, err["error"]["code"].as_str()), (429, Some("too_many_episodes")), "{err}");
}

#[test]
fn a_token_is_required_on_every_route_when_set() {
    let server = start(
        &["--token-env", "REMEMNAV_SERVE_TEST_TOKEN"],
        &[("REMEMNAV_SERVE_TEST_TOKEN", TOKEN)],
    );
    for (method, path) in [
        ("GET", "/healthz"),
        ("GET", "/metrics"),
        ("GET", "/openapi.json"),
        ("POST", "/v1/episodes"),
        ("GET", "/v1/episodes/x"),
    ] {
        for token in [None, Some("wrong")] {
            let (status, err) = server.call(method, path, None, token);
            assert_eq!(
                (status, err["error"]["code"].as_str()),
                (401, Some("unauthorized")),
                "{method} {path} {token:?}"
            );
        }
    }
    let (status, health) = server.call("GET", "/healthz", None, Some(TOKEN));
    assert_eq!((status, health["status"].as_str()), (200, Some("ok")));
    let (actions, _) = drive(&server, 3, false, Some(TOKEN));
    assert_eq!(actions, in_process_actions(3));
    // Without --token-env there is no authentication.
    let open = start(&[], &[]);
    assert_eq!(open.call("GET", "/healthz", None, None).0, 200);
    let (status, doc) = open.call("GET", "/openapi.json", None, None);
    assert_eq!((status, doc["openapi"].as_str().map(|v| &v[..2])), (200, Some("3.")));
    // An unset token variable is a start-up error, not an open service.
    let out = common::rememnav()
        .args(["serve", "--addr", "127.0.0.1:0", "--token-env", "REMEMNAV_SERVE_TEST_UNSET"])
        .env_remove("REMEMNAV_SERVE_TEST_UNSET")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("REMEMNAV_SERVE_TEST_UNSET"));
}

#[test]
fn every_route_answers_as_the_openapi_document_says() {
    // Every answer in this suite is checked against the document (`start`); this test makes
    // sure each operation's success and its common errors were among them, and that the served
    // document is the checked-in one.
    let dir = tempfile::tempdir().unwrap();
    let record_dir = dir.path().join("rec");
    let server = start(&["--record-dir", record_dir.to_str().unwrap()], &[]);
    let (status, served) = server.call("GET", "/openapi.json", None, None);
    assert_eq!(status, 200);
    assert!(served == *contract::DOCUMENT, "the served document is not crates/cli/openapi.json");
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let extra = json!({"episode_seed": 7, "record": true, "name": "contract"});
    let id = create_episode(&server, &target, &obs, &extra, None);
    let step = format!("/v1/episodes/{id}/step");
    let episode = format!("/v1/episodes/{id}");
    // Before any step: no memory, no goal mean (null).
    let (status, state) = server.call("GET", &episode, None, None);
    assert_eq!(
        (status, state["busy"].as_bool(), state["goal_buffer"]["mean"].is_null()),
        (200, Some(false), true)
    );
    let mut body = step_body(&obs, true);
    body["include_record"] = json!(true);
    let (status, reply) = server.call("POST", &step, Some(&body), None);
    assert_eq!(status, 200, "{reply}");
    assert!(reply["record"].is_object());
    let (status, state) = server.call("GET", &episode, None, None);
    assert_eq!((status, state["memory"]["len"].as_u64()), (200, Some(1)), "{state}");
    // A repeat of step 0 is its answer again; step 5 is a mismatch.
    assert_eq!(server.call("POST", &step, Some(&body), None).0, 200);
    body["step"] = json!(5);
    assert_eq!(server.call("POST", &step, Some(&body), None).0, 409);
    let mut bad = step_body(&obs, true);
    bad["views"][2]["label"] = json!(45);
    bad["step"] = json!(1);
    assert_eq!(server.call("POST", &step, Some(&bad), None).0, 400);
    assert_eq!(server.call("POST", "/v1/episodes", Some(&json!({"target": 3})), None).0, 400);
    assert_eq!(server.call("GET", "/v1/episodes/nope", None, None).0, 404);
    assert_eq!(server.call("POST", "/v1/episodes/nope/step", Some(&body), None).0, 404);
    assert_eq!(server.call("GET", "/healthz", None, None).0, 200);
    assert_eq!(server.raw("GET", "/metrics", b"", None).0, 200);
    let (status, deleted) = server.call("DELETE", &episode, None, None);
    assert_eq!((status, deleted["deleted"].as_bool()), (200, Some(true)));
    assert_eq!(server.call("DELETE", &episode, None, None).0, 404);
    // Outside the operations: an unknown route and a method a route does not have.
    assert_eq!(server.call("GET", "/v2/nothing", None, None).0, 404);
    assert_eq!(server.call("PUT", "/healthz", None, None).0, 405);
    for key in [
        "GET /openapi.json 200",
        "POST /v1/episodes 201",
        "POST /v1/episodes 400",
        "GET /v1/episodes/{id} 200",
        "GET /v1/episodes/{id} 404",
        "POST /v1/episodes/{id}/step 200",
        "POST /v1/episodes/{id}/step 400",
        "POST /v1/episodes/{id}/step 404",
        "POST /v1/episodes/{id}/step 409",
        "DELETE /v1/episodes/{id} 200",
        "DELETE /v1/episodes/{id} 404",
        "GET /healthz 200",
        "GET /metrics 200",
    ] {
        assert!(contract::checked(key) > 0, "{key} was not checked");
    }
}

#[test]
fn the_contract_check_refuses_answers_that_break_the_document() {
    let health = br#"{"status": "ok", "version": "0.1.0", "episodes": 0, "reasoner": "oracle"}"#;
    contract::check("GET", "/healthz", 200, "application/json", health);
    let refused = |status: u16, content_type: &'static str, body: &'static [u8]| {
        std::panic::catch_unwind(|| contract::check("GET", "/healthz", status, content_type, body))
            .is_err()
    };
    // A value outside its enum, a missing required field, an undocumented status, another
    // content type.
    assert!(refused(
        200,
        "application/json",
        br#"{"status": "fine", "version": "0.1.0", "episodes": 0, "reasoner": "oracle"}"#
    ));
    assert!(refused(
        200,
        "application/json",
        br#"{"status": "ok", "episodes": 0, "reasoner": "oracle"}"#
    ));
    assert!(refused(418, "application/json", health));
    assert!(refused(200, "text/html", health));
    // An error without its code.
    let error = br#"{"error": {"message": "no code"}}"#;
    assert!(
        std::panic::catch_unwind(|| {
            contract::check("GET", "/v1/episodes/x", 404, "application/json", error);
        })
        .is_err()
    );
}

#[test]
fn concurrent_episodes_run_in_parallel_and_a_second_step_of_one_is_refused() {
    let (url, seen) = common::stand_in::stand_in();
    seen.delay_ms.store(300, Ordering::SeqCst);
    let server = Arc::new(start(
        &[
            "--reasoner",
            "openai",
            "--vlm-url",
            &format!("{url}/v1"),
            "--tagger",
            "ram",
            "--ram-url",
            &url,
        ],
        &[],
    ));
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let body = Arc::new(step_body(&obs, false));
    let ids: Vec<String> = (0..4)
        .map(|_| {
            let (status, c) = server.call(
                "POST",
                "/v1/episodes",
                Some(&json!({"target": target, "camera": camera()})),
                None,
            );
            assert_eq!(status, 201, "{c}");
            c["episode_id"].as_str().unwrap().to_owned()
        })
        .collect();
    let begun = std::time::Instant::now();
    let handles: Vec<_> = ids
        .iter()
        .map(|id| {
            let (server, body, path) =
                (Arc::clone(&server), Arc::clone(&body), format!("/v1/episodes/{id}/step"));
            std::thread::spawn(move || server.call("POST", &path, Some(&body), None))
        })
        .collect();
    // While those run (each step waits ≥ 300 ms per model call), a second step of one is refused.
    std::thread::sleep(Duration::from_millis(150));
    let (status, err) =
        server.call("POST", &format!("/v1/episodes/{}/step", ids[0]), Some(&body), None);
    assert_eq!((status, err["error"]["code"].as_str()), (409, Some("step_in_progress")), "{err}");
    let (status, state) = server.call("GET", &format!("/v1/episodes/{}", ids[0]), None, None);
    assert_eq!((status, state["busy"].as_bool()), (200, Some(true)), "{state}");
    for h in handles {
        let (status, reply) = h.join().unwrap();
        assert_eq!(status, 200, "{reply}");
        assert!(reply["decision"]["model_requests"].as_u64().unwrap() >= 2, "{reply}");
    }
    // Each step makes at least a tag round (six views in parallel) and two chat calls in turn,
    // ≥ 900 ms alone; four in parallel take about that, not four times it.
    let elapsed = begun.elapsed();
    assert!(elapsed < Duration::from_secs(3), "4 parallel steps took {elapsed:?}");
    assert!(seen.chat.load(Ordering::SeqCst) >= 8);
}

#[test]
fn a_backend_that_is_down_is_a_504_with_its_reason() {
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("serve.toml");
    std::fs::write(&config, "[openai.http]\nmax_retries = 0\nconnect_timeout_secs = 1.0\n")
        .unwrap();
    let server = start(
        &[
            "--config",
            config.to_str().unwrap(),
            "--reasoner",
            "openai",
            "--vlm-url",
            &format!("http://127.0.0.1:{port}/v1"),
            "--tagger",
            "none",
        ],
        &[],
    );
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let (_, c) = server.call(
        "POST",
        "/v1/episodes",
        Some(&json!({"target": target, "camera": camera()})),
        None,
    );
    let id = c["episode_id"].as_str().unwrap();
    let (status, err) = server.call(
        "POST",
        &format!("/v1/episodes/{id}/step"),
        Some(&step_body(&obs, false)),
        None,
    );
    assert_eq!(status, 504, "{err}");
    assert_eq!(err["error"]["kind"].as_str(), Some("backend_transient"), "{err}");
    assert_eq!(err["error"]["query"].as_str(), Some("navigate"), "{err}");
    // An eval-only key in the service's config file is refused, naming it.
    std::fs::write(&config, "limit = 3\n").unwrap();
    let out =
        common::rememnav().args(["serve", "--config", config.to_str().unwrap()]).output().unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("`limit` does not apply"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn sigterm_with_stalled_clients_exits_within_the_deadline_and_finishes_live_recordings() {
    let dir = tempfile::tempdir().unwrap();
    let record_dir = dir.path().join("rec");
    let mut server = start(
        &[
            "--record-dir",
            record_dir.to_str().unwrap(),
            "--shutdown-timeout-s",
            "2",
            "--header-timeout-s",
            "600",
            "--body-timeout-s",
            "600",
        ],
        &[],
    );
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let id = create_episode(&server, &target, &obs, &json!({"record": true}), None);
    let step = format!("/v1/episodes/{id}/step");
    assert_eq!(server.call("POST", &step, Some(&step_body(&obs, true)), None).0, 200);
    // One client stalled inside its headers, one inside the body of the episode's next step:
    // neither timeout would drop them before the shutdown deadline.
    let mut stalled_head = server.connect(Duration::from_secs(20));
    stalled_head.write_all(b"GET /healthz HTTP/1.1\r\nhost: x\r\n").unwrap();
    let mut stalled_body = server.connect(Duration::from_secs(20));
    let body = step_body(&obs, true).to_string();
    stalled_body
        .write_all(
            format!(
                "POST {step} HTTP/1.1\r\nhost: x\r\ncontent-type: application/json\r\n\
                 content-length: {}\r\n\r\n{}",
                body.len(),
                &body[..body.len() / 2]
            )
            .as_bytes(),
        )
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let began = Instant::now();
    let pid = server.child.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let status = server.child.wait().unwrap();
    let took = began.elapsed();
    assert!(status.success(), "{status:?}");
    assert!(took < Duration::from_millis(3500), "exited {took:?} after SIGTERM (deadline 2 s)");
    // The connection without a request in progress was closed at once, the other at the deadline.
    let (answer, _) = read_until_closed(&mut stalled_head);
    assert!(answer.is_empty(), "{answer:?}");
    let (answer, _) = read_until_closed(&mut stalled_body);
    assert!(answer.is_empty(), "{}", String::from_utf8_lossy(&answer));
    // The recording was finished and reads back whole.
    let path = record_dir.join(format!("{id}.mcap"));
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[bytes.len() - 8..], b"\x89MCAP0\r\n", "the recording is not finished");
    assert!(!Path::new(&format!("{}.partial", path.display())).exists());
    let messages =
        mcap::MessageStream::new(&bytes).unwrap().collect::<Result<Vec<_>, _>>().unwrap();
    assert!(!messages.is_empty());
    assert!(mcap::Summary::read(&bytes).unwrap().is_some(), "no summary section");
}

/// Reads `stream` until the server closes it (or the read timeout passes, a failure); returns
/// what arrived and how long the wait took.
fn read_until_closed(stream: &mut TcpStream) -> (Vec<u8>, Duration) {
    let began = Instant::now();
    let mut out = Vec::new();
    let mut chunk = [0u8; 4096];
    loop {
        match stream.read(&mut chunk) {
            Ok(0) => return (out, began.elapsed()),
            Ok(n) => out.extend_from_slice(&chunk[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                panic!("the server did not close the connection within the read timeout ({e})")
            }
            // A reset is the server closing too (with unread bytes on its side).
            Err(_) => return (out, began.elapsed()),
        }
    }
}

/// The `error.code` of an HTTP answer's JSON body.
fn code_of(answer: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(answer);
    let (_, body) = text.split_once("\r\n\r\n")?;
    let value: Value = serde_json::from_str(body).ok()?;
    value["error"]["code"].as_str().map(str::to_owned)
}

#[test]
fn stalled_and_half_sent_requests_are_dropped_within_their_timeouts_while_others_are_served() {
    let server = start(
        &["--header-timeout-s", "1", "--body-timeout-s", "1", "--connection-idle-timeout-s", "2"],
        &[],
    );
    // Headers never finished.
    let mut stalled_head = server.connect(Duration::from_secs(10));
    stalled_head.write_all(b"POST /v1/episodes HTTP/1.1\r\nhost: x\r\ncontent-le").unwrap();
    // A body announced as 1000 bytes, 10 sent.
    let mut half_body = server.connect(Duration::from_secs(10));
    half_body
        .write_all(
            b"POST /v1/episodes HTTP/1.1\r\nhost: x\r\ncontent-length: 1000\r\n\r\n{\"target\":",
        )
        .unwrap();
    // A keep-alive connection that goes quiet after one request.
    let mut idle = server.connect(Duration::from_secs(10));
    idle.write_all(b"GET /healthz HTTP/1.1\r\nhost: x\r\n\r\n").unwrap();
    let mut first = [0u8; 512];
    let n = idle.read(&mut first).unwrap();
    assert!(first[..n].starts_with(b"HTTP/1.1 200"), "{}", String::from_utf8_lossy(&first[..n]));
    // Meanwhile everyone else is served at once.
    for _ in 0..3 {
        let began = Instant::now();
        assert_eq!(server.call("GET", "/healthz", None, None).0, 200);
        assert!(began.elapsed() < Duration::from_millis(500), "{:?}", began.elapsed());
    }
    let (answer, waited) = read_until_closed(&mut stalled_head);
    assert!(answer.is_empty(), "half-sent headers get no answer: {answer:?}");
    assert!(waited < Duration::from_secs(3), "dropped after {waited:?}");
    let (answer, waited) = read_until_closed(&mut half_body);
    assert!(answer.starts_with(b"HTTP/1.1 408"), "{}", String::from_utf8_lossy(&answer));
    assert_eq!(code_of(&answer).as_deref(), Some("body_timeout"));
    assert!(waited < Duration::from_secs(3), "answered after {waited:?}");
    let (_, waited) = read_until_closed(&mut idle);
    assert!(waited < Duration::from_secs(4), "idle connection closed after {waited:?}");
    let text = server.metrics(None);
    for reason in ["header_timeout", "idle_timeout"] {
        assert!(
            text.contains(&format!("rememnav_connections_closed_total{{reason=\"{reason}\"}} ")),
            "{reason}: {text}"
        );
    }
    assert!(text.contains("rememnav_errors_total{code=\"body_timeout\"} 1\n"), "{text}");
}

#[test]
fn past_the_connection_cap_a_client_gets_503_and_a_freed_slot_is_reused() {
    let server = start(&["--max-connections", "2", "--header-timeout-s", "30"], &[]);
    let holders: Vec<TcpStream> = (0..2).map(|_| server.connect(Duration::from_secs(5))).collect();
    // The two are accepted before the third arrives.
    std::thread::sleep(Duration::from_millis(200));
    let mut third = server.connect(Duration::from_secs(5));
    let (answer, waited) = read_until_closed(&mut third);
    assert!(answer.starts_with(b"HTTP/1.1 503"), "{}", String::from_utf8_lossy(&answer));
    assert_eq!(code_of(&answer).as_deref(), Some("too_many_connections"));
    assert!(String::from_utf8_lossy(&answer).contains("--max-connections"));
    assert!(waited < Duration::from_secs(1), "{waited:?}");
    drop(holders);
    let began = Instant::now();
    loop {
        let mut probe = server.connect(Duration::from_secs(5));
        probe.write_all(b"GET /healthz HTTP/1.1\r\nhost: x\r\nconnection: close\r\n\r\n").unwrap();
        let (answer, _) = read_until_closed(&mut probe);
        if answer.starts_with(b"HTTP/1.1 200") {
            break;
        }
        assert!(began.elapsed() < Duration::from_secs(3), "no slot freed");
        std::thread::sleep(Duration::from_millis(50));
    }
    let text = server.metrics(None);
    assert!(text.contains("rememnav_connections_refused_total "), "{text}");
    assert!(!text.contains("rememnav_connections_refused_total 0\n"), "{text}");
}

/// User and system CPU time of process `pid` so far, in clock ticks.

#[test]
fn with_file_descriptors_exhausted_the_service_backs_off_and_stays_reachable() {
    let mut server =
        start_with_fd_limit(48, &["--max-connections", "1000", "--header-timeout-s", "1"]);
    let pid = server.child.id();
    // Far more stalled clients than the service has descriptors for.
    let stalled: Vec<TcpStream> = (0..90)
        .map(|_| {
            let mut s = server.connect(Duration::from_secs(10));
            s.write_all(b"GET /healthz HTTP/1.1\r\nhost: x\r\n").unwrap();
            s
        })
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    // Out of descriptors, the accept loop waits instead of spinning on the failing accept.
    let before = common::cpu_ticks(pid).unwrap();
    std::thread::sleep(Duration::from_millis(700));
    let spent = common::cpu_ticks(pid).unwrap() - before;
    assert!(spent < 35, "{spent} ticks of CPU in 0.7 s with descriptors exhausted");
    // The stalled ones are dropped by the header timeout, and a real client gets through.
    let began = Instant::now();
    let (status, health) = server.call("GET", "/healthz", None, None);
    assert_eq!((status, health["status"].as_str()), (200, Some("ok")), "{health}");
    assert!(began.elapsed() < Duration::from_secs(8), "{:?}", began.elapsed());
    drop(stalled);
    let text = server.metrics(None);
    assert!(!text.contains("rememnav_accept_errors_total 0\n"), "no accept failed: {text}");
    assert!(matches!(server.child.try_wait(), Ok(None)), "the service exited");
}

/// CRC-32 (ISO-HDLC, as PNG chunks use), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &byte in bytes {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// A PNG of a few dozen bytes whose header declares an 8-bit RGB image of `width × height`.
fn png_declaring(width: u32, height: u32) -> Vec<u8> {
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8], data: &[u8]| {
        png.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut typed = kind.to_vec();
        typed.extend_from_slice(data);
        png.extend_from_slice(&typed);
        png.extend_from_slice(&crc32(&typed).to_be_bytes());
    };
    let mut header = Vec::new();
    header.extend_from_slice(&width.to_be_bytes());
    header.extend_from_slice(&height.to_be_bytes());
    header.extend_from_slice(&[8, 2, 0, 0, 0]);
    chunk(b"IHDR", &header);
    // An empty zlib stream: no pixel data at all.
    chunk(b"IDAT", &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    chunk(b"IEND", &[]);
    png
}

#[test]
fn an_image_bomb_is_refused_from_its_header_and_decoding_memory_is_budgeted() {
    // The known answer of the CRC: "123456789" → 0xCBF43926.
    assert_eq!(crc32(b"123456789"), 0xcbf4_3926);
    let server = start(&[], &[]);
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let id = create_episode(&server, &target, &obs, &json!({}), None);
    let step = format!("/v1/episodes/{id}/step");
    for (width, height, status, code, words) in [
        (60_000, 60_000, 413, "image_too_large", "--max-image-side is 4096 px"),
        (161, 120, 400, "invalid_field", "the episode's camera is 160×120"),
    ] {
        let bomb = png_declaring(width, height);
        assert!(bomb.len() < 100);
        let mut body = step_body(&obs, true);
        body["views"][2]["rgb"] = json!({"format": "png", "data": b64(&bomb)});
        let began = Instant::now();
        let (got, err) = server.call("POST", &step, Some(&body), None);
        assert!(began.elapsed() < Duration::from_secs(5), "{:?}", began.elapsed());
        assert_eq!((got, err["error"]["code"].as_str()), (status, Some(code)), "{err}");
        assert_eq!(err["error"]["field"].as_str(), Some("views[2].rgb.data"), "{err}");
        let message = err["error"]["message"].as_str().unwrap();
        assert!(message.contains(words) && message.contains("nothing was decoded"), "{message}");
    }
    // The step did not advance: the good body is still step 0.
    assert_eq!(server.call("POST", &step, Some(&step_body(&obs, true)), None).0, 200);

    // One step's decoded views over --max-step-decode-mib: the camera is refused at create.
    // Six 160×120 views with ids are 6 × 19200 × 11 = 1 267 200 bytes, over 1 MiB.
    let small = start(&["--max-step-decode-mib", "1", "--decode-budget-mib", "1"], &[]);
    let categories = obs.privileged.as_ref().unwrap().instance_categories.as_ref().clone();
    let (status, err) = small.call(
        "POST",
        "/v1/episodes",
        Some(&json!({"target": target, "camera": camera(), "instance_categories": categories})),
        None,
    );
    assert_eq!((status, err["error"]["code"].as_str()), (413, Some("step_too_large")), "{err}");
    assert_eq!(err["error"]["field"].as_str(), Some("camera"), "{err}");
    assert!(err["error"]["message"].as_str().unwrap().contains("--max-step-decode-mib"), "{err}");
    // Budgets out of range or inconsistent are start-up errors naming the flags.
    for (args, words) in [
        (&["--decode-budget-mib", "1", "--max-step-decode-mib", "2"][..], "--decode-budget-mib 1"),
        (&["--header-timeout-s", "0"][..], "--header-timeout-s expects 1 to 3600"),
        (&["--max-connections", "0"][..], "--max-connections expects 1 to 65536"),
        (&["--shutdown-timeout-s", "100000"][..], "--shutdown-timeout-s expects 1 to 3600"),
    ] {
        let out = common::rememnav()
            .args(["serve", "--addr", "127.0.0.1:0"])
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(words), "{args:?}: {stderr}");
    }
}

#[test]
fn concurrent_steps_over_the_decoding_budget_get_429_naming_it() {
    let (url, seen) = common::stand_in::stand_in();
    seen.delay_ms.store(400, Ordering::SeqCst);
    // Without ids a step's views are 6 × 19200 × 7 = 806 400 bytes; two do not fit in 1 MiB.
    let server = Arc::new(start(
        &[
            "--reasoner",
            "openai",
            "--vlm-url",
            &format!("{url}/v1"),
            "--tagger",
            "none",
            "--max-step-decode-mib",
            "1",
            "--decode-budget-mib",
            "1",
        ],
        &[],
    ));
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let ids: Vec<String> = (0..2)
        .map(|_| {
            let (status, c) = server.call(
                "POST",
                "/v1/episodes",
                Some(&json!({"target": target, "camera": camera()})),
                None,
            );
            assert_eq!(status, 201, "{c}");
            c["episode_id"].as_str().unwrap().to_owned()
        })
        .collect();
    let (content_type, body) = common::service::multipart_step(&obs, false, true);
    let first = {
        let (server, path, content_type, body) = (
            Arc::clone(&server),
            format!("/v1/episodes/{}/step", ids[0]),
            content_type.clone(),
            body.clone(),
        );
        std::thread::spawn(move || server.send("POST", &path, &content_type, &body, None))
    };
    // The first step holds its decoded views while it waits for the model.
    std::thread::sleep(Duration::from_millis(200));
    let path = format!("/v1/episodes/{}/step", ids[1]);
    let mut stream = server.connect(Duration::from_secs(20));
    let head = format!(
        "POST {path} HTTP/1.1\r\nhost: x\r\nconnection: close\r\ncontent-type: {content_type}\r\ncontent-length: {}\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).unwrap();
    stream.write_all(&body).unwrap();
    let (answer, _) = read_until_closed(&mut stream);
    let text = String::from_utf8_lossy(&answer);
    assert!(text.starts_with("HTTP/1.1 429"), "{text}");
    assert!(text.to_ascii_lowercase().contains("retry-after: 1\r\n"), "{text}");
    assert!(text.contains("--decode-budget-mib"), "{text}");
    assert_eq!(code_of(&answer).as_deref(), Some("decode_budget_exhausted"));
    let (status, reply) = first.join().unwrap();
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&reply));
    // With the first step answered the budget is free again: the refused step goes through.
    let (status, reply) = server.send("POST", &path, &content_type, &body, None);
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&reply));
    assert!(server.metrics(None).contains("rememnav_decode_reserved_bytes 0\n"));
}

#[test]
fn poses_that_overflow_or_are_not_finite_and_oversized_fields_name_the_field() {
    let server = start(&[], &[]);
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let id = create_episode(&server, &target, &obs, &json!({}), None);
    let step = format!("/v1/episodes/{id}/step");
    let good = step_body(&obs, true);
    let habitat = |position: Value, rotation: Value| json!({"frame": "habitat", "position": position, "rotation": rotation});
    for (pose, field) in [
        (json!({"x": 0.0, "y": 0.0, "z": 0.0, "yaw_rad": 1e300}), "pose.yaw_rad"),
        (json!({"x": 0.0, "y": 0.0, "z": 0.0, "yaw_rad": -2e6}), "pose.yaw_rad"),
        (json!({"x": 1e7, "y": 0.0, "z": 0.0, "yaw_rad": 0.0}), "pose.x"),
        (json!({"x": 0.0, "y": -1.5e308, "z": 0.0, "yaw_rad": 0.0}), "pose.y"),
        (habitat(json!([0.0, 1e300, 0.0]), json!([0.0, 0.0, 0.0, 1.0])), "pose.position[1]"),
        (habitat(json!([0.0, 0.0, 0.0]), json!([0.0, 1e200, 0.0, 1e200])), "pose.rotation[1]"),
        (habitat(json!([0.0, 0.0, 0.0]), json!([0.0, 0.0, 0.0, 0.0])), "pose.rotation"),
    ] {
        let mut body = good.clone();
        body["pose"] = pose.clone();
        let (status, err) = server.call("POST", &step, Some(&body), None);
        assert_eq!((status, err["error"]["field"].as_str()), (400, Some(field)), "{pose}: {err}");
    }
    // A yaw beyond one turn but within the bound is wrapped exactly: a step still works.
    let mut turned = good.clone();
    turned["pose"]["yaw_rad"] =
        json!(good["pose"]["yaw_rad"].as_f64().unwrap() + 2.0 * std::f64::consts::TAU);
    assert_eq!(server.call("POST", &step, Some(&turned), None).0, 200);

    let create = |body: Value| server.call("POST", "/v1/episodes", Some(&body), None);
    let long = |n: usize| "x".repeat(n);
    let many_categories: Vec<String> =
        std::iter::once(String::new()).chain((1..=65_536).map(|i| format!("c{i}"))).collect();
    let wide_config: serde_json::Map<String, Value> =
        (0..1100).map(|i| (format!("k{i}"), json!(i))).collect();
    let (status, err) = create(json!({"target": "bed", "config": wide_config}));
    assert_eq!(status, 400, "{err}");
    assert!(err["error"]["field"].as_str().unwrap().starts_with("config."), "{err}");
    assert!(err["error"]["message"].as_str().unwrap().contains("more than 1024 values"), "{err}");
    for (body, status, field) in [
        (json!({"target": long(300)}), 400, "target"),
        (json!({"target": "bed", "name": long(257)}), 400, "name"),
        (json!({"target": "bed", "name": "a\u{7}b"}), 400, "name"),
        (
            json!({"target": "bed", "instance_categories": many_categories}),
            400,
            "instance_categories",
        ),
        (
            json!({"target": "bed", "instance_categories": ["", long(129)]}),
            400,
            "instance_categories[1]",
        ),
        (json!({"target": "bed", "camera": {"height_m": 1e9}}), 400, "camera.height_m"),
        (json!({"target": "bed", "camera": {"width_px": 0}}), 400, "camera.width_px"),
    ] {
        let (got, err) = create(body);
        assert_eq!((got, err["error"]["field"].as_str()), (status, Some(field)), "{err}");
    }
    // Seven views, refused while parsing (at most six).
    let mut seven = good.clone();
    let extra = seven["views"][0].clone();
    seven["views"].as_array_mut().unwrap().push(extra);
    let (status, err) = server.call("POST", &step, Some(&seven), None);
    assert_eq!((status, err["error"]["field"].as_str()), (400, Some("views")), "{err}");
    assert!(err["error"]["message"].as_str().unwrap().contains("at most 6"), "{err}");
    // A create body beyond its own cap is refused before it is read.
    let huge = vec![b' '; 9 << 20];
    let (status, _) = server.raw("POST", "/v1/episodes", &huge, None);
    assert_eq!(status, 413);
    // A multipart part name over its bound.
    let name = long(300);
    let (content_type, body) =
        common::service::multipart(&[(name.as_str(), b"x"), ("request", b"{}")]);
    let (status, err) = server.send("POST", &step, &content_type, &body, None);
    let err: Value = serde_json::from_slice(&err).unwrap();
    assert_eq!((status, err["error"]["code"].as_str()), (400, Some("invalid_multipart")), "{err}");
}

/// Every `label="value"` of `label` in the exposition's samples.
fn label_values(text: &str, label: &str) -> std::collections::BTreeSet<String> {
    let key = format!("{label}=\"");
    let mut values = std::collections::BTreeSet::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        for (i, _) in line.match_indices(&key) {
            let rest = &line[i + key.len()..];
            values.insert(rest[..rest.find('"').unwrap()].to_owned());
        }
    }
    values
}

/// The sample lines of `name`.
fn series(text: &str, name: &str) -> usize {
    text.lines().filter(|l| l.starts_with(&format!("{name}{{"))).count()
}

#[test]
fn the_bearer_scheme_matches_in_any_case_and_refused_or_random_requests_create_no_series() {
    let server = start(
        &["--token-env", "REMEMNAV_SERVE_TEST_TOKEN"],
        &[("REMEMNAV_SERVE_TEST_TOKEN", TOKEN)],
    );
    let with = |header: &str| {
        server
            .send_with_headers("GET", "/healthz", "application/json", b"", &format!("{header}\r\n"))
            .0
    };
    for header in [
        format!("authorization: Bearer {TOKEN}"),
        format!("Authorization: bearer {TOKEN}"),
        format!("AUTHORIZATION: BEARER   {TOKEN}  "),
        format!("authorization: BeArEr\t{TOKEN}"),
    ] {
        assert_eq!(with(&header), 200, "{header}");
    }
    for header in [
        format!("authorization: Basic {TOKEN}"),
        format!("authorization: Bearer {TOKEN}x"),
        format!("authorization: Bearer {}", &TOKEN[..TOKEN.len() - 1]),
        format!("authorization: Bearer{TOKEN}"),
        "authorization: Bearer ".to_owned(),
        format!("authorization: Bearer {}", "y".repeat(5000)),
    ] {
        assert_eq!(with(&header), 401, "{header}");
    }
    let before = server.metrics(Some(TOKEN));
    // Refused requests to random paths with random methods: counted, but no series.
    for (i, method) in ["GET", "POST", "BREW", "DELETE", "PATCH"].iter().enumerate() {
        let path = format!("/random/{i}/{}", "z".repeat(i));
        let (status, _) = server.send(method, &path, "application/json", b"", Some("wrong"));
        assert_eq!(status, 401);
    }
    let after = server.metrics(Some(TOKEN));
    assert_eq!(
        series(&before, "rememnav_http_requests_total"),
        series(&after, "rememnav_http_requests_total") - 1,
        "only the /metrics scrape itself may add a series:\n{before}\n{after}"
    );
    assert!(after.contains("rememnav_http_unauthorized_requests_total 11\n"), "{after}");
    assert!(!after.contains("unauthorized\""), "{after}");
    // Authorised requests to random paths and methods fall in `other`; the set stays fixed.
    let open = start(&[], &[]);
    // A first scrape, so that the scrapes' own series exists before the counts.
    open.metrics(None);
    let mut counts = Vec::new();
    for round in 0..2 {
        for i in 0..20 {
            let method = ["GET", "POST", "PUT", "BREW", "OPTIONS"][i % 5];
            let path = format!("/r{round}/{i}/{}", "q".repeat(i));
            let (status, _) = open.send(method, &path, "application/json", b"", None);
            assert!(status == 404 || status == 405, "{method} {path}: {status}");
        }
        let (status, _) = open.send("BREW", "/v1/episodes", "application/json", b"", None);
        assert_eq!(status, 405);
        let text = open.metrics(None);
        let routes = label_values(&text, "route");
        let known = [
            "/v1/episodes",
            "/v1/episodes/{id}",
            "/v1/episodes/{id}/step",
            "/healthz",
            "/metrics",
            "/openapi.json",
            "other",
        ];
        assert!(routes.iter().all(|r| known.contains(&r.as_str())), "{routes:?}");
        let methods = label_values(&text, "method");
        assert!(
            methods
                .iter()
                .all(|m| ["GET", "HEAD", "POST", "DELETE", "other"].contains(&m.as_str())),
            "{methods:?}"
        );
        counts.push(series(&text, "rememnav_http_requests_total"));
    }
    assert_eq!(counts[0], counts[1], "random requests grew the label set");
}

#[test]
fn bodies_held_in_memory_together_stay_within_the_body_budget() {
    let server =
        start(&["--max-body-mib", "2", "--body-budget-mib", "3", "--body-timeout-s", "30"], &[]);
    // Two half-sent steps announce 2 MiB and 1 MiB: together they hold the whole budget.
    let mut holders = Vec::new();
    for mib in [2u32, 1] {
        let mut s = server.connect(Duration::from_secs(10));
        s.write_all(
            format!(
                "POST /v1/episodes/none/step HTTP/1.1\r\nhost: x\r\ncontent-type: \
                 application/json\r\ncontent-length: {}\r\n\r\n{{\"pose\":",
                mib << 20
            )
            .as_bytes(),
        )
        .unwrap();
        holders.push(s);
    }
    std::thread::sleep(Duration::from_millis(300));
    let text = server.metrics(None);
    assert!(text.contains(&format!("rememnav_body_held_bytes {}\n", 3 << 20)), "{text}");
    // A third body, however small, gets 429 naming the flag, and the service still answers.
    let mut third = server.connect(Duration::from_secs(10));
    third
        .write_all(b"POST /v1/episodes HTTP/1.1\r\nhost: x\r\ncontent-length: 2\r\n\r\n{}")
        .unwrap();
    let mut answer = vec![0u8; 4096];
    let n = third.read(&mut answer).unwrap();
    let answer = String::from_utf8_lossy(&answer[..n]).into_owned();
    assert!(answer.starts_with("HTTP/1.1 429"), "{answer}");
    assert!(
        answer.contains("body_budget_exhausted") && answer.contains("--body-budget-mib"),
        "{answer}"
    );
    assert_eq!(server.call("GET", "/healthz", None, None).0, 200);
    // Bodies dropped give their hold back.
    drop(holders);
    let began = Instant::now();
    while !server.metrics(None).contains("rememnav_body_held_bytes 0\n") {
        assert!(began.elapsed() < Duration::from_secs(5), "{}", server.metrics(None));
        std::thread::sleep(Duration::from_millis(50));
    }
}
