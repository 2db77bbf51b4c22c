//! The decision loop on hand-made observations (flat floor, walls at known distances) with a
//! scripted reasoner that records what it was asked.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use rememnav_geometry::{
    Action, AgentPose, CameraIntrinsics, CameraMount, Observation, Point3, RgbImage,
    ViewObservation,
};

use super::*;
use crate::backend::{
    BackendInfo, BackendResult, BoxFuture, CorrectAnswer, NavigateAnswer, SelectActionAnswer,
    SelectActionRequest, TagRequest, VerifyAnswer, VerifyRequest, ViewTags,
};
use crate::error::{BackendError, QueryKind};
use crate::record::Fallback;
use crate::sampling::test_scenes::floor_and_wall_depth;
use crate::stages::{DiscardReason, default_candidate};
use rememnav_geometry::{Camera, Real, endpoint_in_world};

/// Answers from queues (default when a queue is empty) and a log of the calls.
#[derive(Default)]
struct Script {
    navigate: Mutex<VecDeque<BackendResult<NavigateAnswer>>>,
    verify: Mutex<VecDeque<BackendResult<VerifyAnswer>>>,
    correct: Mutex<VecDeque<BackendResult<CorrectAnswer>>>,
    select: Mutex<VecDeque<BackendResult<SelectActionAnswer>>>,
    calls: Mutex<Vec<String>>,
    /// Each correction request's extra context.
    correct_contexts: Mutex<Vec<Option<SeenContext>>>,
}

/// A correction context as seen: (initial rationale, steps ago).
type SeenContext = (Option<String>, u32);

fn nav(direction: ViewLabel, target_visible: bool, description: &str) -> NavigateAnswer {
    NavigateAnswer {
        direction,
        target_visible,
        rationale: "scripted".into(),
        description: description.into(),
        raw: None,
        usage: None,
    }
}

fn unusable(query: QueryKind) -> BackendError {
    BackendError::Unusable {
        query,
        reason: "not json".into(),
        raw: Some("hmm".into()),
        usage: None,
    }
}

impl Script {
    fn log(&self, call: String) {
        self.calls.lock().unwrap().push(call);
    }
    fn calls(&self) -> Vec<String> {
        std::mem::take(&mut *self.calls.lock().unwrap())
    }
}

impl Reasoner for Script {
    fn info(&self) -> BackendInfo {
        BackendInfo { kind: "script".into(), model: "test".into(), settings: serde_json::json!({}) }
    }
    fn navigate<'a>(
        &'a self,
        r: &'a NavigateRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<NavigateAnswer>> {
        self.log(format!("navigate tags={}", r.tags.is_some()));
        let next = self.navigate.lock().unwrap().pop_front();
        Box::pin(async move { next.unwrap_or_else(|| Ok(nav(ViewLabel::Deg30, false, "room"))) })
    }
    fn correct<'a>(
        &'a self,
        r: &'a CorrectRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<CorrectAnswer>> {
        self.log(format!("correct {}", r.historical_description));
        self.correct_contexts
            .lock()
            .unwrap()
            .push(r.context.map(|c| (c.initial_rationale.map(str::to_owned), c.steps_ago)));
        let next = self.correct.lock().unwrap().pop_front();
        let keep = r.initial_direction;
        Box::pin(async move {
            next.unwrap_or_else(|| {
                Ok(CorrectAnswer {
                    direction: keep,
                    rationale: String::new(),
                    raw: None,
                    usage: None,
                })
            })
        })
    }
    fn verify<'a>(
        &'a self,
        r: &'a VerifyRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<VerifyAnswer>> {
        self.log(format!("verify {}", r.view));
        let next = self.verify.lock().unwrap().pop_front();
        Box::pin(async move {
            next.unwrap_or_else(|| {
                Ok(VerifyAnswer {
                    verified: true,
                    rationale: String::new(),
                    raw: None,
                    usage: None,
                })
            })
        })
    }
    fn select_action<'a>(
        &'a self,
        r: &'a SelectActionRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<SelectActionAnswer>> {
        self.log(format!("select {} {:?} n={}", r.view, r.mode, r.candidates.len()));
        let next = self.select.lock().unwrap().pop_front();
        Box::pin(async move {
            next.unwrap_or_else(|| {
                Ok(SelectActionAnswer {
                    number: 1,
                    rationale: String::new(),
                    raw: None,
                    usage: None,
                })
            })
        })
    }
}

struct NoTags;

impl Tagger for NoTags {
    fn info(&self) -> BackendInfo {
        BackendInfo { kind: "none".into(), model: String::new(), settings: serde_json::json!({}) }
    }
    fn tag<'a>(&'a self, _: &'a TagRequest<'a>) -> BoxFuture<'a, BackendResult<Vec<ViewTags>>> {
        let tags =
            ViewLabel::ALL.map(|view| ViewTags { view, tags: vec!["rug".into()], usage: None });
        Box::pin(async move { Ok(tags.to_vec()) })
    }
}

/// Six views of an open floor, except walls at `walls[i]` metres in view `ALL[i]`.
fn observation(step: u32, pose: AgentPose, walls: [Real; 6]) -> Observation {
    let intrinsics = CameraIntrinsics::new(160, 120, 79f64.to_radians()).unwrap();
    let mount = CameraMount::default();
    let views = std::array::from_fn(|i| {
        let view = ViewLabel::ALL[i];
        let camera = Camera::for_view(intrinsics, &pose, &mount, view);
        ViewObservation {
            view,
            rgb: RgbImage::filled(160, 120, [120, 110, 100]).unwrap().into(),
            depth: floor_and_wall_depth(&camera, walls[i]),
        }
    });
    Observation {
        step,
        pose,
        pose_source: rememnav_geometry::PoseSource::GroundTruth,
        intrinsics,
        mount,
        views,
        privileged: None,
    }
}

const OPEN: [Real; 6] = [Real::INFINITY; 6];

fn new_agent(script: &Arc<Script>, config: AgentConfig) -> Agent {
    let reasoner: Arc<dyn Reasoner> = Arc::clone(script) as Arc<dyn Reasoner>;
    let mut agent = Agent::new(config, reasoner, Some(Arc::new(NoTags))).unwrap();
    agent.reset("bed", 7).unwrap();
    agent
}

fn block_on<F: std::future::Future>(f: F) -> F::Output {
    tokio::runtime::Builder::new_current_thread().build().unwrap().block_on(f)
}

fn origin(yaw_deg: Real) -> AgentPose {
    AgentPose::new(Point3::origin(), yaw_deg.to_radians()).unwrap()
}

#[test]
fn an_exploration_step_asks_navigate_then_select_and_stores_the_description() {
    let script = Arc::new(Script::default());
    let mut agent = new_agent(&script, AgentConfig::default());
    let record = block_on(agent.step(&observation(0, origin(0.0), OPEN))).unwrap();
    assert_eq!(
        script.calls(),
        [
            "navigate tags=true".to_owned(),
            format!("select 30 Explore n={}", record.candidates.len())
        ]
    );
    assert!(!record.candidates.is_empty());
    assert_eq!(record.final_direction, Some(ViewLabel::Deg30));
    assert_eq!(record.mode, Some(ActionMode::Explore));
    assert!(record.fallbacks.is_empty(), "{:?}", record.fallbacks);
    // The first candidate was chosen; its move is executed.
    assert_eq!(record.action, Action::Move(record.candidates[0].action));
    // Exploration arrows follow the view: θ within the ray span around −30°.
    for c in &record.candidates {
        assert!(c.action.r_m > 0.75 && c.action.r_m <= 1.7 + 1e-9, "{c:?}");
        assert!(
            (c.action.theta_rad + 30f64.to_radians()).abs() <= 1.5 * 39.5f64.to_radians() + 1e-9
        );
    }
    assert_eq!(agent.memory().len(), 1);
    assert_eq!(agent.memory().latest().unwrap().description, "room");
    // The trigger ran on an empty history.
    let trigger = record.trigger.unwrap();
    assert_eq!((trigger.history_len, trigger.hits.len()), (0, 0));
    assert!(record.goal_buffer.estimates.is_empty() && record.goal_estimate.is_none());
    let tags = record.tags.unwrap();
    assert_eq!(tags.len(), 6);
    assert!(record.images.panorama.is_some() && record.images.annotated.is_some());
}

#[test]
fn a_verified_target_is_approached_and_its_arrow_end_becomes_a_goal_estimate() {
    let script = Arc::new(Script::default());
    script.navigate.lock().unwrap().push_back(Ok(nav(ViewLabel::Deg90, true, "a bed")));
    let mut agent = new_agent(&script, AgentConfig::default());
    // A wall (the "bed") 2.5 m away in view 90.
    let mut walls = OPEN;
    walls[ViewLabel::Deg90.index()] = 2.5;
    let record = block_on(agent.step(&observation(0, origin(0.0), walls))).unwrap();
    let calls = script.calls();
    assert_eq!(calls[..2], ["navigate tags=true".to_owned(), "verify 90".to_owned()]);
    assert!(calls[2].starts_with("select 90 Approach"), "{calls:?}");
    assert!(record.verified_target && record.trigger.is_none(), "no trigger when verified");
    let Action::Move(action) = record.action else { panic!("a move") };
    // Approach arrows are not clipped: the chosen one reaches the wall (free ≈ 2.5/cos β).
    assert!(action.r_m > 2.0, "{action:?}");
    let estimate = record.goal_estimate.unwrap();
    assert_eq!(estimate, endpoint_in_world(&origin(0.0), &action));
    assert_eq!(record.goal_buffer.estimates, vec![estimate]);
    assert_eq!(agent.goal_buffer().len(), 1);

    // Standing next to the estimate, the next step stops without asking anything.
    let near = AgentPose::new(Point3::new(estimate.x + 0.5, estimate.y, 0.0), 0.0).unwrap();
    let record = block_on(agent.step(&observation(1, near, OPEN))).unwrap();
    assert!(record.stop_check);
    assert_eq!(record.action, Action::Stop);
    assert!(script.calls().is_empty());
    assert!((record.goal_buffer.planar_distance_m.unwrap() - 0.5).abs() < 1e-9);
}

#[test]
fn a_rejected_claim_explores_and_without_verification_the_claim_is_approached() {
    let script = Arc::new(Script::default());
    script.navigate.lock().unwrap().push_back(Ok(nav(ViewLabel::Deg90, true, "a sofa")));
    script.verify.lock().unwrap().push_back(Ok(VerifyAnswer {
        verified: false,
        rationale: "a sofa, not a bed".into(),
        raw: None,
        usage: None,
    }));
    let mut agent = new_agent(&script, AgentConfig::default());
    let record = block_on(agent.step(&observation(0, origin(0.0), OPEN))).unwrap();
    assert!(!record.verified_target && record.trigger.is_some());
    assert_eq!(record.mode, Some(ActionMode::Explore));
    assert!(record.goal_estimate.is_none());

    let mut config = AgentConfig::default();
    config.modules.target_verification = false;
    let script = Arc::new(Script::default());
    script.navigate.lock().unwrap().push_back(Ok(nav(ViewLabel::Deg90, true, "a sofa")));
    let mut agent = new_agent(&script, config);
    let record = block_on(agent.step(&observation(0, origin(0.0), OPEN))).unwrap();
    let calls = script.calls();
    assert!(!calls.iter().any(|c| c.starts_with("verify")), "{calls:?}");
    assert!(record.verified_target && record.goal_estimate.is_some());
    assert_eq!(record.mode, Some(ActionMode::Approach));
}

#[test]
fn a_direction_leading_back_to_a_stored_node_triggers_the_correction() {
    let script = Arc::new(Script::default());
    {
        let mut navigate = script.navigate.lock().unwrap();
        navigate.push_back(Ok(nav(ViewLabel::Deg30, false, "kitchen with a stove")));
        navigate.push_back(Ok(nav(ViewLabel::Deg30, false, "hallway")));
    }
    script.correct.lock().unwrap().push_back(Ok(CorrectAnswer {
        direction: ViewLabel::Deg210,
        rationale: "been there".into(),
        raw: None,
        usage: None,
    }));
    let mut agent = new_agent(&script, AgentConfig::default());
    // Step 0 at (2, 0); step 1 at the origin with heading 30°: view 30 looks along +X, at the
    // step-0 node 2 m ahead on open floor.
    let first = AgentPose::new(Point3::new(2.0, 0.0, 0.0), 0.0).unwrap();
    block_on(agent.step(&observation(0, first, OPEN))).unwrap();
    script.calls();
    let record = block_on(agent.step(&observation(1, origin(30.0), OPEN))).unwrap();
    let calls = script.calls();
    assert_eq!(calls[1], "correct kitchen with a stove", "{calls:?}");
    let trigger = record.trigger.as_ref().unwrap();
    assert_eq!(trigger.history_len, 1, "𝓜ₜ₋₁ only: the current node is not matched");
    let retrieved = trigger.retrieved.as_ref().unwrap();
    assert!((retrieved.hit.distance_m - 2.0).abs() < 1e-9);
    assert_eq!(record.final_direction, Some(ViewLabel::Deg210));
    assert!(calls[2].starts_with("select 210 Explore"), "{calls:?}");
    // Both nodes are in memory now, the newest being this step's.
    assert_eq!(agent.memory().latest().unwrap().description, "hallway");

    // With memory correction off, neither trigger nor correction runs.
    let mut config = AgentConfig::default();
    config.modules.memory_correction = false;
    let script = Arc::new(Script::default());
    let mut agent = new_agent(&script, config);
    block_on(agent.step(&observation(0, first, OPEN))).unwrap();
    let record = block_on(agent.step(&observation(1, origin(30.0), OPEN))).unwrap();
    assert!(record.trigger.is_none() && record.correction.is_none());
    assert!(!script.calls().iter().any(|c| c.starts_with("correct")));
}

#[test]
fn unusable_answers_fall_back_as_documented_and_are_counted() {
    let script = Arc::new(Script::default());
    script.navigate.lock().unwrap().push_back(Err(unusable(QueryKind::Navigate)));
    script.select.lock().unwrap().push_back(Err(unusable(QueryKind::SelectAction)));
    let mut agent = new_agent(&script, AgentConfig::default());
    // Every view but 270 has a wall 0.5 m away: the longest free ray is in view 270.
    let mut walls = [0.5; 6];
    walls[ViewLabel::Deg270.index()] = Real::INFINITY;
    let record = block_on(agent.step(&observation(0, origin(0.0), walls))).unwrap();
    assert_eq!(record.initial_direction, Some(ViewLabel::Deg270));
    let navigate = record.navigate.as_ref().unwrap();
    assert_eq!(
        (navigate.unusable.as_deref(), navigate.raw.as_deref()),
        (Some("not json"), Some("hmm"))
    );
    assert_eq!(record.fallbacks.len(), 2, "{:?}", record.fallbacks);
    assert!(matches!(
        record.fallbacks[1],
        Fallback::UnusableAnswer { query: QueryKind::SelectAction, .. }
    ));
    // The default arrow is the one closest to the view's centre line (θ = +90° for view 270).
    let Action::Move(action) = record.action else { panic!("a move") };
    let best = record
        .candidates
        .iter()
        .map(|c| (c.action.theta_rad - 90f64.to_radians()).abs())
        .fold(Real::INFINITY, Real::min);
    assert!(((action.theta_rad - 90f64.to_radians()).abs() - best).abs() < 1e-12);
    // A number outside 1..=N is also unusable.
    script.select.lock().unwrap().push_back(Ok(SelectActionAnswer {
        number: 99,
        rationale: String::new(),
        raw: None,
        usage: None,
    }));
    let record = block_on(agent.step(&observation(1, origin(0.0), OPEN))).unwrap();
    assert!(
        record.fallbacks.iter().any(
            |f| matches!(f, Fallback::UnusableAnswer { applied, .. } if applied.contains("99"))
        )
    );
    assert!(record.selection.as_ref().unwrap().unusable.is_some());
}

#[test]
fn a_view_without_candidates_falls_back_to_the_most_open_view() {
    let script = Arc::new(Script::default());
    script.navigate.lock().unwrap().push_back(Ok(nav(ViewLabel::Deg30, false, "a wall")));
    let mut agent = new_agent(&script, AgentConfig::default());
    let mut walls = [0.6; 6];
    walls[ViewLabel::Deg150.index()] = 4.0;
    let record = block_on(agent.step(&observation(0, origin(0.0), walls))).unwrap();
    assert_eq!(
        record.fallbacks,
        vec![Fallback::NoCandidateInView { view: ViewLabel::Deg30, used: Some(ViewLabel::Deg150) }]
    );
    assert_eq!(record.final_direction, Some(ViewLabel::Deg150));
    assert!(!record.candidates.is_empty());

    // Walls everywhere: a short move along the longest free ray.
    let record = block_on(agent.step(&observation(1, origin(0.0), [0.4; 6]))).unwrap();
    assert!(record.candidates.is_empty());
    assert!(matches!(record.fallbacks.last(), Some(Fallback::NoCandidateAnywhere { .. })));
    let Action::Move(action) = record.action else { panic!("a move") };
    assert_eq!(action.r_m, 0.2);
}

#[test]
fn bad_observations_and_targets_are_refused_with_the_reason() {
    let script = Arc::new(Script::default());
    let mut agent = new_agent(&script, AgentConfig::default());
    let mut obs = observation(3, origin(0.0), OPEN);
    obs.views[2].depth = rememnav_geometry::DepthImage::filled(10, 10, 1.0).unwrap();
    let err = block_on(agent.step(&obs)).unwrap_err().to_string();
    assert!(err.contains("step 3") && err.contains("view 150") && err.contains("10×10"), "{err}");
    assert!(matches!(agent.reset("  ", 1), Err(AgentError::Target(_))));
    let reasoner: Arc<dyn Reasoner> = script;
    let err = Agent::new(AgentConfig::default(), reasoner, None).unwrap_err().to_string();
    assert!(err.contains("modules.semantic_grounding"), "{err}");
}

#[test]
fn transport_errors_end_the_step() {
    let script = Arc::new(Script::default());
    script.navigate.lock().unwrap().push_back(Err(BackendError::Transport {
        query: QueryKind::Navigate,
        transient: true,
        message: "timed out after 60 s".into(),
        retry_after: None,
        usage: None,
    }));
    let mut agent = new_agent(&script, AgentConfig::default());
    let err = block_on(agent.step(&observation(0, origin(0.0), OPEN))).unwrap_err();
    assert!(err.to_string().contains("timed out"), "{err}");
}

#[test]
fn an_approach_answered_with_zero_explores_the_same_view_without_a_goal_estimate() {
    let script = Arc::new(Script::default());
    script.navigate.lock().unwrap().push_back(Ok(nav(ViewLabel::Deg90, true, "a bed far away")));
    script.select.lock().unwrap().push_back(Ok(SelectActionAnswer {
        number: 0,
        rationale: "no arrow ends at the bed".into(),
        raw: None,
        usage: None,
    }));
    let mut agent = new_agent(&script, AgentConfig::default());
    let record = block_on(agent.step(&observation(0, origin(0.0), OPEN))).unwrap();
    let calls = script.calls();
    assert!(calls[2].starts_with("select 90 Approach"), "{calls:?}");
    assert!(calls[3].starts_with("select 90 Explore"), "{calls:?}");
    assert!(record.verified_target);
    let approach = record.approach.as_ref().unwrap();
    assert_eq!(approach.view, ViewLabel::Deg90);
    assert!(!approach.candidates.is_empty() && approach.annotated.is_some());
    assert_eq!(approach.selection.answer.as_ref().unwrap().number, 0);
    assert_eq!(record.mode, Some(ActionMode::Explore));
    assert!(record.goal_estimate.is_none() && agent.goal_buffer().is_empty());
    assert_eq!(record.action, Action::Move(record.candidates[0].action));
    // Exploration arrows are clipped and capped, unlike the approach ones.
    assert!(record.candidates.iter().all(|c| c.action.r_m <= 1.7 + 1e-9));
    assert!(record.fallbacks.is_empty());
}

fn claim(script: &Script, view: ViewLabel, verified: bool) {
    script.navigate.lock().unwrap().push_back(Ok(nav(view, true, "a bed, maybe")));
    script.verify.lock().unwrap().push_back(Ok(VerifyAnswer {
        verified,
        rationale: String::new(),
        raw: None,
        usage: None,
    }));
}

fn choose(script: &Script, number: u32) {
    script.select.lock().unwrap().push_back(Ok(SelectActionAnswer {
        number,
        rationale: String::new(),
        raw: None,
        usage: None,
    }));
}

#[test]
fn an_approached_view_without_approach_arrows_explores_under_the_exploration_prompt() {
    // Walls 0.4 m away (nearer than the nearest floor the camera sees) in every view but 150:
    // the verified view 90 has no approach arrow and no exploration arrow.
    let script = Arc::new(Script::default());
    claim(&script, ViewLabel::Deg90, true);
    let mut agent = new_agent(&script, AgentConfig::default());
    let mut walls = [0.4; 6];
    walls[ViewLabel::Deg150.index()] = 4.0;
    let record = block_on(agent.step(&observation(0, origin(0.0), walls))).unwrap();
    let calls = script.calls();
    assert_eq!(calls.len(), 3, "{calls:?}");
    assert!(
        calls[2].starts_with("select 150 Explore"),
        "never under the approach prompt: {calls:?}"
    );
    assert_eq!(
        record.fallbacks,
        vec![
            Fallback::NoApproachCandidate { view: ViewLabel::Deg90 },
            Fallback::NoCandidateInView { view: ViewLabel::Deg90, used: Some(ViewLabel::Deg150) },
        ]
    );
    assert!(record.verified_target);
    assert_eq!(record.mode, Some(ActionMode::Explore));
    assert_eq!(record.final_direction, Some(ViewLabel::Deg150));
    assert!(record.goal_estimate.is_none() && agent.goal_buffer().is_empty());
}

#[test]
fn an_unusable_or_out_of_range_approach_answer_moves_but_estimates_no_goal() {
    let script = Arc::new(Script::default());
    claim(&script, ViewLabel::Deg90, true);
    script.select.lock().unwrap().push_back(Err(unusable(QueryKind::SelectAction)));
    claim(&script, ViewLabel::Deg90, true);
    choose(&script, 99);
    let mut agent = new_agent(&script, AgentConfig::default());
    let mut walls = OPEN;
    walls[ViewLabel::Deg90.index()] = 2.5;
    for step in 0..2 {
        let record = block_on(agent.step(&observation(step, origin(0.0), walls))).unwrap();
        assert_eq!(record.mode, Some(ActionMode::Approach));
        let Action::Move(action) = record.action else { panic!("a move") };
        let fallback = default_candidate(&record.candidates, ViewLabel::Deg90).unwrap();
        assert_eq!(action, fallback.action, "the documented fallback move");
        assert!(record.goal_estimate.is_none(), "step {step}: no made-up estimate");
        assert!(agent.goal_buffer().is_empty());
        assert!(
            record.fallbacks.iter().any(|f| matches!(f,
                Fallback::UnusableAnswer { query: QueryKind::SelectAction, applied }
                    if applied.ends_with("no goal estimate"))),
            "{:?}",
            record.fallbacks
        );
    }
}

/// Step 0 approaches a verified claim in view 90 (one estimate); step 1, 4 m away, the claim is
/// gone (navigate sees no target, or verification rejects it); step 2 stands 0.3 m from the old
/// estimate, inside `d_stop` of the buffer's mean had it been kept.
fn abandoned_claim_episode(config: AgentConfig, rejected: bool) -> (Vec<StepRecord>, Point3) {
    let script = Arc::new(Script::default());
    claim(&script, ViewLabel::Deg90, true);
    if rejected {
        claim(&script, ViewLabel::Deg30, false);
    } else {
        script.navigate.lock().unwrap().push_back(Ok(nav(ViewLabel::Deg30, false, "a hall")));
    }
    let mut agent = new_agent(&script, config);
    let mut walls = OPEN;
    walls[ViewLabel::Deg90.index()] = 2.5;
    let first = block_on(agent.step(&observation(0, origin(0.0), walls))).unwrap();
    let estimate = first.goal_estimate.unwrap();
    let away = AgentPose::new(Point3::new(estimate.x + 4.0, estimate.y, 0.0), 0.0).unwrap();
    let second = block_on(agent.step(&observation(1, away, OPEN))).unwrap();
    let near = AgentPose::new(Point3::new(estimate.x + 0.3, estimate.y, 0.0), 0.0).unwrap();
    let third = block_on(agent.step(&observation(2, near, OPEN))).unwrap();
    (vec![first, second, third], estimate)
}

#[test]
fn estimates_of_an_abandoned_claim_cannot_stop_the_agent() {
    for rejected in [false, true] {
        let (records, estimate) = abandoned_claim_episode(AgentConfig::default(), rejected);
        let discarded = records[1].goal_buffer.discarded.as_ref().unwrap();
        assert_eq!(discarded.reason, DiscardReason::ClaimAbandoned);
        assert_eq!(discarded.estimates, vec![estimate]);
        assert!(records[1].goal_buffer.estimates.is_empty());
        assert!(!records[2].stop_check, "rejected={rejected}: stale estimate stopped the agent");
        assert!(matches!(records[2].action, Action::Move(_)));
    }
    // The paper's literal reading (never discard) stops at the stale estimate.
    let mut config = AgentConfig::default();
    config.goal_buffer.clear_when_abandoned = false;
    let (records, _) = abandoned_claim_episode(config, true);
    assert!(records[1].goal_buffer.discarded.is_none());
    assert!(records[2].stop_check && records[2].action == Action::Stop);
}

#[test]
fn an_estimate_far_from_the_mean_restarts_the_buffer_and_a_near_one_joins_it() {
    let script = Arc::new(Script::default());
    for _ in 0..3 {
        claim(&script, ViewLabel::Deg90, true);
    }
    let mut agent = new_agent(&script, AgentConfig::default());
    let mut walls = OPEN;
    walls[ViewLabel::Deg90.index()] = 2.5;
    let first = block_on(agent.step(&observation(0, origin(0.0), walls))).unwrap();
    let e0 = first.goal_estimate.unwrap();
    // From 1.2 m further along −Y (view 90 looks along −Y at heading 0): an estimate near e0
    // (planar distance < 2 m) joins the buffer.
    let pose = AgentPose::new(Point3::new(0.0, 1.2, 0.0), 0.0).unwrap();
    let second = block_on(agent.step(&observation(1, pose, walls))).unwrap();
    let e1 = second.goal_estimate.unwrap();
    assert!((e1 - e0).xy().norm() < 2.0, "{e0} {e1}");
    assert!(second.goal_buffer.discarded.is_none());
    assert_eq!(agent.goal_buffer().len(), 2);
    // From 6 m away: the new estimate is another object; the buffer restarts with it.
    let pose = AgentPose::new(Point3::new(6.0, 0.0, 0.0), 0.0).unwrap();
    let third = block_on(agent.step(&observation(2, pose, walls))).unwrap();
    let e2 = third.goal_estimate.unwrap();
    let discarded = third.goal_buffer.discarded.as_ref().unwrap();
    let mean = Point3::from((e0.coords + e1.coords) / 2.0);
    let DiscardReason::FarFromMean { distance_m } = discarded.reason else { panic!("far") };
    assert!((distance_m - (e2 - mean).xy().norm()).abs() < 1e-9 && distance_m > 2.0);
    assert_eq!(discarded.estimates, vec![e0, e1]);
    assert_eq!(agent.goal_buffer().estimates(), &[e2]);
}

#[test]
fn a_rejected_claim_with_a_real_trigger_hit_is_corrected_without_quoting_the_claim() {
    // Eq. 10: f = 1, v = 0 → ā = ã (the correction of a_dir), not a_dir.
    for correction_context in [false, true] {
        let script = Arc::new(Script::default());
        script.navigate.lock().unwrap().push_back(Ok(nav(ViewLabel::Deg30, false, "a kitchen")));
        claim(&script, ViewLabel::Deg30, false);
        script.correct.lock().unwrap().push_back(Ok(CorrectAnswer {
            direction: ViewLabel::Deg270,
            rationale: String::new(),
            raw: None,
            usage: None,
        }));
        let config = AgentConfig { correction_context, ..AgentConfig::default() };
        let mut agent = new_agent(&script, config);
        let first = AgentPose::new(Point3::new(2.0, 0.0, 0.0), 0.0).unwrap();
        block_on(agent.step(&observation(0, first, OPEN))).unwrap();
        script.calls();
        let record = block_on(agent.step(&observation(1, origin(30.0), OPEN))).unwrap();
        let calls = script.calls();
        assert_eq!(calls[1..3], ["verify 30".to_owned(), "correct a kitchen".to_owned()]);
        assert!(calls[3].starts_with("select 270 Explore"), "{calls:?}");
        assert!(!record.verified_target);
        assert_eq!(record.trigger.as_ref().unwrap().hits.len(), 1);
        assert_eq!(record.final_direction, Some(ViewLabel::Deg270));
        let contexts = script.correct_contexts.lock().unwrap().clone();
        // Eq. 7 by default: no context; with it, the claim's rationale is never quoted.
        let expected = correction_context.then_some((None, 1));
        assert_eq!(contexts, vec![expected]);
    }
}

#[test]
fn with_correction_context_an_unclaimed_rationale_and_the_distance_in_steps_are_passed() {
    let script = Arc::new(Script::default());
    script.navigate.lock().unwrap().push_back(Ok(nav(ViewLabel::Deg30, false, "a kitchen")));
    script.navigate.lock().unwrap().push_back(Ok(nav(ViewLabel::Deg30, false, "a hall")));
    let config = AgentConfig { correction_context: true, ..AgentConfig::default() };
    let mut agent = new_agent(&script, config);
    let first = AgentPose::new(Point3::new(2.0, 0.0, 0.0), 0.0).unwrap();
    block_on(agent.step(&observation(0, first, OPEN))).unwrap();
    block_on(agent.step(&observation(1, origin(30.0), OPEN))).unwrap();
    let contexts = script.correct_contexts.lock().unwrap().clone();
    assert_eq!(contexts, vec![Some((Some("scripted".to_owned()), 1))]);
}
