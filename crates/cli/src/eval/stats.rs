//! The statistics of `summary.json`, `eval compare` and `eval ablations`: Wilson score intervals,
//! a seeded percentile bootstrap of means (plain and paired) and McNemar's exact test.
//!
//! Everything here is deterministic: the bootstrap draws from [`SplitMix64`] seeded with
//! [`BOOTSTRAP_SEED`], and sums run in a fixed order, so that one set of episodes gives the same
//! intervals bit for bit on every machine. The formulas are in `docs/evaluation.md`.

/// The two-sided 95% normal quantile, Φ⁻¹(0.975).
pub(crate) const Z95: f64 = 1.959_963_984_540_054;

/// Resamples of every bootstrap.
pub(crate) const BOOTSTRAP_RESAMPLES: usize = 10_000;

/// The seed of every bootstrap: the bytes of `"rememnav"` read as a big-endian integer, so that a
/// summary's intervals depend on its episodes only.
pub(crate) const BOOTSTRAP_SEED: u64 = u64::from_be_bytes(*b"rememnav");

/// A 95% interval `[low, high]`, serialized as a two-element array.
pub type Interval = [f64; 2];

pub(crate) use rememnav_geometry::SplitMix64;

/// Uniform draws from `0..n` without modulo bias (Lemire's multiply-shift with rejection), the
/// rejection threshold computed once.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Below {
    n: u64,
    threshold: u64,
}

impl Below {
    /// Draws from `0..n` (always `0` when `n == 0`).
    pub(crate) fn new(n: u64) -> Self {
        Self { n, threshold: if n == 0 { 0 } else { n.wrapping_neg() % n } }
    }

    /// One draw.
    pub(crate) fn sample(self, rng: &mut SplitMix64) -> u64 {
        if self.n == 0 {
            return 0;
        }
        loop {
            let m = u128::from(rng.next_u64()) * u128::from(self.n);
            #[allow(clippy::cast_possible_truncation, reason = "the low 64 bits, on purpose")]
            if (m as u64) >= self.threshold {
                #[allow(clippy::cast_possible_truncation, reason = "the high 64 bits fit")]
                return (m >> 64) as u64;
            }
        }
    }
}

/// The Wilson score interval of `successes` out of `trials` at 95% (`None` for no trials).
/// `successes` above `trials` count as `trials`.
pub(crate) fn wilson(successes: usize, trials: usize) -> Option<Interval> {
    if trials == 0 {
        return None;
    }
    let k = successes.min(trials);
    let n = trials as f64;
    let p = k as f64 / n;
    let z2 = Z95 * Z95;
    let denominator = 1.0 + z2 / n;
    let center = (p + z2 / (2.0 * n)) / denominator;
    let half = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denominator;
    // At k = 0 and k = n the bound is exactly 0 or 1; rounding must not move it off.
    let low = if k == 0 { 0.0 } else { (center - half).clamp(0.0, p) };
    let high = if k == trials { 1.0 } else { (center + half).clamp(p, 1.0) };
    Some([low, high])
}

/// The mean of `values` (`0` for none), summed in order.
pub(crate) fn mean(values: &[f64]) -> f64 {
    if values.is_empty() { 0.0 } else { values.iter().sum::<f64>() / values.len() as f64 }
}

/// Seeded percentile-bootstrap 95% intervals of the means of `columns`, which are per-episode
/// values of the same episodes (equal lengths; the shortest length counts otherwise). Each
/// resample draws episode indices with replacement once and takes every column's mean over the
/// same draw, so that a column of paired differences gets the paired bootstrap. `None` for each
/// column when there are no episodes.
///
/// The interval is `[m(⌊0.025·B⌋), m(⌈0.975·B⌉−1)]` of the `B` sorted resample means (0-based),
/// widened to contain the column's own mean where rounding puts that outside.
pub(crate) fn bootstrap_means(columns: &[&[f64]], seed: u64) -> Vec<Option<Interval>> {
    let n = columns.iter().map(|c| c.len()).min().unwrap_or(0);
    if n == 0 {
        return vec![None; columns.len()];
    }
    let mut rng = SplitMix64::new(seed);
    let width = columns.len();
    // Row-major: one episode's values side by side, so that a draw reads one cache line.
    let mut rows = Vec::with_capacity(n * width);
    for j in 0..n {
        rows.extend(columns.iter().map(|c| c[j]));
    }
    let mut means: Vec<Vec<f64>> =
        columns.iter().map(|_| Vec::with_capacity(BOOTSTRAP_RESAMPLES)).collect();
    let mut sums = vec![0.0; width];
    let draw = Below::new(n as u64);
    for _ in 0..BOOTSTRAP_RESAMPLES {
        sums.fill(0.0);
        for _ in 0..n {
            #[allow(clippy::cast_possible_truncation, reason = "a draw is less than n")]
            let j = draw.sample(&mut rng) as usize;
            for (sum, x) in sums.iter_mut().zip(&rows[j * width..(j + 1) * width]) {
                *sum += x;
            }
        }
        for (m, sum) in means.iter_mut().zip(&sums) {
            m.push(sum / n as f64);
        }
    }
    let low_index = BOOTSTRAP_RESAMPLES * 25 / 1000;
    let high_index = (BOOTSTRAP_RESAMPLES * 975).div_ceil(1000) - 1;
    means
        .into_iter()
        .zip(columns)
        .map(|(mut m, column)| {
            m.sort_by(f64::total_cmp);
            let point = mean(&column[..n]);
            Some([m[low_index].min(point), m[high_index].max(point)])
        })
        .collect()
}

/// McNemar's exact test: the two-sided p-value of `b` and `c` discordant pairs (episodes only the
/// first, only the second run solved) under the null hypothesis that each discordant pair goes
/// either way with probability ½, `min(1, 2·Σ_{k≤min(b,c)} C(b+c, k) / 2^(b+c))`. `1` when there
/// are no discordant pairs.
///
/// Up to [`MCNEMAR_EXACT_MAX_PAIRS`] discordant pairs the sum is taken in exact integers (one
/// rounding, at the end). Beyond, the terms are summed from the largest, `C(n, min(b,c))/2^n`,
/// downwards as ratios to it, and that largest term is taken in log space, so that nothing
/// overflows or underflows before the result does (relative error ~1e-10 at a million pairs;
/// p-values below ~1e-308 are 0).
pub(crate) fn mcnemar_exact(b: u64, c: u64) -> f64 {
    if b == c {
        // The lower tail then holds at least half the mass.
        return 1.0;
    }
    let n = b.saturating_add(c);
    let k = b.min(c);
    if n <= MCNEMAR_EXACT_MAX_PAIRS {
        // C(n, i) for i ≤ k < n/2, their sum below 2^n ≤ 2^120 and C(n,i)·(n−i) below 2^127.
        let (mut term, mut sum) = (1u128, 1u128);
        for i in 0..k {
            term = term * u128::from(n - i) / u128::from(i + 1);
            sum += term;
        }
        // 2·sum/2^n: a power-of-two division, exact after the one rounding of `sum`.
        #[allow(clippy::cast_possible_truncation, reason = "n − 1 ≤ 119")]
        let scale = f64::from(2u32).powi((n - 1) as i32);
        return (sum as f64 / scale).min(1.0);
    }
    let nf = n as f64;
    // ln C(n, k) − n·ln 2.
    let mut ln_top = -nf * std::f64::consts::LN_2;
    for j in 1..=k {
        ln_top += ((nf - k as f64 + j as f64) / j as f64).ln();
    }
    // Σ_{i≤k} C(n,i)/C(n,k), from i = k down: C(n,i−1)/C(n,i) = i/(n−i+1).
    let (mut ratio, mut sum) = (1.0f64, 1.0f64);
    let mut i = k;
    while i > 0 {
        ratio *= i as f64 / (nf - i as f64 + 1.0);
        sum += ratio;
        if ratio < sum * 1e-17 {
            break;
        }
        i -= 1;
    }
    (std::f64::consts::LN_2 + ln_top + sum.ln()).exp().min(1.0)
}

/// The most discordant pairs [`mcnemar_exact`] sums in exact integers.
pub(crate) const MCNEMAR_EXACT_MAX_PAIRS: u64 = 120;

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1e-300)
    }

    #[test]
    fn wilson_by_hand() {
        // Hand-computed (and checked with Python) values: 8/10, 853/1000, 0/10, 10/10, 1/1.
        let [lo, hi] = wilson(8, 10).unwrap();
        assert!((lo - 0.490_162_471_536_641_8).abs() < 1e-12, "{lo}");
        assert!((hi - 0.943_317_848_545_624_7).abs() < 1e-12, "{hi}");
        let [lo, hi] = wilson(853, 1000).unwrap();
        assert!((lo - 0.829_702_267_060_964_7).abs() < 1e-12, "{lo}");
        assert!((hi - 0.873_596_041_448_233_4).abs() < 1e-12, "{hi}");
        assert_eq!(wilson(0, 10).unwrap()[0], 0.0);
        assert!((wilson(0, 10).unwrap()[1] - 0.277_532_799_862_889_2).abs() < 1e-12);
        assert_eq!(wilson(10, 10).unwrap()[1], 1.0);
        assert!((wilson(10, 10).unwrap()[0] - 0.722_467_200_137_110_7).abs() < 1e-12);
        assert!((wilson(1, 1).unwrap()[0] - 0.206_549_314_377_237_45).abs() < 1e-12);
        assert_eq!(wilson(0, 0), None);
        // More successes than trials (a hostile count) is all successes.
        assert_eq!(wilson(12, 10), wilson(10, 10));
    }

    #[test]
    fn mcnemar_by_hand() {
        // 2·(C(6,0)+C(6,1))/2^6 = 14/64; 2/2^10; 2·(1+11+55)/2^11.
        assert_eq!(mcnemar_exact(1, 5), 0.21875);
        assert_eq!(mcnemar_exact(5, 1), 0.21875);
        assert_eq!(mcnemar_exact(0, 10), 0.001_953_125);
        assert_eq!(mcnemar_exact(2, 9), 0.065_429_687_5);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        assert_eq!(mcnemar_exact(3, 3), 1.0);
        assert_eq!(mcnemar_exact(0, 1), 1.0);
        // Exact rational values from Python's `fractions`.
        assert_eq!(mcnemar_exact(40, 60), 0.056_887_933_640_980_79);
        // Just past the exact range: the log-space sum agrees with Python's exact value.
        assert!(close(mcnemar_exact(50, 71), 0.068_593_638_120_614_38, 1e-12));
        assert!(close(mcnemar_exact(500, 560), 0.069_909_559_460_269_33, 1e-10));
        assert!(close(mcnemar_exact(4500, 5500), 1.551_064_056_824_604_2e-23, 1e-9));
        // A million discordant pairs: no overflow, no NaN.
        assert!(close(mcnemar_exact(499_900, 500_100), 0.842_262_756_551_632_3, 1e-8));
        assert_eq!(mcnemar_exact(0, 1_000_000), 0.0);
        assert_eq!(mcnemar_exact(500_000, 500_000), 1.0);
    }

    #[test]
    fn the_bootstrap_of_a_constant_is_that_constant_and_of_nothing_is_none() {
        let zeros = [0.0; 7];
        assert_eq!(bootstrap_means(&[&zeros], BOOTSTRAP_SEED), [Some([0.0, 0.0])]);
        let ones = [1.0; 3];
        assert_eq!(bootstrap_means(&[&ones], BOOTSTRAP_SEED), [Some([1.0, 1.0])]);
        assert_eq!(bootstrap_means(&[&[], &[]], BOOTSTRAP_SEED), [None, None]);
    }

    #[test]
    fn the_bootstrap_of_two_values_spans_them() {
        // Means of 2 draws from {0, 1}: 0, ½, 1 with probabilities ¼, ½, ¼; the 2.5% and 97.5%
        // order statistics of 10,000 resamples are then 0 and 1.
        let v = [0.0, 1.0];
        assert_eq!(bootstrap_means(&[&v], BOOTSTRAP_SEED), [Some([0.0, 1.0])]);
    }

    #[test]
    fn the_bootstrap_is_seeded_and_near_the_normal_interval() {
        // 100 episodes, 30 of them 1: the standard error of the mean is √(0.3·0.7/100) ≈ 0.0458,
        // so the interval is about 0.3 ± 0.09; resampling only lands on multiples of 0.01.
        let v: Vec<f64> = (0..100).map(|i| if i % 10 < 3 { 1.0 } else { 0.0 }).collect();
        let a = bootstrap_means(&[&v], BOOTSTRAP_SEED);
        assert_eq!(a, bootstrap_means(&[&v], BOOTSTRAP_SEED));
        let [lo, hi] = a[0].unwrap();
        assert!((0.19..=0.23).contains(&lo) && (0.37..=0.41).contains(&hi), "{lo} {hi}");
        // A paired column of differences resampled with the same indices: b − a.
        let w: Vec<f64> = v.iter().map(|x| x * 0.5).collect();
        let both = bootstrap_means(&[&v, &w], BOOTSTRAP_SEED);
        assert_eq!(both[0], a[0]);
        let [lo2, hi2] = both[1].unwrap();
        assert!((lo2 - lo * 0.5).abs() < 1e-12 && (hi2 - hi * 0.5).abs() < 1e-12);
    }

    #[test]
    fn draws_below_n_stay_below_it_and_cover_it() {
        let mut r = SplitMix64::new(7);
        let below = Below::new(5);
        let mut seen = [false; 5];
        for _ in 0..1000 {
            let x = below.sample(&mut r);
            seen[usize::try_from(x).unwrap()] = true;
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(Below::new(0).sample(&mut r), 0);
        assert_eq!(Below::new(1).sample(&mut r), 0);
    }

    #[test]
    fn a_thousand_episodes_bootstrap_in_well_under_a_second_in_release() {
        let v: Vec<f64> = (0..1000).map(|i| f64::from(i % 7) / 7.0).collect();
        let start = std::time::Instant::now();
        let r = bootstrap_means(&[&v, &v], BOOTSTRAP_SEED);
        assert!(r.iter().all(Option::is_some));
        // Timed only where it is optimised: a debug build says nothing about users' runs.
        if !cfg!(debug_assertions) {
            assert!(start.elapsed().as_secs_f64() < 0.5, "{:?}", start.elapsed());
        }
    }

    proptest::proptest! {
        #[test]
        fn wilson_contains_the_rate_within_the_unit_interval(n in 1usize..5000, k in 0usize..5000) {
            let k = k % (n + 1);
            let [lo, hi] = wilson(k, n).unwrap();
            let p = k as f64 / n as f64;
            proptest::prop_assert!(0.0 <= lo && lo <= p && p <= hi && hi <= 1.0, "{k}/{n}: {lo} {hi}");
        }

        #[test]
        fn mcnemar_is_a_probability_symmetric_in_its_counts(b in 0u64..3000, c in 0u64..3000) {
            let p = mcnemar_exact(b, c);
            proptest::prop_assert!((0.0..=1.0).contains(&p), "{b} {c}: {p}");
            proptest::prop_assert_eq!(p, mcnemar_exact(c, b));
        }
    }

    proptest::proptest! {
        // Each case is 10,000 resamples: a few dozen cases keep the debug build fast.
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]

        #[test]
        fn bootstrap_intervals_contain_the_mean_within_the_range(
            values in proptest::collection::vec(0.0f64..=1.0, 1..40),
        ) {
            let [lo, hi] = bootstrap_means(&[&values], BOOTSTRAP_SEED)[0].unwrap();
            let m = mean(&values);
            let min = values.iter().copied().fold(f64::INFINITY, f64::min);
            let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            // Means of values in [min, max] stay there up to rounding.
            let slack = 1e-12;
            proptest::prop_assert!(min - slack <= lo && lo <= m && m <= hi && hi <= max + slack, "{lo} {m} {hi}");
            proptest::prop_assert!(0.0 <= lo && hi <= 1.0);
        }

    }
}
