//! `maps/<episode_id>.png`: the scene from above with the episode's targets, start, true
//! trajectory (and, under odometry drift, the believed one), memory nodes, trigger hits and goal
//! estimates. Memory nodes, trigger hits and goal estimates are where the agent believed they
//! were: what its memory holds.

use std::path::Path;

use rememnav_agent::StepRecord;
use rememnav_geometry::{Action, Point3, PoseSource};
use rememnav_sim::map::{MapLayers, draw_map};
use rememnav_sim::{GoalObject, SceneRuntime};

use crate::output;

/// Pixels per metre of the maps.
const MAP_SCALE: f64 = 30.0;

/// Draws and writes the map of one finished episode: `true_path` is where the body was at each
/// observation (the final one's included), `believed_final` the final observation's pose.
pub(crate) fn write_map(
    path: &Path,
    runtime: &SceneRuntime,
    goals: &[GoalObject],
    records: &[StepRecord],
    true_path: &[Point3],
    believed_final: Point3,
) -> anyhow::Result<()> {
    let believed: Vec<Point3> = if records.iter().any(|r| r.pose_source != PoseSource::GroundTruth)
    {
        records.iter().map(|r| r.pose.position).chain([believed_final]).collect()
    } else {
        Vec::new()
    };
    let goal_estimates: Vec<Point3> = records.iter().filter_map(|r| r.goal_estimate).collect();
    // Memory stores the position of every non-stop step, keeping the last `memory_len`.
    let stored: Vec<&StepRecord> = records.iter().filter(|r| r.action != Action::Stop).collect();
    let kept = records.last().map_or(0, |r| r.memory_len).min(stored.len());
    let memory_nodes: Vec<Point3> =
        stored[stored.len() - kept..].iter().map(|r| r.pose.position).collect();
    let mut trigger_hits: Vec<Point3> = Vec::new();
    for r in records {
        for hit in r.trigger.iter().flat_map(|t| &t.hits) {
            if let Some(node) = records.iter().find(|n| n.step == hit.step) {
                trigger_hits.push(node.pose.position);
            }
        }
    }
    let layers = MapLayers {
        navgrid: Some(runtime.grid()),
        targets: goals,
        start: records.first().map(|r| r.pose),
        trajectory: true_path,
        believed_trajectory: &believed,
        goal_estimates: &goal_estimates,
        memory_nodes: &memory_nodes,
        trigger_hits: &trigger_hits,
    };
    let img = draw_map(runtime.scene(), MAP_SCALE, &layers);
    rememnav_sim::format::write_atomically(path, &output::rgb_png(&img)?)?;
    Ok(())
}
