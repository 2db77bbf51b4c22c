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

// Noise models (`SimConfig::noise`) in a 16 m × 16 m empty room with a chair in one corner.

mod noise {
    use std::f64::consts::PI;
    use std::sync::Arc;

    use rememnav_geometry::{
        Action, AgentPose, CameraIntrinsics, Environment, Observation, Point3, PolarAction, Real,
        wrap_angle,
    };
    use rememnav_sim::episodes::EpisodeInfo;
    use rememnav_sim::{
        Category, Episode, GoalObject, Material, NoiseConfig, SceneBuilder, SceneMeta,
        SceneRuntime, SimConfig, SimEnvironment, Texture,
    };

    const M: Material = Material::new([120, 120, 120], Texture::Paint);
    /// The room's centre: far from every wall.
    const CENTRE: [Real; 3] = [8.0, 8.0, 0.0];
    /// The chair's one view point (the runtime keeps one geodesic field per category, so every
    /// episode here has the same).
    const VIEW_POINT: [Real; 3] = [1.0, 2.0, 0.0];

    fn config(noise: NoiseConfig) -> SimConfig {
        SimConfig {
            intrinsics: CameraIntrinsics::new(16, 16, 79f64.to_radians()).unwrap(),
            max_steps: 100_000,
            noise,
            ..SimConfig::default()
        }
    }

    /// The room and its runtime, built once.
    fn runtime() -> &'static Arc<SceneRuntime> {
        static RUNTIME: std::sync::OnceLock<Arc<SceneRuntime>> = std::sync::OnceLock::new();
        RUNTIME.get_or_init(|| {
            let meta = SceneMeta { name: "open".into(), seed: None, generator: "test".into() };
            let mut b = SceneBuilder::new(meta, [16.0, 16.0, 2.5], 0.1).unwrap();
            let floor = b.add_object(Category::Floor, None);
            b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.1), Point3::new(16.0, 16.0, 0.0));
            let wall = b.add_object(Category::Wall, None);
            for (min, max) in [
                ((0.0, 0.0), (16.0, 0.1)),
                ((0.0, 15.9), (16.0, 16.0)),
                ((0.0, 0.0), (0.1, 16.0)),
                ((15.9, 0.0), (16.0, 16.0)),
            ] {
                b.fill_box(wall, M, Point3::new(min.0, min.1, 0.0), Point3::new(max.0, max.1, 2.5));
            }
            let chair = b.add_object(Category::Chair, None);
            b.fill_box(chair, M, Point3::new(1.0, 1.0, 0.0), Point3::new(1.5, 1.5, 0.9));
            let scene = Arc::new(b.finish());
            Arc::new(SceneRuntime::new(scene, &config(NoiseConfig::default())).unwrap())
        })
    }

    /// An episode `id` starting at `start` facing +X, whose goal is the chair.
    fn env(noise: NoiseConfig, id: &str, start: [Real; 3]) -> SimEnvironment {
        let episode = Episode {
            episode_id: id.to_owned(),
            scene_id: "open".to_owned(),
            start_position: start,
            start_yaw_rad: 0.0,
            start_rotation: [0.0, 0.0, 0.0, 1.0],
            object_category: Category::Chair,
            info: EpisodeInfo {
                geodesic_distance: 0.0,
                euclidean_distance: 0.0,
                closest_goal_object_id: 3,
            },
        };
        let goals = [GoalObject {
            object_id: 3,
            object_category: Category::Chair,
            room_id: None,
            position: [1.25, 1.25, 0.45],
            view_points: vec![VIEW_POINT],
        }];
        SimEnvironment::new(Arc::clone(runtime()), config(noise), episode, &goals).unwrap()
    }

    fn move_(r_m: Real, theta_rad: Real) -> Action {
        Action::Move(PolarAction::new(r_m, theta_rad).unwrap())
    }

    /// The observations and true poses of `actions` from reset.
    fn run(env: &mut SimEnvironment, actions: &[Action]) -> Vec<(Observation, AgentPose)> {
        let mut out = vec![(env.reset().unwrap(), env.true_pose().unwrap())];
        for a in actions {
            out.push((env.step(a).unwrap().observation, env.true_pose().unwrap()));
        }
        out
    }

    fn walk() -> Vec<Action> {
        vec![move_(0.5, 0.3), move_(1.0, -2.0), move_(0.0, 1.0), move_(0.7, 4.0), move_(0.3, 0.0)]
    }

    #[test]
    fn zero_noise_is_the_noise_free_simulator_bit_for_bit() {
        let actions = walk();
        let mut plain = env(NoiseConfig::default(), "z", CENTRE);
        let seeded = NoiseConfig { seed: 99, ..NoiseConfig::default() };
        let mut zero = env(seeded, "z", CENTRE);
        let a = run(&mut plain, &actions);
        let b = run(&mut zero, &actions);
        // What the simulator did before the noise models: chain the motion model's moves.
        let mut pose = a[0].1;
        for (i, action) in actions.iter().enumerate() {
            let Action::Move(polar) = action else { unreachable!() };
            pose = runtime().motion().execute(&pose, polar).pose;
            assert_eq!(a[i + 1].1, pose, "step {}", i + 1);
        }
        for ((oa, pa), (ob, pb)) in a.iter().zip(&b) {
            assert_eq!((oa.pose, pa), (ob.pose, pb));
            assert_eq!(oa.pose, *pa, "without drift the observation carries the true pose");
            for (va, vb) in oa.views.iter().zip(&ob.views) {
                assert_eq!(va.depth, vb.depth);
                assert_eq!(va.rgb.get(), vb.rgb.get());
            }
        }
        assert_eq!(plain.metrics(), zero.metrics());
    }

    #[test]
    fn executed_moves_in_the_open_have_the_configured_mean_and_spread() {
        let (r_std, theta_std, slip_std) = (0.05, 0.1, 0.02);
        let mut noise = NoiseConfig::default();
        noise.actuation.r_std_m = r_std;
        noise.actuation.theta_std_rad = theta_std;
        noise.actuation.heading_slip_std_rad = slip_std;
        let mut env = env(noise, "actuation", CENTRE);
        env.reset().unwrap();
        // Back and forth: 0.5 m after turning around, 600 times, far from every wall.
        let (n, r) = (600, 0.5);
        let (mut dr, mut dtheta, mut slip) = (vec![], vec![], vec![]);
        for _ in 0..n {
            let before = env.true_pose().unwrap();
            let out = env.step(&move_(r, PI)).unwrap();
            let after = env.true_pose().unwrap();
            let motion = out.motion.unwrap();
            assert_eq!(motion.collisions, 0, "the open room has nothing in the way");
            let d = motion.displacement;
            let heading = d.y.atan2(d.x);
            dr.push(d.xy().norm() - r);
            dtheta.push(wrap_angle(heading - before.yaw_rad - PI));
            slip.push(wrap_angle(after.yaw_rad - heading));
        }
        let stats = |xs: &[Real]| {
            let m = xs.iter().sum::<Real>() / xs.len() as Real;
            let v = xs.iter().map(|x| (x - m).powi(2)).sum::<Real>() / (xs.len() - 1) as Real;
            (m, v.sqrt())
        };
        let n = Real::from(n);
        for (what, xs, std) in
            [("r", &dr, r_std), ("theta", &dtheta, theta_std), ("slip", &slip, slip_std)]
        {
            let (m, s) = stats(xs);
            // The motion model's sub-steps round the distance by far less than the tolerance.
            assert!(m.abs() < 5.0 * std / n.sqrt(), "{what}: mean {m}");
            assert!((s - std).abs() < 5.0 * std / (2.0 * n).sqrt(), "{what}: std {s}");
        }
    }

    #[test]
    fn drift_moves_the_observed_pose_but_the_true_pose_is_rendered_and_scored() {
        let mut drift = NoiseConfig::default();
        drift.odometry.xy_std_m_per_sqrt_m = 0.05;
        drift.odometry.yaw_bias_rad_per_m = 1.0;
        assert!(drift.odometry_active());
        // Start 0.8 m from the view point: within the 1 m success distance. Walking there and
        // back twice, the bias alone puts the belief about (1.05, −0.6) m off the truth, about
        // 1.9 m from the view point.
        let start = [1.8, 2.0, 0.0];
        let actions = [move_(1.5, 0.0), move_(1.5, PI), move_(1.0, PI), move_(1.0, PI)];
        let mut clean = env(NoiseConfig::default(), "o", start);
        let mut noisy = env(drift, "o", start);
        let a = run(&mut clean, &actions);
        let b = run(&mut noisy, &actions);
        assert_eq!(b[0].0.pose, b[0].1, "the belief starts at the true pose");
        for ((oa, pa), (ob, pb)) in a.iter().zip(&b) {
            assert_eq!(pa, pb, "odometry does not move the body");
            for (va, vb) in oa.views.iter().zip(&ob.views) {
                assert_eq!(va.depth, vb.depth, "the views are rendered at the true pose");
            }
        }
        let (last, truth) = b.last().unwrap();
        let off = (last.pose.position - truth.position).xy().norm();
        // Scored at the believed pose, the episode would fail.
        let believed_distance = noisy.distance_from(&last.pose.position);
        assert!(believed_distance.is_none_or(|d| d > 1.0), "{believed_distance:?}, {off} m off");
        assert_eq!(noisy.believed_pose(), Some(last.pose));
        // The step's displacement is the measured one: no ground truth leaks through it.
        let before = noisy.believed_pose().unwrap().position;
        let out = noisy.step(&move_(0.5, PI)).unwrap();
        let after = out.observation.pose.position;
        assert_eq!(out.motion.unwrap().displacement, after - before);
        noisy.step(&move_(0.5, PI)).unwrap();
        for _ in 0..2 {
            clean.step(&move_(0.5, PI)).unwrap();
        }
        let truth = noisy.true_pose().unwrap();
        assert!((truth.position - Point3::from(start)).norm() < 1e-3, "back at the start");
        assert_eq!(noisy.pose(), noisy.true_pose());
        noisy.step(&Action::Stop).unwrap();
        let m = noisy.metrics().unwrap();
        assert!(m.success, "scored at the true pose, {off} m from the believed one: {m:?}");
        assert_eq!(m, {
            clean.step(&Action::Stop).unwrap();
            clean.metrics().unwrap()
        });
        assert_eq!(noisy.distance_to_goal(), noisy.distance_from(&truth.position));
        // Reset restarts the streams: the same episode drifts the same way.
        assert_eq!(run(&mut noisy, &actions).last().unwrap().0.pose, last.pose);
    }

    #[test]
    fn depth_noise_touches_depth_only_and_is_reproducible() {
        let mut noise = NoiseConfig::default();
        noise.depth.std_m_at_1m = 0.02;
        noise.depth.dropout_fraction = 0.2;
        let actions = walk();
        let a = run(&mut env(NoiseConfig::default(), "d", CENTRE), &actions);
        let b = run(&mut env(noise, "d", CENTRE), &actions);
        let c = run(&mut env(noise, "d", CENTRE), &actions);
        let (mut valid, mut dropped) = (0usize, 0usize);
        for (((oa, pa), (ob, pb)), (oc, _)) in a.iter().zip(&b).zip(&c) {
            assert_eq!((pa, oa.pose), (pb, ob.pose), "depth noise moves nothing");
            assert_eq!(oa.privileged, ob.privileged, "semantics untouched");
            for ((va, vb), vc) in oa.views.iter().zip(&ob.views).zip(&oc.views) {
                assert_eq!(va.rgb.get(), vb.rgb.get(), "colour untouched");
                assert_eq!(vb.depth, vc.depth, "same seed, same depth");
                for (&z, &zn) in va.depth.as_slice().iter().zip(vb.depth.as_slice()) {
                    if z == 0.0 {
                        assert_eq!(zn, 0.0, "no return stays no return");
                        continue;
                    }
                    valid += 1;
                    if zn == 0.0 {
                        dropped += 1;
                    } else {
                        // Well within 6σ of σ(z) = 0.02·z² (the draw's tails stop at ±6σ).
                        let sigma = 0.02 * Real::from(z).powi(2);
                        assert!((Real::from(zn) - Real::from(z)).abs() <= 6.0 * sigma + 1e-5);
                    }
                }
            }
        }
        assert_ne!(a[1].0.views[0].depth, b[1].0.views[0].depth);
        let p = dropped as Real / valid as Real;
        let se = (0.2 * 0.8 / valid as Real).sqrt();
        assert!((p - 0.2).abs() < 5.0 * se, "dropout {p} of {valid}");
    }
}
