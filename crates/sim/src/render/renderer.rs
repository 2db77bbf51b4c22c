//! The public renderer: settings, the three images of a view, panoramas on several threads.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use rememnav_geometry::{
    AgentPose, Camera, CameraIntrinsics, CameraMount, DepthImage, ImageBuf, LazyRgbImage, RgbImage,
    SemanticImage, ViewLabel,
};

use crate::error::SimError;
use crate::render::raster::{ChunkedMesh, NO_QUAD, View, rasterise_rows, visible_quads};
use crate::render::shade::{QuadLook, ShadeParams, Shader, depth_and_instances};
use crate::scene::Scene;

/// Rows rendered together: a band's buffers (640 px × 16 rows × 11 bytes) stay in L2 while
/// every quad crossing it is drawn and the band is shaded.
const BAND_ROWS: usize = 16;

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

impl RenderSettings {
    /// The most threads [`RenderSettings::validate`] accepts (a panorama uses at most six).
    pub const MAX_THREADS: usize = 1024;

    /// Checks the settings of a simulator's renderer; the error names the field
    /// (`render.max_depth_m`, `render.threads`). `max_depth_m` is a distance above 0, or NaN or
    /// `+∞` for no limit (0 or less would make every depth 0, which [`Renderer::new`] allows but
    /// no agent can use); `threads` is 0 (every core) to [`Self::MAX_THREADS`];
    /// `background_rgb` is any colour.
    ///
    /// # Errors
    /// [`SimError::Config`] for the first field out of its bounds.
    pub fn validate(&self) -> Result<(), SimError> {
        let d = self.max_depth_m;
        if !(d.is_nan() || d > 0.0) {
            return Err(SimError::Config {
                field: "render.max_depth_m",
                expected: "a distance > 0 metres, or NaN or +inf for no limit",
                value: format!("{d:?}"),
            });
        }
        if self.threads > Self::MAX_THREADS {
            return Err(SimError::Config {
                field: "render.threads",
                expected: "0 (every core) to 1024",
                value: self.threads.to_string(),
            });
        }
        Ok(())
    }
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

/// The images of one view with the colour image deferred until it is first read
/// ([`Renderer::render_lazy`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LazyViewRender {
    /// Shaded colour, sRGB, computed on first [`LazyRgbImage::get`] (pixel for pixel what
    /// [`Renderer::render`] draws).
    pub rgb: LazyRgbImage,
    /// As [`ViewRender::depth`].
    pub depth: DepthImage,
    /// As [`ViewRender::semantic`].
    pub semantic: SemanticImage,
}

/// A rasteriser for one scene: the scene's voxel faces merged into quads once, then any number
/// of views (see the [module docs](crate::render) for the method).
#[derive(Debug, Clone)]
pub struct Renderer {
    scene: Arc<Scene>,
    settings: RenderSettings,
    mesh: ChunkedMesh,
    looks: Arc<[QuadLook]>,
}

impl Renderer {
    /// Meshes `scene` (greedy quads in 32³-voxel chunks) and prepares their shading data.
    pub fn new(scene: Arc<Scene>, settings: RenderSettings) -> Renderer {
        let mesh = ChunkedMesh::new(scene.grid());
        let looks: Arc<[QuadLook]> =
            mesh.quads().iter().map(|q| QuadLook::new(q, &scene)).collect();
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
        if let Some(inside) = self.inside_view(camera) {
            return inside;
        }
        let k = camera.intrinsics();
        let (w, h) = (k.width(), k.height());
        let view = View::new(camera, self.scene.grid());
        let params = self.shade_params();
        let mut shader = Shader::new(&self.looks, &view, &params);
        let mut rgb: Vec<[u8; 3]> = Vec::with_capacity(k.pixel_count());
        // Each band is shaded in place right after it is rasterised, while it is in cache.
        let (inv_depth, ids) = self.rasterise_in_bands(&view, |rows, inv_depth, ids| {
            rgb.resize(rows.end * view.width, [0; 3]);
            shader.rows(rows, inv_depth, ids, &mut rgb);
        });
        ViewRender {
            rgb: image(w, h, rgb),
            depth: image(w, h, inv_depth),
            semantic: image(w, h, ids),
        }
    }

    fn shade_params(&self) -> ShadeParams {
        ShadeParams {
            background: self.settings.background_rgb,
            max_depth_m: self.settings.max_depth_m,
        }
    }

    /// Rasterises `view` a band of [`BAND_ROWS`] rows at a time into `(1/z, quad code)` buffers,
    /// calling `after_band(rows, inv_depth, codes)` on the whole buffers (filled up to the band's
    /// end) after each band. The buffers are grown band by band and written once while the band
    /// is in cache (no zeroing pass over fresh memory first); −0.0 compares like 0: nothing
    /// nearer.
    fn rasterise_in_bands(
        &self,
        view: &View,
        mut after_band: impl FnMut(std::ops::Range<usize>, &mut [f32], &mut [u32]),
    ) -> (Vec<f32>, Vec<u32>) {
        let quads = visible_quads(&self.mesh, view);
        let n = view.width * view.height;
        let mut inv_depth: Vec<f32> = Vec::with_capacity(n);
        let mut codes: Vec<u32> = Vec::with_capacity(n);
        let mut start = 0;
        while start < view.height {
            let end = (start + BAND_ROWS).min(view.height);
            let band = start * view.width..end * view.width;
            inv_depth.resize(band.end, -0.0);
            codes.resize(band.end, NO_QUAD);
            rasterise_rows(
                &quads,
                view,
                start..end,
                &mut inv_depth[band.clone()],
                &mut codes[band],
            );
            after_band(start..end, &mut inv_depth, &mut codes);
            start = end;
        }
        (inv_depth, codes)
    }

    /// The images of a camera whose centre is inside an occupied voxel, or `None`.
    fn inside_view(&self, camera: &Camera) -> Option<ViewRender> {
        let k = camera.intrinsics();
        let (w, h) = (k.width(), k.height());
        let n = k.pixel_count();
        let grid = self.scene.grid();
        let [i, j, kk] = grid.voxel_of(&camera.center_in_world());
        let inside = grid.get(i, j, kk);
        if inside == 0 {
            return None;
        }
        let surface = self.scene.surface(inside);
        let instance = surface.map_or(0, |s| s.instance.0);
        let color =
            surface.map_or(self.settings.background_rgb, |s| s.material.color.map(|c| c / 3));
        Some(ViewRender {
            rgb: image(w, h, vec![color; n]),
            depth: image(w, h, vec![0.0; n]),
            semantic: image(w, h, vec![instance; n]),
        })
    }

    /// Renders one view like [`Renderer::render`], but defers shading the colour image until it
    /// is first read: depth and semantics cost a fraction of a full render, and a consumer that
    /// never looks at colour never pays for it. The colour image, when read, equals
    /// [`Renderer::render`]'s pixel for pixel. Until then the view keeps its rasteriser buffers
    /// (8 bytes per pixel).
    pub fn render_lazy(&self, camera: &Camera) -> LazyViewRender {
        if let Some(inside) = self.inside_view(camera) {
            return LazyViewRender {
                rgb: LazyRgbImage::ready(inside.rgb),
                depth: inside.depth,
                semantic: inside.semantic,
            };
        }
        let k = camera.intrinsics();
        let (w, h) = (k.width(), k.height());
        let n = k.pixel_count();
        let view = View::new(camera, self.scene.grid());
        let params = self.shade_params();
        let mut depth: Vec<f32> = Vec::with_capacity(n);
        let mut semantic: Vec<u32> = Vec::with_capacity(n);
        let (mut inv_depth, mut codes) =
            self.rasterise_in_bands(&view, |rows, inv_depth, codes| {
                let band = rows.start * view.width..rows.end * view.width;
                depth_and_instances(
                    &self.looks,
                    params.max_depth_m,
                    &inv_depth[band.clone()],
                    &codes[band],
                    &mut depth,
                    &mut semantic,
                );
            });
        let looks = Arc::clone(&self.looks);
        let rgb = LazyRgbImage::deferred(w, h, move || {
            let mut rgb = vec![[0u8; 3]; n];
            let mut shader = Shader::new(&looks, &view, &params);
            shader.rows(0..h as usize, &mut inv_depth, &mut codes, &mut rgb);
            image(w, h, rgb)
        });
        LazyViewRender { rgb, depth: image(w, h, depth), semantic: image(w, h, semantic) }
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
        self.per_view(pose, mount, intrinsics, |c| self.render(c))
    }

    /// [`Renderer::render_panorama`] with colour deferred as in [`Renderer::render_lazy`].
    pub fn render_panorama_lazy(
        &self,
        pose: &AgentPose,
        mount: &CameraMount,
        intrinsics: CameraIntrinsics,
    ) -> [LazyViewRender; 6] {
        self.per_view(pose, mount, intrinsics, |c| self.render_lazy(c))
    }

    /// `render` applied to the six cameras on [`RenderSettings::threads`] threads.
    fn per_view<R: Send>(
        &self,
        pose: &AgentPose,
        mount: &CameraMount,
        intrinsics: CameraIntrinsics,
        render: impl Fn(&Camera) -> R + Sync,
    ) -> [R; 6] {
        let cameras = ViewLabel::ALL.map(|v| Camera::for_view(intrinsics, pose, mount, v));
        let threads = match self.settings.threads {
            0 => std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
            t => t,
        }
        .min(cameras.len());
        if threads <= 1 {
            return cameras.each_ref().map(&render);
        }
        // Views are handed out in order from a shared counter; each is rendered by one thread.
        let next = AtomicUsize::new(0);
        let mut done: Vec<(usize, R)> = std::thread::scope(|scope| {
            let workers: Vec<_> = (0..threads)
                .map(|_| {
                    scope.spawn(|| {
                        let mut out = Vec::new();
                        loop {
                            let i = next.fetch_add(1, Ordering::Relaxed);
                            let Some(camera) = cameras.get(i) else { break };
                            out.push((i, render(camera)));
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
        std::array::from_fn(|i| views.next().unwrap_or_else(|| render(&cameras[i])))
    }
}

/// An image of a size the intrinsics already validated.
pub(crate) fn image<T>(width: u32, height: u32, data: Vec<T>) -> ImageBuf<T> {
    ImageBuf::from_vec(width, height, data)
        .expect("camera intrinsics guarantee a valid image size and the buffer matches it")
}
