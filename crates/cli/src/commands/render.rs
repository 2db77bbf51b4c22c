//! `rememnav render`: images of one or all six views from a pose.

use std::sync::Arc;

use anyhow::{Context, bail};
use rememnav_geometry::{
    AgentPose, CameraIntrinsics, CameraMount, Point3, ViewLabel,
    draw::{PANORAMA_GAP_PX, tile_panorama},
};
use rememnav_sim::{RenderSettings, Renderer, Scene, ViewRender, load_scene};

use crate::cli::{CameraArgs, RenderArgs, ViewChoice};
use crate::output;

/// The agent's body, for the "pose inside geometry" warning (paper: radius 0.18 m, 0.88 m tall).
const AGENT_RADIUS_M: f64 = 0.18;
const AGENT_HEIGHT_M: f64 = 0.88;

/// Validated camera settings.
pub(crate) struct CameraSetup {
    pub intrinsics: CameraIntrinsics,
    pub mount: CameraMount,
    pub settings: RenderSettings,
}

impl CameraSetup {
    pub(crate) fn from_args(args: &CameraArgs) -> anyhow::Result<Self> {
        if !args.hfov_deg.is_finite() {
            bail!("--hfov-deg must be a finite number of degrees, got {:?}", args.hfov_deg);
        }
        let intrinsics = CameraIntrinsics::new(args.width, args.height, args.hfov_deg.to_radians())
            .context("invalid camera (--width, --height, --hfov-deg)")?;
        let mount = CameraMount::new(args.camera_height, args.tilt)
            .context("invalid camera mount (--camera-height, --tilt)")?;
        if !(args.max_depth.is_finite() && args.max_depth > 0.0) {
            bail!("--max-depth must be a positive number of metres, got {:?}", args.max_depth);
        }
        let settings = RenderSettings { max_depth_m: args.max_depth, ..RenderSettings::default() };
        Ok(Self { intrinsics, mount, settings })
    }
}

fn view_of(choice: ViewChoice) -> Option<ViewLabel> {
    Some(match choice {
        ViewChoice::Deg30 => ViewLabel::Deg30,
        ViewChoice::Deg90 => ViewLabel::Deg90,
        ViewChoice::Deg150 => ViewLabel::Deg150,
        ViewChoice::Deg210 => ViewLabel::Deg210,
        ViewChoice::Deg270 => ViewLabel::Deg270,
        ViewChoice::Deg330 => ViewLabel::Deg330,
        ViewChoice::All => return None,
    })
}

/// Says (on stderr) when the pose is outside the scene or its body overlaps geometry.
fn warn_about_pose(scene: &Scene, pose: &AgentPose) {
    let p = pose.position;
    if !scene.grid().bounds().contains_xy(&p) {
        tracing::warn!(
            "pose ({:.3}, {:.3}) is outside the scene's footprint; rendering anyway",
            p.x,
            p.y
        );
        return;
    }
    let grid = scene.grid();
    let [i, j, _] = grid.voxel_of(&p);
    let floor_k = grid.voxel_of(&Point3::new(p.x, p.y, -grid.voxel_size_m() / 2.0))[2];
    if !grid.is_occupied(i, j, floor_k) {
        tracing::warn!(
            "pose ({:.3}, {:.3}) has no floor under it (outside the house?); rendering anyway",
            p.x,
            p.y
        );
    }
    // Heights above one voxel, so that the floor itself does not count.
    let z_min = grid.voxel_size_m();
    if let Some(id) =
        scene.first_instance_in_cylinder(p.x, p.y, AGENT_RADIUS_M, z_min, AGENT_HEIGHT_M)
    {
        let what = scene.object(id).map_or("geometry", |o| o.category.as_str());
        tracing::warn!(
            "pose ({:.3}, {:.3}) is inside {what} (instance {}): the agent's body overlaps it; rendering anyway",
            p.x,
            p.y,
            id.0
        );
    }
}

fn write_view(dir: &std::path::Path, view: ViewLabel, r: &ViewRender) -> anyhow::Result<()> {
    let a = view.degrees();
    output::write(dir, &format!("rgb_{a}.png"), &output::rgb_png(&r.rgb)?)?;
    output::write(dir, &format!("depth_{a}.npy"), &output::depth_npy(&r.depth))?;
    output::write(dir, &format!("depth_{a}.png"), &output::depth_png(&r.depth)?)?;
    output::write(dir, &format!("semantic_{a}.npy"), &output::semantic_npy(&r.semantic))?;
    output::write(dir, &format!("semantic_{a}.png"), &output::semantic_png(&r.semantic)?)?;
    Ok(())
}

pub(crate) fn run(args: &RenderArgs) -> anyhow::Result<()> {
    for (name, v) in [("--x", args.x), ("--y", args.y), ("--yaw", args.yaw)] {
        if !v.is_finite() {
            bail!("{name} must be a finite number, got {v:?}");
        }
    }
    let camera = CameraSetup::from_args(&args.camera)?;
    let pose = AgentPose::new(Point3::new(args.x, args.y, 0.0), args.yaw)?;
    let scene = load_scene(&args.scene)?;
    warn_about_pose(&scene, &pose);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the output directory {}", args.out.display()))?;
    let renderer = Renderer::new(Arc::new(scene), camera.settings);
    let mut written = 0;
    match view_of(args.view) {
        Some(view) => {
            let r = renderer.render_view(&pose, &camera.mount, camera.intrinsics, view);
            write_view(&args.out, view, &r)?;
            written += 5;
        }
        None => {
            let views = renderer.render_panorama(&pose, &camera.mount, camera.intrinsics);
            for (view, r) in ViewLabel::ALL.into_iter().zip(&views) {
                write_view(&args.out, view, r)?;
                written += 5;
            }
            let panorama = tile_panorama(views.each_ref().map(|v| &v.rgb), PANORAMA_GAP_PX, true)?;
            output::write(&args.out, "panorama.png", &output::rgb_png(&panorama)?)?;
            written += 1;
        }
    }
    tracing::info!("wrote {written} files to {}", args.out.display());
    Ok(())
}
