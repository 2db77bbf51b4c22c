//! The paper's method where it meets the simulator: a target seen behind an obstacle must not
//! put a goal estimate at the obstacle (the approach rule, `docs/paper-fidelity.md` § 1).
//!
//! The room: the agent at (1, 2.5) faces +X through view 30; a sofa (seat 0.42 m, back 0.85 m)
//! stands across its way from x = 2.3 to 3.1, y = 1.2 to 3.8; a TV hangs at x = 5.5 above the
//! sofa's back, y = 2.2 to 2.8, z = 0.9 to 1.5. Every ray of view 30 that passes the sofa ends
//! at a side wall, so no arrow ends within reach of the TV. Success is measured against the TV's
//! view points as the episode generator computes them. `REMEMNAV_FIDELITY_PNG=<dir>` writes
//! the panorama and the annotated views of the first step there, to look at them as the VLM
//! would.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::sync::Arc;

use rememnav_agent::oracle::{OracleConfig, OracleReasoner, OracleTagger};
use rememnav_agent::{
    ActionMode, Agent, AgentConfig, BackendInfo, BackendResult, BoxFuture, CorrectAnswer,
    CorrectRequest, NavigateAnswer, NavigateRequest, Reasoner, SelectActionAnswer,
    SelectActionRequest, StepRecord, Tagger, VerifyAnswer, VerifyRequest, run_episode,
};
use rememnav_geometry::{Action, CameraIntrinsics, Point3, endpoint_in_world, habitat};
use rememnav_sim::episodes::EpisodeInfo;
use rememnav_sim::{
    Aabb, Category, Episode, GoalObject, Material, NavGrid, NavGridConfig, RoomType, SceneBuilder,
    SceneMeta, SceneRuntime, SimConfig, SimEnvironment, Texture, ViewPointConfig, view_points,
};

const TV: Point3 = Point3::new(5.52, 2.5, 1.2);

fn p(x: f64, y: f64, z: f64) -> Point3 {
    Point3::new(x, y, z)
}

fn scene() -> rememnav_sim::Scene {
    let meta =
        SceneMeta { name: "tv-behind-sofa".into(), seed: None, generator: "fidelity".into() };
    let mut b = SceneBuilder::new(meta, [5.7, 5.0, 2.6], 0.05).unwrap();
    let room =
        b.add_room(RoomType::LivingRoom, Aabb::from_corners(p(0.1, 0.1, 0.0), p(5.6, 4.9, 2.5)));
    let floor = b.add_object(Category::Floor, None);
    let wood = Material::new([150, 105, 70], Texture::Wood);
    b.fill_box(floor, wood, p(0.0, 0.0, -0.05), p(5.7, 5.0, 0.0));
    let ceiling = b.add_object(Category::Ceiling, None);
    b.fill_box(
        ceiling,
        Material::new([235, 235, 230], Texture::Paint),
        p(0.0, 0.0, 2.5),
        p(5.7, 5.0, 2.6),
    );
    let wall = b.add_object(Category::Wall, None);
    let paint = Material::new([210, 200, 185], Texture::Paint);
    for (lo, hi) in [
        ([0.0, 0.0], [5.7, 0.1]),
        ([0.0, 4.9], [5.7, 5.0]),
        ([0.0, 0.0], [0.1, 5.0]),
        ([5.6, 0.0], [5.7, 5.0]),
    ] {
        b.fill_box(wall, paint, p(lo[0], lo[1], 0.0), p(hi[0], hi[1], 2.5));
    }
    let sofa = b.add_object(Category::Sofa, Some(room));
    let fabric = Material::new([70, 95, 140], Texture::Fabric);
    b.fill_box(sofa, fabric, p(2.3, 1.2, 0.0), p(3.1, 3.8, 0.42));
    b.fill_box(sofa, fabric, p(2.9, 1.2, 0.42), p(3.1, 3.8, 0.85));
    let tv = b.add_object(Category::TvMonitor, Some(room));
    b.fill_box(
        tv,
        Material::new([25, 28, 32], Texture::Glass),
        p(5.5, 2.2, 0.9),
        p(5.55, 2.8, 1.5),
    );
    b.finish()
}

fn sim_config() -> SimConfig {
    SimConfig {
        intrinsics: CameraIntrinsics::new(320, 240, 79f64.to_radians()).unwrap(),
        ..SimConfig::default()
    }
}

fn environment() -> SimEnvironment {
    let scene = scene();
    // The TV's view points as the episode generator computes them (navigable, within 1 m of
    // its footprint, with a line of sight).
    let grid = NavGrid::from_scene(&scene, &NavGridConfig::default()).unwrap();
    let tv = scene.objects().iter().find(|o| o.category == Category::TvMonitor).unwrap();
    let view_points: Vec<[f64; 3]> = view_points(&scene, &grid, tv, &ViewPointConfig::default())
        .iter()
        .map(|&(x, y)| [x, y, 0.0])
        .collect();
    assert!(!view_points.is_empty());
    let runtime = Arc::new(SceneRuntime::new(Arc::new(scene), &sim_config()).unwrap());
    // View 30's camera looks along ψ − 30°: ψ = 30° faces it along +X, at the sofa and the TV.
    let yaw = 30f64.to_radians();
    let episode = Episode {
        episode_id: "tv-behind-sofa".into(),
        scene_id: "tv-behind-sofa".into(),
        start_position: [1.0, 2.5, 0.0],
        start_yaw_rad: yaw,
        start_rotation: habitat::habitat_rotation_from_yaw(yaw),
        object_category: Category::TvMonitor,
        info: EpisodeInfo {
            geodesic_distance: 4.6,
            euclidean_distance: 3.9,
            closest_goal_object_id: 6,
        },
    };
    let goals = [GoalObject {
        object_id: 6,
        object_category: Category::TvMonitor,
        room_id: Some(0),
        position: [TV.x, TV.y, TV.z],
        view_points,
    }];
    SimEnvironment::new(runtime, sim_config(), episode, &goals).unwrap()
}

/// The oracle, except that approaching it picks the arrow whose tip is nearest the TV, as a
/// model does that is told to pick "the arrow nearest the target" with no way to decline.
struct NearestToTv(OracleReasoner);

impl Reasoner for NearestToTv {
    fn info(&self) -> BackendInfo {
        self.0.info()
    }
    fn navigate<'a>(
        &'a self,
        r: &'a NavigateRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<NavigateAnswer>> {
        self.0.navigate(r)
    }
    fn correct<'a>(
        &'a self,
        r: &'a CorrectRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<CorrectAnswer>> {
        self.0.correct(r)
    }
    fn verify<'a>(
        &'a self,
        r: &'a VerifyRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<VerifyAnswer>> {
        self.0.verify(r)
    }
    fn select_action<'a>(
        &'a self,
        r: &'a SelectActionRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<SelectActionAnswer>> {
        if r.mode == ActionMode::Explore {
            return self.0.select_action(r);
        }
        let pose = r.observation.pose;
        let distance = |c: &&rememnav_agent::sampling::Candidate| {
            (endpoint_in_world(&pose, &c.action) - TV).xy().norm()
        };
        let nearest = r.candidates.iter().min_by(|a, b| distance(a).total_cmp(&distance(b)));
        let number = nearest.map_or(0, |c| c.number);
        Box::pin(std::future::ready(Ok(SelectActionAnswer {
            number,
            rationale: "the arrow nearest the tv".into(),
            raw: None,
            usage: None,
        })))
    }
}

fn agent(reasoner: Arc<dyn Reasoner>) -> Agent {
    let oracle = OracleConfig::perfect(0);
    let tagger: Arc<dyn Tagger> = Arc::new(OracleTagger::new(oracle).unwrap());
    Agent::new(AgentConfig::default(), reasoner, Some(tagger)).unwrap()
}

fn run(reasoner: Arc<dyn Reasoner>) -> (Vec<StepRecord>, SimEnvironment) {
    let mut agent = agent(reasoner);
    let mut env = environment();
    let png = std::env::var_os("REMEMNAV_FIDELITY_PNG");
    let run = tokio::runtime::Builder::new_current_thread()
        .build()
        .unwrap()
        .block_on(run_episode(&mut agent, &mut env, "tv_monitor", 0, |_, record| {
            if let (Some(dir), 0) = (&png, record.step) {
                let dir = std::path::Path::new(dir);
                std::fs::create_dir_all(dir).unwrap();
                let save = |name: &str, image: &rememnav_geometry::LazyRgbImage| {
                    let image = image.get();
                    let buffer = image::RgbImage::from_raw(
                        image.width(),
                        image.height(),
                        image.as_slice().iter().flatten().copied().collect(),
                    )
                    .unwrap();
                    buffer.save(dir.join(name)).unwrap();
                };
                if let Some(p) = &record.images.panorama {
                    save("panorama.png", p);
                }
                if let Some(a) = record.approach.as_ref().and_then(|a| a.annotated.as_ref()) {
                    save("approach.png", a);
                }
                if let Some(a) = &record.images.annotated {
                    save("annotated.png", a);
                }
            }
        }))
        .unwrap();
    (run.records, env)
}

fn distance_to_tv(record: &StepRecord) -> f64 {
    (record.pose.position - TV).xy().norm()
}

#[test]
fn a_target_behind_an_obstacle_is_not_estimated_at_the_obstacle() {
    // The failure the rule prevents: picking the arrow nearest the TV puts the estimate in
    // front of the sofa, and the agent stops there, more than 3 m from the TV.
    let oracle = OracleReasoner::new(OracleConfig::perfect(0)).unwrap();
    let (records, env) = run(Arc::new(NearestToTv(oracle)));
    let first = &records[0];
    assert!(first.verified_target && first.mode == Some(ActionMode::Approach), "{first:#?}");
    let estimate = first.goal_estimate.unwrap();
    assert!(estimate.x < 2.35, "the estimate is at the sofa's front: {estimate}");
    let last = records.last().unwrap();
    assert_eq!(last.action, Action::Stop);
    assert!(distance_to_tv(last) > 3.0, "stopped {:.2} m from the tv", distance_to_tv(last));
    assert!(!env.metrics().unwrap().success);

    // The approach rule: no arrow ends within reach of the TV, the oracle answers 0, the agent
    // explores instead, and every estimate it ever makes is within reach of the TV.
    let oracle = OracleReasoner::new(OracleConfig::perfect(0)).unwrap();
    let (records, env) = run(Arc::new(oracle));
    let first = &records[0];
    assert!(first.verified_target);
    let approach = first.approach.as_ref().expect("the approach query answered 0");
    assert_eq!(approach.selection.answer.as_ref().unwrap().number, 0);
    let pose = first.pose;
    for c in &approach.candidates {
        let tip = endpoint_in_world(&pose, &c.action);
        assert!((tip - TV).xy().norm() > 1.0, "arrow {} ends at {tip}, near the tv", c.number);
    }
    assert_eq!(first.mode, Some(ActionMode::Explore));
    assert!(first.goal_estimate.is_none());
    for r in &records {
        if let Some(e) = r.goal_estimate {
            assert!((e - TV).xy().norm() <= 1.5, "step {}: estimate {e} far from the tv", r.step);
        }
        if r.action == Action::Stop {
            assert!(
                distance_to_tv(r) < 1.8,
                "step {}: stopped {:.2} m away",
                r.step,
                distance_to_tv(r)
            );
        }
    }
    let metrics = env.metrics().unwrap();
    assert!(metrics.stop_called && metrics.success, "{metrics:?}");
    println!(
        "approach rule: {} steps, stop called {}, success {}, final distance to the tv {:.2} m, \
         geodesic to the nearest view point {:?}, at {}",
        records.len(),
        metrics.stop_called,
        metrics.success,
        distance_to_tv(records.last().unwrap()),
        metrics.distance_to_goal,
        records.last().unwrap().pose.position,
    );
}
