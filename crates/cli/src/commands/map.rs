//! `rememnav map`: a top-down map of a scene, optionally with an episode's targets and start.

use anyhow::{Context, bail};
use rememnav_geometry::{AgentPose, Point3};
use rememnav_sim::map::{MapLayers, draw_map};
use rememnav_sim::{EpisodeSet, NavGrid, NavGridConfig};

use crate::cli::MapArgs;
use crate::output;
use crate::sources::SceneSource;

pub(crate) fn run(args: &MapArgs) -> anyhow::Result<()> {
    if !(args.scale.is_finite() && args.scale > 0.0 && args.scale <= 200.0) {
        bail!("--scale must be in (0, 200] pixels per metre, got {:?}", args.scale);
    }
    let source = SceneSource::parse(&args.scene)?;
    let scene = source.load()?;
    let grid = NavGrid::from_scene(&scene, &NavGridConfig::default())?;
    let set = args.episode.as_deref().map(EpisodeSet::load).transpose()?;
    let episode = match (&set, &args.id) {
        (Some(set), Some(id)) => {
            let e = set
                .episodes
                .iter()
                .find(|e| &e.episode_id == id)
                .with_context(|| format!("no episode with id {id:?} in the episode file"))?;
            if e.scene_id != source.id() {
                bail!(
                    "episode {id:?} is in scene {:?}, but --scene is {:?}",
                    e.scene_id,
                    source.id()
                );
            }
            Some(e)
        }
        (Some(set), None) => set.episodes.iter().find(|e| e.scene_id == source.id()),
        _ => None,
    };
    let targets = match (&set, episode) {
        (Some(set), Some(e)) => set.goals_of(e).unwrap_or(&[]),
        _ => &[],
    };
    let start = episode
        .map(|e| {
            let [x, y, z] = e.start_position;
            AgentPose::new(Point3::new(x, y, z), e.start_yaw_rad)
        })
        .transpose()?;
    let layers = MapLayers { navgrid: Some(&grid), targets, start, ..MapLayers::default() };
    let img = draw_map(&scene, args.scale, &layers);
    let png = output::rgb_png(&img)?;
    rememnav_sim::format::write_atomically(&args.out, &png)?;
    match episode {
        Some(e) => tracing::info!(
            "wrote the map of {} with episode {} ({}) to {}",
            source.id(),
            e.episode_id,
            e.object_category,
            args.out.display()
        ),
        None => tracing::info!("wrote the map of {} to {}", source.id(), args.out.display()),
    }
    Ok(())
}
