//! The episodes of a run: the built-in set (houses generated lazily, only as many as the subset
//! needs) or an episode file, filtered by category and scene and cut at `--limit`; and the
//! scenes they run in, each built once into a shared [`SceneRuntime`].

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

use anyhow::{Context, bail};
use rememnav_sim::{
    Episode, EpisodeSet, GoalObject, Scene, SceneEpisodes, SceneRuntime, SimConfig, builtin,
};

use super::settings::{EpisodeSource, EvalSettings, Subset};
use crate::sources::SceneSource;

/// One episode of the run, at its place in the run's order.
#[derive(Debug, Clone)]
pub(crate) struct EvalEpisode {
    /// Position in the selection (the order of `episodes.jsonl` once sorted).
    pub index: usize,
    pub episode: Episode,
    /// The instances of the target category in the scene.
    pub goals: Arc<[GoalObject]>,
}

struct SceneEntry {
    source: SceneSource,
    /// Already generated (built-in houses, whose episodes needed the scene).
    preloaded: Mutex<Option<Arc<Scene>>>,
    runtime: OnceLock<Result<Arc<SceneRuntime>, String>>,
}

/// The scenes of a run, each loaded and built on first use and shared by every worker.
pub(crate) struct SceneTable {
    entries: BTreeMap<String, SceneEntry>,
    sim: SimConfig,
}

impl SceneTable {
    /// The runtime of `scene_id`, built once (concurrent callers wait for the first).
    pub(crate) fn runtime(&self, scene_id: &str) -> anyhow::Result<Arc<SceneRuntime>> {
        let entry =
            self.entries.get(scene_id).with_context(|| format!("unknown scene {scene_id:?}"))?;
        let built = entry.runtime.get_or_init(|| {
            let preloaded = entry.preloaded.lock().ok().and_then(|mut s| s.take());
            let scene = match preloaded {
                Some(scene) => scene,
                None => Arc::new(entry.source.load().map_err(|e| format!("{e:#}"))?),
            };
            SceneRuntime::new(scene, &self.sim)
                .map(Arc::new)
                .map_err(|e| format!("building the simulator of {scene_id}: {e}"))
        });
        built.clone().map_err(|e| anyhow::anyhow!(e))
    }
}

/// The selected episodes and their scenes.
pub(crate) struct Selection {
    pub episodes: Vec<EvalEpisode>,
    pub scenes: SceneTable,
}

fn keep(subset: &Subset, e: &Episode) -> bool {
    (subset.categories.is_empty() || subset.categories.contains(&e.object_category))
        && (subset.scenes.is_empty() || subset.scenes.contains(&e.scene_id))
}

fn full(subset: &Subset, n: usize) -> bool {
    subset.limit.is_some_and(|l| n >= l)
}

/// Loads and filters the episodes of `settings`.
pub(crate) fn select(settings: &EvalSettings) -> anyhow::Result<Selection> {
    match &settings.source {
        EpisodeSource::Builtin => select_builtin(settings),
        EpisodeSource::File { path, scene_dir } => select_file(settings, path, scene_dir),
    }
}

fn select_builtin(settings: &EvalSettings) -> anyhow::Result<Selection> {
    let subset = &settings.subset;
    let seeds: Vec<u64> = builtin::SCENE_SEEDS
        .iter()
        .copied()
        .filter(|&s| subset.scenes.is_empty() || subset.scenes.contains(&builtin::scene_id(s)))
        .collect();
    for id in &subset.scenes {
        if !builtin::SCENE_SEEDS.iter().any(|&s| &builtin::scene_id(s) == id) {
            bail!(
                "--scenes (Python `scenes`): {id:?} is not a built-in scene (they are {} to {})",
                builtin::scene_id(builtin::SCENE_SEEDS[0]),
                builtin::scene_id(builtin::SCENE_SEEDS[builtin::SCENE_SEEDS.len() - 1])
            );
        }
    }
    let threads = settings.concurrency.clamp(1, 64);
    let mut episodes = Vec::new();
    let mut entries = BTreeMap::new();
    // Houses in order, a few at a time in parallel, until the subset is full.
    for chunk in seeds.chunks(threads) {
        if full(subset, episodes.len()) {
            break;
        }
        let generated: Vec<anyhow::Result<(Arc<Scene>, SceneEpisodes)>> =
            std::thread::scope(|scope| {
                let handles: Vec<_> = chunk
                    .iter()
                    .map(|&seed| {
                        scope.spawn(move || {
                            let scene =
                                Arc::new(builtin::scene(seed).with_context(|| {
                                    format!("generating built-in house {seed}")
                                })?);
                            let eps = builtin::episodes_of(seed, &scene).with_context(|| {
                                format!("generating the episodes of built-in house {seed}")
                            })?;
                            Ok((scene, eps))
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|_| bail!("a generator thread panicked")))
                    .collect()
            });
        for (&seed, result) in chunk.iter().zip(generated) {
            let (scene, eps) = result?;
            let id = builtin::scene_id(seed);
            tracing::debug!("{id}: {} episodes", eps.episodes.len());
            let goals: BTreeMap<_, Arc<[GoalObject]>> =
                eps.goals.into_iter().map(|(c, g)| (c, Arc::from(g))).collect();
            for e in eps.episodes {
                if full(subset, episodes.len()) {
                    break;
                }
                if !keep(subset, &e) {
                    continue;
                }
                let goals = goals
                    .get(&e.object_category)
                    .cloned()
                    .with_context(|| format!("episode {:?} has no goals", e.episode_id))?;
                episodes.push(EvalEpisode { index: episodes.len(), episode: e, goals });
            }
            entries.insert(
                id,
                SceneEntry {
                    source: SceneSource::Builtin(seed),
                    preloaded: Mutex::new(Some(scene)),
                    runtime: OnceLock::new(),
                },
            );
        }
    }
    if episodes.is_empty() {
        bail!(
            "no built-in episode matches --categories and --scenes (Python `categories`, `scenes`)"
        );
    }
    Ok(Selection { episodes, scenes: SceneTable { entries, sim: settings.sim.clone() } })
}

fn builtin_seed(scene_id: &str) -> Option<u64> {
    let seed: u64 = scene_id.strip_prefix("builtin-")?.parse().ok()?;
    (builtin::scene_id(seed) == scene_id).then_some(seed)
}

fn select_file(
    settings: &EvalSettings,
    path: &Path,
    scene_dir: &Path,
) -> anyhow::Result<Selection> {
    let subset = &settings.subset;
    let set = EpisodeSet::load(path).with_context(|| format!("--episodes {}", path.display()))?;
    set.validate().with_context(|| format!("--episodes {}", path.display()))?;
    for id in &subset.scenes {
        if !set.episodes.iter().any(|e| &e.scene_id == id) {
            bail!(
                "--scenes (Python `scenes`): no episode of {} is in scene {id:?}",
                path.display()
            );
        }
    }
    let mut episodes = Vec::new();
    let mut entries = BTreeMap::new();
    let mut goal_cache: BTreeMap<String, Arc<[GoalObject]>> = BTreeMap::new();
    for e in &set.episodes {
        if full(subset, episodes.len()) {
            break;
        }
        if !keep(subset, e) {
            continue;
        }
        let key = rememnav_sim::episodes::goals_key(&e.scene_id, e.object_category);
        let goals = match goal_cache.get(&key) {
            Some(g) => Arc::clone(g),
            None => {
                let g: Arc<[GoalObject]> = Arc::from(set.goals_of(e).with_context(|| {
                    format!(
                        "episode {:?}: no goals for {key:?} in {}",
                        e.episode_id,
                        path.display()
                    )
                })?);
                goal_cache.insert(key, Arc::clone(&g));
                g
            }
        };
        if !entries.contains_key(&e.scene_id) {
            let source = match builtin_seed(&e.scene_id) {
                Some(seed) => SceneSource::Builtin(seed),
                None => {
                    let file = scene_dir.join(format!(
                        "{}.{}",
                        e.scene_id,
                        rememnav_sim::format::EXTENSION
                    ));
                    if !file.is_file() {
                        bail!(
                            "episode {:?} is in scene {:?}, which is not a built-in house and has \
                             no scene file (use --scene-dir, Python `scene_dir`); looked for {}",
                            e.episode_id,
                            e.scene_id,
                            file.display()
                        );
                    }
                    SceneSource::File(file)
                }
            };
            entries.insert(
                e.scene_id.clone(),
                SceneEntry { source, preloaded: Mutex::new(None), runtime: OnceLock::new() },
            );
        }
        episodes.push(EvalEpisode { index: episodes.len(), episode: e.clone(), goals });
    }
    if episodes.is_empty() {
        bail!(
            "no episode of {} matches --categories and --scenes (Python `categories`, `scenes`)",
            path.display()
        );
    }
    Ok(Selection { episodes, scenes: SceneTable { entries, sim: settings.sim.clone() } })
}
