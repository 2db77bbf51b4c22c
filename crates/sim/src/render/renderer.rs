//! The public renderer: settings, the three images of a view, panoramas on several threads.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use rememnav_geometry::{
    AgentPose, Camera, CameraIntrinsics, CameraMount, DepthImage, ImageBuf, RgbImage,
    SemanticImage, ViewLabel,
};

use crate::render::raster::{ChunkedMesh, NO_QUAD, View, rasterise};
use crate::render::shade::{QuadLook, ShadeParams, shade};
use crate::scene::Scene;

/// Default depth range of the depth image, metres.
pub const DEFAULT_MAX_DEPTH_M: f32 = 10.0;

/// Renderer settings.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// Depth range, metres: a pixel whose surface is further than this (z-depth) gets depth 0.
    /// Its colour and instance id are still those of the surface (the camera and the semantic
    /// sensor see it; only the depth sensor is out of range). NaN or `+∞` means no limit; 0 or
    /// less makes every depth 0.
    pub max_depth_m: f32,
    /// Colour of pixels that hit nothing.
    pub background_rgb: [u8; 3],
    /// Threads for [`Renderer::render_panorama`]: 0 uses every available core (at most 6, one
    /// per view), 1 renders the six views one after another on the calling thread.
    pub threads: usize,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self { max_depth_m: DEFAULT_MAX_DEPTH_M, background_rgb: [0, 0, 0], threads: 0 }
    }
}

/// The three images of one view, all of the camera's size.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewRender {
    /// Shaded colour, sRGB.
    pub rgb: RgbImage,
    /// z-depth along the optical axis in metres; 0 where nothing is hit, or the hit is beyond
    /// [`RenderSettings::max_depth_m`].
    pub depth: DepthImage,
    /// Instance id per pixel ([`InstanceId`](crate::InstanceId) numbers); 0 where nothing is hit.
    pub semantic: SemanticImage,
}

/// A rasteriser for one scene: the scene's voxel faces merged into quads once, then any number
/// of views (see the [module docs](crate::render) for the method).
#[derive(Debug, Clone)]
pub struct Renderer {
    scene: Arc<Scene>,
    settings: RenderSettings,
    mesh: ChunkedMesh,
    looks: Vec<QuadLook>,
}

impl Renderer {
    /// Meshes `scene` (greedy quads in 32³-voxel chunks) and prepares their shading data.
    pub fn new(scene: Arc<Scene>, settings: RenderSettings) -> Renderer {
        let mesh = ChunkedMesh::new(scene.grid());
        let looks = mesh.quads().iter().map(|q| QuadLook::new(q, &scene)).collect();
        Renderer { scene, settings, mesh, looks }
    }

    /// The scene being rendered.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The settings.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Number of quads the renderer draws from (after chunking).
    pub fn quad_count(&self) -> usize {
        self.looks.len()
    }

    /// Renders one view from any camera pose.
    ///
    /// A camera whose centre lies inside an occupied voxel sees that voxel at distance 0, as a
    /// ray cast from there would: depth 0, the voxel's instance everywhere and a dark version of
    /// its colour.
    pub fn render(&self, camera: &Camera) -> ViewRender {
        let k = camera.intrinsics();
        let (w, h) = (k.width(), k.height());
        let n = k.pixel_count();
        let grid = self.scene.grid();
        let centre = camera.center_in_world();
        let [i, j, kk] = grid.voxel_of(&centre);
        let inside = grid.get(i, j, kk);
        if inside != 0 {
            let instance = self.scene.surface(inside).map_or(0, |s| s.instance.0);
            let color = self
                .scene
                .surface(inside)
                .map_or(self.settings.background_rgb, |s| s.material.color.map(|c| c / 3));
            return ViewRender {
                rgb: image(w, h, vec![color; n]),
                depth: image(w, h, vec![0.0; n]),
                semantic: image(w, h, vec![instance; n]),
            };
        }
        let view = View::new(camera, grid);
        // -0.0, not 0.0: a zeroed allocation would be mapped to the zero page on the first read
        // and faulted again on the first write; -0.0 compares like 0 (nothing nearer).
        let mut inv_depth = vec![-0.0f32; n];
        let mut ids = vec![NO_QUAD; n];
        rasterise(&self.mesh, &view, &mut inv_depth, &mut ids);
        let mut rgb = vec![[0u8; 3]; n];
        let params = ShadeParams {
            background: self.settings.background_rgb,
            max_depth_m: self.settings.max_depth_m,
        };
        shade(&self.looks, &view, &params, &mut inv_depth, &mut ids, &mut rgb);
        ViewRender {
            rgb: image(w, h, rgb),
            depth: image(w, h, inv_depth),
            semantic: image(w, h, ids),
        }
    }

    /// Renders view `view` of an agent at `pose`.
    pub fn render_view(
        &self,
        pose: &AgentPose,
        mount: &CameraMount,
        intrinsics: CameraIntrinsics,
        view: ViewLabel,
    ) -> ViewRender {
        self.render(&Camera::for_view(intrinsics, pose, mount, view))
    }

    /// Renders the six views of an agent at `pose`, in [`ViewLabel::ALL`] order, on
    /// [`RenderSettings::threads`] threads. The images do not depend on the thread count.
    pub fn render_panorama(
        &self,
        pose: &AgentPose,
        mount: &CameraMount,
        intrinsics: CameraIntrinsics,
    ) -> [ViewRender; 6] {
        let cameras = ViewLabel::ALL.map(|v| Camera::for_view(intrinsics, pose, mount, v));
        let threads = match self.settings.threads {
            0 => std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
            t => t,
        }
        .min(cameras.len());
        if threads <= 1 {
            return cameras.map(|c| self.render(&c));
        }
        // Views are handed out in order from a shared counter; each is rendered by one thread.
        let next = AtomicUsize::new(0);
        let mut done: Vec<(usize, ViewRender)> = std::thread::scope(|scope| {
            let workers: Vec<_> = (0..threads)
                .map(|_| {
                    scope.spawn(|| {
                        let mut out = Vec::new();
                        loop {
                            let i = next.fetch_add(1, Ordering::Relaxed);
                            let Some(camera) = cameras.get(i) else { break };
                            out.push((i, self.render(camera)));
                        }
                        out
                    })
                })
                .collect();
            workers
                .into_iter()
                .flat_map(|w| match w.join() {
                    Ok(v) => v,
                    Err(panic) => std::panic::resume_unwind(panic),
                })
                .collect()
        });
        done.sort_by_key(|(i, _)| *i);
        let mut views = done.into_iter().map(|(_, v)| v);
        // Every index 0..6 was rendered exactly once.
        std::array::from_fn(|i| views.next().unwrap_or_else(|| self.render(&cameras[i])))
    }
}

/// An image of a size the intrinsics already validated.
pub(crate) fn image<T>(width: u32, height: u32, data: Vec<T>) -> ImageBuf<T> {
    ImageBuf::from_vec(width, height, data)
        .expect("camera intrinsics guarantee a valid image size and the buffer matches it")
}
