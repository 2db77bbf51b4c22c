//! Where scenes come from: scene files, directories of them, or the built-in houses.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use rememnav_sim::{Scene, builtin, load_scene};

/// One scene to load, with the id episodes refer to it by.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum SceneSource {
    /// A built-in house (`builtin:SEED`).
    Builtin(u64),
    /// A scene file; its id is the file stem.
    File(PathBuf),
}

impl SceneSource {
    /// The scene id used in episode files.
    pub(crate) fn id(&self) -> String {
        match self {
            SceneSource::Builtin(seed) => builtin::scene_id(*seed),
            SceneSource::File(path) => path
                .file_stem()
                .map_or_else(|| "scene".to_owned(), |s| s.to_string_lossy().into_owned()),
        }
    }

    /// Loads (or generates) the scene.
    pub(crate) fn load(&self) -> anyhow::Result<Scene> {
        match self {
            SceneSource::Builtin(seed) => {
                builtin::scene(*seed).with_context(|| format!("generating built-in house {seed}"))
            }
            SceneSource::File(path) => Ok(load_scene(path)?),
        }
    }

    /// Parses one scene argument: `builtin:SEED` or a file path.
    pub(crate) fn parse(arg: &str) -> anyhow::Result<Self> {
        if let Some(seed) = arg.strip_prefix("builtin:") {
            let seed: u64 = seed
                .parse()
                .with_context(|| format!("{arg:?} is not builtin:SEED with a whole-number seed"))?;
            return Ok(SceneSource::Builtin(seed));
        }
        Ok(SceneSource::File(PathBuf::from(arg)))
    }
}

/// Parses a `--scenes` argument: `builtin`, a directory of `.rvox` files (sorted by name), or one
/// scene file.
pub(crate) fn scene_sources(arg: &str) -> anyhow::Result<Vec<SceneSource>> {
    if arg == "builtin" {
        return Ok(builtin::SCENE_SEEDS.iter().map(|&s| SceneSource::Builtin(s)).collect());
    }
    let path = Path::new(arg);
    if path.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(path)
            .with_context(|| format!("listing scenes in {}", path.display()))?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == rememnav_sim::format::EXTENSION))
            .collect();
        files.sort();
        if files.is_empty() {
            bail!("no .{} scene files in {}", rememnav_sim::format::EXTENSION, path.display());
        }
        return Ok(files.into_iter().map(SceneSource::File).collect());
    }
    if path.is_file() {
        return Ok(vec![SceneSource::File(path.to_path_buf())]);
    }
    bail!(
        "--scenes must be `builtin`, a directory of scene files or a scene file; found nothing at {}",
        path.display()
    )
}
