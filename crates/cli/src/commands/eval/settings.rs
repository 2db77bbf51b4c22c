//! The validated settings of a run: flags merged over the `--config` TOML file, checked before
//! any work starts, and the resolved configuration written to `config.json`.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use rememnav_agent::oracle::{OracleConfig, OracleNoise};
use rememnav_agent::{AgentConfig, BackendInfo, OpenAiConfig, RamConfig, StructuredOutput};
use rememnav_geometry::CameraIntrinsics;
use rememnav_sim::{Category, SimConfig};
use serde::Deserialize;
use serde_json::{Value, json};

use std::sync::Arc;

use rememnav_agent::oracle::{OracleReasoner, OracleTagger};
use rememnav_agent::{OpenAiReasoner, RamTagger, Reasoner, Tagger};

use crate::cli::{
    BackendArgs, EvalArgs, NoiseChoice, ReasonerChoice, ReplayMissingChoice,
    StructuredOutputChoice, TaggerChoice,
};

/// Runs with more episodes than this have recordings and maps off unless asked for.
pub(super) const AUTO_OUTPUT_MAX_EPISODES: usize = 100;

/// Episodes in flight by default with an HTTP reasoner (at most its concurrency limit): enough
/// to keep a server busy while the CPU renders.
pub(super) const HTTP_DEFAULT_CONCURRENCY: usize = 32;

/// The `--config` file: the flags' names as keys (`max-steps = 20`, `no-memory = true`), the
/// tables `[openai]` and `[ram]` with every field of the backends' configurations
/// (`OpenAiConfig`, `RamConfig`; the flags override them), and `[agent]` with every field of
/// `AgentConfig` (`[agent.sampling] clip_to_obstacles = true`, `[agent.goal_buffer] …`; the
/// module flags switch modules off on top of it).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(crate) struct FileConfig {
    episodes: Option<String>,
    scene_dir: Option<PathBuf>,
    limit: Option<usize>,
    categories: Option<Vec<String>>,
    scenes: Option<Vec<String>>,
    reasoner: Option<ReasonerChoice>,
    tagger: Option<TaggerChoice>,
    vlm_url: Option<String>,
    vlm_model: Option<String>,
    api_key_env: Option<String>,
    structured_output: Option<StructuredOutputChoice>,
    temperature: Option<f64>,
    ram_url: Option<String>,
    openai: Option<OpenAiConfig>,
    ram: Option<RamConfig>,
    agent: Option<AgentConfig>,
    oracle_noise: Option<NoiseChoice>,
    no_grounding: Option<bool>,
    no_memory: Option<bool>,
    no_verification: Option<bool>,
    memory_capacity: Option<usize>,
    tau_theta_deg: Option<f64>,
    max_steps: Option<u32>,
    success_distance: Option<f64>,
    concurrency: Option<usize>,
    seed: Option<u64>,
    out: Option<PathBuf>,
    no_record: Option<bool>,
    record: Option<bool>,
    no_maps: Option<bool>,
    maps: Option<bool>,
    resolution: Option<String>,
    shard: Option<String>,
    max_requests: Option<u64>,
    max_usd: Option<f64>,
    prices: Option<PathBuf>,
    record_answers: Option<bool>,
    replay: Option<PathBuf>,
    replay_missing: Option<ReplayMissingChoice>,
    fsync: Option<bool>,
}

/// Where the episodes come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum EpisodeSource {
    /// The built-in houses and episodes.
    Builtin,
    /// An episode file and the directory of its scenes.
    File { path: PathBuf, scene_dir: PathBuf },
}

/// Which episodes of the source run.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub(super) struct Subset {
    pub limit: Option<usize>,
    pub categories: Vec<Category>,
    pub scenes: Vec<String>,
}

/// Shard `index` (1-based) of `count`: the selection's episodes at positions `index − 1`,
/// `index − 1 + count`, … (round robin, so every shard gets a mix of houses and categories).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub(super) struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` with 1 ≤ I ≤ N ≤ 100000.
    pub(super) fn parse(value: &str) -> anyhow::Result<Self> {
        let parsed = value.split_once('/').and_then(|(i, n)| {
            Some((i.trim().parse::<usize>().ok()?, n.trim().parse::<usize>().ok()?))
        });
        match parsed {
            Some((index, count))
                if (1..=100_000).contains(&count) && (1..=count).contains(&index) =>
            {
                Ok(Self { index, count })
            }
            _ => bail!("--shard expects I/N with 1 ≤ I ≤ N (e.g. 2/8), got {value:?}"),
        }
    }

    /// Whether the episode at `position` of the selection is in this shard.
    pub(super) fn keeps(self, position: usize) -> bool {
        position % self.count == self.index - 1
    }
}

/// Everything a run needs, validated.
#[derive(Debug, Clone)]
pub(super) struct EvalSettings {
    pub source: EpisodeSource,
    pub subset: Subset,
    pub shard: Option<Shard>,
    /// Model-server requests this invocation may start episodes until (`--max-requests`).
    pub max_requests: Option<u64>,
    /// Estimated cost this invocation may start episodes until (`--max-usd`).
    pub max_usd: Option<f64>,
    /// The price table and the price of the VLM (`None`: no VLM, or not in the table).
    pub prices: super::prices::PriceTable,
    pub price: Option<super::prices::Price>,
    /// Log every exchange to `answers.jsonl` (`--record-answers`).
    pub record_answers: bool,
    /// Answer from this recorded run directory (`--replay`), and what a missing query does.
    pub replay: Option<(PathBuf, ReplayMissingChoice)>,
    /// The reasoner and tagger and their clients' configurations.
    pub backends: BackendSettings,
    pub agent: AgentConfig,
    pub sim: SimConfig,
    pub seed: u64,
    pub concurrency: usize,
    /// `None`: the run directory was not given (a fresh one is made).
    pub out: Option<PathBuf>,
    /// `None`: on for runs of up to [`AUTO_OUTPUT_MAX_EPISODES`] episodes.
    pub record: Option<bool>,
    /// `None`: as `record`.
    pub maps: Option<bool>,
    pub json: bool,
    pub quiet: bool,
    /// How durable each result line and run file is (`--fsync`).
    pub durability: super::results::Durability,
}

fn parse_resolution(value: &str) -> anyhow::Result<(u32, u32)> {
    let parsed = value
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((w, h)) if (16..=4096).contains(&w) && (16..=4096).contains(&h) => Ok((w, h)),
        _ => bail!(
            "--resolution expects WIDTHxHEIGHT with sides from 16 to 4096 pixels, got {value:?}"
        ),
    }
}

fn pick<T>(flag: Option<T>, file: Option<T>) -> Option<T> {
    flag.or(file)
}

/// A boolean switch set by the flag or the file; `--no-x` and `--x` from different places
/// resolve to the flag's.
fn switch(flag: bool, file: Option<bool>) -> bool {
    flag || file.unwrap_or(false)
}

fn on_off(
    on_flag: bool,
    off_flag: bool,
    on_file: Option<bool>,
    off_file: Option<bool>,
    name: &str,
) -> anyhow::Result<Option<bool>> {
    if on_flag {
        return Ok(Some(true));
    }
    if off_flag {
        return Ok(Some(false));
    }
    match (on_file.unwrap_or(false), off_file.unwrap_or(false)) {
        (true, true) => bail!("the config file sets both `{name}` and `no-{name}`"),
        (true, false) => Ok(Some(true)),
        (false, true) => Ok(Some(false)),
        (false, false) => Ok(None),
    }
}

/// The largest `--config` file read (bytes): far above any real one, and a bound on what a
/// wrong path (a device, a log) can make the loader allocate.
pub(super) const MAX_CONFIG_FILE_BYTES: u64 = 1 << 20;

/// Parses the text of a `--config` file; a value of the wrong type or an unknown key is an
/// error naming the key (dotted, e.g. `openai.http.max_retries`) and its line.
pub(super) fn parse_file(text: &str) -> anyhow::Result<FileConfig> {
    let de = toml::Deserializer::parse(text).map_err(|e| anyhow::anyhow!("{}", shown(&e)))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let key = e.path().to_string();
        let message = shown(e.inner());
        if key == "." {
            anyhow::anyhow!("{message}")
        } else {
            anyhow::anyhow!("key `{key}`: {message}")
        }
    })
}

/// The most characters of a TOML error shown: its message quotes the offending source line,
/// which a hostile file can make as long as the file.
const MAX_TOML_ERROR_CHARS: usize = 2000;

/// A TOML error's message, at most [`MAX_TOML_ERROR_CHARS`] characters.
fn shown(error: &toml::de::Error) -> String {
    let text = error.to_string();
    let text = text.trim_end();
    match text.char_indices().nth(MAX_TOML_ERROR_CHARS) {
        Some((at, _)) => {
            let message: String = error.message().chars().take(MAX_TOML_ERROR_CHARS / 10).collect();
            format!("{}… ({message})", &text[..at])
        }
        None => text.to_owned(),
    }
}

pub(crate) fn load_file(path: &Path) -> anyhow::Result<FileConfig> {
    use std::io::Read as _;
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_CONFIG_FILE_BYTES + 1).read_to_end(&mut bytes))
        .with_context(|| format!("reading the config file {}", path.display()))?;
    if bytes.len() as u64 > MAX_CONFIG_FILE_BYTES {
        bail!(
            "the config file is larger than {MAX_CONFIG_FILE_BYTES} bytes; is it the right \
             file? {}",
            path.display()
        );
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        anyhow::anyhow!(
            "the config file is not UTF-8 text ({}): {}",
            e.utf8_error(),
            path.display()
        )
    })?;
    parse_file(&text).with_context(|| format!("in the config file {}", path.display()))
}

/// The VLM client's configuration: the file's `[openai]` table, then the flags. Flags for a
/// backend that is not selected are an error, not silently ignored.
fn resolve_openai(
    args: &BackendArgs,
    file: &FileConfig,
    reasoner: ReasonerChoice,
) -> anyhow::Result<OpenAiConfig> {
    let mut c = file.openai.clone().unwrap_or_default();
    let set = [
        ("--vlm-url", args.vlm_url.is_some() || file.vlm_url.is_some()),
        ("--vlm-model", args.vlm_model.is_some() || file.vlm_model.is_some()),
        ("--api-key-env", args.api_key_env.is_some() || file.api_key_env.is_some()),
        (
            "--structured-output",
            args.structured_output.is_some() || file.structured_output.is_some(),
        ),
        ("--temperature", args.temperature.is_some() || file.temperature.is_some()),
        ("[openai] in the config file", file.openai.is_some()),
    ];
    if reasoner != ReasonerChoice::OpenAi {
        if let Some((name, _)) = set.iter().find(|(_, on)| *on) {
            bail!("{name} only applies with --reasoner openai");
        }
        return Ok(c);
    }
    if let Some(url) = pick(args.vlm_url.clone(), file.vlm_url.clone()) {
        c.base_url = url;
    }
    if let Some(model) = pick(args.vlm_model.clone(), file.vlm_model.clone()) {
        c.model = model;
    }
    if let Some(var) = pick(args.api_key_env.clone(), file.api_key_env.clone()) {
        c.api_key_env = var;
    }
    if let Some(mode) = pick(args.structured_output, file.structured_output) {
        c.structured_output = match mode {
            StructuredOutputChoice::JsonSchema => StructuredOutput::JsonSchema,
            StructuredOutputChoice::JsonObject => StructuredOutput::JsonObject,
            StructuredOutputChoice::None => StructuredOutput::None,
        };
    }
    if let Some(t) = pick(args.temperature, file.temperature) {
        c.temperature = t;
    }
    c.validate().map_err(|e| backend_error("openai", OPENAI_FLAGS, e))?;
    Ok(c)
}

/// The RAM client's configuration: the file's `[ram]` table, then `--ram-url`.
fn resolve_ram(
    args: &BackendArgs,
    file: &FileConfig,
    tagger: TaggerChoice,
) -> anyhow::Result<RamConfig> {
    let mut c = file.ram.clone().unwrap_or_default();
    if tagger != TaggerChoice::Ram {
        if args.ram_url.is_some() || file.ram_url.is_some() {
            bail!("--ram-url only applies with --tagger ram");
        }
        if file.ram.is_some() {
            bail!("[ram] in the config file only applies with --tagger ram");
        }
        return Ok(c);
    }
    if let Some(url) = pick(args.ram_url.clone(), file.ram_url.clone()) {
        c.url = url;
    }
    c.validate().map_err(|e| backend_error("ram", RAM_FLAGS, e))?;
    Ok(c)
}

/// The flags that set fields of `[openai]` (field, flag).
const OPENAI_FLAGS: &[(&str, &str)] = &[
    ("base_url", "--vlm-url"),
    ("model", "--vlm-model"),
    ("temperature", "--temperature"),
    ("api_key_env", "--api-key-env"),
];

/// The flags that set fields of `[ram]`.
const RAM_FLAGS: &[(&str, &str)] = &[("url", "--ram-url")];

/// A backend client's configuration error as the user wrote it: the key of the config file
/// (`openai.http.request_timeout_secs`) and the flag that also sets it, if any. Every duration
/// and size of `[openai]`, `[ram]` and their flags is checked here, at load time, against
/// upper as well as lower bounds (`HttpPolicy::validate`, `docs/backends.md`).
fn backend_error(
    table: &str,
    flags: &[(&str, &str)],
    error: rememnav_agent::AgentError,
) -> anyhow::Error {
    let which = if table == "openai" { "VLM" } else { "RAM" };
    match error {
        rememnav_agent::AgentError::Config { field, expected, value } => {
            let flag = flags
                .iter()
                .find(|(f, _)| *f == field)
                .map(|(_, flag)| format!(" (or {flag})"))
                .unwrap_or_default();
            anyhow::anyhow!(
                "invalid {which} client configuration: `{table}.{field}`{flag} must be \
                 {expected}, got {value}"
            )
        }
        other => anyhow::Error::new(other).context(format!("invalid {which} client configuration")),
    }
}

/// The reasoner and tagger chosen by the flags over the config file, with their clients'
/// configurations (shared by `eval` and `serve`).
#[derive(Debug, Clone)]
pub(crate) struct BackendSettings {
    /// The reasoner.
    pub reasoner: ReasonerChoice,
    /// The tagger (`none`: semantic grounding off).
    pub tagger: TaggerChoice,
    /// The VLM client's configuration (used with `--reasoner openai`).
    pub openai: OpenAiConfig,
    /// The RAM client's configuration (used with `--tagger ram`).
    pub ram: RamConfig,
    /// The oracles' noise model.
    pub noise: NoiseChoice,
    /// The oracles' configuration, seeded with the run seed.
    pub oracle: OracleConfig,
}

/// A reasoner and, when semantic grounding is on, a tagger.
pub(crate) type Backends = (Arc<dyn Reasoner>, Option<Arc<dyn Tagger>>);

/// The oracles' configuration for a noise model and a seed, validated.
fn oracle_config(noise: NoiseChoice, seed: u64) -> anyhow::Result<OracleConfig> {
    let oracle = OracleConfig {
        noise: match noise {
            NoiseChoice::Default => OracleNoise::default(),
            NoiseChoice::None => OracleNoise::none(),
            NoiseChoice::Hard => OracleNoise::hard(),
        },
        ..OracleConfig::with_seed(seed)
    };
    oracle.validate().context("invalid oracle configuration")?;
    Ok(oracle)
}

impl BackendSettings {
    /// The flags over the file; a flag for a backend that is not selected is an error.
    pub(crate) fn resolve(
        args: &BackendArgs,
        file: &FileConfig,
        seed: Option<u64>,
    ) -> anyhow::Result<Self> {
        let reasoner = pick(args.reasoner, file.reasoner).unwrap_or(ReasonerChoice::Oracle);
        // A VLM run tags with RAM unless told otherwise: privileged oracle tags next to a real
        // model must be asked for.
        let tagger = pick(args.tagger, file.tagger).unwrap_or(match reasoner {
            ReasonerChoice::Oracle => TaggerChoice::Oracle,
            ReasonerChoice::OpenAi => TaggerChoice::Ram,
        });
        let openai = resolve_openai(args, file, reasoner)?;
        let ram = resolve_ram(args, file, tagger)?;
        let noise = pick(args.oracle_noise, file.oracle_noise).unwrap_or(NoiseChoice::Default);
        let oracle = oracle_config(noise, seed.unwrap_or(0))?;
        Ok(Self { reasoner, tagger, openai, ram, noise, oracle })
    }

    /// The reasoner and (when `grounding` is on and a tagger is chosen) the tagger; the HTTP
    /// clients are built once here and shared by every episode.
    pub(crate) fn build(&self, grounding: bool) -> anyhow::Result<Backends> {
        let reasoner: Arc<dyn Reasoner> = match self.reasoner {
            ReasonerChoice::Oracle => Arc::new(OracleReasoner::new(self.oracle)?),
            ReasonerChoice::OpenAi => Arc::new(
                OpenAiReasoner::new(self.openai.clone())
                    .map_err(|e| backend_error("openai", OPENAI_FLAGS, e))
                    .context("setting up --reasoner openai")?,
            ),
        };
        let tagger: Option<Arc<dyn Tagger>> = match self.tagger {
            _ if !grounding => None,
            TaggerChoice::Oracle => Some(Arc::new(OracleTagger::new(self.oracle)?)),
            TaggerChoice::Ram => Some(Arc::new(
                RamTagger::new(self.ram.clone())
                    .map_err(|e| backend_error("ram", RAM_FLAGS, e))
                    .context("setting up --tagger ram")?,
            )),
            TaggerChoice::None => None,
        };
        Ok((reasoner, tagger))
    }
}

/// A `--config` file for `rememnav serve`: `eval`'s format, of which only the backend keys
/// (and `seed`) apply; any other key is an error naming it.
pub(crate) fn load_backend_file(path: &Path) -> anyhow::Result<FileConfig> {
    let file = load_file(path)?;
    if let Some(key) = file.eval_only_key() {
        bail!(
            "in the config file {}: `{key}` does not apply to rememnav serve (its keys: reasoner, \
             tagger, vlm-url, vlm-model, api-key-env, structured-output, temperature, ram-url, \
             oracle-noise, seed, [openai], [ram])",
            path.display()
        );
    }
    Ok(file)
}

impl FileConfig {
    /// The file without its keys that name files or directories (episodes, scenes, prices,
    /// replay, out): what can be checked without touching the file system.
    pub(crate) fn without_paths(self) -> Self {
        Self { episodes: None, scene_dir: None, out: None, prices: None, replay: None, ..self }
    }

    /// The first key set in the file that only `eval` reads.
    fn eval_only_key(&self) -> Option<&'static str> {
        let set = [
            ("episodes", self.episodes.is_some()),
            ("scene-dir", self.scene_dir.is_some()),
            ("limit", self.limit.is_some()),
            ("categories", self.categories.is_some()),
            ("scenes", self.scenes.is_some()),
            ("no-grounding", self.no_grounding.is_some()),
            ("no-memory", self.no_memory.is_some()),
            ("no-verification", self.no_verification.is_some()),
            ("agent", self.agent.is_some()),
            ("memory-capacity", self.memory_capacity.is_some()),
            ("tau-theta-deg", self.tau_theta_deg.is_some()),
            ("max-steps", self.max_steps.is_some()),
            ("success-distance", self.success_distance.is_some()),
            ("concurrency", self.concurrency.is_some()),
            ("out", self.out.is_some()),
            ("no-record", self.no_record.is_some()),
            ("record", self.record.is_some()),
            ("no-maps", self.no_maps.is_some()),
            ("maps", self.maps.is_some()),
            ("resolution", self.resolution.is_some()),
            ("shard", self.shard.is_some()),
            ("max-requests", self.max_requests.is_some()),
            ("max-usd", self.max_usd.is_some()),
            ("prices", self.prices.is_some()),
            ("record-answers", self.record_answers.is_some()),
            ("replay", self.replay.is_some()),
            ("replay-missing", self.replay_missing.is_some()),
            ("fsync", self.fsync.is_some()),
        ];
        set.iter().find(|(_, on)| *on).map(|(key, _)| *key)
    }

    /// The run seed the file sets.
    pub(crate) fn seed(&self) -> Option<u64> {
        self.seed
    }
}

impl EvalSettings {
    /// Merges the flags over the config file and checks every value; errors name the flag
    /// (`--max-steps`, which is also the file's key `max-steps`).
    pub(super) fn resolve(args: &EvalArgs, quiet: bool) -> anyhow::Result<Self> {
        let file = match &args.config {
            Some(path) => load_file(path)?,
            None => FileConfig::default(),
        };
        Self::resolve_with(args, file, quiet)
    }

    /// [`EvalSettings::resolve`] with the config file already read.
    #[allow(clippy::too_many_lines, reason = "one check per flag, in flag order")]
    pub(super) fn resolve_with(
        args: &EvalArgs,
        file: FileConfig,
        quiet: bool,
    ) -> anyhow::Result<Self> {
        let backends = BackendSettings::resolve(&args.backends, &file, pick(args.seed, file.seed))?;
        let (reasoner, tagger) = (backends.reasoner, backends.tagger);
        let episodes =
            pick(args.episodes.clone(), file.episodes).unwrap_or_else(|| "builtin".into());
        let scene_dir = pick(args.scene_dir.clone(), file.scene_dir);
        let source = if episodes == "builtin" {
            if scene_dir.is_some() {
                bail!("--scene-dir only applies to an episode file, not to --episodes builtin");
            }
            EpisodeSource::Builtin
        } else {
            let path = PathBuf::from(&episodes);
            if !path.is_file() {
                bail!(
                    "--episodes expects an episode file or `builtin`; found no file at {}",
                    path.display()
                );
            }
            let scene_dir = scene_dir.unwrap_or_else(|| {
                path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf)
            });
            EpisodeSource::File { path, scene_dir }
        };

        let limit = pick(args.limit, file.limit);
        if limit == Some(0) {
            bail!("--limit expects at least 1 episode, got 0");
        }
        let mut categories = Vec::new();
        for name in pick(args.categories.clone(), file.categories).unwrap_or_default() {
            let name = name.trim();
            if name.is_empty() {
                continue;
            }
            let category: Category = name.parse().map_err(|_| {
                let known: Vec<&str> =
                    rememnav_sim::HM3D_GOAL_CATEGORIES.iter().map(|c| c.as_str()).collect();
                anyhow::anyhow!(
                    "--categories: unknown category {name:?} (goal categories: {})",
                    known.join(", ")
                )
            })?;
            if !categories.contains(&category) {
                categories.push(category);
            }
        }
        let mut scenes = Vec::new();
        for id in pick(args.scenes.clone(), file.scenes).unwrap_or_default() {
            let id = id.trim().to_owned();
            if !id.is_empty() && !scenes.contains(&id) {
                scenes.push(id);
            }
        }

        let seed = pick(args.seed, file.seed).unwrap_or(0);

        // The `[agent]` table (every `AgentConfig` field, the paper's defaults for the others);
        // the flags switch modules off on top of it.
        let mut agent = file.agent.unwrap_or_default();
        agent.modules.semantic_grounding &=
            !switch(args.no_grounding, file.no_grounding) && tagger != TaggerChoice::None;
        agent.modules.memory_correction &= !switch(args.no_memory, file.no_memory);
        agent.modules.target_verification &= !switch(args.no_verification, file.no_verification);
        if let Some(k) = pick(args.memory_capacity, file.memory_capacity) {
            if k == 0 || k > 10_000 {
                bail!("--memory-capacity expects 1 to 10000 nodes, got {k}");
            }
            agent.memory_capacity = k;
        }
        if let Some(deg) = pick(args.tau_theta_deg, file.tau_theta_deg) {
            if !(deg.is_finite() && deg > 0.0 && deg <= 180.0) {
                bail!("--tau-theta-deg expects an angle in (0, 180] degrees, got {deg:?}");
            }
            agent.tau_theta_rad = deg.to_radians();
        }
        if let Some(n) = pick(args.max_steps, file.max_steps) {
            if n == 0 || n > 100_000 {
                bail!("--max-steps expects 1 to 100000 steps, got {n}");
            }
            agent.max_steps = n;
        }
        agent.validate().context("invalid agent configuration")?;

        let mut sim = SimConfig { max_steps: agent.max_steps, ..SimConfig::default() };
        if let Some(d) = pick(args.success_distance, file.success_distance) {
            if !(d.is_finite() && d > 0.0 && d <= 100.0) {
                bail!("--success-distance expects a distance in (0, 100] metres, got {d:?}");
            }
            sim.success_distance_m = d;
        }
        if let Some(res) = pick(args.resolution.clone(), file.resolution) {
            let (w, h) = parse_resolution(&res)?;
            sim.intrinsics = CameraIntrinsics::new(w, h, sim.intrinsics.hfov_rad())
                .with_context(|| format!("--resolution {res:?}"))?;
        }

        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let concurrency = pick(args.concurrency, file.concurrency).unwrap_or(match reasoner {
            ReasonerChoice::Oracle => cores,
            ReasonerChoice::OpenAi => {
                HTTP_DEFAULT_CONCURRENCY.min(backends.openai.http.max_concurrency)
            }
        });
        if concurrency == 0 || concurrency > 1024 {
            bail!("--concurrency expects 1 to 1024 episodes in flight, got {concurrency}");
        }
        // Episodes in flight each render their panoramas; together they use the cores once
        // (rendering threads do not change the images).
        sim.render.threads = (cores / concurrency).max(1);
        let shard =
            pick(args.shard.clone(), file.shard).as_deref().map(Shard::parse).transpose()?;
        let record_answers = switch(args.record_answers, file.record_answers);
        let replay_missing = pick(args.replay_missing, file.replay_missing);
        let replay = match pick(args.replay.clone(), file.replay) {
            Some(dir) => {
                if !dir.join("answers.jsonl").is_file() {
                    bail!(
                        "--replay expects a run directory recorded with --record-answers; {} has \
                         no answers.jsonl",
                        dir.display()
                    );
                }
                Some((dir, replay_missing.unwrap_or(ReplayMissingChoice::Fail)))
            }
            None if replay_missing.is_some() => {
                bail!("--replay-missing only applies with --replay")
            }
            None => None,
        };
        let prices = match pick(args.prices.clone(), file.prices) {
            Some(path) => super::prices::PriceTable::load(&path)?,
            None => super::prices::PriceTable::builtin(),
        };
        let price = match reasoner {
            ReasonerChoice::OpenAi => prices.price(&backends.openai.model),
            ReasonerChoice::Oracle => None,
        };
        let max_usd = pick(args.max_usd, file.max_usd);
        if let Some(x) = max_usd {
            if !(x.is_finite() && x > 0.0) {
                bail!("--max-usd expects a positive amount of US dollars, got {x}");
            }
            if reasoner == ReasonerChoice::OpenAi && price.is_none() {
                bail!(
                    "--max-usd needs a price for the model {:?}, which the price table (dated {}) \
                     does not have; add it to a --prices file",
                    backends.openai.model,
                    prices.date
                );
            }
        }
        let max_requests = pick(args.max_requests, file.max_requests);
        if max_requests == Some(0) {
            bail!("--max-requests expects at least 1 request, got 0");
        }
        let durability = if switch(args.fsync, file.fsync) {
            super::results::Durability::Synced
        } else {
            super::results::Durability::Flushed
        };
        let record = on_off(args.record, args.no_record, file.record, file.no_record, "record")?;
        let maps = on_off(args.maps, args.no_maps, file.maps, file.no_maps, "maps")?;

        Ok(Self {
            source,
            subset: Subset { limit, categories, scenes },
            shard,
            max_requests,
            max_usd,
            prices,
            price,
            record_answers,
            replay,
            backends,
            agent,
            sim,
            seed,
            concurrency,
            out: pick(args.out.clone(), file.out),
            record,
            maps,
            json: args.json,
            quiet,
            durability,
        })
    }

    /// Whether maps are drawn for a run of `episodes` episodes.
    pub(super) fn maps_on(&self, episodes: usize) -> bool {
        self.maps.unwrap_or(episodes <= AUTO_OUTPUT_MAX_EPISODES)
    }

    /// Whether recordings are written for a run of `episodes` episodes.
    pub(super) fn record_on(&self, episodes: usize) -> bool {
        self.record.unwrap_or(episodes <= AUTO_OUTPUT_MAX_EPISODES)
    }

    /// The resolved configuration as written to `config.json`. Everything but `run` must match
    /// for a run directory to be resumed.
    pub(super) fn resolved(
        &self,
        selected: usize,
        episode_set: &Value,
        reasoner: &BackendInfo,
        tagger: Option<&BackendInfo>,
    ) -> Value {
        let source = match &self.source {
            EpisodeSource::Builtin => json!({ "kind": "builtin" }),
            EpisodeSource::File { path, scene_dir } => json!({
                "kind": "file",
                "path": path.display().to_string(),
                "scene_dir": scene_dir.display().to_string(),
            }),
        };
        let categories: Vec<&str> = self.subset.categories.iter().map(|c| c.as_str()).collect();
        let prompts = (self.backends.reasoner == ReasonerChoice::OpenAi)
            .then(rememnav_agent::openai::prompts::template_hashes);
        let k = &self.sim.intrinsics;
        json!({
            "versions": {
                "rememnav": env!("CARGO_PKG_VERSION"),
                "build": build_info(),
            },
            "protocol": {
                "task": "ObjectNav: STOP within success_distance_m (geodesic) of a view point of \
                         any instance of the target category",
                "success_distance_m": self.sim.success_distance_m,
                "max_steps": self.sim.max_steps,
                "action_space": "polar move (r, theta) along a numbered arrow of one view, \
                                 executed with collision, or STOP",
                "max_move_m": self.agent.sampling.max_arrow_m,
                "agent_radius_m": self.sim.body.radius_m,
                "agent_height_m": self.sim.body.height_m,
                "camera": {
                    "views": "6 at 30, 90, 150, 210, 270, 330 degrees clockwise from the heading",
                    "width": k.width(),
                    "height": k.height(),
                    "hfov_deg": k.hfov_rad().to_degrees(),
                    "height_m": self.sim.mount.height_m,
                    "tilt_rad": self.sim.mount.tilt_rad,
                },
            },
            "seed": self.seed,
            "episodes": {
                "source": source,
                "limit": self.subset.limit,
                "categories": categories,
                "scenes": self.subset.scenes,
                "shard": self.shard,
                "selected": selected,
                "set": episode_set,
            },
            "agent": self.agent,
            "reasoner": { "choice": self.backends.reasoner, "info": reasoner, "prompt_hashes": prompts },
            "answers": {
                "replay": self.replay.as_ref().map(|(dir, missing)| json!({
                    "dir": dir.display().to_string(),
                    "missing": missing,
                })),
            },
            "tagger": { "choice": self.backends.tagger, "info": tagger },
            "oracle": { "noise_model": self.backends.noise, "config": self.backends.oracle },
            "sim": {
                "width": self.sim.intrinsics.width(),
                "height": self.sim.intrinsics.height(),
                "hfov_rad": self.sim.intrinsics.hfov_rad(),
                "camera_height_m": self.sim.mount.height_m,
                "camera_tilt_rad": self.sim.mount.tilt_rad,
                "success_distance_m": self.sim.success_distance_m,
                "max_steps": self.sim.max_steps,
                "privileged": self.sim.privileged,
            },
            "run": {
                "concurrency": self.concurrency,
                "max_requests": self.max_requests,
                "max_usd": self.max_usd,
                "prices": { "date": self.prices.date, "model_price_usd_per_mtok": self.price },
                "record_answers": self.record_answers,
                "fsync": self.durability == super::results::Durability::Synced,
                "record": self.record_on(selected),
                "maps": self.maps_on(selected),
            },
        })
    }
}

/// The binary's build: version control revision and whether tracked files had changes.
pub(super) fn build_info() -> Value {
    json!({
        "git_revision": env!("REMEMNAV_GIT_REVISION"),
        "git_dirty": env!("REMEMNAV_GIT_DIRTY"),
    })
}

/// The one-line protocol stamp that heads the printed summary.
pub(super) fn protocol_stamp(config: &Value) -> String {
    let get = |p: &str| config.pointer(p).cloned().unwrap_or(Value::Null);
    let text = |p: &str| match get(p) {
        Value::String(s) => s,
        Value::Null => "?".to_owned(),
        v => v.to_string(),
    };
    let set = get("/episodes/set");
    format!(
        "protocol: {} episodes of {} ({}), success ≤ {} m geodesic, {} steps, {}×{} views HFOV \
         {:.0}°, reasoner {} {}, tagger {}, rememnav {} ({})",
        text("/episodes/selected"),
        set.get("name").and_then(Value::as_str).unwrap_or("?"),
        set.get("hash").and_then(Value::as_str).unwrap_or("?"),
        text("/protocol/success_distance_m"),
        text("/protocol/max_steps"),
        text("/protocol/camera/width"),
        text("/protocol/camera/height"),
        get("/protocol/camera/hfov_deg").as_f64().unwrap_or(f64::NAN),
        text("/reasoner/info/kind"),
        text("/reasoner/info/model"),
        match get("/tagger/info/kind") {
            Value::String(s) => s,
            _ => "none".to_owned(),
        },
        text("/versions/rememnav"),
        text("/versions/build/git_revision").chars().take(12).collect::<String>(),
    )
}

/// The dotted keys whose values differ between two resolved configurations, `run` and the
/// binary's build left out (a run may be resumed by a rebuilt binary; a warning says so).
pub(super) fn differing_keys(old: &Value, new: &Value) -> Vec<String> {
    fn walk(prefix: &str, a: Option<&Value>, b: Option<&Value>, out: &mut Vec<String>) {
        match (a, b) {
            (Some(Value::Object(x)), Some(Value::Object(y))) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                for k in keys {
                    if (prefix.is_empty() && k == "run") || (prefix == "versions" && k == "build") {
                        continue;
                    }
                    let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    walk(&path, x.get(k), y.get(k), out);
                }
            }
            (a, b) if a != b => out.push(prefix.to_owned()),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", Some(old), Some(new), &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_is_width_by_height() {
        assert_eq!(parse_resolution("96x72").unwrap(), (96, 72));
        let err = parse_resolution("96").unwrap_err().to_string();
        assert!(err.contains("--resolution") && err.contains("\"96\""), "{err}");
        assert!(parse_resolution("0x10").is_err());
    }

    #[test]
    fn differing_keys_are_dotted_and_skip_run() {
        let a = json!({"agent": {"max_steps": 8, "k": 1}, "run": {"concurrency": 1}});
        let b = json!({"agent": {"max_steps": 9, "k": 1}, "run": {"concurrency": 2}});
        assert_eq!(differing_keys(&a, &b), vec!["agent.max_steps".to_owned()]);
        assert!(differing_keys(&a, &a).is_empty());
    }

    #[test]
    fn shards_partition_the_selection() {
        let shards: Vec<Shard> =
            (1..=3).map(|i| Shard::parse(&format!("{i}/3")).unwrap()).collect();
        for position in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.keeps(position)).count(), 1);
        }
        assert!(shards[0].keeps(0) && shards[1].keeps(1) && shards[2].keeps(5));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            let err = Shard::parse(bad).unwrap_err().to_string();
            assert!(err.contains("--shard"), "{err}");
        }
    }

    fn backend_args(vlm_url: Option<&str>) -> BackendArgs {
        BackendArgs {
            reasoner: Some(ReasonerChoice::OpenAi),
            tagger: Some(TaggerChoice::Ram),
            vlm_url: vlm_url.map(str::to_owned),
            vlm_model: None,
            api_key_env: None,
            structured_output: None,
            temperature: None,
            ram_url: None,
            oracle_noise: None,
        }
    }

    /// The error of resolving the backends from `toml`, with its chain.
    fn backend_error_of(toml: &str) -> String {
        let file: FileConfig = toml::from_str(toml).unwrap_or_else(|e| panic!("{toml}: {e}"));
        match BackendSettings::resolve(&backend_args(None), &file, None) {
            Ok(_) => String::new(),
            Err(e) => format!("{e:#}"),
        }
    }

    /// Every duration and size of `[openai]`, `[ram]` and their `http` tables, above its
    /// upper bound, is an error naming its key; the bound itself loads.
    #[test]
    fn every_backend_duration_and_size_is_checked_at_load_naming_its_key() {
        let http = [
            ("connect_timeout_secs", "600.0", "600.5"),
            ("request_timeout_secs", "86400.0", "1e300"),
            ("max_retries", "100", "101"),
            ("initial_backoff_secs", "3600.0", "3600.5"),
            ("max_backoff_secs", "3600.0", "1e19"),
            ("max_retry_after_secs", "86400.0", "86401.0"),
            ("max_concurrency", "4096", "4097"),
            ("max_response_bytes", "1073741824", "1073741825"),
        ];
        for table in ["openai", "ram"] {
            for (key, good, bad) in http {
                let toml = format!("[{table}.http]\n{key} = {good}\n");
                assert_eq!(backend_error_of(&toml), "", "{toml}");
                let toml = format!("[{table}.http]\n{key} = {bad}\n");
                let err = backend_error_of(&toml);
                assert!(err.contains(&format!("`{table}.http.{key}`")), "{toml}: {err}");
                assert!(err.contains(bad), "the value is quoted: {err}");
            }
        }
        for (toml, key) in [
            ("[openai]\nmax_tokens = 10000001\n", "`openai.max_tokens`"),
            ("[openai]\nmax_image_side_px = 65536\n", "`openai.max_image_side_px`"),
            ("[openai]\ntemperature = 1e300\n", "`openai.temperature` (or --temperature)"),
            ("[ram]\nmax_tags_per_view = 10001\n", "`ram.max_tags_per_view`"),
            ("[ram]\nmax_image_side_px = 8\n", "`ram.max_image_side_px`"),
            ("[ram]\nurl = \"localhost:8001\"\n", "`ram.url` (or --ram-url)"),
        ] {
            let err = backend_error_of(toml);
            assert!(err.contains(key), "{toml}: {err}");
        }
        // A value too large for its type is refused by the file's parser, naming the key.
        let err = toml::from_str::<FileConfig>("[openai.http]\nmax_retries = 99999999999\n")
            .map_or_else(|e| e.to_string(), |_| String::new());
        assert!(err.contains("max_retries"), "{err}");
    }

    #[test]
    fn a_bad_vlm_url_names_the_key_and_the_flag_without_its_credentials() {
        let file = FileConfig::default();
        let err = BackendSettings::resolve(&backend_args(Some("ftp://u:secret@h/v1")), &file, None)
            .map_or_else(|e| format!("{e:#}"), |_| String::new());
        assert!(err.contains("`openai.base_url` (or --vlm-url)"), "{err}");
        assert!(!err.contains("secret"), "{err}");
    }

    #[test]
    fn file_keys_are_the_flag_names() {
        let f: FileConfig = toml::from_str("max-steps = 8\nno-memory = true\n").unwrap();
        assert_eq!(f.max_steps, Some(8));
        assert_eq!(f.no_memory, Some(true));
        let err = toml::from_str::<FileConfig>("max_steps = 8").unwrap_err().to_string();
        assert!(err.contains("max_steps"), "{err}");
    }

    #[test]
    fn file_errors_name_the_key_and_its_line() {
        let err = parse_file("seed = 1\nmax-steps = \"many\"\n").unwrap_err().to_string();
        assert!(err.contains("key `max-steps`") && err.contains("line 2"), "{err}");
        let err = parse_file("[openai.http]\nmax_retries = -3\n").unwrap_err().to_string();
        assert!(err.contains("key `openai.http.max_retries`"), "{err}");
        let err = parse_file("fsync = true\nfsync = false\n").unwrap_err().to_string();
        assert!(err.contains("line 2"), "{err}");
        let deep = format!("seed = {}{}\n", "[".repeat(100_000), "]".repeat(100_000));
        let err = parse_file(&deep).unwrap_err().to_string();
        assert!(err.contains("line 1") && err.contains("recursion"), "{err}");
        assert!(err.chars().count() < MAX_TOML_ERROR_CHARS + 200, "{}", err.len());
        assert_eq!(parse_file("fsync = true").unwrap().fsync, Some(true));
    }

    #[test]
    fn a_config_file_is_bounded_and_utf8() {
        let dir = tempfile::tempdir().unwrap();
        let big = dir.path().join("big.toml");
        std::fs::write(&big, vec![b'#'; MAX_CONFIG_FILE_BYTES as usize + 1]).unwrap();
        let err = format!("{:#}", load_file(&big).unwrap_err());
        assert!(err.contains("larger than 1048576 bytes") && err.contains("big.toml"), "{err}");
        let latin = dir.path().join("latin.toml");
        std::fs::write(&latin, b"vlm-model = \"caf\xe9\"\n").unwrap();
        let err = format!("{:#}", load_file(&latin).unwrap_err());
        assert!(err.contains("not UTF-8") && err.contains("latin.toml"), "{err}");
    }
}
