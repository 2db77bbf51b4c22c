//! The JSON Schemas of the recorded channels, embedded at build time.
//!
//! The `foxglove.*` files are the official schemas from foxglove/foxglove-sdk@ca8a1ced73b2
//! (`schemas/jsonschema/`, MIT, see `schemas/LICENSE-foxglove`); `Decision.json` is ours.

/// `foxglove.CompressedImage`.
pub(crate) const COMPRESSED_IMAGE: Schema =
    Schema { name: "foxglove.CompressedImage", data: include_str!("schemas/CompressedImage.json") };
/// `foxglove.RawImage`.
pub(crate) const RAW_IMAGE: Schema =
    Schema { name: "foxglove.RawImage", data: include_str!("schemas/RawImage.json") };
/// `foxglove.FrameTransforms`.
pub(crate) const FRAME_TRANSFORMS: Schema =
    Schema { name: "foxglove.FrameTransforms", data: include_str!("schemas/FrameTransforms.json") };
/// `foxglove.SceneUpdate`.
pub(crate) const SCENE_UPDATE: Schema =
    Schema { name: "foxglove.SceneUpdate", data: include_str!("schemas/SceneUpdate.json") };
/// `foxglove.Log`.
pub(crate) const LOG: Schema =
    Schema { name: "foxglove.Log", data: include_str!("schemas/Log.json") };
/// `rememnav.Decision`.
pub(crate) const DECISION: Schema =
    Schema { name: DECISION_SCHEMA_NAME, data: include_str!("schemas/Decision.json") };

/// The schema name of the `/decision` channel.
pub const DECISION_SCHEMA_NAME: &str = "rememnav.Decision";

/// A schema: its name (the file's `title`) and its JSON text.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Schema {
    pub(crate) name: &'static str,
    pub(crate) data: &'static str,
}

/// The schema (name, JSON Schema text) that a recording uses for `topic`, or `None` for a topic
/// that recordings do not have.
pub fn schema_for_topic(topic: &str) -> Option<(&'static str, &'static str)> {
    let schema = match topic {
        "/panorama" | "/action/annotated" | "/action/approach" => COMPRESSED_IMAGE,
        "/tf" => FRAME_TRANSFORMS,
        "/scene" => SCENE_UPDATE,
        "/decision" => DECISION,
        "/log" => LOG,
        t if t.starts_with("/views/") && t.ends_with("/image") => COMPRESSED_IMAGE,
        t if t.starts_with("/views/") && t.ends_with("/depth") => RAW_IMAGE,
        _ => return None,
    };
    Some((schema.name, schema.data))
}
