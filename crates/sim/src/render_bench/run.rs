//! The benchmark itself: timings of panoramas and of parry ray casts of the same pixels.

use std::fmt;
use std::sync::Arc;
use std::time::Instant;

use rememnav_geometry::{AgentPose, Camera, CameraIntrinsics, CameraMount, ViewLabel};

use crate::parry_bridge::{Collider, ParryScene, camera_rays};
use crate::render::{RenderSettings, Renderer};
use crate::scene::Scene;

/// What [`run_render_benchmark`] does.
#[derive(Debug, Clone)]
pub struct RenderBenchOptions {
    /// Camera of every view.
    pub intrinsics: CameraIntrinsics,
    /// Camera mount.
    pub mount: CameraMount,
    /// Threads for the multi-threaded figures (0 = every core).
    pub threads: usize,
    /// Passes over all poses for the panorama timings (each pass renders every pose once).
    pub passes: usize,
    /// Poses whose panorama pixels are also ray-cast through parry (0 skips parry).
    pub parry_poses: usize,
}

impl Default for RenderBenchOptions {
    fn default() -> Self {
        Self {
            intrinsics: CameraIntrinsics::default(),
            mount: CameraMount::default(),
            threads: 0,
            passes: 3,
            parry_poses: 2,
        }
    }
}

/// Ray-cast throughput of one parry shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParryThroughput {
    /// Million rays per second on one thread.
    pub single_thread_mrays_s: f64,
    /// Million rays per second on [`RenderBenchReport::threads`] threads.
    pub mrays_s: f64,
}

/// The figures of [`run_render_benchmark`]; `Display` prints them.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderBenchReport {
    /// Scene name.
    pub scene: String,
    /// Occupied voxels.
    pub voxels: usize,
    /// Quads the renderer draws from.
    pub quads: usize,
    /// Time to build the renderer (meshing), milliseconds.
    pub build_ms: f64,
    /// Image width and height.
    pub image: (u32, u32),
    /// Poses rendered per pass.
    pub poses: usize,
    /// Threads used for the multi-threaded figures.
    pub threads: usize,
    /// Median time of one panorama (six views, RGB + depth + semantics), milliseconds.
    pub panorama_ms: f64,
    /// 90th percentile of the same.
    pub panorama_ms_p90: f64,
    /// Pixels per second, millions (six views × width × height / median time).
    pub mpx_s: f64,
    /// Median panorama time with one thread (the six views one after another), milliseconds.
    pub single_thread_panorama_ms: f64,
    /// Pixels per second with one thread, millions.
    pub single_thread_mpx_s: f64,
    /// Rays cast through parry (the pixels of the first poses' panoramas).
    pub parry_rays: usize,
    /// parry `Voxels` throughput.
    pub parry_voxels: Option<ParryThroughput>,
    /// parry `TriMesh` throughput.
    pub parry_trimesh: Option<ParryThroughput>,
    /// Fraction of those pixels where the renderer and the `TriMesh` ray cast agree (depth within
    /// 1 mm and the same instance).
    pub trimesh_agreement: Option<f64>,
}

impl RenderBenchReport {
    /// Renderer pixels per second over `TriMesh` rays per second, both on
    /// [`threads`](Self::threads) threads.
    pub fn speedup_vs_trimesh(&self) -> Option<f64> {
        self.parry_trimesh.map(|t| self.mpx_s / t.mrays_s)
    }

    /// Renderer pixels per second over `Voxels` rays per second, both on
    /// [`threads`](Self::threads) threads.
    pub fn speedup_vs_voxels(&self) -> Option<f64> {
        self.parry_voxels.map(|t| self.mpx_s / t.mrays_s)
    }
}

impl fmt::Display for RenderBenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (w, h) = self.image;
        writeln!(
            f,
            "scene {}: {} voxels, {} quads (renderer built in {:.0} ms)",
            self.scene, self.voxels, self.quads, self.build_ms
        )?;
        writeln!(
            f,
            "panorama = 6 views × {w}×{h} (RGB + depth + semantics), {} poses",
            self.poses
        )?;
        writeln!(
            f,
            "panorama_ms median {:.2} (p90 {:.2}) on {} threads: {:.1} Mpx/s",
            self.panorama_ms, self.panorama_ms_p90, self.threads, self.mpx_s
        )?;
        writeln!(
            f,
            "panorama_ms median {:.2} on 1 thread: {:.1} Mpx/s",
            self.single_thread_panorama_ms, self.single_thread_mpx_s
        )?;
        if self.parry_rays > 0 {
            writeln!(
                f,
                "parry ray cast of the same pixel-centre rays ({} rays):",
                self.parry_rays
            )?;
            for (name, t) in [("Voxels ", self.parry_voxels), ("TriMesh", self.parry_trimesh)] {
                if let Some(t) = t {
                    writeln!(
                        f,
                        "  {name}: {:.2} Mrays/s on 1 thread, {:.2} Mrays/s on {} threads",
                        t.single_thread_mrays_s, t.mrays_s, self.threads
                    )?;
                }
            }
            if let (Some(v), Some(t)) = (self.speedup_vs_voxels(), self.speedup_vs_trimesh()) {
                writeln!(
                    f,
                    "renderer vs parry on {} threads: {t:.1}× TriMesh, {v:.1}× Voxels",
                    self.threads
                )?;
            }
            if let Some(a) = self.trimesh_agreement {
                writeln!(
                    f,
                    "renderer = TriMesh ray cast (depth ±1 mm, same instance) on {:.3}% of those pixels",
                    a * 100.0
                )?;
            }
        }
        Ok(())
    }
}

fn median_and_p90(mut ms: Vec<f64>) -> (f64, f64) {
    if ms.is_empty() {
        return (0.0, 0.0);
    }
    (rememnav_geometry::percentile(&mut ms, 0.5), rememnav_geometry::percentile(&mut ms, 0.9))
}

/// Times panoramas from `poses` (with `options.threads` and with one thread) and, for the first
/// `options.parry_poses` poses, a parry `Voxels` and `TriMesh` ray cast of the same pixels.
pub fn run_render_benchmark(
    scene: Arc<Scene>,
    poses: &[AgentPose],
    options: &RenderBenchOptions,
) -> RenderBenchReport {
    let threads = match options.threads {
        0 => std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
        t => t,
    };
    let t0 = Instant::now();
    let renderer =
        Renderer::new(Arc::clone(&scene), RenderSettings { threads, ..RenderSettings::default() });
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    let single = Renderer::new(
        Arc::clone(&scene),
        RenderSettings { threads: 1, ..RenderSettings::default() },
    );
    let k = options.intrinsics;
    let px = 6.0 * k.pixel_count() as f64;
    let time = |r: &Renderer| {
        // One warm-up panorama, then every pose `passes` times.
        if let Some(first) = poses.first() {
            std::hint::black_box(r.render_panorama(first, &options.mount, k));
        }
        let mut ms = Vec::new();
        for _ in 0..options.passes.max(1) {
            for pose in poses {
                let t = Instant::now();
                std::hint::black_box(r.render_panorama(pose, &options.mount, k));
                ms.push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
        median_and_p90(ms)
    };
    let (panorama_ms, panorama_ms_p90) = time(&renderer);
    let (single_ms, _) = time(&single);
    let mpx = |ms: f64| if ms > 0.0 { px / (ms * 1e3) } else { 0.0 };
    let mut report = RenderBenchReport {
        scene: scene.meta().name.clone(),
        voxels: scene.grid().occupied_count(),
        quads: renderer.quad_count(),
        build_ms,
        image: (k.width(), k.height()),
        poses: poses.len(),
        threads,
        panorama_ms,
        panorama_ms_p90,
        mpx_s: mpx(panorama_ms),
        single_thread_panorama_ms: single_ms,
        single_thread_mpx_s: mpx(single_ms),
        parry_rays: 0,
        parry_voxels: None,
        parry_trimesh: None,
        trimesh_agreement: None,
    };
    let parry_poses = &poses[..options.parry_poses.min(poses.len())];
    if parry_poses.is_empty() {
        return report;
    }
    let Ok(parry) = ParryScene::new(scene) else { return report };
    let cameras: Vec<Camera> = parry_poses
        .iter()
        .flat_map(|pose| ViewLabel::ALL.map(|v| Camera::for_view(k, pose, &options.mount, v)))
        .collect();
    let rays: Vec<_> = cameras.iter().flat_map(camera_rays).collect();
    let max_depth = renderer.settings().max_depth_m;
    let throughput = |collider: Collider, threads: usize| {
        let t = Instant::now();
        let hits = parry.cast_rays(collider, &rays, max_depth, threads);
        (rays.len() as f64 / t.elapsed().as_secs_f64() / 1e6, hits)
    };
    let (v1, _) = throughput(Collider::Voxels, 1);
    let (vn, _) = throughput(Collider::Voxels, threads);
    let (t1, _) = throughput(Collider::TriMesh, 1);
    let (tn, hits) = throughput(Collider::TriMesh, threads);
    let mut agree = 0usize;
    let views = cameras.iter().flat_map(|c| {
        let v = renderer.render(c);
        v.depth
            .as_slice()
            .iter()
            .copied()
            .zip(v.semantic.as_slice().iter().copied())
            .collect::<Vec<_>>()
    });
    for ((d, s), (hd, hs)) in views.zip(hits.iter()) {
        if s == *hs && (d - hd).abs() <= 1e-3 {
            agree += 1;
        }
    }
    report.parry_rays = rays.len();
    report.parry_voxels = Some(ParryThroughput { single_thread_mrays_s: v1, mrays_s: vn });
    report.parry_trimesh = Some(ParryThroughput { single_thread_mrays_s: t1, mrays_s: tn });
    report.trimesh_agreement = Some(agree as f64 / rays.len().max(1) as f64);
    report
}
