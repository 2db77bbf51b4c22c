//! Foxglove messages of a step, typed (the SDK's `foxglove::messages`, protobuf on the wire).

use foxglove::messages as fg;
use rememnav_geometry::{Isometry3, Point3};

/// Nanoseconds per second: step t is logged at t seconds.
pub(crate) const NS_PER_S: u64 = 1_000_000_000;

/// `sec` whole seconds (a step number: far below `u32::MAX`).
pub(crate) fn timestamp(sec: u64) -> fg::Timestamp {
    fg::Timestamp::new(u32::try_from(sec).unwrap_or(u32::MAX), 0)
}

/// An RGBA colour (components in 0..=1).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rgba(pub(crate) f64, pub(crate) f64, pub(crate) f64, pub(crate) f64);

impl Rgba {
    fn color(self) -> fg::Color {
        fg::Color { r: self.0, g: self.1, b: self.2, a: self.3 }
    }
}

fn vector3(x: f64, y: f64, z: f64) -> fg::Vector3 {
    fg::Vector3 { x, y, z }
}

/// A pose at `p` with no rotation.
fn pose_at(p: &Point3) -> fg::Pose {
    fg::Pose {
        position: Some(vector3(p.x, p.y, p.z)),
        orientation: Some(fg::Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
    }
}

/// `foxglove.CompressedImage` holding `bytes` (JPEG or PNG, as `format` says).
pub(crate) fn compressed_image(
    sec: u64,
    frame_id: &str,
    format: &str,
    bytes: Vec<u8>,
) -> fg::CompressedImage {
    fg::CompressedImage {
        timestamp: Some(timestamp(sec)),
        frame_id: frame_id.to_owned(),
        data: bytes.into(),
        format: format.to_owned(),
    }
}

/// `foxglove.RawImage` with `16UC1`: depth in whole millimetres (little-endian), 0 where there
/// is no reading; depths beyond 65.535 m are clamped (the cameras see at most 10 m).
pub(crate) fn depth_image(
    sec: u64,
    frame_id: &str,
    width: u32,
    height: u32,
    depth: &[f32],
) -> fg::RawImage {
    let bytes: Vec<u8> = depth
        .iter()
        .flat_map(|&d| {
            let mm = if d.is_finite() && d > 0.0 { (d * 1000.0).round().min(65535.0) } else { 0.0 };
            #[allow(
                clippy::cast_possible_truncation,
                clippy::cast_sign_loss,
                reason = "in 0..=65535"
            )]
            (mm as u16).to_le_bytes()
        })
        .collect();
    fg::RawImage {
        timestamp: Some(timestamp(sec)),
        frame_id: frame_id.to_owned(),
        width,
        height,
        encoding: "16UC1".to_owned(),
        step: width.saturating_mul(2),
        data: bytes.into(),
    }
}

/// `foxglove.RawImage` with `mono8`: 255 where the mask is set, 0 elsewhere.
pub(crate) fn mask_image(
    sec: u64,
    frame_id: &str,
    width: u32,
    height: u32,
    mask: &[bool],
) -> fg::RawImage {
    fg::RawImage {
        timestamp: Some(timestamp(sec)),
        frame_id: frame_id.to_owned(),
        width,
        height,
        encoding: "mono8".to_owned(),
        step: width,
        data: mask.iter().map(|&m| if m { 255 } else { 0 }).collect::<Vec<u8>>().into(),
    }
}

/// One `foxglove.FrameTransform`: `parent_from_child`.
pub(crate) fn frame_transform(
    sec: u64,
    parent: &str,
    child: &str,
    parent_from_child: &Isometry3,
) -> fg::FrameTransform {
    let t = &parent_from_child.translation.vector;
    let q = parent_from_child.rotation.coords;
    fg::FrameTransform {
        timestamp: Some(timestamp(sec)),
        parent_frame_id: parent.to_owned(),
        child_frame_id: child.to_owned(),
        translation: Some(vector3(t.x, t.y, t.z)),
        rotation: Some(fg::Quaternion { x: q.x, y: q.y, z: q.z, w: q.w }),
    }
}

/// `foxglove.Log`.
pub(crate) fn log(sec: u64, level: fg::log::Level, message: &str) -> fg::Log {
    fg::Log {
        timestamp: Some(timestamp(sec)),
        level: level as i32,
        message: message.to_owned(),
        name: "rememnav.agent".to_owned(),
        file: String::new(),
        line: 0,
    }
}

/// A `foxglove.SceneEntity` in `world`, kept until replaced (no lifetime), built up by
/// primitive.
#[derive(Debug)]
pub(crate) struct Entity(fg::SceneEntity);

impl Entity {
    pub(crate) fn new(sec: u64, id: impl Into<String>) -> Self {
        Self(fg::SceneEntity {
            timestamp: Some(timestamp(sec)),
            frame_id: "world".to_owned(),
            id: id.into(),
            lifetime: Some(fg::Duration::new(0, 0)),
            ..fg::SceneEntity::default()
        })
    }

    pub(crate) fn metadata(&mut self, key: &str, value: &str) -> &mut Self {
        self.0.metadata.push(fg::KeyValuePair { key: key.to_owned(), value: value.to_owned() });
        self
    }

    pub(crate) fn sphere(&mut self, at: &Point3, diameter_m: f64, color: Rgba) -> &mut Self {
        self.0.spheres.push(fg::SpherePrimitive {
            pose: Some(pose_at(at)),
            size: Some(vector3(diameter_m, diameter_m, diameter_m)),
            color: Some(color.color()),
        });
        self
    }

    pub(crate) fn cube(&mut self, at: &Point3, side_m: f64, color: Rgba) -> &mut Self {
        self.0.cubes.push(fg::CubePrimitive {
            pose: Some(pose_at(at)),
            size: Some(vector3(side_m, side_m, side_m)),
            color: Some(color.color()),
        });
        self
    }

    /// A line strip through `points`.
    pub(crate) fn line_strip(
        &mut self,
        points: &[Point3],
        thickness_m: f64,
        color: Rgba,
    ) -> &mut Self {
        if points.len() >= 2 {
            self.0.lines.push(fg::LinePrimitive {
                r#type: fg::line_primitive::Type::LineStrip as i32,
                pose: Some(pose_at(&Point3::origin())),
                thickness: thickness_m,
                scale_invariant: false,
                points: points.iter().map(|p| fg::Point3 { x: p.x, y: p.y, z: p.z }).collect(),
                color: Some(color.color()),
                colors: Vec::new(),
                indices: Vec::new(),
            });
        }
        self
    }

    pub(crate) fn text(&mut self, at: &Point3, text: &str, color: Rgba) -> &mut Self {
        self.0.texts.push(fg::TextPrimitive {
            pose: Some(pose_at(at)),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: Some(color.color()),
            text: text.to_owned(),
        });
        self
    }
}

/// `foxglove.SceneUpdate` without deletions.
pub(crate) fn scene_update(entities: Vec<Entity>) -> fg::SceneUpdate {
    fg::SceneUpdate { deletions: Vec::new(), entities: entities.into_iter().map(|e| e.0).collect() }
}
