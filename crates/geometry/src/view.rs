//! The six panorama views (the paper's set 𝒜).

use std::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::GeometryError;
use crate::math::Real;

/// One of the six views of a decision step, α ∈ {30°, 90°, 150°, 210°, 270°, 330°}.
///
/// α is measured **clockwise** from the agent's heading (WMNav turns right to scan), so the
/// camera of view α looks along yaw `ψ − α` (see [`ViewLabel::camera_yaw`]). `Deg90` looks to the
/// agent's right, `Deg270` to its left; no view looks straight ahead (30° and 330° flank it).
///
/// Serialised as the number of degrees (`30`, `90`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ViewLabel {
    /// α = 30°, front right.
    Deg30,
    /// α = 90°, right.
    Deg90,
    /// α = 150°, back right.
    Deg150,
    /// α = 210°, back left.
    Deg210,
    /// α = 270°, left.
    Deg270,
    /// α = 330°, front left.
    Deg330,
}

impl ViewLabel {
    /// All six views in panorama order (α ascending).
    pub const ALL: [ViewLabel; 6] = [
        ViewLabel::Deg30,
        ViewLabel::Deg90,
        ViewLabel::Deg150,
        ViewLabel::Deg210,
        ViewLabel::Deg270,
        ViewLabel::Deg330,
    ];

    /// α in whole degrees, as shown to a VLM ("Angle 30").
    pub const fn degrees(self) -> u16 {
        match self {
            ViewLabel::Deg30 => 30,
            ViewLabel::Deg90 => 90,
            ViewLabel::Deg150 => 150,
            ViewLabel::Deg210 => 210,
            ViewLabel::Deg270 => 270,
            ViewLabel::Deg330 => 330,
        }
    }

    /// α in radians (clockwise from the heading, so a positive α turns right).
    pub fn alpha_rad(self) -> Real {
        Real::from(self.degrees()).to_radians()
    }

    /// The view for α degrees.
    ///
    /// # Errors
    /// [`GeometryError::UnknownView`] unless `degrees` is one of the six labels.
    pub fn from_degrees(degrees: i64) -> Result<Self, GeometryError> {
        Self::ALL
            .into_iter()
            .find(|v| i64::from(v.degrees()) == degrees)
            .ok_or(GeometryError::UnknownView { degrees })
    }

    /// Position in [`ViewLabel::ALL`] (0 for 30°, …, 5 for 330°).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Yaw of this view's camera in the world given the body yaw ψ: `ψ − α`, wrapped to `(−π, π]`.
    pub fn camera_yaw(self, body_yaw_rad: Real) -> Real {
        crate::wrap_angle(body_yaw_rad - self.alpha_rad())
    }

    /// Cell of this view in the 2×3 panorama tiling, as `(row, column)`: 30, 90, 150 on the top
    /// row and 210, 270, 330 on the bottom row.
    pub const fn panorama_tile(self) -> (usize, usize) {
        let i = self.index();
        (i / 3, i % 3)
    }
}

impl fmt::Display for ViewLabel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.degrees())
    }
}

impl Serialize for ViewLabel {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_u16(self.degrees())
    }
}

impl<'de> Deserialize<'de> for ViewLabel {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let degrees = i64::deserialize(deserializer)?;
        ViewLabel::from_degrees(degrees).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    #[test]
    fn labels_round_trip_through_degrees_and_index() {
        for (i, view) in ViewLabel::ALL.into_iter().enumerate() {
            assert_eq!(view.index(), i);
            assert_eq!(ViewLabel::from_degrees(i64::from(view.degrees())).unwrap(), view);
        }
        assert_eq!(
            ViewLabel::from_degrees(45).unwrap_err().to_string(),
            "view angle must be one of 30, 90, 150, 210, 270, 330 degrees, got 45"
        );
    }

    #[test]
    fn camera_yaw_is_clockwise_from_heading() {
        // Heading +X: view 90 looks along −Y (the agent's right), view 270 along +Y (its left).
        assert_relative_eq!(ViewLabel::Deg90.camera_yaw(0.0), -PI / 2.0, epsilon = 1e-12);
        assert_relative_eq!(ViewLabel::Deg270.camera_yaw(0.0), PI / 2.0, epsilon = 1e-12);
        assert_relative_eq!(ViewLabel::Deg30.camera_yaw(PI / 2.0), PI / 3.0, epsilon = 1e-12);
        assert_relative_eq!(ViewLabel::Deg210.camera_yaw(0.0), 5.0 * PI / 6.0, epsilon = 1e-12);
    }

    #[test]
    fn panorama_tiles_are_two_rows_of_three() {
        let tiles: Vec<_> = ViewLabel::ALL.iter().map(|v| v.panorama_tile()).collect();
        assert_eq!(tiles, vec![(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]);
    }

    #[test]
    fn serialises_as_degrees() {
        assert_eq!(serde_json::to_string(&ViewLabel::Deg150).unwrap(), "150");
        let v: ViewLabel = serde_json::from_str("330").unwrap();
        assert_eq!(v, ViewLabel::Deg330);
        let err = serde_json::from_str::<ViewLabel>("31").unwrap_err();
        assert!(err.to_string().contains("got 31"), "{err}");
    }
}
