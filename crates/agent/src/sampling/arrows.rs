//! Numbering the proposals that show in the view and drawing them (VLMnav § 1.7).
//!
//! Choices (compare with `shared/reference/vlm-navigators.md` § 1.7):
//!
//! * **Edge filter.** A proposal is kept when its floor end point projects inside
//!   `[m·W, (1 − m)·W] × [m·H, (1 − m)·H]`, `m = edge_margin_fraction`, as VLMnav.
//! * **Numbers.** The kept ones are numbered 1..N contiguously left to right: by decreasing θ
//!   measured from the camera's heading (θ is counter-clockwise positive), which is VLMnav's
//!   order (sorted by θ) in our sign convention and never wraps at ±π. For arrows fanning out from
//!   the agent this is the left-to-right order of the arrows; it can differ from the order of the
//!   end pixels' columns only for two nearly parallel arrows of very different lengths.
//! * **Sizes** scale with `s = H / 1080`: line width `max(2, ⌈5s⌉)`, outline `max(1, ⌈2s⌉)`,
//!   circle radius `max(text_w, text_h)/2 + ⌈15s⌉` (VLMnav's formula) around our 5×7 font at
//!   scale `max(1, H / 160)` (VLMnav: Hershey at 2.4 s).
//! * **Line start.** The projection of the agent's floor point (off the bottom of the frame), or
//!   for a camera that does not look down the stand-in of [`super::rays`]; segments are clipped
//!   to the image (plus the pen) before drawing so a far-away start costs nothing.
//! * All lines are drawn before all circles, so that no line covers a number. No "turn around"
//!   marker (see [`super::proposer`]).

use rememnav_geometry::draw::{draw_line, draw_text, fill_circle, text_size};
use rememnav_geometry::{
    AgentPose, Camera, Pixel, Real, RgbImage, Vec3, endpoint_in_world, wrap_angle,
};

use super::Candidate;
use super::proposer::Proposal;
use super::rays::ray_start_pixel;
use crate::config::SamplingConfig;

/// Arrow colour (RGB).
pub const ARROW_RED: [u8; 3] = [255, 0, 0];
/// Circle fill.
pub const CIRCLE_WHITE: [u8; 3] = [255, 255, 255];
/// Circle fill of the highlighted (chosen) candidate in recordings.
pub const HIGHLIGHT_GREEN: [u8; 3] = [0, 200, 0];
/// Number colour.
pub const NUMBER_BLACK: [u8; 3] = [0, 0, 0];

/// The proposals whose end points show in the view, numbered 1..N left to right (see the module
/// docs).
pub fn number_candidates(
    proposals: &[Proposal],
    camera: &Camera,
    pose: &AgentPose,
    config: &SamplingConfig,
) -> Vec<Candidate> {
    let intrinsics = camera.intrinsics();
    let (w, h) = (Real::from(intrinsics.width()), Real::from(intrinsics.height()));
    let m = config.edge_margin_fraction;
    let inside =
        |p: Pixel| (m * w..=(1.0 - m) * w).contains(&p.u) && (m * h..=(1.0 - m) * h).contains(&p.v);
    let heading = camera_heading_rad(camera) - pose.yaw_rad;
    let mut kept: Vec<(Real, &Proposal, Pixel)> = proposals
        .iter()
        .filter(|p| p.action.r_m.is_finite() && p.action.theta_rad.is_finite())
        .filter_map(|p| {
            let end = camera.project(&endpoint_in_world(pose, &p.action))?.pixel;
            inside(end).then(|| (wrap_angle(p.action.theta_rad - heading), p, end))
        })
        .collect();
    kept.sort_by(|a, b| b.0.total_cmp(&a.0));
    kept.into_iter()
        .zip(1u32..)
        .map(|((_, p, end_pixel), number)| Candidate {
            number,
            action: p.action,
            free_distance_m: p.free_distance_m,
            explored: p.explored,
            end_pixel,
        })
        .collect()
}

/// A copy of `rgb` with the candidates drawn on it: red lines from the agent to each end, then
/// white circles with a red outline and the black number; `highlight` fills that number's circle
/// green. Never panics; off-image parts are skipped.
pub fn draw_candidates(
    rgb: &RgbImage,
    camera: &Camera,
    pose: &AgentPose,
    candidates: &[Candidate],
    highlight: Option<u32>,
) -> RgbImage {
    let mut out = rgb.clone();
    let (w, h) = (Real::from(out.width()), Real::from(out.height()));
    let s = h / 1080.0;
    let line_width = (5.0 * s).ceil().max(2.0);
    let outline = (2.0 * s).ceil().max(1.0);
    let text_scale = (out.height() / 160).max(1);
    let finite = |p: Pixel| p.u.is_finite() && p.v.is_finite();
    for c in candidates.iter().filter(|c| finite(c.end_pixel)) {
        let end_in_world = endpoint_in_world(pose, &c.action);
        let Some(start) = ray_start_pixel(camera, &pose.position, &end_in_world) else {
            continue;
        };
        let pen = line_width / 2.0 + 1.0;
        if let Some((a, b)) = clip_segment(start, c.end_pixel, -pen, -pen, w + pen, h + pen) {
            draw_line(&mut out, (a.u, a.v), (b.u, b.v), line_width, ARROW_RED, 1.0);
        }
    }
    for c in candidates.iter().filter(|c| finite(c.end_pixel)) {
        let label = c.number.to_string();
        let (tw, th) = text_size(&label, text_scale);
        let radius = Real::from(tw.max(th)) / 2.0 + (15.0 * s).ceil();
        let Pixel { u, v } = c.end_pixel;
        if u < -radius - outline
            || v < -radius - outline
            || u > w + radius + outline
            || v > h + radius + outline
        {
            continue;
        }
        let fill = if highlight == Some(c.number) { HIGHLIGHT_GREEN } else { CIRCLE_WHITE };
        fill_circle(&mut out, u, v, radius + outline, ARROW_RED, 1.0);
        fill_circle(&mut out, u, v, radius, fill, 1.0);
        // Ink of the 5×7 glyphs: one spacing column and one spacing row less than text_size.
        let ink_w = i64::from(tw) - i64::from(text_scale);
        let ink_h = i64::from(th) - i64::from(text_scale);
        let x = u.round() as i64 - ink_w / 2;
        let y = v.round() as i64 - ink_h / 2;
        draw_text(&mut out, x, y, &label, text_scale, NUMBER_BLACK, None);
    }
    out
}

/// World yaw of the camera's optical axis projected on the floor.
fn camera_heading_rad(camera: &Camera) -> Real {
    let axis = camera.world_from_camera().rotation * Vec3::z();
    axis.y.atan2(axis.x)
}

/// The part of segment `a`–`b` inside the rectangle `[x0, x1] × [y0, y1]` (Liang–Barsky).
fn clip_segment(
    a: Pixel,
    b: Pixel,
    x0: Real,
    y0: Real,
    x1: Real,
    y1: Real,
) -> Option<(Pixel, Pixel)> {
    let (du, dv) = (b.u - a.u, b.v - a.v);
    let (mut t0, mut t1) = (0.0, 1.0);
    for (p, q) in [(-du, a.u - x0), (du, x1 - a.u), (-dv, a.v - y0), (dv, y1 - a.v)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t.max(t0);
            } else {
                t1 = t.min(t1);
            }
        }
    }
    let at = |t: Real| Pixel::new(a.u + t * du, a.v + t * dv);
    (t0 <= t1 && t0.is_finite() && t1.is_finite()).then(|| (at(t0), at(t1)))
}
