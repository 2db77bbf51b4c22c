//! `rememnav bench decision` and `rememnav bench eval`: the agent's decision step without
//! rendering, and a whole evaluation.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use rememnav_agent::oracle::{OracleConfig, OracleReasoner, OracleTagger};
use rememnav_agent::{Agent, AgentConfig, ModuleTimings, Reasoner, Tagger, run_episode};
use rememnav_geometry::Observation;
use rememnav_sim::{SceneRuntime, SimConfig, SimEnvironment, builtin};

use crate::cli::{BenchDecisionArgs, BenchEvalArgs};

fn oracle_agent() -> anyhow::Result<Agent> {
    let oracle = OracleConfig::default();
    let reasoner: Arc<dyn Reasoner> = Arc::new(OracleReasoner::new(oracle)?);
    let tagger: Arc<dyn Tagger> = Arc::new(OracleTagger::new(oracle)?);
    Ok(Agent::new(AgentConfig::default(), reasoner, Some(tagger))?)
}

/// One decision step with the oracle backends at 640×480, rendering excluded: the observations
/// of the first episodes of built-in house 1 are recorded once, then replayed.
pub(crate) fn decision(args: &BenchDecisionArgs) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread().build()?;
    let seed = builtin::SCENE_SEEDS[0];
    let scene = Arc::new(builtin::scene(seed)?);
    let episodes = builtin::episodes_of(seed, &scene)?;
    let sim = SimConfig::default();
    let runtime = Arc::new(SceneRuntime::new(scene, &sim)?);
    let mut agent = oracle_agent()?;
    let mut sequences: Vec<(String, Vec<Observation>)> = Vec::new();
    for episode in episodes.episodes.iter().take(args.episodes.max(1)) {
        let goals = episodes
            .goals
            .get(&episode.object_category)
            .context("a built-in episode without goals")?;
        let mut env =
            SimEnvironment::new(Arc::clone(&runtime), sim.clone(), episode.clone(), goals)?;
        let target = episode.object_category.as_str();
        let mut observations = Vec::new();
        rt.block_on(run_episode(&mut agent, &mut env, target, 1, |obs, _| {
            if observations.len() < args.steps_per_episode {
                observations.push(obs.clone());
            }
        }))?;
        sequences.push((target.to_owned(), observations));
    }
    let mut total = ModuleTimings::default();
    let mut decisions = Vec::new();
    for _ in 0..args.repeats.max(1) {
        for (target, observations) in &sequences {
            agent.reset(target, 1)?;
            for obs in observations {
                let record = rt.block_on(agent.step(obs))?;
                total.accumulate(&record.timings);
                decisions.push(record.timings.decision_s);
            }
        }
    }
    anyhow::ensure!(!decisions.is_empty(), "no decision steps were recorded");
    decisions.sort_by(f64::total_cmp);
    let n = decisions.len() as f64;
    let at = |q: f64| rememnav_geometry::percentile_sorted(&decisions, q) * 1e3;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "decision_step_ms (oracle, 640×480, rendering excluded, {} steps) median {:.2} mean {:.2} \
         p95 {:.2} max {:.2}",
        decisions.len(),
        at(0.5),
        total.decision_s / n * 1e3,
        at(0.95),
        at(1.0)
    );
    for (name, seconds) in total.entries() {
        if name != "environment" && name != "decision" {
            let _ = writeln!(out, "  {name:<13} {:>7.3} ms/step", seconds / n * 1e3);
        }
    }
    std::io::stdout().lock().write_all(out.as_bytes()).context("writing to stdout")?;
    Ok(())
}

/// Peak resident memory of a running process (`VmHWM`, Linux), in MiB.
fn peak_rss_mib(pid: u32) -> Option<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn dir_size(path: &Path) -> u64 {
    std::fs::read_dir(path).map_or(0, |entries| {
        entries.filter_map(Result::ok).filter_map(|e| e.metadata().ok()).map(|m| m.len()).sum()
    })
}

/// A whole `rememnav eval` in a child process: wall time, episodes per second, peak memory, and
/// the recordings' size when `--record` is given.
pub(crate) fn eval(args: &BenchEvalArgs) -> anyhow::Result<()> {
    let exe = std::env::current_exe().context("locating the rememnav executable")?;
    let dir = tempfile::tempdir().context("creating a temporary run directory")?;
    let out_dir = dir.path().join("run");
    let mut command = Command::new(exe);
    command.args(["eval", "--quiet", "--json", "--no-maps"]);
    command.args(["--limit", &args.limit.to_string()]);
    command.arg(if args.record { "--record" } else { "--no-record" });
    if let Some(n) = args.concurrency {
        command.args(["--concurrency", &n.to_string()]);
    }
    if args.live {
        command.args(["--live", "127.0.0.1:0"]);
    }
    command.arg("--out").arg(&out_dir);
    command.stdout(std::process::Stdio::piped());
    let began = Instant::now();
    let mut child = command.spawn().context("starting rememnav eval")?;
    let pid = child.id();
    let mut peak: Option<f64> = None;
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if let Some(now) = peak_rss_mib(pid) {
            peak = Some(peak.map_or(now, |p| p.max(now)));
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let wall = began.elapsed().as_secs_f64();
    anyhow::ensure!(status.success(), "rememnav eval failed ({status})");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join("summary.json")).context("reading summary.json")?,
    )?;
    let episodes = summary["episodes"].as_u64().unwrap_or(0);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "eval_wall_s ({episodes} built-in episodes, oracle, 640×480, recordings {}, live view {}, \
         maps off) {wall:.1} ({:.1} episodes/s), SR {:.3}, peak memory {}",
        if args.record { "on" } else { "off" },
        if args.live { "on, no client" } else { "off" },
        episodes as f64 / wall,
        summary["sr"].as_f64().unwrap_or(f64::NAN),
        peak.map_or_else(|| "unknown".to_owned(), |p| format!("{p:.0} MiB"))
    );
    if args.record && episodes > 0 {
        let bytes = dir_size(&out_dir.join("recordings"));
        let _ = writeln!(
            out,
            "recording_mib_per_episode {:.2}",
            bytes as f64 / episodes as f64 / (1024.0 * 1024.0)
        );
    }
    std::io::stdout().lock().write_all(out.as_bytes()).context("writing to stdout")?;
    Ok(())
}
