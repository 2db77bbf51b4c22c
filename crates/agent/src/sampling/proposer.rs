//! From traced rays to spaced candidate moves: VLMnav's action proposer (§ 1.5) for exploration
//! and WMNav's goal proposer (§ 2.8) for the approach.
//!
//! Choices (compare with `shared/reference/vlm-navigators.md` §§ 1.5, 2.8):
//!
//! * **Spacing unit.** VLMnav/WMNav compare `HFOV_deg / 360` directly with radians; we take
//!   `config.spacing_rad` as an explicit radian value (0.2194 rad for the 79° camera), which
//!   reproduces their effective spacing.
//! * **Angles.** Rays are grouped by θ (minimum r per θ). Angles are compared on the circle
//!   (`|wrap(θa − θb)|`) and swept in the order of their offsets from the rays' circular mean
//!   direction, so that a view whose fan straddles ±π (views 150 and 210) sweeps as one fan.
//! * **Explore.** `length = clip_fraction · r`, kept when `> min_arrow_m`; nothing kept → empty
//!   (the loop then falls back to another view). With `explore_bias > 0`, the unexplored ones are
//!   swept both ways from the longest with spacing `> 0.9 · spacing_rad`; then explored ones,
//!   longest first (ties as for the sweep start), are added when more than
//!   `explore_bias · spacing_rad` from every chosen angle, **including explored ones added
//!   before** (VLMnav inserts a stale variable here; the intent, and our behaviour, is to add
//!   the new θ). When nothing was chosen that way
//!   (no unexplored ray, or `explore_bias = 0`), all kept candidates are swept with spacing
//!   `> spacing_rad`. Lengths are capped at `max_arrow_m`.
//! * **Approach.** No clipping, no cap, keep `r > 0`, one sweep with spacing
//!   `> goal_spacing_fraction · spacing_rad`; the explored flag is reported but not used.
//! * **Explored flag.** The probe point `explored_probe_fraction · r` along the ray, tested with
//!   [`ExploredMap::is_probe_explored`] on the map after this step's rays were marked (as VLMnav).
//! * **Sweep start.** The longest candidate; among equal lengths the one with the smallest
//!   offset from the mean direction (then the smaller θ), so the result does not depend on the
//!   order of the input.
//! * **No "turn around".** VLMnav offers action 0 (rotate π) after a cooldown and 4 default
//!   arrows when nothing projects; our agent sees a 6-view panorama every step, so neither exists:
//!   an empty result means "try another view".
//! * **Order.** Proposals come out sorted by decreasing θ around the fan's mean direction, i.e.
//!   left to right as seen from the agent.

use std::cmp::Ordering;

use rememnav_geometry::{AgentPose, Point3, PolarAction, Real, wrap_angle};
use serde::{Deserialize, Serialize};

use super::explored::ExploredMap;
use super::rays::FreeRay;
use crate::backend::ActionMode;
use crate::config::SamplingConfig;

/// Factor on `spacing_rad` between unexplored exploration arrows (VLMnav).
const UNEXPLORED_SPACING_FACTOR: Real = 0.9;

/// A candidate move before numbering.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Proposal {
    /// The move: turn θ (CCW positive, relative to the agent's heading), then go r (the arrow's
    /// length: clipped and capped when exploring, the full free distance when approaching).
    pub action: PolarAction,
    /// Free distance along the ray (metres).
    pub free_distance_m: Real,
    /// Whether the ray's probe point lies in explored space.
    pub explored: bool,
}

/// A ray after grouping, with its offset from the fan's mean direction.
#[derive(Debug, Clone, Copy)]
struct Item {
    theta_rad: Real,
    offset_rad: Real,
    free_distance_m: Real,
    length_m: Real,
    explored: bool,
}

/// Spaced candidate moves from one view's rays (see the module docs); empty when no ray is long
/// enough.
pub fn propose(
    rays: &[FreeRay],
    mode: ActionMode,
    explored: &ExploredMap,
    pose: &AgentPose,
    config: &SamplingConfig,
) -> Vec<Proposal> {
    let items = group(rays, explored, pose, config);
    let chosen = match mode {
        ActionMode::Explore => explore(items, config),
        ActionMode::Approach => {
            let kept: Vec<Item> = items
                .into_iter()
                .filter(|it| it.free_distance_m > 0.0)
                .map(|it| Item { length_m: it.free_distance_m, ..it })
                .collect();
            sweep(&kept, config.goal_spacing_fraction * config.spacing_rad)
        }
    };
    let mut chosen = chosen;
    chosen.sort_by(|a, b| b.offset_rad.total_cmp(&a.offset_rad));
    chosen
        .into_iter()
        .map(|it| Proposal {
            action: PolarAction { r_m: it.length_m, theta_rad: it.theta_rad },
            free_distance_m: it.free_distance_m,
            explored: it.explored,
        })
        .collect()
}

/// Minimum r per θ, with offsets from the circular mean direction and explored flags, sorted by
/// offset.
fn group(
    rays: &[FreeRay],
    explored: &ExploredMap,
    pose: &AgentPose,
    config: &SamplingConfig,
) -> Vec<Item> {
    let valid: Vec<(Real, Real)> = rays
        .iter()
        .filter(|r| {
            r.theta_rad.is_finite() && r.free_distance_m.is_finite() && r.free_distance_m >= 0.0
        })
        .map(|r| (wrap_angle(r.theta_rad), r.free_distance_m))
        .collect();
    let (s, c) = valid.iter().fold((0.0, 0.0), |(s, c), (t, _)| (s + t.sin(), c + t.cos()));
    let mean = if s.hypot(c) > 1e-9 { s.atan2(c) } else { valid.first().map_or(0.0, |v| v.0) };
    let mut items: Vec<Item> = valid
        .into_iter()
        .map(|(theta_rad, r)| Item {
            theta_rad,
            offset_rad: wrap_angle(theta_rad - mean),
            free_distance_m: r,
            length_m: r,
            explored: false,
        })
        .collect();
    items.sort_by(|a, b| {
        a.offset_rad.total_cmp(&b.offset_rad).then(a.free_distance_m.total_cmp(&b.free_distance_m))
    });
    // Sorted by offset then r: the first of each equal-θ run has the minimum r.
    items.dedup_by(|later, first| later.theta_rad == first.theta_rad);
    for it in &mut items {
        let yaw = pose.yaw_rad + it.theta_rad;
        let d = config.explored_probe_fraction * it.free_distance_m;
        let probe = Point3::new(
            pose.position.x + d * yaw.cos(),
            pose.position.y + d * yaw.sin(),
            pose.position.z,
        );
        it.explored = explored.is_probe_explored(&probe);
    }
    items
}

fn explore(items: Vec<Item>, config: &SamplingConfig) -> Vec<Item> {
    let kept: Vec<Item> = items
        .into_iter()
        .map(|it| Item { length_m: config.clip_fraction * it.free_distance_m, ..it })
        .filter(|it| it.length_m > config.min_arrow_m)
        .collect();
    if kept.is_empty() {
        return Vec::new();
    }
    let mut chosen = Vec::new();
    if config.explore_bias > 0.0 {
        let unexplored: Vec<Item> = kept.iter().copied().filter(|it| !it.explored).collect();
        chosen = sweep(&unexplored, UNEXPLORED_SPACING_FACTOR * config.spacing_rad);
        if !chosen.is_empty() {
            let mut explored: Vec<Item> = kept.iter().copied().filter(|it| it.explored).collect();
            explored.sort_by(longest_first);
            let min_gap = config.explore_bias * config.spacing_rad;
            for it in explored {
                if chosen.iter().all(|c| wrap_angle(c.theta_rad - it.theta_rad).abs() > min_gap) {
                    chosen.push(it);
                }
            }
        }
    }
    if chosen.is_empty() {
        chosen = sweep(&kept, config.spacing_rad);
    }
    for it in &mut chosen {
        it.length_m = it.length_m.min(config.max_arrow_m);
    }
    chosen
}

/// Longest first; ties by smaller |offset|, then smaller θ.
fn longest_first(a: &Item, b: &Item) -> Ordering {
    b.length_m
        .total_cmp(&a.length_m)
        .then(a.offset_rad.abs().total_cmp(&b.offset_rad.abs()))
        .then(a.theta_rad.total_cmp(&b.theta_rad))
}

/// Two-way sweep over `items` (sorted by offset): start at the longest, then add every item
/// whose offset exceeds the last added one's by more than `spacing_rad`, in each direction.
fn sweep(items: &[Item], spacing_rad: Real) -> Vec<Item> {
    let Some(start) = (0..items.len()).min_by(|&a, &b| longest_first(&items[a], &items[b])) else {
        return Vec::new();
    };
    let mut chosen = vec![items[start]];
    let mut last = items[start].offset_rad;
    for it in &items[start + 1..] {
        if it.offset_rad - last > spacing_rad {
            chosen.push(*it);
            last = it.offset_rad;
        }
    }
    let mut last = items[start].offset_rad;
    for it in items[..start].iter().rev() {
        if last - it.offset_rad > spacing_rad {
            chosen.push(*it);
            last = it.offset_rad;
        }
    }
    chosen
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;

    fn ray(theta_rad: Real, free_distance_m: Real) -> FreeRay {
        FreeRay { theta_rad, free_distance_m, boundary_pixel: None }
    }

    fn origin() -> AgentPose {
        AgentPose::new(Point3::origin(), 0.0).unwrap()
    }

    fn thetas(proposals: &[Proposal]) -> Vec<Real> {
        proposals.iter().map(|p| p.action.theta_rad).collect()
    }

    fn close(a: &[Real], b: &[Real]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
    }

    /// Rays every 0.05 rad over [−1, 1], r = 3, with the longest (r = 4) at θ = 0.2.
    fn fan() -> Vec<FreeRay> {
        (0..=40)
            .map(|k| {
                let theta = -1.0 + 0.05 * Real::from(k);
                ray(theta, if k == 24 { 4.0 } else { 3.0 })
            })
            .collect()
    }

    #[test]
    fn explore_clips_caps_and_drops_short_arrows() {
        let config = SamplingConfig::default();
        let map = ExploredMap::new(config.explored_cell_m);
        // 0.66·1 = 0.66 ≤ 0.75 dropped; 0.66·2 = 1.32 kept; 0.66·5 = 3.3 capped at 1.7.
        let rays = [ray(0.0, 1.0), ray(0.5, 2.0), ray(-0.5, 5.0)];
        let out = propose(&rays, ActionMode::Explore, &map, &origin(), &config);
        assert!(close(&thetas(&out), &[0.5, -0.5]), "{out:?}");
        assert!((out[0].action.r_m - 1.32).abs() < 1e-12 && out[0].free_distance_m == 2.0);
        assert!((out[1].action.r_m - 1.7).abs() < 1e-12 && out[1].free_distance_m == 5.0);
        assert!(out.iter().all(|p| !p.explored));
        // Nothing long enough: empty (the loop tries another view).
        let short = [ray(0.0, 1.1), ray(0.3, 0.0)];
        assert!(propose(&short, ActionMode::Explore, &map, &origin(), &config).is_empty());
        assert!(propose(&[], ActionMode::Explore, &map, &origin(), &config).is_empty());
    }

    #[test]
    fn explore_sweeps_both_ways_from_the_longest() {
        let config = SamplingConfig::default();
        let map = ExploredMap::new(config.explored_cell_m);
        // All unexplored: spacing > 0.9·0.2194 = 0.1975, so every 0.2 rad from 0.2.
        let out = propose(&fan(), ActionMode::Explore, &map, &origin(), &config);
        let expected: Vec<Real> = (0..=10).map(|k| 1.0 - 0.2 * Real::from(k)).collect();
        assert!(close(&thetas(&out), &expected), "{:?}", thetas(&out));
        // explore_bias = 0: one sweep with spacing > 0.2194, i.e. every 0.25 rad from 0.2.
        let unbiased = SamplingConfig { explore_bias: 0.0, ..config };
        let out = propose(&fan(), ActionMode::Explore, &map, &origin(), &unbiased);
        assert!(close(&thetas(&out), &[0.95, 0.7, 0.45, 0.2, -0.05, -0.3, -0.55, -0.8]));
        assert!(out.iter().all(|p| (p.action.r_m - 1.7).abs() < 1e-12), "capped");
    }

    #[test]
    fn minimum_distance_per_theta_is_used() {
        let config = SamplingConfig::default();
        let map = ExploredMap::new(config.explored_cell_m);
        let rays = [ray(0.1, 3.0), ray(0.1, 1.5), ray(-0.4, 2.0)];
        let out = propose(&rays, ActionMode::Explore, &map, &origin(), &config);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].free_distance_m, 1.5);
    }

    #[test]
    fn explored_arrows_join_only_far_from_every_chosen_one() {
        let config = SamplingConfig::default();
        let mut map = ExploredMap::new(config.explored_cell_m);
        // Earlier strokes (1.7 m long) cover the directions θ ∈ [0.6, 1.2].
        let old: Vec<FreeRay> = (0..=12).map(|k| ray(0.6 + 0.05 * Real::from(k), 10.0)).collect();
        map.mark_rays(&origin(), &old, &config);
        // Candidates: r = 2 (probe at 1.6 m) every 0.05 rad over [−1.2, 1.2], longest at −0.5.
        let rays: Vec<FreeRay> = (0..=48)
            .map(|k| {
                let theta = -1.2 + 0.05 * Real::from(k);
                ray(theta, if k == 14 { 2.2 } else { 2.0 })
            })
            .collect();
        let out = propose(&rays, ActionMode::Explore, &map, &origin(), &config);
        let explored: Vec<&Proposal> = out.iter().filter(|p| p.explored).collect();
        // Unexplored ones sweep up to 0.3 (at 1.6 m, θ ≥ 0.5 is within 0.3 m of a stroke); an
        // explored one must be > 4·0.2194 = 0.878 rad from all of them: only θ = 1.2.
        assert_eq!(explored.len(), 1, "{out:?}");
        assert!((explored[0].action.theta_rad - 1.2).abs() < 1e-9);
        let unexplored: Vec<Real> =
            out.iter().filter(|p| !p.explored).map(|p| p.action.theta_rad).collect();
        assert!(
            close(&unexplored, &[0.3, 0.1, -0.1, -0.3, -0.5, -0.7, -0.9, -1.1]),
            "{unexplored:?}"
        );
        // Everything explored: the plain sweep over all (spacing > 0.2194).
        let all_old: Vec<FreeRay> =
            (0..=48).map(|k| ray(-1.2 + 0.05 * Real::from(k), 10.0)).collect();
        map.mark_rays(&origin(), &all_old, &config);
        let out = propose(&rays, ActionMode::Explore, &map, &origin(), &config);
        assert!(out.iter().all(|p| p.explored));
        assert!(out.len() > 5);
        for pair in out.windows(2) {
            assert!(pair[0].action.theta_rad - pair[1].action.theta_rad > config.spacing_rad);
        }
    }

    #[test]
    fn approach_keeps_unclipped_lengths_and_finer_spacing() {
        let config = SamplingConfig::default();
        let map = ExploredMap::new(config.explored_cell_m);
        // Every 0.05 rad; spacing > 0.45·0.2194 = 0.0987 keeps every other ray.
        let rays: Vec<FreeRay> = (0..=10)
            .map(|k| {
                let r = [0.5, 0.0, 0.4, 9.0, 1.0, 3.0, 0.3, 0.0, 0.6, 0.2, 5.0][k as usize];
                ray(-0.25 + 0.05 * Real::from(k), r)
            })
            .collect();
        let out = propose(&rays, ActionMode::Approach, &map, &origin(), &config);
        // From the longest (θ = −0.1, 9 m; 0.3 and 0.2 m rays stay: no minimum length): up
        // 0.0 (0.1 away), then 0.1 has r = 0 and is dropped so 0.15, then 0.25; down −0.15 is
        // only 0.05 away and −0.2 has r = 0, so −0.25.
        let got: Vec<(Real, Real)> =
            out.iter().map(|p| (p.action.theta_rad, p.action.r_m)).collect();
        let want = [(0.25, 5.0), (0.15, 0.6), (0.0, 3.0), (-0.1, 9.0), (-0.25, 0.5)];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for ((t, r), (wt, wr)) in got.iter().zip(want) {
            assert!((t - wt).abs() < 1e-9 && (r - wr).abs() < 1e-12, "{got:?}");
        }
        assert!(out.iter().all(|p| p.action.r_m == p.free_distance_m));
    }

    #[test]
    fn a_fan_across_the_back_sweeps_as_one() {
        let config = SamplingConfig::default();
        let map = ExploredMap::new(config.explored_cell_m);
        // View 150 and 210 fans straddle ±π: θ = π − 0.5 … π + 0.5, wrapped.
        let rays: Vec<FreeRay> =
            (0..=20).map(|k| ray(wrap_angle(PI - 0.5 + 0.05 * Real::from(k)), 3.0)).collect();
        let out = propose(&rays, ActionMode::Explore, &map, &origin(), &config);
        assert!(out.len() >= 4, "{out:?}");
        for (i, a) in out.iter().enumerate() {
            for b in &out[i + 1..] {
                let gap = wrap_angle(a.action.theta_rad - b.action.theta_rad).abs();
                assert!(gap > 0.9 * config.spacing_rad, "{gap}");
            }
        }
        // Left to right: each next one is clockwise (θ decreasing through the wrap).
        for pair in out.windows(2) {
            assert!(wrap_angle(pair[1].action.theta_rad - pair[0].action.theta_rad) < 0.0);
        }
    }
}
