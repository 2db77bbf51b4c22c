//! `rememnav eval`: the evaluation library ([`crate::Evaluation`]) with the command line's
//! options, progress on stderr, Ctrl-C and the summary on stdout; `eval merge`, `eval compare`,
//! `eval ablations` and `eval sweep` on top.

mod ablations;
pub(crate) mod args;
mod compare;
mod merge;
mod progress;
mod sweep;

use std::io::Write;

use anyhow::Context;

use crate::cli::EvalArgs;
use crate::eval::results::StopReason;
use crate::eval::{EvalEvent, EvalReport, Evaluation};

pub(crate) fn print_stdout(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes()).context("writing to stdout")?;
    out.flush().context("writing to stdout")?;
    Ok(())
}

/// `rememnav eval`: runs, writes the run directory and prints the summary on stdout.
pub(crate) fn run(args: &EvalArgs, quiet: bool) -> anyhow::Result<()> {
    match &args.action {
        Some(crate::cli::EvalAction::Merge(merge_args)) => return merge::run(merge_args),
        Some(crate::cli::EvalAction::Compare(compare_args)) => return compare::run(compare_args),
        Some(crate::cli::EvalAction::Ablations(ablations_args)) => {
            return ablations::run(ablations_args, quiet);
        }
        Some(crate::cli::EvalAction::Sweep(sweep_args)) => {
            return sweep::run(sweep_args, quiet);
        }
        None => {}
    }
    let options = args::options(&args.run)?;
    if let Some(from) = &args.estimate_from {
        return print_stdout(&crate::eval::estimate(&options, from)?);
    }
    let live = start_live(&args.live)?;
    let report = evaluate(&options, quiet, live.as_ref())?;
    if args.json {
        print_stdout(&format!("{}\n", serde_json::to_string_pretty(&report.summary)?))?;
    } else {
        print_stdout(&report.summary.table())?;
    }
    report.ensure_complete()
}

/// The live view `--live ADDR` asks for, started (its address printed on stderr).
pub(crate) fn start_live(
    args: &crate::cli::LiveArgs,
) -> anyhow::Result<Option<crate::eval::hook::LiveView>> {
    let Some(addr) = args.live else { return Ok(None) };
    let options = rememnav_agent::recording::LiveOptions {
        max_image_rate_hz: args.live_image_rate,
        ..Default::default()
    };
    if let Err(message) = options.image_interval() {
        anyhow::bail!("--live-image-rate: {message}");
    }
    let live = rememnav_agent::recording::LiveView::start(addr, options)
        .with_context(|| format!("starting the live view on {addr}"))?;
    eprintln!(
        "live view on ws://{} (Foxglove: Open connection; docs/foxglove-layout.json)",
        live.local_addr()
    );
    Ok(Some(live))
}

/// One evaluation with the command line's progress display and Ctrl-C (cancels the run: the
/// episodes in flight finish and are written), streamed to `live` when given.
pub(super) fn evaluate(
    options: &crate::eval::EvalOptions,
    quiet: bool,
    live: Option<&crate::eval::hook::LiveView>,
) -> anyhow::Result<EvalReport> {
    let mut evaluation = Evaluation::prepare(options)?;
    if let Some(live) = live {
        evaluation = evaluation.with_live(std::sync::Arc::clone(live));
    }
    progress::cancel_on_ctrl_c(&evaluation.cancel_token());
    let mut display: Option<progress::Progress> = None;
    let report = evaluation.run(|event| match event {
        EvalEvent::Started { total, done, successes, .. } => {
            display = Some(progress::Progress::new(*total, *done, *successes, !quiet));
        }
        EvalEvent::Episode { line, .. } => {
            // An episode the budget cut short has not finished: not counted.
            if line.stop_reason != StopReason::Budget
                && let Some(d) = &mut display
            {
                d.advance(line.success);
            }
        }
        EvalEvent::Stopping { .. } => {}
    })?;
    if let Some(d) = &display {
        d.finish();
    }
    Ok(report)
}
