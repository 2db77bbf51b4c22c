//! The goal-position buffer 𝓖ₜ and the internal stop rule (paper Eq. 13–15).

use rememnav_geometry::{Point3, Real};
use serde::{Deserialize, Serialize};

use crate::error::MemoryError;

/// The paper's internal stop distance `d_stop` = 0.8 m (planar, to the mean goal estimate).
pub const DEFAULT_STOP_DISTANCE_M: Real = 0.8;

/// Goal estimates **g**ₜʷ gathered while approaching a verified target.
///
/// The agent stops once the planar distance from its position to the mean estimate,
/// `d_goal = ‖(pₜ − ḡₜ)_xy‖₂`, drops below `d_stop`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GoalBuffer {
    estimates: Vec<Point3>,
}

impl GoalBuffer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a goal estimate (the world endpoint of the arrow chosen toward a verified target,
    /// Eq. 13).
    ///
    /// # Errors
    /// [`MemoryError::NonFinitePosition`] for a NaN or infinite estimate (nothing is added).
    pub fn push(&mut self, estimate_in_world: Point3) -> Result<(), MemoryError> {
        let p = estimate_in_world;
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(MemoryError::NonFinitePosition {
                what: "goal estimate",
                position: [p.x, p.y, p.z],
            });
        }
        self.estimates.push(p);
        Ok(())
    }

    /// The estimates in the order they were added.
    pub fn estimates(&self) -> &[Point3] {
        &self.estimates
    }

    /// Number of estimates, |𝓖ₜ|.
    pub fn len(&self) -> usize {
        self.estimates.len()
    }

    /// Whether no estimate has been added.
    pub fn is_empty(&self) -> bool {
        self.estimates.is_empty()
    }

    /// ḡₜʷ = (1/|𝓖ₜ|) Σ **g**ᵢʷ (Eq. 14), or `None` when the buffer is empty.
    pub fn mean(&self) -> Option<Point3> {
        if self.estimates.is_empty() {
            return None;
        }
        let sum = self.estimates.iter().fold(rememnav_geometry::Vec3::zeros(), |s, g| s + g.coords);
        Some(Point3::from(sum / self.estimates.len() as Real))
    }

    /// `d_goal = ‖(pₜʷ − ḡₜʷ)_xy‖₂` (Eq. 15), or `None` when the buffer is empty.
    pub fn planar_distance(&self, position: &Point3) -> Option<Real> {
        self.mean().map(|g| (position.x - g.x).hypot(position.y - g.y))
    }

    /// Whether the agent at `position` should stop: the buffer is non-empty and
    /// `d_goal < d_stop_m` (strictly).
    pub fn should_stop(&self, position: &Point3, d_stop_m: Real) -> bool {
        self.planar_distance(position).is_some_and(|d| d < d_stop_m)
    }

    /// Forgets every estimate (a new episode).
    pub fn clear(&mut self) {
        self.estimates.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn mean_and_planar_distance_by_hand() {
        let mut g = GoalBuffer::new();
        assert_eq!(g.mean(), None);
        assert!(!g.should_stop(&Point3::origin(), 0.8), "an empty buffer never stops");
        g.push(Point3::new(2.0, 0.0, 0.0)).unwrap();
        g.push(Point3::new(4.0, 2.0, 0.0)).unwrap();
        g.push(Point3::new(3.0, 1.0, 3.0)).unwrap();
        // mean = ((2+4+3)/3, (0+2+1)/3, (0+0+3)/3) = (3, 1, 1)
        assert_relative_eq!(g.mean().unwrap(), Point3::new(3.0, 1.0, 1.0), epsilon = 1e-12);
        // from (3, 1.5, 0): planar distance |(0, 0.5)| = 0.5, z ignored
        let p = Point3::new(3.0, 1.5, 0.0);
        assert_relative_eq!(g.planar_distance(&p).unwrap(), 0.5, epsilon = 1e-12);
        assert!(g.should_stop(&p, DEFAULT_STOP_DISTANCE_M));
        // from (3.6, 1.8, 0): |(0.6, 0.8)| = 1.0 ≥ 0.8
        let q = Point3::new(3.6, 1.8, 0.0);
        assert_relative_eq!(g.planar_distance(&q).unwrap(), 1.0, epsilon = 1e-12);
        assert!(!g.should_stop(&q, DEFAULT_STOP_DISTANCE_M));
    }

    #[test]
    fn stop_is_strict_at_the_threshold() {
        let mut g = GoalBuffer::new();
        g.push(Point3::new(0.5, 0.0, 0.0)).unwrap();
        assert!(!g.should_stop(&Point3::origin(), 0.5));
        assert!(g.should_stop(&Point3::origin(), 0.500_001));
    }

    #[test]
    fn non_finite_estimates_are_refused() {
        let mut g = GoalBuffer::new();
        let err = g.push(Point3::new(f64::NAN, 0.0, 0.0)).unwrap_err();
        assert!(err.to_string().starts_with("goal estimate must have finite coordinates"), "{err}");
        assert!(g.is_empty());
    }
}
