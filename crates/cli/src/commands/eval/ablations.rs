//! `rememnav eval ablations --out DIR`: the paper's Table 4. The full agent and each module
//! switched off run in-process, one after another, each into its own run directory under `DIR`
//! (so each resumes as `rememnav eval` does), then each variant's SR, SPL and SoftSPL with
//! intervals and its paired differences against the full agent are printed and written to
//! `DIR/ablations.json`.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

use super::compare::{
    Bootstrap, PairedRow, RunDir, check_comparable, compare, diff_with_ci, p_value,
};
use super::print_stdout;
use crate::cli::{EvalAblationsArgs, EvalRunArgs};
use crate::eval::lock::lock_run_dirs;
use crate::eval::results::{Durability, Row, StopReason, with_ci};
use crate::eval::{TaggerChoice, write_json};

/// The report's file in `DIR`.
pub(super) const ABLATIONS_FILE: &str = "ablations.json";

/// One row of Table 4: its run directory's name, its label and the module it switches off.
struct Variant {
    name: &'static str,
    label: &'static str,
    off: Option<Module>,
}

#[derive(Clone, Copy)]
enum Module {
    SemanticGrounding,
    MemoryCorrection,
    TargetVerification,
}

/// The rows, in the paper's order; the first is the reference.
const VARIANTS: [Variant; 4] = [
    Variant { name: "full", label: "Full ReMemNav", off: None },
    Variant {
        name: "no-semantic-grounding",
        label: "w/o Semantic Grounding",
        off: Some(Module::SemanticGrounding),
    },
    Variant {
        name: "no-memory-correction",
        label: "w/o Memory-Based Correction",
        off: Some(Module::MemoryCorrection),
    },
    Variant {
        name: "no-target-verification",
        label: "w/o Target Verification",
        off: Some(Module::TargetVerification),
    },
];

/// One variant's figures in `ablations.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct VariantReport {
    /// The run directory's name under `DIR`.
    pub variant: String,
    /// The paper's row label.
    pub label: String,
    /// The run directory.
    pub dir: String,
    /// SR, SPL and SoftSPL with intervals over the variant's scored episodes (as its
    /// `summary.json`).
    #[serde(flatten)]
    pub row: Row,
    /// Paired differences against the full agent (`null` for the full agent itself).
    pub vs_full: Option<PairedRow>,
}

/// `ablations.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct AblationsReport {
    /// The full agent's protocol stamp.
    pub protocol: String,
    pub bootstrap: Bootstrap,
    pub variants: Vec<VariantReport>,
}

/// The run options of variant `v`: the base options with its module switched off and its own
/// run directory under `dir`.
fn variant_args(base: &EvalRunArgs, dir: &Path, v: &Variant) -> EvalRunArgs {
    let mut run = base.clone();
    run.out = Some(dir.join(v.name));
    run.json = false;
    match v.off {
        None => {}
        Some(Module::SemanticGrounding) => run.no_grounding = true,
        Some(Module::MemoryCorrection) => run.no_memory = true,
        Some(Module::TargetVerification) => run.no_verification = true,
    }
    run
}

/// Refuses options that contradict the variants or that one set of variants cannot share.
fn check_options(args: &EvalRunArgs) -> anyhow::Result<()> {
    for (flag, on) in [
        ("--no-grounding", args.no_grounding),
        ("--no-memory", args.no_memory),
        ("--no-verification", args.no_verification),
    ] {
        if on {
            bail!(
                "{flag} contradicts eval ablations, which switches each module off in a variant \
                 of its own; leave it out"
            );
        }
    }
    if args.estimate || args.estimate_from.is_some() {
        bail!("--estimate does not apply to eval ablations; estimate one `rememnav eval` run");
    }
    // The full variant's settings, checked as `rememnav eval` checks them, show what the config
    // file sets.
    let settings = super::args::options(args)?.settings()?;
    let config = args.config.as_ref().map_or_else(
        || "the config file".to_owned(),
        |p| format!("the config file {}", p.display()),
    );
    let modules = &settings.agent.modules;
    if !modules.semantic_grounding {
        if settings.backends.tagger == TaggerChoice::None {
            bail!(
                "--tagger none switches semantic grounding off, so the full agent would be the \
                 variant without it; give eval ablations a tagger"
            );
        }
        bail!("{config} sets no-grounding, which contradicts eval ablations; leave it out");
    }
    if !modules.memory_correction {
        bail!("{config} sets no-memory, which contradicts eval ablations; leave it out");
    }
    if !modules.target_verification {
        bail!("{config} sets no-verification, which contradicts eval ablations; leave it out");
    }
    if settings.shard.is_some() {
        bail!("--shard (or `shard` in {config}) does not apply to eval ablations");
    }
    if settings.replay.is_some() {
        bail!(
            "--replay (or `replay` in {config}) does not apply to eval ablations: one recording \
             answers one variant's queries"
        );
    }
    Ok(())
}

fn report(dir: &Path, runs: &[RunDir]) -> anyhow::Result<AblationsReport> {
    let full = &runs[0];
    let mut variants = Vec::with_capacity(runs.len());
    for (v, run) in VARIANTS.iter().zip(runs) {
        check_comparable(full, run).with_context(|| {
            format!("the variant {} cannot be paired with the full agent", v.name)
        })?;
        let mut lines: Vec<_> =
            run.lines.values().filter(|l| l.stop_reason != StopReason::Budget).collect();
        lines.sort_by(|a, b| a.index.cmp(&b.index).then_with(|| a.episode_id.cmp(&b.episode_id)));
        let metrics: Vec<_> = lines.iter().map(|l| l.metrics()).collect();
        variants.push(VariantReport {
            variant: v.name.to_owned(),
            label: v.label.to_owned(),
            dir: dir.join(v.name).display().to_string(),
            row: Row::of(&metrics.iter().collect::<Vec<_>>()),
            vs_full: v.off.map(|_| compare(full, run).overall),
        });
    }
    Ok(AblationsReport {
        protocol: full.manifest.to_string(),
        bootstrap: Bootstrap::used(),
        variants,
    })
}

fn table(r: &AblationsReport) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(out, "{}", r.protocol);
    let _ = writeln!(
        out,
        "95% intervals: Wilson (SR), bootstrap (SPL, SoftSPL); differences against the full \
         agent over paired episodes, paired bootstrap ({} resamples), McNemar exact p for SR",
        r.bootstrap.resamples
    );
    let _ = writeln!(out);
    let header = format!(
        "{:<28} {:>8} {:>20} {:>20} {:>20} {:>25} {:>25} {:>10}",
        "variant",
        "episodes",
        "SR [95% CI]",
        "SPL [95% CI]",
        "SoftSPL [95% CI]",
        "ΔSR vs full",
        "ΔSPL vs full",
        "McNemar p"
    );
    let _ = writeln!(out, "{}", header.trim_end());
    for v in &r.variants {
        let (dsr, dspl, p) = v.vs_full.as_ref().map_or_else(
            || ("-".to_owned(), "-".to_owned(), "-".to_owned()),
            |d| {
                (
                    diff_with_ci(d.diff.sr, d.diff.sr_ci95),
                    diff_with_ci(d.diff.spl, d.diff.spl_ci95),
                    p_value(d.mcnemar_p),
                )
            },
        );
        let _ = writeln!(
            out,
            "{:<28} {:>8} {:>20} {:>20} {:>20} {:>25} {:>25} {:>10}",
            v.label,
            v.row.episodes,
            with_ci(v.row.sr, v.row.sr_ci95),
            with_ci(v.row.spl, v.row.spl_ci95),
            with_ci(v.row.soft_spl, v.row.soft_spl_ci95),
            dsr,
            dspl,
            p
        );
    }
    out
}

/// `rememnav eval ablations`: runs (or resumes) each variant, then reports.
pub(super) fn run(args: &EvalAblationsArgs, quiet: bool) -> anyhow::Result<()> {
    let base = &args.run;
    let Some(dir) = base.out.clone() else {
        bail!("eval ablations needs --out DIR, the directory of the variants' run directories");
    };
    check_options(base)?;
    let live = super::start_live(&base.live)?;
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    for (i, v) in VARIANTS.iter().enumerate() {
        let variant = variant_args(base, &dir, v);
        tracing::info!(
            "ablation {}/{}: {} in {}",
            i + 1,
            VARIANTS.len(),
            v.label,
            dir.join(v.name).display()
        );
        super::args::options(&variant)
            .and_then(|options| super::evaluate(&options, quiet, live.as_ref())?.ensure_complete())
            .with_context(|| format!("the variant {} ({})", v.name, v.label))?;
    }
    // Read under the runs' locks, as `eval compare` reads, so that a variant another process
    // has started since is refused rather than read half-written.
    let dirs: Vec<PathBuf> = VARIANTS.iter().map(|v| dir.join(v.name)).collect();
    let _locks = lock_run_dirs(&dirs, "eval ablations")?;
    let runs: Vec<RunDir> =
        VARIANTS.iter().map(|v| RunDir::read(&dir.join(v.name))).collect::<anyhow::Result<_>>()?;
    let report = report(&dir, &runs)?;
    write_json(&dir.join(ABLATIONS_FILE), &report, Durability::Flushed)?;
    if base.json {
        print_stdout(&format!("{}\n", serde_json::to_string_pretty(&report)?))?;
    } else {
        print_stdout(&table(&report))?;
    }
    tracing::info!("wrote {}", dir.join(ABLATIONS_FILE).display());
    Ok(())
}
