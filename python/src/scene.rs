//! `Scene`, `Episode`, `EpisodeSet`, `builtin_episodes` and `load_episodes`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};

use pyo3::exceptions::{PyIndexError, PyValueError};
use pyo3::prelude::*;
use rememnav_sim::{Episode, EpisodeSet, GoalObject, HouseConfig, Scene, builtin};

use crate::errors::{SimulatorError, sim_error};
use crate::pyjson::to_py;

/// Built-in houses generated so far in this process (generating one takes a while; they are
/// immutable and shared).
static BUILTIN_SCENES: Mutex<BTreeMap<u64, Arc<Scene>>> = Mutex::new(BTreeMap::new());

/// The built-in house `seed`, generated once per process.
fn builtin_scene(seed: u64) -> Result<Arc<Scene>, rememnav_sim::SimError> {
    if let Some(scene) = BUILTIN_SCENES.lock().unwrap_or_else(PoisonError::into_inner).get(&seed) {
        return Ok(Arc::clone(scene));
    }
    let scene = Arc::new(builtin::scene(seed)?);
    BUILTIN_SCENES
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .entry(seed)
        .or_insert_with(|| Arc::clone(&scene));
    Ok(scene)
}

/// The seed of a built-in scene id (`builtin-07` → 7).
fn builtin_seed(scene_id: &str) -> Option<u64> {
    scene_id.strip_prefix("builtin-")?.parse().ok()
}

/// A voxel house: walls, floors and objects on a 5 cm grid (world frame: metres, Z up, floor at
/// z = 0). Immutable; share it between simulators freely.
#[pyclass(module = "rememnav._native", name = "Scene", frozen)]
pub(crate) struct PyScene {
    pub(crate) scene: Arc<Scene>,
}

#[pymethods]
impl PyScene {
    /// A procedural house: the same seed and rooms give the same house, bit for bit. `rooms` is
    /// the room count (hallway included) in 3..=10, or None to let the seed choose.
    #[staticmethod]
    #[pyo3(signature = (seed = 0, rooms = None, voxel_size_m = None))]
    fn generate(
        py: Python<'_>,
        seed: u64,
        rooms: Option<u32>,
        voxel_size_m: Option<f64>,
    ) -> PyResult<Self> {
        let defaults = HouseConfig::with_seed(seed);
        let config = HouseConfig {
            rooms,
            voxel_size_m: voxel_size_m.unwrap_or(defaults.voxel_size_m),
            ..defaults
        };
        let scene =
            py.detach(|| rememnav_sim::generate_house(&config)).map_err(|e| sim_error(&e))?;
        Ok(Self { scene: Arc::new(scene) })
    }

    /// The built-in house with this seed (`builtin-NN` in episode files; 1..=20 are the built-in
    /// set), generated once per process and shared.
    #[staticmethod]
    fn builtin(py: Python<'_>, seed: u64) -> PyResult<Self> {
        let scene = py.detach(|| builtin_scene(seed)).map_err(|e| sim_error(&e))?;
        Ok(Self { scene })
    }

    /// The scene an episode runs in: `builtin-NN` ids are the built-in houses, any other id is
    /// `<scene_dir>/<scene_id>.rvox`.
    #[staticmethod]
    #[pyo3(signature = (episode, scene_dir = None))]
    fn for_episode(
        py: Python<'_>,
        episode: &PyEpisode,
        scene_dir: Option<PathBuf>,
    ) -> PyResult<Self> {
        let id = &episode.episode.scene_id;
        if let Some(seed) = builtin_seed(id) {
            return Self::builtin(py, seed);
        }
        let Some(dir) = scene_dir else {
            return Err(PyValueError::new_err(format!(
                "scene {id:?} is not a built-in house; pass scene_dir, the directory of its .rvox file"
            )));
        };
        Self::load(py, dir.join(format!("{id}.rvox")))
    }

    /// Loads a `.rvox` scene file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let scene = py.detach(|| rememnav_sim::load_scene(&path)).map_err(|e| sim_error(&e))?;
        Ok(Self { scene: Arc::new(scene) })
    }

    /// Saves the scene as a `.rvox` file (written atomically).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let scene = Arc::clone(&self.scene);
        py.detach(|| rememnav_sim::save_scene(&scene, &path)).map_err(|e| sim_error(&e))
    }

    /// The scene's short name, e.g. "house-0007".
    #[getter]
    fn name(&self) -> String {
        self.scene.meta().name.clone()
    }

    /// The generator seed, when the scene was generated.
    #[getter]
    fn seed(&self) -> Option<u64> {
        self.scene.meta().seed
    }

    /// Voxel edge length in metres.
    #[getter]
    fn voxel_size_m(&self) -> f64 {
        self.scene.grid().voxel_size_m()
    }

    /// The grid's bounds, `((min_x, min_y, min_z), (max_x, max_y, max_z))` in metres.
    #[getter]
    fn bounds_m(&self) -> ((f64, f64, f64), (f64, f64, f64)) {
        let b = self.scene.grid().bounds();
        ((b.min.x, b.min.y, b.min.z), (b.max.x, b.max.y, b.max.z))
    }

    /// The objects: dicts with `id` (as in semantic images), `category`, `room`, `aabb`
    /// (`{"min": [x, y, z], "max": [x, y, z]}`) and `voxel_count`.
    #[getter]
    fn objects(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.scene.objects())
    }

    /// The rooms: dicts with `id`, `room_type` and `aabb`.
    #[getter]
    fn rooms(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.scene.rooms())
    }

    fn __repr__(&self) -> String {
        let meta = self.scene.meta();
        format!(
            "Scene(name={:?}, seed={}, objects={}, rooms={})",
            meta.name,
            meta.seed.map_or_else(|| "None".to_owned(), |s| s.to_string()),
            self.scene.objects().len(),
            self.scene.rooms().len()
        )
    }
}

/// One ObjectNav episode: a scene, a start pose and a target category, with the target's goal
/// instances (their view points decide success).
#[pyclass(module = "rememnav._native", name = "Episode", frozen)]
pub(crate) struct PyEpisode {
    pub(crate) episode: Episode,
    pub(crate) goals: Arc<[GoalObject]>,
}

#[pymethods]
impl PyEpisode {
    /// Unique id within its episode set, e.g. "builtin-01-000".
    #[getter]
    fn episode_id(&self) -> &str {
        &self.episode.episode_id
    }

    /// The scene id ("builtin-NN" for the built-in houses, else the scene file's stem).
    #[getter]
    fn scene_id(&self) -> &str {
        &self.episode.scene_id
    }

    /// The target category, e.g. "chair".
    #[getter]
    fn object_category(&self) -> &'static str {
        self.episode.object_category.as_str()
    }

    /// Start position `(x, y, z)` in metres (world frame, on the floor).
    #[getter]
    fn start_position(&self) -> (f64, f64, f64) {
        let [x, y, z] = self.episode.start_position;
        (x, y, z)
    }

    /// Start heading, counter-clockwise from +X, in radians.
    #[getter]
    fn start_yaw_rad(&self) -> f64 {
        self.episode.start_yaw_rad
    }

    /// d*: geodesic distance from the start to the nearest target view point, in metres.
    #[getter]
    fn geodesic_distance_m(&self) -> f64 {
        self.episode.info.geodesic_distance
    }

    /// The target's goal instances: dicts with `object_id`, `object_category`, `room_id`,
    /// `position` and `view_points`.
    #[getter]
    fn goals(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &&*self.goals)
    }

    /// The episode as in an episode file (a dict).
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_py(py, &self.episode)
    }

    fn __repr__(&self) -> String {
        format!(
            "Episode(episode_id={:?}, scene_id={:?}, object_category={:?})",
            self.episode.episode_id,
            self.episode.scene_id,
            self.episode.object_category.as_str()
        )
    }
}

/// An episode file's episodes and goals. A sequence: `len(s)`, `s[i]`, `for e in s`.
#[pyclass(module = "rememnav._native", name = "EpisodeSet", frozen)]
pub(crate) struct PyEpisodeSet {
    pub(crate) set: Arc<EpisodeSet>,
}

impl PyEpisodeSet {
    fn episode(&self, index: usize) -> PyResult<PyEpisode> {
        let episode = &self.set.episodes[index];
        let goals = self.set.goals_of(episode).ok_or_else(|| {
            SimulatorError::new_err(format!(
                "episode {:?} has no goals for {:?} in its episode set",
                episode.episode_id,
                episode.object_category.as_str()
            ))
        })?;
        Ok(PyEpisode { episode: episode.clone(), goals: goals.into() })
    }
}

#[pymethods]
impl PyEpisodeSet {
    fn __len__(&self) -> usize {
        self.set.episodes.len()
    }

    fn __getitem__(&self, index: isize) -> PyResult<PyEpisode> {
        let len = self.set.episodes.len();
        let position = if index < 0 {
            len.checked_sub(index.unsigned_abs())
        } else {
            Some(index.unsigned_abs())
        };
        match position {
            Some(i) if i < len => self.episode(i),
            _ => Err(PyIndexError::new_err(format!(
                "episode index {index} out of range for {len} episodes"
            ))),
        }
    }

    /// Every episode, in order.
    #[getter]
    fn episodes(&self) -> PyResult<Vec<PyEpisode>> {
        (0..self.set.episodes.len()).map(|i| self.episode(i)).collect()
    }

    /// The scene ids, in order of first appearance.
    #[getter]
    fn scene_ids(&self) -> Vec<String> {
        let mut ids: Vec<String> = Vec::new();
        for e in &self.set.episodes {
            if !ids.contains(&e.scene_id) {
                ids.push(e.scene_id.clone());
            }
        }
        ids
    }

    /// Saves the set as an episode file (`.json`, or `.json.gz` for gzip).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let set = Arc::clone(&self.set);
        py.detach(|| set.save(&path)).map_err(|e| sim_error(&e))
    }

    fn __repr__(&self) -> String {
        format!(
            "EpisodeSet(episodes={}, scenes={})",
            self.set.episodes.len(),
            self.scene_ids().len()
        )
    }
}

/// The built-in episodes (50 per house) of the built-in houses `seeds` (default: all twenty,
/// 1..=20: the 1,000 episodes of `rememnav eval`), generated on as many threads as there are
/// cores. The houses are kept for `Scene.builtin`.
#[pyfunction]
#[pyo3(signature = (seeds = None))]
pub(crate) fn builtin_episodes(py: Python<'_>, seeds: Option<Vec<u64>>) -> PyResult<PyEpisodeSet> {
    let seeds = seeds.unwrap_or_else(|| builtin::SCENE_SEEDS.to_vec());
    let generated = py.detach(|| {
        let threads = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let mut scenes = Vec::with_capacity(seeds.len());
        for chunk in seeds.chunks(threads) {
            let results: Vec<_> = std::thread::scope(|scope| {
                let handles: Vec<_> = chunk
                    .iter()
                    .map(|&seed| {
                        scope.spawn(move || {
                            builtin_scene(seed).and_then(|scene| builtin::episodes_of(seed, &scene))
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| {
                        h.join().unwrap_or_else(|_| {
                            Err(rememnav_sim::SimError::InvalidParameter {
                                field: "seeds",
                                reason: "generating a built-in house panicked".to_owned(),
                            })
                        })
                    })
                    .collect()
            });
            scenes.extend(results);
        }
        scenes.into_iter().collect::<Result<Vec<_>, _>>()
    });
    let scenes = generated.map_err(|e| sim_error(&e))?;
    Ok(PyEpisodeSet { set: Arc::new(EpisodeSet::from_scenes(scenes)) })
}

/// Loads an episode file (`.json` or `.json.gz`, Habitat-style) and checks every episode.
#[pyfunction]
pub(crate) fn load_episodes(py: Python<'_>, path: PathBuf) -> PyResult<PyEpisodeSet> {
    let set = py.detach(|| EpisodeSet::load(&path)).map_err(|e| sim_error(&e))?;
    Ok(PyEpisodeSet { set: Arc::new(set) })
}
