//! [`EvalOptions`]: everything an evaluation can be asked for, typed, with the defaults of
//! `rememnav eval`. The command line (flags over the `--config` file), the Python wheel's
//! `evaluate` and any Rust caller fill one in; [`EvalOptions`] is then checked once, here, and
//! turned into the run's settings. The bounds of the agent's and the simulator's fields are
//! their configs' `validate()`; the run's own (concurrency, limit, budgets, shard) are checked
//! here; the option table ([`OPTIONS`]) gives each option's command-line flag, config-file key,
//! Python keyword and help, once.

use std::fmt;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use rememnav_agent::{AgentConfig, AgentError, OpenAiConfig, RamConfig};
use rememnav_geometry::CameraIntrinsics;
use rememnav_sim::{Category, NoiseConfig, SimConfig};

use super::choices::{NoiseChoice, ReasonerChoice, ReplayMissingChoice, TaggerChoice};
use super::noise::NoiseModel;
use super::settings::{
    BackendSettings, EpisodeSource, EvalSettings, HTTP_DEFAULT_CONCURRENCY, Subset,
};
use super::shard::Shard;

/// The most episodes in flight.
pub const MAX_CONCURRENCY: usize = 1024;

/// Where the episodes come from.
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum EpisodeChoice {
    /// The 1,000 built-in episodes (20 houses × 50).
    #[default]
    Builtin,
    /// An episode file (`.json` / `.json.gz`) and the directory of its `<scene_id>.rvox` scenes
    /// (`None`: the file's directory; `builtin-NN` ids are the built-in houses).
    File {
        /// The episode file.
        path: PathBuf,
        /// The scenes' directory.
        scene_dir: Option<PathBuf>,
    },
}

/// The reasoner and tagger and their clients' configurations.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackendOptions {
    /// The reasoner.
    pub reasoner: ReasonerChoice,
    /// The tagger; `None`: the oracle's with the oracle reasoner, RAM with a VLM.
    pub tagger: Option<TaggerChoice>,
    /// The VLM client (with [`ReasonerChoice::OpenAi`]).
    pub openai: OpenAiConfig,
    /// The RAM client (with [`TaggerChoice::Ram`]).
    pub ram: RamConfig,
    /// The oracles' noise model.
    pub oracle_noise: NoiseChoice,
}

impl Default for BackendOptions {
    fn default() -> Self {
        Self {
            reasoner: ReasonerChoice::Oracle,
            tagger: None,
            openai: OpenAiConfig::default(),
            ram: RamConfig::default(),
            oracle_noise: NoiseChoice::Default,
        }
    }
}

/// Answers replayed from a recorded run directory.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayOptions {
    /// A run directory recorded with `record_answers`.
    pub dir: PathBuf,
    /// What a query missing from the recording does.
    pub missing: ReplayMissingChoice,
}

/// An evaluation's options. [`Default`] is `rememnav eval` with no flags. They serialize (as
/// JSON, say) to be sent to the workers of a distributed run; secrets are not among them (an
/// API key is read from the environment variable its client configuration names).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalOptions {
    /// The episodes.
    pub episodes: EpisodeChoice,
    /// Only the first this-many episodes (after the category and scene filters).
    pub limit: Option<usize>,
    /// Only these target categories (empty: all).
    pub categories: Vec<String>,
    /// Only these scene ids (empty: all).
    pub scenes: Vec<String>,
    /// Only this shard of the selection.
    pub shard: Option<Shard>,
    /// The agent. Its `max_steps` is the run's one step limit (the simulator's too).
    pub agent: AgentConfig,
    /// Success distance (metres, geodesic).
    pub success_distance_m: f64,
    /// Image width of each view (pixels).
    pub width: u32,
    /// Image height of each view (pixels).
    pub height: u32,
    /// The simulator's noise models (off by default). In a run its streams are seeded with
    /// `noise.seed` mixed with the run seed.
    #[serde(default)]
    pub noise: NoiseConfig,
    /// The backends.
    pub backends: BackendOptions,
    /// The run seed.
    pub seed: u64,
    /// Episodes in flight (`None`: the cores with the oracle, 32 with a VLM, at most its
    /// client's concurrency limit).
    pub concurrency: Option<usize>,
    /// The most model-server requests this invocation sends.
    pub max_requests: Option<u64>,
    /// The most estimated cost (US dollars) this invocation spends.
    pub max_usd: Option<f64>,
    /// A price table file instead of the built-in one.
    pub prices: Option<PathBuf>,
    /// Log every exchange to `answers.jsonl`.
    pub record_answers: bool,
    /// Answer from a recording instead of the backends.
    pub replay: Option<ReplayOptions>,
    /// The run directory (`None`: `runs/eval-<UTC time>`); an existing one is resumed.
    pub out: Option<PathBuf>,
    /// MCAP recordings (`None`: for runs of up to 100 episodes).
    pub record: Option<bool>,
    /// Recordings also hold each view's depth and the final view's navigability mask.
    #[serde(default)]
    pub record_depth: bool,
    /// Maps (`None`: for runs of up to 100 episodes).
    pub maps: Option<bool>,
    /// Sync every result line and run file to disk.
    pub fsync: bool,
}

impl Default for EvalOptions {
    fn default() -> Self {
        let sim = SimConfig::default();
        Self {
            episodes: EpisodeChoice::Builtin,
            limit: None,
            categories: Vec::new(),
            scenes: Vec::new(),
            shard: None,
            agent: AgentConfig::default(),
            success_distance_m: sim.success_distance_m,
            width: sim.intrinsics.width(),
            height: sim.intrinsics.height(),
            noise: NoiseConfig::default(),
            backends: BackendOptions::default(),
            seed: 0,
            concurrency: None,
            max_requests: None,
            max_usd: None,
            prices: None,
            record_answers: false,
            replay: None,
            out: None,
            record: None,
            record_depth: false,
            maps: None,
            fsync: false,
        }
    }
}

/// An option with a value out of its bounds: names the option (its [`OPTIONS`] key, e.g.
/// `max-steps`, or the dotted field of a config table, e.g. `agent.sampling.ray_count`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OptionError {
    /// The option's key (`max-steps`) or dotted field (`agent.sampling.ray_count`).
    pub option: String,
    /// What it must be.
    pub expected: String,
    /// What it was.
    pub value: String,
}

impl fmt::Display for OptionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match OptionSpec::find(&self.option) {
            Some(spec) => write!(
                f,
                "--{} (Python `{}`) expects {}, got {}",
                spec.key, spec.python, self.expected, self.value
            ),
            None => write!(f, "`{}` expects {}, got {}", self.option, self.expected, self.value),
        }
    }
}

impl std::error::Error for OptionError {}

fn bad(option: &str, expected: impl Into<String>, value: impl fmt::Display) -> anyhow::Error {
    OptionError { option: option.to_owned(), expected: expected.into(), value: value.to_string() }
        .into()
}

/// One option: its config-file key, which is also its flag without the `--`, its Python
/// keyword, its help (the `--help` text and the Python docstring) and its default as shown.
#[derive(Debug, Clone, Copy)]
pub struct OptionSpec {
    /// The `--config` key and the flag (`max-steps`, `--max-steps`).
    pub key: &'static str,
    /// The keyword of the Python `evaluate`.
    pub python: &'static str,
    /// The config fields it sets, as their errors name them (`agent.max_steps`).
    pub fields: &'static [&'static str],
    /// What it does.
    pub help: &'static str,
    /// Its default, shown (`None`: none, or explained by the help).
    pub default: fn(&EvalOptions) -> Option<String>,
}

impl OptionSpec {
    /// The option with key `key`, or that sets the config field `key` (`agent.max_steps`).
    pub fn find(key: &str) -> Option<&'static OptionSpec> {
        OPTIONS.iter().find(|o| o.key == key || o.fields.contains(&key))
    }

    /// The help with the default appended, as `--help` prints it.
    pub fn help_with_default(&self) -> String {
        match (self.default)(&EvalOptions::default()) {
            Some(d) => format!("{} [default: {d}]", self.help),
            None => self.help.to_owned(),
        }
    }
}

fn none(_: &EvalOptions) -> Option<String> {
    None
}

/// A noise model's default: off, or its fields.
fn noise_default(o: &EvalOptions, model: NoiseModel) -> String {
    if model.is_active(&o.noise) { model.describe(&o.noise) } else { "off".to_owned() }
}

/// When recordings and maps are on by default.
fn auto_output() -> String {
    format!("on for runs of up to {} episodes", super::settings::AUTO_OUTPUT_MAX_EPISODES)
}

/// A unit enum's name as the config file and the flags spell it (its serde name).
fn json_name(value: &impl serde::Serialize) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        other => format!("{other:?}"),
    }
}

/// Every option of an evaluation run, in `rememnav eval --help` order. Defaults are read from
/// [`EvalOptions::default`] and the configs' own defaults, never written here.
pub const OPTIONS: &[OptionSpec] = &[
    OptionSpec {
        key: "episodes",
        python: "episodes",
        fields: &[],
        help: "Episode file (`.json` / `.json.gz`) or `builtin` (20 built-in houses × 50 \
               episodes)",
        default: |_| Some("builtin".into()),
    },
    OptionSpec {
        key: "scene-dir",
        python: "scene_dir",
        fields: &[],
        help: "Directory holding the `<scene_id>.rvox` scenes of an episode file (`builtin-NN` \
               ids are the built-in houses)",
        default: |_| Some("the episode file's directory".into()),
    },
    OptionSpec {
        key: "limit",
        python: "limit",
        fields: &[],
        help: "Only the first N episodes (after the category and scene filters)",
        default: none,
    },
    OptionSpec {
        key: "categories",
        python: "categories",
        fields: &[],
        help: "Only these target categories (comma-separated, e.g. `chair,bed`)",
        default: none,
    },
    OptionSpec {
        key: "scenes",
        python: "scenes",
        fields: &[],
        help: "Only these scene ids (comma-separated, e.g. `builtin-01,builtin-02`)",
        default: none,
    },
    OptionSpec {
        key: "reasoner",
        python: "reasoner",
        fields: &[],
        help: "Reasoner backend",
        default: |o| Some(json_name(&o.backends.reasoner)),
    },
    OptionSpec {
        key: "tagger",
        python: "tagger",
        fields: &[],
        help: "Tagger backend; `none` switches semantic grounding off",
        default: |_| Some("oracle; ram with `--reasoner openai`".into()),
    },
    OptionSpec {
        key: "vlm-url",
        python: "vlm_url",
        fields: &[],
        help: "Base URL of the OpenAI-compatible server, up to `/v1` (`--reasoner openai`)",
        default: |o| Some(o.backends.openai.base_url.clone()),
    },
    OptionSpec {
        key: "vlm-model",
        python: "vlm_model",
        fields: &[],
        help: "Model name sent to the server (`--reasoner openai`)",
        default: |o| Some(o.backends.openai.model.clone()),
    },
    OptionSpec {
        key: "api-key-env",
        python: "api_key_env",
        fields: &[],
        help: "Environment variable holding the server's API key; an unset or empty variable \
               sends no key (local servers)",
        default: |o| Some(o.backends.openai.api_key_env.clone()),
    },
    OptionSpec {
        key: "structured-output",
        python: "reasoner=OpenAiReasoner(structured_output=…)",
        fields: &[],
        help: "How the answer format is enforced (`--reasoner openai`)",
        default: |o| Some(json_name(&o.backends.openai.structured_output)),
    },
    OptionSpec {
        key: "temperature",
        python: "reasoner=OpenAiReasoner(temperature=…)",
        fields: &[],
        help: "Sampling temperature sent to the VLM (`--reasoner openai`)",
        default: |o| Some(o.backends.openai.temperature.to_string()),
    },
    OptionSpec {
        key: "ram-url",
        python: "ram_url",
        fields: &[],
        help: "Base URL of the RAM tagging service (`--tagger ram`)",
        default: |o| Some(o.backends.ram.url.clone()),
    },
    OptionSpec {
        key: "oracle-noise",
        python: "oracle_noise",
        fields: &[],
        help: "Noise model of the oracle backends",
        default: |o| Some(json_name(&o.backends.oracle_noise)),
    },
    OptionSpec {
        key: "no-grounding",
        python: "config=AgentConfig(semantic_grounding=False)",
        fields: &[],
        help: "Ablation: no semantic grounding (no tag lines with the panorama)",
        default: none,
    },
    OptionSpec {
        key: "no-memory",
        python: "config=AgentConfig(memory_correction=False)",
        fields: &[],
        help: "Ablation: no memory trigger and correction",
        default: none,
    },
    OptionSpec {
        key: "no-verification",
        python: "config=AgentConfig(target_verification=False)",
        fields: &[],
        help: "Ablation: no target verification (a claim starts the approach)",
        default: none,
    },
    OptionSpec {
        key: "memory-capacity",
        python: "config.memory_capacity",
        fields: &["agent.memory_capacity"],
        help: "Memory capacity K",
        default: |o| Some(o.agent.memory_capacity.to_string()),
    },
    OptionSpec {
        key: "tau-theta-deg",
        python: "config.tau_theta_deg",
        fields: &["agent.tau_theta_rad"],
        help: "Trigger threshold τθ in degrees",
        default: |o| Some(format!("{}", o.agent.tau_theta_rad.to_degrees().round())),
    },
    OptionSpec {
        key: "max-steps",
        python: "config.max_steps",
        fields: &["agent.max_steps", "sim.max_steps"],
        help: "Decision steps per episode: the protocol's step limit, the agent's and the \
               simulator's",
        default: |o| Some(o.agent.max_steps.to_string()),
    },
    OptionSpec {
        key: "success-distance",
        python: "success_distance_m",
        fields: &["sim.success_distance_m"],
        help: "Success distance in metres (geodesic, to a view point of a target)",
        default: |o| Some(format!("{:?}", o.success_distance_m)),
    },
    OptionSpec {
        key: "resolution",
        python: "resolution",
        fields: &["sim.intrinsics.width", "sim.intrinsics.height"],
        help: "Image size of each view, `WIDTHxHEIGHT`",
        default: |o| Some(format!("{}x{}", o.width, o.height)),
    },
    OptionSpec {
        key: "actuation-noise",
        python: "actuation_noise",
        fields: &[
            "sim.noise.actuation.r_std_m",
            "sim.noise.actuation.theta_std_rad",
            "sim.noise.actuation.heading_slip_std_rad",
        ],
        help: "Actuation noise: each move is executed as (r, θ) drawn around the commanded one \
               (collisions apply to the executed move), then the heading slips. A level X \
               (standard deviations of X m in r, X rad in θ, X rad of slip) or \
               `r_std_m=…,theta_std_rad=…,heading_slip_std_rad=…`; over the config file's \
               `[noise.actuation]` table",
        default: |o| Some(noise_default(o, NoiseModel::Actuation)),
    },
    OptionSpec {
        key: "odometry-drift",
        python: "odometry_drift",
        fields: &[
            "sim.noise.odometry.xy_std_m_per_sqrt_m",
            "sim.noise.odometry.yaw_std_rad_per_sqrt_rad",
            "sim.noise.odometry.yaw_bias_rad_per_m",
        ],
        help: "Odometry drift: the pose the agent is given (and so its memory and trigger) \
               accumulates an error; metrics, geodesics and success use the true pose. A level \
               X (a random walk of X m per √m travelled and X rad per √rad turned) or \
               `xy_std_m_per_sqrt_m=…,yaw_std_rad_per_sqrt_rad=…,yaw_bias_rad_per_m=…`; over \
               the config file's `[noise.odometry]` table",
        default: |o| Some(noise_default(o, NoiseModel::Odometry)),
    },
    OptionSpec {
        key: "depth-noise",
        python: "depth_noise",
        fields: &["sim.noise.depth.std_m_at_1m", "sim.noise.depth.dropout_fraction"],
        help: "Depth noise, in the rendered depth only: Gaussian with a standard deviation of \
               X·z² m at depth z m, and a fraction of valid pixels dropped to 0. A level X or \
               `std_m_at_1m=…,dropout_fraction=…`; over the config file's `[noise.depth]` table",
        default: |o| Some(noise_default(o, NoiseModel::Depth)),
    },
    OptionSpec {
        key: "noise-seed",
        python: "noise_seed",
        fields: &[],
        help: "Seed of the noise models; with the run seed and each episode id it seeds each \
               episode's noise",
        default: |o| Some(o.noise.seed.to_string()),
    },
    OptionSpec {
        key: "concurrency",
        python: "concurrency",
        fields: &[],
        help: "Episodes in flight, one worker thread each",
        default: |_| {
            Some(format!(
                "available cores with the oracle; {HTTP_DEFAULT_CONCURRENCY} with `--reasoner \
                 openai`, at most the HTTP concurrency limit"
            ))
        },
    },
    OptionSpec {
        key: "seed",
        python: "seed",
        fields: &[],
        help: "Run seed: the oracle's seed and, with each episode id, each episode's seed",
        default: |o| Some(o.seed.to_string()),
    },
    OptionSpec {
        key: "shard",
        python: "shard",
        fields: &[],
        help: "Only shard I of N (1-based): the episodes at positions I−1, I−1+N, … of the \
               selection. `auto` (Python: \"auto\") takes I and N from a SLURM array job \
               (SLURM_ARRAY_TASK_ID and its range) or a Kubernetes Indexed Job \
               (JOB_COMPLETION_INDEX, with --shard-count or REMEMNAV_SHARD_COUNT); see \
               docs/distributed.md. `rememnav eval merge` combines the shards' run directories \
               into the unsharded result",
        default: none,
    },
    OptionSpec {
        key: "max-requests",
        python: "max_requests",
        fields: &[],
        help: "Send at most N model-server requests in this invocation (VLM and tagging, \
               retries and re-asks included): a hard cap checked before every request. Episodes \
               cut short by it are not scored (their lines say `\"stop_reason\": \"budget\"`) and \
               run again when the run resumes with the same --out",
        default: none,
    },
    OptionSpec {
        key: "max-usd",
        python: "max_usd",
        fields: &[],
        help: "Send no model request once this invocation's estimated cost reaches X US dollars \
               (needs a price for the model, see --prices); only requests already in flight can \
               add to it. Cut episodes are not scored and run again when the run resumes with \
               the same --out",
        default: none,
    },
    OptionSpec {
        key: "prices",
        python: "prices",
        fields: &[],
        help: "Price table (TOML: `date`, `[models.\"name\"] input = …, output = …` in USD per \
               million tokens) instead of the built-in one",
        default: |_| Some(format!("built-in, dated {}", super::prices::PriceTable::builtin().date)),
    },
    OptionSpec {
        key: "out",
        python: "out",
        fields: &[],
        help: "Run directory; an existing one is resumed",
        default: |_| Some("runs/eval-YYYYMMDDTHHMMSSZ".into()),
    },
    OptionSpec {
        key: "no-record",
        python: "record=False",
        fields: &[],
        help: "No MCAP recordings",
        default: |_| Some(auto_output()),
    },
    OptionSpec {
        key: "record",
        python: "record=True",
        fields: &[],
        help: "MCAP recordings whatever the run's size",
        default: |_| Some(auto_output()),
    },
    OptionSpec {
        key: "record-depth",
        python: "record_depth",
        fields: &[],
        help: "Recordings also hold each view's depth (`/views/<α>/depth`, 16-bit millimetres) \
               and the final view's navigability mask (`/action/navigability`): about twice \
               the bytes per step at 640×480",
        default: none,
    },
    OptionSpec {
        key: "no-maps",
        python: "maps=False",
        fields: &[],
        help: "No maps",
        default: |_| Some(auto_output()),
    },
    OptionSpec {
        key: "maps",
        python: "maps=True",
        fields: &[],
        help: "Maps whatever the run's size",
        default: |_| Some(auto_output()),
    },
    OptionSpec {
        key: "record-answers",
        python: "record_answers",
        fields: &[],
        help: "Store every reasoner and tagger exchange in `answers.jsonl` in the run directory \
               (for `--replay`)",
        default: none,
    },
    OptionSpec {
        key: "replay",
        python: "replay",
        fields: &[],
        help: "Answer every query from the `answers.jsonl` of a recorded run directory, with no \
               server. Give the recorded run's options; `--reasoner`/`--tagger` then name the \
               live backends for `--replay-missing live`",
        default: none,
    },
    OptionSpec {
        key: "replay-missing",
        python: "replay_missing",
        fields: &[],
        help: "What a query that is not in the recording does: `fail` (the episode ends with an \
               error naming what differs) or `live` (ask the live backend)",
        default: |_| Some(json_name(&ReplayMissingChoice::Fail)),
    },
    OptionSpec {
        key: "fsync",
        python: "fsync",
        fields: &[],
        help: "Sync every result line to disk as it is written (`fsync`), and the run directory \
               after each `summary.json`/`config.json` rename: results survive a power loss or \
               kernel crash, not only a crash of the process",
        default: |_| Some("each line is handed to the operating system in one write".into()),
    },
];

/// `text` (at most `max` bytes) as JSON of a `T`; an error names `what` and the field at fault.
pub(crate) fn bounded_json<T: serde::de::DeserializeOwned>(
    text: &str,
    what: &str,
    max: usize,
) -> anyhow::Result<T> {
    if text.len() > max {
        bail!("{what} JSON of {} bytes; at most {max}", text.len());
    }
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de)
        .map_err(|e| anyhow::anyhow!("{what}, at `{}`: {}", e.path(), e.inner()))
}

/// The largest options JSON read ([`EvalOptions::from_json`]).
pub const MAX_OPTIONS_JSON_BYTES: usize = 16 << 20;

impl EvalOptions {
    /// The options as JSON, as [`EvalOptions::from_json`] reads them (to send them to the
    /// workers of a distributed run).
    ///
    /// # Errors
    /// A number that JSON cannot hold (a non-finite float).
    pub fn to_json(&self) -> anyhow::Result<String> {
        Ok(serde_json::to_string(self)?)
    }

    /// Options from [`EvalOptions::to_json`]'s JSON, at most [`MAX_OPTIONS_JSON_BYTES`]; their
    /// values are checked when the evaluation is prepared, not here.
    ///
    /// # Errors
    /// A text too long, not JSON, or with an unknown or mistyped field (named by its path,
    /// `agent.max_steps`).
    pub fn from_json(text: &str) -> anyhow::Result<Self> {
        bounded_json(text, "evaluation options", MAX_OPTIONS_JSON_BYTES)
    }

    /// Checks every option and resolves what the run derives from them (the tagger, the
    /// simulator's settings, the concurrency, the prices).
    ///
    /// # Errors
    /// The first option out of bounds (an [`OptionError`] naming it), a file that does not
    /// exist, an option that contradicts another.
    pub(crate) fn settings(&self) -> anyhow::Result<EvalSettings> {
        let o = self;
        let backends = BackendSettings::from_options(&o.backends, o.seed)?;
        let (reasoner, tagger) = (backends.reasoner, backends.tagger);
        let source = source(&o.episodes)?;
        if o.limit == Some(0) {
            return Err(bad("limit", "at least 1 episode", 0));
        }
        let categories = categories(&o.categories)?;
        let mut scenes = Vec::new();
        for id in &o.scenes {
            let id = id.trim().to_owned();
            if !id.is_empty() && !scenes.contains(&id) {
                scenes.push(id);
            }
        }
        let mut agent = o.agent;
        agent.modules.semantic_grounding &= tagger != TaggerChoice::None;
        agent.validate().map_err(agent_error)?;

        let intrinsics =
            CameraIntrinsics::new(o.width, o.height, SimConfig::default().intrinsics.hfov_rad())
                .map_err(|e| {
                    bad("resolution", e.to_string(), format!("{}x{}", o.width, o.height))
                })?;
        // The run's one step limit is the agent's.
        let mut noise = o.noise;
        noise.seed = super::noise::stream_seed(o.noise.seed, o.seed);
        let mut sim = SimConfig {
            max_steps: agent.max_steps,
            success_distance_m: o.success_distance_m,
            intrinsics,
            noise,
            ..SimConfig::default()
        };
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let concurrency = o.concurrency.unwrap_or(match reasoner {
            ReasonerChoice::Oracle => cores,
            ReasonerChoice::OpenAi => {
                HTTP_DEFAULT_CONCURRENCY.min(backends.openai.http.max_concurrency)
            }
        });
        if concurrency == 0 || concurrency > MAX_CONCURRENCY {
            return Err(bad(
                "concurrency",
                format!("1 to {MAX_CONCURRENCY} episodes in flight"),
                concurrency,
            ));
        }
        // Episodes in flight each render their panoramas; together they use the cores once
        // (rendering threads do not change the images).
        sim.render.threads =
            (cores / concurrency).clamp(1, rememnav_sim::RenderSettings::MAX_THREADS);
        sim.validate().map_err(sim_error)?;
        if let Some(shard) = o.shard {
            Shard::parse(&format!("{}/{}", shard.index, shard.count))?;
        }
        let replay = match &o.replay {
            Some(r) => {
                if !r.dir.join(super::ANSWERS_FILE).is_file() {
                    bail!(
                        "--replay expects a run directory recorded with --record-answers; {} has no \
                         {}",
                        r.dir.display(),
                        super::ANSWERS_FILE
                    );
                }
                Some((r.dir.clone(), r.missing))
            }
            None => None,
        };
        let (prices, price) = prices(o, &backends)?;
        if o.max_requests == Some(0) {
            return Err(bad("max-requests", "at least 1 request", 0));
        }
        let durability = if o.fsync {
            super::results::Durability::Synced
        } else {
            super::results::Durability::Flushed
        };
        Ok(EvalSettings {
            source,
            subset: Subset { limit: o.limit, categories, scenes },
            shard: o.shard,
            max_requests: o.max_requests,
            max_usd: o.max_usd,
            prices,
            price,
            record_answers: o.record_answers,
            replay,
            backends,
            agent,
            sim,
            noise_seed: o.noise.seed,
            seed: o.seed,
            concurrency,
            out: o.out.clone(),
            record: o.record,
            record_depth: o.record_depth,
            maps: o.maps,
            durability,
        })
    }

    /// Checks every option, as [`crate::Evaluation::prepare`] does, without touching a run
    /// directory.
    ///
    /// # Errors
    /// As [`crate::Evaluation::prepare`]'s checks.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.settings().map(|_| ())
    }
}

/// Where the episodes come from, the file checked.
fn source(episodes: &EpisodeChoice) -> anyhow::Result<EpisodeSource> {
    Ok(match episodes {
        EpisodeChoice::Builtin => EpisodeSource::Builtin,
        EpisodeChoice::File { path, scene_dir } => {
            if !path.is_file() {
                bail!(
                    "--episodes (Python `episodes`) expects an episode file or `builtin`; found \
                     no file at {}",
                    path.display()
                );
            }
            let scene_dir = scene_dir.clone().unwrap_or_else(|| {
                path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf)
            });
            EpisodeSource::File { path: path.clone(), scene_dir }
        }
    })
}

/// The price table and the VLM's price in it, the cost budget checked against them.
fn prices(
    o: &EvalOptions,
    backends: &BackendSettings,
) -> anyhow::Result<(super::prices::PriceTable, Option<super::prices::Price>)> {
    let reasoner = backends.reasoner;
    let prices = match &o.prices {
        Some(path) => super::prices::PriceTable::load(path)?,
        None => super::prices::PriceTable::builtin(),
    };
    let price = match reasoner {
        ReasonerChoice::OpenAi => prices.price(&backends.openai.model),
        ReasonerChoice::Oracle => None,
    };
    if let Some(x) = o.max_usd {
        if !(x.is_finite() && x > 0.0) {
            return Err(bad("max-usd", "a positive amount of US dollars", x));
        }
        if reasoner == ReasonerChoice::OpenAi && price.is_none() {
            bail!(
                "--max-usd needs a price for the model {:?} (Python `max_usd`), which the price \
                 table (dated {}) does not have; add it to a --prices file (`prices`)",
                backends.openai.model,
                prices.date
            );
        }
    }
    Ok((prices, price))
}

/// The categories named, parsed and deduplicated (blank names skipped).
fn categories(names: &[String]) -> anyhow::Result<Vec<Category>> {
    let mut out = Vec::new();
    for name in names {
        let name = name.trim();
        if name.is_empty() {
            continue;
        }
        let category: Category = name.parse().map_err(|_| {
            let known: Vec<&str> =
                rememnav_sim::HM3D_GOAL_CATEGORIES.iter().map(|c| c.as_str()).collect();
            anyhow::anyhow!(
                "--categories (Python `categories`): unknown category {name:?} (goal categories: {})",
                known.join(", ")
            )
        })?;
        if !out.contains(&category) {
            out.push(category);
        }
    }
    Ok(out)
}

/// An agent configuration error as an [`OptionError`] on `agent.<field>`.
fn agent_error(e: AgentError) -> anyhow::Error {
    match e {
        AgentError::Config { field, expected, value } => {
            OptionError { option: format!("agent.{field}"), expected: expected.to_string(), value }
                .into()
        }
        other => anyhow::Error::new(other).context("invalid agent configuration"),
    }
}

/// A simulator configuration error as an [`OptionError`] on `sim.<field>` (shown as the option
/// that sets it, when one does).
fn sim_error(e: rememnav_sim::SimError) -> anyhow::Error {
    match e {
        rememnav_sim::SimError::Config { field, expected, value } => OptionError {
            option: format!("sim.{field}"),
            expected: format!("{expected} ({field})"),
            value,
        }
        .into(),
        other => anyhow::Error::new(other).context("invalid simulator configuration"),
    }
}

impl BackendSettings {
    /// The backends of `o`, the oracles seeded with `seed`, checked.
    pub(crate) fn from_options(o: &BackendOptions, seed: u64) -> anyhow::Result<Self> {
        let reasoner = o.reasoner;
        // A VLM run tags with RAM unless told otherwise: privileged oracle tags next to a real
        // model must be asked for.
        let tagger = o.tagger.unwrap_or(match reasoner {
            ReasonerChoice::Oracle => TaggerChoice::Oracle,
            ReasonerChoice::OpenAi => TaggerChoice::Ram,
        });
        if reasoner == ReasonerChoice::OpenAi {
            o.openai.validate().map_err(|e| super::settings::backend_error("openai", e))?;
        }
        if tagger == TaggerChoice::Ram {
            o.ram.validate().map_err(|e| super::settings::backend_error("ram", e))?;
        }
        let oracle = super::settings::oracle_config(o.oracle_noise, seed)
            .context("invalid oracle configuration")?;
        Ok(Self {
            reasoner,
            tagger,
            openai: o.openai.clone(),
            ram: o.ram.clone(),
            noise: o.oracle_noise,
            oracle,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_rememnav_eval_without_flags() {
        let s = EvalOptions::default().settings().unwrap();
        assert_eq!(s.source, EpisodeSource::Builtin);
        assert_eq!(s.agent, AgentConfig::default());
        assert_eq!(s.sim.max_steps, s.agent.max_steps);
        assert_eq!(s.backends.tagger, TaggerChoice::Oracle);
        assert_eq!(s.sim.intrinsics.width(), 640);
    }

    #[test]
    fn bounds_name_the_option_its_flag_and_its_python_keyword() {
        let err = |o: EvalOptions| o.validate().map_or_else(|e| format!("{e:#}"), |()| "ok".into());
        let e = err(EvalOptions { limit: Some(0), ..EvalOptions::default() });
        assert_eq!(e, "--limit (Python `limit`) expects at least 1 episode, got 0");
        let e = err(EvalOptions { concurrency: Some(1025), ..EvalOptions::default() });
        assert!(e.starts_with("--concurrency (Python `concurrency`)") && e.contains("1025"), "{e}");
        let agent = AgentConfig { max_steps: 0, ..AgentConfig::default() };
        let e = err(EvalOptions { agent, ..EvalOptions::default() });
        assert!(e.starts_with("--max-steps (Python `config.max_steps`)"), "{e}");
        let mut agent = AgentConfig::default();
        agent.sampling.ray_count = 1;
        let e = err(EvalOptions { agent, ..EvalOptions::default() });
        assert!(e.starts_with("`agent.sampling.ray_count` expects"), "{e}");
        let e = err(EvalOptions { max_usd: Some(-1.0), ..EvalOptions::default() });
        assert!(e.contains("--max-usd"), "{e}");
        let e = err(EvalOptions { width: 8, ..EvalOptions::default() });
        assert!(e.contains("--resolution"), "{e}");
        let e = err(EvalOptions { categories: vec!["unicorn".into()], ..EvalOptions::default() });
        assert!(e.contains("unknown category \"unicorn\""), "{e}");
    }

    #[test]
    fn every_option_has_help_and_a_unique_key() {
        let mut keys: Vec<&str> = OPTIONS.iter().map(|o| o.key).collect();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), OPTIONS.len());
        for o in OPTIONS {
            assert!(!o.help.is_empty() && !o.help.ends_with('.'), "{}", o.key);
        }
        let max_steps = OptionSpec::find("max-steps").unwrap();
        assert_eq!(
            max_steps.help_with_default(),
            format!("{} [default: {}]", max_steps.help, AgentConfig::default().max_steps)
        );
        assert_eq!(OptionSpec::find("agent.tau_theta_rad").unwrap().key, "tau-theta-deg");
        assert_eq!(OptionSpec::find("sim.intrinsics.height").unwrap().key, "resolution");
    }
}
