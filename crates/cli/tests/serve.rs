//! `rememnav serve` end to end: the binary on a free loopback port, driven over HTTP by a
//! simulator in this process. The oracle reasoner reaches the same actions as the in-process
//! loop; bad requests get their status codes and named fields; auth on and off; concurrent
//! episodes; a step while one runs; backend failures as 502/504; SIGTERM finishes recordings.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod common;

use common::service::{JsonViews, Server, b64, first_builtin_episode, json_step};

use std::path::Path;
use std::process::Command;
use std::sync::atomic::Ordering;
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use rememnav_agent::oracle::{OracleConfig, OracleReasoner, OracleTagger};
use rememnav_agent::{Agent, AgentConfig, run_episode};
use rememnav_geometry::{Action, CameraIntrinsics, Environment, Observation};
use rememnav_sim::{SceneRuntime, SimConfig, SimEnvironment};
use serde_json::{Value, json};

const TOKEN: &str = "serve-test-token-4b1f";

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
    let server = Server::start(&["--record-dir", record_dir.to_str().unwrap()], &[]);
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
    let server = Server::start(&[], &[]);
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
        br#"{"pose": {"x": 0, "y": 0, "z": 0, "yaw_rad": 0}, "views": [{"label": 30, "rgb": {"data": {"part": "nope"}}, "depth": {"encoding": "f32le", "data": "AAAA"}}, {"label": 90, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}}, {"label": 150, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}}, {"label": 210, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}}, {"label": 270, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}}, {"label": 330, "rgb": {"data": "AA"}, "depth": {"encoding": "f32le", "data": "AA"}}]}"#,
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
    let server = Server::start(&[], &[]);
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
    let server = Server::start(
        &["--max-body-mib", "2", "--max-image-side", "200", "--max-episodes", "3"],
        &[],
    );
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
            Some("camera"),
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
    assert_eq!(status, 400, "{}", String::from_utf8_lossy(&err));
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
    let server = Server::start(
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
    let open = Server::start(&[], &[]);
    assert_eq!(open.call("GET", "/healthz", None, None).0, 200);
    let (status, doc) = open.call("GET", "/openapi.json", None, None);
    assert_eq!((status, doc["openapi"].as_str().map(|v| &v[..2])), (200, Some("3.")));
    // An unset token variable is a start-up error, not an open service.
    let out = Command::new(env!("CARGO_BIN_EXE_rememnav"))
        .args(["serve", "--addr", "127.0.0.1:0", "--token-env", "REMEMNAV_SERVE_TEST_UNSET"])
        .env_remove("REMEMNAV_SERVE_TEST_UNSET")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("REMEMNAV_SERVE_TEST_UNSET"));
}

#[test]
fn concurrent_episodes_run_in_parallel_and_a_second_step_of_one_is_refused() {
    let (url, seen) = common::stand_in::stand_in();
    seen.delay_ms.store(300, Ordering::SeqCst);
    let server = Arc::new(Server::start(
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
    let server = Server::start(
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
    let out = Command::new(env!("CARGO_BIN_EXE_rememnav"))
        .args(["serve", "--config", config.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("`limit` does not apply"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn sigterm_stops_the_service_and_finishes_live_recordings() {
    let dir = tempfile::tempdir().unwrap();
    let record_dir = dir.path().join("rec");
    let mut server = Server::start(&["--record-dir", record_dir.to_str().unwrap()], &[]);
    let (mut env, target) = environment();
    let obs = env.reset().unwrap();
    let id = create_episode(&server, &target, &obs, &json!({"record": true}), None);
    assert_eq!(
        server
            .call("POST", &format!("/v1/episodes/{id}/step"), Some(&step_body(&obs, true)), None)
            .0,
        200
    );
    let pid = server.child.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let status = server.child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    let path = record_dir.join(format!("{id}.mcap"));
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[bytes.len() - 8..], b"\x89MCAP0\r\n", "the recording is not finished");
    assert!(!Path::new(&format!("{}.partial", path.display())).exists());
}
