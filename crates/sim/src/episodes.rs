//! ObjectNav episodes: seeded generation per scene and the episode file.
//!
//! # Episode file
//!
//! A JSON document (gzip-compressed when the file name ends in `.gz`, as Habitat's
//! `*.json.gz`) modelled on Habitat's ObjectNav-v1 dataset:
//!
//! ```json
//! {
//!   "format": "rememnav-objectnav/1",
//!   "coordinate_frame": "…",
//!   "category_to_task_category_id": {"chair": 0, "bed": 1, …},
//!   "episodes": [{
//!     "episode_id": "house-0001-000", "scene_id": "house-0001",
//!     "start_position": [x, y, z], "start_yaw_rad": ψ, "start_rotation": [qx, qy, qz, qw],
//!     "object_category": "bed",
//!     "info": {"geodesic_distance": d, "euclidean_distance": e, "closest_goal_object_id": 12}
//!   }],
//!   "goals_by_category": {
//!     "house-0001_bed": [{"object_id": 12, "object_category": "bed", "room_id": 3,
//!                          "position": [x, y, z], "view_points": [[x, y, z], …]}]
//!   }
//! }
//! ```
//!
//! **Coordinate frame** (also stated in the file's `coordinate_frame` field): positions are in the
//! rememnav world frame — right-handed, metres, **Z up**, floor at `z = 0`. `start_yaw_rad` is the
//! heading counter-clockwise from +X. `start_rotation` is the *Habitat-frame* quaternion
//! `[x, y, z, w]` of the same heading (Habitat: Y up, −Z forward), for tools that expect it;
//! positions are **not** in Habitat's frame (use `rememnav_geometry::habitat` to convert).
//!
//! # Reading untrusted files
//!
//! An episode file is untrusted input. [`EpisodeSet::load`] reads at most
//! [`MAX_EPISODE_FILE_BYTES`] from the file and, for gzip (detected from its first bytes, one or
//! more members), at most [`MAX_EPISODE_FILE_BYTES`] of decompressed JSON: a larger file or a
//! gzip bomb is refused with [`EpisodeProblem::TooLarge`] naming the limit, after decompressing
//! no more than the limit. A document of the wrong shape is refused with the path of the bad
//! value (`episodes[3].start_position[0]`). Every value is then checked ([`EpisodeSet::validate`])
//! and an error names the episode (index and id) and the field:
//!
//! - counts: at most [`MAX_EPISODES`] episodes, [`MAX_GOAL_KEYS`] goal lists of at most
//!   [`MAX_GOALS_PER_KEY`] instances with at most [`MAX_VIEW_POINTS`] view points each, and
//!   [`MAX_TASK_CATEGORIES`] task categories;
//! - ids: `episode_id` and `scene_id` are 1 to [`MAX_ID_BYTES`] bytes without control
//!   characters, episode ids are unique, and a scene id names a file stem (no `/` or `\`, not
//!   `.` or `..`), since it names `<scene-dir>/<scene_id>.rvox`;
//! - numbers: every position and view point is finite and within [`MAX_COORDINATE_M`], a
//!   start is on the floor plane (`|z| ≤` [`START_HEIGHT_TOLERANCE_M`]), `start_yaw_rad` is
//!   within ±2π and agrees with `start_rotation`, distances are finite and ≥ 0;
//! - references: the target is an HM3D goal category with goals in `goals_by_category`, of that
//!   category, with view points, among them `closest_goal_object_id`.
//!
//! Whether a start lies inside its scene, on navigable floor and outside every obstacle needs
//! the scene: [`crate::SceneRuntime::check_start`] checks it, and [`crate::SimEnvironment::new`]
//! refuses such an episode with [`SimError::EpisodeStart`].
//!
//! # Generation
//!
//! For each goal category (the six HM3D categories) present in a scene, every instance's view
//! points ([`crate::goals`]) and the geodesic field to them are computed. Episodes cycle through
//! the categories that have reachable view points, in a seeded order. A start is a random
//! navigable cell centre from which the nearest view point is between `min_geodesic_m` and
//! `max_geodesic_m` away (so it lies in a component that reaches the goal); starts whose
//! geodesic/Euclidean ratio is below `min_ratio` are kept only with probability
//! `trivial_keep_probability` (Habitat's generators thin out straight-line episodes the same way).
//! The start yaw is uniform.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use rememnav_geometry::habitat::{habitat_rotation_from_yaw, yaw_from_habitat_rotation};
use rememnav_geometry::{Real, wrap_angle};
use serde::{Deserialize, Serialize};

use crate::category::{Category, HM3D_GOAL_CATEGORIES};
use crate::error::{EpisodeProblem, SimError};
use crate::format::read_at_most;
use crate::geodesic::DistanceField;
use crate::goals::{ViewPointConfig, view_points};
use crate::navgrid::{NavGrid, NavGridConfig};
use crate::rng::Rng;
use crate::scene::{MAX_COORDINATE_M, Scene};

/// Most bytes read from an episode file, and most bytes of JSON a gzip episode file may
/// decompress to (256 MiB: the 1,000 built-in episodes take a few MB).
pub const MAX_EPISODE_FILE_BYTES: u64 = 256 << 20;
/// Most episodes in a file.
pub const MAX_EPISODES: usize = 1_000_000;
/// Longest `episode_id` or `scene_id`, bytes.
pub const MAX_ID_BYTES: usize = 256;
/// Most entries of `goals_by_category`.
pub const MAX_GOAL_KEYS: usize = 100_000;
/// Most goal instances under one `goals_by_category` key.
pub const MAX_GOALS_PER_KEY: usize = 10_000;
/// Most view points of one goal instance.
pub const MAX_VIEW_POINTS: usize = 100_000;
/// Most entries of `category_to_task_category_id`.
pub const MAX_TASK_CATEGORIES: usize = 1_000;
/// How far from the floor plane `z = 0` a start may be, metres.
pub const START_HEIGHT_TOLERANCE_M: Real = 0.05;
/// Longest `coordinate_frame` text, bytes.
const MAX_FRAME_TEXT_BYTES: usize = 4_096;
/// How many characters of a bad string an error message quotes.
const QUOTED_CHARS: usize = 64;

/// `text` debug-quoted, cut to a readable length (hostile strings can be megabytes long).
pub(crate) fn quoted(text: &str) -> String {
    match text.char_indices().nth(QUOTED_CHARS) {
        Some((cut, _)) => format!("{:?}… ({} bytes)", &text[..cut], text.len()),
        None => format!("{text:?}"),
    }
}

/// The `format` field this build writes and reads.
pub const EPISODE_FORMAT: &str = "rememnav-objectnav/1";

/// The text of the `coordinate_frame` field.
pub const COORDINATE_FRAME: &str = "rememnav world frame: right-handed, metres, Z up, floor at z = 0; \
start_position, position and view_points are [x, y, z] in this frame; start_yaw_rad is the heading \
counter-clockwise from +X; start_rotation is the Habitat-frame quaternion [x, y, z, w] \
(Habitat: Y up, -Z forward) of the same heading";

/// One episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Episode {
    /// Unique id within the file.
    pub episode_id: String,
    /// The scene (see [`SceneEpisodes`]).
    pub scene_id: String,
    /// Start position `[x, y, z]` (world frame, on the floor).
    pub start_position: [Real; 3],
    /// Start heading, counter-clockwise from +X (radians).
    pub start_yaw_rad: Real,
    /// The same heading as a Habitat-frame quaternion `[x, y, z, w]`.
    pub start_rotation: [Real; 4],
    /// Target category (one of the six HM3D goal categories).
    pub object_category: Category,
    /// Ground truth at the start.
    pub info: EpisodeInfo,
}

/// Ground truth of an episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeInfo {
    /// Geodesic distance from the start to the nearest view point of any target instance (d*).
    pub geodesic_distance: Real,
    /// Straight-line (planar) distance from the start to the nearest view point.
    pub euclidean_distance: Real,
    /// The instance whose view points are geodesically nearest the start.
    pub closest_goal_object_id: u32,
}

/// One goal instance and its view points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalObject {
    /// Instance id in the scene (as in semantic images).
    pub object_id: u32,
    /// Its category.
    pub object_category: Category,
    /// The room it stands in.
    pub room_id: Option<u16>,
    /// Centre of its bounding box `[x, y, z]`.
    pub position: [Real; 3],
    /// View points `[x, y, 0]`.
    pub view_points: Vec<[Real; 3]>,
}

/// Episodes and goals of one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneEpisodes {
    /// The episodes.
    pub episodes: Vec<Episode>,
    /// Goal instances per category present (with at least one view point).
    pub goals: BTreeMap<Category, Vec<GoalObject>>,
}

/// An episode file's contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeSet {
    /// [`EPISODE_FORMAT`].
    pub format: String,
    /// [`COORDINATE_FRAME`].
    pub coordinate_frame: String,
    /// HM3D task ids of the goal categories.
    pub category_to_task_category_id: BTreeMap<String, u32>,
    /// All episodes, in order.
    pub episodes: Vec<Episode>,
    /// Goal instances keyed `"{scene_id}_{category}"`, as Habitat's files.
    pub goals_by_category: BTreeMap<String, Vec<GoalObject>>,
}

/// The `goals_by_category` key of a scene and category.
pub fn goals_key(scene_id: &str, category: Category) -> String {
    format!("{scene_id}_{}", category.as_str())
}

/// How episodes are generated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeConfig {
    /// Episodes per scene.
    pub per_scene: usize,
    /// Seed (mixed with the scene id).
    pub seed: u64,
    /// Shortest accepted start geodesic distance, 1 m.
    pub min_geodesic_m: Real,
    /// Longest accepted start geodesic distance, 30 m.
    pub max_geodesic_m: Real,
    /// Geodesic/Euclidean ratio below which an episode counts as trivial, 1.05.
    pub min_ratio: Real,
    /// Probability of keeping a trivial episode, 0.1.
    pub trivial_keep_probability: Real,
    /// Candidate starts tried per episode before giving up on it.
    pub max_attempts: usize,
    /// The navigability grid.
    pub nav: NavGridConfig,
    /// View points.
    pub view_points: ViewPointConfig,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            per_scene: 50,
            seed: 0,
            min_geodesic_m: 1.0,
            max_geodesic_m: 30.0,
            min_ratio: 1.05,
            trivial_keep_probability: 0.1,
            max_attempts: 2000,
            nav: NavGridConfig::default(),
            view_points: ViewPointConfig::default(),
        }
    }
}

/// FNV-1a of a string, to mix the scene id into the seed.
fn fnv1a(s: &str) -> u64 {
    rememnav_geometry::fnv1a(s.as_bytes())
}

/// Ground truth prepared for one scene: nav grid, goal instances and their fields.
pub struct SceneGoals {
    /// The navigability grid.
    pub grid: NavGrid,
    /// Goal instances with at least one view point, per category.
    pub goals: BTreeMap<Category, Vec<GoalObject>>,
    /// The geodesic field to each instance's view points, parallel to `goals`.
    fields: BTreeMap<Category, Vec<DistanceField>>,
}

impl std::fmt::Debug for SceneGoals {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneGoals").field("goals", &self.goals).finish_non_exhaustive()
    }
}

impl SceneGoals {
    /// Computes the navigability grid, view points and per-instance geodesic fields of `scene`.
    ///
    /// # Errors
    /// As [`NavGrid::from_scene`].
    pub fn new(scene: &Scene, nav: &NavGridConfig, vp: &ViewPointConfig) -> Result<Self, SimError> {
        let grid = NavGrid::from_scene(scene, nav)?;
        let mut goals: BTreeMap<Category, Vec<GoalObject>> = BTreeMap::new();
        let mut fields: BTreeMap<Category, Vec<DistanceField>> = BTreeMap::new();
        for &category in &HM3D_GOAL_CATEGORIES {
            for object in scene.objects_of(category) {
                let vps = view_points(scene, &grid, object, vp);
                if vps.is_empty() {
                    continue;
                }
                let field = DistanceField::compute(&grid, &vps);
                let c = object.aabb.center();
                goals.entry(category).or_default().push(GoalObject {
                    object_id: object.id.0,
                    object_category: category,
                    room_id: object.room.map(|r| r.0),
                    position: [c.x, c.y, c.z],
                    view_points: vps.iter().map(|&(x, y)| [x, y, 0.0]).collect(),
                });
                fields.entry(category).or_default().push(field);
            }
        }
        Ok(Self { grid, goals, fields })
    }

    /// Geodesic distance from `(x, y)` to the nearest view point of any instance of `category`,
    /// with the instance it belongs to; `None` when unreachable or absent.
    pub fn nearest(&self, category: Category, x: Real, y: Real) -> Option<(Real, u32)> {
        let goals = self.goals.get(&category)?;
        let fields = self.fields.get(&category)?;
        goals
            .iter()
            .zip(fields)
            .filter_map(|(g, f)| f.distance_at(x, y).map(|d| (d, g.object_id)))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
    }
}

/// Generates the episodes of one scene.
///
/// # Errors
/// As [`SceneGoals::new`].
pub fn generate_episodes(
    scene_id: &str,
    scene: &Scene,
    config: &EpisodeConfig,
) -> Result<SceneEpisodes, SimError> {
    let goals = SceneGoals::new(scene, &config.nav, &config.view_points)?;
    Ok(generate_with_goals(scene_id, &goals, config))
}

fn generate_with_goals(
    scene_id: &str,
    goals: &SceneGoals,
    config: &EpisodeConfig,
) -> SceneEpisodes {
    let mut rng = Rng::new(config.seed ^ fnv1a(scene_id));
    let mut categories: Vec<Category> = goals.goals.keys().copied().collect();
    // Seeded shuffle so that which categories come first varies by scene.
    rng.shuffle(&mut categories);
    let grid = &goals.grid;
    let cells: Vec<(i64, i64)> = (0..i64::from(grid.height()))
        .flat_map(|cy| (0..i64::from(grid.width())).map(move |cx| (cx, cy)))
        .filter(|&(cx, cy)| grid.is_navigable(cx, cy))
        .collect();
    let mut episodes = Vec::new();
    if categories.is_empty() || cells.is_empty() {
        return SceneEpisodes { episodes, goals: goals.goals.clone() };
    }
    let mut next_category = 0usize;
    let mut failures_in_a_row = 0usize;
    while episodes.len() < config.per_scene && failures_in_a_row < categories.len() {
        let category = categories[next_category % categories.len()];
        next_category += 1;
        let mut found = None;
        for _ in 0..config.max_attempts {
            let (cx, cy) = cells[rng.below(cells.len() as u64) as usize];
            let (x, y) = grid.cell_center(cx, cy);
            let Some((geodesic, object_id)) = goals.nearest(category, x, y) else { continue };
            if !(config.min_geodesic_m..=config.max_geodesic_m).contains(&geodesic) {
                continue;
            }
            let euclidean = goals.goals[&category]
                .iter()
                .flat_map(|g| g.view_points.iter())
                .map(|v| (v[0] - x).hypot(v[1] - y))
                .fold(Real::INFINITY, Real::min);
            let ratio = geodesic / euclidean.max(1e-9);
            if ratio < config.min_ratio && rng.unit() >= config.trivial_keep_probability {
                continue;
            }
            found = Some((x, y, geodesic, euclidean, object_id));
            break;
        }
        let Some((x, y, geodesic, euclidean, object_id)) = found else {
            failures_in_a_row += 1;
            continue;
        };
        failures_in_a_row = 0;
        let yaw = wrap_angle((rng.unit() * 2.0 - 1.0) * std::f64::consts::PI);
        episodes.push(Episode {
            episode_id: format!("{scene_id}-{:03}", episodes.len()),
            scene_id: scene_id.to_owned(),
            start_position: [x, y, 0.0],
            start_yaw_rad: yaw,
            start_rotation: habitat_rotation_from_yaw(yaw),
            object_category: category,
            info: EpisodeInfo {
                geodesic_distance: geodesic,
                euclidean_distance: euclidean,
                closest_goal_object_id: object_id,
            },
        });
    }
    SceneEpisodes { episodes, goals: goals.goals.clone() }
}

impl EpisodeSet {
    /// An episode set from the episodes of several scenes, in order.
    pub fn from_scenes(scenes: impl IntoIterator<Item = SceneEpisodes>) -> Self {
        let mut episodes = Vec::new();
        let mut goals_by_category = BTreeMap::new();
        for s in scenes {
            let Some(first) = s.episodes.first() else { continue };
            let scene_id = first.scene_id.clone();
            for (category, goals) in s.goals {
                goals_by_category.insert(goals_key(&scene_id, category), goals);
            }
            episodes.extend(s.episodes);
        }
        Self {
            format: EPISODE_FORMAT.to_owned(),
            coordinate_frame: COORDINATE_FRAME.to_owned(),
            category_to_task_category_id: HM3D_GOAL_CATEGORIES
                .iter()
                .enumerate()
                .map(|(i, c)| (c.as_str().to_owned(), i as u32))
                .collect(),
            episodes,
            goals_by_category,
        }
    }

    /// The goal instances of an episode's target category in its scene.
    pub fn goals_of(&self, episode: &Episode) -> Option<&[GoalObject]> {
        self.goals_by_category
            .get(&goals_key(&episode.scene_id, episode.object_category))
            .map(Vec::as_slice)
    }

    /// Checks every field of the set (see the module docs for the rules); the error names the
    /// episode (index and id) and the field.
    ///
    /// # Errors
    /// [`SimError::Episodes`] describing the first problem found.
    pub fn validate(&self) -> Result<(), SimError> {
        self.check().map_err(SimError::Episodes)
    }

    fn check(&self) -> Result<(), EpisodeProblem> {
        let set_field = |field: &str, reason: String| {
            Err(EpisodeProblem::Field { field: field.to_owned(), reason })
        };
        if self.format != EPISODE_FORMAT {
            return set_field(
                "format",
                format!("is {}, expected {EPISODE_FORMAT:?}", quoted(&self.format)),
            );
        }
        if self.coordinate_frame.len() > MAX_FRAME_TEXT_BYTES {
            return set_field(
                "coordinate_frame",
                format!(
                    "is {} bytes long, at most {MAX_FRAME_TEXT_BYTES}",
                    self.coordinate_frame.len()
                ),
            );
        }
        let count = |field: &str, n: usize, max: usize| {
            if n > max {
                set_field(field, format!("has {n} entries, at most {max}"))
            } else {
                Ok(())
            }
        };
        count(
            "category_to_task_category_id",
            self.category_to_task_category_id.len(),
            MAX_TASK_CATEGORIES,
        )?;
        count("episodes", self.episodes.len(), MAX_EPISODES)?;
        count("goals_by_category", self.goals_by_category.len(), MAX_GOAL_KEYS)?;
        for name in self.category_to_task_category_id.keys() {
            if name.len() > MAX_ID_BYTES {
                return set_field(
                    "category_to_task_category_id",
                    format!("key {} is longer than {MAX_ID_BYTES} bytes", quoted(name)),
                );
            }
        }
        for (key, goals) in &self.goals_by_category {
            check_goals(key, goals)?;
        }
        let mut ids = std::collections::BTreeSet::new();
        for (index, e) in self.episodes.iter().enumerate() {
            self.check_episode(index, e)?;
            if !ids.insert(e.episode_id.as_str()) {
                return Err(EpisodeProblem::Episode {
                    index,
                    episode_id: quoted(&e.episode_id),
                    field: "episode_id",
                    reason: "is not unique".to_owned(),
                });
            }
        }
        Ok(())
    }

    /// Checks the fields of episode `index`, `e`, and its goals.
    fn check_episode(&self, index: usize, e: &Episode) -> Result<(), EpisodeProblem> {
        let bad = |field: &'static str, reason: String| {
            Err(EpisodeProblem::Episode { index, episode_id: quoted(&e.episode_id), field, reason })
        };
        if let Err(reason) = check_id(&e.episode_id) {
            return bad("episode_id", reason);
        }
        if let Err(reason) = check_id(&e.scene_id) {
            return bad("scene_id", reason);
        }
        if e.scene_id == "." || e.scene_id == ".." || e.scene_id.contains(['/', '\\']) {
            return bad(
                "scene_id",
                format!(
                    "{} is not a file name (it names <scene-dir>/<scene_id>.rvox)",
                    quoted(&e.scene_id)
                ),
            );
        }
        if let Err(reason) = check_position(e.start_position) {
            return bad("start_position", reason);
        }
        let z = e.start_position[2];
        if z.abs() > START_HEIGHT_TOLERANCE_M {
            return bad(
                "start_position",
                format!(
                    "{:?} is not on the floor plane z = 0 (|z| at most {START_HEIGHT_TOLERANCE_M} m)",
                    e.start_position
                ),
            );
        }
        let yaw = e.start_yaw_rad;
        if !(yaw.is_finite() && yaw.abs() <= std::f64::consts::TAU) {
            return bad("start_yaw_rad", format!("{yaw:?} must be finite and within ±2π"));
        }
        match yaw_from_habitat_rotation(e.start_rotation) {
            Ok(from_rotation) if wrap_angle(from_rotation - yaw).abs() < 1e-3 => {}
            Ok(from_rotation) => {
                return bad(
                    "start_rotation",
                    format!("is yaw {from_rotation:.6} rad but start_yaw_rad is {yaw:.6}"),
                );
            }
            Err(err) => return bad("start_rotation", err.to_string()),
        }
        if e.object_category.hm3d_task_id().is_none() {
            return bad(
                "object_category",
                format!("{:?} is not an HM3D goal category", e.object_category.as_str()),
            );
        }
        let info = &e.info;
        for (field, d) in [
            ("info.geodesic_distance", info.geodesic_distance),
            ("info.euclidean_distance", info.euclidean_distance),
        ] {
            if !(d.is_finite() && d >= 0.0) {
                return bad(field, format!("{d:?} must be finite and ≥ 0"));
            }
        }
        let key = goals_key(&e.scene_id, e.object_category);
        let Some(goals) = self.goals_by_category.get(&key) else {
            return bad(
                "object_category",
                format!("has no goals: goals_by_category has no {key:?}"),
            );
        };
        if let Some(g) = goals.iter().find(|g| g.object_category != e.object_category) {
            return bad(
                "object_category",
                format!(
                    "is {:?} but goal {} under {key:?} is a {:?}",
                    e.object_category.as_str(),
                    g.object_id,
                    g.object_category.as_str()
                ),
            );
        }
        if goals.iter().all(|g| g.view_points.is_empty()) {
            return bad("object_category", "has target instances without view points".to_owned());
        }
        if !goals.iter().any(|g| g.object_id == info.closest_goal_object_id) {
            return bad(
                "info.closest_goal_object_id",
                format!("{} is not among the goals", info.closest_goal_object_id),
            );
        }
        Ok(())
    }

    /// Reads and validates an episode file (gzip is detected from its first bytes).
    ///
    /// # Errors
    /// [`SimError::Io`] when unreadable, [`SimError::EpisodeFile`] naming the file and the problem
    /// (the limit it exceeds, or the episode and the field) otherwise.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let io = |error| SimError::Io { action: "reading", path: path.to_path_buf(), error };
        let file = std::fs::File::open(path).map_err(io)?;
        let in_file = |problem| SimError::EpisodeFile { problem, path: path.to_path_buf() };
        let Some(raw) = read_at_most(file, MAX_EPISODE_FILE_BYTES).map_err(io)? else {
            return Err(in_file(EpisodeProblem::TooLarge {
                what: "file",
                limit_bytes: MAX_EPISODE_FILE_BYTES,
            }));
        };
        Self::from_bytes(&raw).map_err(in_file)
    }

    /// Parses and validates the contents of an episode file: JSON, or gzip-compressed JSON
    /// (detected from its first bytes) of at most [`MAX_EPISODE_FILE_BYTES`] once decompressed.
    ///
    /// # Errors
    /// The [`EpisodeProblem`]: the limit exceeded, a corrupt gzip stream, the path of a value of
    /// the wrong shape, or the episode and field that fail [`EpisodeSet::validate`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, EpisodeProblem> {
        Self::from_bytes_with_limit(bytes, MAX_EPISODE_FILE_BYTES)
    }

    /// As [`EpisodeSet::from_bytes`], with another limit on the decompressed size.
    ///
    /// # Errors
    /// As [`EpisodeSet::from_bytes`].
    pub fn from_bytes_with_limit(bytes: &[u8], limit_bytes: u64) -> Result<Self, EpisodeProblem> {
        let json = if bytes.starts_with(&GZIP_MAGIC) {
            let decoder = flate2::read::MultiGzDecoder::new(bytes);
            let Some(out) = read_at_most(decoder, limit_bytes)
                .map_err(|e| EpisodeProblem::Gzip { reason: e.to_string() })?
            else {
                return Err(EpisodeProblem::TooLarge {
                    what: "decompressed gzip stream",
                    limit_bytes,
                });
            };
            std::borrow::Cow::Owned(out)
        } else {
            if bytes.len() as u64 > limit_bytes {
                return Err(EpisodeProblem::TooLarge { what: "file", limit_bytes });
            }
            std::borrow::Cow::Borrowed(bytes)
        };
        let mut de = serde_json::Deserializer::from_slice(&json);
        let set: EpisodeSet = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            EpisodeProblem::Json { path: e.path().to_string(), reason: e.into_inner().to_string() }
        })?;
        de.end()
            .map_err(|e| EpisodeProblem::Json { path: ".".to_owned(), reason: e.to_string() })?;
        set.check()?;
        Ok(set)
    }

    /// Writes the set as JSON, gzip-compressed when `path` ends in `.gz`, atomically.
    ///
    /// # Errors
    /// [`SimError::Io`] naming the file.
    pub fn save(&self, path: &Path) -> Result<(), SimError> {
        let io = |error| SimError::Io { action: "writing", path: path.to_path_buf(), error };
        let json = serde_json::to_vec(self).map_err(|e| io(std::io::Error::other(e)))?;
        let bytes = if path.extension().is_some_and(|e| e == "gz") {
            let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
            enc.write_all(&json).map_err(io)?;
            enc.finish().map_err(io)?
        } else {
            json
        };
        crate::format::write_atomically(path, &bytes)
    }
}

/// The first two bytes of every gzip member.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Checks an `episode_id` or `scene_id`: 1 to [`MAX_ID_BYTES`] bytes, no control characters.
fn check_id(id: &str) -> Result<(), String> {
    if id.is_empty() {
        return Err("is empty".to_owned());
    }
    if id.len() > MAX_ID_BYTES {
        return Err(format!("is {} bytes long, at most {MAX_ID_BYTES}", id.len()));
    }
    if id.chars().any(char::is_control) {
        return Err(format!("{} contains a control character", quoted(id)));
    }
    Ok(())
}

/// Checks a position: finite and within [`MAX_COORDINATE_M`].
fn check_position(p: [Real; 3]) -> Result<(), String> {
    if p.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE_M) {
        Ok(())
    } else {
        Err(format!("{p:?} must be finite and within ±{MAX_COORDINATE_M} m"))
    }
}

/// Checks one `goals_by_category` entry.
fn check_goals(key: &str, goals: &[GoalObject]) -> Result<(), EpisodeProblem> {
    let bad = |field: String, reason: String| Err(EpisodeProblem::Field { field, reason });
    if key.len() > 2 * MAX_ID_BYTES {
        return bad(
            "goals_by_category".to_owned(),
            format!("key {} is longer than {} bytes", quoted(key), 2 * MAX_ID_BYTES),
        );
    }
    let at = quoted(key);
    if goals.len() > MAX_GOALS_PER_KEY {
        return bad(
            format!("goals_by_category[{at}]"),
            format!("has {} goals, at most {MAX_GOALS_PER_KEY}", goals.len()),
        );
    }
    for (i, g) in goals.iter().enumerate() {
        let here = format!("goals_by_category[{at}][{i}]");
        if let Err(reason) = check_position(g.position) {
            return bad(format!("{here}.position"), reason);
        }
        if g.view_points.len() > MAX_VIEW_POINTS {
            return bad(
                format!("{here}.view_points"),
                format!("has {} entries, at most {MAX_VIEW_POINTS}", g.view_points.len()),
            );
        }
        for (j, v) in g.view_points.iter().enumerate() {
            if let Err(reason) = check_position(*v) {
                return bad(format!("{here}.view_points[{j}]"), reason);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Material, SceneBuilder, SceneMeta, Texture};
    use rememnav_geometry::Point3;

    const M: Material = Material::new([90, 90, 90], Texture::Paint);

    /// Two 4 m × 4 m rooms joined by a 1 m doorway; a bed in the right room, a plant in the left.
    pub(crate) fn two_rooms() -> Scene {
        let meta = SceneMeta { name: "two-rooms".into(), seed: None, generator: "test".into() };
        let mut b = SceneBuilder::new(meta, [8.2, 4.2, 2.5], 0.05).unwrap();
        let floor = b.add_object(Category::Floor, None);
        b.fill_box(floor, M, Point3::new(0.0, 0.0, -0.05), Point3::new(8.2, 4.2, 0.0));
        let wall = b.add_object(Category::Wall, None);
        for (x0, y0, x1, y1) in [
            (0.0, 0.0, 8.2, 0.1),
            (0.0, 4.1, 8.2, 4.2),
            (0.0, 0.0, 0.1, 4.2),
            (8.1, 0.0, 8.2, 4.2),
            (4.05, 0.0, 4.15, 1.6),
            (4.05, 2.6, 4.15, 4.2),
        ] {
            b.fill_box(wall, M, Point3::new(x0, y0, 0.0), Point3::new(x1, y1, 2.5));
        }
        let bed = b.add_object(Category::Bed, None);
        b.fill_box(bed, M, Point3::new(6.5, 0.1, 0.0), Point3::new(8.1, 2.1, 0.5));
        let plant = b.add_object(Category::Plant, None);
        b.fill_box(plant, M, Point3::new(0.3, 3.5, 0.0), Point3::new(0.6, 3.8, 0.9));
        b.finish()
    }

    fn config(per_scene: usize) -> EpisodeConfig {
        EpisodeConfig { per_scene, seed: 7, ..EpisodeConfig::default() }
    }

    #[test]
    fn episodes_satisfy_the_generation_rules() {
        let scene = two_rooms();
        let goals = SceneGoals::new(&scene, &NavGridConfig::default(), &ViewPointConfig::default())
            .unwrap();
        let eps = generate_with_goals("two-rooms", &goals, &config(20));
        assert_eq!(eps.episodes.len(), 20);
        let categories: std::collections::BTreeSet<_> =
            eps.episodes.iter().map(|e| e.object_category).collect();
        assert_eq!(categories.len(), 2, "both goal categories are used");
        let mut non_trivial = 0;
        for e in &eps.episodes {
            let [x, y, z] = e.start_position;
            assert_eq!(z, 0.0);
            assert!(goals.grid.is_navigable_at(x, y));
            let (d, id) = goals.nearest(e.object_category, x, y).unwrap();
            assert_eq!(d, e.info.geodesic_distance);
            assert_eq!(id, e.info.closest_goal_object_id);
            assert!((1.0..=30.0).contains(&d));
            assert!(e.info.euclidean_distance <= d * 1.001 + 1e-6, "{e:?}");
            if d / e.info.euclidean_distance >= 1.05 {
                non_trivial += 1;
            }
        }
        assert!(non_trivial >= 14, "most episodes are non-trivial ({non_trivial}/20)");
    }

    #[test]
    fn generation_is_deterministic_and_seeded() {
        let scene = two_rooms();
        let a = generate_episodes("two-rooms", &scene, &config(5)).unwrap();
        let b = generate_episodes("two-rooms", &scene, &config(5)).unwrap();
        assert_eq!(a, b);
        let c = generate_episodes("two-rooms", &scene, &EpisodeConfig { seed: 8, ..config(5) })
            .unwrap();
        assert_ne!(a.episodes, c.episodes);
    }

    #[test]
    fn file_round_trip_plain_and_gzip_and_located_errors() {
        let scene = two_rooms();
        let set =
            EpisodeSet::from_scenes([generate_episodes("two-rooms", &scene, &config(4)).unwrap()]);
        set.validate().unwrap();
        let dir = std::env::temp_dir().join(format!("rememnav-episodes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for name in ["e.json", "e.json.gz"] {
            let path = dir.join(name);
            set.save(&path).unwrap();
            assert!(EpisodeSet::load(&path).unwrap() == set, "{name} does not round-trip");
        }
        assert_eq!(&std::fs::read(dir.join("e.json.gz")).unwrap()[..2], &[0x1f, 0x8b]);
        // A bad rotation in episode 2 is reported with its index, id and the file.
        let mut broken = set.clone();
        broken.episodes[2].start_rotation = [0.0, 0.0, 0.0, 0.0];
        let path = dir.join("broken.json");
        broken.save(&path).unwrap();
        let err = EpisodeSet::load(&path).unwrap_err().to_string();
        assert!(err.contains("episode 2 (\"two-rooms-002\"): start_rotation"), "{err}");
        assert!(err.ends_with("broken.json"), "{err}");
        // Unknown fields and wrong types are reported by the parser with a position.
        std::fs::write(&path, br#"{"format": 3}"#).unwrap();
        let err = EpisodeSet::load(&path).unwrap_err().to_string();
        assert!(err.contains("is not a valid episode set"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
