//! One ReMemNav decision step with the oracle backends, rendering excluded (issue target:
//! ≤ 10 ms on the 2-core machine): navigability masks, rays, proposer, panorama and arrow
//! drawing, trigger and retrieval, and the oracle answers. Prints the per-module breakdown.
//!
//! `cargo bench -p rememnav-agent --bench decision_step`

#![allow(clippy::unwrap_used, reason = "benchmark set-up: a failure is a broken benchmark")]

use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use rememnav_agent::oracle::{OracleConfig, OracleReasoner, OracleTagger};
use rememnav_agent::{Agent, AgentConfig, ModuleTimings, Reasoner, Tagger, run_episode};
use rememnav_geometry::Observation;
use rememnav_sim::{SceneRuntime, SimConfig, SimEnvironment, builtin};

/// Observations at most this many per episode are kept (each holds six 640×480 RGB-D-semantic
/// views, about 20 MB).
const MAX_OBSERVATIONS: usize = 8;

fn agent() -> Agent {
    let oracle = OracleConfig::default();
    let reasoner: Arc<dyn Reasoner> = Arc::new(OracleReasoner::new(oracle).unwrap());
    let tagger: Arc<dyn Tagger> = Arc::new(OracleTagger::new(oracle).unwrap());
    Agent::new(AgentConfig::default(), reasoner, Some(tagger)).unwrap()
}

/// The observation sequences of four episodes of built-in house 1 at the paper's 640×480.
fn sequences(rt: &tokio::runtime::Runtime) -> Vec<(String, Vec<Observation>)> {
    let seed = builtin::SCENE_SEEDS[0];
    let scene = Arc::new(builtin::scene(seed).unwrap());
    let episodes = builtin::episodes_of(seed, &scene).unwrap();
    let sim = SimConfig::default();
    let runtime = Arc::new(SceneRuntime::new(scene, &sim).unwrap());
    let mut agent = agent();
    episodes.episodes[..4]
        .iter()
        .map(|episode| {
            let goals = &episodes.goals[&episode.object_category];
            let mut env =
                SimEnvironment::new(Arc::clone(&runtime), sim.clone(), episode.clone(), goals)
                    .unwrap();
            let mut observations = Vec::new();
            let target = episode.object_category.as_str();
            rt.block_on(run_episode(&mut agent, &mut env, target, 1, |obs, _| {
                if observations.len() < MAX_OBSERVATIONS {
                    observations.push(obs.clone());
                }
            }))
            .unwrap();
            (target.to_owned(), observations)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_current_thread().build().unwrap();
    let sequences = sequences(&rt);
    let steps: usize = sequences.iter().map(|(_, s)| s.len()).sum();
    let mut agent = agent();

    // Per-module breakdown over five replays of every sequence.
    let mut total = ModuleTimings::default();
    let mut decisions = Vec::new();
    for _ in 0..5 {
        for (target, observations) in &sequences {
            agent.reset(target, 1).unwrap();
            for obs in observations {
                let record = rt.block_on(agent.step(obs)).unwrap();
                total.accumulate(&record.timings);
                decisions.push(record.timings.decision_s);
            }
        }
    }
    decisions.sort_by(f64::total_cmp);
    let n = decisions.len() as f64;
    eprintln!(
        "decision step (oracle, 640×480, rendering excluded) over {} steps: median {:.2} ms, \
         mean {:.2} ms, max {:.2} ms (target ≤ 10 ms)",
        decisions.len(),
        decisions[decisions.len() / 2] * 1e3,
        total.decision_s / n * 1e3,
        decisions.last().copied().unwrap_or(0.0) * 1e3
    );
    for (name, seconds) in total.entries() {
        if name != "environment" && name != "decision" {
            eprintln!("  {name:<13} {:>7.3} ms/step", seconds / n * 1e3);
        }
    }

    let mut group = c.benchmark_group("agent");
    group.sample_size(20);
    group.bench_function("decision_step_oracle_640x480", |bench| {
        bench.iter(|| {
            for (target, observations) in &sequences {
                agent.reset(target, 1).unwrap();
                for obs in observations {
                    black_box(rt.block_on(agent.step(black_box(obs))).unwrap());
                }
            }
        });
    });
    group.finish();
    eprintln!("(each iteration above replays {steps} decision steps)");
}

criterion_group!(benches, bench);
criterion_main!(benches);
