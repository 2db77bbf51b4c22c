//! Top-down maps with optional layers: navigable area, target instances and their view points,
//! the start, the trajectory, goal estimates and memory nodes.

use rememnav_geometry::draw::{blend_pixel, draw_line, draw_text, fill_circle};
use rememnav_geometry::{AgentPose, Point3, RgbImage};

use crate::episodes::GoalObject;
use crate::navgrid::NavGrid;
use crate::scene::Scene;
use crate::topdown::{top_down_image, top_down_pixel};

/// What to draw over the scene's top-down image. Every layer is optional.
#[derive(Debug, Clone, Default)]
pub struct MapLayers<'a> {
    /// Tint the navigable cells.
    pub navgrid: Option<&'a NavGrid>,
    /// Target instances (outlined) and their view points (dots).
    pub targets: &'a [GoalObject],
    /// The start pose (a circle with a heading tick).
    pub start: Option<AgentPose>,
    /// The agent's true positions, in order (a polyline, with the final position marked).
    pub trajectory: &'a [Point3],
    /// The positions its odometry believed, in order, when they differ from the truth (a
    /// thinner orange polyline): the gap to `trajectory` is the drift.
    pub believed_trajectory: &'a [Point3],
    /// Goal estimates added while approaching a verified target (crosses).
    pub goal_estimates: &'a [Point3],
    /// Memory nodes (squares).
    pub memory_nodes: &'a [Point3],
    /// Memory nodes the geometric trigger hit (rings).
    pub trigger_hits: &'a [Point3],
}

const NAV_TINT: [u8; 3] = [90, 200, 120];
const TARGET: [u8; 3] = [230, 30, 30];
const VIEW_POINT: [u8; 3] = [255, 140, 0];
const START: [u8; 3] = [30, 90, 240];
const PATH: [u8; 3] = [20, 20, 160];
const GOAL_ESTIMATE: [u8; 3] = [200, 0, 200];
const MEMORY: [u8; 3] = [0, 160, 160];
const TRIGGER_HIT: [u8; 3] = [255, 200, 0];
const BELIEVED_PATH: [u8; 3] = [240, 120, 0];

/// Draws the map at `pixels_per_m`.
pub fn draw_map(scene: &Scene, pixels_per_m: f64, layers: &MapLayers<'_>) -> RgbImage {
    let mut img = top_down_image(scene, pixels_per_m);
    let px = |p: &Point3| top_down_pixel(scene, pixels_per_m, p);
    let ppm = {
        let (a, _) = px(&Point3::new(0.0, 0.0, 0.0));
        let (b, _) = px(&Point3::new(1.0, 0.0, 0.0));
        (b - a).abs().max(1.0)
    };
    if let Some(grid) = layers.navgrid {
        for row in 0..img.height() {
            for col in 0..img.width() {
                // Invert top_down_pixel at the pixel centre.
                let (x0, y0) = px(&Point3::new(0.0, 0.0, 0.0));
                let x = (f64::from(col) + 0.5 - x0) / ppm;
                let y = (y0 - (f64::from(row) + 0.5)) / ppm;
                if grid.is_navigable_at(x, y) {
                    blend_pixel(&mut img, i64::from(col), i64::from(row), NAV_TINT, 0.35);
                }
            }
        }
    }
    let dot = (ppm * 0.04).max(1.0);
    for goal in layers.targets {
        for v in &goal.view_points {
            let (x, y) = px(&Point3::new(v[0], v[1], 0.0));
            fill_circle(&mut img, x, y, dot, VIEW_POINT, 0.6);
        }
    }
    for goal in layers.targets {
        if let Some(o) = scene.object(crate::scene::InstanceId(goal.object_id)) {
            let (a, b) = (px(&o.aabb.min), px(&o.aabb.max));
            let w = (ppm * 0.06).max(2.0);
            let corners = [(a.0, a.1), (b.0, a.1), (b.0, b.1), (a.0, b.1)];
            for i in 0..4 {
                draw_line(&mut img, corners[i], corners[(i + 1) % 4], w, TARGET, 1.0);
            }
            let label = goal.object_id.to_string();
            draw_text(
                &mut img,
                a.0.min(b.0) as i64,
                b.1.min(a.1) as i64 - 12,
                &label,
                1,
                [255, 255, 255],
                Some(TARGET),
            );
        }
    }
    for m in layers.memory_nodes {
        let (x, y) = px(m);
        let h = (ppm * 0.12).max(2.0);
        for dy in -(h as i64)..=(h as i64) {
            for dx in -(h as i64)..=(h as i64) {
                blend_pixel(&mut img, x as i64 + dx, y as i64 + dy, MEMORY, 0.8);
            }
        }
    }
    for hit in layers.trigger_hits {
        let (x, y) = px(hit);
        let r = (ppm * 0.22).max(4.0);
        let segments = 16;
        for i in 0..segments {
            let a0 = std::f64::consts::TAU * f64::from(i) / f64::from(segments);
            let a1 = std::f64::consts::TAU * f64::from(i + 1) / f64::from(segments);
            let p0 = (x + r * a0.cos(), y + r * a0.sin());
            let p1 = (x + r * a1.cos(), y + r * a1.sin());
            draw_line(&mut img, p0, p1, (ppm * 0.04).max(1.5), TRIGGER_HIT, 1.0);
        }
    }
    let width = (ppm * 0.05).max(1.5);
    let mut path = |points: &[Point3], width: f64, colour: [u8; 3], alpha: f64| {
        for pair in points.windows(2) {
            draw_line(&mut img, px(&pair[0]), px(&pair[1]), width, colour, alpha);
        }
        for p in points {
            let (x, y) = px(p);
            fill_circle(&mut img, x, y, width * 1.2, colour, alpha);
        }
    };
    path(layers.trajectory, width, PATH, 1.0);
    path(layers.believed_trajectory, (width * 0.6).max(1.0), BELIEVED_PATH, 0.9);
    for g in layers.goal_estimates {
        let (x, y) = px(g);
        let r = (ppm * 0.15).max(3.0);
        draw_line(&mut img, (x - r, y - r), (x + r, y + r), width, GOAL_ESTIMATE, 1.0);
        draw_line(&mut img, (x - r, y + r), (x + r, y - r), width, GOAL_ESTIMATE, 1.0);
    }
    if let Some(start) = layers.start {
        let (x, y) = px(&start.position);
        let r = (ppm * 0.18).max(3.0);
        fill_circle(&mut img, x, y, r, START, 1.0);
        let tip = start.position + start.forward() * 0.45;
        draw_line(&mut img, (x, y), px(&tip), width * 1.5, START, 1.0);
    }
    if let Some(last) = layers.trajectory.last() {
        let (x, y) = px(last);
        fill_circle(&mut img, x, y, (ppm * 0.14).max(3.0), [0, 0, 0], 1.0);
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::category::Category;
    use crate::scene::{Material, SceneBuilder, SceneMeta, Texture};

    #[test]
    fn layers_are_drawn_where_their_points_are() {
        let meta = SceneMeta { name: "map".into(), seed: None, generator: "test".into() };
        let mut b = SceneBuilder::new(meta, [4.0, 3.0, 2.0], 0.05).unwrap();
        let floor = b.add_object(Category::Floor, None);
        b.fill_box(
            floor,
            Material::new([200, 200, 200], Texture::Paint),
            Point3::new(0.0, 0.0, -0.05),
            Point3::new(4.0, 3.0, 0.0),
        );
        let scene = b.finish();
        let ppm = 20.0;
        let at = |img: &RgbImage, p: Point3| {
            let (x, y) = top_down_pixel(&scene, ppm, &p);
            *img.get(x as u32, y as u32).unwrap()
        };
        let plain = draw_map(&scene, ppm, &MapLayers::default());
        let trajectory =
            [Point3::new(0.5, 0.5, 0.0), Point3::new(2.0, 0.5, 0.0), Point3::new(2.0, 2.0, 0.0)];
        let estimates = [Point3::new(3.5, 2.5, 0.0)];
        let memory = [Point3::new(0.5, 2.5, 0.0)];
        let hits = [Point3::new(1.0, 1.5, 0.0)];
        let layers = MapLayers {
            trigger_hits: &hits,
            trajectory: &trajectory,
            goal_estimates: &estimates,
            memory_nodes: &memory,
            start: Some(AgentPose::new(Point3::new(3.0, 1.0, 0.0), 0.0).unwrap()),
            ..MapLayers::default()
        };
        let img = draw_map(&scene, ppm, &layers);
        assert_eq!((img.width(), img.height()), (plain.width(), plain.height()));
        assert_eq!(at(&img, Point3::new(1.2, 0.5, 0.0)), PATH, "on the first segment");
        assert_eq!(at(&img, Point3::new(2.0, 2.0, 0.0)), [0, 0, 0], "final position");
        assert_eq!(at(&img, estimates[0]), GOAL_ESTIMATE);
        assert_ne!(at(&img, memory[0]), at(&plain, memory[0]));
        let ring = Point3::new(hits[0].x + 0.22, hits[0].y, 0.0);
        assert_eq!(at(&img, ring), TRIGGER_HIT, "on the ring of a trigger hit");
        assert_eq!(at(&img, Point3::new(3.0, 1.0, 0.0)), START);
        // Away from every layer the map is unchanged.
        assert_eq!(at(&img, Point3::new(3.5, 0.3, 0.0)), at(&plain, Point3::new(3.5, 0.3, 0.0)));
    }
}
