//! The backends and modes an evaluation chooses between (the values of `--reasoner`,
//! `--tagger`, `--oracle-noise`, `--structured-output`, `--replay-missing`).

use rememnav_agent::oracle::OracleNoise;

/// The reasoner behind the four queries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum ReasonerChoice {
    /// Answers from the simulator's privileged semantic channel with a seeded noise model.
    Oracle,
    /// A VLM behind an OpenAI-compatible chat-completions server (vLLM, SGLang, Ollama,
    /// Gemini, OpenAI): `--vlm-url`, `--vlm-model`, `--api-key-env`.
    #[cfg_attr(feature = "cli", value(name = "openai"))]
    #[serde(rename = "openai")]
    OpenAi,
}

/// The per-view tagger used for semantic grounding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum TaggerChoice {
    /// RAM-like tags from the privileged semantic channel.
    Oracle,
    /// A Recognize Anything service (`POST {--ram-url}/tag`, see docs/backends.md).
    Ram,
    /// No tagger (switches semantic grounding off).
    None,
}

/// How the VLM's answer format is enforced (servers differ, see docs/backends.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub(crate) enum StructuredOutputChoice {
    /// A strict JSON schema per query (vLLM, SGLang, Ollama, OpenAI).
    #[cfg_attr(feature = "cli", value(name = "json_schema"))]
    JsonSchema,
    /// JSON mode (the prompt names the fields).
    #[cfg_attr(feature = "cli", value(name = "json_object"))]
    JsonObject,
    /// No `response_format`; the prompt asks for JSON and parsing is tolerant.
    None,
}

/// What replay does with a query that is not in the recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum ReplayMissingChoice {
    /// The episode ends with an error naming what differs.
    Fail,
    /// Ask the live backend (`--reasoner`, `--tagger`).
    Live,
}

/// The oracle's noise model (a preset of [`OracleNoise`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum NoiseChoice {
    /// The documented "look-alike" noise model.
    Default,
    /// A perfect oracle.
    None,
    /// A harsher model: more misses, look-alike claims and wrong tags, more strongly
    /// correlated errors, a hotter direction softmax.
    Hard,
}

impl NoiseChoice {
    /// Every preset.
    pub const ALL: [Self; 3] = [Self::Default, Self::None, Self::Hard];

    /// The oracle noise model of this preset.
    pub fn noise(self) -> OracleNoise {
        match self {
            Self::Default => OracleNoise::default(),
            Self::None => OracleNoise::none(),
            Self::Hard => OracleNoise::hard(),
        }
    }

    /// The preset whose noise model is `noise` (`None`: custom settings).
    pub fn of(noise: &OracleNoise) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.noise() == *noise)
    }
}
