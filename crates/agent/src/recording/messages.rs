//! Foxglove message bodies as JSON values (every field the schemas mark required is present).

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use rememnav_geometry::{Isometry3, Point3};
use serde_json::{Value, json};

/// Nanoseconds per second: step t is logged at t seconds.
pub(crate) const NS_PER_S: u64 = 1_000_000_000;

/// `{sec, nsec}` for whole seconds.
pub(crate) fn timestamp(sec: u64) -> Value {
    json!({ "sec": sec, "nsec": 0 })
}

/// An RGBA colour (components in 0..=1).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rgba(pub(crate) f64, pub(crate) f64, pub(crate) f64, pub(crate) f64);

impl Rgba {
    fn json(self) -> Value {
        json!({ "r": self.0, "g": self.1, "b": self.2, "a": self.3 })
    }
}

fn vector3(x: f64, y: f64, z: f64) -> Value {
    json!({ "x": x, "y": y, "z": z })
}

fn identity_orientation() -> Value {
    json!({ "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 })
}

/// A pose at `p` with no rotation.
fn pose_at(p: &Point3) -> Value {
    json!({ "position": vector3(p.x, p.y, p.z), "orientation": identity_orientation() })
}

/// `foxglove.CompressedImage`.
pub(crate) fn compressed_image(sec: u64, frame_id: &str, format: &str, bytes: &[u8]) -> Value {
    json!({
        "timestamp": timestamp(sec),
        "frame_id": frame_id,
        "data": BASE64.encode(bytes),
        "format": format,
    })
}

/// `foxglove.RawImage` with `32FC1` (little-endian metres).
pub(crate) fn depth_image(
    sec: u64,
    frame_id: &str,
    width: u32,
    height: u32,
    depth: &[f32],
) -> Value {
    let bytes: Vec<u8> = depth.iter().flat_map(|d| d.to_le_bytes()).collect();
    json!({
        "timestamp": timestamp(sec),
        "frame_id": frame_id,
        "width": width,
        "height": height,
        "encoding": "32FC1",
        "step": width * 4,
        "data": BASE64.encode(bytes),
    })
}

/// One `foxglove.FrameTransform`: `parent_from_child`.
pub(crate) fn frame_transform(
    sec: u64,
    parent: &str,
    child: &str,
    parent_from_child: &Isometry3,
) -> Value {
    let t = &parent_from_child.translation.vector;
    let q = parent_from_child.rotation.coords;
    json!({
        "timestamp": timestamp(sec),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": vector3(t.x, t.y, t.z),
        "rotation": { "x": q.x, "y": q.y, "z": q.z, "w": q.w },
    })
}

/// `foxglove.Log`.
pub(crate) fn log(sec: u64, level: u8, message: &str) -> Value {
    json!({
        "timestamp": timestamp(sec),
        "level": level,
        "message": message,
        "name": "rememnav.agent",
        "file": "",
        "line": 0,
    })
}

/// Log levels of `foxglove.Log`.
pub(crate) const LOG_INFO: u8 = 2;
/// Log levels of `foxglove.Log`.
pub(crate) const LOG_WARNING: u8 = 3;

/// A `foxglove.SceneEntity` in `world`, kept until replaced (zero lifetime), built up by
/// primitive.
#[derive(Debug)]
pub(crate) struct Entity {
    sec: u64,
    id: String,
    metadata: Vec<Value>,
    cubes: Vec<Value>,
    spheres: Vec<Value>,
    lines: Vec<Value>,
    texts: Vec<Value>,
}

impl Entity {
    pub(crate) fn new(sec: u64, id: impl Into<String>) -> Self {
        Self {
            sec,
            id: id.into(),
            metadata: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            lines: Vec::new(),
            texts: Vec::new(),
        }
    }

    pub(crate) fn metadata(&mut self, key: &str, value: &str) -> &mut Self {
        self.metadata.push(json!({ "key": key, "value": value }));
        self
    }

    pub(crate) fn sphere(&mut self, at: &Point3, diameter_m: f64, color: Rgba) -> &mut Self {
        self.spheres.push(json!({
            "pose": pose_at(at),
            "size": vector3(diameter_m, diameter_m, diameter_m),
            "color": color.json(),
        }));
        self
    }

    pub(crate) fn cube(&mut self, at: &Point3, side_m: f64, color: Rgba) -> &mut Self {
        self.cubes.push(json!({
            "pose": pose_at(at),
            "size": vector3(side_m, side_m, side_m),
            "color": color.json(),
        }));
        self
    }

    /// A line strip (type 0) through `points`.
    pub(crate) fn line_strip(
        &mut self,
        points: &[Point3],
        thickness_m: f64,
        color: Rgba,
    ) -> &mut Self {
        if points.len() >= 2 {
            let points: Vec<Value> = points.iter().map(|p| vector3(p.x, p.y, p.z)).collect();
            self.lines.push(json!({
                "type": 0,
                "pose": pose_at(&Point3::origin()),
                "thickness": thickness_m,
                "scale_invariant": false,
                "points": points,
                "color": color.json(),
                "colors": [],
                "indices": [],
            }));
        }
        self
    }

    pub(crate) fn text(&mut self, at: &Point3, text: &str, color: Rgba) -> &mut Self {
        self.texts.push(json!({
            "pose": pose_at(at),
            "billboard": true,
            "font_size": 14.0,
            "scale_invariant": true,
            "color": color.json(),
            "text": text,
        }));
        self
    }

    pub(crate) fn into_json(self) -> Value {
        json!({
            "timestamp": timestamp(self.sec),
            "frame_id": "world",
            "id": self.id,
            "lifetime": { "sec": 0, "nsec": 0 },
            "frame_locked": false,
            "metadata": self.metadata,
            "arrows": [],
            "cubes": self.cubes,
            "spheres": self.spheres,
            "cylinders": [],
            "lines": self.lines,
            "triangles": [],
            "texts": self.texts,
            "models": [],
        })
    }
}

/// `foxglove.SceneUpdate` without deletions.
pub(crate) fn scene_update(entities: Vec<Entity>) -> Value {
    let entities: Vec<Value> = entities.into_iter().map(Entity::into_json).collect();
    json!({ "deletions": [], "entities": entities })
}
