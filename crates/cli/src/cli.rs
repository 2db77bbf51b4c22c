//! Command-line types (clap). They are turned into validated settings in `commands` before any
//! work starts.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// rememnav: ReMemNav object navigation in deterministic voxel houses.
#[derive(Debug, Parser)]
#[command(name = "rememnav", version, about, long_about = None)]
pub(crate) struct Cli {
    /// Only print errors on stderr.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// More log output on stderr (-v debug, -vv trace).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Generate, inspect and export voxel houses.
    #[command(subcommand)]
    Scenes(ScenesCommand),
    /// Render RGB, depth and semantic images of a scene from a pose.
    Render(RenderArgs),
    /// Generate ObjectNav episodes.
    #[command(subcommand)]
    Episodes(EpisodesCommand),
    /// Draw a top-down map of a scene, optionally with an episode.
    Map(MapArgs),
    /// Measure hot paths and print their figures.
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Debug, Subcommand)]
pub(crate) enum EpisodesCommand {
    /// Generate seeded episodes for a set of scenes.
    Generate(EpisodesGenerateArgs),
}

#[derive(Debug, Args)]
pub(crate) struct EpisodesGenerateArgs {
    /// A directory of `.rvox` scenes, one scene file, or `builtin` (the 20 built-in houses).
    #[arg(long)]
    pub scenes: String,
    /// Episodes per scene.
    #[arg(long, default_value_t = 50)]
    pub per_scene: usize,
    /// Episode seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output episode file (`.json`, or `.json.gz` for gzip).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub(crate) struct MapArgs {
    /// Scene file, or `builtin:SEED` for a built-in house.
    #[arg(long)]
    pub scene: String,
    /// Episode file whose episode to draw (targets, view points, start).
    #[arg(long)]
    pub episode: Option<PathBuf>,
    /// Id of the episode to draw (`episode_id`).
    #[arg(long, requires = "episode")]
    pub id: Option<String>,
    /// Pixels per metre.
    #[arg(long, default_value_t = 40.0)]
    pub scale: f64,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Subcommand)]
pub(crate) enum ScenesCommand {
    /// Generate a procedural house and save it as a scene file (`.rvox`).
    Generate(GenerateArgs),
    /// Print a scene's rooms and objects.
    Info(InfoArgs),
    /// Export a scene as a coloured triangle mesh (binary PLY) for MeshLab, Blender or Open3D.
    ExportMesh(ExportMeshArgs),
    /// Export the navigability grid as `.npy` (uint8, rows = y) with a `.json` sidecar.
    ExportNavgrid(ExportNavgridArgs),
}

#[derive(Debug, Args)]
pub(crate) struct ExportNavgridArgs {
    /// Scene file.
    #[arg(long)]
    pub scene: PathBuf,
    /// Output `.npy` file; the sidecar is the same path with a `.json` extension.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub(crate) struct GenerateArgs {
    /// Generator seed; the same seed gives the same house, bit for bit.
    #[arg(long)]
    pub seed: u64,
    /// Number of rooms, 3 to 10 (default: chosen by the seed).
    #[arg(long)]
    pub rooms: Option<u32>,
    /// Voxel edge length in metres.
    #[arg(long, default_value_t = 0.05)]
    pub voxel_size: f64,
    /// Output scene file (conventionally `*.rvox`).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub(crate) struct InfoArgs {
    /// Scene file.
    #[arg(long)]
    pub scene: PathBuf,
}

#[derive(Debug, Args)]
pub(crate) struct ExportMeshArgs {
    /// Scene file.
    #[arg(long)]
    pub scene: PathBuf,
    /// Output PLY file.
    #[arg(long)]
    pub out: PathBuf,
}

/// Which views to render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum ViewChoice {
    #[value(name = "30")]
    Deg30,
    #[value(name = "90")]
    Deg90,
    #[value(name = "150")]
    Deg150,
    #[value(name = "210")]
    Deg210,
    #[value(name = "270")]
    Deg270,
    #[value(name = "330")]
    Deg330,
    /// All six views and the panorama.
    All,
}

#[derive(Debug, Args)]
pub(crate) struct CameraArgs {
    /// Image width in pixels.
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Horizontal field of view in degrees.
    #[arg(long, default_value_t = 79.0)]
    pub hfov_deg: f64,
    /// Camera height above the floor in metres.
    #[arg(long, default_value_t = 0.88)]
    pub camera_height: f64,
    /// Camera pitch in radians (negative looks down).
    #[arg(long, default_value_t = -0.25, allow_hyphen_values = true)]
    pub tilt: f64,
    /// Depth beyond which pixels count as "no hit" (depth 0), in metres.
    #[arg(long, default_value_t = 10.0)]
    pub max_depth: f32,
}

#[derive(Debug, Args)]
pub(crate) struct RenderArgs {
    /// Scene file.
    #[arg(long)]
    pub scene: PathBuf,
    /// Agent x position in the world frame (metres; Z up, floor at z = 0).
    #[arg(long, allow_hyphen_values = true)]
    pub x: f64,
    /// Agent y position in the world frame (metres).
    #[arg(long, allow_hyphen_values = true)]
    pub y: f64,
    /// Agent heading in radians, counter-clockwise from +X.
    #[arg(long, allow_hyphen_values = true)]
    pub yaw: f64,
    /// View α to render (degrees clockwise from the heading), or all six.
    #[arg(long, value_enum, default_value = "all")]
    pub view: ViewChoice,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Subcommand)]
pub(crate) enum BenchCommand {
    /// Panorama rendering throughput, with one and all threads, against parry ray casts.
    Render(BenchRenderArgs),
    /// Polar motion step, geodesic distance field and built-in episode generation times.
    Navigation(BenchNavigationArgs),
}

#[derive(Debug, Args)]
pub(crate) struct BenchNavigationArgs {
    /// Seed of the house used for the step and field timings.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Rooms of that house.
    #[arg(long, default_value_t = 10)]
    pub rooms: u32,
    /// Skip generating the built-in 1,000 episodes.
    #[arg(long)]
    pub skip_episodes: bool,
}

#[derive(Debug, Args)]
pub(crate) struct BenchRenderArgs {
    /// Scene file to use instead of a generated house.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Seed of the generated house.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Rooms of the generated house.
    #[arg(long, default_value_t = 8)]
    pub rooms: u32,
    /// Number of poses, spread over the free floor.
    #[arg(long, default_value_t = 20)]
    pub poses: usize,
}
