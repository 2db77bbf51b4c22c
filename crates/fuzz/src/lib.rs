//! Fuzzing on stable Rust for every rememnav parser that faces the network or a file.
//!
//! No nightly toolchain (and so no libFuzzer or sanitizers) is assumed: a [`Target`] is a plain
//! function of bytes, and [`fuzz`] drives it with a seeded mutation engine ([`Mutator`]) over the
//! target's own seed inputs, catching panics. The same targets run under cargo-fuzz from `fuzz/`
//! at the repository root for those who have nightly.
//!
//! A target returns `Err` when a property it checks is broken (a differential mismatch, a round
//! trip that changes the value); a panic (including an arithmetic overflow, since the `fuzz`
//! profile keeps overflow checks on) is a crash. Both are failures.

mod driver;
mod mutate;
pub mod targets;

pub use driver::{Failure, Report, fuzz, replay, run_one};
pub use mutate::Mutator;

/// One fuzz target.
#[derive(Clone, Copy)]
pub struct Target {
    /// Its name on the command line (`scripts/fuzz multipart`).
    pub name: &'static str,
    /// What it feeds and what it checks, one line.
    pub about: &'static str,
    /// Runs one input: `Err` names a broken property; a panic is a crash.
    pub run: fn(&[u8]) -> Result<(), String>,
    /// Valid inputs the mutations start from (a corpus in code: the targets' inputs are
    /// structured, and random bytes alone rarely get past a parser's first check).
    pub seeds: fn() -> Vec<Vec<u8>>,
    /// The longest input generated, bytes.
    pub max_len: usize,
    /// Cases `cargo test` runs (a debug build; expensive targets run fewer).
    pub test_cases: u64,
}

impl std::fmt::Debug for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Target").field("name", &self.name).finish_non_exhaustive()
    }
}

/// Every target, in a fixed order.
pub fn all() -> Vec<&'static Target> {
    targets::ALL.iter().flat_map(|group| group.iter()).collect()
}

/// The target called `name`.
pub fn find(name: &str) -> Option<&'static Target> {
    all().into_iter().find(|t| t.name == name)
}
