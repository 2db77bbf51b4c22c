//! Tests of the oracle backends on small hand-made observations.

use std::sync::Arc;

use rememnav_geometry::{
    AgentPose, Camera, CameraIntrinsics, CameraMount, LazyRgbImage, Observation, Pixel, Point3,
    PolarAction, PrivilegedObservation, Real, RgbImage, SemanticImage, ViewLabel, ViewObservation,
};

use super::{OracleConfig, OracleNoise, OracleReasoner, OracleTagger};
use crate::backend::{
    ActionMode, CorrectRequest, NavigateAnswer, NavigateRequest, QueryContext, Reasoner,
    SelectActionRequest, TagRequest, Tagger, VerifyRequest, ViewTags,
};
use crate::error::{BackendError, QueryKind};
use crate::sampling::Candidate;
use crate::sampling::test_scenes::floor_and_wall_depth;

const W: u32 = 32;
const H: u32 = 24;
const BED: u32 = 1;
const SOFA: u32 = 2;
const NIGHTSTAND: u32 = 3;
const WALL: u32 = 4;

fn categories() -> Arc<Vec<String>> {
    Arc::new(["", "bed", "sofa", "nightstand", "wall"].iter().map(|s| (*s).to_owned()).collect())
}

fn fill(
    image: &mut SemanticImage,
    cols: std::ops::Range<u32>,
    rows: std::ops::Range<u32>,
    id: u32,
) {
    for row in rows {
        for col in cols.clone() {
            *image.get_mut(col, row).unwrap() = id;
        }
    }
}

/// A 32×24 observation on a flat floor: a wall band at the top of every view, a bed (8×8 px,
/// right half) and a nightstand (4×6 px) in view 90, a sofa (16×8 px) in view 210.
fn scene() -> Observation {
    scene_at(1)
}

/// [`scene`] rendered `scale` times larger in each direction.
fn scene_at(scale: u32) -> Observation {
    let (w, h) = (W * scale, H * scale);
    let s = |r: std::ops::Range<u32>| r.start * scale..r.end * scale;
    let intrinsics = CameraIntrinsics::new(w, h, 79f64.to_radians()).unwrap();
    let pose = AgentPose::new(Point3::origin(), 0.3).unwrap();
    let mount = CameraMount::default();
    let views = ViewLabel::ALL.map(|view| {
        let camera = Camera::for_view(intrinsics, &pose, &mount, view);
        ViewObservation {
            view,
            rgb: RgbImage::filled(w, h, [0, 0, 0]).unwrap().into(),
            depth: floor_and_wall_depth(&camera, Real::INFINITY),
        }
    });
    let semantic = ViewLabel::ALL.map(|view| {
        let mut image = SemanticImage::filled(w, h, 0).unwrap();
        fill(&mut image, 0..w, s(0..3), WALL);
        match view {
            ViewLabel::Deg90 => {
                fill(&mut image, s(20..28), s(14..22), BED);
                fill(&mut image, s(2..6), s(14..20), NIGHTSTAND);
            }
            ViewLabel::Deg210 => fill(&mut image, s(8..24), s(12..20), SOFA),
            _ => {}
        }
        image
    });
    Observation {
        step: 0,
        pose,
        pose_source: rememnav_geometry::PoseSource::GroundTruth,
        intrinsics,
        mount,
        views,
        privileged: Some(PrivilegedObservation { semantic, instance_categories: categories() }),
    }
}

/// The scene without its bed.
fn scene_without_bed() -> Observation {
    let mut obs = scene();
    for id in obs.privileged.as_mut().unwrap().semantic[1].as_mut_slice() {
        if *id == BED {
            *id = 0;
        }
    }
    obs
}

fn ctx(episode_seed: u64, step: u32) -> QueryContext {
    QueryContext { episode_seed, step }
}

fn reasoner(noise: OracleNoise) -> OracleReasoner {
    OracleReasoner::new(OracleConfig { seed: 11, noise, ..OracleConfig::default() }).unwrap()
}

fn perfect_with(edit: impl FnOnce(&mut OracleNoise)) -> OracleNoise {
    let mut noise = OracleNoise::none();
    edit(&mut noise);
    noise
}

/// An image the oracle must never look at: reading it panics.
fn blank() -> LazyRgbImage {
    LazyRgbImage::deferred(1, 1, || panic!("the oracle read an image"))
}

async fn navigate(
    r: &OracleReasoner,
    obs: &Observation,
    context: QueryContext,
    target: &str,
    tags: Option<&[ViewTags]>,
) -> Result<NavigateAnswer, BackendError> {
    let panorama = blank();
    let request = NavigateRequest { context, observation: obs, panorama: &panorama, tags, target };
    r.navigate(&request).await
}

async fn verify(
    r: &OracleReasoner,
    obs: &Observation,
    context: QueryContext,
    view: ViewLabel,
    target: &str,
) -> bool {
    let image = blank();
    let request = VerifyRequest { context, observation: obs, view, image: &image, target };
    r.verify(&request).await.unwrap().verified
}

fn candidate(number: u32, theta_deg: Real, r_m: Real, explored: bool) -> Candidate {
    Candidate {
        number,
        action: PolarAction::new(r_m, theta_deg.to_radians()).unwrap(),
        free_distance_m: r_m,
        explored,
        end_pixel: Pixel::new(0.0, 0.0),
    }
}

async fn select(
    r: &OracleReasoner,
    obs: &Observation,
    context: QueryContext,
    view: ViewLabel,
    candidates: &[Candidate],
    target: &str,
    mode: ActionMode,
) -> Result<u32, BackendError> {
    let annotated = blank();
    let request = SelectActionRequest {
        context,
        observation: obs,
        view,
        annotated: &annotated,
        candidates,
        target,
        mode,
    };
    r.select_action(&request).await.map(|a| a.number)
}

async fn tag(t: &OracleTagger, obs: &Observation, context: QueryContext) -> Vec<ViewTags> {
    t.tag(&TagRequest { context, observation: obs }).await.unwrap()
}

/// Bounds of `n` Bernoulli(`p`) draws at 4.5 standard deviations.
fn assert_rate(hits: usize, n: usize, p: Real, what: &str) {
    let observed = hits as Real / n as Real;
    let sd = (p * (1.0 - p) / n as Real).sqrt();
    assert!(
        (observed - p).abs() <= 4.5 * sd + 1e-12,
        "{what}: observed {observed}, expected {p} ± {sd}"
    );
}

#[tokio::test]
async fn noise_off_navigate_picks_the_target_view_and_describes_the_panorama() {
    let r = reasoner(OracleNoise::none());
    let obs = scene();
    let answer = navigate(&r, &obs, ctx(1, 0), "bed", None).await.unwrap();
    assert_eq!(answer.direction, ViewLabel::Deg90);
    assert!(answer.target_visible);
    assert!(
        answer.rationale.contains("bed") && answer.rationale.contains("90"),
        "{}",
        answer.rationale
    );
    let d = &answer.description;
    assert!(d.contains("Angle 90: bed, nightstand (bedroom)"), "{d}");
    assert!(d.contains("Angle 210: sofa (living room)"), "{d}");
    assert!(d.contains("Angle 30: no objects; open floor to"), "{d}");
    assert!(!d.contains("wall"), "{d}");
    // The RAM name of the target works as well.
    let answer = navigate(&r, &obs, ctx(1, 0), "couch", None).await.unwrap();
    assert_eq!((answer.direction, answer.target_visible), (ViewLabel::Deg210, true));
}

#[tokio::test]
async fn noise_off_without_a_visible_target_explores_by_the_priors() {
    let r = reasoner(OracleNoise::none());
    let obs = scene_without_bed();
    // The nightstand (bed prior, bedroom) makes view 90 the best direction towards a bed.
    let answer = navigate(&r, &obs, ctx(1, 0), "bed", None).await.unwrap();
    assert_eq!(answer.direction, ViewLabel::Deg90);
    assert!(!answer.target_visible);
    assert!(answer.rationale.contains("no bed in sight"), "{}", answer.rationale);
}

#[tokio::test]
async fn lookalike_noise_claims_the_sofa_view_for_a_bed() {
    let obs = scene();
    let r = reasoner(perfect_with(|n| {
        n.target_miss_rate = 1.0;
        n.lookalike_rate = 1.0;
    }));
    for step in 0..20 {
        let answer = navigate(&r, &obs, ctx(5, step), "bed", None).await.unwrap();
        assert_eq!((answer.direction, answer.target_visible), (ViewLabel::Deg210, true));
        assert!(answer.rationale.contains("oracle: a sofa"), "{}", answer.rationale);
    }
    // Also when the bed is simply not there.
    let r = reasoner(perfect_with(|n| n.lookalike_rate = 1.0));
    let answer = navigate(&r, &scene_without_bed(), ctx(5, 0), "bed", None).await.unwrap();
    assert_eq!((answer.direction, answer.target_visible), (ViewLabel::Deg210, true));
}

#[tokio::test]
async fn verify_rejects_the_lookalike_without_noise_and_accepts_the_target() {
    let obs = scene();
    let r = reasoner(OracleNoise::none());
    assert!(verify(&r, &obs, ctx(0, 0), ViewLabel::Deg90, "bed").await);
    assert!(!verify(&r, &obs, ctx(0, 0), ViewLabel::Deg210, "bed").await);
    assert!(!verify(&r, &obs, ctx(0, 0), ViewLabel::Deg30, "bed").await);
    let r = reasoner(perfect_with(|n| n.verify_lookalike_rate = 1.0));
    assert!(verify(&r, &obs, ctx(0, 0), ViewLabel::Deg210, "bed").await);
    assert!(!verify(&r, &obs, ctx(0, 0), ViewLabel::Deg30, "bed").await);
}

#[tokio::test]
async fn tagger_reports_objects_by_size_with_ram_names() {
    let t = OracleTagger::new(OracleConfig::perfect(0)).unwrap();
    let tags = tag(&t, &scene(), ctx(0, 0)).await;
    assert_eq!(tags.iter().map(|t| t.view).collect::<Vec<_>>(), ViewLabel::ALL.to_vec());
    assert_eq!(tags[1].tags, ["bed", "nightstand"]);
    assert_eq!(tags[3].tags, ["couch"]);
    assert!(tags[0].tags.is_empty(), "walls are never tagged: {:?}", tags[0]);
    assert_eq!(tags[1].line(), "Angle 90: bed, nightstand");
    // A higher threshold drops the 24-pixel nightstand (3.1 % of the view).
    let mut config = OracleConfig::perfect(0);
    config.noise.tag_min_fraction = 0.05;
    let t = OracleTagger::new(config).unwrap();
    assert_eq!(tag(&t, &scene(), ctx(0, 0)).await[1].tags, ["bed"]);
    let info = t.info();
    assert_eq!((info.kind.as_str(), info.model.as_str()), ("oracle", "oracle"));
    assert_eq!(info.settings["noise"]["tag_min_fraction"], 0.05);
}

#[tokio::test]
async fn answers_are_pure_functions_of_the_context() {
    let r = reasoner(OracleNoise::default());
    let t = OracleTagger::new(OracleConfig::with_seed(11)).unwrap();
    let obs = scene();
    let candidates = [
        candidate(1, -60.0, 1.7, false),
        candidate(2, -90.0, 1.5, true),
        candidate(3, -115.0, 1.2, false),
    ];
    let mut answers = Vec::new();
    for step in 0..30 {
        let c = ctx(42, step);
        answers.push((
            navigate(&r, &obs, c, "bed", None).await.unwrap(),
            verify(&r, &obs, c, ViewLabel::Deg210, "bed").await,
            select(&r, &obs, c, ViewLabel::Deg90, &candidates, "bed", ActionMode::Explore)
                .await
                .unwrap(),
            tag(&t, &obs, c).await,
        ));
    }
    // Asked again in reverse order: bit-identical.
    for step in (0..30).rev() {
        let c = ctx(42, step);
        let again = (
            navigate(&r, &obs, c, "bed", None).await.unwrap(),
            verify(&r, &obs, c, ViewLabel::Deg210, "bed").await,
            select(&r, &obs, c, ViewLabel::Deg90, &candidates, "bed", ActionMode::Explore)
                .await
                .unwrap(),
            tag(&t, &obs, c).await,
        );
        assert_eq!(again, answers[step as usize], "step {step}");
    }
    // Another episode seed draws differently somewhere.
    let mut differs = false;
    for step in 0..30 {
        let other = navigate(&r, &obs, ctx(43, step), "bed", None).await.unwrap();
        let first = &answers[step as usize].0;
        differs |=
            (other.direction, other.target_visible) != (first.direction, first.target_visible);
    }
    assert!(differs, "episode seeds 42 and 43 gave the same 30 navigate answers");
}

#[tokio::test]
async fn empirical_rates_match_the_configured_ones() {
    let obs = scene();
    let n = 2000;
    // navigate overlooks the (single) visible bed.
    let r = reasoner(perfect_with(|n| n.target_miss_rate = 0.3));
    let mut missed = 0;
    for i in 0..n {
        missed +=
            usize::from(!navigate(&r, &obs, ctx(i, 7), "bed", None).await.unwrap().target_visible);
    }
    assert_rate(missed, n as usize, 0.3, "target_miss_rate");
    // navigate claims the sofa (weight 1) for a bed that is not there.
    let r = reasoner(perfect_with(|n| n.lookalike_rate = 0.4));
    let obs_no_bed = scene_without_bed();
    let mut claimed = 0;
    for i in 0..n {
        claimed += usize::from(
            navigate(&r, &obs_no_bed, ctx(3, i as u32), "bed", None).await.unwrap().target_visible,
        );
    }
    assert_rate(claimed, n as usize, 0.4, "lookalike_rate");
    // verify accepts the sofa, rejects the bed.
    let r = reasoner(perfect_with(|n| {
        n.verify_lookalike_rate = 0.1;
        n.verify_miss_rate = 0.05;
    }));
    let (mut accepted, mut rejected) = (0, 0);
    for i in 0..n {
        accepted += usize::from(verify(&r, &obs, ctx(i, 1), ViewLabel::Deg210, "bed").await);
        rejected += usize::from(!verify(&r, &obs, ctx(i, 1), ViewLabel::Deg90, "bed").await);
    }
    assert_rate(accepted, n as usize, 0.1, "verify_lookalike_rate");
    assert_rate(rejected, n as usize, 0.05, "verify_miss_rate");
    // the tagger drops the bed.
    let mut config = OracleConfig::perfect(5);
    config.noise.tag_miss_rate = 0.15;
    let t = OracleTagger::new(config).unwrap();
    let mut dropped = 0;
    for i in 0..n {
        dropped += usize::from(!tag(&t, &obs, ctx(i, 2)).await[1].tags.contains(&"bed".to_owned()));
    }
    assert_rate(dropped, n as usize, 0.15, "tag_miss_rate");
}

#[tokio::test]
async fn semantic_grounding_lowers_misses_and_false_positives() {
    let obs = scene();
    let grounded = |tags: &[&str], view: ViewLabel| {
        ViewLabel::ALL
            .map(|v| ViewTags {
                view: v,
                tags: if v == view {
                    tags.iter().map(|t| (*t).to_owned()).collect()
                } else {
                    vec![]
                },
                usage: None,
            })
            .to_vec()
    };
    // Misses: always without tags, never when the tags of view 90 say "bed".
    let r = reasoner(perfect_with(|n| {
        n.target_miss_rate = 1.0;
        n.grounded_miss_factor = 0.0;
    }));
    let tags = grounded(&["bed", "nightstand"], ViewLabel::Deg90);
    assert!(!navigate(&r, &obs, ctx(0, 0), "bed", None).await.unwrap().target_visible);
    let answer = navigate(&r, &obs, ctx(0, 0), "bed", Some(&tags)).await.unwrap();
    assert_eq!((answer.direction, answer.target_visible), (ViewLabel::Deg90, true));
    // False positives: always without tags, never when the tags of view 210 say "couch" only.
    let r = reasoner(perfect_with(|n| {
        n.lookalike_rate = 1.0;
        n.grounded_lookalike_factor = 0.0;
    }));
    let obs = scene_without_bed();
    assert!(navigate(&r, &obs, ctx(0, 0), "bed", None).await.unwrap().target_visible);
    let tags = grounded(&["couch"], ViewLabel::Deg210);
    assert!(!navigate(&r, &obs, ctx(0, 0), "bed", Some(&tags)).await.unwrap().target_visible);
}

#[tokio::test]
async fn correction_avoids_the_initial_direction_unless_it_keeps_it() {
    let obs = scene_without_bed();
    let panorama = blank();
    let navigate_request = NavigateRequest {
        context: ctx(0, 3),
        observation: &obs,
        panorama: &panorama,
        tags: None,
        target: "bed",
    };
    let initial = NavigateAnswer {
        direction: ViewLabel::Deg90,
        target_visible: false,
        rationale: String::new(),
        description: String::new(),
        raw: None,
        usage: None,
    };
    let request = CorrectRequest {
        navigate: navigate_request,
        initial_direction: initial.direction,
        historical_description: "Angle 90: nightstand",
        historical_position: Point3::new(1.0, 0.0, 0.0),
        context: None,
    };
    let r = reasoner(OracleNoise::none());
    let answer = r.correct(&request).await.unwrap();
    assert_ne!(answer.direction, ViewLabel::Deg90);
    assert!(answer.rationale.contains("has been"), "{}", answer.rationale);
    let r = OracleReasoner::new(OracleConfig {
        correction_avoids_neighbours: true,
        ..OracleConfig::perfect(0)
    })
    .unwrap();
    let answer = r.correct(&request).await.unwrap();
    assert!(![ViewLabel::Deg30, ViewLabel::Deg90, ViewLabel::Deg150].contains(&answer.direction));
    let r = reasoner(perfect_with(|n| n.correction_keep_rate = 1.0));
    assert_eq!(r.correct(&request).await.unwrap().direction, ViewLabel::Deg90);
    // A target in plain sight in the initial direction is kept.
    let obs = scene();
    let request = CorrectRequest {
        navigate: NavigateRequest { observation: &obs, ..navigate_request },
        ..request
    };
    let r = reasoner(OracleNoise::none());
    assert_eq!(r.correct(&request).await.unwrap().direction, ViewLabel::Deg90);
}

#[tokio::test]
async fn approach_picks_the_arrow_pointing_at_the_target() {
    let obs = scene();
    let r = reasoner(OracleNoise::none());
    // The bed's centre column 24 of 32 lies atan(8 / 19.4) ≈ 22° right of view 90's axis:
    // a bearing of about −112° from the heading.
    let candidates = [
        candidate(1, -60.0, 2.0, false),
        candidate(2, -90.0, 2.0, false),
        candidate(3, -112.0, 2.0, false),
        candidate(4, -135.0, 2.0, false),
    ];
    let number =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg90, &candidates, "bed", ActionMode::Approach)
            .await;
    assert_eq!(number.unwrap(), 3);
    // Arrows that end away from the bed (to the agent's left, the bed is to its right) do not
    // localise it: the oracle answers 0.
    let short = [candidate(1, 90.0, 1.0, false), candidate(2, 60.0, 1.0, false)];
    let number =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg90, &short, "bed", ActionMode::Approach).await;
    assert_eq!(number.unwrap(), 0);
    // A verified look-alike is approached as the target: the sofa spans columns 8..24 of view
    // 210, centred on its axis (bearing −210° = +150°).
    let candidates = [
        candidate(1, 175.0, 2.0, false),
        candidate(2, 150.0, 2.0, false),
        candidate(3, 125.0, 2.0, false),
    ];
    let number =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg210, &candidates, "bed", ActionMode::Approach)
            .await;
    assert_eq!(number.unwrap(), 2);
}

#[tokio::test]
async fn explore_prefers_the_aligned_long_unexplored_arrow() {
    let obs = scene();
    let r = reasoner(OracleNoise::none());
    let candidates = [
        candidate(1, -50.0, 1.7, false),
        candidate(2, -88.0, 1.6, false),
        candidate(3, -95.0, 1.6, true),
        candidate(4, -130.0, 0.8, false),
    ];
    let number =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg30, &candidates, "bed", ActionMode::Explore)
            .await;
    assert_eq!(number.unwrap(), 1);
    // No toilet in view 90: the arrow best aligned with the view's centre (−90°) wins.
    let number =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg90, &candidates, "toilet", ActionMode::Explore)
            .await;
    assert_eq!(number.unwrap(), 2);
    // The bed in view 90 (bearing ≈ −112°) pulls the choice to arrow 4 (−130°, 18° off) over
    // arrow 2 (−88°, 24° off).
    let number =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg90, &candidates, "bed", ActionMode::Explore)
            .await;
    assert_eq!(number.unwrap(), 4);
}

#[tokio::test]
async fn errors_name_the_query() {
    let mut obs = scene();
    obs.privileged = None;
    let r = reasoner(OracleNoise::default());
    let err = navigate(&r, &obs, ctx(0, 0), "bed", None).await.unwrap_err();
    assert!(matches!(err, BackendError::Unsupported { query: QueryKind::Navigate, .. }), "{err}");
    assert!(err.to_string().contains("privileged"), "{err}");
    let image = blank();
    let request = VerifyRequest {
        context: ctx(0, 0),
        observation: &obs,
        view: ViewLabel::Deg30,
        image: &image,
        target: "bed",
    };
    assert_eq!(r.verify(&request).await.unwrap_err().query(), QueryKind::Verify);
    let candidates = [candidate(1, -30.0, 1.0, false)];
    let err =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg30, &candidates, "bed", ActionMode::Approach)
            .await
            .unwrap_err();
    assert_eq!(err.query(), QueryKind::SelectAction);
    let t = OracleTagger::new(OracleConfig::default()).unwrap();
    let err = t.tag(&TagRequest { context: ctx(0, 0), observation: &obs }).await.unwrap_err();
    assert!(matches!(err, BackendError::Unsupported { query: QueryKind::Tag, .. }), "{err}");
    // No candidates: unusable, whatever the mode.
    let obs = scene();
    for mode in [ActionMode::Explore, ActionMode::Approach] {
        let err =
            select(&r, &obs, ctx(0, 0), ViewLabel::Deg30, &[], "bed", mode).await.unwrap_err();
        assert!(
            matches!(err, BackendError::Unusable { query: QueryKind::SelectAction, .. }),
            "{err}"
        );
    }
    // An invalid configuration is refused at construction.
    let mut config = OracleConfig::default();
    config.noise.lookalike_rate = -0.1;
    assert!(OracleReasoner::new(config).is_err() && OracleTagger::new(config).is_err());
}

#[tokio::test]
async fn thresholds_are_fractions_of_the_image() {
    // 32×24 and 160×120 renders of the same scene get the same answers.
    let r = reasoner(OracleNoise::default());
    let t = OracleTagger::new(OracleConfig::with_seed(11)).unwrap();
    let (small, large) = (scene(), scene_at(5));
    for step in 0..10 {
        let c = ctx(8, step);
        let a = navigate(&r, &small, c, "bed", None).await.unwrap();
        let b = navigate(&r, &large, c, "bed", None).await.unwrap();
        assert_eq!((a.direction, a.target_visible), (b.direction, b.target_visible), "step {step}");
        assert_eq!(tag(&t, &small, c).await, tag(&t, &large, c).await, "step {step}");
        let (va, vb) = (
            verify(&r, &small, c, ViewLabel::Deg210, "bed").await,
            verify(&r, &large, c, ViewLabel::Deg210, "bed").await,
        );
        assert_eq!(va, vb, "step {step}");
    }
}

#[test]
fn oracles_are_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<OracleReasoner>();
    check::<OracleTagger>();
}

/// Tags for one view only (the others empty).
fn tags_on(view: ViewLabel, tags: &[&str]) -> Vec<ViewTags> {
    ViewLabel::ALL
        .map(|v| ViewTags {
            view: v,
            tags: if v == view { tags.iter().map(|t| (*t).to_owned()).collect() } else { vec![] },
            usage: None,
        })
        .to_vec()
}

#[tokio::test]
async fn verify_is_fooled_more_often_by_a_lookalike_that_fooled_navigate() {
    // a = 0.4 (sofa for bed, weight 1, no tags), b = 0.2, ρ = 0.6:
    // P(verify fooled | navigate fooled) = ρ·min(a, b)/a + (1 − ρ)·b = 0.3 + 0.08 = 0.38,
    // P(verify fooled | navigate not fooled) = ρ·max(0, b − a)/(1 − a) + (1 − ρ)·b = 0.08.
    let obs = scene_without_bed();
    let r = reasoner(perfect_with(|n| {
        n.lookalike_rate = 0.4;
        n.verify_lookalike_rate = 0.2;
        n.lookalike_correlation = 0.6;
    }));
    let n = 20_000u32;
    let (mut fooled, mut both, mut verify_only) = (0usize, 0usize, 0usize);
    for i in 0..n {
        let c = ctx(u64::from(i), 4);
        let claimed = navigate(&r, &obs, c, "bed", None).await.unwrap().target_visible;
        let accepted = verify(&r, &obs, c, ViewLabel::Deg210, "bed").await;
        fooled += usize::from(claimed);
        both += usize::from(claimed && accepted);
        verify_only += usize::from(!claimed && accepted);
    }
    assert_rate(fooled, n as usize, 0.4, "lookalike_rate");
    assert_rate(both, fooled, 0.38, "P(verify fooled | navigate fooled)");
    assert_rate(verify_only, n as usize - fooled, 0.08, "P(verify fooled | navigate not fooled)");
}

#[tokio::test]
async fn verify_rejects_a_target_navigate_overlooked_more_often() {
    // a = 0.3, b = 0.1, ρ = 0.5: P(reject | overlooked) = 0.5·(0.1/0.3) + 0.5·0.1 ≈ 0.2167,
    // P(reject | noticed) = 0.5·0 + 0.5·0.1 = 0.05.
    let obs = scene();
    let r = reasoner(perfect_with(|n| {
        n.target_miss_rate = 0.3;
        n.verify_miss_rate = 0.1;
        n.miss_correlation = 0.5;
    }));
    let n = 10_000u32;
    let (mut overlooked, mut rejected_overlooked, mut rejected_noticed) = (0usize, 0usize, 0usize);
    for i in 0..n {
        let c = ctx(u64::from(i), 9);
        let noticed = navigate(&r, &obs, c, "bed", None).await.unwrap().target_visible;
        let rejected = !verify(&r, &obs, c, ViewLabel::Deg90, "bed").await;
        overlooked += usize::from(!noticed);
        rejected_overlooked += usize::from(!noticed && rejected);
        rejected_noticed += usize::from(noticed && rejected);
    }
    assert_rate(overlooked, n as usize, 0.3, "target_miss_rate");
    assert_rate(rejected_overlooked, overlooked, 0.1 / 0.6 + 0.05, "P(reject | overlooked)");
    assert_rate(rejected_noticed, n as usize - overlooked, 0.05, "P(reject | noticed)");
}

#[tokio::test]
async fn tagger_sometimes_names_the_target_for_its_lookalike() {
    let mut config = OracleConfig::perfect(0);
    config.noise.tag_confusion_rate = 1.0;
    let t = OracleTagger::new(config).unwrap();
    let tags = tag(&t, &scene(), ctx(0, 0)).await;
    // A sofa passes for a bed (weight 1, so always at rate 1) and a chair (0.6). Wrong tags
    // follow the category they come from.
    assert_eq!(tags[3].tags.first().map(String::as_str), Some("couch"));
    assert_eq!(tags[3].tags.last().map(String::as_str), Some("bed"));
    // Rates: 0.3 × 1 for "bed", 0.3 × 0.6 for "chair" on the sofa view.
    config.noise.tag_confusion_rate = 0.3;
    let t = OracleTagger::new(config).unwrap();
    let (mut bed, mut chair) = (0, 0);
    let n = 4000;
    for i in 0..n {
        let tags = tag(&t, &scene(), ctx(i, 3)).await;
        bed += usize::from(tags[3].tags.contains(&"bed".to_owned()));
        chair += usize::from(tags[3].tags.contains(&"chair".to_owned()));
    }
    assert_rate(bed, n as usize, 0.3, "bed on the sofa view");
    assert_rate(chair, n as usize, 0.18, "chair on the sofa view");
}

#[tokio::test]
async fn semantic_grounding_can_mislead_as_well_as_help() {
    // lookalike_rate 0.25 on the sofa view for a bed: 0.25 without tags, × 0.5 when the tags
    // say "couch" only, × 2 when they (wrongly) say "bed" as well.
    let obs = scene_without_bed();
    let r = reasoner(perfect_with(|n| n.lookalike_rate = 0.25));
    let right = tags_on(ViewLabel::Deg210, &["couch"]);
    let wrong = tags_on(ViewLabel::Deg210, &["couch", "bed"]);
    let n = 4000u32;
    let (mut plain, mut helped, mut misled) = (0, 0, 0);
    for i in 0..n {
        let c = ctx(7, i);
        plain += usize::from(navigate(&r, &obs, c, "bed", None).await.unwrap().target_visible);
        helped +=
            usize::from(navigate(&r, &obs, c, "bed", Some(&right)).await.unwrap().target_visible);
        misled +=
            usize::from(navigate(&r, &obs, c, "bed", Some(&wrong)).await.unwrap().target_visible);
    }
    assert_rate(plain, n as usize, 0.25, "no tags");
    assert_rate(helped, n as usize, 0.125, "right tags");
    assert_rate(misled, n as usize, 0.5, "wrong target tag");
}

fn correct_request<'a>(
    navigate: NavigateRequest<'a>,
    initial: ViewLabel,
    description: &'a str,
    node: Point3,
) -> CorrectRequest<'a> {
    CorrectRequest {
        navigate,
        initial_direction: initial,
        historical_description: description,
        historical_position: node,
        context: None,
    }
}

/// A world point `distance_m` from the origin at `bearing_deg` (counter-clockwise) from the
/// test scenes' heading (yaw 0.3).
fn at_bearing(bearing_deg: Real, distance_m: Real) -> Point3 {
    let world = 0.3 + bearing_deg.to_radians();
    Point3::new(distance_m * world.cos(), distance_m * world.sin(), 0.0)
}

#[tokio::test]
async fn correction_avoids_the_views_that_head_at_the_retrieved_node() {
    let obs = scene_without_bed();
    let panorama = blank();
    let nav = NavigateRequest {
        context: ctx(0, 3),
        observation: &obs,
        panorama: &panorama,
        tags: None,
        target: "bed",
    };
    let r = reasoner(OracleNoise::none());
    // The node 25° clockwise of view 90's heading (−90°): views 90 (25° off) and 150 (35° off)
    // are within 40°, view 30 (85°) is not.
    let request =
        correct_request(nav, ViewLabel::Deg90, "Angle 90: nightstand", at_bearing(-115.0, 3.0));
    let answer = r.correct(&request).await.unwrap();
    assert!(![ViewLabel::Deg90, ViewLabel::Deg150].contains(&answer.direction), "{answer:?}");
    assert!(answer.rationale.contains("avoiding angles 90, 150)"), "{}", answer.rationale);
    // A narrower range avoids only the initial direction.
    let narrow = OracleReasoner::new(OracleConfig {
        explored_half_angle_rad: 20f64.to_radians(),
        ..OracleConfig::perfect(0)
    })
    .unwrap();
    let answer = narrow.correct(&request).await.unwrap();
    assert!(answer.rationale.contains("avoiding angles 90)"), "{}", answer.rationale);
    // A node where the agent stands has no bearing: only the initial direction is avoided.
    let here = correct_request(nav, ViewLabel::Deg90, "", Point3::origin());
    let answer = r.correct(&here).await.unwrap();
    assert!(answer.rationale.contains("avoiding angles 90)"), "{}", answer.rationale);
}

#[tokio::test]
async fn correction_keeps_a_direction_whose_node_saw_the_target() {
    let obs = scene_without_bed();
    let panorama = blank();
    let nav = NavigateRequest {
        context: ctx(0, 3),
        observation: &obs,
        panorama: &panorama,
        tags: None,
        target: "bed",
    };
    let node = at_bearing(-90.0, 3.0);
    let saw = "Angle 30: bed, nightstand (bedroom); open floor to 2.0 m.";
    let unseen = "Angle 30: nightstand (bedroom); open floor to 2.0 m.";
    let r = reasoner(OracleNoise::none());
    let answer = r.correct(&correct_request(nav, ViewLabel::Deg90, saw, node)).await.unwrap();
    assert_eq!(answer.direction, ViewLabel::Deg90, "{}", answer.rationale);
    assert!(answer.rationale.contains("was seen"), "{}", answer.rationale);
    let answer = r.correct(&correct_request(nav, ViewLabel::Deg90, unseen, node)).await.unwrap();
    assert_ne!(answer.direction, ViewLabel::Deg90);
    // Rates: 0.6 when d_i* names the bed, 0.2 otherwise.
    let r = reasoner(perfect_with(|n| {
        n.correction_keep_rate = 0.2;
        n.correction_recall_keep_rate = 0.6;
    }));
    let n = 3000u32;
    let (mut kept_saw, mut kept_unseen) = (0, 0);
    for i in 0..n {
        let nav = NavigateRequest { context: ctx(1, i), ..nav };
        let keep = |d| correct_request(nav, ViewLabel::Deg90, d, node);
        kept_saw += usize::from(r.correct(&keep(saw)).await.unwrap().direction == ViewLabel::Deg90);
        kept_unseen +=
            usize::from(r.correct(&keep(unseen)).await.unwrap().direction == ViewLabel::Deg90);
    }
    assert_rate(kept_saw, n as usize, 0.6, "correction_recall_keep_rate");
    assert_rate(kept_unseen, n as usize, 0.2, "correction_keep_rate");
}

#[tokio::test]
async fn explore_steers_at_the_target_only_where_navigate_notices_it() {
    let obs = scene();
    let candidates = [
        candidate(1, -50.0, 1.7, false),
        candidate(2, -88.0, 1.6, false),
        candidate(3, -95.0, 1.6, true),
        candidate(4, -130.0, 0.8, false),
    ];
    let (obs, candidates) = (&obs, &candidates);
    let explore = |r: OracleReasoner, c: QueryContext| async move {
        select(&r, obs, c, ViewLabel::Deg90, candidates, "bed", ActionMode::Explore).await.unwrap()
    };
    // The bed covers 64 / 768 ≈ 8.3 % of view 90: below a 10 % threshold it does not steer.
    let r = reasoner(perfect_with(|n| n.min_target_fraction = 0.1));
    assert_eq!(explore(r, ctx(0, 0)).await, 2);
    // Overlooked on the shared draw: the centre line, exactly when navigate overlooks it too.
    let r = reasoner(perfect_with(|n| n.target_miss_rate = 0.5));
    let mut overlooked = 0;
    for i in 0..200 {
        let c = ctx(i, 5);
        let noticed = navigate(&r, obs, c, "bed", None).await.unwrap().target_visible;
        let number = explore(r.clone(), c).await;
        assert_eq!(number, if noticed { 4 } else { 2 }, "context {i}");
        overlooked += usize::from(!noticed);
    }
    assert!((60..140).contains(&overlooked), "{overlooked}");
}

#[tokio::test]
async fn approach_does_not_verify_again() {
    // Verification rates do not reach the arrow choice: the bed is approached, and the sofa
    // taken for a bed is approached, whatever verify would say.
    let obs = scene();
    let r = reasoner(perfect_with(|n| {
        n.verify_miss_rate = 1.0;
        n.verify_lookalike_rate = 0.0;
    }));
    let candidates = [
        candidate(1, -60.0, 2.0, false),
        candidate(2, -90.0, 2.0, false),
        candidate(3, -112.0, 2.0, false),
    ];
    let number =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg90, &candidates, "bed", ActionMode::Approach)
            .await;
    assert_eq!(number.unwrap(), 3);
    let candidates = [candidate(1, 175.0, 2.0, false), candidate(2, 150.0, 2.0, false)];
    let number =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg210, &candidates, "bed", ActionMode::Approach)
            .await;
    assert_eq!(number.unwrap(), 2);
    // Nothing bed-like in view 30: 0.
    let number =
        select(&r, &obs, ctx(0, 0), ViewLabel::Deg30, &candidates, "bed", ActionMode::Approach)
            .await;
    assert_eq!(number.unwrap(), 0);
}
