//! `rememnav eval sweep --param NAME=V1,V2,… --out DIR`: the grid of the parameters' values,
//! each cell run in-process, one after another, into its own run directory under `DIR` (so
//! each resumes as `rememnav eval` does), then `sweep.json`, `sweep.csv`, `sweep.png` and
//! `sweep.svg` in `DIR` and the table on stdout. The sweep itself is the library's
//! ([`crate::eval::Sweep`]).

use anyhow::bail;

use super::print_stdout;
use crate::cli::EvalSweepArgs;
use crate::eval::results::with_ci;
use crate::eval::{SWEEP_JSON, Sweep, SweepParam, SweepReport};

/// The printed table: one line per cell.
fn table(r: &SweepReport) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(out, "{}", r.protocol);
    let _ = writeln!(out, "{}", r.produced_by);
    let _ = writeln!(
        out,
        "95% intervals: Wilson (SR), bootstrap (SPL, SoftSPL); each cell is its own run over the \
         same episodes\n"
    );
    let widths: Vec<usize> = r.params.iter().map(|p| p.len().max(8)).collect();
    let mut header = String::new();
    for (p, w) in r.params.iter().zip(&widths) {
        let _ = write!(header, "{p:>w$} ");
    }
    let _ = write!(
        header,
        "{:>8} {:>6} {:>20} {:>20} {:>20}",
        "episodes", "errors", "SR [95% CI]", "SPL [95% CI]", "SoftSPL [95% CI]"
    );
    let _ = writeln!(out, "{}", header.trim_end());
    for row in &r.rows {
        let mut line = String::new();
        for (v, w) in row.values.iter().zip(&widths) {
            let _ = write!(line, "{:>w$} ", crate::eval::sweep::value_label(&v.value));
        }
        let _ = writeln!(
            out,
            "{line}{:>8} {:>6} {:>20} {:>20} {:>20}",
            row.row.episodes,
            row.errors,
            with_ci(row.row.sr, row.row.sr_ci95),
            with_ci(row.row.spl, row.row.spl_ci95),
            with_ci(row.row.soft_spl, row.row.soft_spl_ci95),
        );
    }
    out
}

/// `rememnav eval sweep`: plans the grid (every cell checked before anything runs), runs or
/// resumes each cell, then reports.
pub(super) fn run(args: &EvalSweepArgs, quiet: bool) -> anyhow::Result<()> {
    let base = &args.run;
    let Some(dir) = base.out.clone() else {
        bail!("eval sweep needs --out DIR, the directory of the cells' run directories");
    };
    if base.estimate || base.estimate_from.is_some() {
        bail!("--estimate does not apply to eval sweep; estimate one `rememnav eval` run");
    }
    let options = super::args::options(base)?;
    let params: Vec<SweepParam> =
        args.params.iter().map(|p| SweepParam::parse(p)).collect::<anyhow::Result<_>>()?;
    let sweep = Sweep::plan(&options, &params, &dir)?;
    let live = super::start_live(&base.live)?;
    let total = sweep.cells.iter().filter(|c| c.same_as.is_none()).count();
    let mut done = 0;
    let report = sweep.run(|_, cell| {
        done += 1;
        tracing::info!("sweep cell {done}/{total}: {} in {}", cell.name, cell.run_dir().display());
        super::evaluate(&cell.options, quiet, live.as_ref())
    })?;
    if base.json {
        print_stdout(&format!("{}\n", serde_json::to_string_pretty(&report)?))?;
    } else {
        print_stdout(&table(&report))?;
    }
    tracing::info!("wrote {} and the plots in {}", SWEEP_JSON, dir.display());
    Ok(())
}
