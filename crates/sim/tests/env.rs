//! The simulator behind the `Environment` trait: reset, step, metrics, determinism, and an
//! oracle that walks the geodesic gradient to check that motion, distances and SPL agree.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::sync::Arc;

use rememnav_geometry::{Action, CameraIntrinsics, Environment, PolarAction, ViewLabel};
use rememnav_sim::{EpisodeSet, SceneRuntime, SimConfig, SimEnvironment, builtin};

/// Built-in house 3 and six of its episodes, generated once for all tests.
fn house() -> &'static (Arc<rememnav_sim::Scene>, EpisodeSet) {
    static HOUSE: std::sync::OnceLock<(Arc<rememnav_sim::Scene>, EpisodeSet)> =
        std::sync::OnceLock::new();
    HOUSE.get_or_init(|| {
        let seed = 3;
        let scene = Arc::new(builtin::scene(seed).unwrap());
        let mut config = builtin::episode_config();
        config.per_scene = 6;
        let eps =
            rememnav_sim::generate_episodes(&builtin::scene_id(seed), &scene, &config).unwrap();
        (scene, EpisodeSet::from_scenes([eps]))
    })
}

fn setup(max_steps: u32) -> (Arc<SceneRuntime>, EpisodeSet, SimConfig) {
    let (scene, set) = house();
    let (scene, set) = (Arc::clone(scene), set.clone());
    let sim = SimConfig {
        intrinsics: CameraIntrinsics::new(96, 72, 79f64.to_radians()).unwrap(),
        max_steps,
        ..SimConfig::default()
    };
    let runtime = Arc::new(SceneRuntime::new(scene, &sim).unwrap());
    (runtime, set, sim)
}

fn env(runtime: &Arc<SceneRuntime>, set: &EpisodeSet, sim: &SimConfig, i: usize) -> SimEnvironment {
    let e = set.episodes[i].clone();
    let goals = set.goals_of(&e).unwrap().to_vec();
    SimEnvironment::new(Arc::clone(runtime), sim.clone(), e, &goals).unwrap()
}

#[test]
fn reset_observes_six_views_and_stop_ends_the_episode() {
    let (runtime, set, sim) = setup(40);
    let mut env = env(&runtime, &set, &sim, 0);
    let obs = env.reset().unwrap();
    let e = &set.episodes[0];
    assert_eq!(obs.step, 0);
    assert_eq!([obs.pose.position.x, obs.pose.position.y, obs.pose.position.z], e.start_position);
    for (i, v) in obs.views.iter().enumerate() {
        assert_eq!(v.view, ViewLabel::ALL[i]);
        assert_eq!((v.rgb.width(), v.rgb.height(), v.depth.width()), (96, 72, 96));
    }
    let privileged = obs.privileged.as_ref().unwrap();
    let seen: Vec<&str> = privileged.semantic[0]
        .as_slice()
        .iter()
        .filter_map(|&id| privileged.category_of(id))
        .collect();
    assert!(!seen.is_empty(), "the first view shows something");
    // d* is measured live at reset and agrees with the file's ground truth.
    let d_star = env.distance_to_goal().unwrap();
    assert!((d_star - e.info.geodesic_distance).abs() < 1e-6, "{d_star} vs {:?}", e.info);
    let out = env.step(&Action::Stop).unwrap();
    assert!(out.done && out.motion.is_none());
    let m = env.metrics().unwrap();
    assert!(m.stop_called && !m.success, "stopping at the start, ≥ 1 m away, fails");
    assert_eq!((m.spl, m.path_length), (0.0, 0.0));
    assert!(env.step(&Action::Stop).is_err(), "no step after the end");
}

#[test]
fn the_step_limit_ends_the_episode_as_a_failure() {
    let (runtime, set, sim) = setup(3);
    let mut env = env(&runtime, &set, &sim, 1);
    assert!(env.step(&Action::Stop).is_err(), "no step before reset");
    env.reset().unwrap();
    let spin = Action::Move(PolarAction::new(0.0, 1.0).unwrap());
    assert!(!env.step(&spin).unwrap().done);
    assert!(!env.step(&spin).unwrap().done);
    assert!(env.step(&spin).unwrap().done);
    let m = env.metrics().unwrap();
    assert!(!m.stop_called && !m.success);
    // A bad action is refused with its field.
    let mut env2 = self::env(&runtime, &set, &sim, 1);
    env2.reset().unwrap();
    let err = env2.step(&Action::Move(PolarAction { r_m: f64::NAN, theta_rad: 0.0 })).unwrap_err();
    assert!(err.to_string().contains("r_m must be finite"), "{err}");
}

/// Walks down the geodesic field: at each step try 24 headings 0.5 m ahead whose straight segment
/// stays on navigable cells, take the one whose endpoint is geodesically closest, and stop within
/// 0.5 m of a view point.
fn walk_to_goal(env: &mut SimEnvironment) -> rememnav_sim::EpisodeMetrics {
    let runtime = Arc::clone(env.runtime());
    let grid = runtime.grid();
    let obs = env.reset().unwrap();
    let mut pose = obs.pose;
    for _ in 0..150 {
        let d = env.distance_to_goal().unwrap();
        if d < 0.5 {
            env.step(&Action::Stop).unwrap();
            break;
        }
        let step = 0.5f64.min(d);
        let best = (0..24)
            .map(|k| f64::from(k) * std::f64::consts::TAU / 24.0)
            .filter_map(|heading| {
                let dir = rememnav_geometry::Vec3::new(heading.cos(), heading.sin(), 0.0);
                let clear = (1..=10).all(|k| {
                    let q = pose.position + dir * (step * f64::from(k) / 10.0);
                    grid.is_navigable_at(q.x, q.y)
                });
                let p = pose.position + dir * step;
                if clear { env.distance_from(&p).map(|dist| (dist, heading)) } else { None }
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        let theta = rememnav_geometry::wrap_angle(best.1 - pose.yaw_rad);
        let out = env.step(&Action::Move(PolarAction::new(step, theta).unwrap())).unwrap();
        pose = out.observation.pose;
        if out.done {
            break;
        }
    }
    env.metrics().unwrap()
}

#[test]
fn an_oracle_walking_the_geodesic_succeeds_with_high_spl() {
    let (runtime, set, sim) = setup(200);
    for i in 0..3 {
        let mut env = env(&runtime, &set, &sim, i);
        let m = walk_to_goal(&mut env);
        assert!(m.success, "episode {i}: {m:?}");
        // Greedy 0.5 m steps around corners cost a little over the geodesic: SPL stays high.
        assert!(m.spl > 0.75, "episode {i}: {m:?}");
        assert!(m.spl <= 1.0 && m.soft_spl > 0.0 && m.soft_spl <= 1.0, "{m:?}");
        eprintln!(
            "episode {i}: d* {:.2} m, path {:.2} m, SPL {:.3}",
            m.start_distance.unwrap(),
            m.path_length,
            m.spl
        );
    }
}

#[test]
fn same_actions_give_identical_observations() {
    let (runtime, set, sim) = setup(40);
    let actions = [
        Action::Move(PolarAction::new(0.8, 0.4).unwrap()),
        Action::Move(PolarAction::new(1.7, -1.2).unwrap()),
        Action::Move(PolarAction::new(0.3, 2.9).unwrap()),
    ];
    let run = || {
        let mut env = env(&runtime, &set, &sim, 2);
        let mut obs = vec![env.reset().unwrap()];
        for a in &actions {
            obs.push(env.step(a).unwrap().observation);
        }
        (obs, env.metrics().unwrap())
    };
    let (a, ma) = run();
    let (b, mb) = run();
    assert!(a == b, "observations differ between identical runs");
    assert_eq!(ma, mb);
}
