//! The wire types of the service (`openapi.json` describes them) and their checks: a request
//! becomes an agent configuration or an [`Observation`], or an error naming the field.

use std::sync::Arc;

use rayon::prelude::*;
use rememnav_agent::{ActionMode, AgentConfig, AgentError, Fallback, StepRecord};
use rememnav_geometry::{
    Action, AgentPose, CameraIntrinsics, CameraMount, LazyRgbImage, Observation, Point3,
    PrivilegedObservation, SemanticImage, ViewLabel, ViewObservation, habitat,
};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use utoipa::ToSchema;

use super::bounded::{BoundedObject, BoundedString, BoundedVec};
use super::budget::{DecodeBudget, Reservation};
use super::decode::{self, DepthEncoding, Parts, Payload, RgbFormat};
use super::error::ApiError;
use super::openapi as schema;
use super::pool::Pools;

/// The most entries of `instance_categories` (instance ids 0 to this minus one).
pub(super) const MAX_INSTANCE_CATEGORIES: usize = 65_536;
/// The longest category name, bytes.
pub(super) const MAX_CATEGORY_BYTES: usize = 128;
/// The longest `target` as sent (before trimming), bytes.
pub(super) const MAX_TARGET_BYTES: usize = 256;
/// The longest `name`, bytes.
pub(super) const MAX_NAME_BYTES: usize = 256;
/// The largest pose coordinate, metres, either sign: far beyond any building, and small enough
/// that every map cell index and distance computed from it stays exact.
pub(super) const MAX_COORDINATE_M: f64 = 1e6;
/// The largest yaw, radians, either sign: wrapping it into (−π, π] stays exact to 1e-9 rad.
pub(super) const MAX_YAW_RAD: f64 = 1e6;
/// The largest component of a Habitat rotation quaternion (it is normalised; larger ones
/// overflow its norm).
pub(super) const MAX_QUATERNION_COMPONENT: f64 = 1e6;
/// The highest camera mount, metres.
pub(super) const MAX_CAMERA_HEIGHT_M: f64 = 100.0;

/// `value` finite and within `±max`, or a 400 naming `field`.
fn bounded(field: &str, value: f64, max: f64, unit: &str) -> Result<f64, ApiError> {
    if !value.is_finite() {
        return Err(ApiError::field(field, format!("must be a finite number, got {value}")));
    }
    if value.abs() > max {
        return Err(ApiError::field(
            field,
            format!("must be within ±{max:e} {unit}, got {value:e}"),
        ));
    }
    Ok(value)
}

/// Parses `body` as `T` (which may borrow from it); the error names the JSON path of the first
/// bad field.
pub(super) fn parse<'a, T: Deserialize<'a>>(body: &'a [u8]) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(body);
    let value: T = serde_path_to_error::deserialize(&mut de).map_err(|e| ApiError::json(&e))?;
    de.end().map_err(|e| {
        ApiError::new(axum::http::StatusCode::BAD_REQUEST, "invalid_json", e.to_string())
    })?;
    Ok(value)
}

/// `POST /v1/episodes`: an episode to start.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub(super) struct CreateEpisode {
    /// The target category in words (`bed`, `chair`, `sofa`, `toilet`, `tv_monitor`, `plant`,
    /// …): 1 to 64 printable bytes once trimmed.
    #[schema(value_type = String, max_length = 256)]
    pub target: BoundedString<MAX_TARGET_BYTES>,
    /// Seeds the backends' draws for this episode (the oracle's noise), as `rememnav eval`'s
    /// per-episode seed does.
    #[serde(default)]
    #[schema(default = 0)]
    pub episode_seed: u64,
    /// Overrides of the agent configuration (`AgentConfig`'s fields: `memory_capacity`,
    /// `tau_theta_rad`, `stop_distance_m`, `max_steps`, `modules`, `sampling`, …; nested objects
    /// merged, unknown keys refused). At most 1024 values, 8 levels deep, strings and keys of at
    /// most 256 bytes.
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub config: Option<BoundedObject>,
    /// Overrides of the camera.
    #[serde(default)]
    pub camera: Option<CameraSpec>,
    /// Category of each instance id sent in `views[].semantics`; entry 0 must be `""` (instance
    /// id 0 is nothing), printable, at most 128 bytes each. For the oracle backends only.
    #[serde(default)]
    #[schema(value_type = Option<Vec<String>>, max_items = 65536)]
    pub instance_categories:
        Option<BoundedVec<BoundedString<MAX_CATEGORY_BYTES>, MAX_INSTANCE_CATEGORIES>>,
    /// Record the episode to MCAP in the service's `--record-dir`.
    #[serde(default)]
    #[schema(default = false)]
    pub record: bool,
    /// A name for the episode in the recording's metadata (e.g. the caller's episode id),
    /// printable.
    #[serde(default)]
    #[schema(value_type = Option<String>, max_length = 256)]
    pub name: Option<BoundedString<MAX_NAME_BYTES>>,
}

/// Overrides of the camera shared by the six views. Defaults: the service's camera (640×480,
/// the simulator's field of view, 0.88 m high, tilted −0.25 rad, unless configured otherwise).
/// The six views' decoded size must fit the service's `--max-step-decode-mib`.
#[derive(Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = CameraOverrides)]
pub(super) struct CameraSpec {
    /// Image width in pixels, at most the service's `--max-image-side`.
    #[schema(minimum = 1)]
    pub width_px: Option<u32>,
    /// Image height in pixels, at most the service's `--max-image-side`.
    #[schema(minimum = 1)]
    pub height_px: Option<u32>,
    /// Horizontal field of view in radians, in (0, π).
    #[schema(schema_with = schema::hfov_rad)]
    pub hfov_rad: Option<f64>,
    /// Optical centre above the floor in metres.
    #[schema(exclusive_minimum = 0, maximum = 100)]
    pub height_m: Option<f64>,
    /// Pitch of the optical axis in radians (negative looks down), in (−π/2, π/2).
    #[schema(schema_with = schema::tilt_rad)]
    pub tilt_rad: Option<f64>,
}

/// Deep-merges `overrides` into `base` (objects key by key, anything else replaced).
fn merge(base: &mut Value, overrides: &Map<String, Value>) {
    if let Value::Object(map) = base {
        for (key, value) in overrides {
            match (map.get_mut(key), value) {
                (Some(slot @ Value::Object(_)), Value::Object(inner)) => merge(slot, inner),
                _ => {
                    map.insert(key.clone(), value.clone());
                }
            }
        }
    }
}

impl CreateEpisode {
    /// The agent configuration: `base` with the request's overrides, checked.
    pub(super) fn agent_config(&self, base: &AgentConfig) -> Result<AgentConfig, ApiError> {
        let Some(BoundedObject(overrides)) = &self.config else { return Ok(*base) };
        let mut value = serde_json::to_value(base).map_err(|e| {
            ApiError::new(axum::http::StatusCode::INTERNAL_SERVER_ERROR, "internal", e.to_string())
        })?;
        merge(&mut value, overrides);
        let config: AgentConfig = serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            ApiError::field(format!("config.{path}"), e.inner().to_string())
        })?;
        config.validate().map_err(|e| match e {
            AgentError::Config { field, expected, value } => ApiError::field(
                format!("config.{field}"),
                format!("expected {expected}, got {value}"),
            ),
            other => ApiError::field("config", other.to_string()),
        })?;
        Ok(config)
    }

    /// The camera: `base` with the request's overrides, checked.
    pub(super) fn camera(
        &self,
        base: (CameraIntrinsics, CameraMount),
        max_side_px: u32,
    ) -> Result<(CameraIntrinsics, CameraMount), ApiError> {
        let default = CameraSpec::default();
        let spec = self.camera.as_ref().unwrap_or(&default);
        let (intrinsics, mount) = base;
        let width = spec.width_px.unwrap_or(intrinsics.width());
        let height = spec.height_px.unwrap_or(intrinsics.height());
        for (field, side) in [("camera.width_px", width), ("camera.height_px", height)] {
            if side > max_side_px {
                return Err(ApiError::field(
                    field,
                    format!("{side} px; the service accepts at most {max_side_px} px a side"),
                )
                .with(axum::http::StatusCode::PAYLOAD_TOO_LARGE, "image_too_large"));
            }
        }
        for (field, side) in [("camera.width_px", width), ("camera.height_px", height)] {
            if side == 0 {
                return Err(ApiError::field(field, "must be at least 1 px"));
            }
        }
        let hfov_rad = spec.hfov_rad.unwrap_or(intrinsics.hfov_rad());
        if !(hfov_rad.is_finite() && hfov_rad > 0.0 && hfov_rad < std::f64::consts::PI) {
            return Err(ApiError::field(
                "camera.hfov_rad",
                format!("must be in (0, π) radians, got {hfov_rad}"),
            ));
        }
        let height_m = spec.height_m.unwrap_or(mount.height_m);
        if !(height_m.is_finite() && height_m > 0.0 && height_m <= MAX_CAMERA_HEIGHT_M) {
            return Err(ApiError::field(
                "camera.height_m",
                format!("must be in (0, {MAX_CAMERA_HEIGHT_M}] metres, got {height_m}"),
            ));
        }
        let tilt_rad = spec.tilt_rad.unwrap_or(mount.tilt_rad);
        if !(tilt_rad.is_finite() && tilt_rad.abs() < std::f64::consts::FRAC_PI_2) {
            return Err(ApiError::field(
                "camera.tilt_rad",
                format!("must be in (−π/2, π/2) radians, got {tilt_rad}"),
            ));
        }
        let intrinsics = CameraIntrinsics::new(width, height, hfov_rad)
            .map_err(|e| ApiError::field("camera", e.to_string()))?;
        let mount = CameraMount::new(height_m, tilt_rad)
            .map_err(|e| ApiError::field("camera", e.to_string()))?;
        Ok((intrinsics, mount))
    }

    /// The target, trimmed; an empty or overlong one names the field.
    pub(super) fn target(&self) -> Result<String, ApiError> {
        let target = self.target.0.trim();
        if target.is_empty() || target.len() > 64 || target.chars().any(char::is_control) {
            return Err(ApiError::field(
                "target",
                format!(
                    "expected a category name of 1 to 64 printable bytes, got {:?}",
                    self.target.0
                ),
            ));
        }
        Ok(target.to_owned())
    }

    /// The episode's name (recording metadata); one with control characters names the field.
    pub(super) fn name(&self) -> Result<Option<String>, ApiError> {
        match &self.name {
            Some(BoundedString(name)) if name.chars().any(char::is_control) => {
                Err(ApiError::field("name", format!("must be printable, got {name:?}")))
            }
            Some(BoundedString(name)) => Ok(Some(name.clone())),
            None => Ok(None),
        }
    }

    /// The instance categories (index 0 must be `""`: id 0 is nothing).
    pub(super) fn instance_categories(&self) -> Result<Option<Vec<String>>, ApiError> {
        let Some(BoundedVec(categories)) = &self.instance_categories else { return Ok(None) };
        if categories.first().is_some_and(|c| !c.0.is_empty()) {
            return Err(ApiError::field(
                "instance_categories",
                "entry 0 is instance id 0, which is nothing: it must be \"\"",
            ));
        }
        if let Some(i) = categories.iter().position(|c| c.0.chars().any(char::is_control)) {
            return Err(ApiError::field(format!("instance_categories[{i}]"), "must be printable"));
        }
        Ok(Some(categories.iter().map(|c| c.0.clone()).collect()))
    }
}

/// `POST /v1/episodes` → 201: the episode started.
#[derive(Debug, Serialize, ToSchema)]
pub(super) struct Created {
    /// The id to use in the episode's URLs.
    pub episode_id: String,
    /// The target.
    pub target: String,
    /// The agent configuration in force (`AgentConfig`, every field).
    #[schema(value_type = Object)]
    pub config: AgentConfig,
    /// The camera in force.
    pub camera: CameraOut,
    /// The path of the episode's MCAP recording, when it is recorded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<String>,
}

/// The camera as the service uses it.
#[derive(Debug, Serialize, ToSchema)]
#[schema(as = Camera)]
pub(super) struct CameraOut {
    /// Image width in pixels.
    pub width_px: u32,
    /// Image height in pixels.
    pub height_px: u32,
    /// Horizontal field of view in radians.
    pub hfov_rad: f64,
    /// Optical centre above the floor in metres.
    pub height_m: f64,
    /// Pitch of the optical axis in radians.
    pub tilt_rad: f64,
}

impl CameraOut {
    pub(super) fn of(intrinsics: &CameraIntrinsics, mount: &CameraMount) -> Self {
        Self {
            width_px: intrinsics.width(),
            height_px: intrinsics.height(),
            hfov_rad: intrinsics.hfov_rad(),
            height_m: mount.height_m,
            tilt_rad: mount.tilt_rad,
        }
    }
}

/// The frame a pose is given in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub(super) enum Frame {
    /// Ours: Z up, yaw counter-clockwise from +X (`x`, `y`, `z`, `yaw_rad`).
    #[default]
    Rememnav,
    /// Habitat's: Y up, −Z forward (`position` [x, y, z], `rotation` [x, y, z, w]).
    Habitat,
}

/// The agent's pose. Our frame (the default): `x`, `y`, `z` (the floor under the agent,
/// metres, Z up) and `yaw_rad` (counter-clockwise from +X). Habitat's frame (`"frame":
/// "habitat"`): `position` [x, y, z] (Y up) and `rotation` [x, y, z, w] (a yaw about +Y). Every
/// number finite; coordinates, yaw and quaternion components within ±1e6 (anything else is a 400
/// naming the field).
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Pose)]
pub(super) struct PoseSpec {
    /// Which frame the other fields are in.
    #[serde(default)]
    #[schema(default = "rememnav")]
    pub frame: Frame,
    /// Our frame: metres.
    #[schema(minimum = -1e6, maximum = 1e6)]
    pub x: Option<f64>,
    /// Our frame: metres.
    #[schema(minimum = -1e6, maximum = 1e6)]
    pub y: Option<f64>,
    /// Our frame: metres (the floor under the agent).
    #[schema(minimum = -1e6, maximum = 1e6)]
    pub z: Option<f64>,
    /// Our frame: heading in radians, counter-clockwise from +X.
    #[schema(minimum = -1e6, maximum = 1e6)]
    pub yaw_rad: Option<f64>,
    /// Habitat's frame: the agent's position [x, y, z] in metres.
    #[schema(min_items = 3, max_items = 3)]
    pub position: Option<[f64; 3]>,
    /// Habitat's frame: the agent's rotation quaternion [x, y, z, w] (a yaw about +Y only).
    #[schema(min_items = 4, max_items = 4)]
    pub rotation: Option<[f64; 4]>,
}

impl PoseSpec {
    fn pose(&self) -> Result<AgentPose, ApiError> {
        let pose = match self.frame {
            Frame::Rememnav => {
                if self.position.is_some() || self.rotation.is_some() {
                    return Err(ApiError::field(
                        "pose",
                        "position/rotation are the habitat frame's fields: send \"frame\": \
                         \"habitat\", or x, y, z, yaw_rad",
                    ));
                }
                let coordinate = |name: &str, v: Option<f64>| {
                    let field = format!("pose.{name}");
                    let v = v.ok_or_else(|| ApiError::field(&field, "missing (metres)"))?;
                    bounded(&field, v, MAX_COORDINATE_M, "m")
                };
                let position = Point3::new(
                    coordinate("x", self.x)?,
                    coordinate("y", self.y)?,
                    coordinate("z", self.z)?,
                );
                let yaw = self
                    .yaw_rad
                    .ok_or_else(|| ApiError::field("pose.yaw_rad", "missing (radians)"))?;
                AgentPose::new(position, bounded("pose.yaw_rad", yaw, MAX_YAW_RAD, "rad")?)
            }
            Frame::Habitat => {
                if self.x.is_some()
                    || self.y.is_some()
                    || self.z.is_some()
                    || self.yaw_rad.is_some()
                {
                    return Err(ApiError::field(
                        "pose",
                        "x, y, z, yaw_rad are our frame's fields; the habitat frame takes position \
                         and rotation",
                    ));
                }
                let position = self.position.ok_or_else(|| {
                    ApiError::field("pose.position", "missing: [x, y, z] in metres")
                })?;
                let rotation = self.rotation.ok_or_else(|| {
                    ApiError::field("pose.rotation", "missing: quaternion [x, y, z, w]")
                })?;
                for (i, c) in position.iter().enumerate() {
                    bounded(&format!("pose.position[{i}]"), *c, MAX_COORDINATE_M, "m")?;
                }
                for (i, c) in rotation.iter().enumerate() {
                    bounded(&format!("pose.rotation[{i}]"), *c, MAX_QUATERNION_COMPONENT, "")?;
                }
                let yaw = habitat::yaw_from_habitat_rotation(rotation)
                    .map_err(|e| ApiError::field("pose.rotation", e.to_string()))?;
                AgentPose::new(habitat::world_from_habitat_position(position), yaw)
            }
        };
        pose.map_err(|e| ApiError::field("pose", e.to_string()))
    }
}

/// Colour of a view. The base64 fields borrow from the request body (they hold no JSON
/// escapes), so megabytes of image data are not copied before decoding.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Rgb)]
pub(super) struct RgbSpec<'a> {
    /// `png` or `jpeg`; guessed from the bytes when absent.
    #[serde(default)]
    pub format: Option<RgbFormat>,
    /// Base64 (or a `data:` URL), or `{"part": name}` in a multipart body.
    #[serde(borrow)]
    pub data: Payload<'a>,
}

/// Depth of a view.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = Depth)]
pub(super) struct DepthSpec<'a> {
    /// `f32le` (metres) or `png16_mm` (millimetres).
    pub encoding: DepthEncoding,
    /// Base64 (or a `data:` URL), or `{"part": name}` in a multipart body.
    #[serde(borrow)]
    pub data: Payload<'a>,
}

/// One of the six views.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(as = View)]
pub(super) struct ViewSpec<'a> {
    /// The view.
    #[schema(value_type = schema::ViewDegrees)]
    pub label: i64,
    /// Colour.
    #[serde(borrow)]
    pub rgb: RgbSpec<'a>,
    /// Depth.
    #[serde(borrow)]
    pub depth: DepthSpec<'a>,
    /// Instance ids (row-major little-endian uint32, as base64 or `{"part": name}`; for the
    /// oracle backends only, with all six views or none).
    #[serde(default, borrow)]
    #[schema(value_type = Option<Payload>)]
    pub semantics: Option<Payload<'a>>,
}

/// `POST /v1/episodes/{id}/step`: one step's observation.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub(super) struct StepRequest<'a> {
    /// The step this request is for (0 first). Optional; when given, a repeat of the last step
    /// returns its answer again (a safe retry) and any other mismatch is a 409.
    #[serde(default)]
    pub step: Option<u32>,
    /// The agent's pose.
    pub pose: PoseSpec,
    /// The six views, in any order.
    #[serde(borrow)]
    #[schema(value_type = Vec<ViewSpec>, min_items = 6, max_items = 6)]
    pub views: BoundedVec<ViewSpec<'a>, 6>,
    /// Add the full step record (every query, candidate and fallback) to the answer.
    #[serde(default)]
    #[schema(default = false)]
    pub include_record: bool,
}

/// What an episode knows about its camera and semantics.
pub(super) struct Expect<'a> {
    pub intrinsics: &'a CameraIntrinsics,
    pub mount: &'a CameraMount,
    pub instance_categories: Option<&'a Arc<Vec<String>>>,
    pub max_side_px: u32,
    /// The binary parts of a multipart body (empty for JSON).
    pub parts: Parts<'a>,
    /// Where decoded images' buffers come from.
    pub pools: &'a Pools,
    /// The backend answers from the instance ids: every step must send them.
    pub needs_semantics: bool,
    /// What decoding may take.
    pub budget: &'a Arc<DecodeBudget>,
}

/// The decoding memory of a camera's six views (colour, depth and instance ids), bytes: what a
/// step keeps until it is answered.
pub(super) fn decoded_view_bytes(width: u32, height: u32, semantics: bool) -> usize {
    let pixels = width as usize * height as usize;
    let per_pixel = 3 + 4 + if semantics { 4 } else { 0 };
    6 * pixels * per_pixel
}

/// The scratch space of decoding one encoded colour image, per pixel, at worst: a 16-bit RGBA
/// PNG decoded (8 bytes a pixel) and converted to 8-bit RGB (3 more).
const ENCODED_COLOUR_SCRATCH_PER_PX: usize = 11;

/// The scratch space of decoding one 16-bit PNG depth image, per pixel.
const PNG_DEPTH_SCRATCH_PER_PX: usize = 2;

/// What one view's decoding takes, reckoned before decoding.
#[derive(Debug, Default, Clone, Copy)]
struct ViewCost {
    /// Freed once the view is decoded (base64 output, decoders' buffers).
    scratch: usize,
    /// Kept until the step is answered (the decoded images).
    kept: usize,
}

impl StepRequest<'_> {
    /// The observation of step `step`, and the decoding memory it holds until it is answered.
    /// Everything that needs no decoding is checked first (the pose, the labels, which views
    /// carry instance ids, every array's length), then the step's decoding memory is reserved,
    /// and only then are the images decoded.
    pub(super) fn observation(
        &self,
        step: u32,
        expect: &Expect<'_>,
    ) -> Result<(Observation, Reservation), ApiError> {
        let pose = self.pose.pose()?;
        let views = &self.views.0;
        if views.len() != 6 {
            return Err(ApiError::field(
                "views",
                format!("expected the six views 30, 90, 150, 210, 270, 330; got {}", views.len()),
            ));
        }
        let size = (expect.intrinsics.width(), expect.intrinsics.height());
        // Labels first (cheap), then the six views; the first error in request order is the one
        // reported.
        let mut order: [Option<usize>; 6] = [None; 6];
        let mut labels = Vec::with_capacity(6);
        for (i, spec) in views.iter().enumerate() {
            let view = ViewLabel::from_degrees(spec.label).map_err(|_| {
                ApiError::field(
                    format!("views[{i}].label"),
                    format!("expected 30, 90, 150, 210, 270 or 330, got {}", spec.label),
                )
            })?;
            if order[view.index()].replace(i).is_some() {
                return Err(ApiError::field(
                    format!("views[{i}].label"),
                    format!("view {} appears twice", view.degrees()),
                ));
            }
            labels.push(view);
        }
        let with_semantics = views.iter().filter(|v| v.semantics.is_some()).count();
        if with_semantics != 0 && with_semantics != 6 {
            return Err(ApiError::field(
                "views",
                "semantics must be sent for all six views or none",
            ));
        }
        if with_semantics == 6 && expect.instance_categories.is_none() {
            return Err(ApiError::field(
                "views[0].semantics",
                "instance ids need the episode's instance_categories (give them when creating \
                 the episode)",
            ));
        }
        if expect.needs_semantics && with_semantics == 0 {
            return Err(ApiError::field(
                "views[0].semantics",
                "this service runs an oracle backend, which answers from the instance ids: send \
                 `semantics` with every view (and instance_categories when creating the episode)",
            ));
        }
        let mut cost = ViewCost::default();
        for (i, spec) in views.iter().enumerate() {
            let view = view_cost(i, spec, size, &expect.parts)?;
            cost.scratch = cost.scratch.saturating_add(view.scratch);
            cost.kept = cost.kept.saturating_add(view.kept);
        }
        let mut reservation = expect.budget.reserve(cost.scratch.saturating_add(cost.kept))?;
        // In parallel on rayon's persistent pool (one thread per core). Threads spawned per step
        // instead would each start a fresh allocator heap and fault in (and zero) new pages for
        // every image, which cost more CPU than the parallelism saved (measured with `perf`).
        let decoded: Vec<Result<(ViewObservation, Option<SemanticImage>), ApiError>> = views
            .par_iter()
            .zip(labels.par_iter())
            .enumerate()
            .map(|(i, (spec, &view))| decode_view(i, spec, view, size, expect))
            .collect();
        reservation.shrink_to(cost.kept);
        let mut decoded: Vec<Option<(ViewObservation, Option<SemanticImage>)>> =
            decoded.into_iter().map(|r| r.map(Some)).collect::<Result<_, _>>()?;
        // Six views with six distinct labels: `order` names a view for every label.
        let (views, semantic): (Vec<ViewObservation>, Vec<Option<SemanticImage>>) = order
            .iter()
            .map(|index| {
                index
                    .and_then(|i| decoded[i].take())
                    .ok_or_else(|| ApiError::field("views", "expected each of the six views once"))
            })
            .collect::<Result<Vec<_>, _>>()?
            .into_iter()
            .unzip();
        let privileged = if semantic.iter().all(Option::is_some) {
            let semantic: Vec<SemanticImage> = semantic.into_iter().flatten().collect();
            match (<[SemanticImage; 6]>::try_from(semantic), expect.instance_categories) {
                (Ok(semantic), Some(categories)) => Some(PrivilegedObservation {
                    semantic,
                    instance_categories: Arc::clone(categories),
                }),
                _ => None,
            }
        } else {
            None
        };
        let views: [ViewObservation; 6] = views
            .try_into()
            .map_err(|_| ApiError::field("views", "expected each of the six views once"))?;
        let observation = Observation {
            step,
            pose,
            // The client's localisation: the service cannot tell whether it is the truth.
            pose_source: rememnav_geometry::PoseSource::External,
            intrinsics: *expect.intrinsics,
            mount: *expect.mount,
            views,
            privileged,
        };
        Ok((observation, reservation))
    }
}

/// The length `field` must have, or a 400 naming it.
fn exact_length(
    field: &str,
    what: &str,
    got: usize,
    expected: usize,
    size: (u32, u32),
) -> Result<(), ApiError> {
    if got != expected {
        return Err(ApiError::field(
            field,
            format!("{got} bytes of {what}; a {}×{} camera needs {expected}", size.0, size.1),
        ));
    }
    Ok(())
}

/// What view `i` takes to decode, from its fields' lengths alone (no decoding); an array of
/// the wrong length, bad base64 padding or a missing part names its field.
fn view_cost(
    i: usize,
    spec: &ViewSpec<'_>,
    size: (u32, u32),
    parts: &Parts<'_>,
) -> Result<ViewCost, ApiError> {
    let pixels = size.0 as usize * size.1 as usize;
    let mut cost = ViewCost::default();
    let rgb_field = format!("views[{i}].rgb.data");
    let (rgb_len, rgb_base64) = spec.rgb.data.encoded_len(&rgb_field, parts)?;
    cost.scratch += if rgb_base64 { rgb_len } else { 0 };
    if spec.rgb.format == Some(RgbFormat::Raw) {
        exact_length(&rgb_field, "raw RGB", rgb_len, pixels * 3, size)?;
    } else {
        cost.scratch += pixels * ENCODED_COLOUR_SCRATCH_PER_PX;
    }
    cost.kept += pixels * 3;
    let depth_field = format!("views[{i}].depth.data");
    let (depth_len, depth_base64) = spec.depth.data.encoded_len(&depth_field, parts)?;
    cost.scratch += if depth_base64 { depth_len } else { 0 };
    match spec.depth.encoding {
        DepthEncoding::F32le => {
            exact_length(&depth_field, "float32 depth", depth_len, pixels * 4, size)?;
        }
        DepthEncoding::Png16Mm => cost.scratch += pixels * PNG_DEPTH_SCRATCH_PER_PX,
    }
    cost.kept += pixels * 4;
    if let Some(semantics) = &spec.semantics {
        let field = format!("views[{i}].semantics");
        let (len, base64) = semantics.encoded_len(&field, parts)?;
        cost.scratch += if base64 { len } else { 0 };
        exact_length(&field, "uint32 instance ids", len, pixels * 4, size)?;
        cost.kept += pixels * 4;
    }
    Ok(cost)
}

/// View `i` of a request (labelled `view`), decoded and checked against the episode's camera and
/// semantics.
fn decode_view(
    i: usize,
    spec: &ViewSpec<'_>,
    view: ViewLabel,
    size: (u32, u32),
    expect: &Expect<'_>,
) -> Result<(ViewObservation, Option<SemanticImage>), ApiError> {
    let field = format!("views[{i}]");
    let pools = expect.pools;
    let rgb_bytes = spec.rgb.data.bytes(&format!("{field}.rgb.data"), &expect.parts, pools)?;
    let rgb = decode::rgb(
        &format!("{field}.rgb"),
        &rgb_bytes,
        spec.rgb.format,
        size,
        expect.max_side_px,
        pools,
    )?;
    drop(rgb_bytes);
    let depth_bytes =
        spec.depth.data.bytes(&format!("{field}.depth.data"), &expect.parts, pools)?;
    let depth = decode::depth(
        &format!("{field}.depth"),
        &depth_bytes,
        spec.depth.encoding,
        size,
        expect.max_side_px,
        pools,
    )?;
    drop(depth_bytes);
    let semantics = match (&spec.semantics, expect.instance_categories) {
        (None, _) => None,
        (Some(_), None) => {
            return Err(ApiError::field(
                format!("{field}.semantics"),
                "instance ids need the episode's instance_categories (give them when creating \
                 the episode)",
            ));
        }
        (Some(data), Some(categories)) => {
            let bytes = data.bytes(&format!("{field}.semantics"), &expect.parts, pools)?;
            Some(decode::semantics(
                &format!("{field}.semantics"),
                &bytes,
                size,
                categories.len(),
                pools,
            )?)
        }
    };
    Ok((ViewObservation { view, rgb: LazyRgbImage::ready(rgb), depth }, semantics))
}

/// The action to execute.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, ToSchema)]
#[serde(tag = "type", rename_all = "lowercase")]
#[schema(as = Action)]
pub(super) enum ActionOut {
    /// Turn by `theta_rad` (counter-clockwise, i.e. left, positive), then move `r_m` forward.
    Move {
        /// Distance forward after the turn, metres.
        r_m: f64,
        /// Turn in radians, counter-clockwise (left) positive; the same in Habitat's frame.
        theta_rad: f64,
    },
    /// End the episode: the agent believes it is at the target.
    Stop,
}

impl From<Action> for ActionOut {
    fn from(action: Action) -> Self {
        match action {
            Action::Move(m) => Self::Move { r_m: m.r_m, theta_rad: m.theta_rad },
            Action::Stop => Self::Stop,
        }
    }
}

/// What the step decided, in brief.
#[derive(Debug, Serialize, ToSchema)]
#[allow(clippy::struct_excessive_bools, reason = "the wire shape: one flag per decision")]
pub(super) struct Decision {
    /// The goal buffer's mean was within the stop distance (Eq. 15): the step stopped there.
    pub stop_check: bool,
    /// The navigate query's direction (degrees), after fallbacks.
    #[schema(value_type = Option<schema::ViewDegrees>)]
    pub initial_direction: Option<ViewLabel>,
    /// The navigate answer claimed the target visible.
    pub target_claimed: bool,
    /// The claim survived verification (f̃, Eq. 9): the agent approaches.
    pub target_verified: bool,
    /// Whether the memory trigger hit (absent when it did not run).
    pub trigger_hit: Option<bool>,
    /// Whether the correction query ran.
    pub corrected: bool,
    /// The direction whose view produced the move (degrees).
    #[schema(value_type = Option<schema::ViewDegrees>)]
    pub final_direction: Option<ViewLabel>,
    /// `explore` or `approach`.
    #[schema(value_type = Option<schema::ActionModeName>)]
    pub mode: Option<ActionMode>,
    /// Numbered candidates offered to the selection.
    pub candidates: usize,
    /// Fallbacks applied, each an object whose `kind` says which (`unusable_answer`,
    /// `no_candidate_in_view`, …).
    #[schema(value_type = Vec<Object>)]
    pub fallbacks: Vec<Fallback>,
    /// Nodes in memory after the step.
    pub memory_len: usize,
    /// Goal estimates in the buffer after the step (world frame).
    pub goal_estimates: usize,
    /// The goal buffer's mean (world frame), when there is one.
    #[schema(value_type = Option<schema::Point>)]
    pub goal_mean: Option<Point3>,
    /// Model-server requests the step made (VLM and tagging, retries included).
    pub model_requests: u64,
    /// Milliseconds: `receive` (reading the body off the connection), `decode` (parsing and
    /// decoding the request), `decision` (the agent's step, model time included), `service`
    /// (everything after `receive` until the answer is built: the service's own overhead plus
    /// model time), and the agent's modules.
    #[schema(value_type = std::collections::BTreeMap<String, f64>)]
    pub timings_ms: serde_json::Map<String, Value>,
}

impl Decision {
    pub(super) fn of(
        record: &StepRecord,
        decode_ms: f64,
        receive_ms: f64,
        began: std::time::Instant,
    ) -> Self {
        let mut timings_ms = serde_json::Map::new();
        let ms = |s: f64| Value::from((s * 1e6).round() / 1e3);
        timings_ms.insert("receive".into(), Value::from((receive_ms * 1e3).round() / 1e3));
        timings_ms.insert("decode".into(), Value::from((decode_ms * 1e3).round() / 1e3));
        timings_ms.insert("decision".into(), ms(record.timings.decision_s));
        for (module, s) in record.timings.entries() {
            if s > 0.0 {
                timings_ms.insert(module.into(), ms(s));
            }
        }
        let model_requests = record.query_usages().map(|(_, u)| u64::from(u.requests)).sum::<u64>()
            + record.tag_usage.as_ref().map_or(0, |u| u64::from(u.requests));
        Self {
            stop_check: record.stop_check,
            initial_direction: record.initial_direction,
            target_claimed: record
                .navigate
                .as_ref()
                .and_then(|q| q.answer.as_ref())
                .is_some_and(|a| a.target_visible),
            target_verified: record.verified_target,
            trigger_hit: record.trigger.as_ref().map(|t| t.retrieved.is_some()),
            corrected: record.correction.is_some(),
            final_direction: record.final_direction,
            mode: record.mode,
            candidates: record.candidates.len(),
            fallbacks: record.fallbacks.clone(),
            memory_len: record.memory_len,
            goal_estimates: record.goal_buffer.estimates.len(),
            goal_mean: record.goal_buffer.mean,
            model_requests,
            timings_ms: {
                // Last, so that it covers building this summary too.
                timings_ms.insert("service".into(), ms(began.elapsed().as_secs_f64()));
                timings_ms
            },
        }
    }
}

/// Why an episode is over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub(super) enum End {
    /// The agent answered STOP.
    Stopped,
    /// The agent used its `max_steps` steps.
    StepLimit,
}

/// `POST /v1/episodes/{id}/step` → 200: the action and the decision in brief.
#[derive(Debug, Serialize, ToSchema)]
pub(super) struct StepReply {
    /// The episode.
    pub episode_id: String,
    /// The step answered (0 first).
    pub step: u32,
    /// What to execute.
    pub action: ActionOut,
    /// Whether the episode is over: no further step is accepted; execute this action and end
    /// the episode.
    pub done: bool,
    /// Why, when it is over.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end: Option<End>,
    /// The step in brief.
    pub decision: Decision,
    /// The full step record (`StepRecord`: queries, candidates, fallbacks), when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub record: Option<Value>,
}

/// `GET /v1/episodes/{id}` → 200: the episode between steps, or busy with one.
#[derive(Debug, Serialize, ToSchema)]
#[serde(untagged)]
pub(super) enum EpisodeState<'a> {
    /// The episode between steps.
    Idle(IdleEpisode<'a>),
    /// A step is running: nothing else is read until it is answered.
    Busy(BusyEpisode),
}

/// A step of the episode is running; the other fields are absent.
#[derive(Debug, Serialize, ToSchema)]
pub(super) struct BusyEpisode {
    /// The episode.
    pub episode_id: String,
    /// Always `true`.
    #[schema(schema_with = schema::always_true)]
    pub busy: bool,
}

/// An episode between steps: its steps, memory nodes and goal buffer.
#[derive(Debug, Serialize, ToSchema)]
pub(super) struct IdleEpisode<'a> {
    /// The episode.
    pub episode_id: &'a str,
    /// Always `false`.
    #[schema(schema_with = schema::always_false)]
    pub busy: bool,
    /// The target.
    pub target: &'a str,
    /// Steps answered.
    pub steps: u32,
    /// Whether the episode is over.
    pub done: bool,
    /// Why it is over (`null` while it is not).
    pub end: Option<End>,
    /// The agent configuration in force (`AgentConfig`, every field).
    #[schema(value_type = Object)]
    pub config: &'a AgentConfig,
    /// The camera in force.
    pub camera: CameraOut,
    /// The episodic memory (Eq. 3).
    pub memory: MemoryOut<'a>,
    /// The goal buffer (Eq. 14).
    pub goal_buffer: GoalBufferOut,
    /// The path of the episode's MCAP recording (`null` when it is not recorded).
    pub recording: Option<String>,
}

/// The episodic memory: the last `capacity` visited nodes, oldest first.
#[derive(Debug, Serialize, ToSchema)]
#[schema(as = Memory)]
pub(super) struct MemoryOut<'a> {
    /// K, the most nodes it holds.
    pub capacity: usize,
    /// Nodes held.
    pub len: usize,
    /// The nodes, oldest first.
    pub nodes: Vec<MemoryNodeOut<'a>>,
}

/// One visited node.
#[derive(Debug, Serialize, ToSchema)]
#[schema(as = MemoryNode)]
pub(super) struct MemoryNodeOut<'a> {
    /// The agent's floor position (world frame) when the node was stored.
    #[schema(value_type = schema::Point)]
    pub position: Point3,
    /// The VLM's scene description at that step.
    pub description: &'a str,
    /// The step at which it was stored (0 first).
    pub step: u32,
}

/// The goal buffer: the target position estimates and their mean.
#[derive(Debug, Serialize, ToSchema)]
#[schema(as = GoalBuffer)]
pub(super) struct GoalBufferOut {
    /// The estimates (world frame), oldest first.
    #[schema(value_type = Vec<schema::Point>)]
    pub estimates: Vec<Point3>,
    /// Their mean (`null` when there is none).
    #[schema(value_type = Option<schema::Point>)]
    pub mean: Option<Point3>,
}

/// `DELETE /v1/episodes/{id}` → 200.
#[derive(Debug, Serialize, ToSchema)]
#[allow(clippy::struct_field_names, reason = "the wire shape")]
pub(super) struct Deleted {
    /// The episode.
    pub episode_id: String,
    /// Always `true`.
    #[schema(schema_with = schema::always_true)]
    pub deleted: bool,
    /// Steps it answered.
    pub steps: u32,
}

/// `GET /healthz` → 200.
#[derive(Debug, Serialize, ToSchema)]
pub(super) struct Health<'a> {
    /// Always `ok`.
    #[schema(schema_with = schema::ok)]
    pub status: &'static str,
    /// The service's version.
    pub version: &'static str,
    /// Episodes alive.
    pub episodes: usize,
    /// The reasoner backend's kind (`oracle`, `openai`, …).
    pub reasoner: &'a str,
    /// The tagger backend's kind, when there is one.
    pub tagger: Option<&'a str>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_views_decoding_memory_is_reckoned_from_lengths_and_the_camera() {
        // Six 4×3 views: 12 pixels × (3 + 4) bytes each, and 4 more with instance ids.
        assert_eq!(decoded_view_bytes(4, 3, false), 6 * 12 * 7);
        assert_eq!(decoded_view_bytes(4, 3, true), 6 * 12 * 11);
        let lifted = super::super::lift::lift(b"{}");
        let parts = Parts::of(&[], None, &lifted);
        // PNG colour as 8 base64 characters (6 bytes), float32 depth as 64 (48 bytes = 12 × 4).
        let depth = "A".repeat(64);
        let text = format!(
            r#"{{"label": 30, "rgb": {{"format": "png", "data": "AAAAAAAA"}},
                "depth": {{"encoding": "f32le", "data": "{depth}"}}}}"#
        );
        let spec: ViewSpec<'_> = serde_json::from_str(&text).unwrap();
        let cost = view_cost(0, &spec, (4, 3), &parts).unwrap();
        // Scratch: the two base64 outputs (6 + 48) and the PNG decoder's worst case (12 × 11).
        assert_eq!(cost.scratch, 6 + 48 + 12 * 11);
        assert_eq!(cost.kept, 12 * 3 + 12 * 4);
        // Raw colour must be exactly 12 × 3 bytes, named before anything is decoded.
        let text = format!(
            r#"{{"label": 30, "rgb": {{"format": "raw", "data": "AAAAAAAA"}},
                "depth": {{"encoding": "f32le", "data": "{depth}"}}}}"#
        );
        let spec: ViewSpec<'_> = serde_json::from_str(&text).unwrap();
        let err = view_cost(2, &spec, (4, 3), &parts).unwrap_err();
        assert_eq!(err.field.as_deref(), Some("views[2].rgb.data"));
        assert!(
            err.message.contains("6 bytes of raw RGB; a 4×3 camera needs 36"),
            "{}",
            err.message
        );
    }

    #[test]
    fn out_of_range_numbers_name_their_field() {
        assert_eq!(bounded("pose.x", 3.5, MAX_COORDINATE_M, "m").unwrap(), 3.5);
        for value in [f64::NAN, f64::INFINITY, 1.000_001e6, -2e6] {
            let err = bounded("pose.x", value, MAX_COORDINATE_M, "m").unwrap_err();
            assert_eq!(err.field.as_deref(), Some("pose.x"), "{value}");
        }
        let pose: PoseSpec = serde_json::from_str(
            r#"{"frame": "habitat", "position": [0, 0, 0], "rotation": [0, 2e6, 0, 1]}"#,
        )
        .unwrap();
        assert_eq!(pose.pose().unwrap_err().field.as_deref(), Some("pose.rotation[1]"));
        // A quarter turn about +Y in Habitat's frame is a yaw of π/2 in ours.
        let half = std::f64::consts::FRAC_1_SQRT_2;
        let pose: PoseSpec = serde_json::from_str(&format!(
            r#"{{"frame": "habitat", "position": [1, 0, 2], "rotation": [0, {half}, 0, {half}]}}"#
        ))
        .unwrap();
        let yaw = pose.pose().unwrap().yaw_rad;
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{yaw}");
    }
}
