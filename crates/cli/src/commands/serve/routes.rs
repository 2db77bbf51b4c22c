//! The routes, the authentication and metrics layer, and the handlers.
//!
//! A step's CPU work (parsing, base64 and image decoding, the decision step, encoding the
//! answer) runs on a blocking thread that drives the agent's model calls with `block_on` on the
//! service's runtime, as `rememnav eval` runs an episode: the runtime's workers stay free for
//! connections and timers while episodes decode and decide.

use std::ops::Range;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use axum::Router;
use axum::extract::{DefaultBodyLimit, MatchedPath, Path, Request, State};
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use rememnav_agent::recording::{EpisodeRecorder, RecordingMeta, RecordingOptions};
use rememnav_agent::{Agent, AgentConfig, Reasoner, Tagger};
use rememnav_geometry::{Action, CameraIntrinsics, CameraMount};
use serde_json::{Value, json};
use subtle::ConstantTimeEq;

use super::api::{
    self, BusyEpisode, CameraOut, CreateEpisode, Created, Decision, Deleted, End, EpisodeState,
    Expect, GoalBufferOut, Health, IdleEpisode, MemoryNodeOut, MemoryOut, StepReply, StepRequest,
};
use super::body::{self, BodyLimits, Form, PooledBuffer};
use super::budget::{BodyBudget, DecodeBudget};
use super::conn::OpenConnections;
use super::decode::Parts;
use super::error::ApiError;
use super::lift::{self, Lifted};
use super::metrics::{Gauges, MethodLabel, Metrics, Route};
use super::pool::Pools;
use super::state::{Episode, Registry, StepsInFlight};

/// Everything the handlers share.
pub(super) struct Service {
    /// Live episodes.
    pub registry: Registry,
    /// Counters for `/metrics`.
    pub metrics: Arc<Metrics>,
    /// The reasoner shared by every episode (one HTTP client and connection pool).
    pub reasoner: Arc<dyn Reasoner>,
    /// The tagger, when one is configured.
    pub tagger: Option<Arc<dyn Tagger>>,
    /// The agent configuration episodes start from.
    pub agent: AgentConfig,
    /// The camera episodes start from.
    pub camera: (CameraIntrinsics, CameraMount),
    /// The bearer token every request must carry, when set.
    pub token: Option<Token>,
    /// How request bodies are read (size, time).
    pub body: BodyLimits,
    /// Buffers reused from step to step (bodies, base64 scratch, decoded images).
    pub pools: Arc<Pools>,
    /// Largest image side accepted.
    pub max_image_side_px: u32,
    /// Where recordings go, when they are allowed.
    pub record_dir: Option<PathBuf>,
    /// The live view (`--live`).
    pub live: Option<crate::eval::hook::LiveView>,
    /// An oracle backend answers from the privileged channel, so steps must send semantics.
    pub needs_semantics: bool,
    /// The service's settings (never secrets), for `/healthz` and recordings.
    pub settings: Value,
    /// What decoding steps' images may take.
    pub decode_budget: Arc<DecodeBudget>,
    /// What request bodies in memory may take together.
    pub body_budget: Arc<BodyBudget>,
    /// Steps running now, for the shutdown.
    pub steps_in_flight: Arc<StepsInFlight>,
    /// Connections open now, for `/metrics`.
    pub open_connections: Arc<OpenConnections>,
}

/// The longest bearer token, bytes: tokens are compared padded to this length, so that the
/// comparison takes the same time whatever either length is.
pub(super) const MAX_TOKEN_BYTES: usize = 1024;

/// The largest `POST /v1/episodes` body, bytes (a create is a few kilobytes; this leaves room
/// for the longest `instance_categories`).
pub(super) const MAX_CREATE_BODY_BYTES: usize = 8 << 20;

/// The service's bearer token, padded to [`MAX_TOKEN_BYTES`].
pub(super) struct Token {
    padded: Box<[u8; MAX_TOKEN_BYTES]>,
    len: u64,
}

impl Token {
    /// The token `bytes` (at most [`MAX_TOKEN_BYTES`]; the caller checks, longer is cut).
    pub(super) fn new(bytes: &[u8]) -> Self {
        let mut padded = Box::new([0u8; MAX_TOKEN_BYTES]);
        let len = bytes.len().min(MAX_TOKEN_BYTES);
        padded[..len].copy_from_slice(&bytes[..len]);
        Self { padded, len: len as u64 }
    }

    /// Whether `sent` is the token, in time independent of where they differ and of both
    /// lengths (a token longer than any accepted is refused on its public bound alone).
    pub(super) fn matches(&self, sent: &[u8]) -> bool {
        if sent.len() > MAX_TOKEN_BYTES {
            return false;
        }
        let mut padded = [0u8; MAX_TOKEN_BYTES];
        padded[..sent.len()].copy_from_slice(sent);
        let same_bytes = padded.ct_eq(&self.padded[..]);
        let same_len = (sent.len() as u64).ct_eq(&self.len);
        (same_bytes & same_len).into()
    }
}

/// The credentials of an `Authorization: Bearer <token>` header value (the scheme in any case,
/// RFC 9110 §11.1); `None` for another scheme.
fn bearer(value: &[u8]) -> Option<&[u8]> {
    let value = value.trim_ascii();
    let split = value.iter().position(|b| *b == b' ' || *b == b'\t')?;
    let (scheme, rest) = value.split_at(split);
    scheme.eq_ignore_ascii_case(b"bearer").then(|| rest.trim_ascii())
}

/// The error code of an error answer, for the metrics layer.
#[derive(Debug, Clone, Copy)]
struct ErrorCode(&'static str);

/// An `ApiError` as a response carrying its code for the metrics layer.
fn error_response(error: ApiError) -> Response {
    let code = error.code;
    let mut response = error.into_response();
    response.extensions_mut().insert(ErrorCode(code));
    response
}

/// JSON bytes as a response.
fn json_bytes(status: StatusCode, body: Vec<u8>) -> Response {
    let mut response = (status, body).into_response();
    response
        .headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    response
}

fn json_value(status: StatusCode, value: &impl serde::Serialize) -> Response {
    match serde_json::to_vec(value) {
        Ok(body) => json_bytes(status, body),
        Err(e) => error_response(ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            format!("the answer is not serialisable: {e}"),
        )),
    }
}

/// The router with every route, the body limit and the auth/metrics layer.
pub(super) fn router(service: Arc<Service>) -> Router {
    let max_body_bytes = service.body.max_bytes;
    Router::new()
        .route("/v1/episodes", post(create))
        .route("/v1/episodes/{id}", get(show).delete(delete))
        .route("/v1/episodes/{id}/step", post(step))
        .route("/healthz", get(healthz))
        .route("/metrics", get(metrics))
        .route("/openapi.json", get(openapi))
        .fallback(|| async {
            error_response(ApiError::new(
                StatusCode::NOT_FOUND,
                "no_route",
                "no such route (see /openapi.json)",
            ))
        })
        .method_not_allowed_fallback(|method: Method| async move {
            error_response(ApiError::new(
                StatusCode::METHOD_NOT_ALLOWED,
                "method_not_allowed",
                format!("{method} is not allowed on this route (see /openapi.json)"),
            ))
        })
        .layer(DefaultBodyLimit::max(max_body_bytes))
        .layer(middleware::from_fn_with_state(Arc::clone(&service), guard))
        .with_state(service)
}

/// Authentication (when a token is set) and metrics, around every route. A request refused by
/// authentication is counted by one unlabelled counter only: whatever its path and method, it
/// creates no series.
async fn guard(State(service): State<Arc<Service>>, request: Request, next: Next) -> Response {
    let began = Instant::now();
    let method = MethodLabel::of(request.method());
    let route = Route::of(request.extensions().get::<MatchedPath>().map(MatchedPath::as_str));
    let authorised = service.token.as_ref().is_none_or(|token| {
        request
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| bearer(v.as_bytes()))
            .is_some_and(|sent| token.matches(sent))
    });
    if !authorised {
        service.metrics.unauthorized();
        return ApiError::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            "this service needs `Authorization: Bearer <token>` (the token of its --token-env)",
        )
        .into_response();
    }
    let response = next.run(request).await;
    let status = response.status().as_u16();
    service.metrics.request(route, method, status, began.elapsed().as_secs_f64());
    if let Some(ErrorCode(code)) = response.extensions().get::<ErrorCode>() {
        service.metrics.error(code);
    }
    response
}

fn unknown(id: &str) -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "unknown_episode",
        format!("no episode {id:?} (never created, deleted, or dropped after the idle timeout)"),
    )
}

fn busy(id: &str) -> ApiError {
    ApiError::new(
        StatusCode::CONFLICT,
        "step_in_progress",
        format!("a step of episode {id} is still running; send the next step after its answer"),
    )
}

/// Start an episode.
#[utoipa::path(
    post,
    path = "/v1/episodes",
    operation_id = "createEpisode",
    request_body = CreateEpisode,
    responses(
        (status = 201, description = "The episode started", body = Created),
        (status = 400, description = "Malformed JSON (invalid_json) or a bad field, named \
            (invalid_field)", body = super::error::Body),
        (status = 401, description = "Missing or wrong bearer token (unauthorized)", body = super::error::Body),
        (status = 408, description = "The body did not arrive within --body-timeout-s \
            (body_timeout; the connection is closed)", body = super::error::Body),
        (status = 413, description = "Body beyond --max-body-mib (body_too_large), camera \
            beyond --max-image-side (image_too_large) or its six decoded views beyond \
            --max-step-decode-mib (step_too_large)", body = super::error::Body),
        (status = 429, description = "--max-episodes episodes are alive (too_many_episodes), or \
            the bodies in memory hold the service's --body-budget-mib (body_budget_exhausted)", body = super::error::Body),
        (status = 500, description = "The recording could not be started (recording_failed)", body = super::error::Body),
    ),
)]
pub(super) async fn create(State(service): State<Arc<Service>>, request: Request) -> Response {
    let limits =
        BodyLimits { max_bytes: service.body.max_bytes.min(MAX_CREATE_BODY_BYTES), ..service.body };
    let body = match read_body(&service, request, limits).await {
        Ok(body) => body,
        Err(e) => return error_response(e),
    };
    match create_episode(&service, &body) {
        Ok(created) => {
            service.metrics.created();
            json_value(StatusCode::CREATED, &created)
        }
        Err(e) => error_response(e),
    }
}

/// Reads a request's body within `limits` into a pooled buffer.
async fn read_body(
    service: &Service,
    request: Request,
    limits: BodyLimits,
) -> Result<PooledBuffer, ApiError> {
    let content_length = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    body::read(request.into_body(), content_length, limits, &service.pools, &service.body_budget)
        .await
}

fn create_episode(service: &Service, body: &[u8]) -> Result<Created, ApiError> {
    let request: CreateEpisode = api::parse(body)?;
    let target = request.target()?;
    let name = request.name()?;
    let instance_categories = request.instance_categories()?;
    let config = request.agent_config(&service.agent)?;
    let (intrinsics, mount) = request.camera(service.camera, service.max_image_side_px)?;
    // The decoded views alone of a step of this camera must fit one step's decoding limit.
    service.decode_budget.check_step(
        api::decoded_view_bytes(
            intrinsics.width(),
            intrinsics.height(),
            instance_categories.is_some(),
        ),
        "camera",
    )?;
    let tagger = if config.modules.semantic_grounding {
        Some(service.tagger.clone().ok_or_else(|| {
            ApiError::field(
                "config.modules.semantic_grounding",
                "the service has no tagger (--tagger none): send false",
            )
        })?)
    } else {
        None
    };
    let mut agent = Agent::new(config, Arc::clone(&service.reasoner), tagger)
        .map_err(|e| ApiError::agent(&e).with(StatusCode::BAD_REQUEST, "invalid_field"))?;
    agent
        .reset(&target, request.episode_seed)
        .map_err(|e| ApiError::field("target", e.to_string()))?;
    let id = service.registry.fresh_id();
    let (recorder, recording_path) = if request.record {
        let dir = service.record_dir.as_ref().ok_or_else(|| {
            ApiError::field(
                "record",
                "this service records nothing: start it with --record-dir DIR",
            )
        })?;
        let path = dir.join(crate::paths::file_name_for_id(&id, "mcap"));
        let meta = RecordingMeta {
            episode_id: id.clone(),
            scene_id: name.unwrap_or_else(|| "service".into()),
            target: target.clone(),
            reasoner: service.reasoner.info(),
            tagger: agent.tagger().map(|t| t.info()),
            config: json!({
                "agent": config,
                "camera": CameraOut::of(&intrinsics, &mount),
                "service": service.settings,
            }),
        };
        let recorder = std::fs::create_dir_all(dir)
            .map_err(|e| e.to_string())
            .and_then(|()| {
                EpisodeRecorder::create(&path, &meta, RecordingOptions::default())
                    .map_err(|e| e.to_string())
            })
            .map_err(|e| {
                ApiError::new(
                    StatusCode::INTERNAL_SERVER_ERROR,
                    "recording_failed",
                    format!("cannot record to {}: {e}", path.display()),
                )
            })?;
        (Some(recorder), Some(path))
    } else {
        (None, None)
    };
    let created = Created {
        episode_id: id.clone(),
        target,
        config,
        camera: CameraOut::of(&intrinsics, &mount),
        recording: recording_path.as_ref().map(|p| p.display().to_string()),
    };
    let live = service.live.as_ref().and_then(|l| l.episode(&id));
    let episode = Episode {
        live,
        agent,
        intrinsics,
        mount,
        instance_categories: instance_categories.map(Arc::new),
        steps: 0,
        end: None,
        last_reply: None,
        recorder,
        recording_path,
    };
    service.registry.insert(id, episode).map_err(|full| {
        ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "too_many_episodes",
            format!(
                "{} episodes are alive, the service's --max-episodes; delete finished ones",
                full.max_episodes
            ),
        )
    })?;
    Ok(created)
}

/// A step request's body: its bytes, the boundary when it is `multipart/form-data`, and how
/// long reading it took.
struct StepBody {
    bytes: PooledBuffer,
    boundary: Option<String>,
    receive_s: f64,
}

impl StepBody {
    /// Where the JSON is in the body, and the binary parts of a multipart body (split here, on
    /// the step's blocking thread: it scans the whole body).
    fn split(&self) -> Result<(Range<usize>, Option<Form>), ApiError> {
        split_step_body(&self.bytes, self.boundary.as_deref())
    }
}

/// Where the JSON is in a step body, and the binary parts when it is `multipart/form-data`
/// with `boundary`.
pub(super) fn split_step_body(
    bytes: &[u8],
    boundary: Option<&str>,
) -> Result<(Range<usize>, Option<Form>), ApiError> {
    let Some(boundary) = boundary else { return Ok((0..bytes.len(), None)) };
    let mut form = body::parse_form(bytes, boundary)?;
    let json = form.parts.remove("request").ok_or_else(|| {
        ApiError::field("request", "a multipart step needs a part named `request` holding the JSON")
    })?;
    Ok((json, Some(form)))
}

/// The step request in `lifted` (the lifted form of `json`); when it does not parse, the error
/// is that of `json` as sent (positions, values), not of its skeleton.
pub(super) fn parse_step_request<'l>(
    lifted: &'l Lifted<'_>,
    json: &[u8],
) -> Result<StepRequest<'l>, ApiError> {
    match api::parse(lifted.json()) {
        Ok(request) => Ok(request),
        Err(e) if lifted.lifted_any() => Err(api::parse::<StepRequest>(json).err().unwrap_or(e)),
        Err(e) => Err(e),
    }
}

/// Reads a step body: `application/json`, or `multipart/form-data` with the JSON in a part named
/// `request` and binary parts that its `{"part": name}` fields refer to (a content type without
/// a usable boundary is refused before the body is read).
async fn read_step_body(service: &Service, request: Request) -> Result<StepBody, ApiError> {
    let began = Instant::now();
    let content_type = request
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .map(str::to_owned)
        .unwrap_or_default();
    let multipart = content_type.trim_start().to_ascii_lowercase().starts_with("multipart/");
    let boundary = if multipart { Some(body::boundary(&content_type)?) } else { None };
    let bytes = read_body(service, request, service.body).await?;
    Ok(StepBody { bytes, boundary, receive_s: began.elapsed().as_secs_f64() })
}

/// One decision step: observation in, action out.
#[utoipa::path(
    post,
    path = "/v1/episodes/{id}/step",
    operation_id = "step",
    params(("id" = String, Path, description = "The episode's id (from createEpisode)")),
    request_body(
        description = "The StepRequest as JSON, or as multipart/form-data: the JSON in the part \
            named `request`, whose `data` fields name the other parts (`{\"part\": \
            \"rgb_30\"}`), which hold raw bytes (no base64). The cheapest way to send numpy \
            arrays: raw RGB8, float32 depth, uint32 ids.",
        content(
            (StepRequest = "application/json"),
            (super::openapi::StepMultipart = "multipart/form-data",
                encoding(("request" = (content_type = "application/json")))),
        ),
    ),
    responses(
        (status = 200, description = "The action and the decision in brief", body = StepReply),
        (status = 400, description = "Malformed JSON or multipart (invalid_json, \
            invalid_multipart), a bad field (invalid_field), or an observation that does not fit \
            the episode (invalid_observation): missing views, wrong image sizes, non-finite \
            numbers", body = super::error::Body),
        (status = 401, description = "Missing or wrong bearer token (unauthorized)", body = super::error::Body),
        (status = 404, description = "Unknown or expired episode (unknown_episode)", body = super::error::Body),
        (status = 408, description = "The body did not arrive within --body-timeout-s \
            (body_timeout; the connection is closed)", body = super::error::Body),
        (status = 409, description = "A step of this episode is still running \
            (step_in_progress), the step number does not match (step_mismatch), or the episode \
            is over (episode_over)", body = super::error::Body),
        (status = 413, description = "Body beyond --max-body-mib (body_too_large), an image \
            whose header declares a side beyond --max-image-side (image_too_large, nothing \
            decoded), or a step whose decoding would take more than --max-step-decode-mib \
            (step_too_large)", body = super::error::Body),
        (status = 429, description = "The steps in flight hold the service's \
            --decode-budget-mib (decode_budget_exhausted), or the bodies in memory its \
            --body-budget-mib (body_budget_exhausted); Retry-After says when to send the step \
            again (it did not advance)", body = super::error::Body),
        (status = 500, description = "The agent's own failure (agent_error, internal)", body = super::error::Body),
        (status = 502, description = "The VLM or tagging server refused the request or broke \
            its contract (backend_failed, kind backend)", body = super::error::Body),
        (status = 504, description = "The VLM or tagging server timed out or kept failing \
            after the retries (backend_failed, kind backend_transient)", body = super::error::Body),
    ),
)]
pub(super) async fn step(
    State(service): State<Arc<Service>>,
    Path(id): Path<String>,
    request: Request,
) -> Response {
    let body = match read_step_body(&service, request).await {
        Ok(body) => body,
        Err(e) => return error_response(e),
    };
    let Some(slot) = service.registry.get(&id) else { return error_response(unknown(&id)) };
    let Ok(guard) = Arc::clone(&slot.episode).try_lock_owned() else {
        return error_response(busy(&id));
    };
    let handle = tokio::runtime::Handle::current();
    let shared = Arc::clone(&service);
    let in_flight = service.steps_in_flight.enter();
    let task = tokio::task::spawn_blocking(move || {
        let _in_flight = in_flight;
        let mut guard = guard;
        run_step(&shared, &handle, &mut guard, &id, body)
    });
    let result = task.await;
    slot.touch();
    match result {
        Ok(Ok(bytes)) => json_bytes(StatusCode::OK, bytes),
        Ok(Err(e)) => error_response(e),
        Err(e) => error_response(ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            format!("the step task failed: {e}"),
        )),
    }
}

/// Whether a step request numbered `step` (if it says) can run on `episode` now: `Some` answer
/// for a retry of the step just answered, an error when the episode is over or expects
/// another step, `None` to go on.
fn settled(episode: &Episode, id: &str, step: Option<u32>) -> Result<Option<Vec<u8>>, ApiError> {
    if let (Some(asked), Some((last, bytes))) = (step, &episode.last_reply)
        && asked == *last
    {
        // A retry of the step just answered (the answer was lost): the same answer again.
        return Ok(Some(bytes.clone()));
    }
    if let Some(end) = episode.end {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "episode_over",
            format!(
                "episode {id} is over ({}) after {} steps; create a new one",
                match end {
                    End::Stopped => "the agent stopped",
                    End::StepLimit => "the step limit",
                },
                episode.steps
            ),
        ));
    }
    if let Some(asked) = step
        && asked != episode.steps
    {
        return Err(ApiError {
            field: Some("step".into()),
            ..ApiError::new(
                StatusCode::CONFLICT,
                "step_mismatch",
                format!(
                    "this request is for step {asked}; episode {id} expects step {}",
                    episode.steps
                ),
            )
        });
    }
    Ok(None)
}

/// One step of `episode`: parse, check, decode, decide, record; the answer's bytes.
fn run_step(
    service: &Service,
    runtime: &tokio::runtime::Handle,
    episode: &mut Episode,
    id: &str,
    body: StepBody,
) -> Result<Vec<u8>, ApiError> {
    let began = Instant::now();
    let (json, parts) = body.split()?;
    let json = &body.bytes[json];
    let lifted = lift::lift(json);
    let request = parse_step_request(&lifted, json)?;
    if let Some(answer) = settled(episode, id, request.step)? {
        return Ok(answer);
    }
    let expect = Expect {
        intrinsics: &episode.intrinsics,
        mount: &episode.mount,
        instance_categories: episode.instance_categories.as_ref(),
        max_side_px: service.max_image_side_px,
        parts: Parts::of(&body.bytes, parts.as_ref().map(|form| &form.parts), &lifted),
        pools: &service.pools,
        needs_semantics: service.needs_semantics,
        budget: &service.decode_budget,
    };
    let (observation, reservation) = request.observation(episode.steps, &expect)?;
    let include_record = request.include_record;
    // The body's buffer goes back to the pool now, not after the model calls.
    drop(request);
    drop(lifted);
    let receive_s = body.receive_s;
    drop(body);
    let decode_s = began.elapsed().as_secs_f64();
    let mut record =
        runtime.block_on(episode.agent.step(&observation)).map_err(|e| ApiError::agent(&e))?;
    let step = episode.steps;
    episode.steps += 1;
    episode.end = if record.action == Action::Stop {
        Some(End::Stopped)
    } else if episode.steps >= episode.agent.config().max_steps {
        Some(End::StepLimit)
    } else {
        None
    };
    if let Some(live) = &mut episode.live
        && let Err(err) = live.record_step(&observation, &record)
    {
        tracing::warn!("{id}: live view stopped for this episode: {err}");
        episode.live = None;
    }
    if let Some(recorder) = &mut episode.recorder
        && let Err(err) = recorder.record_step(&observation, &record)
    {
        tracing::warn!("{id}: recording dropped: {err}");
        episode.recorder = None;
    }
    if let Some(end) = episode.end {
        episode.finish_recording(
            id,
            match end {
                End::Stopped => "stopped",
                End::StepLimit => "step_limit",
            },
        );
    }
    record.drop_images();
    service.pools.recycle(observation);
    drop(reservation);
    service.metrics.step(&record, decode_s);
    let reply = StepReply {
        episode_id: id.to_owned(),
        step,
        action: record.action.into(),
        done: episode.end.is_some(),
        end: episode.end,
        decision: Decision::of(&record, decode_s * 1e3, receive_s * 1e3, began),
        record: if include_record { serde_json::to_value(&record).ok() } else { None },
    };
    let bytes = serde_json::to_vec(&reply).map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            format!("the answer is not serialisable: {e}"),
        )
    })?;
    episode.last_reply = Some((step, bytes.clone()));
    Ok(bytes)
}

/// An episode's state: steps, memory nodes, goal buffer.
#[utoipa::path(
    get,
    path = "/v1/episodes/{id}",
    operation_id = "getEpisode",
    params(("id" = String, Path, description = "The episode's id")),
    responses(
        (status = 200, description = "The state (only the id while a step runs)", body = EpisodeState),
        (status = 401, description = "Missing or wrong bearer token (unauthorized)", body = super::error::Body),
        (status = 404, description = "Unknown or expired episode (unknown_episode)", body = super::error::Body),
    ),
)]
pub(super) async fn show(State(service): State<Arc<Service>>, Path(id): Path<String>) -> Response {
    let Some(slot) = service.registry.get(&id) else { return error_response(unknown(&id)) };
    let Ok(episode) = slot.episode.try_lock() else {
        let busy = EpisodeState::Busy(BusyEpisode { episode_id: id, busy: true });
        return json_value(StatusCode::OK, &busy);
    };
    let memory = episode.agent.memory();
    let goals = episode.agent.goal_buffer();
    let state = EpisodeState::Idle(IdleEpisode {
        episode_id: &id,
        busy: false,
        target: episode.agent.target(),
        steps: episode.steps,
        done: episode.end.is_some(),
        end: episode.end,
        config: episode.agent.config(),
        camera: CameraOut::of(&episode.intrinsics, &episode.mount),
        memory: MemoryOut {
            capacity: memory.capacity(),
            len: memory.len(),
            nodes: memory
                .iter()
                .map(|node| MemoryNodeOut {
                    position: node.position,
                    description: &node.description,
                    step: node.step,
                })
                .collect(),
        },
        goal_buffer: GoalBufferOut { estimates: goals.estimates().to_vec(), mean: goals.mean() },
        recording: episode.recording_path.as_ref().map(|p| p.display().to_string()),
    });
    json_value(StatusCode::OK, &state)
}

/// End an episode (its recording is finished).
#[utoipa::path(
    delete,
    path = "/v1/episodes/{id}",
    operation_id = "deleteEpisode",
    params(("id" = String, Path, description = "The episode's id")),
    responses(
        (status = 200, description = "Deleted", body = Deleted),
        (status = 401, description = "Missing or wrong bearer token (unauthorized)", body = super::error::Body),
        (status = 404, description = "Unknown or expired episode (unknown_episode)", body = super::error::Body),
        (status = 409, description = "A step is running (step_in_progress)", body = super::error::Body),
    ),
)]
pub(super) async fn delete(
    State(service): State<Arc<Service>>,
    Path(id): Path<String>,
) -> Response {
    let Some(slot) = service.registry.get(&id) else { return error_response(unknown(&id)) };
    let Ok(mut episode) = slot.episode.try_lock() else { return error_response(busy(&id)) };
    service.registry.remove(&id);
    episode.finish_recording(&id, "deleted");
    json_value(StatusCode::OK, &Deleted { episode_id: id, deleted: true, steps: episode.steps })
}

/// Liveness.
#[utoipa::path(
    get,
    path = "/healthz",
    operation_id = "healthz",
    responses(
        (status = 200, description = "The service runs", body = Health),
        (status = 401, description = "Missing or wrong bearer token (unauthorized)", body = super::error::Body),
    ),
)]
pub(super) async fn healthz(State(service): State<Arc<Service>>) -> Response {
    let reasoner = service.reasoner.info();
    let tagger = service.tagger.as_ref().map(|t| t.info());
    let health = Health {
        status: "ok",
        version: env!("CARGO_PKG_VERSION"),
        episodes: service.registry.len(),
        reasoner: &reasoner.kind,
        tagger: tagger.as_ref().map(|t| t.kind.as_str()),
    };
    json_value(StatusCode::OK, &health)
}

/// Prometheus metrics.
#[utoipa::path(
    get,
    path = "/metrics",
    operation_id = "metrics",
    responses(
        (status = 200, description = "The Prometheus text exposition format", body = String, content_type = "text/plain"),
        (status = 401, description = "Missing or wrong bearer token (unauthorized)", body = super::error::Body),
    ),
)]
pub(super) async fn metrics(State(service): State<Arc<Service>>) -> Response {
    let mut response = service
        .metrics
        .render(Gauges {
            live_episodes: service.registry.len(),
            pooled_bytes: service.pools.held_bytes(),
            open_connections: service.open_connections.get(),
            decode_reserved_bytes: service.decode_budget.reserved_bytes(),
            body_held_bytes: service.body_budget.held_bytes(),
        })
        .into_response();
    response
        .headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(super::metrics::CONTENT_TYPE));
    response
}

/// This document.
#[utoipa::path(
    get,
    path = "/openapi.json",
    operation_id = "openapi",
    responses(
        (status = 200, description = "OpenAPI 3.1", body = Object),
        (status = 401, description = "Missing or wrong bearer token (unauthorized)", body = super::error::Body),
    ),
)]
pub(super) async fn openapi() -> Response {
    json_bytes(StatusCode::OK, super::openapi::DOCUMENT.as_bytes().to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_compare_by_content_and_length() {
        let token = Token::new(b"s3cret");
        assert!(token.matches(b"s3cret"));
        assert!(!token.matches(b"s3cres"));
        assert!(!token.matches(b"s3cret!"));
        assert!(!token.matches(b"s3cre"));
        assert!(!token.matches(b""));
        // Padding is not content: the token followed by NULs is another token.
        assert!(!token.matches(b"s3cret\0"));
        assert!(!token.matches(&[b'x'; MAX_TOKEN_BYTES + 1]));
        let longest = Token::new(&[b'y'; MAX_TOKEN_BYTES]);
        assert!(longest.matches(&[b'y'; MAX_TOKEN_BYTES]));
    }

    #[test]
    fn the_bearer_scheme_is_matched_in_any_case() {
        for value in ["Bearer abc", "bearer abc", "BEARER abc", "BeArEr \t abc  ", "  Bearer abc"] {
            assert_eq!(bearer(value.as_bytes()), Some(&b"abc"[..]), "{value:?}");
        }
        for value in ["Basic abc", "Bearerabc", "Bearer", "", "Bear abc", "Bearer: abc"] {
            assert!(bearer(value.as_bytes()).is_none_or(<[u8]>::is_empty), "{value:?}");
        }
    }

    #[test]
    fn the_openapi_document_is_json_and_names_every_route() {
        let doc: Value = serde_json::from_str(&super::super::openapi::DOCUMENT).unwrap();
        assert_eq!(doc["openapi"].as_str().map(|v| &v[..2]), Some("3."));
        for (path, method) in [
            ("/v1/episodes", "post"),
            ("/v1/episodes/{id}", "get"),
            ("/v1/episodes/{id}", "delete"),
            ("/v1/episodes/{id}/step", "post"),
            ("/healthz", "get"),
            ("/metrics", "get"),
            ("/openapi.json", "get"),
        ] {
            assert!(doc["paths"][path][method].is_object(), "{method} {path} missing");
        }
    }
}
