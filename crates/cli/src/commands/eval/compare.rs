//! `rememnav eval compare RUN_A RUN_B`: paired differences B − A of two runs on one episode set.
//!
//! What must match: the protocol (the `protocol` section of `config.json`: success distance,
//! step limit, action space, camera, agent body; and the simulator settings but the privileged
//! channel the backends choose) and the episode set (its content hash and count, and exactly the
//! same episode ids in both `episodes.jsonl`, each with the same scene and category). What may
//! differ: everything else (backends, module switches, agent options, seed, build), which is
//! what a comparison is for.
//!
//! Episodes whose latest line in either run is an error or was cut short by a budget are left out
//! of the pairing and counted (`excluded`), never silently: a paired difference needs a result on
//! both sides. The statistics are in [`super::stats`] and `docs/evaluation.md`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::bail;
use serde::{Deserialize, Serialize};

use super::print_stdout;
use crate::cli::EvalCompareArgs;
use crate::eval::lock::lock_run_dirs;
use crate::eval::manifest::{RunManifest, Scope};
use crate::eval::results::{EpisodeLine, StopReason, read_lines};
use crate::eval::stats::{self, Interval};
use crate::eval::{CONFIG_FILE, EPISODES_FILE};

/// Episode ids shown in a refusal naming differing episode sets.
const SHOWN_IDS: usize = 5;

/// A run directory, read: its configuration and the latest line of each episode.
pub(super) struct RunDir {
    /// The directory as given.
    pub dir: PathBuf,
    /// `config.json`.
    pub manifest: RunManifest,
    /// The latest line of each episode (as a resume counts them), by id.
    pub lines: BTreeMap<String, EpisodeLine>,
}

impl RunDir {
    /// Reads the run directory `dir`: `config.json` and `episodes.jsonl`.
    ///
    /// # Errors
    /// When `dir` has no `config.json`, or either file cannot be read or parsed (naming it).
    pub(super) fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = dir.join(CONFIG_FILE);
        if !path.is_file() {
            bail!("{} is not a run directory: it has no {CONFIG_FILE}", dir.display());
        }
        let manifest = RunManifest::read(&path)?;
        let mut lines = BTreeMap::new();
        for line in read_lines(&dir.join(EPISODES_FILE))? {
            lines.insert(line.episode_id.clone(), line);
        }
        Ok(Self { dir: dir.to_path_buf(), manifest, lines })
    }
}

/// `n (a, b, c, …)`; `0` for none.
fn some_ids(ids: &[&String]) -> String {
    if ids.is_empty() {
        return "0".to_owned();
    }
    let shown: Vec<String> = ids.iter().take(SHOWN_IDS).map(|id| format!("{id:?}")).collect();
    let more = if ids.len() > SHOWN_IDS { ", …" } else { "" };
    format!("{} ({}{more})", ids.len(), shown.join(", "))
}

/// Checks that `a` and `b` may be paired: the same protocol and the same episode set.
///
/// # Errors
/// Naming what differs: the protocol keys and their values, or how many episode ids are only in
/// A and only in B (with a few of them), or an episode whose scene or category differs.
pub(super) fn check_comparable(a: &RunDir, b: &RunDir) -> anyhow::Result<()> {
    let (ca, cb) = (&a.manifest, &b.manifest);
    let differing = ca.differences(cb, Scope::Pairing);
    let protocol: Vec<String> = differing
        .iter()
        .filter(|k| !k.starts_with("episodes."))
        .map(|k| format!("{k}: {} in A, {} in B", ca.value_at(k), cb.value_at(k)))
        .collect();
    if !protocol.is_empty() {
        bail!(
            "the runs have different protocols, so their episodes cannot be paired ({}): A {}, \
             B {}",
            protocol.join("; "),
            a.dir.display(),
            b.dir.display()
        );
    }
    let only_a: Vec<&String> = a.lines.keys().filter(|id| !b.lines.contains_key(*id)).collect();
    let only_b: Vec<&String> = b.lines.keys().filter(|id| !a.lines.contains_key(*id)).collect();
    let set_differs = !differing.is_empty();
    if set_differs || !only_a.is_empty() || !only_b.is_empty() {
        let why = if set_differs {
            format!(
                "the episode sets differ (set hash {} with {} episodes in A, {} with {} in B)",
                ca.value_at("episodes.set.hash"),
                ca.value_at("episodes.set.count"),
                cb.value_at("episodes.set.hash"),
                cb.value_at("episodes.set.count"),
            )
        } else {
            "the runs hold different episodes (is one of them unfinished? resume it first)"
                .to_owned()
        };
        bail!(
            "{why}: episodes only in A: {}, only in B: {}: A {}, B {}",
            some_ids(&only_a),
            some_ids(&only_b),
            a.dir.display(),
            b.dir.display()
        );
    }
    for (id, la) in &a.lines {
        if let Some(lb) = b.lines.get(id)
            && (la.scene_id != lb.scene_id || la.object_category != lb.object_category)
        {
            bail!(
                "episode {id:?} differs between the runs: scene {:?} and category {:?} in A, \
                 scene {:?} and category {:?} in B: A {}, B {}",
                la.scene_id,
                la.object_category,
                lb.scene_id,
                lb.object_category,
                a.dir.display(),
                b.dir.display()
            );
        }
    }
    Ok(())
}

/// SR, SPL and SoftSPL of one run over the paired episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Rates {
    pub sr: f64,
    pub spl: f64,
    pub soft_spl: f64,
}

/// Mean paired differences B − A with their 95% paired-bootstrap intervals (`null` without
/// paired episodes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Differences {
    pub sr: f64,
    pub sr_ci95: Option<Interval>,
    pub spl: f64,
    pub spl_ci95: Option<Interval>,
    pub soft_spl: f64,
    pub soft_spl_ci95: Option<Interval>,
}

/// The comparison of one group of paired episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct PairedRow {
    /// Paired episodes.
    pub episodes: usize,
    pub a: Rates,
    pub b: Rates,
    /// B − A.
    pub diff: Differences,
    /// Episodes A solved and B did not (McNemar's `b`).
    pub only_a_success: usize,
    /// Episodes B solved and A did not (McNemar's `c`).
    pub only_b_success: usize,
    /// McNemar's exact two-sided p-value for SR (1 without discordant pairs).
    pub mcnemar_p: f64,
}

impl PairedRow {
    /// The row of `pairs` (A's line, B's line), in episode order.
    fn of(pairs: &[(&EpisodeLine, &EpisodeLine)]) -> Self {
        let column = |f: &dyn Fn(&EpisodeLine) -> f64| -> (Vec<f64>, Vec<f64>, Vec<f64>) {
            let a: Vec<f64> = pairs.iter().map(|(a, _)| f(a)).collect();
            let b: Vec<f64> = pairs.iter().map(|(_, b)| f(b)).collect();
            let d: Vec<f64> = pairs.iter().map(|(a, b)| f(b) - f(a)).collect();
            (a, b, d)
        };
        let (sr_a, sr_b, sr_d) = column(&|l| if l.success { 1.0 } else { 0.0 });
        let (spl_a, spl_b, spl_d) = column(&|l| l.spl);
        let (soft_a, soft_b, soft_d) = column(&|l| l.soft_spl);
        let ci = stats::bootstrap_means(&[&sr_d, &spl_d, &soft_d], stats::BOOTSTRAP_SEED);
        let only_a = pairs.iter().filter(|(a, b)| a.success && !b.success).count();
        let only_b = pairs.iter().filter(|(a, b)| !a.success && b.success).count();
        Self {
            episodes: pairs.len(),
            a: Rates {
                sr: stats::mean(&sr_a),
                spl: stats::mean(&spl_a),
                soft_spl: stats::mean(&soft_a),
            },
            b: Rates {
                sr: stats::mean(&sr_b),
                spl: stats::mean(&spl_b),
                soft_spl: stats::mean(&soft_b),
            },
            diff: Differences {
                sr: stats::mean(&sr_d),
                sr_ci95: ci[0],
                spl: stats::mean(&spl_d),
                spl_ci95: ci[1],
                soft_spl: stats::mean(&soft_d),
                soft_spl_ci95: ci[2],
            },
            only_a_success: only_a,
            only_b_success: only_b,
            mcnemar_p: stats::mcnemar_exact(only_a as u64, only_b as u64),
        }
    }
}

/// A per-category row of a comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct CategoryPairedRow {
    pub category: String,
    #[serde(flatten)]
    pub row: PairedRow,
}

/// One side of a comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Side {
    /// The run directory.
    pub dir: String,
    /// Its protocol stamp (backends included).
    pub protocol: String,
    /// Its run seed.
    pub seed: Option<u64>,
    /// Episodes whose latest line is an error: left out of the pairing.
    pub errored: usize,
    /// Episodes a budget cut short: left out of the pairing.
    pub budget_cut: usize,
}

/// The bootstrap's settings, for reproducing the intervals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Bootstrap {
    pub resamples: usize,
    pub seed: u64,
}

impl Bootstrap {
    /// The settings every interval of this module uses.
    pub(super) fn used() -> Self {
        Self { resamples: stats::BOOTSTRAP_RESAMPLES, seed: stats::BOOTSTRAP_SEED }
    }
}

/// The output of `eval compare`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Comparison {
    pub a: Side,
    pub b: Side,
    /// Episodes left out because either run has no result for them (an error or a budget cut).
    pub excluded: usize,
    pub bootstrap: Bootstrap,
    /// Over every paired episode.
    pub overall: PairedRow,
    pub per_category: Vec<CategoryPairedRow>,
}

/// Whether a line has a navigation result (not an error, not cut by a budget).
fn scored(l: &EpisodeLine) -> bool {
    l.error.is_none() && !matches!(l.stop_reason, StopReason::Error | StopReason::Budget)
}

fn side(run: &RunDir) -> Side {
    let errored =
        run.lines.values().filter(|l| l.stop_reason != StopReason::Budget && !scored(l)).count();
    Side {
        dir: run.dir.display().to_string(),
        protocol: run.manifest.to_string(),
        seed: Some(run.manifest.seed),
        errored,
        budget_cut: run.lines.values().filter(|l| l.stop_reason == StopReason::Budget).count(),
    }
}

/// The paired comparison of two runs that [`check_comparable`] accepted.
pub(super) fn compare(a: &RunDir, b: &RunDir) -> Comparison {
    let mut pairs: Vec<(&EpisodeLine, &EpisodeLine)> = Vec::new();
    let mut excluded = 0;
    for (id, la) in &a.lines {
        match b.lines.get(id) {
            Some(lb) if scored(la) && scored(lb) => pairs.push((la, lb)),
            _ => excluded += 1,
        }
    }
    // Episode order (A's), so that the bootstrap sees the same sequence whatever the ids.
    pairs.sort_by(|(x, _), (y, _)| {
        x.index.cmp(&y.index).then_with(|| x.episode_id.cmp(&y.episode_id))
    });
    let mut by_category: BTreeMap<&str, Vec<(&EpisodeLine, &EpisodeLine)>> = BTreeMap::new();
    for &(la, lb) in &pairs {
        by_category.entry(la.object_category.as_str()).or_default().push((la, lb));
    }
    Comparison {
        a: side(a),
        b: side(b),
        excluded,
        bootstrap: Bootstrap::used(),
        overall: PairedRow::of(&pairs),
        per_category: by_category
            .into_iter()
            .map(|(c, p)| CategoryPairedRow { category: c.to_owned(), row: PairedRow::of(&p) })
            .collect(),
    }
}

/// `+0.250 [-0.250, +0.750]`; the value alone without an interval.
pub(super) fn diff_with_ci(value: f64, ci: Option<Interval>) -> String {
    match ci {
        Some([low, high]) => format!("{value:+.3} [{low:+.3}, {high:+.3}]"),
        None => format!("{value:+.3}"),
    }
}

/// A p-value: four decimals, or scientific below 0.0001.
pub(super) fn p_value(p: f64) -> String {
    if p < 1e-4 { format!("{p:.2e}") } else { format!("{p:.4}") }
}

fn table(c: &Comparison) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    for (name, s) in [("A", &c.a), ("B", &c.b)] {
        let seed = s.seed.map_or_else(|| "?".to_owned(), |x| x.to_string());
        let _ = writeln!(out, "{name}: {} (seed {seed})", s.dir);
        let _ = writeln!(out, "   {}", s.protocol);
    }
    let _ = writeln!(
        out,
        "paired episodes {}; excluded {} (no result in A or B: {} errors and {} budget cuts in A, \
         {} and {} in B)",
        c.overall.episodes, c.excluded, c.a.errored, c.a.budget_cut, c.b.errored, c.b.budget_cut
    );
    let _ = writeln!(
        out,
        "differences B − A, 95% paired bootstrap ({} resamples); McNemar exact test for SR",
        c.bootstrap.resamples
    );
    let _ = writeln!(out);
    let header = format!(
        "{:<16} {:>8} {:>6} {:>6} {:>25} {:>6} {:>6} {:>25} {:>25} {:>5} {:>5} {:>10}",
        "category",
        "episodes",
        "SR A",
        "SR B",
        "ΔSR [95% CI]",
        "SPL A",
        "SPL B",
        "ΔSPL [95% CI]",
        "ΔSoftSPL [95% CI]",
        "A+B−",
        "A−B+",
        "McNemar p"
    );
    let _ = writeln!(out, "{}", header.trim_end());
    let rows = std::iter::once(("all", &c.overall))
        .chain(c.per_category.iter().map(|r| (r.category.as_str(), &r.row)));
    for (name, r) in rows {
        let _ = writeln!(
            out,
            "{:<16} {:>8} {:>6.3} {:>6.3} {:>25} {:>6.3} {:>6.3} {:>25} {:>25} {:>5} {:>5} {:>10}",
            name,
            r.episodes,
            r.a.sr,
            r.b.sr,
            diff_with_ci(r.diff.sr, r.diff.sr_ci95),
            r.a.spl,
            r.b.spl,
            diff_with_ci(r.diff.spl, r.diff.spl_ci95),
            diff_with_ci(r.diff.soft_spl, r.diff.soft_spl_ci95),
            r.only_a_success,
            r.only_b_success,
            p_value(r.mcnemar_p)
        );
    }
    out
}

/// `rememnav eval compare`.
pub(super) fn run(args: &EvalCompareArgs) -> anyhow::Result<()> {
    let _locks = lock_run_dirs(&[&args.a, &args.b], "eval compare")?;
    let a = RunDir::read(&args.a)?;
    let b = RunDir::read(&args.b)?;
    check_comparable(&a, &b)?;
    let comparison = compare(&a, &b);
    if args.json {
        print_stdout(&format!("{}\n", serde_json::to_string_pretty(&comparison)?))
    } else {
        print_stdout(&table(&comparison))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(id: &str, index: usize, category: &str, success: bool, spl: f64) -> EpisodeLine {
        let text = include_str!("../../../../fuzz/src/targets/eval_seeds/success.json");
        let mut l: EpisodeLine = serde_json::from_str(text).unwrap();
        l.episode_id = id.to_owned();
        l.index = index;
        l.object_category = category.to_owned();
        l.success = success;
        l.spl = spl;
        l.soft_spl = spl;
        l
    }

    fn run_of(lines: Vec<EpisodeLine>) -> RunDir {
        RunDir {
            dir: PathBuf::from("r"),
            manifest: crate::eval::manifest::tests::sample(),
            lines: lines.into_iter().map(|l| (l.episode_id.clone(), l)).collect(),
        }
    }

    #[test]
    fn discordant_pairs_and_differences_by_hand() {
        let a = run_of(vec![
            line("e0", 0, "bed", true, 0.5),
            line("e1", 1, "bed", false, 0.0),
            line("e2", 2, "chair", true, 1.0),
        ]);
        let b = run_of(vec![
            line("e0", 0, "bed", false, 0.0),
            line("e1", 1, "bed", true, 0.4),
            line("e2", 2, "chair", true, 0.7),
        ]);
        check_comparable(&a, &b).unwrap();
        let c = compare(&a, &b);
        let r = &c.overall;
        assert_eq!((r.episodes, r.only_a_success, r.only_b_success, r.mcnemar_p), (3, 1, 1, 1.0));
        assert_eq!(r.diff.sr, 0.0);
        // (−0.5 + 0.4 − 0.3) / 3.
        assert!((r.diff.spl - (-0.4 / 3.0)).abs() < 1e-12, "{}", r.diff.spl);
        let [lo, hi] = r.diff.spl_ci95.unwrap();
        assert!(lo <= r.diff.spl && r.diff.spl <= hi, "{lo} {hi}");
        assert!(lo >= -0.5 - 1e-12 && hi <= 0.4 + 1e-12, "{lo} {hi}");
        assert_eq!(c.per_category.len(), 2);
        assert_eq!(c.per_category[1].row.diff.sr, 0.0);
        assert!(table(&c).contains("ΔSR [95% CI]"), "{}", table(&c));
    }

    #[test]
    fn a_run_against_itself_differs_by_exactly_zero() {
        let a = run_of(vec![line("e0", 0, "bed", true, 0.5), line("e1", 1, "bed", false, 0.0)]);
        let c = compare(&a, &a);
        let d = &c.overall.diff;
        assert_eq!((d.sr, d.spl, d.soft_spl), (0.0, 0.0, 0.0));
        assert_eq!(d.sr_ci95, Some([0.0, 0.0]));
        assert_eq!(c.overall.mcnemar_p, 1.0);
    }

    #[test]
    fn errored_episodes_are_excluded_and_counted() {
        let mut bad = line("e1", 1, "bed", false, 0.0);
        bad.stop_reason = StopReason::Error;
        bad.error = Some("server down".into());
        let a = run_of(vec![line("e0", 0, "bed", true, 0.5), bad]);
        let b = run_of(vec![line("e0", 0, "bed", true, 0.5), line("e1", 1, "bed", true, 1.0)]);
        check_comparable(&a, &b).unwrap();
        let c = compare(&a, &b);
        assert_eq!((c.overall.episodes, c.excluded, c.a.errored, c.b.errored), (1, 1, 1, 0));
    }

    #[test]
    fn different_protocols_and_episode_sets_are_refused_naming_the_difference() {
        let a = run_of(vec![line("e0", 0, "bed", true, 0.5)]);
        let mut b = run_of(vec![line("e0", 0, "bed", true, 0.5)]);
        b.manifest.protocol.success_distance_m = 1.5;
        b.manifest.sim.privileged = false;
        let err = check_comparable(&a, &b).unwrap_err().to_string();
        assert!(err.contains("protocol.success_distance_m: 1.0 in A, 1.5 in B"), "{err}");
        assert!(!err.contains("privileged"), "{err}");

        let b = run_of(vec![line("e0", 0, "bed", true, 0.5), line("x1", 1, "bed", true, 0.5)]);
        let err = check_comparable(&a, &b).unwrap_err().to_string();
        assert!(err.contains("episodes only in A: 0, only in B: 1 (\"x1\")"), "{err}");
        let mut b = run_of(vec![line("e0", 0, "bed", true, 0.5)]);
        b.manifest.episodes.set.hash = "other".into();
        let err = check_comparable(&a, &b).unwrap_err().to_string();
        assert!(err.contains("the episode sets differ"), "{err}");
        let b = run_of(vec![line("e0", 0, "chair", true, 0.5)]);
        let err = check_comparable(&a, &b).unwrap_err().to_string();
        assert!(err.contains("episode \"e0\" differs"), "{err}");
    }
}
