//! What the privileged channel says each view shows: category pixel counts, the floor from the
//! navigability mask, and the text descriptions built from them.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use rememnav_geometry::{
    Camera, Observation, PrivilegedObservation, Real, SemanticImage, ViewLabel,
};

use super::priors::{infer_room, is_structure, words};
use crate::backend::BackendResult;
use crate::error::{BackendError, QueryKind};
use crate::sampling::FloorTest;

/// Free-space samples per image row and column at most (the floor distance is sampled, not
/// computed for every pixel).
const FLOOR_SAMPLES_PER_SIDE: u32 = 96;

/// Category counts of images wider than this many pixels are taken on a sampling grid about
/// this many columns wide (160 at 640×480: a 4×4 stride).
const SEMANTIC_SAMPLES_PER_SIDE: u32 = 160;

/// One view as the oracle sees it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ViewScene {
    /// The view.
    pub(crate) view: ViewLabel,
    /// Pixels in the image.
    pub(crate) pixel_count: usize,
    /// (category, pixels) for every category in the view, most pixels first, ties by name.
    pub(crate) categories: Vec<(String, usize)>,
    /// Fraction of the image that is navigable floor (0 until [`add_free_space`] ran).
    pub(crate) floor_fraction: Real,
    /// Farthest sampled floor point, planar metres from the agent (0 when no floor).
    pub(crate) farthest_floor_m: Real,
}

impl ViewScene {
    /// Fraction of the image covered by `category`.
    pub(crate) fn fraction(&self, category: &str) -> Real {
        self.categories
            .iter()
            .find(|(c, _)| c == category)
            .map_or(0.0, |(_, n)| *n as Real / self.pixel_count.max(1) as Real)
    }

    /// Categories (not structure) covering at least `min_fraction`, most pixels first.
    pub(crate) fn objects_at_least(
        &self,
        min_fraction: Real,
    ) -> impl Iterator<Item = &str> + Clone {
        let min_pixels = min_fraction * self.pixel_count as Real;
        self.categories
            .iter()
            .filter(move |(c, n)| *n as Real >= min_pixels && !is_structure(c))
            .map(|(c, _)| c.as_str())
    }

    /// The free-space score in `[0, 1]`: half from the floor fraction (saturating at 30 % of
    /// the image), half from the farthest floor point (saturating at 5 m).
    pub(crate) fn free_space_score(&self) -> Real {
        0.5 * (self.floor_fraction / 0.3).min(1.0) + 0.5 * (self.farthest_floor_m / 5.0).min(1.0)
    }

    /// "Angle 90: bed, nightstand, lamp (bedroom); open floor to 3.2 m."
    pub(crate) fn describe(&self, min_fraction: Real) -> String {
        let objects: Vec<String> = self.objects_at_least(min_fraction).take(6).map(words).collect();
        let mut text = format!("Angle {}: ", self.view.degrees());
        if objects.is_empty() {
            text.push_str("no objects");
        } else {
            text.push_str(&objects.join(", "));
        }
        let visible: Vec<&str> = self.objects_at_least(min_fraction).collect();
        if let Some(room) = infer_room(&visible) {
            let _ = write!(text, " ({})", words(room));
        }
        if self.floor_fraction > 0.0 {
            let _ = write!(text, "; open floor to {:.1} m.", self.farthest_floor_m);
        } else {
            text.push_str("; no open floor.");
        }
        text
    }
}

/// The privileged channel of `observation`, or [`BackendError::Unsupported`] naming `query`.
pub(crate) fn privileged(
    observation: &Observation,
    query: QueryKind,
) -> BackendResult<&PrivilegedObservation> {
    observation.privileged.as_ref().ok_or_else(|| BackendError::Unsupported {
        query,
        message: "the oracle needs the observation's privileged semantic channel, which this \
                  environment does not provide"
            .into(),
    })
}

/// The semantic image of `view`, checked against the intrinsics.
pub(crate) fn semantic_image(
    observation: &Observation,
    view: ViewLabel,
    query: QueryKind,
) -> BackendResult<(&PrivilegedObservation, &SemanticImage)> {
    let channel = privileged(observation, query)?;
    let image = &channel.semantic[view.index()];
    let k = &observation.intrinsics;
    if image.width() != k.width() || image.height() != k.height() {
        return Err(BackendError::Unsupported {
            query,
            message: format!(
                "semantic image of view {view} is {}×{} but the camera is {}×{}",
                image.width(),
                image.height(),
                k.width(),
                k.height()
            ),
        });
    }
    Ok((channel, image))
}

/// Category pixel counts of one view (floor fields zero).
pub(crate) fn view_semantics(
    observation: &Observation,
    view: ViewLabel,
    query: QueryKind,
) -> BackendResult<ViewScene> {
    let (channel, image) = semantic_image(observation, view, query)?;
    // Instances come in runs along rows: count runs, not pixels. Ids index the category table,
    // so a dense histogram serves (ids beyond it have no category and are skipped).
    let known = channel.instance_categories.len();
    let mut histogram = vec![0usize; known];
    let mut add = |id: u32, n: usize| {
        if let Some(slot) = histogram.get_mut(id as usize) {
            *slot += n;
        }
    };
    // Large images are counted on a grid of about SEMANTIC_SAMPLES_PER_SIDE columns (each sample
    // standing for stride² pixels): fractions are what the noise model compares, and a full
    // count of every view for every query costs a third of a decision step at 640×480.
    let stride = (image.width() / SEMANTIC_SAMPLES_PER_SIDE).max(1) as usize;
    let weight = stride * stride;
    for row in (0..image.height()).step_by(stride) {
        let mut run = (0u32, 0usize);
        for &id in image.row(row).iter().step_by(stride) {
            if id == run.0 {
                run.1 += weight;
            } else {
                if run.0 != 0 {
                    add(run.0, run.1);
                }
                run = (id, weight);
            }
        }
        if run.0 != 0 {
            add(run.0, run.1);
        }
    }
    let by_instance =
        histogram.iter().enumerate().filter(|&(_, &n)| n > 0).map(|(id, &n)| (id as u32, n));
    let mut by_category: BTreeMap<&str, usize> = BTreeMap::new();
    for (id, n) in by_instance {
        if let Some(category) = channel.category_of(id) {
            *by_category.entry(category).or_default() += n;
        }
    }
    let mut categories: Vec<(String, usize)> =
        by_category.into_iter().map(|(c, n)| (c.to_owned(), n)).collect();
    // BTreeMap order is by name; the stable sort keeps it for ties.
    categories.sort_by_key(|c| std::cmp::Reverse(c.1));
    Ok(ViewScene {
        view,
        pixel_count: image.as_slice().len(),
        categories,
        floor_fraction: 0.0,
        farthest_floor_m: 0.0,
    })
}

/// Category pixel counts of the six views, in [`ViewLabel::ALL`] order.
pub(crate) fn semantics(
    observation: &Observation,
    query: QueryKind,
) -> BackendResult<Vec<ViewScene>> {
    ViewLabel::ALL.into_iter().map(|v| view_semantics(observation, v, query)).collect()
}

/// Fills the floor fields of `scene` from the view's depth and the navigability mask.
pub(crate) fn add_free_space(
    scene: &mut ViewScene,
    observation: &Observation,
    floor_tolerance_m: Real,
    query: QueryKind,
) -> BackendResult<()> {
    let view = observation.view(scene.view);
    let camera =
        Camera::for_view(observation.intrinsics, &observation.pose, &observation.mount, scene.view);
    let floor =
        FloorTest::new(&view.depth, &camera, observation.pose.position.z, floor_tolerance_m)
            .map_err(|e| BackendError::Unsupported {
                query,
                message: format!("view {}: {e}", scene.view),
            })?;
    // The navigability test on a grid of at most FLOOR_SAMPLES_PER_SIDE² pixels: the floor
    // fraction and the farthest floor point need no more, and a full-resolution mask of six
    // views costs most of a decision step.
    let k = camera.intrinsics();
    let (w, h) = (k.width(), k.height());
    let stride_u = (w / FLOOR_SAMPLES_PER_SIDE).max(1);
    let stride_v = (h / FLOOR_SAMPLES_PER_SIDE).max(1);
    // Planar offset from the agent = (c − p) + d·R·((u − cx)/fx, (v − cy)/fy, 1), written out
    // per row and column rather than unprojecting every floor pixel.
    let world_from_camera = camera.world_from_camera();
    let r = world_from_camera.rotation.to_rotation_matrix();
    let r = r.matrix();
    let offset = world_from_camera.translation.vector - observation.pose.position.coords;
    let mut farthest: Real = 0.0;
    let (mut samples, mut floor_samples) = (0usize, 0usize);
    for row in (0..h).step_by(stride_v as usize) {
        let b = (Real::from(row) + 0.5 - k.cy()) / k.fy();
        let (row_x, row_y) = (r[(0, 1)] * b + r[(0, 2)], r[(1, 1)] * b + r[(1, 2)]);
        let depths = view.depth.row(row);
        for col in (0..w).step_by(stride_u as usize) {
            samples += 1;
            if !floor.is_floor(col, row) {
                continue;
            }
            floor_samples += 1;
            let a = (Real::from(col) + 0.5 - k.cx()) / k.fx();
            let d = Real::from(depths[col as usize]);
            let x = offset.x + d * (r[(0, 0)] * a + row_x);
            let y = offset.y + d * (r[(1, 0)] * a + row_y);
            farthest = farthest.max((x * x + y * y).sqrt());
        }
    }
    scene.floor_fraction = floor_samples as Real / samples.max(1) as Real;
    scene.farthest_floor_m = farthest;
    Ok(())
}

/// The six views with their floor: what navigate and correct look at.
pub(crate) fn panorama(
    observation: &Observation,
    floor_tolerance_m: Real,
    query: QueryKind,
) -> BackendResult<Vec<ViewScene>> {
    let mut scenes = semantics(observation, query)?;
    for scene in &mut scenes {
        add_free_space(scene, observation, floor_tolerance_m, query)?;
    }
    Ok(scenes)
}

/// The panoramic description d: one sentence per view.
pub(crate) fn describe_panorama(scenes: &[ViewScene], min_fraction: Real) -> String {
    scenes.iter().map(|s| s.describe(min_fraction)).collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use rememnav_geometry::{
        AgentPose, CameraIntrinsics, CameraMount, Pixel, Point3, RgbImage, ViewObservation,
    };

    use super::*;
    use crate::sampling::navigability_mask;
    use crate::sampling::test_scenes::floor_and_wall_depth;

    fn observation(wall_m: Real) -> Observation {
        let intrinsics = CameraIntrinsics::new(40, 30, 79f64.to_radians()).unwrap();
        let pose = AgentPose::new(Point3::new(1.0, -2.0, 0.0), 0.7).unwrap();
        let mount = CameraMount::default();
        let views = ViewLabel::ALL.map(|view| {
            let camera = Camera::for_view(intrinsics, &pose, &mount, view);
            ViewObservation {
                view,
                rgb: RgbImage::filled(40, 30, [0, 0, 0]).unwrap().into(),
                depth: floor_and_wall_depth(&camera, wall_m),
            }
        });
        Observation {
            step: 0,
            pose,
            pose_source: rememnav_geometry::PoseSource::GroundTruth,
            intrinsics,
            mount,
            views,
            privileged: None,
        }
    }

    #[test]
    fn farthest_floor_matches_unprojecting_every_floor_pixel() {
        let obs = observation(Real::INFINITY);
        let mut scene = ViewScene {
            view: ViewLabel::Deg150,
            pixel_count: 1200,
            categories: vec![],
            floor_fraction: 0.0,
            farthest_floor_m: 0.0,
        };
        add_free_space(&mut scene, &obs, 0.2, QueryKind::Navigate).unwrap();
        let camera = Camera::for_view(obs.intrinsics, &obs.pose, &obs.mount, ViewLabel::Deg150);
        let depth = &obs.view(ViewLabel::Deg150).depth;
        let mask = navigability_mask(depth, &camera, 0.0, 0.2).unwrap();
        let mut expected: Real = 0.0;
        for row in 0..30 {
            for col in 0..40 {
                if mask.get(col, row) {
                    let d = Real::from(*depth.get(col, row).unwrap());
                    let p = camera.unproject(Pixel::center_of(col, row), d);
                    expected = expected.max((p.x - 1.0).hypot(p.y + 2.0));
                }
            }
        }
        assert!(expected > 5.0, "{expected}");
        assert!(
            (scene.farthest_floor_m - expected).abs() < 1e-9,
            "{} vs {expected}",
            scene.farthest_floor_m
        );
        assert_eq!(scene.floor_fraction, mask.count_set() as Real / 1200.0);
        // A wall 1.5 m ahead leaves less free space: the floor ends at 1.5 m / cos(bearing), about
        // 2 m in the lower corners of the tilted camera.
        let walled = observation(1.5);
        let mut near = ViewScene { farthest_floor_m: 0.0, floor_fraction: 0.0, ..scene.clone() };
        add_free_space(&mut near, &walled, 0.2, QueryKind::Navigate).unwrap();
        assert!(
            near.farthest_floor_m < 2.2 && near.free_space_score() < scene.free_space_score(),
            "{} {} {}",
            near.farthest_floor_m,
            near.free_space_score(),
            scene.free_space_score()
        );
    }
}
