//! `rememnav eval`'s flags merged over its `--config` file into [`EvalOptions`]: a flag wins
//! over the file's key of the same name; a flag for a backend that is not selected is an error.
//! The values are checked by the evaluation library ([`EvalOptions`]' checks and the configs'
//! `validate()`), not here.

use std::path::PathBuf;

use anyhow::bail;
use rememnav_agent::{OpenAiConfig, RamConfig, StructuredOutput};

use crate::cli::{BackendArgs, EvalRunArgs};
use crate::eval::NoiseModel;
use crate::eval::Shard;
use crate::eval::choices::StructuredOutputChoice;
use crate::eval::options::{BackendOptions, EpisodeChoice, EvalOptions, ReplayOptions};
use crate::eval::settings::{BackendSettings, FileConfig, load_file};
use crate::eval::{NoiseChoice, ReasonerChoice, ReplayMissingChoice, TaggerChoice};

fn parse_resolution(value: &str) -> anyhow::Result<(u32, u32)> {
    let parsed = value
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)));
    match parsed {
        Some(size) => Ok(size),
        None => bail!("--resolution expects WIDTHxHEIGHT (e.g. 640x480), got {value:?}"),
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
    Ok(c)
}

/// The backends of the flags over the file, checked, the oracles seeded with `seed` (shared by
/// `eval` and `serve`).
pub(crate) fn resolve_backends(
    args: &BackendArgs,
    file: &FileConfig,
    seed: Option<u64>,
) -> anyhow::Result<BackendSettings> {
    BackendSettings::from_options(&backend_options(args, file)?, seed.unwrap_or(0))
}

fn backend_options(args: &BackendArgs, file: &FileConfig) -> anyhow::Result<BackendOptions> {
    let reasoner = pick(args.reasoner, file.reasoner).unwrap_or(ReasonerChoice::Oracle);
    let tagger = pick(args.tagger, file.tagger);
    let resolved_tagger = tagger.unwrap_or(match reasoner {
        ReasonerChoice::Oracle => TaggerChoice::Oracle,
        ReasonerChoice::OpenAi => TaggerChoice::Ram,
    });
    Ok(BackendOptions {
        reasoner,
        tagger,
        openai: resolve_openai(args, file, reasoner)?,
        ram: resolve_ram(args, file, resolved_tagger)?,
        oracle_noise: pick(args.oracle_noise, file.oracle_noise).unwrap_or(NoiseChoice::Default),
    })
}

/// The shard `--shard` names (`I/N`, or `auto`: from the scheduler's environment variables,
/// which `var` reads, and `--shard-count`).
fn shard(
    value: Option<&str>,
    count: Option<usize>,
    var: impl Fn(&str) -> Option<String>,
) -> anyhow::Result<Option<Shard>> {
    match value.map(str::trim) {
        Some("auto") => {
            let (shard, source) = Shard::from_env(var, count)?;
            tracing::info!("--shard auto: shard {}/{} from {source}", shard.index, shard.count);
            Ok(Some(shard))
        }
        _ if count.is_some() => bail!("--shard-count only applies with --shard auto"),
        Some(value) => Shard::parse(value).map(Some),
        None => Ok(None),
    }
}

/// The options of `args` over the config file `args.config` names.
pub(crate) fn options(args: &EvalRunArgs) -> anyhow::Result<EvalOptions> {
    let file = match &args.config {
        Some(path) => load_file(path)?,
        None => FileConfig::default(),
    };
    options_with(args, file)
}

/// [`options`] with the config file already read.
pub(crate) fn options_with(args: &EvalRunArgs, file: FileConfig) -> anyhow::Result<EvalOptions> {
    let defaults = EvalOptions::default();
    let backends = backend_options(&args.backends, &file)?;
    let episodes = pick(args.episodes.clone(), file.episodes).unwrap_or_else(|| "builtin".into());
    let scene_dir = pick(args.scene_dir.clone(), file.scene_dir);
    let episodes = if episodes == "builtin" {
        if scene_dir.is_some() {
            bail!("--scene-dir only applies to an episode file, not to --episodes builtin");
        }
        EpisodeChoice::Builtin
    } else {
        EpisodeChoice::File { path: PathBuf::from(&episodes), scene_dir }
    };
    // The `[agent]` table (every `AgentConfig` field, the paper's defaults for the others); the
    // flags set K, τθ and the step limit and switch modules off on top of it.
    let mut agent = file.agent.unwrap_or_default();
    agent.modules.semantic_grounding &= !switch(args.no_grounding, file.no_grounding);
    agent.modules.memory_correction &= !switch(args.no_memory, file.no_memory);
    agent.modules.target_verification &= !switch(args.no_verification, file.no_verification);
    if let Some(k) = pick(args.memory_capacity, file.memory_capacity) {
        agent.memory_capacity = k;
    }
    if let Some(deg) = pick(args.tau_theta_deg, file.tau_theta_deg) {
        agent.tau_theta_rad = deg.to_radians();
    }
    if let Some(n) = pick(args.max_steps, file.max_steps) {
        agent.max_steps = n;
    }
    // The `[noise]` table, then each model's option (the flag over the file's key).
    let mut noise = file.noise.unwrap_or_default();
    for (model, flag, key) in [
        (NoiseModel::Actuation, &args.actuation_noise, &file.actuation_noise),
        (NoiseModel::Odometry, &args.odometry_drift, &file.odometry_drift),
        (NoiseModel::Depth, &args.depth_noise, &file.depth_noise),
    ] {
        match (flag, key) {
            (Some(spec), _) => model.apply(&mut noise, spec)?,
            (None, Some(spec)) => spec.apply(model, &mut noise)?,
            (None, None) => {}
        }
    }
    if let Some(seed) = pick(args.noise_seed, file.noise_seed) {
        noise.seed = seed;
    }
    let (width, height) = match pick(args.resolution.clone(), file.resolution) {
        Some(res) => parse_resolution(&res)?,
        None => (defaults.width, defaults.height),
    };
    let shard = shard(
        pick(args.shard.clone(), file.shard).as_deref(),
        pick(args.shard_count, file.shard_count),
        |name| std::env::var(name).ok(),
    )?;
    let replay_missing = pick(args.replay_missing, file.replay_missing);
    let replay = match pick(args.replay.clone(), file.replay) {
        Some(dir) => Some(ReplayOptions {
            dir,
            missing: replay_missing.unwrap_or(ReplayMissingChoice::Fail),
        }),
        None if replay_missing.is_some() => bail!("--replay-missing only applies with --replay"),
        None => None,
    };
    Ok(EvalOptions {
        episodes,
        limit: pick(args.limit, file.limit),
        categories: pick(args.categories.clone(), file.categories).unwrap_or_default(),
        scenes: pick(args.scenes.clone(), file.scenes).unwrap_or_default(),
        shard,
        agent,
        success_distance_m: pick(args.success_distance, file.success_distance)
            .unwrap_or(defaults.success_distance_m),
        width,
        height,
        noise,
        backends,
        seed: pick(args.seed, file.seed).unwrap_or(defaults.seed),
        concurrency: pick(args.concurrency, file.concurrency),
        max_requests: pick(args.max_requests, file.max_requests),
        max_usd: pick(args.max_usd, file.max_usd),
        prices: pick(args.prices.clone(), file.prices),
        record_answers: switch(args.record_answers, file.record_answers),
        replay,
        out: pick(args.out.clone(), file.out),
        record: on_off(args.record, args.no_record, file.record, file.no_record, "record")?,
        record_depth: switch(args.record_depth, file.record_depth),
        maps: on_off(args.maps, args.no_maps, file.maps, file.no_maps, "maps")?,
        fsync: switch(args.fsync, file.fsync),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_is_given_or_read_from_the_environment_with_its_count() {
        let env = |name: &str| match name {
            "JOB_COMPLETION_INDEX" => Some("2".to_owned()),
            _ => None,
        };
        let given = shard(Some("2/8"), None, env).unwrap();
        assert_eq!(given, Some(Shard { index: 2, count: 8 }));
        assert_eq!(shard(None, None, env).unwrap(), None);
        let auto = shard(Some("auto"), Some(4), env).unwrap();
        assert_eq!(auto, Some(Shard { index: 3, count: 4 }));
        for (value, count) in [(Some("2/8"), Some(8)), (None, Some(8))] {
            let err = shard(value, count, env).unwrap_err().to_string();
            assert_eq!(err, "--shard-count only applies with --shard auto");
        }
        let err = shard(Some("auto"), None, env).unwrap_err().to_string();
        assert!(err.contains("--shard-count N"), "{err}");
        let err = shard(Some("automatic"), None, env).unwrap_err().to_string();
        assert!(err.contains("I/N") && err.contains("or auto"), "{err}");
    }

    /// The options of `rememnav eval FLAGS…` over the config file `toml`.
    fn options_of(flags: &[&str], toml: &str) -> anyhow::Result<EvalOptions> {
        use clap::Parser as _;
        let cli = crate::cli::Cli::try_parse_from(["rememnav", "eval"].iter().chain(flags))?;
        let crate::cli::Command::Eval(args) = cli.command else { panic!("not eval") };
        options_with(&args.run, crate::eval::settings::parse_file(toml)?)
    }

    #[test]
    fn noise_comes_from_the_table_then_the_file_keys_then_the_flags() {
        let toml = "odometry-drift = 0.05\nnoise-seed = 4\n[noise]\nseed = 9\n\
                    [noise.odometry]\nyaw_bias_rad_per_m = 0.01\nxy_std_m_per_sqrt_m = 0.5\n\
                    [noise.depth]\nstd_m_at_1m = 0.02\n";
        let o = options_of(&["--depth-noise", "dropout_fraction=0.1"], toml).unwrap();
        let n = o.noise;
        assert_eq!(n.seed, 4, "the key over the table");
        assert_eq!(n.odometry.xy_std_m_per_sqrt_m, 0.05, "the level over the table's field");
        assert_eq!(n.odometry.yaw_std_rad_per_sqrt_rad, 0.05);
        assert_eq!(n.odometry.yaw_bias_rad_per_m, 0.01, "the table's field the level leaves");
        assert_eq!((n.depth.std_m_at_1m, n.depth.dropout_fraction), (0.02, 0.1));
        let o = options_of(&["--odometry-drift", "0", "--noise-seed", "1"], toml).unwrap();
        assert_eq!(o.noise.odometry.xy_std_m_per_sqrt_m, 0.0, "the flag over the file's key");
        assert_eq!(o.noise.seed, 1);
        assert_eq!(options_of(&[], "").unwrap().noise, rememnav_sim::NoiseConfig::default());
        // Out of bounds: refused when checked, naming the flag, its Python keyword and field.
        let o = options_of(&["--actuation-noise", "theta_std_rad=3"], "").unwrap();
        let err = format!("{:#}", o.validate().unwrap_err());
        assert!(
            err.starts_with("--actuation-noise (Python `actuation_noise`) expects")
                && err.contains("noise.actuation.theta_std_rad")
                && err.contains("3.0"),
            "{err}"
        );
        let err = options_of(&["--depth-noise", "lots"], "").unwrap_err().to_string();
        assert!(err.starts_with("--depth-noise expects"), "{err}");
        let err = options_of(&[], "[noise.depth]\nsigma = 1\n").unwrap_err().to_string();
        assert!(err.contains("noise.depth") && err.contains("sigma"), "{err}");
        let err = options_of(&[], "depth-noise = true\n").unwrap_err().to_string();
        assert!(err.contains("depth-noise"), "{err}");
    }

    #[test]
    fn resolution_is_width_by_height() {
        assert_eq!(parse_resolution("96x72").unwrap(), (96, 72));
        let err = parse_resolution("96").unwrap_err().to_string();
        assert!(err.contains("--resolution") && err.contains("\"96\""), "{err}");
        // The sides' bounds are the simulator's (`SimConfig::validate`), checked with the options.
        assert_eq!(parse_resolution("0x10").unwrap(), (0, 10));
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
        match resolve_backends(&backend_args(None), &file, None) {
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
        let err = resolve_backends(&backend_args(Some("ftp://u:secret@h/v1")), &file, None)
            .map_or_else(|e| format!("{e:#}"), |_| String::new());
        assert!(err.contains("`openai.base_url` (or --vlm-url)"), "{err}");
        assert!(!err.contains("secret"), "{err}");
    }
}
