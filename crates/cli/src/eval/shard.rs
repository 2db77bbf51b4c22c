//! [`Shard`]: one round-robin part of a run's selection (`--shard I/N`), given or read from a
//! scheduler's environment (`--shard auto`: a SLURM array job or a Kubernetes Indexed Job).

use std::fmt;

use anyhow::bail;

/// The most shards of one run.
pub const MAX_SHARDS: usize = 100_000;

/// Shard `index` (1-based) of `count`: the selection's episodes at positions `index − 1`,
/// `index − 1 + count`, … (round robin, so every shard gets a mix of houses and categories).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// Which shard, from 1.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

/// Where [`Shard::from_env`] found the shard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShardSource {
    /// A SLURM array job: `SLURM_ARRAY_TASK_ID` and the array's range
    /// (`SLURM_ARRAY_TASK_COUNT`, `_MIN`, `_MAX`, `_STEP`).
    Slurm,
    /// A Kubernetes Indexed Job: `JOB_COMPLETION_INDEX`, with the count from `--shard-count`.
    KubernetesFlag,
    /// A Kubernetes Indexed Job: `JOB_COMPLETION_INDEX`, with the count from
    /// `REMEMNAV_SHARD_COUNT`.
    KubernetesEnv,
}

impl fmt::Display for ShardSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Slurm => "the SLURM array job (SLURM_ARRAY_TASK_ID and its range)",
            Self::KubernetesFlag => {
                "the Kubernetes Indexed Job (JOB_COMPLETION_INDEX, the count from --shard-count)"
            }
            Self::KubernetesEnv => {
                "the Kubernetes Indexed Job (JOB_COMPLETION_INDEX, the count from \
                 REMEMNAV_SHARD_COUNT)"
            }
        })
    }
}

/// The SLURM array's task id.
pub(crate) const SLURM_TASK_ID: &str = "SLURM_ARRAY_TASK_ID";
/// The SLURM array's number of tasks.
pub(crate) const SLURM_TASK_COUNT: &str = "SLURM_ARRAY_TASK_COUNT";
/// The SLURM array's lowest task id.
pub(crate) const SLURM_TASK_MIN: &str = "SLURM_ARRAY_TASK_MIN";
/// The SLURM array's highest task id.
pub(crate) const SLURM_TASK_MAX: &str = "SLURM_ARRAY_TASK_MAX";
/// The SLURM array's step between task ids (`--array=0-14:2`).
pub(crate) const SLURM_TASK_STEP: &str = "SLURM_ARRAY_TASK_STEP";
/// A Kubernetes Indexed Job's completion index (0-based).
pub(crate) const K8S_COMPLETION_INDEX: &str = "JOB_COMPLETION_INDEX";
/// The number of shards of a Kubernetes Indexed Job when `--shard-count` is not given.
pub(crate) const SHARD_COUNT_ENV: &str = "REMEMNAV_SHARD_COUNT";

/// The SLURM variables [`Shard::from_env`] reads.
const SLURM_VARS: [&str; 5] =
    [SLURM_TASK_ID, SLURM_TASK_COUNT, SLURM_TASK_MIN, SLURM_TASK_MAX, SLURM_TASK_STEP];

/// The most characters of an environment variable's value an error quotes.
const MAX_QUOTED_CHARS: usize = 40;

/// `value` debug-quoted, cut at [`MAX_QUOTED_CHARS`] characters.
fn quoted(value: &str) -> String {
    match value.char_indices().nth(MAX_QUOTED_CHARS) {
        Some((at, _)) => format!("{:?}…", &value[..at]),
        None => format!("{value:?}"),
    }
}

/// The environment `--shard auto` looks at, through the caller's lookup: a variable set to the
/// empty string counts as unset.
struct Vars<F> {
    var: F,
}

impl<F: Fn(&str) -> Option<String>> Vars<F> {
    fn get(&self, name: &str) -> Option<String> {
        (self.var)(name).filter(|v| !v.is_empty())
    }

    /// The whole number in `name`, if it is set.
    fn number(&self, name: &str) -> anyhow::Result<Option<u64>> {
        match self.get(name) {
            None => Ok(None),
            Some(v) if v.bytes().all(|b| b.is_ascii_digit()) => match v.parse::<u64>() {
                Ok(n) => Ok(Some(n)),
                Err(_) => bail!("--shard auto: {name}={} is too large", quoted(&v)),
            },
            Some(v) => bail!("--shard auto: {name}={} is not a whole number", quoted(&v)),
        }
    }

    /// `name=value` for each of `names` that is set, comma-separated.
    fn shown(&self, names: &[&str]) -> String {
        let set: Vec<String> = names
            .iter()
            .filter_map(|n| self.get(n).map(|v| format!("{n}={}", quoted(&v))))
            .collect();
        set.join(", ")
    }
}

/// A count of shards (from `what`) checked against [`MAX_SHARDS`].
fn checked_count(count: u64, what: &str) -> anyhow::Result<usize> {
    match usize::try_from(count) {
        Ok(n) if (1..=MAX_SHARDS).contains(&n) => Ok(n),
        _ => bail!("--shard auto: {what} gives {count} shards; expected 1 to {MAX_SHARDS}"),
    }
}

impl Shard {
    /// Parses `I/N` with 1 ≤ I ≤ N ≤ [`MAX_SHARDS`].
    ///
    /// # Errors
    /// When `value` is not `I/N` in those bounds.
    pub fn parse(value: &str) -> anyhow::Result<Self> {
        let parsed = value.split_once('/').and_then(|(i, n)| {
            Some((i.trim().parse::<usize>().ok()?, n.trim().parse::<usize>().ok()?))
        });
        match parsed {
            Some((index, count))
                if (1..=MAX_SHARDS).contains(&count) && (1..=count).contains(&index) =>
            {
                Ok(Self { index, count })
            }
            _ => bail!("--shard expects I/N with 1 ≤ I ≤ N (e.g. 2/8) or auto, got {value:?}"),
        }
    }

    /// The shard of this process as a scheduler gives it (`--shard auto`), from the environment
    /// variables `var` returns (`|name| std::env::var(name).ok()`; a variable set to the empty
    /// string counts as unset), and `count`, the `--shard-count` flag.
    ///
    /// * A SLURM array job (any `SLURM_ARRAY_TASK_*` variable set): shard
    ///   `(ID − MIN) / STEP + 1` of `(MAX − MIN) / STEP + 1`, with `STEP` 1 and `MIN` 0 when
    ///   unset; `SLURM_ARRAY_TASK_COUNT` gives the count without `MAX`, and must agree with it
    ///   when both are set. The ID must lie in the range on a step. A `count` (or
    ///   `REMEMNAV_SHARD_COUNT`) given as well must agree with the array's.
    /// * A Kubernetes Indexed Job (`JOB_COMPLETION_INDEX`, 0-based): shard `INDEX + 1` of
    ///   `count`, else of `REMEMNAV_SHARD_COUNT` (the Job's `completions`; Kubernetes does not
    ///   tell a pod how many there are).
    ///
    /// # Errors
    /// When neither scheduler's variables are set, or both are, when a value is not a whole
    /// number, when the array is not a range with a step (SLURM's count disagrees), when the
    /// index is outside the count or the count is 0 or above [`MAX_SHARDS`]. Each names the
    /// variables and their values.
    pub fn from_env(
        var: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> anyhow::Result<(Shard, ShardSource)> {
        let vars = Vars { var };
        if let Some(n) = count.filter(|n| !(1..=MAX_SHARDS).contains(n)) {
            bail!("--shard-count expects 1 to {MAX_SHARDS} shards, got {n}");
        }
        let slurm = vars.shown(&SLURM_VARS);
        let kubernetes = vars.shown(&[K8S_COMPLETION_INDEX]);
        match (slurm.is_empty(), kubernetes.is_empty()) {
            (false, false) => bail!(
                "--shard auto is ambiguous: both a SLURM array job ({slurm}) and a Kubernetes \
                 Indexed Job ({kubernetes}) are in the environment; give --shard I/N"
            ),
            (false, true) => Ok((slurm_shard(&vars, count)?, ShardSource::Slurm)),
            (true, false) => kubernetes_shard(&vars, count),
            (true, true) => bail!(
                "--shard auto found no scheduler in the environment: none of {} (a SLURM array \
                 job) or {K8S_COMPLETION_INDEX} (a Kubernetes Indexed Job) is set{}",
                SLURM_VARS.join(", "),
                match vars.get(SHARD_COUNT_ENV) {
                    Some(_) =>
                        format!(" ({} gives only the count)", vars.shown(&[SHARD_COUNT_ENV])),
                    None => String::new(),
                }
            ),
        }
    }

    /// Whether the episode at `position` of the selection is in this shard.
    pub fn keeps(self, position: usize) -> bool {
        position % self.count == self.index - 1
    }
}

/// The count given beside the environment's index, and where from: `--shard-count`, else
/// `REMEMNAV_SHARD_COUNT`.
fn given_count<F: Fn(&str) -> Option<String>>(
    vars: &Vars<F>,
    flag: Option<usize>,
) -> anyhow::Result<Option<(usize, &'static str)>> {
    if let Some(n) = flag {
        return Ok(Some((n, "--shard-count")));
    }
    match vars.number(SHARD_COUNT_ENV)? {
        Some(n) => Ok(Some((checked_count(n, SHARD_COUNT_ENV)?, SHARD_COUNT_ENV))),
        None => Ok(None),
    }
}

fn slurm_shard<F: Fn(&str) -> Option<String>>(
    vars: &Vars<F>,
    flag: Option<usize>,
) -> anyhow::Result<Shard> {
    let all = || vars.shown(&SLURM_VARS);
    let Some(id) = vars.number(SLURM_TASK_ID)? else {
        bail!(
            "--shard auto: {SLURM_TASK_ID} is not set (but {} is): not a task of an array job",
            all()
        );
    };
    let step = vars.number(SLURM_TASK_STEP)?.unwrap_or(1);
    if step == 0 {
        bail!("--shard auto: {SLURM_TASK_STEP} is 0 ({})", all());
    }
    let min = vars.number(SLURM_TASK_MIN)?.unwrap_or(0);
    let from_range = match vars.number(SLURM_TASK_MAX)? {
        Some(max) if max < min => {
            bail!("--shard auto: {SLURM_TASK_MAX} is below {SLURM_TASK_MIN} ({})", all())
        }
        // Tasks min, min + step, … up to max; a max off the step (`--array=0-15:4`) ends the
        // range at the last step below it.
        Some(max) => Some(((max - min) / step).saturating_add(1)),
        None => None,
    };
    let count = match (vars.number(SLURM_TASK_COUNT)?, from_range) {
        (Some(count), Some(range)) if count != range => bail!(
            "--shard auto: {SLURM_TASK_COUNT} disagrees with the range {SLURM_TASK_MIN}..\
             {SLURM_TASK_MAX} by {SLURM_TASK_STEP}, which has {range} tasks ({}): the array \
             must be one range A-B or A-B:S (`--array=0-7`), not a list",
            all()
        ),
        (Some(count), _) => count,
        (None, Some(range)) => range,
        (None, None) => bail!(
            "--shard auto: {SLURM_TASK_ID} is set but neither {SLURM_TASK_COUNT} nor \
             {SLURM_TASK_MAX} gives the number of tasks ({})",
            all()
        ),
    };
    let count = checked_count(count, "the SLURM array")?;
    let position = match id.checked_sub(min) {
        Some(offset) if offset % step == 0 && offset / step < count as u64 => offset / step,
        _ => bail!(
            "--shard auto: {SLURM_TASK_ID} is not one of the array's {count} task ids from {min} \
             in steps of {step} ({})",
            all()
        ),
    };
    if let Some((given, what)) = given_count(vars, flag)?.filter(|(given, _)| *given != count) {
        bail!(
            "--shard auto: {what} says {given} shards but the SLURM array has {count} ({})",
            all()
        );
    }
    Ok(Shard { index: position as usize + 1, count })
}

fn kubernetes_shard<F: Fn(&str) -> Option<String>>(
    vars: &Vars<F>,
    flag: Option<usize>,
) -> anyhow::Result<(Shard, ShardSource)> {
    let shown = vars.shown(&[K8S_COMPLETION_INDEX]);
    let Some(index) = vars.number(K8S_COMPLETION_INDEX)? else {
        bail!("--shard auto: {K8S_COMPLETION_INDEX} is not set");
    };
    let Some((count, what)) = given_count(vars, flag)? else {
        bail!(
            "--shard auto: {shown} gives the index but not the number of shards: give \
             --shard-count N or set {SHARD_COUNT_ENV} (the Job's completions)"
        );
    };
    match usize::try_from(index) {
        Ok(i) if i < count => {
            let source = if what == SHARD_COUNT_ENV {
                ShardSource::KubernetesEnv
            } else {
                ShardSource::KubernetesFlag
            };
            Ok((Shard { index: i + 1, count }, source))
        }
        _ => bail!(
            "--shard auto: {shown} is outside the {count} shards (completion indexes 0 to {})",
            count - 1
        ),
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use super::*;

    /// The shard of the environment `vars` and the flag `count`, or the error's text.
    fn of(vars: &[(&str, &str)], count: Option<usize>) -> Result<(Shard, ShardSource), String> {
        let env: HashMap<String, String> =
            vars.iter().map(|(k, v)| ((*k).to_owned(), (*v).to_owned())).collect();
        Shard::from_env(|name| env.get(name).cloned(), count).map_err(|e| format!("{e:#}"))
    }

    fn shard(index: usize, count: usize) -> Shard {
        Shard { index, count }
    }

    #[test]
    fn shards_partition_the_selection() {
        let shards: Vec<Shard> =
            (1..=3).map(|i| Shard::parse(&format!("{i}/3")).unwrap()).collect();
        for position in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.keeps(position)).count(), 1);
        }
        assert!(shards[0].keeps(0) && shards[1].keeps(1) && shards[2].keeps(5));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0", "1/100001"] {
            let err = Shard::parse(bad).unwrap_err().to_string();
            assert!(err.contains("--shard"), "{err}");
        }
        assert_eq!(Shard::parse("100000/100000").unwrap(), shard(100_000, 100_000));
    }

    #[test]
    fn a_slurm_array_from_zero_with_a_count_is_shard_id_plus_one() {
        let task = |id| of(&[(SLURM_TASK_ID, id), (SLURM_TASK_COUNT, "8")], None);
        assert_eq!(task("0").unwrap(), (shard(1, 8), ShardSource::Slurm));
        assert_eq!(task("7").unwrap(), (shard(8, 8), ShardSource::Slurm));
        let err = task("8").unwrap_err();
        assert!(err.contains("SLURM_ARRAY_TASK_ID") && err.contains("\"8\""), "{err}");
        // With MIN and no MAX: ids MIN..MIN+COUNT−1.
        let vars = [(SLURM_TASK_ID, "12"), (SLURM_TASK_COUNT, "4"), (SLURM_TASK_MIN, "10")];
        assert_eq!(of(&vars, None).unwrap().0, shard(3, 4));
    }

    #[test]
    fn a_slurm_array_from_min_to_max_by_step() {
        // `--array=3-9`: tasks 3..=9, seven of them; task 5 is the third.
        let vars = [(SLURM_TASK_ID, "5"), (SLURM_TASK_MIN, "3"), (SLURM_TASK_MAX, "9")];
        assert_eq!(of(&vars, None).unwrap().0, shard(3, 7));
        // `--array=0-14:2`: tasks 0, 2, …, 14, eight of them; task 6 is the fourth.
        let stepped = |id| {
            of(
                &[
                    (SLURM_TASK_ID, id),
                    (SLURM_TASK_MIN, "0"),
                    (SLURM_TASK_MAX, "14"),
                    (SLURM_TASK_STEP, "2"),
                    (SLURM_TASK_COUNT, "8"),
                ],
                None,
            )
        };
        assert_eq!(stepped("6").unwrap().0, shard(4, 8));
        assert_eq!(stepped("14").unwrap().0, shard(8, 8));
        let err = stepped("7").unwrap_err();
        assert!(err.contains("not one of the array's 8 task ids from 0 in steps of 2"), "{err}");
        assert!(err.contains("SLURM_ARRAY_TASK_ID=\"7\""), "{err}");
        // `--array=0-15:4`: a max off the step; tasks 0, 4, 8, 12; task 12 is the fourth.
        let vars = [
            (SLURM_TASK_ID, "12"),
            (SLURM_TASK_MIN, "0"),
            (SLURM_TASK_MAX, "15"),
            (SLURM_TASK_STEP, "4"),
        ];
        assert_eq!(of(&vars, None).unwrap().0, shard(4, 4));
    }

    #[test]
    fn a_slurm_array_that_is_a_list_or_inconsistent_is_refused_naming_its_values() {
        // `--array=1,3,7`: three tasks but the range 1..7 has seven.
        let vars = [
            (SLURM_TASK_ID, "3"),
            (SLURM_TASK_COUNT, "3"),
            (SLURM_TASK_MIN, "1"),
            (SLURM_TASK_MAX, "7"),
            (SLURM_TASK_STEP, "1"),
        ];
        let err = of(&vars, None).unwrap_err();
        assert!(
            err.contains("SLURM_ARRAY_TASK_COUNT disagrees") && err.contains("7 tasks"),
            "{err}"
        );
        assert!(err.contains("SLURM_ARRAY_TASK_COUNT=\"3\""), "{err}");
        let err = of(&[(SLURM_TASK_ID, "1"), (SLURM_TASK_MIN, "5"), (SLURM_TASK_MAX, "2")], None)
            .unwrap_err();
        assert!(err.contains("SLURM_ARRAY_TASK_MAX is below SLURM_ARRAY_TASK_MIN"), "{err}");
        let err =
            of(&[(SLURM_TASK_ID, "1"), (SLURM_TASK_COUNT, "4"), (SLURM_TASK_STEP, "0")], None)
                .unwrap_err();
        assert!(err.contains("SLURM_ARRAY_TASK_STEP is 0"), "{err}");
        let err = of(&[(SLURM_TASK_COUNT, "4")], None).unwrap_err();
        assert!(err.contains("SLURM_ARRAY_TASK_ID is not set"), "{err}");
        let err = of(&[(SLURM_TASK_ID, "4")], None).unwrap_err();
        assert!(err.contains("neither SLURM_ARRAY_TASK_COUNT nor SLURM_ARRAY_TASK_MAX"), "{err}");
        // Below the minimum.
        let err = of(&[(SLURM_TASK_ID, "2"), (SLURM_TASK_COUNT, "4"), (SLURM_TASK_MIN, "3")], None)
            .unwrap_err();
        assert!(err.contains("task ids from 3 in steps of 1"), "{err}");
    }

    #[test]
    fn a_slurm_count_given_twice_must_agree() {
        let vars = [(SLURM_TASK_ID, "1"), (SLURM_TASK_COUNT, "4")];
        assert_eq!(of(&vars, Some(4)).unwrap().0, shard(2, 4));
        let err = of(&vars, Some(5)).unwrap_err();
        assert!(err.contains("--shard-count says 5 shards but the SLURM array has 4"), "{err}");
        let vars = [(SLURM_TASK_ID, "1"), (SLURM_TASK_COUNT, "4"), (SHARD_COUNT_ENV, "3")];
        let err = of(&vars, None).unwrap_err();
        assert!(err.contains("REMEMNAV_SHARD_COUNT says 3 shards"), "{err}");
    }

    #[test]
    fn a_kubernetes_index_with_the_flag_or_the_variable() {
        let vars = [(K8S_COMPLETION_INDEX, "0")];
        assert_eq!(of(&vars, Some(8)).unwrap(), (shard(1, 8), ShardSource::KubernetesFlag));
        let vars = [(K8S_COMPLETION_INDEX, "7"), (SHARD_COUNT_ENV, "8")];
        assert_eq!(of(&vars, None).unwrap(), (shard(8, 8), ShardSource::KubernetesEnv));
        // The flag wins over the variable.
        let vars = [(K8S_COMPLETION_INDEX, "2"), (SHARD_COUNT_ENV, "2")];
        assert_eq!(of(&vars, Some(3)).unwrap(), (shard(3, 3), ShardSource::KubernetesFlag));
        let err = of(&vars, None).unwrap_err();
        assert!(err.contains("JOB_COMPLETION_INDEX=\"2\" is outside the 2 shards"), "{err}");
        let err = of(&[(K8S_COMPLETION_INDEX, "2")], None).unwrap_err();
        assert!(err.contains("--shard-count N") && err.contains("REMEMNAV_SHARD_COUNT"), "{err}");
    }

    #[test]
    fn no_scheduler_or_two_are_errors_naming_every_variable() {
        let err = of(&[], None).unwrap_err();
        for name in SLURM_VARS.iter().chain(&[K8S_COMPLETION_INDEX]) {
            assert!(err.contains(name), "{name}: {err}");
        }
        // Empty values count as unset.
        let err = of(&[(SLURM_TASK_ID, ""), (SHARD_COUNT_ENV, "4")], None).unwrap_err();
        assert!(
            err.contains("found no scheduler") && err.contains("REMEMNAV_SHARD_COUNT=\"4\""),
            "{err}"
        );
        let err = of(&[(SLURM_TASK_ID, "0"), (K8S_COMPLETION_INDEX, "0")], Some(2)).unwrap_err();
        assert!(err.contains("ambiguous") && err.contains("SLURM_ARRAY_TASK_ID=\"0\""), "{err}");
        assert!(err.contains("JOB_COMPLETION_INDEX=\"0\""), "{err}");
    }

    #[test]
    fn bad_values_are_named_and_bounded() {
        let long = "9".repeat(1000);
        let err = of(&[(K8S_COMPLETION_INDEX, &long)], Some(2)).unwrap_err();
        assert!(err.contains("JOB_COMPLETION_INDEX") && err.contains("too large"), "{err}");
        assert!(err.len() < 200, "{err}");
        let err = of(&[(SLURM_TASK_ID, "-1"), (SLURM_TASK_COUNT, "4")], None).unwrap_err();
        assert!(err.contains("SLURM_ARRAY_TASK_ID=\"-1\" is not a whole number"), "{err}");
        let err = of(&[(K8S_COMPLETION_INDEX, "0")], Some(0)).unwrap_err();
        assert!(err.contains("--shard-count expects 1 to 100000 shards, got 0"), "{err}");
        let err = of(&[(K8S_COMPLETION_INDEX, "0")], Some(100_001)).unwrap_err();
        assert!(err.contains("--shard-count"), "{err}");
        let err =
            of(&[(K8S_COMPLETION_INDEX, "0"), (SHARD_COUNT_ENV, "100001")], None).unwrap_err();
        assert!(err.contains("REMEMNAV_SHARD_COUNT gives 100001 shards"), "{err}");
        let err = of(&[(SLURM_TASK_ID, "0"), (SLURM_TASK_COUNT, "100001")], None).unwrap_err();
        assert!(err.contains("the SLURM array gives 100001 shards; expected 1 to 100000"), "{err}");
        // A huge range does not overflow.
        let max = u64::MAX.to_string();
        let err = of(&[(SLURM_TASK_ID, "0"), (SLURM_TASK_MAX, &max)], None).unwrap_err();
        assert!(err.contains("expected 1 to 100000"), "{err}");
        let err = of(&[(SLURM_TASK_ID, "0"), (SLURM_TASK_COUNT, "0")], None).unwrap_err();
        assert!(err.contains("gives 0 shards"), "{err}");
    }

    proptest::proptest! {
        /// Every task of a SLURM array `MIN-MAX:STEP` gets its own shard, in task order, with
        /// `SLURM_ARRAY_TASK_MAX` present (as SLURM sets it) or not.
        #[test]
        fn the_tasks_of_a_slurm_range_are_its_shards_in_order(
            min in 0u64..1000, step in 1u64..20, count in 1u64..200, k in 0u64..200, full: bool,
        ) {
            let k = k % count;
            let (id, max) = (min + k * step, min + (count - 1) * step);
            let (id, max, min, step, count) =
                (id.to_string(), max.to_string(), min.to_string(), step.to_string(), count.to_string());
            let mut vars = vec![(SLURM_TASK_ID, id.as_str()), (SLURM_TASK_COUNT, count.as_str())];
            vars.push((SLURM_TASK_MIN, min.as_str()));
            vars.push((SLURM_TASK_STEP, step.as_str()));
            if full {
                vars.push((SLURM_TASK_MAX, max.as_str()));
            }
            let (shard, source) = of(&vars, None).map_err(proptest::test_runner::TestCaseError::fail)?;
            proptest::prop_assert_eq!(source, ShardSource::Slurm);
            proptest::prop_assert_eq!(shard.index as u64, k + 1);
            proptest::prop_assert_eq!(shard.count.to_string(), count);
        }

        /// Whatever the variables hold, the lookup answers without panicking, and a shard it
        /// gives is in bounds.
        #[test]
        fn any_environment_gives_a_shard_in_bounds_or_an_error(
            values in proptest::collection::vec(
                proptest::option::of("[0-9]{0,3}|[0-9]{18,22}|[ -~]{0,60}"),
                6,
            ),
            count in proptest::option::of(0usize..200_000),
        ) {
            let names = [SLURM_TASK_ID, SLURM_TASK_COUNT, SLURM_TASK_MIN, SLURM_TASK_MAX, SLURM_TASK_STEP, K8S_COMPLETION_INDEX];
            let vars: Vec<(&str, &str)> = names
                .iter()
                .zip(&values)
                .filter_map(|(n, v)| v.as_deref().map(|v| (*n, v)))
                .collect();
            match of(&vars, count) {
                Ok((shard, _)) => proptest::prop_assert!(
                    (1..=MAX_SHARDS).contains(&shard.count) && (1..=shard.count).contains(&shard.index)
                ),
                Err(e) => proptest::prop_assert!(e.len() < 1000, "{}", e),
            }
        }
    }
}
