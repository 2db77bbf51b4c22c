//! Oracle backends: the [`crate::Reasoner`] and [`crate::Tagger`] answered from the
//! observation's privileged semantic channel with a seeded, documented noise model, so that the
//! whole loop runs without a GPU or a network.
//!
//! * [`OracleConfig`] / [`OracleNoise`]: the seed and the noise model ([`OracleNoise::none`] is
//!   a perfect oracle, the default the "look-alike" model).
//! * [`OracleReasoner`]: navigate, correct, verify and `select_action`.
//! * [`OracleTagger`]: RAM-like tags per view.
//!
//! Answers are a pure function of (seed, episode seed, step, query, the observation): the same
//! query gives bit-identical answers whatever ran before. Results carry the settings through
//! [`crate::BackendInfo`] (`kind` `"oracle"`): an oracle's numbers are not VLM results.

mod config;
mod noise;
mod priors;
mod reasoner;
mod scene;
mod tagger;
#[cfg(test)]
mod tests;

pub use config::{OracleConfig, OracleNoise};
pub use reasoner::OracleReasoner;
pub use tagger::OracleTagger;
