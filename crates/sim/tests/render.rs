//! The renderer against ray casts through parry on the same scene, the PLY export against the
//! voxels, determinism and odd cameras.
//!
//! Reference ray casts use small images (parry is slow in debug builds) and run on every core.
//! `REMEMNAV_RENDER_PNG=<dir>` writes the colour images of the cross-check views there.

#![allow(clippy::unwrap_used, reason = "test helpers: a failed unwrap is a failed test")]

use std::sync::Arc;

use rememnav_geometry::{
    AgentPose, Camera, CameraIntrinsics, CameraMount, DepthImage, Isometry3, Point3, SemanticImage,
    Vec3, ViewLabel,
};
use rememnav_sim::mesh::{FaceDir, exposed_face_counts};
use rememnav_sim::parry_bridge::{Collider, ParryScene, camera_rays};
use rememnav_sim::{
    Aabb, Category, Material, RenderSettings, Renderer, RoomType, Scene, SceneBuilder, SceneMeta,
    Texture, ViewRender, write_ply,
};

const S: f64 = 0.05;

fn m(color: [u8; 3], texture: Texture) -> Material {
    Material::new(color, texture)
}

fn p(x: f64, y: f64, z: f64) -> Point3 {
    Point3::new(x, y, z)
}

/// An 8 m × 6 m house: three rooms, walls with door gaps, a floor slab below z = 0, a ceiling,
/// and furniture of every texture including one-voxel legs, a chair back, a picture and a rug.
fn test_house() -> Scene {
    let meta =
        SceneMeta { name: "render-test".into(), seed: None, generator: "tests/render.rs".into() };
    let mut b = SceneBuilder::new(meta, [8.0, 6.0, 2.6], S).unwrap();
    let a =
        b.add_room(RoomType::LivingRoom, Aabb::from_corners(p(0.1, 0.1, 0.0), p(4.0, 5.9, 2.5)));
    let kb = b.add_room(RoomType::Kitchen, Aabb::from_corners(p(4.1, 0.1, 0.0), p(7.9, 3.0, 2.5)));
    let c = b.add_room(RoomType::Bedroom, Aabb::from_corners(p(4.1, 3.1, 0.0), p(7.9, 5.9, 2.5)));
    let floor = b.add_object(Category::Floor, None);
    b.fill_box(floor, m([150, 105, 70], Texture::Wood), p(0.0, 0.0, -0.05), p(4.05, 6.0, 0.0));
    b.fill_box(floor, m([210, 210, 205], Texture::Tile), p(4.05, 0.0, -0.05), p(8.0, 3.05, 0.0));
    b.fill_box(floor, m([120, 130, 150], Texture::Fabric), p(4.05, 3.05, -0.05), p(8.0, 6.0, 0.0));
    let ceiling = b.add_object(Category::Ceiling, None);
    b.fill_box(ceiling, m([235, 235, 230], Texture::Paint), p(0.0, 0.0, 2.5), p(8.0, 6.0, 2.6));
    let wall = b.add_object(Category::Wall, None);
    let paint = m([210, 200, 185], Texture::Paint);
    for (lo, hi) in [
        ([0.0, 0.0], [8.0, 0.1]),
        ([0.0, 5.9], [8.0, 6.0]),
        ([0.0, 0.0], [0.1, 6.0]),
        ([7.9, 0.0], [8.0, 6.0]),
        ([4.0, 0.0], [4.1, 6.0]),
        ([4.1, 3.0], [8.0, 3.1]),
    ] {
        b.fill_box(wall, paint, p(lo[0], lo[1], 0.0), p(hi[0], hi[1], 2.5));
    }
    // Doors: x = 4.0 wall at y ∈ [2.5, 3.4), y = 3.0 wall at x ∈ [5.5, 6.4); 2.1 m high.
    b.clear_box(p(4.0, 2.5, 0.0), p(4.1, 3.4, 2.1));
    b.clear_box(p(5.5, 3.0, 0.0), p(6.4, 3.1, 2.1));
    let wood = m([140, 95, 60], Texture::Wood);
    let table = b.add_object(Category::Table, Some(a));
    b.fill_box(table, wood, p(1.5, 1.0, 0.70), p(2.7, 1.8, 0.75));
    for (x, y) in [(1.5, 1.0), (2.65, 1.0), (1.5, 1.75), (2.65, 1.75)] {
        b.fill_box(table, wood, p(x, y, 0.0), p(x + S, y + S, 0.70));
    }
    let chair = b.add_object(Category::Chair, Some(a));
    let dark = m([90, 60, 40], Texture::Wood);
    b.fill_box(chair, dark, p(1.8, 2.0, 0.42), p(2.25, 2.45, 0.47));
    for (x, y) in [(1.8, 2.0), (2.2, 2.0), (1.8, 2.4), (2.2, 2.4)] {
        b.fill_box(chair, dark, p(x, y, 0.0), p(x + S, y + S, 0.42));
    }
    b.fill_box(chair, dark, p(1.8, 2.4, 0.47), p(2.25, 2.45, 0.9));
    let sofa = b.add_object(Category::Sofa, Some(a));
    let fabric = m([70, 95, 140], Texture::Fabric);
    b.fill_box(sofa, fabric, p(0.5, 4.8, 0.0), p(2.5, 5.7, 0.42));
    b.fill_box(sofa, fabric, p(0.5, 5.5, 0.42), p(2.5, 5.7, 0.85));
    let rug = b.add_object(Category::Rug, Some(a));
    b.fill_box(rug, m([160, 70, 60], Texture::Fabric), p(0.8, 3.0, 0.0), p(2.8, 4.4, S));
    let picture = b.add_object(Category::Picture, Some(a));
    b.fill_box(picture, m([50, 110, 160], Texture::Paint), p(0.1, 2.0, 1.3), p(0.15, 2.8, 1.8));
    let tv = b.add_object(Category::TvMonitor, Some(a));
    b.fill_box(tv, m([25, 28, 32], Texture::Glass), p(3.9, 4.0, 0.8), p(3.95, 5.0, 1.4));
    let plant = b.add_object(Category::Plant, Some(a));
    b.fill_box(plant, m([170, 90, 60], Texture::Ceramic), p(0.3, 0.3, 0.0), p(0.6, 0.6, 0.35));
    b.fill_box(plant, m([60, 120, 50], Texture::Leaf), p(0.2, 0.2, 0.35), p(0.7, 0.7, 1.0));
    let fridge = b.add_object(Category::Refrigerator, Some(kb));
    b.fill_box(fridge, m([170, 172, 176], Texture::Metal), p(7.1, 0.2, 0.0), p(7.8, 0.9, 1.8));
    let counter = b.add_object(Category::Counter, Some(kb));
    b.fill_box(counter, wood, p(4.2, 0.2, 0.0), p(6.5, 0.8, 0.86));
    b.fill_box(counter, m([120, 118, 112], Texture::Stone), p(4.2, 0.2, 0.86), p(6.5, 0.8, 0.9));
    let bed = b.add_object(Category::Bed, Some(c));
    b.fill_box(bed, dark, p(5.5, 4.0, 0.0), p(7.1, 5.9, 0.35));
    b.fill_box(bed, m([230, 228, 220], Texture::Fabric), p(5.55, 4.05, 0.35), p(7.05, 5.85, 0.55));
    let toilet = b.add_object(Category::Toilet, Some(c));
    b.fill_box(toilet, m([240, 240, 240], Texture::Ceramic), p(4.3, 5.2, 0.0), p(4.7, 5.8, 0.42));
    b.finish()
}

/// A camera at `eye` looking at `target` (optical +Y roughly world down).
fn look_at(k: CameraIntrinsics, eye: Point3, target: Point3) -> Camera {
    let dir = target - eye;
    let up = if dir.x.abs() + dir.y.abs() < 1e-9 { Vec3::x() } else { -Vec3::z() };
    Camera::new(k, Isometry3::face_towards(&eye, &target, &up))
}

#[derive(Debug, Default)]
struct Agreement {
    pixels: usize,
    agree: usize,
    max_depth_err_m: f32,
}

impl Agreement {
    fn add(&mut self, r: &ViewRender, depth: &DepthImage, semantic: &SemanticImage) {
        let pairs = r
            .depth
            .as_slice()
            .iter()
            .zip(r.semantic.as_slice())
            .zip(depth.as_slice().iter().zip(semantic.as_slice()));
        for ((d, s), (rd, rs)) in pairs {
            self.pixels += 1;
            let err = (d - rd).abs();
            if s == rs && err <= 1e-3 {
                self.agree += 1;
                self.max_depth_err_m = self.max_depth_err_m.max(err);
            }
        }
    }

    fn fraction(&self) -> f64 {
        self.agree as f64 / self.pixels.max(1) as f64
    }
}

/// Writes the colour image of a view to `$REMEMNAV_RENDER_PNG/<name>.png` when that variable is
/// set (to look at what a test renders).
fn maybe_save(name: &str, r: &ViewRender) {
    let Some(dir) = std::env::var_os("REMEMNAV_RENDER_PNG") else { return };
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (r.rgb.width(), r.rgb.height());
    let img = image::RgbImage::from_raw(w, h, r.rgb.as_slice().concat()).unwrap();
    img.save(dir.join(format!("{}.png", name.replace(' ', "_")))).unwrap();
}

fn reference(
    parry: &ParryScene,
    collider: Collider,
    camera: &Camera,
    max: f32,
) -> (DepthImage, SemanticImage) {
    let hits = parry.cast_rays(collider, &camera_rays(camera), max, 0);
    rememnav_sim::parry_bridge::images_from_hits(camera, &hits).unwrap()
}

#[test]
fn renderer_equals_pixel_centre_ray_casts_through_parry() {
    let scene = Arc::new(test_house());
    let renderer = Renderer::new(Arc::clone(&scene), RenderSettings::default());
    let parry = ParryScene::new(Arc::clone(&scene)).unwrap();
    let k = CameraIntrinsics::new(128, 96, 79f64.to_radians()).unwrap();
    let mount = CameraMount::default();
    let max = renderer.settings().max_depth_m;
    let mut cases: Vec<(&str, Collider, Camera)> = Vec::new();
    // All six views from the middle of the living room.
    let centre = AgentPose::new(p(2.0, 3.2, 0.0), 0.3).unwrap();
    for v in ViewLabel::ALL {
        cases.push(("room centre", Collider::Voxels, Camera::for_view(k, &centre, &mount, v)));
    }
    // All six views next to the doorway (through it into both other rooms), against TriMesh.
    let door = AgentPose::new(p(3.4, 2.95, 0.0), 0.1).unwrap();
    for v in ViewLabel::ALL {
        cases.push(("by the door", Collider::TriMesh, Camera::for_view(k, &door, &mount, v)));
    }
    cases.extend([
        ("into a corner", Collider::Voxels, look_at(k, p(0.7, 0.7, 1.2), p(0.1, 0.1, 0.6))),
        (
            "into the bedroom corner",
            Collider::Voxels,
            look_at(k, p(6.0, 4.0, 2.0), p(7.9, 3.1, 2.5)),
        ),
        ("through the doorway", Collider::Voxels, look_at(k, p(2.5, 2.9, 1.0), p(6.0, 3.0, 0.8))),
        ("through both doors", Collider::TriMesh, look_at(k, p(3.0, 2.9, 1.5), p(6.0, 5.0, 0.3))),
        (
            "at chair and table legs",
            Collider::Voxels,
            look_at(k, p(3.2, 2.6, 0.4), p(2.0, 1.6, 0.3)),
        ),
        (
            "at the picture edge-on",
            Collider::Voxels,
            look_at(k, p(1.0, 3.4, 1.5), p(0.1, 2.2, 1.55)),
        ),
        ("straight down", Collider::Voxels, look_at(k, p(2.1, 1.4, 2.0), p(2.1, 1.4, 0.0))),
        ("straight up", Collider::TriMesh, look_at(k, p(2.1, 1.4, 1.0), p(2.1, 1.4, 3.0))),
        ("on a face plane", Collider::Voxels, look_at(k, p(1.0, 1.0, 0.75), p(2.0, 1.4, 0.75))),
    ]);
    let mut total = Agreement::default();
    for (name, collider, camera) in &cases {
        let r = renderer.render(camera);
        maybe_save(&format!("{name} {}", total.pixels / 12288), &r);
        let (depth, semantic) = reference(&parry, *collider, camera, max);
        let mut one = Agreement::default();
        one.add(&r, &depth, &semantic);
        eprintln!(
            "{name:<24} {collider:?}: {}/{} pixels agree ({:.3}%), max depth error {:.2e} m",
            one.agree,
            one.pixels,
            one.fraction() * 100.0,
            one.max_depth_err_m
        );
        assert!(one.fraction() >= 0.995, "{name}: only {:.3}% agree", one.fraction() * 100.0);
        total.add(&r, &depth, &semantic);
    }
    eprintln!("all: {:.4}% of {} pixels agree", total.fraction() * 100.0, total.pixels);
    assert!(total.fraction() >= 0.999, "only {:.4}% agree", total.fraction() * 100.0);
}

#[test]
fn a_camera_inside_a_wall_sees_the_wall_at_distance_zero_like_a_solid_ray_cast() {
    let scene = Arc::new(test_house());
    let renderer = Renderer::new(Arc::clone(&scene), RenderSettings::default());
    let parry = ParryScene::new(Arc::clone(&scene)).unwrap();
    let k = CameraIntrinsics::new(64, 48, 1.4).unwrap();
    // Inside the 10 cm interior wall at x ∈ [4.0, 4.1).
    let camera = look_at(k, p(4.05, 1.5, 1.0), p(6.0, 1.5, 0.5));
    let r = renderer.render(&camera);
    let (depth, semantic) = reference(&parry, Collider::Voxels, &camera, 10.0);
    let wall = scene.objects_of(Category::Wall).next().unwrap().id.0;
    assert!(r.semantic.as_slice().iter().all(|&s| s == wall));
    assert!(r.depth.as_slice().iter().all(|&d| d == 0.0));
    let mut a = Agreement::default();
    a.add(&r, &depth, &semantic);
    assert_eq!(a.agree, a.pixels, "{a:?}");
    // The panorama from there does not crash either.
    let pose = AgentPose::new(p(4.05, 1.5, 0.0), 0.0).unwrap();
    let views = renderer.render_panorama(&pose, &CameraMount::default(), k);
    assert!(views.iter().all(|v| v.depth.as_slice().iter().all(|&d| d == 0.0)));
}

#[test]
fn panoramas_are_bit_identical_across_runs_and_thread_counts() {
    let scene = Arc::new(test_house());
    let one = Renderer::new(
        Arc::clone(&scene),
        RenderSettings { threads: 1, ..RenderSettings::default() },
    );
    let many = Renderer::new(
        Arc::clone(&scene),
        RenderSettings { threads: 3, ..RenderSettings::default() },
    );
    let k = CameraIntrinsics::new(320, 240, 79f64.to_radians()).unwrap();
    let pose = AgentPose::new(p(2.2, 3.0, 0.0), -0.7).unwrap();
    let mount = CameraMount::default();
    let a = one.render_panorama(&pose, &mount, k);
    let b = many.render_panorama(&pose, &mount, k);
    let c = many.render_panorama(&pose, &mount, k);
    for ((x, y), z) in a.iter().zip(&b).zip(&c) {
        assert!(x == y && y == z);
        let bits =
            |v: &ViewRender| v.depth.as_slice().iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(x), bits(y));
    }
    // Views come back in ViewLabel::ALL order.
    for (v, view) in ViewLabel::ALL.into_iter().zip(&a) {
        assert!(one.render_view(&pose, &mount, k, v) == *view);
    }
}

#[test]
fn odd_cameras_do_not_panic() {
    let scene = Arc::new(test_house());
    let k_small = CameraIntrinsics::new(1, 1, 1.0).unwrap();
    let k_wide = CameraIntrinsics::new(33, 17, 3.1).unwrap();
    let k_narrow = CameraIntrinsics::new(40, 30, 1e-4).unwrap();
    let cameras = [
        look_at(k_small, p(2.0, 3.0, 1.0), p(3.0, 3.0, 1.0)),
        look_at(k_wide, p(2.0, 3.0, 1.0), p(3.0, 3.0, 1.0)),
        look_at(k_narrow, p(2.0, 3.0, 1.0), p(3.0, 3.0, 1.0)),
        look_at(k_wide, p(2.0, 3.0, 1.0), p(2.0, 3.0, -1.0)),
        // Outside the grid, far away, looking at the house and away from it.
        look_at(k_wide, p(-50.0, -40.0, 30.0), p(4.0, 3.0, 1.0)),
        look_at(k_wide, p(-50.0, -40.0, 30.0), p(-60.0, -40.0, 30.0)),
        // Exactly on voxel corners and face planes.
        look_at(k_wide, p(2.0, 3.0, 0.0), p(3.0, 3.0, 0.0)),
        look_at(k_wide, p(4.1, 3.0, 0.0), p(5.0, 3.0, 0.0)),
        Camera::new(k_wide, Isometry3::translation(f64::NAN, 0.0, 0.0)),
    ];
    for max_depth_m in [10.0, f32::INFINITY, f32::MAX, f32::NAN, 0.0, -1.0, 1e-30] {
        let r = Renderer::new(
            Arc::clone(&scene),
            RenderSettings { max_depth_m, ..RenderSettings::default() },
        );
        for camera in &cameras {
            let v = r.render(camera);
            let n = camera.intrinsics().pixel_count();
            assert_eq!(v.rgb.as_slice().len(), n);
            // Deferred colour: the same three images, bit for bit.
            let lazy = r.render_lazy(camera);
            assert_eq!(lazy.depth.as_slice().len(), n);
            assert!(
                lazy.depth
                    .as_slice()
                    .iter()
                    .zip(v.depth.as_slice())
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{camera:?}"
            );
            assert_eq!(lazy.semantic, v.semantic, "{camera:?}");
            assert_eq!(lazy.rgb.get(), &v.rgb, "{camera:?}");
            assert!(v.depth.as_slice().iter().all(|d| *d >= 0.0), "{camera:?}");
            if max_depth_m <= 0.0 {
                assert!(v.depth.as_slice().iter().all(|&d| d == 0.0));
            }
        }
    }
}

#[test]
fn depth_beyond_the_range_is_zero_but_colour_and_instance_stay() {
    let scene = Arc::new(test_house());
    let near = Renderer::new(
        Arc::clone(&scene),
        RenderSettings { max_depth_m: 2.0, ..RenderSettings::default() },
    );
    let far = Renderer::new(Arc::clone(&scene), RenderSettings::default());
    let k = CameraIntrinsics::new(64, 48, 1.2).unwrap();
    let camera = look_at(k, p(0.5, 3.0, 1.2), p(3.9, 3.0, 1.2));
    let (a, b) = (near.render(&camera), far.render(&camera));
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(a.semantic, b.semantic);
    let mut clipped = 0;
    for (da, db) in a.depth.as_slice().iter().zip(b.depth.as_slice()) {
        if *db > 2.0 {
            assert_eq!(*da, 0.0);
            clipped += 1;
        } else {
            assert_eq!(da, db);
        }
    }
    assert!(clipped > 100, "{clipped}");
}

/// A parsed binary little-endian PLY: vertices and triangles.
type ParsedPly = (Vec<[f32; 3]>, Vec<[u8; 3]>, Vec<[u32; 3]>);

fn parse_ply(bytes: &[u8]) -> ParsedPly {
    let end = b"end_header\n";
    let at = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
    let header = std::str::from_utf8(&bytes[..at]).unwrap();
    assert!(header.starts_with("ply\nformat binary_little_endian 1.0\n"));
    let count = |name: &str| -> usize {
        let line = header.lines().find(|l| l.starts_with(&format!("element {name} "))).unwrap();
        line.rsplit(' ').next().unwrap().parse().unwrap()
    };
    assert!(header.contains("property list uchar int vertex_indices"));
    let (nv, nf) = (count("vertex"), count("face"));
    let mut body = &bytes[at..];
    let mut take = |n: usize| {
        let (a, b) = body.split_at(n);
        body = b;
        a
    };
    let f32_at = |b: &[u8]| f32::from_le_bytes(b.try_into().unwrap());
    let mut verts = Vec::with_capacity(nv);
    let mut colors = Vec::with_capacity(nv);
    for _ in 0..nv {
        let v = take(15);
        verts.push([f32_at(&v[0..4]), f32_at(&v[4..8]), f32_at(&v[8..12])]);
        colors.push([v[12], v[13], v[14]]);
    }
    let mut tris = Vec::with_capacity(nf);
    for _ in 0..nf {
        let f = take(13);
        assert_eq!(f[0], 3);
        let i = |o: usize| u32::from_le_bytes(f[o..o + 4].try_into().unwrap());
        tris.push([i(1), i(5), i(9)]);
    }
    assert!(body.is_empty());
    (verts, colors, tris)
}

#[test]
fn the_ply_mesh_describes_exactly_the_voxel_surfaces() {
    let scene = test_house();
    let mut bytes = Vec::new();
    let stats = write_ply(&scene, &mut bytes).unwrap();
    assert_eq!(stats.bytes, bytes.len());
    let (verts, colors, tris) = parse_ply(&bytes);
    assert_eq!((verts.len(), tris.len()), (stats.vertices, stats.faces));
    assert_eq!(stats.faces, 2 * stats.quads);
    // Every colour is a material base colour.
    let palette: Vec<[u8; 3]> = scene.palette().iter().map(|s| s.material.color).collect();
    assert!(colors.iter().all(|c| palette.contains(c)));
    // Area per outward direction = exposed voxel faces × s².
    let mut area = [0.0f64; 6];
    for t in &tris {
        let [a, b, c] = t.map(|i| verts[i as usize].map(f64::from));
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let axis = (0..3).max_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs())).unwrap();
        let dir = FaceDir::from_axis(axis, n[axis] > 0.0);
        area[dir.index()] += 0.5 * n[axis].abs();
    }
    let faces = exposed_face_counts(scene.grid());
    for dir in FaceDir::ALL {
        let expected = faces[dir.index()] as f64 * S * S;
        assert!(
            (area[dir.index()] - expected).abs() < 1e-6 * expected.max(1.0),
            "{dir:?}: {} vs {expected}",
            area[dir.index()]
        );
    }
    // Rays against the exported triangles agree with the voxel ray cast.
    let scene = Arc::new(scene);
    let parry = ParryScene::new(Arc::clone(&scene)).unwrap();
    let mesh = parry3d::shape::TriMesh::new(
        verts.iter().map(|v| parry3d::math::Vector::new(v[0], v[1], v[2])).collect(),
        tris,
    )
    .unwrap();
    let k = CameraIntrinsics::new(48, 36, 1.4).unwrap();
    let pose = AgentPose::new(p(2.0, 3.2, 0.0), 2.0).unwrap();
    let mut agree = 0usize;
    let mut total = 0usize;
    for v in ViewLabel::ALL {
        let camera = Camera::for_view(k, &pose, &CameraMount::default(), v);
        for ray in camera_rays(&camera) {
            use parry3d::query::RayCast;
            let t = mesh.cast_ray(&parry3d::math::Pose::IDENTITY, &ray, 100.0, true);
            let (voxel_t, _) = parry.cast(Collider::Voxels, &ray, f32::INFINITY);
            total += 1;
            if t.is_some_and(|t| (t - voxel_t).abs() < 1e-3) {
                agree += 1;
            }
        }
    }
    assert!(agree as f64 >= 0.999 * total as f64, "{agree} of {total}");
}

#[test]
fn lazy_panoramas_shade_colour_only_when_read_and_equal_eager_ones() {
    let scene = Arc::new(rememnav_sim::render_bench::synthetic_house(3));
    let poses = rememnav_sim::render_bench::free_floor_poses(&scene, 3, 11);
    let r = Renderer::new(Arc::clone(&scene), RenderSettings::default());
    let k = CameraIntrinsics::new(96, 72, 79f64.to_radians()).unwrap();
    let mount = rememnav_geometry::CameraMount::default();
    for pose in &poses {
        let eager = r.render_panorama(pose, &mount, k);
        let lazy = r.render_panorama_lazy(pose, &mount, k);
        for (e, l) in eager.iter().zip(&lazy) {
            assert!(!l.rgb.is_ready(), "colour is shaded only when read");
            assert_eq!((l.rgb.width(), l.rgb.height()), (96, 72));
            assert_eq!(l.semantic, e.semantic);
            assert!(
                l.depth
                    .as_slice()
                    .iter()
                    .zip(e.depth.as_slice())
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
            assert_eq!(l.rgb.get(), &e.rgb);
            assert!(l.rgb.is_ready());
        }
    }
}
