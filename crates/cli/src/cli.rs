//! Command-line types (clap). They are turned into validated settings in `commands` before any
//! work starts.

use std::path::PathBuf;

use clap::{Args, CommandFactory as _, FromArgMatches as _, Parser, Subcommand, ValueEnum};

pub(crate) use crate::eval::choices::{
    NoiseChoice, ReasonerChoice, ReplayMissingChoice, StructuredOutputChoice, TaggerChoice,
};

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

impl Cli {
    /// The command line with the help of the evaluation's options taken from their table
    /// (`crate::eval::OPTIONS`: help and default written once, shared with the Python wheel).
    pub(crate) fn command_with_option_help() -> clap::Command {
        Self::command()
            .mut_subcommand("eval", |eval| {
                with_option_help(eval, &[])
                    .mut_subcommand("ablations", |a| with_option_help(a, &[]))
                    .mut_subcommand("sweep", |a| with_option_help(a, &[]))
            })
            // The backend options; `serve --seed` is its own (no run seed).
            .mut_subcommand("serve", |serve| with_option_help(serve, &["seed"]))
    }

    /// Parses the process's arguments (see [`Cli::command_with_option_help`]); exits with
    /// clap's message on an error, as `Parser::parse` does.
    pub(crate) fn parse_with_option_help() -> Self {
        let matches = Self::command_with_option_help().get_matches();
        Self::from_arg_matches(&matches).unwrap_or_else(|e| e.exit())
    }
}

/// `command` with the table's help on each of its arguments that is an evaluation option, but
/// the ids in `except`.
fn with_option_help(mut command: clap::Command, except: &[&str]) -> clap::Command {
    for spec in crate::eval::OPTIONS {
        let id = spec.key.replace('-', "_");
        if !except.contains(&id.as_str())
            && command.get_arguments().any(|a| a.get_id() == id.as_str())
        {
            command = command.mut_arg(id, |a| a.help(spec.help_with_default()));
        }
    }
    command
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
    /// Evaluate the agent on an episode set: per-episode results, a summary, maps.
    Eval(Box<EvalArgs>),
    /// Serve the agent over HTTP: a robot or another simulator sends its six RGB-D views and
    /// pose each step and gets the next action (API: `rememnav serve --print-openapi`).
    Serve(Box<ServeArgs>),
}

/// `rememnav serve`.
#[derive(Debug, Args)]
#[allow(clippy::doc_markdown, reason = "clap prints these doc comments as the --help text")]
pub(crate) struct ServeArgs {
    /// Address to listen on; port 0 picks a free port. The bound address is printed on stdout
    /// as `listening on http://ADDR`. Anything but loopback exposes the agent (use --token-env).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8765")]
    pub addr: std::net::SocketAddr,
    /// Environment variable holding a bearer token that every request must send
    /// (`Authorization: Bearer …`); without this flag there is no authentication.
    #[arg(long, value_name = "VAR")]
    pub token_env: Option<String>,
    /// TOML file with the backend keys of `rememnav eval --config` (reasoner, vlm-url,
    /// [openai], [ram], …, seed); flags override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub backends: BackendArgs,
    /// Seed of the oracle backends (each episode gives its own `episode_seed`) [default: 0].
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Largest request body, in MiB.
    #[arg(long, value_name = "MIB", default_value_t = 64)]
    pub max_body_mib: usize,
    /// Most memory all request bodies being read or waiting for their step may take together,
    /// in MiB (at least --max-body-mib, at most 1048576); a body that does not fit gets 429.
    #[arg(long, value_name = "MIB", default_value_t = 2048)]
    pub body_budget_mib: usize,
    /// Free buffers kept for the next steps, in MiB (0: none). Each step's body and images
    /// (10–20 MB for six 640×480 views) go back to a pool when the step is answered; reusing
    /// them spares the kernel faulting in and zeroing fresh memory every step. Up to this much
    /// stays allocated after a burst of concurrent steps.
    #[arg(long, value_name = "MIB", default_value_t = 1024)]
    pub buffer_pool_mib: usize,
    /// Largest image width or height accepted, in pixels.
    #[arg(long, value_name = "PX", default_value_t = 4096)]
    pub max_image_side: u32,
    /// Most episodes alive at once (a create beyond it gets 429).
    #[arg(long, value_name = "N", default_value_t = 256)]
    pub max_episodes: usize,
    /// An episode with no request for this many seconds is dropped (its recording finished).
    #[arg(long, value_name = "S", default_value_t = 600)]
    pub idle_timeout_s: u64,
    /// Most connections open at once (1 to 65536); one more is answered 503 and closed. Keep it
    /// below the process's file-descriptor limit (`ulimit -n`), which recordings and the model
    /// clients share.
    #[arg(long, value_name = "N", default_value_t = 512)]
    pub max_connections: usize,
    /// A request's headers must arrive within this many seconds of its first byte (1 to 3600),
    /// or the connection is dropped.
    #[arg(long, value_name = "S", default_value_t = 10)]
    pub header_timeout_s: u64,
    /// A request's whole body must arrive within this many seconds (1 to 3600), or it is
    /// refused with 408 and the connection closed.
    #[arg(long, value_name = "S", default_value_t = 60)]
    pub body_timeout_s: u64,
    /// A keep-alive connection with no request for this many seconds is closed (1 to 3600).
    #[arg(long, value_name = "S", default_value_t = 60)]
    pub connection_idle_timeout_s: u64,
    /// On SIGTERM or Ctrl-C, requests in progress may finish for this many seconds (1 to 3600);
    /// then the process exits whatever is left.
    #[arg(long, value_name = "S", default_value_t = 30)]
    pub shutdown_timeout_s: u64,
    /// Most memory one step's images may take while decoded, in MiB (1 to 65536): the decoded
    /// images and the decoders' scratch space, reckoned from the camera and the image headers
    /// before any pixel is decoded. A camera over it is refused when the episode is created.
    #[arg(long, value_name = "MIB", default_value_t = 512)]
    pub max_step_decode_mib: usize,
    /// Most decoding memory all steps in flight may hold together, in MiB (at least
    /// --max-step-decode-mib, at most 1048576); a step that does not fit gets 429.
    #[arg(long, value_name = "MIB", default_value_t = 2048)]
    pub decode_budget_mib: usize,
    /// Directory for the MCAP recordings of episodes created with `"record": true`
    /// (`<episode_id>.mcap`); without it such a create is refused.
    #[arg(long, value_name = "DIR")]
    pub record_dir: Option<PathBuf>,
    #[command(flatten)]
    pub live: LiveArgs,
    /// Print the OpenAPI document of the service on stdout and exit.
    #[arg(long)]
    pub print_openapi: bool,
}

/// The reasoner and tagger backends and their servers (shared by `eval` and `serve`).
#[derive(Debug, Clone, Args)]
#[allow(clippy::doc_markdown, reason = "clap prints these doc comments as the --help text")]
pub(crate) struct BackendArgs {
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_enum)]
    pub reasoner: Option<ReasonerChoice>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_enum)]
    pub tagger: Option<TaggerChoice>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "URL")]
    pub vlm_url: Option<String>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "NAME")]
    pub vlm_model: Option<String>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "VAR")]
    pub api_key_env: Option<String>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_enum, value_name = "MODE")]
    pub structured_output: Option<StructuredOutputChoice>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "T")]
    pub temperature: Option<f64>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "URL")]
    pub ram_url: Option<String>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_enum)]
    pub oracle_noise: Option<NoiseChoice>,
}

/// `rememnav eval`. Options left out take the value of `--config`, else the default shown.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub(crate) struct EvalArgs {
    #[command(subcommand)]
    pub action: Option<EvalAction>,
    // The run's options; `eval ablations` takes the same ones. Read through `Deref`
    // (`args.limit`). A plain comment: clap would print a doc comment here as help text.
    #[command(flatten)]
    pub run: EvalRunArgs,
}

impl std::ops::Deref for EvalArgs {
    type Target = EvalRunArgs;

    fn deref(&self) -> &EvalRunArgs {
        &self.run
    }
}

/// The options of one evaluation run (`rememnav eval` and each run of `eval ablations`).
#[derive(Debug, Clone, Args)]
#[allow(clippy::struct_excessive_bools, reason = "clap flags: each bool is one switch")]
#[allow(clippy::doc_markdown, reason = "clap prints these doc comments as the --help text")]
pub(crate) struct EvalRunArgs {
    /// TOML file with the same keys as these flags (`max-steps = 20`); flags override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "FILE|builtin")]
    pub episodes: Option<String>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "DIR")]
    pub scene_dir: Option<PathBuf>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "N")]
    pub limit: Option<usize>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_delimiter = ',', value_name = "A,B")]
    pub categories: Option<Vec<String>>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_delimiter = ',', value_name = "A,B")]
    pub scenes: Option<Vec<String>>,
    #[command(flatten)]
    pub backends: BackendArgs,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long)]
    pub no_grounding: bool,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long)]
    pub no_memory: bool,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long)]
    pub no_verification: bool,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "K")]
    pub memory_capacity: Option<usize>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "DEG")]
    pub tau_theta_deg: Option<f64>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "N")]
    pub max_steps: Option<u32>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "M")]
    pub success_distance: Option<f64>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "X|FIELD=V,…", allow_hyphen_values = true)]
    pub actuation_noise: Option<String>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "X|FIELD=V,…", allow_hyphen_values = true)]
    pub odometry_drift: Option<String>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "X|FIELD=V,…", allow_hyphen_values = true)]
    pub depth_noise: Option<String>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "S")]
    pub noise_seed: Option<u64>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "N")]
    pub concurrency: Option<usize>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, conflicts_with = "record")]
    pub no_record: bool,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long)]
    pub record: bool,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long)]
    pub record_depth: bool,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, conflicts_with = "maps")]
    pub no_maps: bool,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long)]
    pub maps: bool,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "WxH")]
    pub resolution: Option<String>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<String>,
    /// With `--shard auto` in a Kubernetes Indexed Job: the number of shards (the Job's
    /// `completions`), which the pod's environment does not give; else REMEMNAV_SHARD_COUNT.
    #[arg(long, value_name = "N")]
    pub shard_count: Option<usize>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "N")]
    pub max_requests: Option<u64>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "X")]
    pub max_usd: Option<f64>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "FILE")]
    pub prices: Option<PathBuf>,
    /// Print the expected requests, tokens and cost of this run, from the per-step averages of
    /// the run directory given with --estimate-from (a short pilot or an earlier run), and exit.
    #[arg(long, requires = "estimate_from")]
    pub estimate: bool,
    /// The run directory whose measured averages --estimate uses.
    #[arg(long, value_name = "DIR", requires = "estimate")]
    pub estimate_from: Option<PathBuf>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long)]
    pub record_answers: bool,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_name = "DIR")]
    pub replay: Option<PathBuf>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long, value_enum, value_name = "MODE", requires = "replay")]
    pub replay_missing: Option<ReplayMissingChoice>,
    // Help: `OPTIONS` in eval/options.rs.
    #[arg(long)]
    pub fsync: bool,
    /// Print only the summary JSON on stdout (no table).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub live: LiveArgs,
}

/// The live view's flags (`rememnav eval`, its `sweep` and `ablations`, and `rememnav serve`).
#[derive(Debug, Clone, Args)]
pub(crate) struct LiveArgs {
    /// Stream the episodes to Foxglove as they run (Open connection → `ws://ADDR`), one episode at
    /// a time: the first to start while none is streamed. ADDR defaults to 127.0.0.1:8766;
    /// anything but loopback exposes the episodes to the network.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8766")]
    pub live: Option<std::net::SocketAddr>,
    /// With `--live`: the most steps a second whose images (views, depth, panorama, arrows) are
    /// streamed; transforms, the 3D scene, the decision and the log go out every step. 0 streams
    /// every step's images.
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = rememnav_agent::recording::LiveOptions::DEFAULT_IMAGE_RATE_HZ
    )]
    pub live_image_rate: f64,
}

/// `rememnav eval …` subcommands.
#[derive(Debug, Subcommand)]
pub(crate) enum EvalAction {
    /// Combine the run directories of the shards of one run (`--shard I/N`) into one run
    /// directory whose `episodes.jsonl` and `summary.json` equal the unsharded run's.
    Merge(EvalMergeArgs),
    /// Paired comparison of two runs of one protocol on one episode set: differences B − A in
    /// SR, SPL and SoftSPL with 95% bootstrap intervals and McNemar's exact test for SR,
    /// overall and per category. Refuses runs of different protocols or episode sets.
    Compare(EvalCompareArgs),
    /// The module ablations (the paper's Table 4): the full agent and each module switched off,
    /// each run (resumably) into its own directory under --out, then their SR, SPL and SoftSPL
    /// with intervals and paired differences against the full agent, printed and written to
    /// `ablations.json`. Takes the options of `rememnav eval` but the module switches.
    Ablations(Box<EvalAblationsArgs>),
    /// A parameter sweep: every cell of the grid of the --param values runs (resumably) into
    /// its own run directory under --out, then `sweep.json` and `sweep.csv` (one row per cell:
    /// its values, SR/SPL/SoftSPL with 95% intervals, episodes, errors) and the plots
    /// `sweep.png` and `sweep.svg` are written there. Takes the options of `rememnav eval` as
    /// the base of every cell. Rerunning continues where it stopped.
    Sweep(Box<EvalSweepArgs>),
}

/// `rememnav eval sweep`: `--out DIR` is the directory holding the cells' run directories and
/// the report; `--json` prints `sweep.json` instead of the table.
#[derive(Debug, Args)]
#[allow(clippy::doc_markdown, reason = "clap prints these doc comments as the --help text")]
pub(crate) struct EvalSweepArgs {
    /// A swept parameter and its values, `NAME=V1,V2,…` (repeat for a grid; the first is the
    /// plots' x axis, the others make one line per value). NAME: memory_capacity,
    /// tau_theta_deg, max_steps, success_distance, width, height, seed, noise_seed,
    /// actuation_noise, odometry_drift, depth_noise, or a dotted numeric or boolean field of the
    /// [agent] or [noise] table (agent.sampling.ray_count, noise.odometry.yaw_bias_rad_per_m).
    #[arg(long = "param", value_name = "NAME=V1,V2,…", required = true)]
    pub params: Vec<String>,
    // A plain comment: clap would print a doc comment here as help text.
    #[command(flatten)]
    pub run: EvalRunArgs,
}

/// `rememnav eval compare`.
#[derive(Debug, Args)]
pub(crate) struct EvalCompareArgs {
    /// Run directory A (the baseline).
    #[arg(value_name = "RUN_A")]
    pub a: PathBuf,
    /// Run directory B (differences are B − A).
    #[arg(value_name = "RUN_B")]
    pub b: PathBuf,
    /// Print the comparison as JSON on stdout (no table).
    #[arg(long)]
    pub json: bool,
}

/// `rememnav eval ablations`: `--out DIR` is the directory holding the variants' run
/// directories; `--json` prints `ablations.json` instead of the table.
#[derive(Debug, Args)]
pub(crate) struct EvalAblationsArgs {
    // A plain comment: clap would print a doc comment here as help text.
    #[command(flatten)]
    pub run: EvalRunArgs,
}

/// `rememnav eval merge`.
#[derive(Debug, Args)]
pub(crate) struct EvalMergeArgs {
    /// The shards' run directories.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// The merged run directory (must not exist yet, or be empty).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print only the summary JSON on stdout (no table).
    #[arg(long)]
    pub json: bool,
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
    /// One decision step with the oracle backends, rendering excluded, per module.
    Decision(BenchDecisionArgs),
    /// A whole `rememnav eval` on the built-in episodes: wall time and peak memory.
    Eval(BenchEvalArgs),
}

#[derive(Debug, Args)]
pub(crate) struct BenchDecisionArgs {
    /// Episodes of built-in house 1 whose observations are replayed.
    #[arg(long, default_value_t = 4)]
    pub episodes: usize,
    /// Observations kept per episode (each is about 20 MB at 640×480).
    #[arg(long, default_value_t = 8)]
    pub steps_per_episode: usize,
    /// Replays of the whole set.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
}

#[derive(Debug, Args)]
pub(crate) struct BenchEvalArgs {
    /// Built-in episodes to run.
    #[arg(long, default_value_t = 1000)]
    pub limit: usize,
    /// Record MCAP files (and report their size per episode).
    #[arg(long)]
    pub record: bool,
    /// Episodes in flight (default: what `rememnav eval` picks).
    #[arg(long)]
    pub concurrency: Option<usize>,
    /// Run with the live view on (`rememnav eval --live 127.0.0.1:0`), no client connected.
    #[arg(long)]
    pub live: bool,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every option of `eval`, `eval ablations` and `serve` has help, and an option of the
    /// table gets exactly the table's (with its default), in each.
    #[test]
    fn every_flag_has_help_and_the_table_options_have_the_tables() {
        let cli = Cli::command_with_option_help();
        let eval = cli.find_subcommand("eval").unwrap();
        let ablations = eval.find_subcommand("ablations").unwrap();
        let sweep = eval.find_subcommand("sweep").unwrap();
        let serve = cli.find_subcommand("serve").unwrap();
        for command in [eval, ablations, sweep, serve] {
            for arg in command.get_arguments() {
                let id = arg.get_id().as_str();
                if id == "help" || id == "version" {
                    continue;
                }
                let help = arg.get_help().map(ToString::to_string).unwrap_or_default();
                assert!(!help.is_empty(), "{} --{id} has no help", command.get_name());
                let spec = crate::eval::OPTIONS.iter().find(|o| o.key.replace('-', "_") == id);
                // Every run option is in the table; the command line's own (the config file,
                // estimates, output format, logging) are not options of an evaluation.
                // `--shard-count` is the command line's reading of `--shard auto`; the
                // evaluation gets the shard it resolves.
                let own = [
                    "config",
                    "estimate",
                    "estimate_from",
                    "json",
                    "quiet",
                    "verbose",
                    "shard_count",
                    "params",
                    "live",
                    "live_image_rate",
                ];
                if command.get_name() != "serve" && !own.contains(&id) {
                    assert!(spec.is_some(), "--{id} is not in eval::OPTIONS");
                }
                if let Some(spec) =
                    spec.filter(|_| !(command.get_name() == "serve" && id == "seed"))
                {
                    assert_eq!(help, spec.help_with_default(), "--{id}");
                }
            }
        }
        let max_steps = eval.get_arguments().find(|a| a.get_id() == "max_steps").unwrap();
        let help = max_steps.get_help().unwrap().to_string();
        assert!(help.ends_with("[default: 40]"), "{help}");
    }
}
