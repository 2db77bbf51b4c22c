//! The simulator's noise models as evaluation options: `--actuation-noise`, `--odometry-drift`
//! and `--depth-noise` each take a level or the fields of their `[noise.…]` table, on top of the
//! `[noise]` table of the config file (the [`NoiseConfig`] of the simulator).
//!
//! A level `X` sets every standard deviation of its model to `X`, each in its own unit; the
//! model's other fields (the yaw bias, the dropout) keep their value. Fields are given as
//! `field=value` pairs separated by commas, with the names of the model's table
//! (`r_std_m=0.05,theta_std_rad=0.02`). Bounds are the simulator's ([`NoiseConfig::validate`]),
//! checked with the other options.

use anyhow::bail;
use rememnav_geometry::{SPLITMIX64_GAMMA, mix64};
use rememnav_sim::NoiseConfig;

/// One of the simulator's noise models, as the option that sets it names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NoiseModel {
    /// `--actuation-noise`: the executed move around the commanded one (`[noise.actuation]`).
    Actuation,
    /// `--odometry-drift`: the pose the agent is given drifts from the truth
    /// (`[noise.odometry]`).
    Odometry,
    /// `--depth-noise`: noise and dropout in the rendered depth (`[noise.depth]`).
    Depth,
}

impl NoiseModel {
    /// Every model, in option order.
    pub const ALL: [Self; 3] = [Self::Actuation, Self::Odometry, Self::Depth];

    /// The option's key (the flag without `--`).
    pub fn key(self) -> &'static str {
        match self {
            Self::Actuation => "actuation-noise",
            Self::Odometry => "odometry-drift",
            Self::Depth => "depth-noise",
        }
    }

    /// The model's table under `[noise]`.
    pub fn table(self) -> &'static str {
        match self {
            Self::Actuation => "actuation",
            Self::Odometry => "odometry",
            Self::Depth => "depth",
        }
    }

    /// The model's fields, its standard deviations (what a level sets) first.
    pub fn fields(self) -> &'static [&'static str] {
        match self {
            Self::Actuation => &["r_std_m", "theta_std_rad", "heading_slip_std_rad"],
            Self::Odometry => {
                &["xy_std_m_per_sqrt_m", "yaw_std_rad_per_sqrt_rad", "yaw_bias_rad_per_m"]
            }
            Self::Depth => &["std_m_at_1m", "dropout_fraction"],
        }
    }

    /// How many of [`NoiseModel::fields`] are standard deviations.
    fn std_fields(self) -> usize {
        match self {
            Self::Actuation => 3,
            Self::Odometry => 2,
            Self::Depth => 1,
        }
    }

    /// The model of an option key (`actuation-noise`, or with underscores).
    pub fn of_key(key: &str) -> Option<Self> {
        let key = key.replace('_', "-");
        Self::ALL.into_iter().find(|m| m.key() == key)
    }

    /// Whether the model is on in `noise`.
    pub fn is_active(self, noise: &NoiseConfig) -> bool {
        match self {
            Self::Actuation => noise.actuation.is_active(),
            Self::Odometry => noise.odometry.is_active(),
            Self::Depth => noise.depth.is_active(),
        }
    }

    /// The model's fields in `noise` as `field=value` pairs, as [`NoiseModel::apply`] reads
    /// them.
    pub fn describe(self, noise: &NoiseConfig) -> String {
        // A copy: `slot` is the one map from field to value.
        let mut copy = *noise;
        self.fields()
            .iter()
            .enumerate()
            .map(|(i, f)| format!("{f}={}", *self.slot(&mut copy, i)))
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Sets every standard deviation of the model in `noise` to `level` (what a level means);
    /// its other fields keep their values. Bounds are checked with the other options.
    pub fn set_level(self, noise: &mut NoiseConfig, level: f64) {
        for i in 0..self.std_fields() {
            *self.slot(noise, i) = level;
        }
    }

    fn slot(self, noise: &mut NoiseConfig, field: usize) -> &mut f64 {
        match (self, field) {
            (Self::Actuation, 0) => &mut noise.actuation.r_std_m,
            (Self::Actuation, 1) => &mut noise.actuation.theta_std_rad,
            (Self::Actuation, _) => &mut noise.actuation.heading_slip_std_rad,
            (Self::Odometry, 0) => &mut noise.odometry.xy_std_m_per_sqrt_m,
            (Self::Odometry, 1) => &mut noise.odometry.yaw_std_rad_per_sqrt_rad,
            (Self::Odometry, _) => &mut noise.odometry.yaw_bias_rad_per_m,
            (Self::Depth, 0) => &mut noise.depth.std_m_at_1m,
            (Self::Depth, _) => &mut noise.depth.dropout_fraction,
        }
    }

    /// Sets the model in `noise` from `spec`: a level (a number: every standard deviation of
    /// the model) or `field=value` pairs separated by commas. The values' bounds are checked
    /// later, with the other options.
    ///
    /// # Errors
    /// A spec that is neither, an unknown or repeated field, a value that is not a finite
    /// number; the error names the option.
    pub fn apply(self, noise: &mut NoiseConfig, spec: &str) -> anyhow::Result<()> {
        /// Longest spec read: far above any real one.
        const MAX_SPEC_BYTES: usize = 1024;
        let key = self.key();
        let expected = || {
            format!(
                "a level (a number) or `field=value` pairs of {} separated by commas",
                self.fields().join(", ")
            )
        };
        if spec.len() > MAX_SPEC_BYTES {
            bail!("--{key} expects {}; got {} bytes", expected(), spec.len());
        }
        let number = |text: &str| -> anyhow::Result<f64> {
            match text.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => bail!("--{key} expects {}; {text:?} is not a finite number", expected()),
            }
        };
        let spec = spec.trim();
        if !spec.contains('=') {
            self.set_level(noise, number(spec)?);
            return Ok(());
        }
        let mut seen = Vec::new();
        for pair in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let Some((field, value)) = pair.split_once('=') else {
                bail!("--{key} expects {}; got {pair:?}", expected());
            };
            let field = field.trim();
            let Some(index) = self.fields().iter().position(|f| *f == field) else {
                bail!(
                    "--{key}: unknown field {field:?} (the fields of [noise.{}]: {})",
                    self.table(),
                    self.fields().join(", ")
                );
            };
            if seen.contains(&index) {
                bail!("--{key}: {field} is given twice");
            }
            seen.push(index);
            *self.slot(noise, index) = number(value)?;
        }
        if seen.is_empty() {
            bail!("--{key} expects {}; got nothing", expected());
        }
        Ok(())
    }
}

/// The seed of the simulator's noise streams in an evaluation: the options' noise seed mixed
/// with the run seed, so that runs with other seeds draw other noise (and repeat their own).
pub(crate) fn stream_seed(noise_seed: u64, run_seed: u64) -> u64 {
    mix64(noise_seed ^ mix64(run_seed.wrapping_add(SPLITMIX64_GAMMA)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_level_sets_every_standard_deviation_of_its_model_and_only_those() {
        let mut n = NoiseConfig::default();
        n.odometry.yaw_bias_rad_per_m = 0.01;
        NoiseModel::Odometry.apply(&mut n, "0.05").unwrap();
        assert_eq!(n.odometry.xy_std_m_per_sqrt_m, 0.05);
        assert_eq!(n.odometry.yaw_std_rad_per_sqrt_rad, 0.05);
        assert_eq!(n.odometry.yaw_bias_rad_per_m, 0.01, "the bias is not a deviation");
        assert_eq!(n.actuation, NoiseConfig::default().actuation);
        NoiseModel::Actuation.apply(&mut n, " 0.1 ").unwrap();
        assert_eq!(
            [n.actuation.r_std_m, n.actuation.theta_std_rad, n.actuation.heading_slip_std_rad],
            [0.1; 3]
        );
        NoiseModel::Depth.apply(&mut n, "0.02").unwrap();
        assert_eq!((n.depth.std_m_at_1m, n.depth.dropout_fraction), (0.02, 0.0));
    }

    #[test]
    fn fields_set_one_by_one_and_describe_reads_back() {
        let mut n = NoiseConfig::default();
        NoiseModel::Depth.apply(&mut n, "dropout_fraction=0.1, std_m_at_1m=0.01").unwrap();
        assert_eq!((n.depth.std_m_at_1m, n.depth.dropout_fraction), (0.01, 0.1));
        assert_eq!(NoiseModel::Depth.describe(&n), "std_m_at_1m=0.01,dropout_fraction=0.1");
        let mut m = NoiseConfig::default();
        NoiseModel::Depth.apply(&mut m, &NoiseModel::Depth.describe(&n)).unwrap();
        assert_eq!(m, n);
    }

    #[test]
    fn bad_specs_name_the_option_and_what_it_expects() {
        let err = |model: NoiseModel, spec: &str| {
            let mut n = NoiseConfig::default();
            model.apply(&mut n, spec).unwrap_err().to_string()
        };
        let e = err(NoiseModel::Actuation, "lots");
        assert!(
            e.starts_with("--actuation-noise expects a level") && e.contains("\"lots\""),
            "{e}"
        );
        let e = err(NoiseModel::Odometry, "xy=0.1");
        assert!(e.contains("unknown field \"xy\"") && e.contains("yaw_bias_rad_per_m"), "{e}");
        let e = err(NoiseModel::Depth, "std_m_at_1m=0.1,std_m_at_1m=0.2");
        assert_eq!(e, "--depth-noise: std_m_at_1m is given twice");
        let e = err(NoiseModel::Depth, "std_m_at_1m=nan");
        assert!(e.contains("not a finite number"), "{e}");
        let e = err(NoiseModel::Depth, "inf");
        assert!(e.contains("not a finite number"), "{e}");
        let e = err(NoiseModel::Depth, ",=,");
        assert!(e.contains("--depth-noise: unknown field \"\""), "{e}");
        let e = err(NoiseModel::Depth, ", ,");
        assert!(e.contains("--depth-noise expects") && e.contains("\", ,\""), "{e}");
        let e = err(NoiseModel::Depth, &"1".repeat(2000));
        assert!(e.contains("2000 bytes"), "{e}");
    }

    #[test]
    fn keys_are_found_with_dashes_or_underscores() {
        assert_eq!(NoiseModel::of_key("odometry_drift"), Some(NoiseModel::Odometry));
        assert_eq!(NoiseModel::of_key("depth-noise"), Some(NoiseModel::Depth));
        assert_eq!(NoiseModel::of_key("noise"), None);
    }

    #[test]
    fn the_stream_seed_depends_on_both_seeds() {
        let s = stream_seed(0, 0);
        assert_ne!(s, stream_seed(1, 0));
        assert_ne!(s, stream_seed(0, 1));
        assert_eq!(s, stream_seed(0, 0));
    }
}
