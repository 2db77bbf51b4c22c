//! ObjectNav metrics, exactly as habitat-lab defines them (`tasks/nav/nav.py`).
//!
//! * **DistanceToGoal** (DTG): geodesic distance from the agent to the nearest view point of any
//!   instance of the target category.
//! * **Success**: STOP was called **and** DTG < `success_distance` (strictly). Running out of steps
//!   is a failure wherever the agent stands. The paper's protocol uses 1.0 m; Habitat's strict
//!   protocol 0.1 m.
//! * **SPL**: `success · d* / max(d*, p)`, with `d*` the DTG measured at reset and `p` the sum of
//!   the 3-D Euclidean lengths of every executed displacement.
//! * **SoftSPL**: `max(0, 1 − DTG / d*) · d* / max(d*, p)`.
//!
//! Cases Habitat leaves undefined (it divides by zero or gets `inf`) are pinned here:
//! an unreachable start (`d*` = `None`) scores 0 on everything; `d* = 0` gives a path ratio of 1
//! when `p = 0` and a soft score of 1 only when the final DTG is 0; an unreachable final position
//! (DTG `None`) fails and has soft score 0.

use rememnav_geometry::{Point3, Real};
use serde::{Deserialize, Serialize};

/// The paper's success distance (WMNav protocol), 1.0 m.
pub const PAPER_SUCCESS_DISTANCE_M: Real = 1.0;
/// Habitat's strict ObjectNav success distance, 0.1 m.
pub const HABITAT_SUCCESS_DISTANCE_M: Real = 0.1;

/// The metrics of one finished episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Whether STOP was called within the success distance.
    pub success: bool,
    /// Success weighted by path length.
    pub spl: Real,
    /// Soft SPL.
    pub soft_spl: Real,
    /// Final distance to goal (metres), `None` if unreachable.
    pub distance_to_goal: Option<Real>,
    /// `d*`: distance to goal at reset (metres), `None` if unreachable.
    pub start_distance: Option<Real>,
    /// `p`: length of the executed path (metres).
    pub path_length: Real,
    /// Whether the agent called STOP.
    pub stop_called: bool,
}

/// Accumulates one episode's path and scores it at the end.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeMetricsTracker {
    success_distance_m: Real,
    start_distance: Option<Real>,
    last_position: Point3,
    path_length: Real,
}

impl EpisodeMetricsTracker {
    /// Starts an episode at `start` with DTG `start_distance` (`d*`).
    pub fn new(success_distance_m: Real, start: Point3, start_distance: Option<Real>) -> Self {
        Self { success_distance_m, start_distance, last_position: start, path_length: 0.0 }
    }

    /// Records that the agent is now at `position`: `p += ‖position − previous‖₂`.
    pub fn moved_to(&mut self, position: Point3) {
        self.path_length += (position - self.last_position).norm();
        self.last_position = position;
    }

    /// The path length so far.
    pub fn path_length(&self) -> Real {
        self.path_length
    }

    /// Scores the episode given whether STOP was called and the final DTG.
    pub fn finish(&self, stop_called: bool, distance_to_goal: Option<Real>) -> EpisodeMetrics {
        let p = self.path_length;
        let (success, spl, soft_spl) = match (self.start_distance, distance_to_goal) {
            (Some(d_star), Some(dtg)) => {
                let success = stop_called && dtg < self.success_distance_m;
                let ratio = if d_star == 0.0 && p == 0.0 { 1.0 } else { d_star / d_star.max(p) };
                let soft = if d_star == 0.0 {
                    if dtg == 0.0 { 1.0 } else { 0.0 }
                } else {
                    (1.0 - dtg / d_star).max(0.0)
                };
                (success, if success { ratio } else { 0.0 }, soft * ratio)
            }
            _ => (false, 0.0, 0.0),
        };
        EpisodeMetrics {
            success,
            spl,
            soft_spl,
            distance_to_goal,
            start_distance: self.start_distance,
            path_length: p,
            stop_called,
        }
    }
}

/// Means over a set of episodes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AggregateMetrics {
    /// Episodes aggregated.
    pub episodes: usize,
    /// Success rate.
    pub success_rate: Real,
    /// Mean SPL.
    pub spl: Real,
    /// Mean SoftSPL.
    pub soft_spl: Real,
    /// Mean final DTG over the episodes whose DTG is defined.
    pub distance_to_goal: Option<Real>,
    /// Episodes whose final DTG was undefined (unreachable), left out of the DTG mean.
    pub unreachable: usize,
}

impl AggregateMetrics {
    /// Aggregates episodes (all zeros and `None` for an empty set).
    pub fn of<'a>(episodes: impl IntoIterator<Item = &'a EpisodeMetrics>) -> Self {
        let (mut n, mut s, mut spl, mut soft, mut dtg, mut dtg_n) =
            (0usize, 0.0, 0.0, 0.0, 0.0, 0usize);
        for e in episodes {
            n += 1;
            s += if e.success { 1.0 } else { 0.0 };
            spl += e.spl;
            soft += e.soft_spl;
            if let Some(d) = e.distance_to_goal {
                dtg += d;
                dtg_n += 1;
            }
        }
        let mean = |x: Real| if n == 0 { 0.0 } else { x / n as Real };
        Self {
            episodes: n,
            success_rate: mean(s),
            spl: mean(spl),
            soft_spl: mean(soft),
            distance_to_goal: (dtg_n > 0).then(|| dtg / dtg_n as Real),
            unreachable: n - dtg_n,
        }
    }
}

/// Aggregates per key (e.g. per target category), in key order.
pub fn aggregate_by<'a, K: Ord + Clone + 'a>(
    episodes: impl IntoIterator<Item = (&'a K, &'a EpisodeMetrics)>,
) -> std::collections::BTreeMap<K, AggregateMetrics> {
    let mut groups: std::collections::BTreeMap<K, Vec<&EpisodeMetrics>> =
        std::collections::BTreeMap::new();
    for (k, m) in episodes {
        groups.entry(k.clone()).or_default().push(m);
    }
    groups.into_iter().map(|(k, ms)| (k, AggregateMetrics::of(ms))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn walk(tracker: &mut EpisodeMetricsTracker, points: &[(Real, Real, Real)]) {
        for &(x, y, z) in points {
            tracker.moved_to(Point3::new(x, y, z));
        }
    }

    #[test]
    fn spl_by_hand() {
        // d* = 4 m; path (0,0,0) → (3,0,0) → (3,4,0): p = 3 + 4 = 7; stop at DTG 0.5 < 1.0.
        let mut t = EpisodeMetricsTracker::new(1.0, Point3::origin(), Some(4.0));
        walk(&mut t, &[(3.0, 0.0, 0.0), (3.0, 4.0, 0.0)]);
        let m = t.finish(true, Some(0.5));
        assert!(m.success);
        assert_relative_eq!(m.path_length, 7.0);
        assert_relative_eq!(m.spl, 4.0 / 7.0);
        // SoftSPL = (1 − 0.5/4) · 4/7 = 0.875 · 0.571428… = 0.5
        assert_relative_eq!(m.soft_spl, 0.5);
    }

    #[test]
    fn path_shorter_than_d_star_cannot_raise_spl_above_success() {
        // p = 2 < d* = 5 (the agent was "teleported" or d* overestimates): SPL = 1 · 5/max(5, 2) = 1.
        let mut t = EpisodeMetricsTracker::new(1.0, Point3::origin(), Some(5.0));
        walk(&mut t, &[(2.0, 0.0, 0.0)]);
        let m = t.finish(true, Some(0.2));
        assert_relative_eq!(m.spl, 1.0);
        assert!(m.spl <= 1.0);
    }

    #[test]
    fn no_stop_is_failure_even_at_the_goal() {
        let mut t = EpisodeMetricsTracker::new(1.0, Point3::origin(), Some(3.0));
        walk(&mut t, &[(3.0, 0.0, 0.0)]);
        let m = t.finish(false, Some(0.0));
        assert!(!m.success);
        assert_eq!(m.spl, 0.0);
        // SoftSPL still rewards progress: (1 − 0/3) · 3/3 = 1.
        assert_relative_eq!(m.soft_spl, 1.0);
    }

    #[test]
    fn success_distance_is_strict() {
        let t = EpisodeMetricsTracker::new(1.0, Point3::origin(), Some(2.0));
        assert!(!t.finish(true, Some(1.0)).success);
        assert!(t.finish(true, Some(0.999)).success);
        let strict =
            EpisodeMetricsTracker::new(HABITAT_SUCCESS_DISTANCE_M, Point3::origin(), Some(2.0));
        assert!(!strict.finish(true, Some(0.5)).success);
    }

    #[test]
    fn vertical_motion_counts_in_the_path() {
        let mut t = EpisodeMetricsTracker::new(1.0, Point3::origin(), Some(1.0));
        walk(&mut t, &[(0.0, 0.0, 2.0)]);
        assert_relative_eq!(t.path_length(), 2.0);
    }

    #[test]
    fn unreachable_goals_score_zero() {
        let t = EpisodeMetricsTracker::new(1.0, Point3::origin(), None);
        let m = t.finish(true, None);
        assert!(!m.success);
        assert_eq!((m.spl, m.soft_spl), (0.0, 0.0));
        let t = EpisodeMetricsTracker::new(1.0, Point3::origin(), Some(2.0));
        let m = t.finish(true, None);
        assert!(!m.success && m.soft_spl == 0.0);
    }

    #[test]
    fn aggregate_of_several_episodes() {
        // (success, spl, soft, dtg): (1, 0.5, 0.6, 0.4), (0, 0, 0.3, 3.0), (1, 1.0, 1.0, 0.1), unreachable.
        let e = |success, spl, soft_spl, dtg| EpisodeMetrics {
            success,
            spl,
            soft_spl,
            distance_to_goal: dtg,
            start_distance: Some(5.0),
            path_length: 6.0,
            stop_called: true,
        };
        let eps = [
            e(true, 0.5, 0.6, Some(0.4)),
            e(false, 0.0, 0.3, Some(3.0)),
            e(true, 1.0, 1.0, Some(0.1)),
            e(false, 0.0, 0.0, None),
        ];
        let a = AggregateMetrics::of(&eps);
        assert_eq!(a.episodes, 4);
        assert_relative_eq!(a.success_rate, 0.5);
        assert_relative_eq!(a.spl, 1.5 / 4.0);
        assert_relative_eq!(a.soft_spl, 1.9 / 4.0);
        assert_relative_eq!(a.distance_to_goal.unwrap(), 3.5 / 3.0);
        assert_eq!(a.unreachable, 1);
        let empty = AggregateMetrics::of(&[]);
        assert_eq!((empty.episodes, empty.distance_to_goal), (0, None));
    }

    #[test]
    fn per_category_aggregates() {
        let e = |success: bool, spl| EpisodeMetrics {
            success,
            spl,
            soft_spl: spl,
            distance_to_goal: Some(if success { 0.5 } else { 2.0 }),
            start_distance: Some(4.0),
            path_length: 5.0,
            stop_called: true,
        };
        let rows = [
            ("bed", e(true, 0.8)),
            ("chair", e(false, 0.0)),
            ("bed", e(false, 0.0)),
            ("chair", e(true, 0.4)),
        ];
        let by = aggregate_by(rows.iter().map(|(k, m)| (k, m)));
        assert_eq!(by.keys().copied().collect::<Vec<_>>(), vec!["bed", "chair"]);
        assert_relative_eq!(by["bed"].success_rate, 0.5);
        assert_relative_eq!(by["bed"].spl, 0.4);
        assert_relative_eq!(by["chair"].spl, 0.2);
        assert_relative_eq!(by["chair"].distance_to_goal.unwrap(), 1.25);
    }

    #[test]
    fn zero_start_distance_is_defined() {
        let t = EpisodeMetricsTracker::new(1.0, Point3::origin(), Some(0.0));
        let m = t.finish(true, Some(0.0));
        assert!(m.success);
        assert_eq!((m.spl, m.soft_spl), (1.0, 1.0));
    }
}
