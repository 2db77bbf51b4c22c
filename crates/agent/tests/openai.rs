//! `OpenAiReasoner` against in-process chat-completions stand-ins: request shape, prompts,
//! parsing, re-asks, retries, timeouts, errors, secrets, and one whole episode with `RamTagger`.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

mod common;

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{Reply, StandIn, closed_port, completion, decode_data_url, observation, sensible};
use rememnav_agent::openai::{
    MaxTokensField, OpenAiConfig, OpenAiReasoner, StructuredOutput, prompts,
};
use rememnav_agent::sampling::Candidate;
use rememnav_agent::{
    ActionMode, Agent, AgentConfig, ApiKey, BackendError, CorrectRequest, CorrectionContext,
    EpisodeStats, HttpPolicy, ImageFormat, NavigateAnswer, NavigateRequest, QueryContext,
    QueryKind, RamConfig, RamTagger, Reasoner, SelectActionRequest, Tagger, VerifyRequest,
    ViewTags, run_episode,
};
use rememnav_geometry::{LazyRgbImage, Observation, Pixel, Point3, PolarAction, ViewLabel, draw};
use serde_json::{Value, json};

const KEY: &str = "sk-test-0123456789-secret";

fn fast_policy() -> HttpPolicy {
    HttpPolicy {
        connect_timeout_secs: 1.0,
        request_timeout_secs: 2.0,
        max_retries: 2,
        initial_backoff_secs: 0.05,
        max_backoff_secs: 0.2,
        jitter_fraction: 0.5,
        max_retry_after_secs: 5.0,
        max_concurrency: 8,
        max_response_bytes: 1 << 20,
    }
}

fn config(url: &str) -> OpenAiConfig {
    OpenAiConfig {
        base_url: format!("{url}/v1"),
        model: "qwen3-vl-4b".into(),
        http: fast_policy(),
        ..OpenAiConfig::default()
    }
}

fn reasoner(config: OpenAiConfig) -> OpenAiReasoner {
    OpenAiReasoner::with_api_key(config, ApiKey::new(KEY)).unwrap()
}

struct Inputs {
    obs: Observation,
    panorama: LazyRgbImage,
    tags: Vec<ViewTags>,
}

fn inputs() -> Inputs {
    let obs = observation();
    let panorama = LazyRgbImage::ready(
        draw::tile_panorama(obs.views.each_ref().map(|v| v.rgb.get()), draw::PANORAMA_GAP_PX, true)
            .unwrap(),
    );
    let tags = ViewLabel::ALL
        .map(|view| ViewTags { view, tags: vec!["couch".into(), "lamp".into()], usage: None })
        .to_vec();
    Inputs { obs, panorama, tags }
}

fn ctx() -> QueryContext {
    QueryContext { episode_seed: 1, step: 0 }
}

fn nav(i: &Inputs) -> NavigateRequest<'_> {
    NavigateRequest {
        context: ctx(),
        observation: &i.obs,
        panorama: &i.panorama,
        tags: Some(&i.tags),
        target: "tv_monitor",
    }
}

fn candidates(n: u32) -> Vec<Candidate> {
    (1..=n)
        .map(|number| Candidate {
            number,
            action: PolarAction { r_m: 1.0, theta_rad: 0.1 * f64::from(number) },
            free_distance_m: 2.0,
            explored: false,
            end_pixel: Pixel { u: 20.0 * f64::from(number), v: 100.0 },
        })
        .collect()
}

/// The property names and required names of a `$defs` entry, through `allOf` and `$ref`.
fn spec_fields(defs: &Value, name: &str) -> (BTreeSet<String>, BTreeSet<String>) {
    let mut props = BTreeSet::new();
    let mut required = BTreeSet::new();
    let mut stack = vec![defs[name].clone()];
    while let Some(def) = stack.pop() {
        if let Some(r) = def.get("$ref").and_then(Value::as_str) {
            stack.push(defs[r.trim_start_matches("#/$defs/")].clone());
        }
        for part in def.get("allOf").and_then(Value::as_array).into_iter().flatten() {
            stack.push(part.clone());
        }
        for k in def.get("properties").and_then(Value::as_object).into_iter().flatten() {
            props.insert(k.0.clone());
        }
        for r in def.get("required").and_then(Value::as_array).into_iter().flatten() {
            required.insert(r.as_str().unwrap().to_owned());
        }
    }
    (props, required)
}

/// `value`'s keys are all in the spec's properties and include every required one.
fn check_against_spec(defs: &Value, name: &str, value: &Value) {
    let (props, required) = spec_fields(defs, name);
    let keys: BTreeSet<String> = value.as_object().unwrap().keys().cloned().collect();
    assert!(keys.is_subset(&props), "{name}: {:?} not in the spec", keys.difference(&props));
    assert!(required.is_subset(&keys), "{name}: missing {:?}", required.difference(&keys));
}

fn spec() -> Value {
    let path = "/work/shared/reference/data/openai-chat-completions.schema.json";
    let local =
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/openai-chat-completions.schema.json");
    let text = std::fs::read_to_string(local).or_else(|_| std::fs::read_to_string(path)).unwrap();
    serde_json::from_str::<Value>(&text).unwrap()["$defs"].clone()
}

#[tokio::test]
async fn the_navigate_request_follows_the_spec_and_carries_the_panorama() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    let answer = r.navigate(&nav(&i)).await.unwrap();
    assert_eq!(answer.direction, ViewLabel::Deg30);
    let usage = answer.usage.unwrap();
    assert_eq!((usage.requests, usage.retries, usage.reasks), (1, 0, 0));
    assert_eq!((usage.prompt_tokens, usage.completion_tokens, usage.images), (1000, 50, 1));
    assert_eq!(usage.image_pixels, u64::from(i.panorama.width() * i.panorama.height()));

    let seen = server.seen();
    assert_eq!(seen.len(), 1);
    let req = &seen[0];
    assert_eq!(req.path, "/v1/chat/completions");
    assert_eq!(req.headers["authorization"], format!("Bearer {KEY}").as_str());
    assert_eq!(req.headers["content-type"], "application/json");
    let body = &req.body;
    assert_eq!(body["model"], "qwen3-vl-4b");
    assert_eq!(body["temperature"], 0.0);
    assert_eq!(body["max_tokens"], 1024);
    assert!(body.get("max_completion_tokens").is_none());
    let messages = body["messages"].as_array().unwrap();
    assert_eq!(messages.len(), 2);
    assert_eq!(messages[0]["role"], "system");
    assert_eq!(messages[0]["content"], prompts::SYSTEM);
    assert_eq!(messages[1]["role"], "user");
    let parts = messages[1]["content"].as_array().unwrap();
    assert_eq!(parts[0]["type"], "image_url");
    let (format, w, h) = decode_data_url(parts[0]["image_url"]["url"].as_str().unwrap());
    assert_eq!((format, w, h), (image::ImageFormat::Jpeg, i.panorama.width(), i.panorama.height()));
    assert_eq!(parts[1]["type"], "text");
    let text = parts[1]["text"].as_str().unwrap();
    assert!(text.contains("Angle 30: couch, lamp"), "{text}");
    assert!(text.contains("nearest tv screen"), "{text}");
    let format = &body["response_format"];
    assert_eq!(format["type"], "json_schema");
    assert_eq!(format["json_schema"]["name"], "navigate_decision");
    assert_eq!(format["json_schema"]["strict"], true);
    assert_eq!(format["json_schema"]["schema"]["additionalProperties"], false);
    assert_eq!(
        format["json_schema"]["schema"]["properties"]["direction"]["enum"],
        json!([30, 90, 150, 210, 270, 330])
    );

    let defs = spec();
    check_against_spec(&defs, "CreateChatCompletionRequest", body);
    check_against_spec(&defs, "ChatCompletionRequestSystemMessage", &messages[0]);
    check_against_spec(&defs, "ChatCompletionRequestUserMessage", &messages[1]);
    check_against_spec(&defs, "ChatCompletionRequestMessageContentPartImage", &parts[0]);
    check_against_spec(&defs, "ChatCompletionRequestMessageContentPartText", &parts[1]);
    check_against_spec(&defs, "ResponseFormatJsonSchema", format);
    let (image_url, _) = spec_fields(&defs, "ChatCompletionRequestMessageContentPartImage");
    assert!(image_url.contains("image_url"));
}

#[tokio::test]
async fn switches_change_the_request_png_max_completion_tokens_json_object_none() {
    let server = StandIn::start(sensible).await;
    let i = inputs();
    let mut c = config(&server.url());
    c.image_format = ImageFormat::Png;
    c.max_tokens_field = MaxTokensField::MaxCompletionTokens;
    c.max_tokens = 300;
    c.structured_output = StructuredOutput::JsonObject;
    c.max_image_side_px = 400;
    c.temperature = 0.7;
    let r = OpenAiReasoner::with_api_key(c.clone(), None).unwrap();
    let request = VerifyRequest {
        context: ctx(),
        observation: &i.obs,
        view: ViewLabel::Deg90,
        image: &i.obs.view(ViewLabel::Deg90).rgb,
        target: "bed",
    };
    assert!(!r.verify(&request).await.unwrap().verified);
    c.structured_output = StructuredOutput::None;
    let r2 = OpenAiReasoner::with_api_key(c, None).unwrap();
    r2.navigate(&nav(&i)).await.unwrap();

    let seen = server.seen();
    let body = &seen[0].body;
    assert!(seen[0].headers.get("authorization").is_none());
    assert_eq!(body["max_completion_tokens"], 300);
    assert!(body.get("max_tokens").is_none());
    assert_eq!(body["temperature"], 0.7);
    assert_eq!(body["response_format"], json!({"type": "json_object"}));
    let url = body["messages"][1]["content"][0]["image_url"]["url"].as_str().unwrap();
    assert_eq!(decode_data_url(url), (image::ImageFormat::Png, 160, 120));
    // The panorama (3×160 + gaps wide) is downscaled to 400 px on its longer side.
    let body = &seen[1].body;
    assert!(body.get("response_format").is_none());
    let url = body["messages"][1]["content"][0]["image_url"]["url"].as_str().unwrap();
    let (_, w, h) = decode_data_url(url);
    assert_eq!(w, 400);
    assert!(
        (f64::from(h) - 400.0 * f64::from(i.panorama.height()) / f64::from(i.panorama.width()))
            .abs()
            <= 1.0
    );
    check_against_spec(&spec(), "CreateChatCompletionRequest", body);
}

#[tokio::test]
async fn the_other_three_queries_parse_their_answers() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    let initial = NavigateAnswer {
        direction: ViewLabel::Deg150,
        target_visible: false,
        rationale: "a hallway".into(),
        description: String::new(),
        raw: None,
        usage: None,
    };
    let correct = CorrectRequest {
        navigate: nav(&i),
        initial_direction: initial.direction,
        historical_description: "a bedroom with a blue bed",
        historical_position: Point3::new(1.0, 0.0, 0.0),
        context: None,
    };
    assert_eq!(r.correct(&correct).await.unwrap().direction, ViewLabel::Deg90);
    let cands = candidates(4);
    let annotated = &i.obs.view(ViewLabel::Deg30).rgb;
    let select = |mode| SelectActionRequest {
        context: ctx(),
        observation: &i.obs,
        view: ViewLabel::Deg30,
        annotated,
        candidates: &cands,
        target: "chair",
        mode,
    };
    assert_eq!(r.select_action(&select(ActionMode::Explore)).await.unwrap().number, 1);
    server.push(completion(r#"{"rationale": "no chair here", "action": 0}"#, "stop"));
    assert_eq!(r.select_action(&select(ActionMode::Approach)).await.unwrap().number, 0);
    let seen = server.seen();
    let text = seen[0].body["messages"][1]["content"][1]["text"].as_str().unwrap().to_owned();
    assert!(text.contains("a bedroom with a blue bed") && text.contains("direction 150"), "{text}");
    let schema = &seen[1].body["response_format"]["json_schema"]["schema"];
    assert_eq!(schema["properties"]["action"]["enum"], json!([1, 2, 3, 4]));
    let schema = &seen[2].body["response_format"]["json_schema"]["schema"];
    assert_eq!(schema["properties"]["action"]["enum"], json!([0, 1, 2, 3, 4]));
}

#[tokio::test]
async fn prose_fences_and_python_dicts_parse_without_a_reask() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    for content in [
        "Looking at the panorama, the door at 270 leads on.\n{\"description\": \"hall\", \"rationale\": \"door\", \"target_visible\": false, \"direction\": 270}\nThat is my answer.",
        "```json\n{\"description\": \"hall\", \"rationale\": \"door\", \"target_visible\": false, \"direction\": 270}\n```",
        "{'description': 'a hall', 'rationale': \"it's open\", 'target_visible': False, 'direction': '270'}",
    ] {
        server.push(completion(content, "stop"));
        let answer = r.navigate(&nav(&i)).await.unwrap();
        assert_eq!(answer.direction, ViewLabel::Deg270, "{content}");
        assert_eq!(answer.usage.unwrap().reasks, 0);
        assert_eq!(answer.raw.as_deref(), Some(content));
    }
}

#[tokio::test]
async fn a_wrong_type_is_asked_again_quoting_the_error() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    server.push(completion(
        r#"{"description": "x", "rationale": "y", "target_visible": "maybe", "direction": 90}"#,
        "stop",
    ));
    let answer = r.navigate(&nav(&i)).await.unwrap();
    assert_eq!(answer.direction, ViewLabel::Deg30);
    let usage = answer.usage.unwrap();
    assert_eq!((usage.requests, usage.reasks, usage.images), (2, 1, 2));
    assert_eq!(usage.prompt_tokens, 2000);
    let seen = server.seen();
    let messages = seen[1].body["messages"].as_array().unwrap();
    assert_eq!(messages.len(), 4);
    assert_eq!(messages[2]["role"], "assistant");
    assert_eq!(messages[3]["role"], "user");
    let reask = messages[3]["content"].as_str().unwrap();
    assert!(reask.contains("\"target_visible\" must be true or false"), "{reask}");
    check_against_spec(&spec(), "ChatCompletionRequestAssistantMessage", &messages[2]);
}

async fn unusable_after_reask(
    first: Reply,
    second: Reply,
    query: QueryKind,
) -> (String, Option<String>, u32) {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    server.push(first);
    server.push(second);
    let cands = candidates(3);
    let result = match query {
        QueryKind::SelectAction => {
            let request = SelectActionRequest {
                context: ctx(),
                observation: &i.obs,
                view: ViewLabel::Deg30,
                annotated: &i.obs.view(ViewLabel::Deg30).rgb,
                candidates: &cands,
                target: "chair",
                mode: ActionMode::Explore,
            };
            r.select_action(&request).await.map(|_| ())
        }
        _ => r.navigate(&nav(&i)).await.map(|_| ()),
    };
    match result {
        Err(BackendError::Unusable { query: q, reason, raw, usage }) => {
            assert_eq!(q, query);
            let usage = usage.unwrap();
            assert_eq!((usage.requests, usage.reasks), (2, 1));
            (reason, raw, server.seen().len() as u32)
        }
        other => panic!("expected unusable, got {other:?}"),
    }
}

#[tokio::test]
async fn out_of_range_direction_and_index_are_unusable_after_one_reask() {
    let bad = || {
        completion(
            r#"{"description": "", "rationale": "", "target_visible": false, "direction": 45}"#,
            "stop",
        )
    };
    let (reason, raw, n) = unusable_after_reask(bad(), bad(), QueryKind::Navigate).await;
    assert!(
        reason.contains("45 is not one of 30, 90, 150, 210, 270, 330") && reason.contains("re-ask"),
        "{reason}"
    );
    assert!(raw.unwrap().contains("45"));
    assert_eq!(n, 2);
    let bad = || completion(r#"{"rationale": "", "action": 7}"#, "stop");
    let (reason, _, _) = unusable_after_reask(bad(), bad(), QueryKind::SelectAction).await;
    assert!(reason.contains("7 is not an arrow number from 1 to 3"), "{reason}");
}

#[tokio::test]
async fn empty_and_truncated_answers_are_unusable() {
    let (reason, raw, _) = unusable_after_reask(
        completion("", "stop"),
        completion("   ", "stop"),
        QueryKind::Navigate,
    )
    .await;
    assert!(reason.contains("empty"), "{reason}");
    assert!(raw.is_none());
    let cut = || completion(r#"{"description": "a long descr"#, "length");
    let (reason, _, _) = unusable_after_reask(cut(), cut(), QueryKind::Navigate).await;
    assert!(reason.contains("cut off") && reason.contains("length"), "{reason}");
    // A truncated answer that happens to parse is still refused.
    let ok_but_cut = || {
        completion(
            r#"{"description": "", "rationale": "", "target_visible": false, "direction": 90}"#,
            "length",
        )
    };
    let (reason, _, _) =
        unusable_after_reask(ok_but_cut(), ok_but_cut(), QueryKind::Navigate).await;
    assert!(reason.contains("cut off"), "{reason}");
}

#[tokio::test]
async fn a_429_with_retry_after_is_waited_for() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    server.push(Reply::Raw(
        429,
        vec![("retry-after", "1".into())],
        r#"{"error": {"message": "slow down"}}"#.into(),
    ));
    let answer = r.navigate(&nav(&i)).await.unwrap();
    let usage = answer.usage.unwrap();
    assert_eq!((usage.requests, usage.retries), (2, 1));
    let seen = server.seen();
    let waited = seen[1].at - seen[0].at;
    assert!(waited >= Duration::from_millis(950), "waited {waited:?}");
    assert!(waited < Duration::from_millis(1800), "waited {waited:?}");
}

#[tokio::test]
async fn a_retry_after_beyond_the_cap_fails_at_once_as_transient() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    server.push(Reply::Raw(503, vec![("retry-after", "30".into())], "busy".into()));
    let begin = Instant::now();
    let err = r.navigate(&nav(&i)).await.unwrap_err();
    assert!(begin.elapsed() < Duration::from_secs(2));
    match &err {
        BackendError::Transport { transient, retry_after, usage, .. } => {
            assert!(*transient);
            assert_eq!(*retry_after, Some(Duration::from_secs(30)));
            assert_eq!(usage.unwrap().requests, 1);
        }
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains("Retry-After"), "{err}");
}

#[tokio::test]
async fn a_500_then_success_is_retried() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    server.push(Reply::Raw(500, vec![], "internal error".into()));
    server.push(Reply::Raw(502, vec![], "<html>bad gateway</html>".into()));
    let answer = r.navigate(&nav(&i)).await.unwrap();
    let usage = answer.usage.unwrap();
    assert_eq!((usage.requests, usage.retries, usage.images), (3, 2, 3));
    // Only the answered request reports tokens.
    assert_eq!(usage.prompt_tokens, 1000);
    // Every attempt sends the same bytes (the body is built once and shared).
    let seen = server.seen();
    assert_eq!(seen.len(), 3);
    assert!(seen.iter().all(|s| s.raw_body == seen[0].raw_body));
}

/// The data URL of the first image of a request.
fn first_image(seen: &common::Seen) -> String {
    seen.body["messages"][1]["content"][0]["image_url"]["url"].as_str().unwrap().to_owned()
}

#[tokio::test]
async fn correct_resends_the_panorama_of_navigate_and_a_new_panorama_is_encoded_anew() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    let initial = r.navigate(&nav(&i)).await.unwrap();
    let correct = CorrectRequest {
        navigate: nav(&i),
        initial_direction: initial.direction,
        historical_description: "a bedroom",
        historical_position: Point3::new(1.0, 0.0, 0.0),
        context: None,
    };
    r.correct(&correct).await.unwrap();
    // Another panorama (one view six times) of the same size: not the cached one.
    let mut other = inputs();
    other.panorama = LazyRgbImage::ready(
        draw::tile_panorama([i.obs.views[3].rgb.get(); 6], draw::PANORAMA_GAP_PX, true).unwrap(),
    );
    r.navigate(&nav(&other)).await.unwrap();
    let seen = server.seen();
    let urls: Vec<String> = seen.iter().map(first_image).collect();
    assert_eq!(urls[0], urls[1]);
    assert_ne!(urls[0], urls[2]);
    assert_eq!(decode_data_url(&urls[2]).1, other.panorama.width());
}

#[tokio::test]
async fn persistent_5xx_fails_as_transient_after_the_retries() {
    let server = StandIn::start(|_| Reply::Raw(503, vec![], "overloaded".into())).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    let err = r.navigate(&nav(&i)).await.unwrap_err();
    assert!(err.is_transient(), "{err}");
    assert_eq!(err.usage().unwrap().requests, 3);
    let text = err.to_string();
    assert!(text.contains("navigate request failed (transient)"), "{text}");
    assert!(
        text.contains("HTTP 503") && text.contains("overloaded") && text.contains("3 attempts"),
        "{text}"
    );
    assert!(text.ends_with(&format!("POST {}/v1/chat/completions", server.url())), "{text}");
}

#[tokio::test]
async fn a_server_that_never_answers_times_out() {
    let server = StandIn::start(|_| Reply::Hang).await;
    let mut c = config(&server.url());
    c.http.request_timeout_secs = 0.3;
    c.http.max_retries = 1;
    let r = reasoner(c);
    let i = inputs();
    let begin = Instant::now();
    let err = r.navigate(&nav(&i)).await.unwrap_err();
    let elapsed = begin.elapsed();
    assert!(
        elapsed >= Duration::from_millis(600) && elapsed < Duration::from_secs(3),
        "{elapsed:?}"
    );
    assert!(err.is_transient());
    assert!(
        err.to_string().contains("no answer within http.request_timeout_secs = 0.3 s"),
        "{err}"
    );
    assert_eq!(server.seen().len(), 2);
}

#[tokio::test]
async fn connection_refused_is_a_transient_transport_error() {
    let url = format!("http://127.0.0.1:{}", closed_port());
    let r = reasoner(config(&url));
    let i = inputs();
    let err = r.navigate(&nav(&i)).await.unwrap_err();
    assert!(err.is_transient(), "{err}");
    let text = err.to_string();
    assert!(text.contains("cannot connect") && text.contains("3 attempts"), "{text}");
    assert_eq!(err.usage().unwrap().retries, 2);
}

#[tokio::test]
async fn auth_and_model_errors_are_permanent_and_never_echo_the_key() {
    let server = StandIn::start(|_| {
        Reply::Json(401, json!({"error": {"message": format!("Incorrect API key provided: {KEY}"), "type": "invalid_request_error"}}))
    })
    .await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    let err = r.navigate(&nav(&i)).await.unwrap_err();
    assert!(!err.is_transient());
    assert_eq!(err.usage().unwrap().requests, 1, "a 401 is not retried");
    for text in [err.to_string(), format!("{err:?}")] {
        assert!(text.contains("HTTP 401") && text.contains("Incorrect API key provided"), "{text}");
        assert!(!text.contains(KEY) && !text.contains("0123456789"), "{text}");
    }
    let server = StandIn::start(|_| {
        Reply::Json(404, json!({"error": {"message": "The model `nope` does not exist"}}))
    })
    .await;
    let err = reasoner(config(&server.url())).navigate(&nav(&i)).await.unwrap_err();
    assert!(!err.is_transient() && err.to_string().contains("does not exist"), "{err}");
    let server =
        StandIn::start(|_| Reply::Raw(200, vec![], "<html>proxy login</html>".into())).await;
    let err = reasoner(config(&server.url())).navigate(&nav(&i)).await.unwrap_err();
    assert!(!err.is_transient() && err.to_string().contains("not a chat completion"), "{err}");
}

#[test]
fn the_api_key_is_in_no_debug_info_or_config_output() {
    let mut c = config("http://127.0.0.1:9");
    c.api_key_env = "RMN_TEST_KEY_VAR".into();
    let r = reasoner(c.clone());
    assert!(r.has_api_key());
    // Credentials in the URL go without a key (with one they are refused: two credentials).
    let in_url = config("http://user:pw-in-url@127.0.0.1:9");
    let r_url = OpenAiReasoner::with_api_key(in_url, None).unwrap();
    let outputs = [
        format!("{r:?}"),
        serde_json::to_string(&r.info()).unwrap(),
        serde_json::to_string(&c).unwrap(),
        format!("{:?}", ApiKey::new(KEY).unwrap()),
    ];
    for text in &outputs {
        assert!(!text.contains(KEY) && !text.contains("0123456789"), "{text}");
    }
    let info = serde_json::to_string(&r_url.info()).unwrap();
    assert!(info.contains("\"base_url\":\"http://127.0.0.1:9/v1\""), "{info}");
    for text in [info, format!("{r_url:?}")] {
        assert!(!text.contains("pw-in-url"), "{text}");
    }
    let info = serde_json::to_string(&r.info()).unwrap();
    assert!(info.contains("RMN_TEST_KEY_VAR") && info.contains("\"api_key_present\":true"));
}

#[test]
fn configs_have_defaults_refuse_unknown_fields_and_name_bad_ones() {
    let c: OpenAiConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(c, OpenAiConfig::default());
    assert_eq!(c.api_key_env, "OPENAI_API_KEY");
    assert_eq!(c.structured_output, StructuredOutput::JsonSchema);
    let c: OpenAiConfig = serde_json::from_value(json!({"structured_output": "json_object", "max_tokens_field": "max_completion_tokens", "http": {"max_retries": 1}})).unwrap();
    assert_eq!(c.http.max_retries, 1);
    assert_eq!(c.http.request_timeout_secs, HttpPolicy::default().request_timeout_secs);
    let err = serde_json::from_value::<OpenAiConfig>(json!({"api_key": "sk"})).unwrap_err();
    assert!(err.to_string().contains("unknown field `api_key`"), "{err}");
    for (field, bad) in [
        ("base_url", json!({"base_url": "localhost:8000"})),
        ("temperature", json!({"temperature": 3.0})),
        ("max_tokens", json!({"max_tokens": 0})),
        ("jpeg_quality", json!({"jpeg_quality": 0})),
        ("http.max_concurrency", json!({"http": {"max_concurrency": 0}})),
        ("max_tokens", json!({"max_tokens": 10_000_001})),
        ("max_image_side_px", json!({"max_image_side_px": 65_536})),
        ("http.request_timeout_secs", json!({"http": {"request_timeout_secs": 1e300}})),
        ("http.max_response_bytes", json!({"http": {"max_response_bytes": 0}})),
        ("http.max_concurrency", json!({"http": {"max_concurrency": u64::MAX}})),
    ] {
        let c: OpenAiConfig = serde_json::from_value(bad).unwrap();
        let err = OpenAiReasoner::new(c).unwrap_err().to_string();
        assert!(err.contains(&format!("`{field}`")), "{field}: {err}");
    }
    let r: RamConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(r, RamConfig::default());
    let bad: RamConfig = serde_json::from_value(json!({"threshold": 1.5})).unwrap();
    assert!(RamTagger::new(bad).unwrap_err().to_string().contains("`threshold`"));
}

/// Compares `actual` with `tests/snapshots/<name>.txt`; `UPDATE_SNAPSHOTS=1` rewrites it.
fn snapshot(name: &str, actual: &str) {
    let path = format!("{}/tests/snapshots/{name}.txt", env!("CARGO_MANIFEST_DIR"));
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let expected = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{path}: {e} (run with UPDATE_SNAPSHOTS=1 to create it)"));
    assert_eq!(actual, expected, "prompt {name} changed (UPDATE_SNAPSHOTS=1 to accept)");
}

#[test]
fn prompt_snapshots() {
    let tags: Vec<ViewTags> = ViewLabel::ALL
        .iter()
        .zip([
            &["armchair", "lamp", "carpet", "sofa"][..],
            &[],
            &["door"],
            &["bed", "nightstand"],
            &["tv screen"],
            &["window"],
        ])
        .map(|(&view, t)| ViewTags {
            view,
            tags: t.iter().map(|s| (*s).to_owned()).collect(),
            usage: None,
        })
        .collect();
    let show = |p: &prompts::Prompt| format!("[system]\n{}\n\n[user]\n{}\n", p.system, p.user);
    snapshot("navigate", &show(&prompts::navigate("tv_monitor", Some(&tags))));
    snapshot("navigate_without_tags", &show(&prompts::navigate("bed", None)));
    snapshot(
        "correct",
        &show(&prompts::correct(
            "sofa",
            Some(&tags),
            ViewLabel::Deg90,
            "a kitchen with a fridge and a table",
            None,
        )),
    );
    let context = CorrectionContext {
        initial_rationale: Some("an open door"),
        steps_ago: 5,
        distance_m: 3.24,
    };
    snapshot(
        "correct_with_context",
        &show(&prompts::correct(
            "sofa",
            Some(&tags),
            ViewLabel::Deg90,
            "a kitchen with a fridge and a table",
            Some(&context),
        )),
    );
    snapshot("verify", &show(&prompts::verify("sofa", ViewLabel::Deg210)));
    snapshot(
        "select_explore",
        &show(&prompts::select_action("toilet", ViewLabel::Deg330, 5, ActionMode::Explore)),
    );
    snapshot(
        "select_approach",
        &show(&prompts::select_action("chair", ViewLabel::Deg30, 3, ActionMode::Approach)),
    );
    // Verification is one module: only the verify prompt asks to rule out look-alikes; the
    // approach prompt keeps only WMNav's approach rule (answer 0 when no arrow ends near it).
    let approach = prompts::select_action("chair", ViewLabel::Deg30, 3, ActionMode::Approach);
    assert!(!approach.user.contains("Look-alikes") && !approach.user.contains("not sure"));
    assert!(approach.user.contains("If no arrow ends near the chair, answer 0."));
    assert!(prompts::verify("chair", ViewLabel::Deg30).user.contains("Look-alikes do not count"));
    // The panorama's labels are white on black (geometry::draw::tile_panorama), as it says.
    let navigate = prompts::navigate("bed", None);
    assert!(navigate.user.contains("written in white on a black box"));
    assert!(!navigate.user.contains("in red"));
    snapshot("reask", &prompts::reask("\"direction\" 45 is not one of 30, 90, 150, 210, 270, 330"));
    assert_eq!(prompts::target_name("tv_monitor"), "tv screen");
    assert_eq!(prompts::target_name("chest_of_drawers"), "chest of drawers");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_episode_runs_end_to_end_with_both_http_backends() {
    let vlm = StandIn::start(sensible).await;
    let ram =
        StandIn::start(|_| Reply::Json(200, json!({"tags": "couch | television | lamp"}))).await;
    let reasoner: Arc<dyn Reasoner> = Arc::new(reasoner(config(&vlm.url())));
    let tagger: Arc<dyn Tagger> = Arc::new(
        RamTagger::new(RamConfig { url: ram.url(), http: fast_policy(), ..RamConfig::default() })
            .unwrap(),
    );
    let agent_config = AgentConfig { max_steps: 6, ..AgentConfig::default() };
    let mut agent = Agent::new(agent_config, reasoner, Some(tagger)).unwrap();
    let (mut env, target) = common::environment();
    let run = run_episode(&mut agent, &mut env, &target, 3, |_, _| {}).await.unwrap();
    assert_eq!(run.records.len(), 6);
    let stats = EpisodeStats::of(&run.records);
    println!("{stats:?}");
    assert!(stats.vlm_requests >= 12, "navigate and select every step: {stats:?}");
    assert_eq!(stats.tag_requests, 36);
    assert_eq!((stats.retries, stats.reasks, stats.parse_fallbacks), (0, 0, 0));
    assert_eq!(stats.prompt_tokens, 1000 * u64::from(stats.vlm_requests));
    let first = &run.records[0];
    // 𝒮ₜ holds RAM's words as RAM returned them (the paper's S_t).
    assert_eq!(first.tags.as_ref().unwrap()[0].tags, ["couch", "television", "lamp"]);
    assert_eq!(first.tag_usage.unwrap().images, 6);
    let json = serde_json::to_string(first).unwrap();
    assert!(json.contains("\"usage\":{\"requests\":1"), "{json}");
    assert!(!json.contains(KEY));
    let text = vlm.seen()[0].body["messages"][1]["content"][1]["text"].as_str().unwrap().to_owned();
    assert!(text.contains("Angle 30: couch, television, lamp"), "{text}");
}

#[tokio::test]
async fn an_infrastructure_failure_ends_the_episode_with_a_categorised_error() {
    let url = format!("http://127.0.0.1:{}", closed_port());
    let reasoner: Arc<dyn Reasoner> = Arc::new(reasoner(config(&url)));
    let mut agent_config = AgentConfig::default();
    agent_config.modules.semantic_grounding = false;
    let mut agent = Agent::new(agent_config, reasoner, None).unwrap();
    let (mut env, target) = common::environment();
    let err = run_episode(&mut agent, &mut env, &target, 3, |_, _| {}).await.unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("navigate request failed (transient)") && text.contains("cannot connect"),
        "{text}"
    );
    match err {
        rememnav_agent::AgentError::Backend(e) => assert!(e.is_transient()),
        other => panic!("{other:?}"),
    }
}

#[tokio::test]
async fn base_urls_join_to_the_documented_request_paths() {
    let server = StandIn::start(sensible).await;
    let i = inputs();
    let host = server.addr;
    for (base, path, query) in [
        (format!("http://{host}/v1"), "/v1/chat/completions", None),
        (format!("http://{host}/v1/"), "/v1/chat/completions", None),
        (format!("http://{host}/v1/?x=1"), "/v1/chat/completions", Some("x=1")),
        (
            format!("http://{host}/proxy/v1?a=b&c=d#frag"),
            "/proxy/v1/chat/completions",
            Some("a=b&c=d"),
        ),
        (format!("http://{host}"), "/chat/completions", None),
    ] {
        let r = reasoner(OpenAiConfig { base_url: base.clone(), ..config(&server.url()) });
        r.navigate(&nav(&i)).await.unwrap();
        let seen = server.seen();
        let last = seen.last().unwrap();
        assert_eq!((last.path.as_str(), last.query.as_deref()), (path, query), "{base}");
    }
}

#[tokio::test]
async fn credentials_in_the_url_are_sent_as_basic_auth_and_never_shown() {
    let server = StandIn::start(sensible).await;
    let i = inputs();
    let base = format!("http://user:pa55word@{}/v1?key=q-secret", server.addr);
    let r =
        OpenAiReasoner::with_api_key(OpenAiConfig { base_url: base.clone(), ..config("") }, None)
            .unwrap();
    r.navigate(&nav(&i)).await.unwrap();
    let seen = server.seen();
    let auth = seen[0].headers.get("authorization").unwrap().to_str().unwrap();
    // base64("user:pa55word") = "dXNlcjpwYTU1d29yZA==".
    assert_eq!(auth, "Basic dXNlcjpwYTU1d29yZA==");
    assert_eq!(seen[0].query.as_deref(), Some("key=q-secret"));
    let info = serde_json::to_string(&r.info()).unwrap();
    assert!(!info.contains("pa55word") && !info.contains("q-secret"), "{info}");
    server.push(Reply::Raw(401, vec![], "no".into()));
    let err = r.navigate(&nav(&i)).await.unwrap_err().to_string();
    assert!(
        !err.contains("pa55word") && !err.contains("q-secret") && !err.contains("user@"),
        "{err}"
    );
    // Credentials and a key would send two Authorization headers: refused, the URL shown bare.
    let err = OpenAiReasoner::with_api_key(
        OpenAiConfig { base_url: base, ..config("") },
        ApiKey::new(KEY),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("base_url") && !err.contains("pa55word"), "{err}");
}

#[tokio::test]
async fn a_huge_retry_after_is_refused_at_once_not_a_panic() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    for value in ["1e300", "18446744073709551616", "Fri, 31 Dec 9999 23:59:59 GMT"] {
        server.push(Reply::Raw(429, vec![("retry-after", value.into())], "slow down".into()));
        let begin = Instant::now();
        let err = r.navigate(&nav(&i)).await.unwrap_err();
        assert!(begin.elapsed() < Duration::from_secs(2), "{value}");
        match &err {
            BackendError::Transport { transient: true, retry_after, .. } => {
                assert_eq!(
                    *retry_after,
                    Some(rememnav_agent::http::RETRY_AFTER_CEILING),
                    "{value}"
                );
            }
            other => panic!("{value}: {other:?}"),
        }
    }
}

#[tokio::test]
async fn a_body_over_the_cap_is_a_permanent_error_and_an_error_body_only_an_excerpt() {
    let server = StandIn::start(sensible).await;
    let policy = HttpPolicy { max_response_bytes: 4096, ..fast_policy() };
    let r = reasoner(OpenAiConfig { http: policy, ..config(&server.url()) });
    let i = inputs();
    let big = format!("{{\"choices\": [], \"pad\": \"{}\"}}", "x".repeat(5000));
    server.push(Reply::Raw(200, vec![("content-type", "application/json".into())], big.clone()));
    let err = r.navigate(&nav(&i)).await.unwrap_err();
    assert!(!err.is_transient(), "{err}");
    assert!(err.to_string().contains("http.max_response_bytes = 4096"), "{err}");
    assert_eq!(err.usage().unwrap().requests, 1, "not retried");
    // An error answer of any size is cut to an excerpt, and still retried when transient.
    server.push(Reply::Raw(503, vec![], big));
    let answer = r.navigate(&nav(&i)).await.unwrap();
    assert_eq!(answer.usage.unwrap().retries, 1);
}

#[tokio::test]
async fn absurd_token_counts_are_counted_as_unusable_not_added() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(config(&server.url()));
    let i = inputs();
    let answer =
        r#"{"description": "d", "rationale": "r", "target_visible": false, "direction": 90}"#;
    let body = |usage: Value| {
        Reply::Json(
            200,
            json!({"choices": [{"message": {"content": answer}, "finish_reason": "stop"}],
            "usage": usage}),
        )
    };
    let cases = [
        (json!({"prompt_tokens": u64::MAX, "completion_tokens": 5}), (0, 5, 1)),
        (json!({"prompt_tokens": -1, "completion_tokens": 1.5}), (0, 0, 2)),
        (json!({"prompt_tokens": "700", "completion_tokens": 30.0}), (700, 30, 0)),
        (json!({"prompt_tokens": "lots", "completion_tokens": [1]}), (0, 0, 2)),
        (json!("not an object"), (0, 0, 2)),
        (json!({"prompt_tokens": 10_000_001, "completion_tokens": 10_000_000}), (0, 10_000_000, 1)),
    ];
    for (usage, (prompt, completion, unusable)) in cases {
        server.push(body(usage.clone()));
        let got = r.navigate(&nav(&i)).await.unwrap().usage.unwrap();
        assert_eq!(
            (got.prompt_tokens, got.completion_tokens, got.unusable_token_counts),
            (prompt, completion, unusable),
            "{usage}"
        );
    }
}

#[tokio::test]
async fn an_over_long_answer_is_unusable_and_kept_as_an_excerpt() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(OpenAiConfig { reask: false, max_tokens: 16, ..config(&server.url()) });
    let i = inputs();
    // 16 tokens allow 64 KiB (the floor); this answer is 100 KB of valid JSON.
    let long = format!(
        r#"{{"direction": 90, "target_visible": false, "rationale": "{}"}}"#,
        "a".repeat(100_000)
    );
    server.push(completion(&long, "stop"));
    match r.navigate(&nav(&i)).await.unwrap_err() {
        BackendError::Unusable { reason, raw, .. } => {
            assert!(reason.contains("bytes long"), "{reason}");
            let raw = raw.unwrap();
            assert!(raw.len() < 2_000 && raw.ends_with("bytes in all)"), "{}", raw.len());
        }
        other => panic!("{other:?}"),
    }
}

#[tokio::test]
async fn wrong_types_and_deep_nesting_are_categorised_errors() {
    let server = StandIn::start(sensible).await;
    let r = reasoner(OpenAiConfig { reask: false, ..config(&server.url()) });
    let i = inputs();
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    server.push(Reply::Raw(200, vec![], format!(r#"{{"choices": {deep}}}"#)));
    let err = r.navigate(&nav(&i)).await.unwrap_err();
    assert!(matches!(err, BackendError::Transport { transient: false, .. }), "{err}");
    assert!(err.to_string().contains("not a chat completion"), "{err}");
    server.push(Reply::Json(200, json!({"choices": [{"message": {"content": 7}}]})));
    let err = r.navigate(&nav(&i)).await.unwrap_err();
    assert!(err.to_string().contains("not a chat completion"), "{err}");
    // A deeply nested answer text is unusable (the loose parser's depth bound), not a crash.
    let nested = format!("{{\"direction\": {}90{}}}", "[".repeat(20_000), "]".repeat(20_000));
    server.push(completion(&nested, "stop"));
    let err = r.navigate(&nav(&i)).await.unwrap_err();
    assert!(matches!(err, BackendError::Unusable { .. }), "{err}");
    // The model id, finish reason and usage may have any type: the answer is still used.
    server.push(Reply::Json(
        200,
        json!({"model": {"x": 1}, "choices": [{"finish_reason": 3,
        "message": {"content": r#"{"direction": 90, "target_visible": false}"#}}], "usage": [1]}),
    ));
    assert!(r.navigate(&nav(&i)).await.is_ok());
}
