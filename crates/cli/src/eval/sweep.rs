//! Parameter sweeps: one evaluation per cell of a grid of option values, each its own
//! resumable run directory under the sweep's directory, then one row per cell (its values,
//! SR/SPL/SoftSPL with 95% intervals, episodes, errors) in `sweep.json` and `sweep.csv`, and
//! the plots `sweep.png` / `sweep.svg` ([`super::plot`]).
//!
//! A parameter is named as in the config (underscores or dashes): one of the numeric options
//! of [`SWEEPABLE`] (`memory_capacity`, `tau_theta_deg`, `odometry_drift` …), or a dotted field
//! of the `[agent]` or `[noise]` table (`agent.sampling.ray_count`,
//! `noise.odometry.yaw_bias_rad_per_m`) that holds a number or a boolean. Every cell's options
//! are checked before anything runs; cells whose options are equal run once and share their
//! run directory.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::noise::NoiseModel;
use super::options::EvalOptions;
use super::results::{Durability, Row};
use super::stats::Interval;
use super::{EvalReport, write_json};

/// The sweep's report file in its directory.
pub const SWEEP_JSON: &str = "sweep.json";
/// The rows as CSV.
pub const SWEEP_CSV: &str = "sweep.csv";
/// The plots.
pub const SWEEP_PNG: &str = "sweep.png";
/// The plots, as SVG.
pub const SWEEP_SVG: &str = "sweep.svg";

/// The most parameters of one sweep.
pub const MAX_PARAMS: usize = 8;
/// The most values of one parameter.
pub const MAX_VALUES: usize = 256;
/// The most cells of one sweep.
pub const MAX_CELLS: usize = 4096;

/// The options a sweep can name directly, with what they set; any numeric or boolean field of
/// the `[agent]` and `[noise]` tables can be named by its dotted path too.
pub const SWEEPABLE: &[(&str, &str)] = &[
    ("memory_capacity", "the memory capacity K (agent.memory_capacity)"),
    ("tau_theta_deg", "the trigger threshold τθ in degrees (agent.tau_theta_rad)"),
    ("max_steps", "the step limit"),
    ("success_distance", "the success distance in metres"),
    ("width", "the image width of each view (pixels)"),
    ("height", "the image height of each view (pixels)"),
    ("seed", "the run seed"),
    ("noise_seed", "the noise models' seed"),
    ("actuation_noise", "the actuation noise level (--actuation-noise X)"),
    ("odometry_drift", "the odometry drift level (--odometry-drift X)"),
    ("depth_noise", "the depth noise level (--depth-noise X)"),
];

/// One swept parameter as given: its name and its values, as text.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SweepParam {
    /// Its name (`memory_capacity`, `agent.sampling.ray_count`).
    pub name: String,
    /// Its values, as text (`["1", "2", "5"]`).
    pub values: Vec<String>,
}

impl SweepParam {
    /// Parses `name=v1,v2,…` (`--param memory_capacity=1,2,5`).
    ///
    /// # Errors
    /// No `=`, an empty name or no value.
    pub fn parse(arg: &str) -> anyhow::Result<Self> {
        let Some((name, values)) = arg.split_once('=') else {
            bail!("--param expects NAME=V1,V2,… (e.g. memory_capacity=1,2,5), got {arg:?}");
        };
        let name = name.trim();
        let values: Vec<String> =
            values.split(',').map(str::trim).filter(|v| !v.is_empty()).map(str::to_owned).collect();
        if name.is_empty() || values.is_empty() {
            bail!("--param expects NAME=V1,V2,… (e.g. memory_capacity=1,2,5), got {arg:?}");
        }
        Ok(Self { name: name.to_owned(), values })
    }
}

/// What a parameter sets.
#[derive(Debug, Clone, PartialEq)]
enum Target {
    MemoryCapacity,
    TauThetaDeg,
    MaxSteps,
    SuccessDistance,
    Seed,
    NoiseSeed,
    Level(NoiseModel),
    /// A leaf of the options' JSON (`agent`/`noise` and below).
    Path(Vec<String>),
}

/// The kind of value a parameter takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Integer,
    Float,
    Bool,
}

impl Target {
    fn of(name: &str, base: &Value) -> anyhow::Result<(Self, Kind)> {
        let named = name.replace('-', "_");
        let target = match named.as_str() {
            "memory_capacity" => (Self::MemoryCapacity, Kind::Integer),
            "tau_theta_deg" => (Self::TauThetaDeg, Kind::Float),
            "max_steps" => (Self::MaxSteps, Kind::Integer),
            "success_distance" | "success_distance_m" => (Self::SuccessDistance, Kind::Float),
            "seed" => (Self::Seed, Kind::Integer),
            "noise_seed" | "noise.seed" => (Self::NoiseSeed, Kind::Integer),
            _ => {
                if let Some(model) = NoiseModel::of_key(&named) {
                    return Ok((Self::Level(model), Kind::Float));
                }
                let path: Vec<String> = name.split('.').map(str::to_owned).collect();
                let table = path.first().map(String::as_str);
                let top_level = path.len() == 1 && matches!(table, Some("width" | "height"));
                let leaf =
                    if top_level || path.len() >= 2 && matches!(table, Some("agent" | "noise")) {
                        path.iter().try_fold(base, |v, k| v.get(k))
                    } else {
                        None
                    };
                let kind = match leaf {
                    Some(Value::Bool(_)) => Kind::Bool,
                    Some(Value::Number(n)) if n.is_f64() => Kind::Float,
                    Some(Value::Number(_)) => Kind::Integer,
                    _ => bail!(
                        "--param {name}: not a sweepable option; sweep one of {} or a dotted \
                         numeric or boolean field of the [agent] or [noise] table (e.g. \
                         agent.sampling.ray_count, noise.odometry.yaw_bias_rad_per_m)",
                        SWEEPABLE.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
                    ),
                };
                (Self::Path(path), kind)
            }
        };
        Ok(target)
    }

    /// Sets `value` in `options`.
    fn apply(&self, options: &mut EvalOptions, value: &Value) -> anyhow::Result<()> {
        let int = || value.as_u64().context("a whole number");
        let float = || value.as_f64().context("a number");
        match self {
            Self::MemoryCapacity => {
                options.agent.memory_capacity =
                    usize::try_from(int()?).context("a memory capacity this machine holds")?;
            }
            Self::TauThetaDeg => options.agent.tau_theta_rad = float()?.to_radians(),
            Self::MaxSteps => {
                options.agent.max_steps = u32::try_from(int()?).context("a step limit")?;
            }
            Self::SuccessDistance => options.success_distance_m = float()?,
            Self::Seed => options.seed = int()?,
            Self::NoiseSeed => options.noise.seed = int()?,
            Self::Level(model) => model.set_level(&mut options.noise, float()?),
            Self::Path(path) => {
                let mut json = serde_json::to_value(&*options)?;
                let slot = path
                    .iter()
                    .try_fold(&mut json, |v, k| v.get_mut(k))
                    .context("a field of the options")?;
                *slot = value.clone();
                *options = serde_json::from_value(json)?;
            }
        }
        Ok(())
    }
}

/// One value of a parameter, parsed.
fn parse_value(name: &str, kind: Kind, text: &str) -> anyhow::Result<Value> {
    let bad = |what: &str| anyhow::anyhow!("--param {name}: {text:?} is not {what}");
    Ok(match kind {
        Kind::Integer => Value::from(text.parse::<u64>().map_err(|_| bad("a whole number ≥ 0"))?),
        Kind::Float => {
            let v: f64 = text.parse().map_err(|_| bad("a number"))?;
            if !v.is_finite() {
                return Err(bad("a finite number"));
            }
            Value::from(v)
        }
        Kind::Bool => Value::from(text.parse::<bool>().map_err(|_| bad("true or false"))?),
    })
}

/// A value as the sweep writes it (`5`, `0.05`, `true`).
pub(crate) fn value_label(value: &Value) -> String {
    match value {
        Value::Number(n) => {
            n.as_f64().filter(|_| n.is_f64()).map_or_else(|| n.to_string(), |f| format!("{f}"))
        }
        other => other.to_string(),
    }
}

/// One parameter's value in a cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellValue {
    /// The parameter, as named.
    pub name: String,
    /// Its value (a number or a boolean).
    pub value: Value,
}

/// One cell of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCell {
    /// Its name: `name=value` pairs joined by `__` (its run directory's name).
    pub name: String,
    /// The parameters' values, in parameter order.
    pub values: Vec<CellValue>,
    /// Its options; their `out` is its run directory.
    pub options: EvalOptions,
    /// The earlier cell with the same options, whose run it shares (`None`: it runs).
    pub same_as: Option<usize>,
}

impl SweepCell {
    /// Its run directory.
    pub fn run_dir(&self) -> &Path {
        self.options.out.as_deref().unwrap_or_else(|| Path::new("."))
    }
}

/// A planned sweep: its directory, its parameters and its cells, every cell's options checked.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The directory of the cells' run directories and of the report files.
    pub dir: PathBuf,
    /// The parameters, as named, in order (the first is the plots' x axis).
    pub params: Vec<String>,
    /// The grid, the first parameter varying slowest.
    pub cells: Vec<SweepCell>,
}

/// One row of `sweep.json` / `sweep.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// The cell's name.
    pub cell: String,
    /// The parameters' values.
    pub values: Vec<CellValue>,
    /// SR, SPL and SoftSPL with their 95% intervals (Wilson for SR, bootstrap for the others),
    /// the scored episodes and the final distance to goal, as the cell's `summary.json`.
    #[serde(flatten)]
    pub row: Row,
    /// Episodes that ended in an error (scored as failures).
    pub errors: usize,
    /// Whether every selected episode finished.
    pub complete: bool,
    /// The cell's run directory.
    pub run_dir: String,
}

/// `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    /// What produced the numbers, in words: the backends and the episodes (an oracle sweep is
    /// never a VLM's).
    pub produced_by: String,
    /// The first cell's protocol stamp.
    pub protocol: String,
    /// The parameters, in order.
    pub params: Vec<String>,
    /// Whether every cell has run to completion.
    pub complete: bool,
    /// One row per cell, in grid order.
    pub rows: Vec<SweepRow>,
}

impl Sweep {
    /// Plans the sweep of `params` over `base` into `dir`: parses every value, builds and
    /// checks every cell's options (as `rememnav eval` would) before anything runs.
    ///
    /// # Errors
    /// An unknown or repeated parameter, a bad value, too many cells, a cell whose options are
    /// out of bounds (naming the cell), options a sweep cannot take (a shard, a replay).
    pub fn plan(base: &EvalOptions, params: &[SweepParam], dir: &Path) -> anyhow::Result<Self> {
        if params.is_empty() {
            bail!("a sweep needs at least one --param NAME=V1,V2,…");
        }
        if params.len() > MAX_PARAMS {
            bail!("a sweep takes at most {MAX_PARAMS} parameters, got {}", params.len());
        }
        if base.shard.is_some() {
            bail!(
                "--shard does not apply to eval sweep; shard each cell's run with rememnav eval \
                 instead"
            );
        }
        if base.replay.is_some() {
            bail!("--replay does not apply to eval sweep: one recording answers one run's queries");
        }
        let json = serde_json::to_value(base)?;
        let mut axes: Vec<(Target, Vec<Value>)> = Vec::with_capacity(params.len());
        let mut names: Vec<String> = Vec::with_capacity(params.len());
        for p in params {
            let (target, kind) = Target::of(&p.name, &json)?;
            if let Some(i) = axes.iter().position(|(t, _)| *t == target) {
                bail!("--param {} sets what --param {} sets; give it once", p.name, names[i]);
            }
            if p.values.len() > MAX_VALUES {
                bail!("--param {}: at most {MAX_VALUES} values, got {}", p.name, p.values.len());
            }
            let mut values: Vec<Value> = Vec::with_capacity(p.values.len());
            for text in &p.values {
                let v = parse_value(&p.name, kind, text)?;
                if !values.contains(&v) {
                    values.push(v);
                }
            }
            let name_ok = p.name.chars().all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c));
            if !name_ok {
                bail!("--param {:?}: not a parameter name", p.name);
            }
            names.push(p.name.clone());
            axes.push((target, values));
        }
        let count = axes.iter().try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()));
        let count = match count {
            Some(n) if n <= MAX_CELLS => n,
            _ => bail!("the sweep has more than {MAX_CELLS} cells; sweep fewer values"),
        };
        let mut cells: Vec<SweepCell> = Vec::with_capacity(count);
        for index in 0..count {
            // The first parameter varies slowest.
            let mut rest = index;
            let mut picks = vec![0usize; axes.len()];
            for (slot, (_, values)) in picks.iter_mut().zip(&axes).rev() {
                *slot = rest % values.len();
                rest /= values.len();
            }
            let mut options = base.clone();
            let mut values = Vec::with_capacity(axes.len());
            let mut name = String::new();
            for ((target, vals), (pick, pname)) in axes.iter().zip(picks.iter().zip(&names)) {
                let value = &vals[*pick];
                if !name.is_empty() {
                    name.push_str("__");
                }
                let _ = write!(name, "{pname}={}", value_label(value));
                target
                    .apply(&mut options, value)
                    .with_context(|| format!("--param {pname}={}", value_label(value)))?;
                values.push(CellValue { name: pname.clone(), value: value.clone() });
            }
            options.validate().with_context(|| format!("the sweep cell {name}"))?;
            options.out = None;
            let same_as = cells.iter().position(|c| {
                c.same_as.is_none() && EvalOptions { out: None, ..c.options.clone() } == options
            });
            options.out = Some(match same_as {
                Some(i) => cells[i].run_dir().to_path_buf(),
                None => dir.join(&name),
            });
            cells.push(SweepCell { name, values, options, same_as });
        }
        Ok(Self { dir: dir.to_path_buf(), params: names, cells })
    }

    /// Runs the sweep: each cell that runs is evaluated by `evaluate` (which resumes its run
    /// directory); after each, the report files are rewritten with the rows so far.
    ///
    /// # Errors
    /// A cell's evaluation failed or did not complete (naming the cell; rerunning the sweep
    /// continues from there), or a report file could not be written.
    pub fn run(
        &self,
        mut evaluate: impl FnMut(usize, &SweepCell) -> anyhow::Result<EvalReport>,
    ) -> anyhow::Result<SweepReport> {
        std::fs::create_dir_all(&self.dir)
            .with_context(|| format!("creating {}", self.dir.display()))?;
        let mut reports: Vec<Option<EvalReport>> = Vec::with_capacity(self.cells.len());
        for (i, cell) in self.cells.iter().enumerate() {
            if cell.same_as.is_some() {
                reports.push(None);
                continue;
            }
            let report = evaluate(i, cell)
                .and_then(|r| r.ensure_complete().map(|()| r))
                .with_context(|| {
                    format!(
                        "the sweep cell {} ({}); rerun the sweep to continue",
                        cell.name,
                        cell.run_dir().display()
                    )
                })?;
            reports.push(Some(report));
            self.write(&self.report(&reports))?;
        }
        let report = self.report(&reports);
        self.write(&report)?;
        Ok(report)
    }

    /// The report of the cells run so far (`reports[i]` for cell `i`).
    fn report(&self, reports: &[Option<EvalReport>]) -> SweepReport {
        let first = reports.iter().flatten().next();
        let mut rows = Vec::with_capacity(self.cells.len());
        for (i, cell) in self.cells.iter().enumerate() {
            let source = cell.same_as.unwrap_or(i);
            let Some(Some(r)) = reports.get(source) else { continue };
            let s = &r.summary;
            rows.push(SweepRow {
                cell: cell.name.clone(),
                values: cell.values.clone(),
                row: Row {
                    episodes: s.episodes - s.budget_cut,
                    sr: s.sr,
                    sr_ci95: s.sr_ci95,
                    spl: s.spl,
                    spl_ci95: s.spl_ci95,
                    soft_spl: s.soft_spl,
                    soft_spl_ci95: s.soft_spl_ci95,
                    dtg: s.dtg,
                    unreachable: s.unreachable,
                },
                errors: s.failure_modes.get("error").copied().unwrap_or(0),
                complete: s.complete,
                run_dir: r.run_dir.display().to_string(),
            });
        }
        SweepReport {
            produced_by: first.map_or_else(String::new, |r| produced_by(&r.manifest)),
            protocol: first.map_or_else(String::new, |r| r.manifest.to_string()),
            params: self.params.clone(),
            complete: rows.len() == self.cells.len() && rows.iter().all(|r| r.complete),
            rows,
        }
    }

    /// Writes `sweep.json`, `sweep.csv`, `sweep.png` and `sweep.svg`.
    fn write(&self, report: &SweepReport) -> anyhow::Result<()> {
        write_json(&self.dir.join(SWEEP_JSON), report, Durability::Flushed)?;
        rememnav_sim::format::write_atomically(&self.dir.join(SWEEP_CSV), csv(report).as_bytes())?;
        if !report.rows.is_empty() {
            super::plot::write_sweep_plots(
                report,
                &self.dir.join(SWEEP_PNG),
                &self.dir.join(SWEEP_SVG),
            )?;
        }
        Ok(())
    }
}

/// What produced a run's numbers, in words.
fn produced_by(m: &super::RunManifest) -> String {
    let reasoner = &m.reasoner.info;
    let tagger = m.tagger.info.as_ref().map_or("none", |t| t.kind.as_str());
    format!(
        "reasoner {} ({}), tagger {tagger}, {} episodes of {} per cell",
        reasoner.kind, reasoner.model, m.episodes.selected, m.episodes.set.name
    )
}

/// The rows as CSV: the parameters, then the figures with their intervals' bounds.
pub(crate) fn csv(report: &SweepReport) -> String {
    let mut out = String::new();
    for p in &report.params {
        let _ = write!(out, "{p},");
    }
    out.push_str(
        "episodes,errors,sr,sr_lo,sr_hi,spl,spl_lo,spl_hi,soft_spl,soft_spl_lo,soft_spl_hi,\
         complete,run_dir\n",
    );
    let bound =
        |ci: Option<Interval>, i: usize| ci.map_or_else(String::new, |c| format!("{}", c[i]));
    for r in &report.rows {
        for v in &r.values {
            let _ = write!(out, "{},", value_label(&v.value));
        }
        let (errors, complete, run_dir) = (r.errors, r.complete, csv_field(&r.run_dir));
        let r = &r.row;
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.episodes,
            errors,
            r.sr,
            bound(r.sr_ci95, 0),
            bound(r.sr_ci95, 1),
            r.spl,
            bound(r.spl_ci95, 0),
            bound(r.spl_ci95, 1),
            r.soft_spl,
            bound(r.soft_spl_ci95, 0),
            bound(r.soft_spl_ci95, 1),
            complete,
            run_dir,
        );
    }
    out
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

/// A value as the plots place it on an axis.
pub(crate) fn axis_value(value: &Value) -> f64 {
    match value {
        Value::Bool(b) => f64::from(u8::from(*b)),
        other => other.as_f64().unwrap_or(f64::NAN),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(params: &[&str]) -> anyhow::Result<Sweep> {
        let params: Vec<SweepParam> =
            params.iter().map(|p| SweepParam::parse(p)).collect::<anyhow::Result<_>>()?;
        // As the command line gives them: the sweep's directory as the base's run directory.
        let base = EvalOptions { out: Some(PathBuf::from("/tmp/sweep")), ..EvalOptions::default() };
        Sweep::plan(&base, &params, Path::new("/tmp/sweep"))
    }

    fn err(params: &[&str]) -> String {
        plan(params).map_or_else(|e| format!("{e:#}"), |_| "ok".to_owned())
    }

    #[test]
    fn the_grid_varies_the_first_parameter_slowest_and_names_each_cell() {
        let s = plan(&["memory_capacity=1,5", "tau_theta_deg=20,40,60"]).unwrap();
        assert_eq!(s.params, ["memory_capacity", "tau_theta_deg"]);
        let names: Vec<&str> = s.cells.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "memory_capacity=1__tau_theta_deg=20",
                "memory_capacity=1__tau_theta_deg=40",
                "memory_capacity=1__tau_theta_deg=60",
                "memory_capacity=5__tau_theta_deg=20",
                "memory_capacity=5__tau_theta_deg=40",
                "memory_capacity=5__tau_theta_deg=60",
            ]
        );
        let c = &s.cells[4];
        assert_eq!(c.options.agent.memory_capacity, 5);
        assert!((c.options.agent.tau_theta_rad - 40f64.to_radians()).abs() < 1e-15);
        assert_eq!(c.run_dir(), Path::new("/tmp/sweep/memory_capacity=5__tau_theta_deg=40"));
        assert!(s.cells.iter().all(|c| c.same_as.is_none()));
    }

    #[test]
    fn noise_levels_dotted_fields_and_seeds_set_their_options() {
        let s = plan(&["odometry_drift=0,0.05", "noise.odometry.yaw_bias_rad_per_m=0.01"]).unwrap();
        let o = &s.cells[1].options;
        assert_eq!(o.noise.odometry.xy_std_m_per_sqrt_m, 0.05);
        assert_eq!(o.noise.odometry.yaw_std_rad_per_sqrt_rad, 0.05);
        assert_eq!(o.noise.odometry.yaw_bias_rad_per_m, 0.01);
        assert_eq!(s.cells[0].name, "odometry_drift=0__noise.odometry.yaw_bias_rad_per_m=0.01");
        let s = plan(&[
            "agent.sampling.ray_count=10,20",
            "seed=3",
            "agent.modules.memory_correction=false",
        ])
        .unwrap();
        assert_eq!(s.cells[1].options.agent.sampling.ray_count, 20);
        assert_eq!(s.cells[1].options.seed, 3);
        assert!(!s.cells[1].options.agent.modules.memory_correction);
    }

    #[test]
    fn equal_options_run_once_and_repeated_values_are_one_value() {
        let s = plan(&["memory_capacity=5,5,10"]).unwrap();
        assert_eq!(s.cells.len(), 2, "a repeated value is one value");
        let s = plan(&["max_steps=40,20", "memory_capacity=10"]).unwrap();
        assert!(s.cells.iter().all(|c| c.same_as.is_none()));
        let s = plan(&["odometry_drift=0", "noise.odometry.xy_std_m_per_sqrt_m=0,0.1"]).unwrap();
        assert_eq!(s.cells.len(), 2);
        let s = plan(&["tau_theta_deg=40,40.0"]).unwrap();
        assert_eq!(s.cells.len(), 1);
        let s = plan(&["noise_seed=1,2", "odometry_drift=0"]).unwrap();
        assert!(s.cells.iter().all(|c| c.same_as.is_none()), "seeds differ: options differ");
        let s = plan(&["seed=0", "agent.memory_capacity=3,3"]).unwrap();
        assert_eq!(s.cells.len(), 1);
        // Two cells whose options are equal through different parameters share one run.
        let s = plan(&["depth_noise=0.01,0.02", "noise.depth.std_m_at_1m=0.02"]).unwrap();
        assert_eq!(s.cells[1].same_as, Some(0));
        assert_eq!(s.cells[1].run_dir(), s.cells[0].run_dir());
    }

    #[test]
    fn bad_names_and_values_are_refused_before_anything_runs() {
        let e = err(&["memory=1,2"]);
        assert!(e.contains("not a sweepable option") && e.contains("memory_capacity"), "{e}");
        let e = err(&["agent.nothing=1"]);
        assert!(e.contains("not a sweepable option"), "{e}");
        let e = err(&["agent.modules=1"]);
        assert!(e.contains("not a sweepable option"), "an object is not a leaf: {e}");
        let e = err(&["backends.openai.temperature=1"]);
        assert!(e.contains("not a sweepable option"), "{e}");
        let e = err(&["memory_capacity=1,x"]);
        assert!(e.contains("\"x\" is not a whole number"), "{e}");
        let e = err(&["tau_theta_deg=nan"]);
        assert!(e.contains("finite"), "{e}");
        let e = err(&["memory_capacity=0"]);
        assert!(e.starts_with("the sweep cell memory_capacity=0: --memory-capacity"), "{e}");
        let e = err(&["odometry_drift=2"]);
        assert!(e.contains("the sweep cell odometry_drift=2: --odometry-drift"), "{e}");
        let e = err(&["memory_capacity=1", "memory-capacity=2"]);
        assert!(e.contains("give it once"), "{e}");
        let e = err(&["memory_capacity"]);
        assert!(e.contains("NAME=V1,V2"), "{e}");
        let e = err(&[]);
        assert!(e.contains("at least one --param"), "{e}");
        let values: Vec<String> = (0..300).map(|i| i.to_string()).collect();
        let e = err(&[&format!("seed={}", values.join(","))]);
        assert!(e.contains("at most 256 values"), "{e}");
        let v: Vec<String> = (0..100).map(|i| i.to_string()).collect();
        let v = v.join(",");
        let e = err(&[&format!("seed={v}"), &format!("noise_seed={v}")]);
        assert!(e.contains("more than 4096 cells"), "{e}");
    }

    #[test]
    fn the_csv_has_a_column_per_parameter_and_quotes_paths() {
        let report = SweepReport {
            produced_by: String::new(),
            protocol: String::new(),
            params: vec!["memory_capacity".into()],
            complete: true,
            rows: vec![SweepRow {
                cell: "memory_capacity=5".into(),
                values: vec![CellValue { name: "memory_capacity".into(), value: Value::from(5) }],
                row: Row {
                    episodes: 10,
                    sr: 0.5,
                    sr_ci95: Some([0.25, 0.75]),
                    spl: 0.25,
                    spl_ci95: None,
                    soft_spl: 0.375,
                    soft_spl_ci95: Some([0.125, 0.5]),
                    dtg: Some(1.5),
                    unreachable: 0,
                },
                errors: 1,
                complete: true,
                run_dir: "/runs/a,b".into(),
            }],
        };
        assert_eq!(
            csv(&report),
            "memory_capacity,episodes,errors,sr,sr_lo,sr_hi,spl,spl_lo,spl_hi,soft_spl,\
             soft_spl_lo,soft_spl_hi,complete,run_dir\n\
             5,10,1,0.5,0.25,0.75,0.25,,,0.375,0.125,0.5,true,\"/runs/a,b\"\n"
        );
    }
}
