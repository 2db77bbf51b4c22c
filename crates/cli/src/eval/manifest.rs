//! The run manifest (`config.json`): what produced a run, typed. Resuming a run directory,
//! `eval merge`, `eval compare` and `--replay` read it back as a [`RunManifest`] and compare its
//! sections; a difference is reported by the dotted names of the fields that differ
//! (`agent.max_steps`), and [`RunManifest`]'s `Display` is the one-line protocol stamp that heads
//! every summary.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use anyhow::{Context, bail};
use rememnav_agent::oracle::OracleConfig;
use rememnav_agent::{AgentConfig, BackendInfo};
use rememnav_sim::NoiseConfig;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::choices::{NoiseChoice, ReasonerChoice, ReplayMissingChoice, TaggerChoice};
use super::prices::Price;
use super::shard::Shard;

/// The largest `config.json` read back (bytes): a manifest is a few kilobytes.
pub(crate) const MAX_MANIFEST_BYTES: u64 = 4 << 20;

/// `config.json`: everything that produced a run. All sections but [`RunManifest::run`] (and the
/// build in [`RunManifest::versions`]) must match for a run directory to be resumed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunManifest {
    /// The program that ran.
    pub versions: Versions,
    /// The task and its scoring: what must match for two runs' numbers to be comparable.
    pub protocol: Protocol,
    /// The run seed (the oracles' seed and, with each episode id, each episode's seed).
    pub seed: u64,
    /// Which episodes ran.
    pub episodes: EpisodesSection,
    /// The agent's configuration (its `max_steps` is the protocol's step limit).
    pub agent: AgentConfig,
    /// The reasoner.
    pub reasoner: ReasonerSection,
    /// Recorded answers replayed instead of asking the backends.
    pub answers: AnswersSection,
    /// The tagger (`info` is `None` when semantic grounding is off).
    pub tagger: TaggerSection,
    /// The oracle backends' noise model and configuration.
    pub oracle: OracleSection,
    /// The simulator's settings.
    pub sim: SimSection,
    /// How this invocation ran: may differ between the invocations of one resumed run.
    pub run: RunSection,
}

/// The program that ran.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Versions {
    /// The `rememnav` version.
    pub rememnav: String,
    /// The build.
    pub build: Build,
}

/// The binary's build.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Build {
    /// The version-control revision it was built from (`unknown` outside a git checkout).
    pub git_revision: String,
    /// Whether tracked files had changes (`true`, `false` or `unknown`).
    pub git_dirty: String,
}

impl Build {
    /// This binary's build.
    pub fn current() -> Self {
        Self {
            git_revision: env!("REMEMNAV_GIT_REVISION").to_owned(),
            git_dirty: env!("REMEMNAV_GIT_DIRTY").to_owned(),
        }
    }
}

/// The task and its scoring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protocol {
    /// The task, in words.
    pub task: String,
    /// Success distance (metres, geodesic, to a view point).
    pub success_distance_m: f64,
    /// The step limit: the one of the run (the agent's and the simulator's).
    pub max_steps: u32,
    /// The action space, in words.
    pub action_space: String,
    /// The longest move of one step (metres).
    pub max_move_m: f64,
    /// The agent's body radius (metres).
    pub agent_radius_m: f64,
    /// The agent's body height (metres).
    pub agent_height_m: f64,
    /// The cameras.
    pub camera: CameraProtocol,
}

/// The cameras of the protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraProtocol {
    /// The views, in words.
    pub views: String,
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Horizontal field of view (degrees).
    pub hfov_deg: f64,
    /// Camera height above the floor (metres).
    pub height_m: f64,
    /// Camera pitch (radians, negative looks down).
    pub tilt_rad: f64,
}

/// Which episodes ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodesSection {
    /// Where they come from.
    pub source: SourceSection,
    /// Only the first this-many (after the filters).
    pub limit: Option<usize>,
    /// Only these target categories (empty: all).
    pub categories: Vec<String>,
    /// Only these scenes (empty: all).
    pub scenes: Vec<String>,
    /// Only this shard of the selection.
    pub shard: Option<Shard>,
    /// Episodes this run selected (after the shard).
    pub selected: usize,
    /// The selection before the shard: name, content hash, count.
    pub set: EpisodeSetId,
}

/// Where the episodes come from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum SourceSection {
    /// The built-in houses and episodes.
    Builtin,
    /// An episode file.
    File {
        /// The file.
        path: String,
        /// The directory of its scenes.
        scene_dir: String,
    },
}

/// An episode selection's identity.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeSetId {
    /// `builtin` or the episode file's name.
    pub name: String,
    /// A hash of the selected episodes' JSON, one per line, in order.
    pub hash: String,
    /// How many.
    pub count: usize,
}

/// The reasoner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReasonerSection {
    /// The backend chosen.
    pub choice: ReasonerChoice,
    /// What the backend says it is.
    pub info: BackendInfo,
    /// Hashes of the prompt templates (a VLM reasoner only).
    pub prompt_hashes: Option<BTreeMap<String, String>>,
}

/// Recorded answers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnswersSection {
    /// The run directory replayed (`--replay`), if any.
    pub replay: Option<ReplaySection>,
}

/// A replayed recording.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplaySection {
    /// The recorded run directory.
    pub dir: String,
    /// What a query missing from the recording does.
    pub missing: ReplayMissingChoice,
}

/// The tagger.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaggerSection {
    /// The backend chosen.
    pub choice: TaggerChoice,
    /// What it says it is; `None` when semantic grounding is off.
    pub info: Option<BackendInfo>,
}

/// The oracles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OracleSection {
    /// The noise model chosen.
    pub noise_model: NoiseChoice,
    /// The oracles' configuration.
    pub config: OracleConfig,
}

/// The simulator's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSection {
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Horizontal field of view (radians).
    pub hfov_rad: f64,
    /// Camera height (metres).
    pub camera_height_m: f64,
    /// Camera pitch (radians).
    pub camera_tilt_rad: f64,
    /// Success distance (metres).
    pub success_distance_m: f64,
    /// The step limit (the protocol's).
    pub max_steps: u32,
    /// Whether observations carry the privileged semantic channel.
    pub privileged: bool,
    /// The noise models (all zero: off); their streams are seeded with `noise.seed` mixed with
    /// the run seed. Absent in manifests written before noise models existed (off).
    #[serde(default)]
    pub noise: NoiseConfig,
}

/// How an invocation ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(clippy::struct_excessive_bools, reason = "the file's switches, one field each")]
pub struct RunSection {
    /// Episodes in flight.
    pub concurrency: usize,
    /// The request budget (`--max-requests`).
    pub max_requests: Option<u64>,
    /// The cost budget (`--max-usd`).
    pub max_usd: Option<f64>,
    /// The prices used for costs.
    pub prices: PricesSection,
    /// Whether exchanges were logged to `answers.jsonl`.
    pub record_answers: bool,
    /// Whether results were synced to disk line by line.
    pub fsync: bool,
    /// Whether MCAP recordings were written.
    pub record: bool,
    /// Whether recordings hold each view's depth and the final view's navigability mask.
    #[serde(default)]
    pub record_depth: bool,
    /// Whether maps were drawn.
    pub maps: bool,
    /// Where the episodes ran (one process, or a cluster). Missing in the files of earlier
    /// versions, which all ran in one process.
    #[serde(default)]
    pub execution: ExecutionSection,
}

/// Where a run's episodes ran: one process (`rememnav eval`, `rememnav.evaluate`) or the
/// workers of a cluster (`rememnav.ray.evaluate`). Leaves out nothing a result depends on: a run
/// resumes, merges and compares across engines.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExecutionSection {
    /// `local` (one process) or `ray`.
    pub engine: String,
    /// Processes that ran episodes (1 for `local`).
    pub workers: usize,
    /// The hosts the workers ran on (a cluster run).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hosts: Vec<String>,
    /// Episodes per task (a cluster run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chunk_episodes: Option<usize>,
    /// How often a failed task is tried again (a cluster run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_task_retries: Option<u32>,
    /// The VLM servers the workers were given, without credentials.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vlm_urls: Vec<String>,
    /// The RAM servers the workers were given, without credentials.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ram_urls: Vec<String>,
    /// How servers were assigned to workers (`one` for all, `round-robin`, `node`, `template`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub url_assignment: Option<String>,
}

impl ExecutionSection {
    /// The largest section JSON [`ExecutionSection::from_json`] reads.
    pub const MAX_JSON_BYTES: usize = 1 << 20;

    /// The section from JSON (what an engine gives the driver), at most
    /// [`ExecutionSection::MAX_JSON_BYTES`].
    ///
    /// # Errors
    /// A text too long, not JSON, or with an unknown or mistyped field (named by its path).
    pub fn from_json(text: &str) -> anyhow::Result<Self> {
        super::options::bounded_json(text, "execution", Self::MAX_JSON_BYTES)
    }
}

impl Default for ExecutionSection {
    /// One process.
    fn default() -> Self {
        Self {
            engine: "local".to_owned(),
            workers: 1,
            hosts: Vec::new(),
            chunk_episodes: None,
            max_task_retries: None,
            vlm_urls: Vec::new(),
            ram_urls: Vec::new(),
            url_assignment: None,
        }
    }
}

/// The prices used for costs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PricesSection {
    /// The day the price table was read.
    pub date: String,
    /// The VLM's price (USD per million tokens), if the table has it.
    pub model_price_usd_per_mtok: Option<Price>,
}

/// Which fields a comparison leaves out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scope {
    /// Resume and replay: everything but `run` and `versions.build`.
    Resume,
    /// `eval merge`: as [`Scope::Resume`], and the shard and its selection count.
    Shards,
    /// `eval compare`: the protocol, the simulator settings but the privileged channel, the
    /// episode set's hash and count.
    Pairing,
}

impl RunManifest {
    /// Reads `dir/config.json`.
    ///
    /// # Errors
    /// When the file is missing, larger than 4 MiB, not JSON, or not a
    /// manifest of this version (naming the field).
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        use std::io::Read as _;
        let file =
            std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
        let mut text = String::new();
        file.take(MAX_MANIFEST_BYTES + 1)
            .read_to_string(&mut text)
            .with_context(|| format!("reading {} (it must be UTF-8 text)", path.display()))?;
        if text.len() as u64 > MAX_MANIFEST_BYTES {
            bail!("{} is larger than {MAX_MANIFEST_BYTES} bytes", path.display());
        }
        Self::parse(&text).with_context(|| format!("in {}", path.display()))
    }

    /// Parses a manifest's text.
    ///
    /// # Errors
    /// When it is not JSON, or a field is missing, unknown or of the wrong type (naming its
    /// dotted path): a manifest written by another version of rememnav, or not one at all.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        let de = &mut serde_json::Deserializer::from_str(text);
        serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            anyhow::anyhow!(
                "not a run manifest of rememnav {}: `{path}`: {}",
                env!("CARGO_PKG_VERSION"),
                e.inner()
            )
        })
    }

    /// The dotted names of the fields that differ from `other`'s in `scope`, in field order.
    pub(crate) fn differences(&self, other: &Self, scope: Scope) -> Vec<String> {
        let (a, b) = (self.scoped(scope), other.scoped(scope));
        let mut out = Vec::new();
        if scope == Scope::Pairing {
            section(&mut out, "protocol", &a.protocol, &b.protocol);
            section(&mut out, "sim", &a.sim, &b.sim);
            section(&mut out, "episodes.set.hash", &a.episodes.set.hash, &b.episodes.set.hash);
            section(&mut out, "episodes.set.count", &a.episodes.set.count, &b.episodes.set.count);
            return out;
        }
        section(&mut out, "versions.rememnav", &a.versions.rememnav, &b.versions.rememnav);
        section(&mut out, "protocol", &a.protocol, &b.protocol);
        section(&mut out, "seed", &a.seed, &b.seed);
        section(&mut out, "episodes", &a.episodes, &b.episodes);
        section(&mut out, "agent", &a.agent, &b.agent);
        section(&mut out, "reasoner", &a.reasoner, &b.reasoner);
        section(&mut out, "answers", &a.answers, &b.answers);
        section(&mut out, "tagger", &a.tagger, &b.tagger);
        section(&mut out, "oracle", &a.oracle, &b.oracle);
        section(&mut out, "sim", &a.sim, &b.sim);
        out
    }

    /// The manifest with what `scope` leaves out set to fixed values.
    fn scoped(&self, scope: Scope) -> Self {
        let mut m = self.clone();
        if scope == Scope::Shards {
            m.episodes.shard = None;
            m.episodes.selected = 0;
        }
        if scope == Scope::Pairing {
            m.sim.privileged = true;
            // The same episodes with and without noise pair: what the noise costs.
            m.sim.noise = NoiseConfig::default();
        }
        m
    }

    /// The value of a dotted field (`protocol.max_steps`) as JSON text, for a message.
    pub(crate) fn value_at(&self, dotted: &str) -> String {
        let value = serde_json::to_value(self).unwrap_or(Value::Null);
        let pointer: String = dotted.split('.').flat_map(|k| ["/", k]).collect();
        value.pointer(&pointer).map_or_else(|| "nothing".to_owned(), ToString::to_string)
    }
}

/// Pushes the dotted names of the leaves that differ between two typed values of one section:
/// compared typed first, named through their serde form.
fn section<T: Serialize + PartialEq>(out: &mut Vec<String>, name: &str, a: &T, b: &T) {
    if a == b {
        return;
    }
    let (va, vb) = (serde_json::to_value(a), serde_json::to_value(b));
    let before = out.len();
    if let (Ok(va), Ok(vb)) = (&va, &vb) {
        leaves(name, Some(va), Some(vb), out);
    }
    // Equal serde forms of unequal values (a NaN): name the section itself.
    if out.len() == before {
        out.push(name.to_owned());
    }
}

fn leaves(prefix: &str, a: Option<&Value>, b: Option<&Value>, out: &mut Vec<String>) {
    match (a, b) {
        (Some(Value::Object(x)), Some(Value::Object(y))) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                leaves(&format!("{prefix}.{k}"), x.get(k), y.get(k), out);
            }
        }
        (a, b) if a != b => out.push(prefix.to_owned()),
        _ => {}
    }
}

/// The one-line protocol stamp that heads the printed summary.
impl fmt::Display for RunManifest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = &self.protocol;
        write!(
            f,
            "protocol: {} episodes of {} ({}), success ≤ {} m geodesic, {} steps, {}×{} views \
             HFOV {:.0}°, reasoner {} {}, tagger {}, rememnav {} ({})",
            self.episodes.selected,
            self.episodes.set.name,
            self.episodes.set.hash,
            p.success_distance_m,
            p.max_steps,
            p.camera.width,
            p.camera.height,
            p.camera.hfov_deg,
            self.reasoner.info.kind,
            self.reasoner.info.model,
            self.tagger.info.as_ref().map_or("none", |i| i.kind.as_str()),
            self.versions.rememnav,
            self.versions.build.git_revision.chars().take(12).collect::<String>(),
        )?;
        // A noisy run says so where its numbers are printed.
        let noise = &self.sim.noise;
        for model in super::NoiseModel::ALL {
            if model.is_active(noise) {
                write!(f, ", {} {}", model.key(), model.describe(noise))?;
            }
        }
        if noise.is_active() {
            write!(f, " (noise seed {})", noise.seed)?;
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A manifest of a small built-in run, as `rememnav eval --limit 2` writes it.
    pub(crate) fn sample() -> RunManifest {
        let info = BackendInfo {
            kind: "oracle".into(),
            model: "oracle/default".into(),
            settings: serde_json::json!({"seed": 0}),
        };
        RunManifest {
            versions: Versions {
                rememnav: "0.1.0".into(),
                build: Build { git_revision: "0123456789abcdef".into(), git_dirty: "false".into() },
            },
            protocol: Protocol {
                task: "ObjectNav".into(),
                success_distance_m: 1.0,
                max_steps: 40,
                action_space: "polar".into(),
                max_move_m: 1.7,
                agent_radius_m: 0.18,
                agent_height_m: 0.88,
                camera: CameraProtocol {
                    views: "6".into(),
                    width: 640,
                    height: 480,
                    hfov_deg: 79.0,
                    height_m: 0.88,
                    tilt_rad: -0.25,
                },
            },
            seed: 0,
            episodes: EpisodesSection {
                source: SourceSection::Builtin,
                limit: Some(2),
                categories: vec![],
                scenes: vec![],
                shard: None,
                selected: 2,
                set: EpisodeSetId { name: "builtin".into(), hash: "abc".into(), count: 2 },
            },
            agent: AgentConfig::default(),
            reasoner: ReasonerSection {
                choice: ReasonerChoice::Oracle,
                info: info.clone(),
                prompt_hashes: None,
            },
            answers: AnswersSection { replay: None },
            tagger: TaggerSection { choice: TaggerChoice::Oracle, info: Some(info) },
            oracle: OracleSection {
                noise_model: NoiseChoice::Default,
                config: OracleConfig::with_seed(0),
            },
            sim: SimSection {
                width: 640,
                height: 480,
                hfov_rad: 79f64.to_radians(),
                camera_height_m: 0.88,
                camera_tilt_rad: -0.25,
                success_distance_m: 1.0,
                max_steps: 40,
                privileged: true,
                noise: NoiseConfig::default(),
            },
            run: RunSection {
                concurrency: 2,
                max_requests: None,
                max_usd: None,
                prices: PricesSection { date: "2026-12-01".into(), model_price_usd_per_mtok: None },
                record_answers: false,
                fsync: false,
                record: true,
                record_depth: false,
                maps: true,
                execution: ExecutionSection::default(),
            },
        }
    }

    #[test]
    fn a_manifest_round_trips_through_its_json() {
        let m = sample();
        let text = serde_json::to_string_pretty(&m).unwrap();
        assert_eq!(RunManifest::parse(&text).unwrap(), m);
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["episodes"]["source"], serde_json::json!({"kind": "builtin"}));
        assert_eq!(v["reasoner"]["choice"], "oracle");
    }

    #[test]
    fn an_unknown_or_missing_field_is_named() {
        let mut v = serde_json::to_value(sample()).unwrap();
        v["agent"]["max_stepz"] = 3.into();
        let err = RunManifest::parse(&v.to_string()).unwrap_err().to_string();
        assert!(err.contains("`agent.max_stepz`: unknown field"), "{err}");
        let mut v = serde_json::to_value(sample()).unwrap();
        v["protocol"].as_object_mut().unwrap().remove("max_steps");
        let err = RunManifest::parse(&v.to_string()).unwrap_err().to_string();
        assert!(err.contains("`protocol`") && err.contains("max_steps"), "{err}");
        assert!(RunManifest::parse("[1, 2]").is_err());
    }

    #[test]
    fn differences_name_the_fields_and_skip_what_the_scope_leaves_out() {
        let a = sample();
        let mut b = a.clone();
        assert!(a.differences(&b, Scope::Resume).is_empty());
        b.agent.max_steps = 20;
        b.protocol.max_steps = 20;
        b.run.concurrency = 7;
        b.versions.build.git_revision = "other".into();
        assert_eq!(
            a.differences(&b, Scope::Resume),
            ["protocol.max_steps", "agent.max_steps"].map(str::to_owned)
        );
        let mut s = a.clone();
        s.episodes.shard = Some(Shard { index: 2, count: 3 });
        s.episodes.selected = 1;
        assert_eq!(
            a.differences(&s, Scope::Resume),
            ["episodes.selected", "episodes.shard"].map(str::to_owned)
        );
        assert!(a.differences(&s, Scope::Shards).is_empty());
        // Pairing: the backends and the seed may differ, the privileged channel too.
        let mut p = a.clone();
        p.seed = 9;
        p.sim.privileged = false;
        p.reasoner.info.model = "qwen".into();
        assert!(a.differences(&p, Scope::Pairing).is_empty());
        p.episodes.set.hash = "def".into();
        p.sim.success_distance_m = 0.1;
        assert_eq!(
            a.differences(&p, Scope::Pairing),
            ["sim.success_distance_m", "episodes.set.hash"].map(str::to_owned)
        );
        assert_eq!(p.value_at("sim.success_distance_m"), "0.1");
        assert_eq!(p.value_at("sim.nothing_here"), "nothing");
    }

    #[test]
    fn the_protocol_stamp_names_the_protocol_the_backends_and_the_build() {
        assert_eq!(
            sample().to_string(),
            "protocol: 2 episodes of builtin (abc), success ≤ 1 m geodesic, 40 steps, 640×480 \
             views HFOV 79°, reasoner oracle oracle/default, tagger oracle, rememnav 0.1.0 \
             (0123456789ab)"
        );
    }
}
