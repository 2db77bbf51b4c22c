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
use std::io::{Read, Write};
use std::path::Path;

use rememnav_geometry::habitat::{habitat_rotation_from_yaw, yaw_from_habitat_rotation};
use rememnav_geometry::{Real, wrap_angle};
use serde::{Deserialize, Serialize};

use crate::category::{Category, HM3D_GOAL_CATEGORIES};
use crate::error::SimError;
use crate::geodesic::DistanceField;
use crate::goals::{ViewPointConfig, view_points};
use crate::navgrid::{NavGrid, NavGridConfig};
use crate::rng::Rng;
use crate::scene::Scene;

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
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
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

    /// Checks every episode; the error names the episode (index and id) and the field.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] describing the first problem found.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |reason: String| Err(SimError::InvalidParameter { field: "episodes", reason });
        if self.format != EPISODE_FORMAT {
            return Err(SimError::InvalidParameter {
                field: "format",
                reason: format!("is {:?}, expected {EPISODE_FORMAT:?}", self.format),
            });
        }
        let mut ids = std::collections::BTreeSet::new();
        for (i, e) in self.episodes.iter().enumerate() {
            let at = format!("episode {i} ({:?})", e.episode_id);
            if !ids.insert(e.episode_id.as_str()) {
                return bad(format!("{at}: episode_id is not unique"));
            }
            if !e.start_position.iter().all(|v| v.is_finite()) {
                return bad(format!("{at}: start_position {:?} must be finite", e.start_position));
            }
            if !e.start_yaw_rad.is_finite() {
                return bad(format!("{at}: start_yaw_rad {:?} must be finite", e.start_yaw_rad));
            }
            match yaw_from_habitat_rotation(e.start_rotation) {
                Ok(yaw) if wrap_angle(yaw - e.start_yaw_rad).abs() < 1e-3 => {}
                Ok(yaw) => {
                    return bad(format!(
                        "{at}: start_rotation is yaw {yaw:.6} rad but start_yaw_rad is {:.6}",
                        e.start_yaw_rad
                    ));
                }
                Err(err) => return bad(format!("{at}: start_rotation: {err}")),
            }
            if e.object_category.hm3d_task_id().is_none() {
                return bad(format!(
                    "{at}: object_category {:?} is not an HM3D goal category",
                    e.object_category.as_str()
                ));
            }
            let info = &e.info;
            if !(info.geodesic_distance.is_finite() && info.geodesic_distance >= 0.0) {
                return bad(format!(
                    "{at}: info.geodesic_distance {:?} must be ≥ 0",
                    info.geodesic_distance
                ));
            }
            let Some(goals) = self.goals_of(e) else {
                return bad(format!(
                    "{at}: goals_by_category has no {:?}",
                    goals_key(&e.scene_id, e.object_category)
                ));
            };
            if goals.iter().all(|g| g.view_points.is_empty()) {
                return bad(format!("{at}: the target instances have no view points"));
            }
            if !goals.iter().any(|g| g.object_id == info.closest_goal_object_id) {
                return bad(format!(
                    "{at}: info.closest_goal_object_id {} is not among the goals",
                    info.closest_goal_object_id
                ));
            }
        }
        Ok(())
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

    /// Reads and validates an episode file (gzip is detected from its first bytes).
    ///
    /// # Errors
    /// [`SimError::Io`] when unreadable, [`SimError::InvalidParameter`] naming the file, the
    /// episode and the field otherwise.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let io = |error| SimError::Io { action: "reading", path: path.to_path_buf(), error };
        let raw = std::fs::read(path).map_err(io)?;
        let json = if raw.starts_with(&[0x1f, 0x8b]) {
            let mut out = Vec::new();
            flate2::read::GzDecoder::new(raw.as_slice()).read_to_end(&mut out).map_err(io)?;
            out
        } else {
            raw
        };
        let with_path = |field: &'static str, reason: String| SimError::InvalidParameter {
            field,
            reason: format!("{reason}: {}", path.display()),
        };
        let set: EpisodeSet = serde_json::from_slice(&json)
            .map_err(|e| with_path("episode file", format!("is not a valid episode set ({e})")))?;
        set.validate().map_err(|e| match e {
            SimError::InvalidParameter { field, reason } => with_path(field, reason),
            other => other,
        })?;
        Ok(set)
    }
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
