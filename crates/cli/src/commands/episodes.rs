//! `rememnav episodes generate`.

use std::collections::BTreeMap;

use anyhow::Context;
use rememnav_sim::{EpisodeConfig, EpisodeSet, SceneEpisodes, generate_episodes};

use crate::cli::EpisodesGenerateArgs;
use crate::sources::{SceneSource, scene_sources};

/// Generates the episodes of each scene on all cores, keeping the scenes' order.
pub(crate) fn generate_for(
    sources: &[SceneSource],
    config: &EpisodeConfig,
) -> anyhow::Result<Vec<SceneEpisodes>> {
    let threads = std::thread::available_parallelism()
        .map_or(1, std::num::NonZero::get)
        .min(sources.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<Option<anyhow::Result<SceneEpisodes>>> =
        (0..sources.len()).map(|_| None).collect();
    let slots = std::sync::Mutex::new(&mut results);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(source) = sources.get(i) else { break };
                    let result = source.load().and_then(|scene| {
                        generate_episodes(&source.id(), &scene, config)
                            .with_context(|| format!("generating episodes for {}", source.id()))
                    });
                    if let Ok(eps) = &result {
                        tracing::info!("{}: {} episodes", source.id(), eps.episodes.len());
                    }
                    if let Ok(mut slots) = slots.lock() {
                        slots[i] = Some(result);
                    }
                }
            });
        }
    });
    results
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(anyhow::anyhow!("a worker thread died"))))
        .collect()
}

pub(crate) fn generate(args: &EpisodesGenerateArgs) -> anyhow::Result<()> {
    let sources = scene_sources(&args.scenes)?;
    let config =
        EpisodeConfig { per_scene: args.per_scene, seed: args.seed, ..EpisodeConfig::default() };
    let started = std::time::Instant::now();
    let per_scene = generate_for(&sources, &config)?;
    let set = EpisodeSet::from_scenes(per_scene);
    set.save(&args.out)?;
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for e in &set.episodes {
        *counts.entry(e.object_category.as_str()).or_default() += 1;
    }
    let breakdown: Vec<String> = counts.iter().map(|(c, n)| format!("{c} {n}")).collect();
    tracing::info!(
        "wrote {} episodes over {} scenes ({}) in {:.1} s to {}",
        set.episodes.len(),
        sources.len(),
        breakdown.join(", "),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}
