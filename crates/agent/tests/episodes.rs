//! The whole agent in the simulator with the oracle backends: noise off succeeds, and each
//! ablation moves its metric the way the paper says. Every test prints its numbers.

#![allow(clippy::unwrap_used, reason = "test code: a failed unwrap is a failed test")]

use std::sync::{Arc, OnceLock};

use rememnav_agent::oracle::{OracleConfig, OracleNoise, OracleReasoner, OracleTagger};
use rememnav_agent::{Agent, AgentConfig, EpisodeStats, Reasoner, Tagger, run_episode};
use rememnav_geometry::CameraIntrinsics;
use rememnav_sim::{Episode, GoalObject, SceneRuntime, SimConfig, SimEnvironment, builtin};

/// One episode ready to run.
struct Case {
    runtime: Arc<SceneRuntime>,
    episode: Episode,
    goals: Vec<GoalObject>,
}

fn sim_config() -> SimConfig {
    SimConfig {
        intrinsics: CameraIntrinsics::new(160, 120, 79f64.to_radians()).unwrap(),
        ..SimConfig::default()
    }
}

/// The first `per_house` built-in episodes of houses 1..=`houses`, built once.
fn cases(houses: u64, per_house: usize) -> Vec<&'static Case> {
    static ALL: OnceLock<Vec<Vec<Case>>> = OnceLock::new();
    let all = ALL.get_or_init(|| {
        builtin::SCENE_SEEDS[..6]
            .iter()
            .map(|&seed| {
                let scene = Arc::new(builtin::scene(seed).unwrap());
                let mut config = builtin::episode_config();
                config.per_scene = 12;
                let eps =
                    rememnav_sim::generate_episodes(&builtin::scene_id(seed), &scene, &config)
                        .unwrap();
                let runtime = Arc::new(SceneRuntime::new(scene, &sim_config()).unwrap());
                eps.episodes
                    .iter()
                    .map(|e| Case {
                        runtime: Arc::clone(&runtime),
                        episode: e.clone(),
                        goals: eps.goals[&e.object_category].clone(),
                    })
                    .collect()
            })
            .collect()
    });
    all[..houses as usize].iter().flat_map(|h| h.iter().take(per_house)).collect()
}

/// What one episode gave.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    success: bool,
    spl: f64,
    stopped: bool,
    stats: EpisodeStats,
}

/// Totals over a set of episodes.
#[derive(Debug, Default)]
struct Totals {
    episodes: u32,
    successes: u32,
    spl: f64,
    false_stops: u32,
    revisits: u32,
    steps: u32,
    claims: u32,
    rejected: u32,
    corrections: u32,
}

impl Totals {
    fn of(outcomes: &[Outcome]) -> Self {
        let mut t = Self::default();
        for o in outcomes {
            t.episodes += 1;
            t.successes += u32::from(o.success);
            t.spl += o.spl;
            t.false_stops += u32::from(o.stopped && !o.success);
            t.revisits += o.stats.revisits;
            t.steps += o.stats.steps;
            t.claims += o.stats.target_claims;
            t.rejected += o.stats.claims_rejected;
            t.corrections += o.stats.corrections;
        }
        t
    }
    fn sr(&self) -> f64 {
        f64::from(self.successes) / f64::from(self.episodes)
    }
    fn line(&self, name: &str) -> String {
        format!(
            "{name:<28} SR {:.3}  SPL {:.3}  false stops {:>3}  revisits {:>4}  steps {:>5}  \
             claims {:>4} (rejected {:>3})  corrections {:>4}",
            self.sr(),
            self.spl / f64::from(self.episodes),
            self.false_stops,
            self.revisits,
            self.steps,
            self.claims,
            self.rejected,
            self.corrections
        )
    }
}

fn run(config: AgentConfig, oracle: &OracleConfig, cases: &[&Case]) -> Vec<Outcome> {
    let reasoner: Arc<dyn Reasoner> = Arc::new(OracleReasoner::new(*oracle).unwrap());
    let tagger: Option<Arc<dyn Tagger>> = config
        .modules
        .semantic_grounding
        .then(|| Arc::new(OracleTagger::new(*oracle).unwrap()) as Arc<dyn Tagger>);
    let mut agent = Agent::new(config, reasoner, tagger).unwrap();
    let runtime = tokio::runtime::Builder::new_current_thread().build().unwrap();
    cases
        .iter()
        .enumerate()
        .map(|(i, case)| {
            let mut env = SimEnvironment::new(
                Arc::clone(&case.runtime),
                sim_config(),
                case.episode.clone(),
                &case.goals,
            )
            .unwrap();
            let target = case.episode.object_category.as_str();
            let run = runtime
                .block_on(run_episode(&mut agent, &mut env, target, i as u64, |_, _| {}))
                .unwrap();
            let metrics = env.metrics().unwrap();
            Outcome {
                success: metrics.success,
                spl: metrics.spl,
                stopped: metrics.stop_called,
                stats: EpisodeStats::of(&run.records),
            }
        })
        .collect()
}

#[test]
fn with_noise_off_the_agent_succeeds_on_most_episodes() {
    // With a perfect oracle the loop must work end to end. The paper's default leaves rays
    // unclipped at low obstacles (tables, stands: the floor mask sees under them), so approach
    // arrows can end under furniture the body cannot enter and some approaches never get within
    // d_stop of their estimates; clipping rays there (`sampling.clip_to_obstacles`, off by
    // default, `docs/paper-fidelity.md` § 7) removes most of those failures. Both are printed;
    // the exact outcomes are pinned by tests/regression.rs.
    let cases = cases(3, 5);
    let oracle = OracleConfig { noise: OracleNoise::none(), ..OracleConfig::default() };
    let paper = Totals::of(&run(AgentConfig::default(), &oracle, &cases));
    println!("{}", paper.line("noise off, full agent"));
    let mut clipped = AgentConfig::default();
    clipped.sampling.clip_to_obstacles = true;
    let clipped = Totals::of(&run(clipped, &oracle, &cases));
    println!("{}", clipped.line("noise off, clipped rays"));
    assert!(clipped.sr() >= 0.8, "{}", clipped.line("noise off, clipped rays"));
    assert!(paper.sr() >= 0.7, "{}", paper.line("noise off"));
}

/// The ablation set: 48 episodes of six houses, default look-alike noise.
fn ablation_cases() -> Vec<&'static Case> {
    cases(6, 8)
}

/// `config` on the ablation set.
fn ablation(config: AgentConfig) -> Totals {
    Totals::of(&run(config, &OracleConfig::default(), &ablation_cases()))
}

/// The full agent on the ablation set, run once for every ablation test.
fn full_agent() -> &'static Totals {
    static FULL: OnceLock<Totals> = OnceLock::new();
    FULL.get_or_init(|| ablation(AgentConfig::default()))
}

#[test]
fn without_target_verification_look_alikes_cause_false_stops() {
    let mut config = AgentConfig::default();
    config.modules.target_verification = false;
    let (full, ablated) = (full_agent(), ablation(config));
    println!("{}", full.line("look-alike noise, full"));
    println!("{}", ablated.line("w/o target verification"));
    assert!(ablated.false_stops > full.false_stops, "false stops must rise without verification");
    assert!(ablated.sr() < full.sr(), "SR must fall without verification");
}

#[test]
fn without_memory_correction_the_agent_revisits_more() {
    let mut config = AgentConfig::default();
    config.modules.memory_correction = false;
    let (full, ablated) = (full_agent(), ablation(config));
    println!("{}", full.line("look-alike noise, full"));
    println!("{}", ablated.line("w/o memory correction"));
    assert!(full.corrections > 0, "the trigger must fire in the full agent");
    assert!(ablated.revisits > full.revisits, "revisits must rise without memory correction");
}

#[test]
fn the_same_seed_gives_identical_step_records() {
    let case = cases(1, 1)[0];
    let oracle = OracleConfig::default();
    let records = || {
        let reasoner: Arc<dyn Reasoner> = Arc::new(OracleReasoner::new(oracle).unwrap());
        let tagger: Arc<dyn Tagger> = Arc::new(OracleTagger::new(oracle).unwrap());
        let mut agent = Agent::new(AgentConfig::default(), reasoner, Some(tagger)).unwrap();
        let mut env = SimEnvironment::new(
            Arc::clone(&case.runtime),
            sim_config(),
            case.episode.clone(),
            &case.goals,
        )
        .unwrap();
        let runtime = tokio::runtime::Builder::new_current_thread().build().unwrap();
        let run = runtime
            .block_on(run_episode(
                &mut agent,
                &mut env,
                case.episode.object_category.as_str(),
                11,
                |_, _| {},
            ))
            .unwrap();
        run.records.iter().map(rememnav_agent::StepRecord::without_timings).collect::<Vec<_>>()
    };
    let (a, b) = (records(), records());
    assert!(!a.is_empty());
    assert_eq!(a, b);
    // And the serialised form, bit for bit.
    assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap());
}

/// One episode of `case` under `noise`: the memory nodes' stored positions and the true
/// positions at their steps.
fn memory_against_truth(
    case: &Case,
    noise: rememnav_sim::NoiseConfig,
) -> Vec<(rememnav_geometry::Point3, rememnav_geometry::Point3)> {
    let oracle = OracleConfig::default();
    let reasoner: Arc<dyn Reasoner> = Arc::new(OracleReasoner::new(oracle).unwrap());
    let tagger: Arc<dyn Tagger> = Arc::new(OracleTagger::new(oracle).unwrap());
    let mut agent = Agent::new(AgentConfig::default(), reasoner, Some(tagger)).unwrap();
    let config = SimConfig { noise, ..sim_config() };
    let mut env =
        SimEnvironment::new(Arc::clone(&case.runtime), config, case.episode.clone(), &case.goals)
            .unwrap();
    let runtime = tokio::runtime::Builder::new_current_thread().build().unwrap();
    let target = case.episode.object_category.as_str();
    let run = runtime.block_on(run_episode(&mut agent, &mut env, target, 0, |_, _| {})).unwrap();
    let expected = if noise.odometry_active() {
        rememnav_geometry::PoseSource::Odometry
    } else {
        rememnav_geometry::PoseSource::GroundTruth
    };
    assert!(run.records.iter().all(|r| r.pose_source == expected));
    let truth = env.true_path();
    agent
        .memory()
        .iter()
        .map(|node| {
            // A node stores the pose of the observation it was made from: the believed one.
            let record = run.records.iter().find(|r| r.step == node.step).unwrap();
            assert_eq!(node.position, record.pose.position);
            (node.position, truth[node.step as usize])
        })
        .collect()
}

#[test]
fn odometry_drift_moves_the_memory_nodes_off_the_true_path() {
    let case = cases(1, 3)[2];
    let clean = memory_against_truth(case, rememnav_sim::NoiseConfig::default());
    assert!(clean.len() >= 5, "a long enough episode: {} nodes", clean.len());
    assert!(
        clean.iter().all(|(stored, truth)| stored == truth),
        "without drift nodes are the truth"
    );

    let mut noise = rememnav_sim::NoiseConfig::default();
    noise.odometry.xy_std_m_per_sqrt_m = 0.2;
    noise.odometry.yaw_std_rad_per_sqrt_rad = 0.2;
    let drifted = memory_against_truth(case, noise);
    let errors: Vec<f64> = drifted.iter().map(|(s, t)| (*s - *t).xy().norm()).collect();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let max = errors.iter().copied().fold(0.0, f64::max);
    println!("{} nodes, stored − true position: mean {mean:.3} m, max {max:.3} m", errors.len());
    assert!(mean > 0.1 && max > 0.2, "drift visibly moves the stored positions: {errors:?}");
}
