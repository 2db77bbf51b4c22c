//! The validated settings of a run (made from [`super::EvalOptions`]), the `--config` TOML
//! file's format, and the run manifest they give.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use rememnav_agent::oracle::OracleConfig;
use rememnav_agent::{AgentConfig, BackendInfo, OpenAiConfig, RamConfig};
use rememnav_sim::{Category, SimConfig};
use serde::Deserialize;

use std::sync::Arc;

use rememnav_agent::oracle::{OracleReasoner, OracleTagger};
use rememnav_agent::{OpenAiReasoner, RamTagger, Reasoner, Tagger};

use super::choices::{
    NoiseChoice, ReasonerChoice, ReplayMissingChoice, StructuredOutputChoice, TaggerChoice,
};
use super::shard::Shard;

/// Runs with more episodes than this have recordings and maps off unless asked for.
pub(crate) const AUTO_OUTPUT_MAX_EPISODES: usize = 100;

/// Episodes in flight by default with an HTTP reasoner (at most its concurrency limit): enough
/// to keep a server busy while the CPU renders.
pub(crate) const HTTP_DEFAULT_CONCURRENCY: usize = 32;

/// The `--config` file: the flags' names as keys (`max-steps = 20`, `no-memory = true`), the
/// tables `[openai]` and `[ram]` with every field of the backends' configurations
/// (`OpenAiConfig`, `RamConfig`; the flags override them), and `[agent]` with every field of
/// `AgentConfig` (`[agent.sampling] clip_to_obstacles = true`, `[agent.goal_buffer] …`; the
/// module flags switch modules off on top of it).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub(crate) struct FileConfig {
    pub(crate) episodes: Option<String>,
    pub(crate) scene_dir: Option<PathBuf>,
    pub(crate) limit: Option<usize>,
    pub(crate) categories: Option<Vec<String>>,
    pub(crate) scenes: Option<Vec<String>>,
    pub(crate) reasoner: Option<ReasonerChoice>,
    pub(crate) tagger: Option<TaggerChoice>,
    pub(crate) vlm_url: Option<String>,
    pub(crate) vlm_model: Option<String>,
    pub(crate) api_key_env: Option<String>,
    pub(crate) structured_output: Option<StructuredOutputChoice>,
    pub(crate) temperature: Option<f64>,
    pub(crate) ram_url: Option<String>,
    pub(crate) openai: Option<OpenAiConfig>,
    pub(crate) ram: Option<RamConfig>,
    pub(crate) agent: Option<AgentConfig>,
    pub(crate) oracle_noise: Option<NoiseChoice>,
    pub(crate) no_grounding: Option<bool>,
    pub(crate) no_memory: Option<bool>,
    pub(crate) no_verification: Option<bool>,
    pub(crate) memory_capacity: Option<usize>,
    pub(crate) tau_theta_deg: Option<f64>,
    pub(crate) max_steps: Option<u32>,
    pub(crate) success_distance: Option<f64>,
    pub(crate) noise: Option<rememnav_sim::NoiseConfig>,
    pub(crate) actuation_noise: Option<NoiseSpec>,
    pub(crate) odometry_drift: Option<NoiseSpec>,
    pub(crate) depth_noise: Option<NoiseSpec>,
    pub(crate) noise_seed: Option<u64>,
    pub(crate) concurrency: Option<usize>,
    pub(crate) seed: Option<u64>,
    pub(crate) out: Option<PathBuf>,
    pub(crate) no_record: Option<bool>,
    pub(crate) record: Option<bool>,
    pub(crate) record_depth: Option<bool>,
    pub(crate) no_maps: Option<bool>,
    pub(crate) maps: Option<bool>,
    pub(crate) resolution: Option<String>,
    pub(crate) shard: Option<String>,
    pub(crate) shard_count: Option<usize>,
    pub(crate) max_requests: Option<u64>,
    pub(crate) max_usd: Option<f64>,
    pub(crate) prices: Option<PathBuf>,
    pub(crate) record_answers: Option<bool>,
    pub(crate) replay: Option<PathBuf>,
    pub(crate) replay_missing: Option<ReplayMissingChoice>,
    pub(crate) fsync: Option<bool>,
}

/// A noise option's value in the config file: a level (`odometry-drift = 0.05`) or the text
/// its flag takes (`odometry-drift = "yaw_bias_rad_per_m=0.01"`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub(crate) enum NoiseSpec {
    Level(f64),
    Text(String),
}

impl NoiseSpec {
    /// Sets `model` in `noise` from this value, as its flag does.
    ///
    /// # Errors
    /// As [`crate::eval::NoiseModel::apply`].
    pub(crate) fn apply(
        &self,
        model: crate::eval::NoiseModel,
        noise: &mut rememnav_sim::NoiseConfig,
    ) -> anyhow::Result<()> {
        match self {
            Self::Level(x) => {
                model.set_level(noise, *x);
                Ok(())
            }
            Self::Text(t) => model.apply(noise, t),
        }
    }
}

/// Where the episodes come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum EpisodeSource {
    /// The built-in houses and episodes.
    Builtin,
    /// An episode file and the directory of its scenes.
    File { path: PathBuf, scene_dir: PathBuf },
}

/// Which episodes of the source run.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub(crate) struct Subset {
    pub limit: Option<usize>,
    pub categories: Vec<Category>,
    pub scenes: Vec<String>,
}

/// Everything a run needs, validated.
#[derive(Debug, Clone)]
pub(crate) struct EvalSettings {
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
    /// The simulator's settings; its noise streams are seeded with `noise_seed` mixed with the
    /// run seed.
    pub sim: SimConfig,
    /// The options' noise seed (what the manifest records).
    pub noise_seed: u64,
    pub seed: u64,
    pub concurrency: usize,
    /// `None`: the run directory was not given (a fresh one is made).
    pub out: Option<PathBuf>,
    /// `None`: on for runs of up to [`AUTO_OUTPUT_MAX_EPISODES`] episodes.
    pub record: Option<bool>,
    /// Recordings hold depth and the navigability mask (`--record-depth`).
    pub record_depth: bool,
    /// `None`: as `record`.
    pub maps: Option<bool>,
    /// How durable each result line and run file is (`--fsync`).
    pub durability: super::results::Durability,
}

/// The largest `--config` file read (bytes): far above any real one, and a bound on what a
/// wrong path (a device, a log) can make the loader allocate.
pub(crate) const MAX_CONFIG_FILE_BYTES: u64 = 1 << 20;

/// Parses the text of a `--config` file; a value of the wrong type or an unknown key is an
/// error naming the key (dotted, e.g. `openai.http.max_retries`) and its line.
pub(crate) fn parse_file(text: &str) -> anyhow::Result<FileConfig> {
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
pub(crate) fn backend_error(table: &str, error: rememnav_agent::AgentError) -> anyhow::Error {
    let flags = if table == "openai" { OPENAI_FLAGS } else { RAM_FLAGS };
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
pub(crate) fn oracle_config(noise: NoiseChoice, seed: u64) -> anyhow::Result<OracleConfig> {
    let oracle = OracleConfig { noise: noise.noise(), ..OracleConfig::with_seed(seed) };
    oracle.validate().context("invalid oracle configuration")?;
    Ok(oracle)
}

impl BackendSettings {
    /// The reasoner and (when `grounding` is on and a tagger is chosen) the tagger; the HTTP
    /// clients are built once here and shared by every episode.
    pub(crate) fn build(&self, grounding: bool) -> anyhow::Result<Backends> {
        let reasoner: Arc<dyn Reasoner> = match self.reasoner {
            ReasonerChoice::Oracle => Arc::new(OracleReasoner::new(self.oracle)?),
            ReasonerChoice::OpenAi => Arc::new(
                OpenAiReasoner::new(self.openai.clone())
                    .map_err(|e| backend_error("openai", e))
                    .context("setting up --reasoner openai")?,
            ),
        };
        let tagger: Option<Arc<dyn Tagger>> = match self.tagger {
            _ if !grounding => None,
            TaggerChoice::Oracle => Some(Arc::new(OracleTagger::new(self.oracle)?)),
            TaggerChoice::Ram => Some(Arc::new(
                RamTagger::new(self.ram.clone())
                    .map_err(|e| backend_error("ram", e))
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
            ("noise", self.noise.is_some()),
            ("actuation-noise", self.actuation_noise.is_some()),
            ("odometry-drift", self.odometry_drift.is_some()),
            ("depth-noise", self.depth_noise.is_some()),
            ("noise-seed", self.noise_seed.is_some()),
            ("concurrency", self.concurrency.is_some()),
            ("out", self.out.is_some()),
            ("no-record", self.no_record.is_some()),
            ("record", self.record.is_some()),
            ("no-maps", self.no_maps.is_some()),
            ("maps", self.maps.is_some()),
            ("resolution", self.resolution.is_some()),
            ("shard", self.shard.is_some()),
            ("shard-count", self.shard_count.is_some()),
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
    /// What the run's recordings hold: depth and the mask with `--record-depth`, masks the
    /// step did not compute with the agent's floor tolerance.
    pub(crate) fn recording_options(&self) -> rememnav_agent::recording::RecordingOptions {
        rememnav_agent::recording::RecordingOptions {
            depth: self.record_depth,
            navigability: self.record_depth,
            floor_tolerance_m: self.agent.sampling.floor_tolerance_m,
            ..rememnav_agent::recording::RecordingOptions::default()
        }
    }

    /// Whether maps are drawn for a run of `episodes` episodes.
    pub(crate) fn maps_on(&self, episodes: usize) -> bool {
        self.maps.unwrap_or(episodes <= AUTO_OUTPUT_MAX_EPISODES)
    }

    /// Whether recordings are written for a run of `episodes` episodes.
    pub(crate) fn record_on(&self, episodes: usize) -> bool {
        self.record.unwrap_or(episodes <= AUTO_OUTPUT_MAX_EPISODES)
    }

    /// The run manifest (`config.json`) of a run of `selected` episodes of the set `set`,
    /// with the backends' own descriptions.
    pub(crate) fn manifest(
        &self,
        selected: usize,
        set: super::manifest::EpisodeSetId,
        reasoner: &BackendInfo,
        tagger: Option<&BackendInfo>,
    ) -> super::manifest::RunManifest {
        use super::manifest as m;
        let source = match &self.source {
            EpisodeSource::Builtin => m::SourceSection::Builtin,
            EpisodeSource::File { path, scene_dir } => m::SourceSection::File {
                path: path.display().to_string(),
                scene_dir: scene_dir.display().to_string(),
            },
        };
        let prompt_hashes = (self.backends.reasoner == ReasonerChoice::OpenAi).then(|| {
            rememnav_agent::openai::prompts::template_hashes()
                .into_iter()
                .map(|(k, v)| (k.to_owned(), v))
                .collect()
        });
        let k = &self.sim.intrinsics;
        m::RunManifest {
            versions: m::Versions {
                rememnav: env!("CARGO_PKG_VERSION").to_owned(),
                build: m::Build::current(),
            },
            protocol: m::Protocol {
                task: "ObjectNav: STOP within success_distance_m (geodesic) of a view point of \
                       any instance of the target category"
                    .to_owned(),
                success_distance_m: self.sim.success_distance_m,
                max_steps: self.sim.max_steps,
                action_space: "polar move (r, theta) along a numbered arrow of one view, \
                               executed with collision, or STOP"
                    .to_owned(),
                max_move_m: self.agent.sampling.max_arrow_m,
                agent_radius_m: self.sim.body.radius_m,
                agent_height_m: self.sim.body.height_m,
                camera: m::CameraProtocol {
                    views: "6 at 30, 90, 150, 210, 270, 330 degrees clockwise from the heading"
                        .to_owned(),
                    width: k.width(),
                    height: k.height(),
                    hfov_deg: k.hfov_rad().to_degrees(),
                    height_m: self.sim.mount.height_m,
                    tilt_rad: self.sim.mount.tilt_rad,
                },
            },
            seed: self.seed,
            episodes: m::EpisodesSection {
                source,
                limit: self.subset.limit,
                categories: self.subset.categories.iter().map(|c| c.as_str().to_owned()).collect(),
                scenes: self.subset.scenes.clone(),
                shard: self.shard,
                selected,
                set,
            },
            agent: self.agent,
            reasoner: m::ReasonerSection {
                choice: self.backends.reasoner,
                info: reasoner.clone(),
                prompt_hashes,
            },
            answers: m::AnswersSection {
                replay: self.replay.as_ref().map(|(dir, missing)| m::ReplaySection {
                    dir: dir.display().to_string(),
                    missing: *missing,
                }),
            },
            tagger: m::TaggerSection { choice: self.backends.tagger, info: tagger.cloned() },
            oracle: m::OracleSection {
                noise_model: self.backends.noise,
                config: self.backends.oracle,
            },
            sim: m::SimSection {
                width: k.width(),
                height: k.height(),
                hfov_rad: k.hfov_rad(),
                camera_height_m: self.sim.mount.height_m,
                camera_tilt_rad: self.sim.mount.tilt_rad,
                success_distance_m: self.sim.success_distance_m,
                max_steps: self.sim.max_steps,
                privileged: self.sim.privileged,
                noise: rememnav_sim::NoiseConfig { seed: self.noise_seed, ..self.sim.noise },
            },
            run: m::RunSection {
                concurrency: self.concurrency,
                max_requests: self.max_requests,
                max_usd: self.max_usd,
                prices: m::PricesSection {
                    date: self.prices.date.clone(),
                    model_price_usd_per_mtok: self.price,
                },
                record_answers: self.record_answers,
                fsync: self.durability == super::results::Durability::Synced,
                record: self.record_on(selected),
                record_depth: self.record_depth,
                maps: self.maps_on(selected),
                execution: m::ExecutionSection::default(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
