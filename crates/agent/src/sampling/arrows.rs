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

#[cfg(test)]
mod tests {
    use proptest::prelude::*;
    use rememnav_geometry::{CameraIntrinsics, CameraMount, Point3, PolarAction, ViewLabel};

    use super::*;

    fn setup() -> (Camera, AgentPose) {
        let pose = AgentPose::new(Point3::new(1.0, 2.0, 0.0), 0.4).unwrap();
        let intrinsics = CameraIntrinsics::new(160, 120, 79f64.to_radians()).unwrap();
        let camera = Camera::for_view(intrinsics, &pose, &CameraMount::default(), ViewLabel::Deg30);
        (camera, pose)
    }

    fn proposal(r_m: Real, theta_rad: Real) -> Proposal {
        Proposal { action: PolarAction { r_m, theta_rad }, free_distance_m: r_m, explored: false }
    }

    /// θ (relative to the agent) whose 1.5 m end point projects at column `u`, by bisection.
    fn theta_at_column(camera: &Camera, pose: &AgentPose, u: Real) -> Real {
        let column = |theta: Real| {
            let end = endpoint_in_world(pose, &PolarAction { r_m: 1.5, theta_rad: theta });
            camera.project(&end).unwrap().pixel.u
        };
        let centre = -30f64.to_radians();
        let (mut left, mut right) = (centre + 1.2, centre - 1.2); // u grows to the right
        for _ in 0..60 {
            let mid = 0.5 * (left + right);
            if column(mid) < u { left = mid } else { right = mid }
        }
        0.5 * (left + right)
    }

    #[test]
    fn numbers_run_left_to_right_and_skip_what_does_not_show() {
        let (camera, pose) = setup();
        let config = SamplingConfig::default();
        let c = -30f64.to_radians();
        // Given in arbitrary order; one behind the agent, one far outside the view.
        let proposals = [
            proposal(1.5, c - 0.3),
            proposal(1.5, c + 2.5),
            proposal(1.2, c + 0.3),
            proposal(1.5, c + std::f64::consts::PI),
            proposal(1.7, c),
        ];
        let out = number_candidates(&proposals, &camera, &pose, &config);
        assert_eq!(out.iter().map(|c| c.number).collect::<Vec<_>>(), [1, 2, 3]);
        let thetas: Vec<Real> = out.iter().map(|c| c.action.theta_rad).collect();
        assert_eq!(thetas, [c + 0.3, c, c - 0.3]);
        assert!(out.windows(2).all(|p| p[0].end_pixel.u < p[1].end_pixel.u));
        let end = endpoint_in_world(&pose, &out[1].action);
        assert_eq!(out[1].end_pixel, camera.project(&end).unwrap().pixel);
        assert_eq!(out[0].free_distance_m, 1.2);
    }

    #[test]
    fn ends_inside_the_edge_margin_are_dropped() {
        let (camera, pose) = setup();
        let config = SamplingConfig::default(); // 4 % of 160 px = 6.4 px
        let proposals = [
            proposal(1.5, theta_at_column(&camera, &pose, 5.0)),
            proposal(1.5, theta_at_column(&camera, &pose, 8.0)),
            proposal(1.5, theta_at_column(&camera, &pose, 152.0)),
            proposal(1.5, theta_at_column(&camera, &pose, 155.0)),
        ];
        let out = number_candidates(&proposals, &camera, &pose, &config);
        let columns: Vec<Real> = out.iter().map(|c| c.end_pixel.u.round()).collect();
        assert_eq!(columns, [8.0, 152.0]);
        let none = SamplingConfig { edge_margin_fraction: 0.0, ..config };
        assert_eq!(number_candidates(&proposals, &camera, &pose, &none).len(), 4);
    }

    #[test]
    fn drawing_puts_lines_circles_and_numbers_where_expected() {
        let (camera, pose) = setup();
        let black = RgbImage::filled(160, 120, [0, 0, 0]).unwrap();
        let proposals = [proposal(1.5, -30f64.to_radians()), proposal(1.5, -0.2)];
        let candidates = number_candidates(&proposals, &camera, &pose, &SamplingConfig::default());
        assert_eq!(candidates.len(), 2);
        let drawn = draw_candidates(&black, &camera, &pose, &candidates, None);
        assert_eq!(black.get(0, 0), Some(&[0, 0, 0]), "the input is untouched");
        // Candidate 2 is the centre ray: its end is on the middle column, its line vertical.
        let centre = candidates.iter().find(|c| c.number == 2).unwrap();
        let (u, v) = (centre.end_pixel.u, centre.end_pixel.v);
        assert!((u - 80.0).abs() < 1e-6, "{u}");
        // H = 120: s = 1/9, text "2" at scale 1 is 6×8 → radius 8/2 + ⌈15/9⌉ = 6, outline 1.
        let px = |x: Real, y: Real| *drawn.get(x.floor() as u32, y.floor() as u32).unwrap();
        assert_eq!(px(u + 4.5, v), CIRCLE_WHITE);
        assert_eq!(px(u - 4.5, v), CIRCLE_WHITE);
        assert_eq!(px(u + 6.4, v), ARROW_RED, "outline");
        assert_eq!(px(u + 8.5, v), [0, 0, 0], "outside");
        assert_eq!(px(u, v + 15.0), ARROW_RED, "the line below the circle");
        assert_eq!(px(u + 3.0, v + 15.0), [0, 0, 0], "the line is 2 px wide");
        let ink = (-3..3).flat_map(|dx| (-4..4).map(move |dy| (dx, dy)));
        let black_ink = ink
            .filter(|&(dx, dy)| px(u + Real::from(dx), v + Real::from(dy)) == NUMBER_BLACK)
            .count();
        assert!(black_ink >= 8, "the number is drawn inside the circle ({black_ink} px)");
        // Highlight fills circle 2 green and leaves circle 1 white.
        let lit = draw_candidates(&black, &camera, &pose, &candidates, Some(2));
        let litpx = |x: Real, y: Real| *lit.get(x.floor() as u32, y.floor() as u32).unwrap();
        assert_eq!(litpx(u + 4.5, v), HIGHLIGHT_GREEN);
        let other = candidates[0].end_pixel;
        assert_eq!(litpx(other.u + 4.5, other.v), CIRCLE_WHITE);
    }

    #[test]
    fn circles_cover_lines_of_other_candidates() {
        // Two arrows along the same direction: the long one's line passes under the short one's
        // circle, which must stay white.
        let (camera, pose) = setup();
        let c = -30f64.to_radians();
        let proposals = [proposal(1.0, c), proposal(2.5, c + 1e-4)];
        let candidates = number_candidates(&proposals, &camera, &pose, &SamplingConfig::default());
        let black = RgbImage::filled(160, 120, [0, 0, 0]).unwrap();
        let drawn = draw_candidates(&black, &camera, &pose, &candidates, None);
        let short = candidates.iter().find(|k| k.action.r_m == 1.0).unwrap().end_pixel;
        let p = *drawn.get((short.u + 4.5) as u32, short.v as u32).unwrap();
        assert_eq!(p, CIRCLE_WHITE);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn numbering_and_drawing_never_panic(
            w in 1u32..64, h in 1u32..48, tilt in -1.5..1.5f64, yaw in -4.0..4.0f64,
            view in 0usize..6,
            raw in proptest::collection::vec((-1e6..1e6f64, -1e6..1e6f64, any::<u32>()), 0..40),
            rs in proptest::collection::vec((0.0..50.0f64, -7.0..7.0f64), 0..40),
            highlight in proptest::option::of(any::<u32>()),
        ) {
            let pose = AgentPose::new(Point3::new(3.0, -1.0, 0.0), yaw).unwrap();
            let intrinsics = CameraIntrinsics::new(w, h, 79f64.to_radians()).unwrap();
            let mount = CameraMount::new(0.88, tilt).unwrap();
            let camera = Camera::for_view(intrinsics, &pose, &mount, ViewLabel::ALL[view]);
            let proposals: Vec<Proposal> = rs.iter().map(|&(r, t)| proposal(r, t)).collect();
            let config = SamplingConfig::default();
            let numbered = number_candidates(&proposals, &camera, &pose, &config);
            for (k, c) in numbered.iter().enumerate() {
                prop_assert_eq!(c.number as usize, k + 1);
            }
            let mut candidates: Vec<Candidate> = raw
                .iter()
                .map(|&(u, v, number)| Candidate {
                    number,
                    action: PolarAction { r_m: 1.0, theta_rad: 0.0 },
                    free_distance_m: 1.0,
                    explored: false,
                    end_pixel: Pixel::new(u, v),
                })
                .collect();
            candidates.push(Candidate { end_pixel: Pixel::new(Real::NAN, 1.0), ..Candidate {
                number: 1, action: PolarAction { r_m: 1.0, theta_rad: 0.0 }, free_distance_m: 1.0,
                explored: true, end_pixel: Pixel::new(0.0, 0.0) } });
            candidates.extend(numbered);
            let rgb = RgbImage::filled(w, h, [10, 20, 30]).unwrap();
            let out = draw_candidates(&rgb, &camera, &pose, &candidates, highlight);
            prop_assert_eq!((out.width(), out.height()), (w, h));
        }
    }
}
